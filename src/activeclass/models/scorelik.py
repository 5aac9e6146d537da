"""Score likelihoods and their fits, for the score models of :mod:`activeclass.models.softscore`.

A :class:`ScoreLikelihood` gives ``log p(o | class c, view m)`` of a classifier's score vector
``o`` up to a term that depends on ``o`` alone. :class:`PosteriorRatio` is the estimator for a
classifier's scores, the same at every view; :class:`ScoreKDE` a kernel density per (class,
view) over held-out score vectors, fitted by :func:`fit_score_kde` (its bandwidth and floor by
leave-one-out log-likelihood). The two corrections for real data are fitted here too:
:func:`fit_temperature` (scores ``o / T``, by held-out log-loss) and :func:`fit_tau` (the
tempering exponent that discounts the correlated evidence of several views of one object);
:func:`classifier_scores` reads any scikit-learn classifier's scores and :func:`cluster_se`
is the standard error of a mean clustered by sequence that the fits and the benchmark report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import log_softmax

from activeclass._validation import as_float_array, check_int
from activeclass.errors import InvalidArgument, InvalidProblem, echo

__all__ = [
    "PosteriorRatio",
    "ScoreKDE",
    "ScoreKDEFit",
    "ScoreLikelihood",
    "check_score_rows",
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
