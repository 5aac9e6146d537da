"""Pose-aware templates: the likelihood of a descriptor given (class, view) by interpolation.

Training images of each class are recorded at known yaws ``0, spacing, 2 spacing, ...`` (one
image per view bin and training sequence). A view ``m`` of the planning problem shows the
object at yaw ``(m + offset) * spacing`` -- ``offset = 1/2`` for test frames midway between
training views. :class:`PoseTemplates` interpolates each training sequence ``q`` linearly
between its two neighbouring training yaws,
``t_{q,m} = (1 - offset) x_{q,m} + offset\\, x_{q,m+1}``, and scores a descriptor ``x`` by

.. math:: \\log p(x \\mid c, m) = \\log \\frac{1}{|Q_c|}\\sum_{q \\in Q_c}
          \\exp\\!\\big(-\\lVert x - t_{q,m}\\rVert^2 / T\\big) + \\mathrm{const}(x),

a mixture over the class's training sequences ``Q_c`` of isotropic Gaussians (on a whitened
descriptor, isotropic is the natural choice). The temperature ``T`` is fitted by
:func:`fit_templates` on a leave-one-view-out interpolation that reproduces the test geometry:
every training image ``x_{q,k}`` is predicted from the midpoint of its neighbours
``(x_{q,k-1} + x_{q,k+1}) / 2`` (a held-out view midway between the references, at twice the
test gap; for the held-out log-likelihood at other views, the image's own sequence's
midpoints that contain it are left out). :func:`gap_shrink` then carries ``T`` from that gap
to the test gap, using the residuals at one and two spacings. The held-out images and their
held-out log-likelihoods are the outcome samples of
:class:`~activeclass.models.softscore.SoftScoreModel` (``sample_log_lik``): the information
of a view is what the held-out images of each class near that view showed.

Because the likelihood depends on the view, the same object serves the unknown-pose problem
(``SoftScoreModel(..., pose="unknown")``: hypotheses class x first-seen view, views relative
rotations), where the first look identifies the pose and the next ones can be chosen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import log_softmax, logsumexp

from activeclass._validation import as_float_array
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.models.scorelik import check_score_rows

__all__ = ["PoseTemplates", "TemplateFit", "fit_templates", "gap_shrink", "sequence_grid"]


def sequence_grid(
    features: ArrayLike,
    label: ArrayLike,
    view: ArrayLike,
    sequence: ArrayLike,
    *,
    n_classes: int,
    n_views: int,
) -> tuple[NDArray[np.float64], NDArray[np.intp], tuple[str, ...]]:
    """Arrange training descriptors as a ``(Q, M, D)`` grid, one row per complete sequence.

    Returns
    -------
    (grid, grid_class, names)
        ``grid[q, m]`` the descriptor of sequence ``q`` at view bin ``m`` (the mean when a bin
        has several images); sequences missing a bin are left out.

    Raises
    ------
    InvalidProblem
        When a class is left with no complete sequence.
    """
    x = as_float_array("features", features, ndim=2)
    lab = np.asarray(label, dtype=np.intp)
    v = np.asarray(view, dtype=np.intp)
    seq = np.asarray(sequence).astype(str)
    rows, cls, names = [], [], []
    for q in sorted(set(seq.tolist())):
        idx = np.flatnonzero(seq == q)
        counts = np.bincount(v[idx], minlength=n_views)
        if (counts[:n_views] == 0).any():
            continue
        g = np.zeros((n_views, x.shape[1]))
        np.add.at(g, v[idx], x[idx])
        rows.append(g / counts[:n_views, None])
        cls.append(int(lab[idx[0]]))
        names.append(q)
    have = set(cls)
    missing = [c for c in range(n_classes) if c not in have]
    if missing:
        raise InvalidProblem(
            f"templates: classes {missing} have no training sequence with an image in every "
            f"one of the {n_views} views"
        )
    return np.stack(rows), np.asarray(cls, dtype=np.intp), tuple(names)


@dataclass(frozen=True, eq=False)
class PoseTemplates:
    """A :class:`~activeclass.models.softscore.ScoreLikelihood` of descriptors.

    Attributes
    ----------
    templates : ndarray of shape (Q, M, D)
        ``t_{q,m}`` of every training sequence at every view.
    template_class : ndarray of int, shape (Q,)
    temperature : float
    n_classes : int
    """

    templates: NDArray[np.float64]
    template_class: NDArray[np.intp]
    temperature: float
    n_classes: int

    def __post_init__(self) -> None:
        if not np.isfinite(self.temperature) or self.temperature <= 0:
            raise InvalidArgument(f"temperature: must be > 0, got {self.temperature!r}")
        if self.templates.ndim != 3 or self.template_class.shape != (len(self.templates),):
            raise InvalidProblem(
                f"templates: expected (Q, M, D) and (Q,) class indices, got "
                f"{self.templates.shape} and {self.template_class.shape}"
            )
        counts = np.bincount(self.template_class, minlength=self.n_classes)
        object.__setattr__(self, "_log_count", np.log(np.maximum(counts, 1)))
        object.__setattr__(self, "_sq", (self.templates**2).sum(axis=2))

    @classmethod
    def from_grid(
        cls,
        grid: NDArray[np.float64],
        grid_class: NDArray[np.intp],
        *,
        n_classes: int,
        temperature: float,
        offset: float = 0.5,
    ) -> PoseTemplates:
        """Templates at ``offset`` between the grid's training views (0: at them)."""
        if not 0.0 <= offset < 1.0:
            raise InvalidArgument(f"offset: must be in [0, 1), got {offset!r}")
        t = (1.0 - offset) * grid + offset * np.roll(grid, -1, axis=1)
        return cls(t, np.asarray(grid_class, dtype=np.intp), float(temperature), int(n_classes))

    @property
    def n_views(self) -> int:
        """Number of views ``M`` (training yaws of the grid)."""
        return int(self.templates.shape[1])

    @property
    def n_dims(self) -> int:
        """Length ``D`` of one descriptor."""
        return int(self.templates.shape[2])

    def squared_distances(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(B, Q, M)`` squared distances to every template."""
        sq = (
            (x**2).sum(axis=1)[:, None, None]
            + self._sq[None]  # type: ignore[attr-defined]
            - 2.0 * np.einsum("bd,qmd->bqm", x, self.templates)
        )
        return np.clip(sq, 0.0, None)

    def log_likelihood_all(self, outcomes: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(B, M, C)``: log of the mean of ``exp(-d^2 / T)`` over the class's sequences at each view."""
        x = check_score_rows("outcomes", outcomes, self.n_dims)  # NaN would give NaN
        z = -self.squared_distances(x) / self.temperature
        out = np.empty((len(z), self.n_views, self.n_classes))
        for c in range(self.n_classes):  # C small reductions over the class's sequences
            out[:, :, c] = logsumexp(z[:, self.template_class == c, :], axis=1)
        return out - self._log_count  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False)
