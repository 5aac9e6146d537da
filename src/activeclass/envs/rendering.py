"""The ``"rgb_array"`` picture of an :class:`ActiveClassificationEnv` state, drawn with numpy.

Three bands, top to bottom, one column of cells per hypothesis / view / decision:

* the belief: one bar per hypothesis, its height the probability (blue);
* the views: taken (dark grey), not taken (light grey), the current view (orange);
* the decisions: light grey until the episode ends, then the decision made, green when it is
  a best decision for the true hypothesis and red otherwise.

No plotting library is needed, so the picture costs microseconds and works wherever the
environment does (video recorders, SB3's ``VecVideoRecorder``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["BELIEF_HEIGHT", "STRIP_HEIGHT", "render_rgb"]

#: Height in pixels of the belief bars at probability 1.
BELIEF_HEIGHT = 80
#: Height in pixels of the view and decision strips.
STRIP_HEIGHT = 16
_PAD = 4
_GAP = 6
_WHITE = (255, 255, 255)
_BAR = (66, 133, 244)
_TAKEN = (90, 90, 90)
_FREE = (220, 220, 220)
_CURRENT = (255, 152, 0)
_RIGHT = (52, 168, 83)
_WRONG = (234, 67, 53)


def _cell_width(n_columns: int) -> int:
    # about 240 px of content, but never thinner than 2 px a cell nor wider than 24 px
    return int(np.clip(240 // max(n_columns, 1), 2, 24))


def render_rgb(
    probs: NDArray[np.float64],
    taken: NDArray[np.bool_],
    current: int,
    n_decisions: int,
    decision: int | None,
    correct: bool | None,
) -> NDArray[np.uint8]:
    """The picture of one state.

    Parameters
    ----------
    probs : float ndarray of shape (N,)
        The belief.
    taken : bool ndarray of shape (M,)
        Views taken so far.
    current : int
        The current view, ``-1`` before the first.
    n_decisions : int
        Number of decisions ``D``.
    decision : int or None
        The decision made, ``None`` while the episode runs.
    correct : bool or None
        Whether ``decision`` is a best one for the true hypothesis.

    Returns
    -------
    uint8 ndarray of shape (height, width, 3)
        ``height = 2 * pad + BELIEF_HEIGHT + 2 * (gap + STRIP_HEIGHT)``; ``width`` grows with
        ``max(N, M, D)``.
    """
    n, m = probs.shape[0], taken.shape[0]
    cols = max(n, m, n_decisions)
    c = _cell_width(cols)
    width = cols * c + 2 * _PAD
    height = 2 * _PAD + BELIEF_HEIGHT + 2 * (_GAP + STRIP_HEIGHT)
    img = np.empty((height, width, 3), dtype=np.uint8)
    img[:] = _WHITE
    inner = slice(0, c - 1) if c >= 3 else slice(0, c)  # a 1 px white gap between cells

    def cells(count: int) -> NDArray[np.intp]:
        # x coordinates of every pixel of every cell, shape (count, cell pixels)
        start = _PAD + np.arange(count) * c
        return start[:, None] + np.arange(c)[inner]

    # belief bars, drawn bottom-up: pixel row y is filled when it lies below the bar's top
    top = _PAD
    heights = np.rint(np.clip(probs, 0.0, 1.0) * BELIEF_HEIGHT).astype(np.intp)
    ys = np.arange(BELIEF_HEIGHT)[:, None]  # 0 at the top of the band
    filled = ys >= BELIEF_HEIGHT - heights[None, :]  # (BELIEF_HEIGHT, N)
    xs = cells(n)
    band = img[top : top + BELIEF_HEIGHT]
    band[:, xs.ravel()] = np.where(
        np.repeat(filled, xs.shape[1], axis=1)[..., None], np.array(_BAR), np.array(_WHITE)
    )

    # views taken
    top += BELIEF_HEIGHT + _GAP
    colours = np.where(taken[:, None], np.array(_TAKEN), np.array(_FREE))
    if 0 <= current < m:
        colours[current] = _CURRENT
    xs = cells(m)
    img[top : top + STRIP_HEIGHT, xs.ravel()] = np.repeat(colours, xs.shape[1], axis=0)

    # decisions
    top += STRIP_HEIGHT + _GAP
    colours = np.tile(np.array(_FREE), (n_decisions, 1))
    if decision is not None:
        colours[decision] = _RIGHT if correct else _WRONG
    xs = cells(n_decisions)
    img[top : top + STRIP_HEIGHT, xs.ravel()] = np.repeat(colours, xs.shape[1], axis=0)
    return img
