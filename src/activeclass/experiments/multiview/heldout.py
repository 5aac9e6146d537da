"""The test geometry rebuilt from training images: held-out instances the planner can replay.

A test instance of the ``sparse`` split is one test sequence seen at every view bin, each frame
midway between two training viewpoints, scored by a model fitted on every training image. The
same can be built from the training images alone, from the folds every candidate already
holds out (:class:`~activeclass.experiments.multiview.candidates.Candidate`'s ``cv_ll``): in
every training sequence the training views alternate between two folds, and the row of a
training image is its log-likelihood under the model of the *other* fold. So an image at
training view ``m`` is seen between the other fold's views ``m - 1`` and ``m + 1``: **an
interpolation, midway, as a test frame is -- at twice the test frames' angular gap** (one
training spacing to each neighbour instead of half of one; no frame at the test gap exists
among the training images). The gap is the one thing this geometry gets wrong, in the
pessimistic direction; :mod:`~activeclass.experiments.multiview.selection` reports what it does
to each candidate (held-out against test calibration and accuracy).

:func:`heldout_instances` groups the held-out rows into instances (one training sequence at
every view), and :class:`HeldOutRows` is the candidate's own model with one change: an outcome
is the index of a held-out row, and the belief update reads that row. Planning (information
gain, expected loss) is the candidate's model, untouched, so a replay of these instances is a
replay of the test instances with the held-out rows in place of the test images' rows
(:func:`heldout_problems`). The replay runs in either pose setting: with unknown pose the
planner is the candidate's unknown-pose model (hypotheses class x start view) and each
held-out episode starts at a random view of its training sequence, as a test episode does
(``--select-pose run`` chooses an unknown-pose run's model so).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

import activeclass as ac
from activeclass.errors import InvalidProblem

__all__ = [
    "HeldOutInstances",
    "HeldOutRows",
    "heldout_instances",
    "heldout_problems",
    "heldout_replay",
]

#: The pose settings a held-out replay runs in (those of the benchmark's runs).
_POSES = ("known", "unknown")


class HeldOutRows:
    """An observation model whose outcomes index fixed log-likelihood rows.

    Parameters
    ----------
    model : ObservationModel
        The candidate's planning model for ``pose``: ``N = C`` hypotheses with known pose,
        ``N = C * M`` (``h = c * M + s``, class ``c`` first seen at view ``s``) with unknown
        pose. It plans (``information_gain``, ``class_information_gain`` when it has one,
        ``expected_loss_after``).
    rows : array-like of shape (R, M, C)
        Held-out log-likelihood rows at the absolute views: outcome ``i`` at view ``m``
        updates a known-pose belief by ``rows[i, m]``; with unknown pose, outcome ``i`` seen
        after rotation ``r`` updates hypothesis ``(c, s)`` by ``rows[i, (s + r) % M, c]``,
        as the unknown-pose model reads an outcome.
    pose : {"known", "unknown"}, default "known"

    Notes
    -----
    The planner's information gain is the model's own: what it expects a view to show. Only
    the update reads the rows, as a replay of test images reads their rows. Planners that draw
    outcomes from the model (``sample``) would mix the model's outcomes with row indices, so
    ``sample`` is refused.
    """

    enumerable = False
    n_outcomes = 0
    outcome_shape: tuple[int, ...] = ()

    def __init__(self, model: Any, rows: ArrayLike, *, pose: str = "known") -> None:
        if pose not in _POSES:
            raise InvalidProblem(f"pose: expected 'known' or 'unknown', got {pose!r}")
        r = np.asarray(rows, dtype=np.float64)
        m, n = int(model.n_views), int(model.n_hypotheses)
        if pose == "unknown" and n % m:
            raise InvalidProblem(
                f"model: an unknown-pose model has n_classes * n_views hypotheses; got {n} "
                f"for {m} views"
            )
        c = n if pose == "known" else n // m
        if r.ndim != 3 or r.shape[1:] != (m, c) or len(r) < 1:
            raise InvalidProblem(f"rows: expected shape (R >= 1, {m}, {c}), got {r.shape}")
        if np.isnan(r).any() or np.isposinf(r).any():
            raise InvalidProblem("rows: contains NaN or +inf")
        self._model = model
        self._rows = r
        self._rows.setflags(write=False)
        self._pose = pose
        gain = getattr(model, "class_information_gain", None)
        if gain is not None:  # planners ask for it only where the model has it
            self.class_information_gain = gain

    @property
    def pose(self) -> str:
        """``known`` or ``unknown``."""
        return self._pose

    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N`` (the model's)."""
        return int(self._model.n_hypotheses)

    @property
    def n_views(self) -> int:
        """Number of views ``M``."""
        return int(self._model.n_views)

    @property
    def n_rows(self) -> int:
        """Number of rows ``R`` (the outcomes ``0 .. R - 1``)."""
        return len(self._rows)

    def check_outcomes(self, name: str, outcomes: Any, n: int) -> NDArray[np.intp]:
        """Row indices: one integer for all ``n``, or ``n`` of them, in ``[0, R)``."""
        o = np.asarray(outcomes)
        if o.dtype.kind not in "iu":
            raise InvalidProblem(f"{name}: expected integer row indices, got dtype {o.dtype}")
        o = np.broadcast_to(o.astype(np.intp), (n,)) if o.ndim == 0 else o.astype(np.intp)
        if o.shape != (n,):
            raise InvalidProblem(f"{name}: expected {n} row indices, got shape {o.shape}")
        bad = (o < 0) | (o >= len(self._rows))
        if bad.any():
            i = int(np.argmax(bad))
            raise InvalidProblem(f"{name}[{i}] = {o[i]}: expected a row in [0, {len(self._rows)})")
        return o

    def log_likelihood(self, views: NDArray[np.intp], outcomes: Any) -> NDArray[np.float64]:
        """``(B, N)``: row ``outcomes[b]`` at view ``views[b]`` (with unknown pose, at the
        absolute view ``(s + views[b]) % M`` of every start ``s``)."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        o = np.asarray(outcomes, dtype=np.intp).reshape(-1)
        if self._pose == "known":
            return np.asarray(self._rows[o, v])
        m = self._rows.shape[1]
        absolute = (v[:, None] + np.arange(m)[None, :]) % m  # (B, s)
        g = self._rows[o[:, None], absolute]  # (B, s, C)
        return np.ascontiguousarray(g.transpose(0, 2, 1)).reshape(len(v), -1)  # h = c * M + s

    def sample(self, views: NDArray[np.intp], hypotheses: NDArray[np.intp], *, rng: Any) -> Any:
        """Refused: the outcomes are recorded rows, not draws (see the class notes)."""
        raise InvalidProblem(
            "HeldOutRows.sample: a held-out replay has recorded rows, not a sampler; policies "
            "that draw outcomes from the model do not run on it"
        )

    def information_gain(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """The model's ``I(H; O_m | b)``."""
        return np.asarray(self._model.information_gain(probs))

    def expected_loss_after(
        self, probs: NDArray[np.float64], loss: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The model's expected Bayes risk after each view."""
        return np.asarray(self._model.expected_loss_after(probs, loss))


@dataclass(frozen=True)
class HeldOutInstances:
    """Training sequences seen at every view through held-out rows.

    Attributes
    ----------
    rows : ndarray of int, shape (I, M)
        The held-out row of each instance at each view (an index into ``cv_ll``).
    label : ndarray of int, shape (I,)
    group : ndarray of str, shape (I,)
        The training sequence (the cluster of every standard error).
    n_left_out : int
        Sequences left out for lacking a row at some view.
    """

    rows: NDArray[np.intp]
    label: NDArray[np.intp]
    group: NDArray[np.str_]
    n_left_out: int


def heldout_instances(
    label: NDArray[np.intp], view: NDArray[np.intp], group: NDArray[Any], n_views: int
) -> HeldOutInstances:
    """One instance per training sequence with a held-out row at every view (its first row
    there when it has several).

    Parameters
    ----------
    label, view : ndarray of int, shape (R,)
        Class and view of each held-out row (a candidate's ``cv_label``, ``cv_view``).
    group : ndarray, shape (R,)
        Sequence of each row (``cv_group``).
    n_views : int

    Raises
    ------
    InvalidProblem
        When no sequence has a row at every view.
    """
    g = np.asarray(group).astype(str)
    names, inv = np.unique(g, return_inverse=True)
    key = inv * n_views + np.asarray(view, dtype=np.intp)
    _, first = np.unique(key, return_index=True)  # the first row of each (sequence, view)
    grid = np.full((len(names), n_views), -1, dtype=np.intp)
    grid.flat[key[first]] = first
    full = (grid >= 0).all(axis=1)
    if not full.any():
        raise InvalidProblem(
            f"held-out instances: no training sequence has a held-out row at all {n_views} views"
        )
    rows = grid[full]
    return HeldOutInstances(
        rows=rows,
        label=np.asarray(label, dtype=np.intp)[rows[:, 0]],
        group=names[full],
        n_left_out=int((~full).sum()),
    )


def heldout_problems(
    planners: list[ac.Problem], rows: NDArray[np.float64], pose: str = "known"
) -> list[ac.Problem]:
    """The candidate's planning problems for ``pose`` (:func:`~.replay.problems`: one per
    start view with known pose, one with unknown pose) with their model replaced by
    :class:`HeldOutRows` of ``rows``: the same views, costs, hypotheses and classes."""
    out = []
    for p in planners:
        out.append(
            ac.Problem(
                HeldOutRows(p.model, rows, pose=pose),
                costs=p.travel_costs,
                start_costs=p.start_costs,
                hypotheses=list(p.hypotheses),
                views=list(p.views),
                classes=p.classes,
                class_names=list(p.class_names) if p.has_classes else None,
            )
        )
    return out


def heldout_replay(
    cand: Any,
    classes: tuple[str, ...],
    view_deg: NDArray[np.float64],
    *,
    setting: str = "known",
    policies: tuple[str, ...] = ("random", "ig-adaptive"),
    n_episodes: int,
    n_views: int,
    seed: int,
) -> tuple[pd.DataFrame, HeldOutInstances]:
    """``policies`` replayed on the candidate's held-out training instances in ``setting``.

    The planner is the candidate's model for ``setting`` (:func:`~.replay.problems`, wrapped
    by :class:`HeldOutRows`); the outcomes are its held-out rows (``cand.cv_ll``), grouped by
    :func:`heldout_instances`, and with unknown pose every episode starts at a random view of
    its instance, as a test episode does. The episode plan comes from ``seed`` alone. Returns
    the episodes (the columns of :func:`~.replay.replay_policies`, with ``sequence`` the
    training sequence and ``replicate`` 0) and the instances.

    Raises
    ------
    InvalidProblem
        No training sequence has a held-out row at every view, or no policy could run.
    """
    from activeclass.experiments.multiview.replay import RunLog, problems, replay_policies
    from activeclass.policies.registry import spec

    if setting not in _POSES:
        raise InvalidProblem(f"setting: expected 'known' or 'unknown', got {setting!r}")
    inst = heldout_instances(cand.cv_label, cand.cv_view, cand.cv_group, len(view_deg))
    probs = heldout_problems(problems(cand, setting, classes, view_deg), cand.cv_ll, setting)
    log = RunLog()
    df = replay_policies(
        [spec(p) for p in policies],
        probs,
        inst.rows,
        inst.label,
        setting=setting,
        n_episodes=n_episodes,
        n_views=n_views,
        seed=seed,
        rng=np.random.default_rng(np.random.SeedSequence([seed, 23])),
        log=log,
    )
    if log.skipped:
        raise InvalidProblem(f"held-out replay: {log.skipped}")
    df["sequence"] = inst.group[df["instance"].to_numpy()]
    df["replicate"] = 0
    return df, inst
