"""Soft-score observation models: the outcome of a view is a classifier's score vector.

A hard label (the class a classifier names) throws away how sure the classifier was; a view
whose classifier is confident and right is worth more than one where it hesitates. Here the
outcome of a view is the whole score vector ``o`` (log-probabilities from ``predict_proba`` or
the margins of ``decision_function`` of any scikit-learn classifier), and the model has two
parts:

*likelihood*
    A :class:`ScoreLikelihood` gives ``log p(o | class c, view m)`` up to a term that depends on
    ``o`` alone (it cancels in Bayes' rule and in the information gain).
    :class:`PosteriorRatio` is the estimator for a classifier's scores (see its docstring for
    the choice); :class:`activeclass.models.templates.PoseTemplates` is a pose-aware one.
*outcome samples*
    ``samples[m, c, s]``: ``S`` score vectors representative of what class ``c`` shows at view
    ``m`` -- held-out cross-validation scores of that class at that view, never the training
    fit's own scores. They carry the per-view information: a view where class ``c``'s held-out
    scores are confident and right gains more.

:class:`SoftScoreModel` joins them into an :class:`~activeclass.ObservationModel`, so every
policy, :func:`activeclass.evaluate`, the environment and sweeps use it unchanged. Information
gain is a Monte Carlo estimate stratified by hypothesis,

.. math:: I(H; O_m \\mid b) = \\mathbb{H}(b) - \\sum_h b(h)\\, \\frac{1}{S}\\sum_s
          \\mathbb{H}\\big(b(\\cdot \\mid o_{m,h,s})\\big),

over the stored samples (deterministic) or a seeded resample of them with a standard error
(:meth:`SoftScoreModel.information_gain_with_se`).

Two corrections for real data:

*temperature* ``T``
    :func:`fit_temperature` scales scores ``o / T`` to minimize the held-out log-loss; fit it on
    folds whose held-out views sit between the fold's training views as test views sit between
    the training views (the multi-view benchmark's alternate-yaw folds).
*tempering exponent* ``tau``
    Views of one object are not conditionally independent given the class: its errors repeat
    across views (a mirror-symmetric object confuses the same way at 0 and 180 degrees). Fusing
    ``k`` views as if independent multiplies ``k`` likelihoods and over-counts evidence; raising
    each likelihood to ``tau <= 1`` discounts it. :func:`fit_tau` chooses ``tau`` by the
    held-out log-loss of the fused posterior of several views of one sequence; ``tau = 1`` is the
    untempered model.

*One model, not two*
    That estimate is a mutual information only when the samples are draws from the
    likelihood that scores them. :class:`SoftScoreModel` pairs held-out samples with a
    likelihood fitted separately (:class:`PosteriorRatio` is the same at every view, while
    the samples are view-specific), so its "gain" can be negative or put the class above the
    joint (see :class:`SoftScoreModel`). :class:`EmpiricalScoreModel` is the self-consistent
    alternative: the outcomes the planner averages over are the held-out score vectors
    themselves, as a discrete measure whose weights under each (class, view) are the
    likelihood's own, so every objective is an exact expectation under the model that
    updates the belief.

scikit-learn is needed only by :func:`classifier_scores`' callers (any object with
``predict_proba`` or ``decision_function`` works).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._classes import class_groups
from activeclass._validation import as_float_array
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.models._mctable import (
    PoseTable,
    TableProducts,
    reduce_terms,
    shifted_exp,
    stratified,
)
from activeclass.models.feature import MonteCarloEstimate
from activeclass.models.scorelik import (
    PosteriorRatio,
    ScoreKDE,
    ScoreKDEFit,
    ScoreLikelihood,
    _check_scores,
    _indices,
    classifier_scores,
    cluster_se,
    fit_score_kde,
    fit_tau,
    fit_temperature,
)
from activeclass.observation import check_table_size, neg_xlogx

__all__ = [
    "PosteriorRatio",
    "ScoreKDE",
    "ScoreKDEFit",
    "ScoreLikelihood",
    "ScoreModel",
    "SoftScoreModel",
    "classifier_scores",
    "cluster_se",
    "fit_score_kde",
    "fit_tau",
    "fit_temperature",
]


class ScoreModel:
    """What the score models (:class:`SoftScoreModel`, :class:`EmpiricalScoreModel`) share:
    ``M`` views, ``C`` classes, the hypotheses the classes (known pose) or ``h = c * M + s``
    (unknown pose), continuous outcome vectors of length ``D``. Not constructed itself."""

    _lik: ScoreLikelihood
    _m: int
    _c: int
    _n: int
    _tau: float
    _pose: str

    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N``: the classes, or class x start view with unknown pose."""
        return self._n

    @property
    def n_views(self) -> int:
        """Number of views ``M``."""
        return self._m

    @property
    def n_outcomes(self) -> int:
        """0: outcomes are continuous vectors (:attr:`enumerable` is ``False``)."""
        return 0

    @property
    def enumerable(self) -> bool:
        """``False``: outcomes are continuous vectors (a score model's planning outcomes, its
        samples or atoms, are not a list of every outcome)."""
        return False

    @property
    def outcome_shape(self) -> tuple[int, ...]:
        """``(D,)``: one score (or descriptor) vector."""
        return (int(self._lik.n_dims),)

    @property
    def n_classes(self) -> int:
        """Number of classes ``C``."""
        return self._c

    @property
    def tau(self) -> float:
        """The tempering exponent on the log-likelihood."""
        return self._tau

    @property
    def pose(self) -> str:
        """``"known"`` or ``"unknown"``."""
        return self._pose

    def class_of(self, hypotheses: ArrayLike) -> NDArray[np.intp]:
        """Class index of each hypothesis."""
        h = np.asarray(hypotheses, dtype=np.intp)
        return h // self._m if self._pose == "unknown" else h

    @property
    def classes(self) -> NDArray[np.intp]:
        """``(N,)`` class of every hypothesis: what ``Problem(model, classes=...)`` takes (with
        unknown pose, ``h = c * M + s`` belongs to class ``c``)."""
        return self.class_of(np.arange(self._n))