class TemplateFit:
    """:func:`fit_templates`' result.

    Attributes
    ----------
    templates : PoseTemplates
    samples : ndarray of shape (M, C, S, D)
        Outcome samples: held-out training images of each class at the training views on
        either side of each planning view.
    sample_log_lik : ndarray of shape (M, C, S, M, C)
        Their held-out log-likelihoods (``SoftScoreModel(..., sample_log_lik=...)``).
    cv_log_lik : ndarray of shape (n_heldout, M, C)
        Held-out log-likelihoods of every training image at every view and class (fitted
        ``T``); its own view is ``cv_view``.
    cv_label, cv_view : ndarray of int, shape (n_heldout,)
    cv_group : ndarray of str, shape (n_heldout,)
        Sequence of each held-out image (for :func:`~activeclass.models.softscore.fit_tau`).
    """

    templates: PoseTemplates
    samples: NDArray[np.float64]
    sample_log_lik: NDArray[np.float64]
    cv_log_lik: NDArray[np.float64]
    cv_label: NDArray[np.intp]
    cv_view: NDArray[np.intp]
    cv_group: NDArray[np.str_]


def gap_shrink(grid: NDArray[np.float64]) -> float:
    """How much smaller the interpolation residual is at the test gap than in cross-validation.

    With ``R(g)`` the mean squared residual of an image against the midpoint of references
    ``g`` half-spacings away on either side, the cross-validation measures ``R(2)`` (neighbours
    at one spacing) and ``R(4)`` (two spacings). Linear interpolation of a smooth appearance
    curve errs by ``O(g^2)``, so with independent frame noise ``R(g) = n + a g^4``, and the test
    gap's ``R(1) = n + a`` follows from the two. Returns
    ``R(1) / R(2)`` in ``(0, 1]`` (1 when ``R(4) <= R(2)`` or fewer than 5 views).
    """
    m = grid.shape[1]
    if m < 5:
        return 1.0

    def r(step: int) -> float:
        mid = 0.5 * (np.roll(grid, step, axis=1) + np.roll(grid, -step, axis=1))
        return float(((grid - mid) ** 2).sum(axis=2).mean())

    r2, r4 = r(1), r(2)
    a = max((r4 - r2) / 240.0, 0.0)
    noise = max(r2 - 16.0 * a, 0.0)
    return float(min(1.0, max((noise + a) / r2, 1e-3))) if r2 > 0 else 1.0


