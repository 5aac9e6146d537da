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

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import log_softmax

from activeclass._validation import as_float_array, check_int
from activeclass.errors import InvalidArgument, InvalidProblem, echo
from activeclass.models._mctable import PoseTable, reduce_terms, stratified
from activeclass.models.feature import MonteCarloEstimate
from activeclass.observation import check_table_size

__all__ = [
    "EmpiricalScoreModel",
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

_T_BOUNDS = (1e-3, 1e3)


def _check_scores(name: str, scores: ArrayLike, ndim: int = 2) -> NDArray[np.float64]:
    arr = as_float_array(name, scores, ndim=ndim)
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InvalidProblem(
            f"{name}[{', '.join(map(str, idx))}]: scores must be finite, got {arr[idx]!r} "
            f"({int(bad.sum())} non-finite values)"
        )
    return arr


def _indices(name: str, value: ArrayLike, size: int, what: str) -> NDArray[np.intp]:
    """Integer indices in ``[0, size)``: 0.7 or 1.9 is refused, not truncated to 0 or 1."""
    arr = np.asarray(value)
    kind = arr.dtype.kind
    with np.errstate(invalid="ignore"):
        integral = kind in "iu" or (
            kind == "f" and bool(np.isfinite(arr).all()) and bool((arr == np.floor(arr)).all())
        )
    if not integral:
        raise InvalidArgument(f"{name}: {what} indices must be integers, got {echo(value)}")
    if arr.size and (arr.min() < 0 or arr.max() >= size):
        raise InvalidArgument(f"{name}: {what} indices must be in [0, {size})")
    return arr.astype(np.intp)


def check_score_rows(name: str, outcomes: ArrayLike, n_dims: int) -> NDArray[np.float64]:
    """Finite score vectors of shape ``(B, n_dims)``: what ``log_likelihood_all`` takes."""
    arr = _check_scores(name, outcomes)
    if arr.shape[1] != n_dims:
        raise InvalidProblem(
            f"{name}: expected score vectors of length {n_dims}, got shape {arr.shape}"
        )
    return arr


def classifier_scores(classifier: Any, x: ArrayLike) -> NDArray[np.float64]:
    """Score vectors of a fitted classifier: ``log predict_proba`` or ``decision_function``.

    Parameters
    ----------
    classifier : object
        Fitted; has ``predict_proba`` (preferred) or ``decision_function``.
    x : array-like of shape (n, n_features)

    Returns
    -------
    ndarray of shape (n, n_classes)
        Log-probabilities (floored at ``log 1e-300``) or margins; a binary
        ``decision_function`` ``f`` becomes ``(-f/2, f/2)``.

    Raises
    ------
    InvalidArgument
        When the classifier has neither method.
    InvalidProblem
        When the scores contain NaN or infinity (the message names the row).
    """
    if hasattr(classifier, "predict_proba"):
        p = np.asarray(classifier.predict_proba(x), dtype=np.float64)
        s = np.log(np.clip(p, 1e-300, None))
    elif hasattr(classifier, "decision_function"):
        s = np.asarray(classifier.decision_function(x), dtype=np.float64)
        if s.ndim == 1:
            s = np.stack([-s / 2, s / 2], axis=1)
    else:
        raise InvalidArgument(
            f"classifier: {type(classifier).__name__} has neither predict_proba nor "
            "decision_function"
        )
    return _check_scores("scores", s)


def fit_temperature(scores: ArrayLike, labels: ArrayLike) -> float:
    """The temperature ``T`` minimizing the mean log-loss of ``softmax(scores / T)``.

    Parameters
    ----------
    scores : array-like of shape (n, n_classes)
        Held-out scores (log-probabilities or margins).
    labels : array-like of int, shape (n,)

    Returns
    -------
    float in ``[1e-3, 1e3]``
        ``T > 1`` softens over-confident scores, ``T < 1`` sharpens under-confident ones.
    """
    from scipy.optimize import minimize_scalar

    s = _check_scores("scores", scores)
    if len(s) == 0:
        raise InvalidArgument("scores: no rows; a temperature is fitted on held-out scores")
    y = _indices("labels", labels, s.shape[1], "class")
    if y.shape != (len(s),):
        raise InvalidArgument(
            f"labels: expected {len(s)} class indices in [0, {s.shape[1]}), got shape {y.shape}"
        )
    rows = np.arange(len(y))

    def nll(log_t: float) -> float:
        return float(-np.mean(log_softmax(s / np.exp(log_t), axis=1)[rows, y]))

    res = minimize_scalar(nll, bounds=tuple(np.log(_T_BOUNDS)), method="bounded")
    return float(np.exp(res.x))


def fit_tau(
    log_lik: ArrayLike,
    labels: ArrayLike,
    groups: ArrayLike,
    *,
    k: int = 3,
    n_draws: int = 2000,
    rng: np.random.Generator,
) -> float:
    """The tempering exponent ``tau`` minimizing the log-loss of ``k``-view fused posteriors.

    Parameters
    ----------
    log_lik : array-like of shape (n, n_classes)
        Held-out per-view log-likelihoods (temperature already applied).
    labels : array-like of int, shape (n,)
    groups : array-like, shape (n,)
        Which views belong together (one object, one sequence); ``k`` distinct views of one
        group are fused by ``tau * sum log_lik``.
    k : int, default 3
    n_draws : int, default 2000
        Random ``k``-subsets drawn (groups with fewer than ``k`` views are skipped).
    rng : numpy.random.Generator

    Returns
    -------
    float in ``[0.05, 1]``
        1 when no group has ``k`` views.
    """
    from scipy.optimize import minimize_scalar

    ll = _check_scores("log_lik", log_lik)
    y = _indices("labels", labels, ll.shape[1], "class")
    g = np.asarray(groups)
    members = [np.flatnonzero(g == v) for v in np.unique(g)]
    members = [idx for idx in members if len(idx) >= k]
    if not members:
        return 1.0
    pick = rng.integers(len(members), size=n_draws)
    sets = np.stack([rng.choice(members[i], size=k, replace=False) for i in pick])
    fused = ll[sets].sum(axis=1)  # (n_draws, C)
    truth = y[sets[:, 0]]
    rows = np.arange(n_draws)

    def nll(tau: float) -> float:
        return float(-np.mean(log_softmax(tau * fused, axis=1)[rows, truth]))

    res = minimize_scalar(nll, bounds=(0.05, 1.0), method="bounded")
    return float(res.x)


def cluster_se(values: ArrayLike, clusters: ArrayLike) -> float:
    """Cluster-robust standard error of the mean of ``values``.

    :math:`\\mathrm{se} = \\sqrt{\\tfrac{G}{G-1}\\sum_g (\\sum_{i\\in g} (x_i - \\bar x))^2} / n`,
    ``G`` clusters and ``n`` values: episodes replaying one test sequence are not independent.
    0 with fewer than two clusters.
    """
    x = _check_scores("values", np.ravel(as_float_array("values", values)), ndim=1)
    c = np.asarray(clusters).ravel()
    if x.shape != c.shape:
        raise InvalidArgument(f"clusters: expected shape {x.shape}, got {c.shape}")
    _, inv = np.unique(c, return_inverse=True)
    n_g = int(inv.max()) + 1 if len(inv) else 0
    if n_g < 2:
        return 0.0
    sums = np.bincount(inv, weights=x - x.mean(), minlength=n_g)
    return float(np.sqrt(n_g / (n_g - 1) * np.sum(sums**2)) / len(x))


@runtime_checkable
class ScoreLikelihood(Protocol):
    """``log p(o | c, m)`` of score vectors, up to a term in ``o`` alone."""

    @property
    def n_views(self) -> int:
        """Number of views ``M``."""
        ...

    @property
    def n_classes(self) -> int:
        """Number of classes ``C``."""
        ...

    @property
    def n_dims(self) -> int:
        """Length ``D`` of one outcome vector."""
        ...

    def log_likelihood_all(self, outcomes: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(B, M, C)`` log-likelihood of each of ``B`` outcomes at every view and class."""
        ...


@dataclass(frozen=True)
class PosteriorRatio:
    """The calibrated posterior divided by the training prior: ``log p(o|c) = log q_T(c|o) -
    log pi_c + const(o)``.

    Why this estimator: with one or a few held-out score vectors per (class, view) -- what a
    turntable recording gives -- no density in ``D = n_classes`` dimensions (a kernel density on
    log-probabilities, a Dirichlet fit) can be estimated per (class, view). A classifier trained
    on all views with prior ``pi`` estimates ``q(c | o)``; Bayes' rule makes
    ``q(c | o) / pi_c`` proportional to ``p(o | c)`` with a factor that depends on ``o`` only,
    which cancels in every posterior and information gain. Temperature scaling (``T``) makes
    ``q`` calibrated. The view does not enter the likelihood (the classifier pools views); it
    enters the planning through the outcome samples of each view -- which is why the Monte
    Carlo gain of that pairing is not a mutual information: the view-specific samples are not
    draws from this view-independent likelihood (see :class:`SoftScoreModel`, Notes). Under
    :class:`EmpiricalScoreModel`, where samples and likelihood are one model, this likelihood
    makes every view equally informative.

    Attributes
    ----------
    temperature : float
    log_prior : ndarray of shape (n_classes,)
        Log class frequencies of the classifier's training set.
    n_views : int
    """

    temperature: float
    log_prior: NDArray[np.float64]
    n_views: int

    def __post_init__(self) -> None:
        if not np.isfinite(self.temperature) or self.temperature <= 0:
            raise InvalidArgument(f"temperature: must be > 0, got {self.temperature!r}")
        lp = _check_scores("log_prior", self.log_prior, ndim=1)
        object.__setattr__(self, "log_prior", lp)
        if self.n_views < 1:
            raise InvalidArgument(f"n_views: must be >= 1, got {self.n_views!r}")

    @property
    def n_classes(self) -> int:
        """Number of classes ``C`` (the length of ``log_prior``)."""
        return len(self.log_prior)

    @property
    def n_dims(self) -> int:
        """Length ``D`` of one score vector (one score per class)."""
        return len(self.log_prior)

    def log_likelihood_all(self, outcomes: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(B, M, C)``: ``log_softmax(o / T) - log pi``, the same at every view."""
        o = check_score_rows("outcomes", outcomes, self.n_dims)
        ll = log_softmax(o / self.temperature, axis=-1) - self.log_prior
        return np.broadcast_to(ll[:, None, :], (len(ll), self.n_views, self.n_classes))


@dataclass(frozen=True, eq=False)
class ScoreKDE:
    """A kernel density of held-out score vectors per (class, view): the view-specific estimator.

    ``log p(o | c, m) = log[(1 - floor) K_{c,m}(o) + floor K_c(o)] + const(o)``, with

    .. math:: K_{c,m}(o) = \\frac{1}{|S_{c,m}|}\\sum_{i \\in S_{c,m}}
              \\exp\\!\\big(-\\lVert e(o) - e(z_i)\\rVert^2 / 2h^2\\big),
              \\qquad e(o) = \\sqrt{\\mathrm{softmax}(o / T)},

    ``S_{c,m}`` the held-out score vectors ``z_i`` of class ``c`` at the training views
    ``m + k`` for ``k`` in ``window`` (a test view midway between training views ``m`` and
    ``m + 1`` pools both), ``K_c`` the same over all views of the class.

    Why this estimator: :class:`PosteriorRatio` trusts the classifier's posterior at every view
    alike, so a view where the classifier is *confidently wrong* for a class (a mirror image of
    another class) looks informative: its scores are sharp. Here the likelihood is what the
    classifier actually reported for that class at that view on images it never saw, so a
    confusable view gives overlapping densities (little information) and a view where two
    classes separate gives disjoint ones. The embedding ``e`` (the square root of the
    calibrated probabilities, unit length, so ``||e - e'||^2 = 2 - 2 BC`` with ``BC`` the
    Bhattacharyya coefficient) keeps the distance bounded and dominated by the classes that
    carry mass, not by the tails of log-probabilities. With a handful of held-out vectors per
    (class, view) no full-covariance density can be fitted; one isotropic bandwidth ``h`` and
    the class-level ``floor`` (which keeps a density positive where a cell's few vectors
    miss) are two numbers, chosen by leave-one-out log-loss on the training split
    (:func:`fit_score_kde`). The normalizing constant ``(2 pi h^2)^{-D/2}`` is the same for
    every (class, view) and cancels.

    Attributes
    ----------
    points : ndarray of shape (n, D)
        Held-out score vectors (raw, before the temperature).
    label, view : ndarray of int, shape (n,)
        Class and training view of each point.
    n_classes, n_views : int
    temperature : float
    bandwidth : float
        ``h``, in the embedding's units (distances lie in ``[0, 2]``).
    floor : float
        Weight of the class-level density, in ``(0, 1]``.
    window : tuple of int
        View offsets pooled into the cell of view ``m``.
    """

    points: NDArray[np.float64]
    label: NDArray[np.intp]
    view: NDArray[np.intp]
    n_classes: int
    n_views: int
    temperature: float = 1.0
    bandwidth: float = 0.2
    floor: float = 0.1
    window: tuple[int, ...] = (0, 1)
    _emb: NDArray[np.float64] = field(init=False, repr=False)
    _cell: NDArray[np.bool_] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        pts = _check_scores("points", self.points)
        check_int("n_classes", self.n_classes, minimum=1)
        check_int("n_views", self.n_views, minimum=1)
        lab = _indices("label", self.label, self.n_classes, "class")
        view = _indices("view", self.view, self.n_views, "view")
        if lab.shape != (len(pts),) or view.shape != (len(pts),):
            raise InvalidArgument(
                f"label, view: expected shape ({len(pts)},), got {lab.shape} and {view.shape}"
            )
        missing = np.setdiff1d(np.arange(self.n_classes), lab)
        if missing.size:
            raise InvalidProblem(f"points: classes {missing.tolist()} have no held-out scores")
        for name, v in (("temperature", self.temperature), ("bandwidth", self.bandwidth)):
            if not np.isfinite(v) or v <= 0:
                raise InvalidArgument(f"{name}: must be > 0, got {v!r}")
        if not 0 < self.floor <= 1:
            raise InvalidArgument(f"floor: must be in (0, 1], got {self.floor!r}")
        if not isinstance(self.window, tuple) or not self.window:
            raise InvalidArgument(
                f"window = {self.window!r:.80}: expected a tuple of at least one view offset"
            )
        for i, k in enumerate(self.window):
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
                raise InvalidArgument(f"window[{i}] = {k!r:.80}: view offsets are integers")
        emb = self._embed(pts)
        # cell[i, m]: point i belongs to the cell of view m (its view is m + k for a k in window)
        cell = np.zeros((len(pts), self.n_views), dtype=bool)
        for k in self.window:
            cell[np.arange(len(pts)), (view - k) % self.n_views] = True
        for name, value in (("points", pts), ("label", lab), ("view", view), ("_emb", emb)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_cell", cell)

    @property
    def n_dims(self) -> int:
        """Length ``D`` of one score vector."""
        return int(self.points.shape[1])

    def _embed(self, scores: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.exp(0.5 * log_softmax(scores / self.temperature, axis=-1)))

    def _density(self, log_k: NDArray[np.float64], self_rows: NDArray[np.intp] | None) -> Any:
        """``(B, M, C)`` log-density from log-kernels ``(B, n)`` (``-inf`` for left-out points);
        ``self_rows[b]`` is the point left out of row ``b`` (its cells count one fewer)."""
        b_n = len(log_k)
        out = np.empty((b_n, self.n_views, self.n_classes))
        cell = self._cell
        for c in range(self.n_classes):
            idx = np.flatnonzero(self.label == c)
            lk = log_k[:, idx]
            top = lk.max(axis=1, keepdims=True)
            top = np.where(np.isfinite(top), top, 0.0)
            k = np.exp(lk - top)  # (B, n_c)
            w = cell[idx].astype(np.float64)  # (n_c, M)
            cnt_cell = np.broadcast_to(w.sum(axis=0), (b_n, self.n_views)).copy()
            cnt_all = np.full(b_n, float(len(idx)))
            if self_rows is not None:
                mine = np.flatnonzero(self.label[self_rows] == c)
                pos = np.searchsorted(idx, self_rows[mine])
                cnt_cell[mine] -= w[pos]
                cnt_all[mine] -= 1.0
            with np.errstate(divide="ignore", invalid="ignore"):
                dens_cell = np.where(cnt_cell > 0, (k @ w) / cnt_cell, 0.0)
                dens_all = np.where(cnt_all > 0, k.sum(axis=1) / cnt_all, 0.0)
                mix = (1.0 - self.floor) * dens_cell + self.floor * dens_all[:, None]
                out[:, :, c] = np.log(np.maximum(mix, 1e-300)) + top
        return out

    def _log_kernel(self, emb: NDArray[np.float64]) -> NDArray[np.float64]:
        d2 = np.maximum(2.0 - 2.0 * emb @ self._emb.T, 0.0)
        return np.asarray(-d2 / (2.0 * self.bandwidth**2))

    def log_likelihood_all(self, outcomes: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(B, M, C)`` log-density of each outcome under every (view, class)."""
        o = check_score_rows("outcomes", outcomes, self.n_dims)
        out = [
            self._density(self._log_kernel(self._embed(o[i : i + 2048])), None)
            for i in range(0, len(o), 2048)
        ]
        return np.concatenate(out) if out else np.empty((0, self.n_views, self.n_classes))

    def log_likelihood_points(self) -> NDArray[np.float64]:
        """``(n, M, C)`` leave-one-out log-density of every stored point (its own kernel left
        out): what a model that never saw the point would say, for outcome samples."""
        out = []
        for i in range(0, len(self.points), 2048):
            rows = np.arange(i, min(i + 2048, len(self.points)))
            lk = self._log_kernel(self._emb[rows])
            lk[np.arange(len(rows)), rows] = -np.inf
            out.append(self._density(lk, rows))
        return np.concatenate(out)


@dataclass(frozen=True, eq=False)
class ScoreKDEFit:
    """What :func:`fit_score_kde` chose and the held-out evidence it chose by.

    Attributes
    ----------
    kde : ScoreKDE
        The model with the chosen ``bandwidth`` and ``floor`` (cells pooled over ``window``).
    cv_log_lik : ndarray of shape (n, M, C)
        Held-out log-density of every point at every view, in the cross-validation geometry
        (see :func:`fit_score_kde`); untempered.
    cv_logloss : float
        Mean single-view log-loss at each point's own view (uniform prior) of the chosen pair.
    grid : dict of (float, float) to float
        The log-loss of every ``(bandwidth, floor)`` tried.
    """

    kde: ScoreKDE
    cv_log_lik: NDArray[np.float64]
    cv_logloss: float
    grid: dict[tuple[float, float], float]


def fit_score_kde(
    scores: ArrayLike,
    label: ArrayLike,
    view: ArrayLike,
    *,
    n_classes: int,
    n_views: int,
    temperature: float,
    window: tuple[int, ...] = (0, 1),
    bandwidths: tuple[float, ...] = (0.05, 0.1, 0.2, 0.3, 0.5),
    floors: tuple[float, ...] = (0.02, 0.1, 0.3, 1.0),
) -> ScoreKDEFit:
    """A :class:`ScoreKDE` with ``bandwidth`` and ``floor`` chosen by held-out log-loss.

    The held-out geometry reproduces the test geometry: with ``window = (0, 1)`` (test views
    midway between training views ``m`` and ``m + 1``) each held-out point at training view
    ``v`` is scored by the cell of its two neighbours ``v - 1`` and ``v + 1`` -- a view midway
    between two references, at twice the test gap -- so that the view-specific cells are judged
    as they are used; with any other window, by the cells that hold it with the point itself
    left out. The class-level density always leaves the point out. Scored under a uniform
    class prior at the point's own view; the pair with the lowest mean log-loss wins
    (``floor = 1`` is the view-independent class density, so the cells are used only where
    they help on the training split).

    Returns
    -------
    ScoreKDEFit
    """
    s = _check_scores("scores", scores)
    lab = np.asarray(label, dtype=np.intp)
    v = np.asarray(view, dtype=np.intp)
    cv_window = (-1, 1) if tuple(window) == (0, 1) else tuple(window)
    rows = np.arange(len(s))
    grid: dict[tuple[float, float], float] = {}
    best: tuple[float, ScoreKDE, NDArray[np.float64]] | None = None
    for h in bandwidths:
        for fl in floors:
            held = ScoreKDE(s, lab, v, n_classes, n_views, temperature, h, fl, cv_window)
            ll = held.log_likelihood_points()
            loss = -float(np.mean(log_softmax(ll[rows, v], axis=1)[rows, lab]))
            grid[(float(h), float(fl))] = loss
            if best is None or loss < best[0]:
                kde = ScoreKDE(s, lab, v, n_classes, n_views, temperature, h, fl, tuple(window))
                best = (loss, kde, ll)
    assert best is not None
    return ScoreKDEFit(best[1], best[2], best[0], grid)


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
        self, views: NDArray[np.intp], hypotheses: NDArray[np.intp], *, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """``(B, N)`` tempered log-likelihood rows of one stored sample drawn per (view,
        hypothesis) pair: rows of :attr:`mc_table`, the outcomes and likelihoods the planning
        objectives average over (what :class:`~activeclass.policies.EC2` draws)."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        h = np.asarray(hypotheses, dtype=np.intp).reshape(-1)
        j = rng.integers(self.n_samples, size=v.shape)
        if self._pose_table is not None:
            return self._pose_table.rows(v, h, j)
        assert self._table is not None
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
        ``N**2``. With unknown pose the table is never built: the gains about the hypothesis
        or the model's classes of a belief holding at least ``_DENSE_SHARE`` of the
        hypotheses, or whose table would exceed ``_DENSE_MIN`` elements, come from the
        generator's matrix products (:meth:`PoseTable.dense_terms`, all such beliefs in one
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
        dense: list[tuple[int, NDArray[np.float64]]] = []
        for u, b in enumerate(uniq):
            order = np.argsort(b)[::-1]
            keep = int(np.searchsorted(np.cumsum(b[order]), 1.0 - _PRUNE * b.sum())) + 1
            sup = np.sort(order[: min(max(keep, 1), len(b))])
            wide = 2 * len(sup) > len(b)  # a copy would cost more than it saves: zero the rest
            k = len(b) if wide else len(sup)
            big = k >= _DENSE_SHARE * len(b) or m * k * k * self.n_samples > _DENSE_MIN
            if dense_ok and big:
                bs = np.zeros_like(b)
                bs[sup] = b[sup] / b[sup].sum()
                dense.append((u, bs))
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
#: Share of the hypotheses a belief's support must hold for its unknown-pose gains to come from
#: the matrix products whatever the size. The products cost ``M N^2 S`` per belief through BLAS,
#: the sub-table ``M K^2 S`` through gathers, 15-60 times dearer per element; measured per
#: belief on the 2-core machine (batches of 16, ``M = 12``, ``S = 8``), the two cost the same at
#: ``K = N/4`` (N = 60), ``N/6`` (N = 360) and ``N/8`` (N = 1,200) for the class gain, earlier
#: for the joint one, and a whole belief took 10x longer on the table at every N from 24 to 360.
_DENSE_SHARE = 0.25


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


class EmpiricalScoreModel(ScoreModel):
    """A score model whose planning outcomes and belief updates are one model.

    The outcome space the planner averages over is the set of ``n`` stored *atoms*: held-out
    outcome vectors ``z_j`` (classifier scores of training images the classifier did not see,
    or descriptors) with their held-out log-likelihood rows ``l_j(c, m)``, what the likelihood
    says of ``z_j`` under class ``c`` at view ``m`` without having been fitted on it (the
    leave-one-out rows of :meth:`ScoreKDE.log_likelihood_points`). Under ``(c, m)`` atom ``j``
    has probability

    .. math:: P(j \\mid c, m) = \\frac{w_j\\, e^{\\tau l_j(c, m)}}{Z_{c,m}}, \\qquad
              w_j = 1 \\Big/ \\operatorname{mean}_{c', m'} e^{\\tau l_j(c', m')}, \\qquad
              Z_{c,m} = \\sum_j w_j\\, e^{\\tau l_j(c, m)},

    the likelihood's density at the atoms over the atoms' own density ``1 / w_j`` (the mixture
    of all cells; an importance weight that makes the atoms a quadrature of every cell's law,
    and cancels any factor of the outcome alone, so a likelihood known up to ``const(o)`` is
    enough). A real observation ``o`` updates the belief by the same law extended off the
    atoms, ``log p(o | c, m) = tau * likelihood(o | c, m) - log Z_{c,m} + const(o)``, and an
    outcome equal to a stored atom is that atom (its held-out row): :meth:`sample` draws atoms
    from the table and :meth:`log_likelihood` scores them by it, so sampling, planning and
    updating are one model. Every objective is then an exact expectation over the table (no
    Monte Carlo; :meth:`atom_table` is the table): the
    gain is a mutual information, ``>= 0``, and ``I(C; O) <= I(H; O)`` exactly. Views differ
    through the likelihood only: a view-independent likelihood (:class:`PosteriorRatio`)
    makes every view equally informative here, as it truly is under that likelihood.

    Parameters
    ----------
    likelihood : ScoreLikelihood
        Scores real observations (``log_likelihood_all``).
    atoms : array-like of shape (n, D)
        Held-out outcome vectors; exact duplicates are dropped (a vector names one atom).
    atom_log_lik : array-like of shape (n, M, C)
        Their held-out log-likelihood rows (untempered), finite or ``-inf``.
    tau : float, default 1
        Tempering exponent, applied to both the atoms' rows and real observations.
    pose : {"known", "unknown"}, default "known"
        As in :class:`SoftScoreModel` (``h = c * M + s`` with unknown pose; view ``r`` shows
        view ``(s + r) mod M``).
    max_atoms : int, optional
        Keep at most this many atoms, evenly spaced in the given order (list them cell by cell
        and every cell keeps its share); the planning cost is linear in the atoms.

    Notes
    -----
    Cost: the table has ``M * n * N`` entries (``N = C`` or ``C * M``); one information gain is
    one pass over it, as for any :class:`~activeclass.TabularModel`: at ``N = 1,200`` with
    ``n = 1,200`` atoms that is ``1.7e7`` entries per belief, so large unknown-pose problems
    want ``max_atoms``.
    """

    def __init__(
        self,
        likelihood: ScoreLikelihood,
        atoms: ArrayLike,
        atom_log_lik: ArrayLike,
        *,
        tau: float = 1.0,
        pose: str = "known",
        max_atoms: int | None = None,
    ) -> None:
        from activeclass.observation import TabularModel

        _check_model_args(likelihood, tau, pose)
        z = _check_scores("atoms", atoms)
        m, c = likelihood.n_views, likelihood.n_classes
        if z.shape[1] != likelihood.n_dims or len(z) < 1:
            raise InvalidProblem(
                f"atoms: expected shape (n >= 1, {likelihood.n_dims}), got {z.shape}"
            )
        ll = as_float_array("atom_log_lik", atom_log_lik, ndim=3)
        if ll.shape != (len(z), m, c):
            raise InvalidProblem(f"atom_log_lik: expected shape {(len(z), m, c)}, got {ll.shape}")
        if np.isnan(ll).any() or np.isposinf(ll).any():
            raise InvalidProblem("atom_log_lik: contains NaN or +inf")
        _, first = np.unique(z, axis=0, return_index=True)
        keep = np.sort(first)
        if max_atoms is not None:
            if isinstance(max_atoms, bool) or int(max_atoms) != max_atoms or max_atoms < 1:
                raise InvalidArgument(f"max_atoms: expected an integer >= 1, got {max_atoms!r}")
            if len(keep) > max_atoms:
                keep = keep[np.linspace(0, len(keep) - 1, int(max_atoms)).round().astype(np.intp)]
        z, ll = z[keep], ll[keep]
        r = tau * ll  # (n, M, C)
        top = r.max(axis=(1, 2), keepdims=True)
        if not np.isfinite(top).all():
            bad = int(np.flatnonzero(~np.isfinite(top.ravel()))[0])
            raise InvalidProblem(
                f"atom_log_lik[{bad}]: -inf under every (view, class); the atom is impossible"
            )
        # log w_j + tau l_j: the row over the atoms' own mixture density
        log_w = -(np.log(np.exp(r - top).mean(axis=(1, 2), keepdims=True)) + top)
        lr = r + log_w
        log_z = _logsumexp0(lr)  # (M, C): log Z_{c,m}
        if not np.isfinite(log_z).all():
            mm, cc = (int(i[0]) for i in np.nonzero(~np.isfinite(log_z)))
            raise InvalidProblem(f"atom_log_lik: no atom is possible under class {cc} at view {mm}")
        table = np.exp(lr - log_z[None]).transpose(1, 0, 2)  # (M, n, C): P(j | c, m)
        table /= table.sum(axis=1, keepdims=True)
        self._lik = likelihood
        self._tau = float(tau)
        self._pose = pose
        self._m, self._c = m, c
        self._n = c * m if pose == "unknown" else c
        self._atoms = z
        self._atoms.setflags(write=False)
        self._atom_ll = ll
        self._log_z = log_z
        self._index = {row.tobytes(): j for j, row in enumerate(z)}
        if pose == "unknown":
            rr = np.arange(m)
            shifted = table[(rr[None, :] + rr[:, None]) % m]  # [r, s, j, c]
            table = shifted.transpose(0, 2, 3, 1).reshape(m, len(z), c * m)
        self._table = TabularModel(np.ascontiguousarray(table))

    # -- shape (the rest in ScoreModel) ----------------------------------------------
    @property
    def n_atoms(self) -> int:
        """Number of atoms ``n`` (the planning outcomes of every view)."""
        return len(self._atoms)

    @property
    def atoms(self) -> NDArray[np.float64]:
        """Read-only ``(n, D)`` atom vectors."""
        return self._atoms

    def atom_table(self) -> Any:
        """The ``(M, n, N)`` :class:`~activeclass.TabularModel` over the atoms: ``P(j | h, m)``."""
        return self._table

    def with_tau(self, tau: float) -> EmpiricalScoreModel:
        """The same model with another tempering exponent."""
        return EmpiricalScoreModel(self._lik, self._atoms, self._atom_ll, tau=tau, pose=self._pose)

    def with_pose(self, pose: str) -> EmpiricalScoreModel:
        """The same model for the other pose setting."""
        return EmpiricalScoreModel(self._lik, self._atoms, self._atom_ll, tau=self._tau, pose=pose)

    def __repr__(self) -> str:
        return (
            f"EmpiricalScoreModel(n_views={self._m}, n_classes={self._c}, pose={self._pose!r}, "
            f"n_atoms={self.n_atoms}, tau={self._tau:g})"
        )

    # -- protocol ----------------------------------------------------------------------------
    def check_outcomes(self, name: str, outcomes: Any, n: int) -> NDArray[np.float64]:
        """Vectors of shape ``(D,)`` (one for all ``n``) or ``(n, D)``, finite."""
        return _check_vectors(name, outcomes, n, self._lik.n_dims)

    def _known_rows(self, o: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(B, M, C)`` log-likelihood of outcomes under every (view, class), up to const(o)."""
        idx = np.array([self._index.get(row.tobytes(), -1) for row in o], dtype=np.intp)
        out = np.empty((len(o), self._m, self._c))
        atom = idx >= 0
        if atom.any():  # a stored atom: its row of the table (log P(j | c, m) + log w_j)
            out[atom] = self._tau * self._atom_ll[idx[atom]] - self._log_z[None]
        if (~atom).any():
            out[~atom] = self._tau * self._lik.log_likelihood_all(o[~atom]) - self._log_z[None]
        return out

    def log_likelihood(self, views: NDArray[np.intp], outcomes: Any) -> NDArray[np.float64]:
        """``(B, N)`` ``log p(o_b | h, view_b)`` up to a term in ``o_b`` alone."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        o = np.ascontiguousarray(np.asarray(outcomes, dtype=np.float64).reshape(len(v), -1))
        return _pose_rows(self._known_rows(o), v, self._pose)

    def sample(
        self, views: NDArray[np.intp], hypotheses: NDArray[np.intp], *, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Atom vectors ``views.shape + (D,)``, atom ``j`` with probability ``P(j | h, view)``."""
        j = self._table.sample(views, hypotheses, rng=rng)
        return self._atoms[j]

    def sample_log_likelihood(
        self, views: NDArray[np.intp], hypotheses: NDArray[np.intp], *, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """``(B, N)`` log-likelihood rows of one atom drawn per (view, hypothesis) pair."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        j = self._table.sample(v, np.asarray(hypotheses, dtype=np.intp).reshape(-1), rng=rng)
        return np.asarray(self._table.log_likelihood_table[v, j])

    def information_gain(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Exact ``I(H; O_m | b)`` over the atoms, ``(M,)`` or ``(B, M)``."""
        out: NDArray[np.float64] = self._table.information_gain(probs)
        return out

    def class_information_gain(
        self, probs: NDArray[np.float64], classes: ArrayLike
    ) -> NDArray[np.float64]:
        """Exact ``I(C; O_m | b)`` over the atoms for the partition ``classes`` ``(N,)``."""
        return self._table.class_information_gain(probs, np.asarray(classes, dtype=np.intp))

    def expected_loss_after(
        self, probs: NDArray[np.float64], loss: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Exact expected Bayes risk after each view under ``loss`` ``(D, N)``."""
        return self._table.expected_loss_after(probs, loss)

    def information_gain_with_se(
        self,
        probs: ArrayLike,
        *,
        n_samples: int,
        rng: np.random.Generator,
        classes: ArrayLike | None = None,
    ) -> MonteCarloEstimate:
        """A Monte Carlo estimate of the gain, with its standard error, from atoms drawn from
        the model (stratified by hypothesis): it converges to :meth:`information_gain` (or, with
        ``classes``, :meth:`class_information_gain`) as ``n_samples`` grows.

        Parameters
        ----------
        probs : array-like of shape (N,)
        n_samples : int
            Atoms drawn per (view, hypothesis), at least 2.
        rng : numpy.random.Generator
        classes : array-like of int, shape (N,), optional
            Estimate the information about this partition.
        """
        p = as_float_array("probs", probs, ndim=1)
        if p.shape != (self._n,):
            raise InvalidProblem(f"probs: expected shape ({self._n},), got {p.shape}")
        if int(n_samples) != n_samples or n_samples < 2:
            raise InvalidArgument(f"n_samples: expected an integer >= 2, got {n_samples!r}")
        s = int(n_samples)
        log_l = self._table.log_likelihood_table  # (M, n, N)
        m, n = self._m, self._n
        v = np.repeat(np.arange(m), n * s)
        h = np.tile(np.repeat(np.arange(n), s), m)
        j = self._table.sample(v, h, rng=rng)
        ll = log_l[v, j].reshape(m, n, s, n)  # log P(o_{m,h,s} | h', m)
        table = np.ascontiguousarray(ll.transpose(0, 3, 1, 2))  # (M, N', N, S)
        cls = None if classes is None else np.asarray(classes, dtype=np.intp)
        if cls is not None and cls.shape != (n,):
            raise InvalidArgument(f"classes: expected shape ({n},), got {cls.shape}")
        value, se = stratified(table, p / p.sum(), None, cls)
        return MonteCarloEstimate(value, se, np.zeros(m, dtype=bool), s)

    @classmethod
    def from_kde(
        cls,
        kde: ScoreKDE,
        *,
        tau: float = 1.0,
        pose: str = "known",
        max_atoms: int | None = None,
    ) -> EmpiricalScoreModel:
        """The model of a :class:`ScoreKDE`: its points as atoms, their leave-one-out rows
        (with ``max_atoms``, evenly spaced after ordering them by class and view)."""
        order = np.lexsort((kde.view, kde.label))
        return cls(
            kde,
            kde.points[order],
            kde.log_likelihood_points()[order],
            tau=tau,
            pose=pose,
            max_atoms=max_atoms,
        )


def _logsumexp0(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``log sum exp`` over axis 0 (``-inf`` where every entry is ``-inf``)."""
    top = x.max(axis=0)
    safe = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        out: NDArray[np.float64] = np.log(np.exp(x - safe[None]).sum(axis=0)) + safe
    return out