class SoftScoreModel(ScoreModel):
    """An :class:`~activeclass.ObservationModel` whose outcomes are score vectors.

    Parameters
    ----------
    likelihood : ScoreLikelihood
        ``log p(o | c, m)`` (see the module docstring).
    samples : array-like of shape (n_views, n_classes, S, D)
        Outcome samples per (view, class), e.g. held-out cross-validation scores.
    tau : float, default 1
        Tempering exponent on the likelihood, in ``(0, 1]`` usually (``fit_tau``).
    pose : {"known", "unknown"}, default "known"
        ``known``: hypotheses are the ``C`` classes and views absolute. ``unknown``:
        hypotheses are ``h = c * M + s`` (class ``c`` first seen at view ``s``) and view ``r``
        is a rotation by ``r`` bins from the first look, showing view ``(s + r) mod M``.
    sample_log_lik : array-like of shape (n_views, n_classes, S, n_views, n_classes), optional
        ``log p(sample (m, c, s) | view, class)`` (untempered) when the samples' likelihoods
        should not come from ``likelihood`` itself: the held-out log-likelihoods of
        cross-validation, where a sample was scored by a model that never saw it. Default:
        ``likelihood.log_likelihood_all(samples)``.

    Notes
    -----
    Shapes: ``M`` views, ``N`` hypotheses (``C`` or ``C * M``), ``S`` samples per stratum.
    The Monte Carlo table ``log p(o_{m,h,s} | h', m)`` of shape ``(M, N, N, S)`` is built once
    with known pose; with unknown pose only its ``(M, C, S, M, C)`` generator is kept (``M``
    times smaller; :attr:`mc_table` builds the table on first use).

    The estimate ``H(b) - sum_h b(h) mean_s H(b(. | o_{m,h,s}))`` is a mutual information only
    if the samples ``o_{m,h,s}`` are draws from the likelihood ``p(o | h, m)`` that forms the
    posteriors: then the posteriors average back to the belief (a martingale), and by
    concavity of the entropy the gain is ``>= 0``, and ``I(C; O) <= I(H; O)``. Held-out scores
    scored by :class:`PosteriorRatio` break both: that likelihood is the same at every view,
    while the samples of each view are what the classifier showed there, so the samples are
    not draws from it. Their posteriors need not average to the belief, the "gain" can be
    negative (clipped to 0 by :func:`activeclass.information_gain`), and the class gain can
    exceed the joint gain (measured on one unknown-pose belief: joint -0.149, class +0.204);
    views are then ranked partly by this inconsistency. ``sample_log_lik`` (held-out
    log-likelihoods of the samples) narrows the gap but does not close it: the samples still
    are not draws from the fitted density. :class:`EmpiricalScoreModel` is the
    self-consistent model.
    """

    def __init__(
        self,
        likelihood: ScoreLikelihood,
        samples: ArrayLike,
        *,
        tau: float = 1.0,
        pose: str = "known",
        sample_log_lik: ArrayLike | None = None,
    ) -> None:
        _check_model_args(likelihood, tau, pose)
        smp = _check_scores("samples", samples, ndim=4)
        m, c = likelihood.n_views, likelihood.n_classes
        if smp.shape[:2] != (m, c) or smp.shape[3] != likelihood.n_dims or smp.shape[2] < 1:
            raise InvalidProblem(
                f"samples: expected shape ({m}, {c}, S >= 1, {likelihood.n_dims}), got {smp.shape}"
            )
        self._lik = likelihood
        self._samples = smp
        self._samples.setflags(write=False)
        self._tau = float(tau)
        self._pose = pose
        self._m, self._c = m, c
        self._n = c * m if pose == "unknown" else c
        s = smp.shape[2]
        check_table_size("samples", (m, c, s, m, c), "the samples' log-likelihoods")
        if pose == "known":  # the (M, C, C, S) table is built once; unknown pose keeps its
            # (M, C, S, M, C) generator (PoseTable), 1/M of the (M, N, N, S) table
            check_table_size(f"pose={pose!r}", (m, c, c, s), "the Monte Carlo table")
        if sample_log_lik is None:
            flat = smp.reshape(m * c * s, -1)
            raw = np.concatenate(
                [
                    self._lik.log_likelihood_all(flat[i : i + 4096])
                    for i in range(0, len(flat), 4096)
                ]
            ).reshape(m, c, s, m, c)
        else:
            raw = as_float_array("sample_log_lik", sample_log_lik, ndim=5)
            if raw.shape != (m, c, s, m, c):
                raise InvalidProblem(
                    f"sample_log_lik: expected shape {(m, c, s, m, c)}, got {raw.shape}"
                )
            if np.isnan(raw).any():
                raise InvalidProblem("sample_log_lik: contains NaN")
        self._sample_ll = raw
        all_ll = self._tau * raw  # [view of sample, class of sample, s, view, class]
        self._pose_table: PoseTable | None = None
        self._table: NDArray[np.float64] | None = None
        self._products: TableProducts | None = None
        if pose == "known":
            jj = np.arange(s)[None, None, None, :]
            v = np.arange(m)[:, None, None, None]
            cc = np.arange(c)
            # table[j, h', h, s] = log p(o_{j,h,s} | h', j)
            table = all_ll[v, cc[None, None, :, None], jj, v, cc[None, :, None, None]]
            self._table = np.ascontiguousarray(table)
            self._table.setflags(write=False)
        else:
            self._pose_table = PoseTable(all_ll)

    # -- shape (the rest in ScoreModel) ----------------------------------------------
    @property
    def n_samples(self) -> int:
        """Stored outcome samples ``S`` per (view, class)."""
        return int(self._samples.shape[2])

    @property
    def mc_table(self) -> NDArray[np.float64]:
        """Read-only ``(M, N, N, S)`` table ``log p(o_{m,h,s} | h', m)`` (tempered). With
        unknown pose it is built on first use (``M`` times the model's own numbers; the
        objectives never need it whole, see ``activeclass.models._mctable``).

        Raises
        ------
        LimitExceeded
            The table would exceed :data:`~activeclass.observation.MAX_TABLE_ELEMENTS`.
        """
        if self._table is None:
            assert self._pose_table is not None  # internal: unknown pose keeps its generator
            table = self._pose_table.full()
            table.setflags(write=False)
            self._table = table
        return self._table

    def _known_products(self) -> TableProducts | None:
        """The known-pose table's products (:class:`TableProducts`), built on first use;
        None with unknown pose, or for a table over ``_KNOWN_PRODUCTS_MAX`` elements (the
        products hold two more of its size)."""
        if self._table is None or self._pose_table is not None:
            return None
        if self._table.size > _KNOWN_PRODUCTS_MAX:
            return None
        if self._products is None:  # a race builds it twice, the same numbers
            self._products = TableProducts(self._table)
        return self._products

    def with_tau(self, tau: float) -> SoftScoreModel:
        """The same model with another tempering exponent."""
        return SoftScoreModel(
            self._lik, self._samples, tau=tau, pose=self._pose, sample_log_lik=self._sample_ll
        )

    def with_pose(self, pose: str) -> SoftScoreModel:
        """The same model for the other pose setting."""
        return SoftScoreModel(
            self._lik, self._samples, tau=self._tau, pose=pose, sample_log_lik=self._sample_ll
        )

    def loss(self) -> NDArray[np.float64]:
        """0/1 loss on the class, ``(C, N)``: the decision is the class, not the pose."""
        return 1.0 - np.eye(self._c)[:, self.class_of(np.arange(self._n))]

    def __repr__(self) -> str:
        return (
            f"SoftScoreModel(n_views={self._m}, n_classes={self._c}, pose={self._pose!r}, "
            f"n_samples={self.n_samples}, tau={self._tau:g})"
        )

    # -- protocol ----------------------------------------------------------------------------
    def check_outcomes(self, name: str, outcomes: Any, n: int) -> NDArray[np.float64]:
        """Score vectors of shape ``(D,)`` (one for all ``n``) or ``(n, D)``, finite."""
        return _check_vectors(name, outcomes, n, self._lik.n_dims)

    def log_likelihood(self, views: NDArray[np.intp], outcomes: Any) -> NDArray[np.float64]:
        """``(B, N)`` tempered ``log p(o_b | h, view_b)`` of score vectors ``outcomes`` ``(B, D)``."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        o = np.asarray(outcomes, dtype=np.float64).reshape(len(v), -1)
        return _pose_rows(self._tau * self._lik.log_likelihood_all(o), v, self._pose)

    def sample(
        self, views: NDArray[np.intp], hypotheses: NDArray[np.intp], *, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Score vectors ``views.shape + (D,)``: one stored sample of the (view, class) of each hypothesis, drawn with ``rng``."""
        v = np.asarray(views, dtype=np.intp)
        h = np.asarray(hypotheses, dtype=np.intp)
        if self._pose == "known":
            absv, c = v, h
        else:
            absv, c = (h % self._m + v) % self._m, h // self._m
        j = rng.integers(self.n_samples, size=v.shape)
        return self._samples[absv, c, j]

    def sample_log_likelihood(
        self,
        views: NDArray[np.intp],
        hypotheses: NDArray[np.intp],
        *,
        rng: np.random.Generator,
        columns: NDArray[np.intp] | None = None,
    ) -> NDArray[np.float64]:
        """``(B, N)`` tempered log-likelihood rows of one stored sample drawn per (view,
        hypothesis) pair: rows of :attr:`mc_table`, the outcomes and likelihoods the planning
        objectives average over (what :class:`~activeclass.policies.EC2` draws). With
        ``columns`` (hypothesis indices ``(K,)``, e.g. a belief's support) only those,
        ``(B, K)``: the same numbers and the same draws."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        h = np.asarray(hypotheses, dtype=np.intp).reshape(-1)
        j = rng.integers(self.n_samples, size=v.shape)
        if self._pose_table is not None:
            return self._pose_table.rows(v, h, j, columns)
        assert self._table is not None
        if columns is not None:
            col = np.asarray(columns, dtype=np.intp)[None, :]
            return np.asarray(self._table[v[:, None], col, h[:, None], j[:, None]])
        return np.asarray(self._table[v, :, h, j])

    def information_gain(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Monte Carlo ``I(H; O_m | b)`` over all stored samples, ``(M,)`` or ``(B, M)``."""
        return self._objective(probs, None)[0]

    def class_information_gain(
        self, probs: NDArray[np.float64], classes: ArrayLike
    ) -> NDArray[np.float64]:
        """Monte Carlo ``I(C; O_m | b)`` over all stored samples for the partition ``classes``
        ``(N,)``: ``H(b_C) - sum_h b(h) mean_s H(b_C(. | o_{m,h,s}))``, ``(M,)`` or ``(B, M)``.

        The samples are those of :meth:`information_gain` (common random numbers), so the two
        differ by the within-class term only.
        """
        cls = np.asarray(classes, dtype=np.intp)
        return self._objective(probs, None, classes=cls)[0]

    def expected_loss_after(
        self, probs: NDArray[np.float64], loss: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Monte Carlo expected Bayes risk after each view under ``loss`` ``(D, N)``, ``(M,)`` or ``(B, M)``."""
        return self._objective(probs, np.asarray(loss, dtype=np.float64))[0]

    def information_gain_with_se(
        self,
        probs: ArrayLike,
        *,
        n_samples: int | None = None,
        rng: np.random.Generator | None = None,
        classes: ArrayLike | None = None,
    ) -> MonteCarloEstimate:
        """Information gain with its Monte Carlo standard error.

        Parameters
        ----------
        probs : array-like of shape (N,) or (B, N)
        n_samples : int, optional
            Samples per stratum drawn (with replacement) from the stored ones with ``rng``;
            default all stored samples (then ``rng`` is ignored and ``value`` equals
            :meth:`information_gain`).
        rng : numpy.random.Generator, optional
        classes : array-like of int, shape (N,), optional
            Estimate ``I(C; O_m | b)`` about this partition (:meth:`class_information_gain`)
            instead of the joint ``I(H; O_m | b)``.
        """
        p = as_float_array("probs", probs, ndim=(1, 2))
        if p.shape[-1] != self._n:
            raise InvalidProblem(f"probs: expected {self._n} hypotheses, got shape {p.shape}")
        table = None
        s = self.n_samples
        if n_samples is not None:
            if rng is None:
                raise InvalidArgument("rng: required when n_samples is given")
            if int(n_samples) != n_samples or n_samples < 2:
                raise InvalidArgument(f"n_samples: expected an integer >= 2, got {n_samples!r}")
            s = int(n_samples)
            idx = rng.integers(self.n_samples, size=(self._m, 1, self._n, s))
            full = self.mc_table
            table = np.take_along_axis(full, np.broadcast_to(idx, (*full.shape[:3], s)), 3)
        cls = None
        if classes is not None:
            cls = np.asarray(classes, dtype=np.intp)
            if cls.shape != (self._n,):
                raise InvalidArgument(f"classes: expected shape ({self._n},), got {cls.shape}")
        value, se = self._objective(p, None, table, cls)
        return MonteCarloEstimate(value, se, np.zeros(self._m, dtype=bool), s)

    def stratum_information_gain(
        self,
        probs: ArrayLike,
        hypotheses: ArrayLike,
        classes: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """The gain of every view in one stratum: ``(B, M)``, for each belief ``probs[i]`` the
        mean over the stored samples ``o_{m,h,s}`` of hypothesis ``h = hypotheses[i]`` of
        ``H(b) - H(b(. | o_{m,h,s}))`` (about the partition ``classes`` ``(N,)`` when given).

        :meth:`information_gain` is the sum of these terms over the strata weighted by the
        belief, ``sum_h b(h) stratum(b, h)`` (there with the least likely ``1e-4`` of the
        mass pruned); one stratum costs ``M S N`` instead of ``M S K^2``. The offline set
        objective (:class:`~activeclass.setfunctions.SetGain`) averages it over sampled
        histories, each at the hypothesis it was drawn from.
        """
        p = as_float_array("probs", probs, ndim=(1, 2))
        single = p.ndim == 1
        p = p[None] if single else p
        if p.shape[-1] != self._n:
            raise InvalidProblem(f"probs: expected {self._n} hypotheses, got shape {p.shape}")
        h = _indices("hypotheses", hypotheses, self._n, "hypothesis").reshape(-1)
        if h.shape != (len(p),):
            raise InvalidArgument(
                f"hypotheses: expected one per belief ({len(p)}), got shape {h.shape}"
            )
        order: NDArray[np.intp] | None = None
        starts = np.zeros(0, dtype=np.intp)
        gen = self._pose_table
        if classes is not None:
            cls = np.asarray(classes, dtype=np.intp)
            if cls.shape != (self._n,):
                raise InvalidArgument(f"classes: expected shape ({self._n},), got {cls.shape}")
            if gen is not None and np.array_equal(cls, gen.classes):
                out_gen: NDArray[np.float64] = gen.stratum_gains(p, h, True)
                return out_gen[0] if single else out_gen
            order, starts = class_groups(cls)
        elif gen is not None:
            out_joint: NDArray[np.float64] = gen.stratum_gains(p, h, False)
            return out_joint[0] if single else out_joint
        known = self._known_products()
        if known is not None and (order is None or _is_identity(cls)):
            # known pose: the hypotheses are the classes, the gain about them the joint one
            out_known = known.stratum_terms(p, h)
            return out_known[0] if single else out_known
        m, s, n = self._m, self.n_samples, self._n
        out = np.empty((len(p), m))
        step = max(1, _STRATUM_CHUNK // (m * s * n))
        vj = np.arange(m * s)
        for i in range(0, len(p), step):
            pb, hb = p[i : i + step], h[i : i + step]
            k = len(pb)
            v, j = np.tile(vj // s, k), np.tile(vj % s, k)
            hh = np.repeat(hb, m * s)
            if self._pose_table is not None:
                rows = self._pose_table.rows(v, hh, j)
            else:
                assert self._table is not None  # internal: known pose builds its table
                rows = self._table[v, :, hh, j]
            with np.errstate(divide="ignore"):
                joint = rows.reshape(k, m, s, n) + np.log(pb)[:, None, None, :]
            ex, z = shifted_exp(joint, -1)
            if order is None:
                h_post = np.log(z) - (ex * joint).sum(axis=-1) / z
                h_prior = neg_xlogx(pb).sum(axis=-1)
            else:
                ec = np.add.reduceat(ex[..., order], starts, axis=-1)
                h_post = np.log(z) + neg_xlogx(ec).sum(axis=-1) / z
                h_prior = neg_xlogx(np.add.reduceat(pb[:, order], starts, axis=-1)).sum(axis=-1)
            out[i : i + step] = (h_prior[:, None, None] - h_post).mean(axis=2)
        return out[0] if single else out

    def _objective(
        self,
        probs: NDArray[np.float64],
        loss: NDArray[np.float64] | None,
        table: NDArray[Any] | None = None,
        classes: NDArray[np.intp] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Value and standard error per belief (identical beliefs computed once) over
        ``table`` (default the model's own, :attr:`mc_table`).

        The least likely hypotheses holding together at most ``_PRUNE`` of the belief's mass
        are dropped as strata and from the posterior (the rest renormalized): the gain changes
        by about that mass times ``log N``, and a sharp belief costs ``K**2`` instead of
        ``N**2``. With unknown pose the table is never built: the gain about the hypothesis of
        a belief holding at least ``_DENSE_SHARE`` of the hypotheses, the gain about the
        model's classes of a belief on ``K`` hypotheses in ``C'`` classes with ``C'^2 M + N <
        _CLASS_DENSE_FACTOR K^2``, and either for a belief whose table would exceed
        ``_DENSE_MIN`` elements, come from the generator's matrix products (:meth:`PoseTable.dense_terms`, all such beliefs in one
        product; equal to the table's to rounding, ``1e-12``); a sharper belief (or a loss,
        or another partition) reads its sub-table from the generator (the same numbers as the
        whole table).
        """
        single = probs.ndim == 1
        p = probs[None] if single else probs
        m = self._m
        value = np.empty((len(p), m))
        se = np.empty((len(p), m))
        uniq, inv = np.unique(p, axis=0, return_inverse=True)
        inv = inv.ravel()
        gen = self._pose_table if table is None else None
        full = self._table if table is None else table
        dense_ok = (
            gen is not None
            and loss is None
            and (classes is None or np.array_equal(classes, gen.classes))
        )
        # known pose: the model's own table by products (the hypotheses are the classes, so
        # the gain about them is the joint one)
        known = self._known_products() if table is None and loss is None and gen is None else None
        if known is not None and classes is not None and not _is_identity(classes):
            known = None
        known_dense: list[tuple[int, NDArray[np.float64]]] = []
        dense: list[tuple[int, NDArray[np.float64]]] = []
        for u, b in enumerate(uniq):
            order = np.argsort(b)[::-1]
            keep = int(np.searchsorted(np.cumsum(b[order]), 1.0 - _PRUNE * b.sum())) + 1
            sup = np.sort(order[: min(max(keep, 1), len(b))])
            wide = 2 * len(sup) > len(b)  # a copy would cost more than it saves: zero the rest
            k = len(b) if wide else len(sup)
            if classes is not None and gen is not None:
                # the class gain's products read the C' classes the belief holds:
                # ~C'^2 M^2 S terms and M N S to place them, against ~3x dearer K^2 M S
                held = len(np.unique(sup // m))
                big = held * held * m + len(b) < _CLASS_DENSE_FACTOR * len(sup) ** 2
            else:
                big = k >= _DENSE_SHARE * len(b)
            big = big or m * k * k * self.n_samples > _DENSE_MIN
            if dense_ok and big:
                bs = np.zeros_like(b)
                bs[sup] = b[sup] / b[sup].sum()
                dense.append((u, bs))
                continue
            if known is not None and k >= _DENSE_SHARE * len(b):
                bs = np.zeros_like(b)
                bs[sup] = b[sup] / b[sup].sum()
                known_dense.append((u, bs))
                continue
            if wide:
                bs = np.zeros_like(b)
                bs[sup] = b[sup] / b[sup].sum()
                if gen is None:
                    assert full is not None  # internal: known pose builds its table
                    v, e = stratified(full, bs, loss, classes)
                else:
                    every = np.arange(len(b), dtype=np.intp)
                    parts = [
                        stratified(gen.sub(every, np.array([r])), bs, loss, classes)
                        for r in range(m)
                    ]
                    v = np.concatenate([x[0] for x in parts])
                    e = np.concatenate([x[1] for x in parts])
            else:
                if gen is None:
                    assert full is not None
                    sub = full[:, sup[:, None], sup[None, :]]
                else:
                    sub = gen.sub(sup)
                lo = None if loss is None else loss[:, sup]
                cl = None if classes is None else classes[sup]
                v, e = stratified(sub, b[sup] / b[sup].sum(), lo, cl)
            value[inv == u] = v
            se[inv == u] = e
        if known_dense:
            assert known is not None
            bs_all = np.stack([bs for _, bs in known_dense])
            v_all, e_all = reduce_terms(known.terms(bs_all), bs_all)
            for i, (u, _) in enumerate(known_dense):
                value[inv == u] = v_all[i]
                se[inv == u] = e_all[i]
        if dense:
            assert gen is not None
            bs_all = np.stack([bs for _, bs in dense])
            v_all, e_all = reduce_terms(gen.dense_terms(bs_all, classes is not None), bs_all)
            for i, (u, _) in enumerate(dense):
                value[inv == u] = v_all[i]
                se[inv == u] = e_all[i]
        return (value[0], se[0]) if single else (value, se)


_PRUNE = 1e-4
#: Elements of a belief's ``(M, K, K, S)`` table above which an unknown-pose gain comes from
#: the generator's matrix products instead (measured at N = 1,200, M = 12, S = 8 on the
#: 2-core machine: the whole-table path 21 s a belief, the products 0.15-0.3 s, both loaded).
_DENSE_MIN = 1 << 24
#: Elements of a known-pose table up to which its gains of a belief holding at least
#: ``_DENSE_SHARE`` of the hypotheses come from :class:`TableProducts` (which keeps two more
#: arrays of the table's size): three products through BLAS where the table path takes an
#: exponential per element and belief.
_KNOWN_PRODUCTS_MAX = 1 << 24
#: Share of the hypotheses a belief's support must hold for its unknown-pose gains to come from
#: the matrix products whatever the size. The products cost ``M N^2 S`` per belief through BLAS,
#: the sub-table ``M K^2 S`` through gathers, 15-60 times dearer per element; measured per
#: belief on the 2-core machine (batches of 16, ``M = 12``, ``S = 8``), the two cost the same at
#: ``K = N/4`` (N = 60), ``N/6`` (N = 360) and ``N/8`` (N = 1,200) for the class gain, earlier
#: for the joint one, and a whole belief took 10x longer on the table at every N from 24 to 360.
_DENSE_SHARE = 0.25
#: The class gain of an unknown-pose belief on ``K`` hypotheses in ``C'`` classes comes from
#: the products when ``C'^2 M + N < _CLASS_DENSE_FACTOR K^2``. Measured on wide beliefs of the
#: generated 100-class x 72-view set (N = 1,200, M = 12, S = 8) cut to their top K, on the
#: 2-core machine: the products cost ~11 ns a term plus ~1.5 ms a belief, the sub-table
#: ~30 ns; the table won at K = 20 in 2 classes (1.0 against 1.9 ms), the products from
#: K = 50 in 5 (2.4-6.7 against 5.8-11.0 ms) to K = 300 in 25 (11-23 against 280-510 ms).
_CLASS_DENSE_FACTOR = 3.0
#: Floats of one chunk's ``(B, M, S, N)`` temporaries in :meth:`SoftScoreModel.stratum_information_gain`.
_STRATUM_CHUNK = 1 << 22


def _is_identity(classes: NDArray[np.intp]) -> bool:
    """Whether ``classes`` gives every hypothesis its own class, in order."""
    return bool(np.array_equal(classes, np.arange(len(classes))))


def _check_model_args(likelihood: Any, tau: float, pose: str) -> None:
    """The arguments the two score models share, each named when wrong."""
    if not isinstance(likelihood, ScoreLikelihood):
        raise InvalidArgument(
            f"likelihood: expected a ScoreLikelihood, got {type(likelihood).__name__}"
        )
    if pose not in ("known", "unknown"):
        raise InvalidArgument(f"pose: expected 'known' or 'unknown', got {pose!r}")
    if not np.isfinite(tau) or tau <= 0:
        raise InvalidArgument(f"tau: must be > 0, got {tau!r}")


def _check_vectors(name: str, outcomes: Any, n: int, d: int) -> NDArray[np.float64]:
    """Outcome vectors of shape ``(d,)`` (one for all ``n``) or ``(n, d)``, finite."""
    arr = as_float_array(name, outcomes, ndim=(1, 2))
    if arr.shape[-1] != d or (arr.ndim == 2 and arr.shape[0] != n):
        raise InvalidProblem(
            f"{name}: expected score vectors of shape ({d},) or ({n}, {d}), got {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        row = int(np.argwhere(bad)[0][0]) if arr.ndim == 2 else 0
        raise InvalidProblem(f"{name}[{row}]: scores must be finite (got NaN or infinity)")
    return arr if arr.ndim == 2 else np.broadcast_to(arr, (n, d))


def _pose_rows(all_ll: NDArray[np.float64], v: NDArray[np.intp], pose: str) -> NDArray[np.float64]:
    """``(B, N)`` rows of ``(B, M, C)`` per-(view, class) log-likelihoods at views ``v``: the
    classes at absolute view ``v`` (known pose), or ``h = c * M + s`` at view ``(s + v) mod M``."""
    rows = np.arange(len(v))
    if pose == "known":
        return np.asarray(all_ll[rows, v, :])
    b, m, c = all_ll.shape
    s = np.arange(m)
    absv = (s[None, :] + v[:, None]) % m  # (B, S): view seen under start s
    per = all_ll[rows[:, None], absv, :]  # (B, s, C)
    return np.ascontiguousarray(per.transpose(0, 2, 1).reshape(b, c * m))