def fit_templates(
    grid: NDArray[np.float64],
    grid_class: NDArray[np.intp],
    *,
    n_classes: int,
    offset: float = 0.5,
    n_samples: int = 16,
    rng: np.random.Generator,
    names: tuple[str, ...] | None = None,
    gap_correction: bool = True,
) -> TemplateFit:
    """Fit the temperature by leave-one-view-out interpolation and draw outcome samples.

    Parameters
    ----------
    grid : ndarray of shape (Q, M, D)
        From :func:`sequence_grid`; needs ``M >= 3``.
    grid_class : ndarray of int, shape (Q,)
    n_classes : int
    offset : float, default 0.5
        Where the planning views sit between training views.
    n_samples : int, default 16
        Samples per (view, class).
    rng : numpy.random.Generator
        Draws the outcome samples among the held-out images.
    names : tuple of str, optional
        Sequence names (the groups of ``cv_group``).
    gap_correction : bool, default True
        Carry the temperature from the cross-validation's gap (references one spacing either
        side) to the test gap (half a spacing either side) by :func:`gap_shrink`;
        ``cv_log_lik`` and ``sample_log_lik`` stay at the cross-validation's temperature.
    """
    from scipy.optimize import minimize_scalar

    q_n, m, _ = grid.shape
    if m < 3:
        raise InvalidProblem(f"templates: need at least 3 training views per turn, got {m}")
    mid = 0.5 * (np.roll(grid, 1, axis=1) + np.roll(grid, -1, axis=1))  # (Q, M, D)
    # held-out image (q, k) against every sequence's midpoint template at every view k'
    flat_x = grid.reshape(q_n * m, -1)
    flat_t = mid.reshape(q_n * m, -1)
    d2_all = np.clip(
        (flat_x**2).sum(1)[:, None] + (flat_t**2).sum(1)[None, :] - 2.0 * flat_x @ flat_t.T,
        0.0,
        None,
    ).reshape(q_n * m, q_n, m)  # (held-out image, reference sequence, view)
    own = np.tile(np.arange(m), q_n)
    held_q = np.repeat(np.arange(q_n), m)
    # the own sequence's midpoints at k - 1 and k + 1 contain the held-out image itself
    for step in (-1, 1):
        d2_all[np.arange(q_n * m), held_q, (own + step) % m] = np.inf
    d2 = d2_all[np.arange(q_n * m), :, own]  # (held-out, reference sequence) at its own view
    label = np.repeat(grid_class, m)
    log_n = np.log(np.maximum(np.bincount(grid_class, minlength=n_classes), 1))
    scale = float(np.median(d2[np.isfinite(d2)])) or 1.0

    def class_ll(t: float, d: NDArray[np.float64]) -> NDArray[np.float64]:
        z = -d / t
        out = np.stack([logsumexp(z[:, grid_class == c], axis=1) for c in range(n_classes)], -1)
        return out - log_n

    rows = np.arange(len(label))

    def nll(log_t: float) -> float:
        return float(
            -np.mean(log_softmax(class_ll(scale * np.exp(log_t), d2), axis=1)[rows, label])
        )

    res = minimize_scalar(nll, bounds=(np.log(1e-4), np.log(1e3)), method="bounded")
    temp_cv = scale * float(np.exp(res.x))
    shrink = gap_shrink(grid) if gap_correction else 1.0
    temp = temp_cv * shrink
    tpl = PoseTemplates.from_grid(
        grid, grid_class, n_classes=n_classes, temperature=temp, offset=offset
    )
    cv_all = class_ll(temp_cv, d2_all)  # (Q*M, M, C): held-out rows at every view
    # samples at (v, c): the held-out images of class c at the training views on either side of
    # v (v and v + 1; a planning view sits between them), with their held-out log-likelihoods:
    # under a hypothesis showing view v' the image is scored at its own view shifted by v' - v
    samples = np.empty((m, n_classes, n_samples, grid.shape[2]))
    sample_ll = np.empty((m, n_classes, n_samples, m, n_classes))
    flat_idx = np.arange(q_n * m).reshape(q_n, m)
    shift = np.arange(m)
    for c in range(n_classes):
        qs = np.flatnonzero(grid_class == c)
        for v in range(m):
            side = [v, (v + 1) % m] if offset > 0 else [v]
            pool = flat_idx[qs][:, side].ravel()
            pick = pool[rng.integers(len(pool), size=n_samples)]
            own_k = pick % m
            samples[v, c] = flat_x[pick]
            cols = (own_k[:, None] + shift[None, :] - v) % m  # (S, M): view v' -> CV view
            sample_ll[v, c] = cv_all[pick[:, None], cols, :]
    seq_names = np.asarray(names if names is not None else [str(i) for i in range(q_n)])
    return TemplateFit(
        tpl,
        samples,
        sample_ll,
        cv_all,
        label.astype(np.intp),
        np.tile(np.arange(m), q_n).astype(np.intp),
        np.repeat(seq_names, m),
    )
