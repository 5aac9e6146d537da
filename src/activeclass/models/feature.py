"""Feature-level observation models: a view reveals a set of features, each with a class law.

This is the model of Hollinger, Mitra and Sukhatme (ISER 2010), Section 3. There are ``K``
features :math:`F_1, \\dots, F_K`; feature :math:`F_k` has a class-conditional law
:math:`P(F_k \\mid H)` (a categorical table, a Gaussian, or any frozen ``scipy.stats``
distribution per class). A view ``m`` reveals the features :math:`G(m)`; the map may be
deterministic (a list of feature indices per view) or stochastic and class dependent, with
``visibility[m, k, h] = P(feature k is visible from view m | H = h)`` (occlusion, lack of salient
points). Features are assumed conditionally independent given the class (see
:mod:`activeclass.models.dependence` for what happens when they are not), so

.. math:: \\log P(o \\mid m, h) = \\sum_{k \\text{ visible}} \\left[\\log q_{mkh}
          + \\log P(F_k = o_k \\mid h)\\right] + \\sum_{k \\text{ hidden}} \\log (1 - q_{mkh}).

Outcome representation
    The outcome of one view is a float array of shape ``(K,)``: the value of every visible
    feature (category codes ``0, 1, ...`` for categorical features) and ``NaN`` for every feature
    the view does not show. A batch of ``B`` outcomes is a ``(B, K)`` array.

Unseen categorical values
    A code outside ``0 .. n_values - 1`` (a value never seen in training) is not an error: it
    contributes ``log q - log n_values`` under every class, the same for all classes, so it leaves
    the belief unchanged apart from what its visibility says.

Information gain
    For a view whose joint outcome space (every combination of "hidden" and every value of the
    categorical features it may show) has at most ``exact_limit`` elements (default
    :data:`EXACT_LIMIT` = 4096) and no continuous feature, the outcomes are enumerated and the
    gain is exact (the view is compiled to a likelihood table). Otherwise a Monte Carlo estimate
    is used: ``S = n_mc_samples`` outcomes are drawn from every hypothesis (stratified sampling)
    once, from a generator seeded with ``(seed, view)``, and cached, so the estimate is a
    deterministic function of the belief (common random numbers across views and steps). For
    every sampled outcome the exact :math:`\\log p(o \\mid b) = \\operatorname{logsumexp}_h
    (\\log b(h) + \\log P(o \\mid h))` is computed (``N x K`` work per sample). The default
    ``estimator="posterior"`` uses :math:`I(H; O) = \\mathbb{H}(H) - \\mathbb{E}_o
    \\mathbb{H}(H \\mid o)`, whose per-sample term is bounded by ``log N``; ``"pointwise"`` uses
    :math:`I(H; O) = \\mathbb{H}(O) - \\mathbb{H}(O \\mid H) = \\sum_h b(h)\\, \\mathbb{E}_{o \\sim h}
    [\\log P(o \\mid h) - \\log p(o \\mid b)]`. Both are unbiased for a fixed belief; their
    standard errors come from :meth:`FeatureModel.information_gain_with_se`. On seeded random
    models at ``S = 512`` the posterior form's standard error is about half the pointwise
    form's (``activeclass models mc-check`` prints the comparison). The expected loss after a
    view uses the same samples with the per-sample term ``min_d sum_h loss[d, h] P(h | o)``.
    The cache holds ``8 * M_mc * N * N * S`` bytes (at most :data:`MC_CACHE_BYTES`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import entr

from activeclass._validation import as_float_array, check_finite, check_int, check_nonnegative
from activeclass.errors import InvalidArgument, InvalidProblem, LimitExceeded
from activeclass.observation import TabularModel

__all__ = [
    "DEFAULT_MIN_STD",
    "EXACT_LIMIT",
    "MC_CACHE_BYTES",
    "Categorical",
    "Continuous",
    "Feature",
    "FeatureModel",
    "Gaussian",
    "MonteCarloEstimate",
    "MonteCarloGain",
]

#: Largest joint outcome space of one view that is enumerated exactly.
EXACT_LIMIT = 4096
#: Default floor on Gaussian standard deviations (a zero ``std`` is raised to this).
DEFAULT_MIN_STD = 1e-6
#: Largest Monte Carlo cache (``8 * M_mc * N * S * N`` bytes) a model will hold.
MC_CACHE_BYTES = 1 << 28
# Temporaries of the Monte Carlo objectives are chunked to about this many floats.
_CHUNK_FLOATS = 1 << 22
_PROB_TOL = 1e-9
_LOG_2PI = math.log(2.0 * math.pi)


def _readonly(arr: NDArray[Any]) -> NDArray[Any]:
    arr = np.array(arr, copy=True)
    arr.setflags(write=False)
    return arr


# -- features ----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Categorical:
    """A discrete feature: ``probs[h, v] = P(F = v | H = h)``.

    Parameters
    ----------
    probs : array-like of shape (n_hypotheses, n_values)
        Rows are non-negative and sum to 1 (within 1e-9; they are renormalized).
    name : str, optional

    Examples
    --------
    >>> f = Categorical([[0.9, 0.1], [0.2, 0.8]])
    >>> f.n_hypotheses, f.n_values
    (2, 2)
    """

    probs: NDArray[np.float64]
    name: str | None = None

    def __post_init__(self) -> None:
        p = as_float_array("probs", self.probs, ndim=2)
        if p.shape[0] < 1 or p.shape[1] < 1:
            raise InvalidProblem(f"probs: expected shape (n_hypotheses, n_values), got {p.shape}")
        check_finite("probs", p)
        check_nonnegative("probs", p)
        sums = p.sum(axis=1)
        bad = np.abs(sums - 1.0) > _PROB_TOL
        if bad.any():
            h = int(np.argmax(bad))
            raise InvalidProblem(
                f"probs[{h}]: P(F = v | h{h}) over values sums to {sums[h]:.12g}, must sum to 1"
            )
        object.__setattr__(self, "probs", _readonly(p / sums[:, None]))

    kind = "categorical"

    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N``."""
        return int(self.probs.shape[0])

    @property
    def n_values(self) -> int:
        """Number of values the feature takes."""
        return int(self.probs.shape[1])


@dataclass(frozen=True, eq=False)
class Gaussian:
    """A continuous feature with ``F | H = h ~ Normal(mean[h], std[h]**2)``.

    Parameters
    ----------
    mean, std : array-like of shape (n_hypotheses,)
        ``std`` must be non-negative; entries below ``min_std`` (in particular a zero-variance
        feature) are raised to ``min_std`` so the density stays finite.
    min_std : float, default DEFAULT_MIN_STD
    name : str, optional
    """

    mean: NDArray[np.float64]
    std: NDArray[np.float64]
    min_std: float = DEFAULT_MIN_STD
    name: str | None = None

    def __post_init__(self) -> None:
        mu = as_float_array("mean", self.mean, ndim=1)
        sd = as_float_array("std", self.std, ndim=1)
        if mu.shape != sd.shape or mu.size < 1:
            raise InvalidProblem(
                f"mean, std: expected two arrays of shape (n_hypotheses,), got {mu.shape} and "
                f"{sd.shape}"
            )
        check_finite("mean", mu)
        check_finite("std", sd)
        check_nonnegative("std", sd)
        if not (np.isfinite(self.min_std) and self.min_std > 0):
            raise InvalidProblem(f"min_std = {self.min_std!r}: must be a positive number")
        object.__setattr__(self, "mean", _readonly(mu))
        object.__setattr__(self, "std", _readonly(np.maximum(sd, self.min_std)))

    kind = "gaussian"

    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N``."""
        return int(self.mean.shape[0])


class _FrozenDistribution(Protocol):
    def rvs(self, *args: Any, **kwargs: Any) -> Any: ...


@dataclass(frozen=True, eq=False)
class Continuous:
    """A continuous feature with any ``scipy.stats``-like frozen distribution per class.

    Parameters
    ----------
    dists : sequence of n_hypotheses frozen distributions
        Each needs ``logpdf(x)`` (or ``logpmf``) and ``rvs(size=..., random_state=rng)``.
    name : str, optional

    Examples
    --------
    >>> from scipy import stats
    >>> f = Continuous([stats.expon(scale=1.0), stats.expon(scale=3.0)])
    >>> f.n_hypotheses
    2
    """

    dists: tuple[Any, ...]
    name: str | None = None

    def __post_init__(self) -> None:
        dists = tuple(self.dists)
        if not dists:
            raise InvalidProblem("dists: expected one distribution per hypothesis, got none")
        for h, d in enumerate(dists):
            if not (hasattr(d, "logpdf") or hasattr(d, "logpmf")) or not hasattr(d, "rvs"):
                raise InvalidProblem(
                    f"dists[{h}] = {d!r:.60}: needs logpdf (or logpmf) and rvs methods"
                )
        object.__setattr__(self, "dists", dists)

    kind = "continuous"

    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N``."""
        return len(self.dists)

    def logpdf(self, h: int, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Log-density (or log-mass) of values ``x`` under hypothesis ``h``, shape of ``x``."""
        d = self.dists[h]
        f = d.logpdf if hasattr(d, "logpdf") else d.logpmf
        return np.asarray(f(x), dtype=np.float64)


#: Any of the per-feature distributions a :class:`FeatureModel` holds.
Feature = Categorical | Gaussian | Continuous


@dataclass(frozen=True, eq=False)
class MonteCarloEstimate:
    """An objective per view (information gain or expected loss after) with its Monte Carlo
    standard error.

    Attributes
    ----------
    value : ndarray of shape (M,) or (B, M)
        ``I(H; O_m | b)`` in nats (not clipped), or the expected Bayes risk after the view.
    standard_error : ndarray of shape (M,) or (B, M)
        0 for views computed exactly.
    exact : ndarray of shape (M,), bool
        Which views were enumerated.
    n_samples : int
        Samples per hypothesis behind the Monte Carlo views.
    """

    value: NDArray[np.float64]
    standard_error: NDArray[np.float64]
    exact: NDArray[np.bool_]
    n_samples: int


# -- the model ---------------------------------------------------------------------------------
def _parse_visibility(
    views: Sequence[Sequence[int]] | None,
    visibility: ArrayLike | None,
    n_features: int,
    n_hyp: int,
) -> NDArray[np.float64]:
    if (views is None) == (visibility is None):
        raise InvalidProblem(
            "views, visibility: give exactly one: views (a list of feature indices per view) or "
            "visibility (P(visible) of shape (M, K) or (M, K, N))"
        )
    if views is not None:
        if isinstance(views, (str, bytes)) or not isinstance(views, Sequence) or not views:
            raise InvalidProblem(
                f"views: expected a non-empty list of feature-index lists, got {views!r:.80}"
            )
        q = np.zeros((len(views), n_features, n_hyp))
        for m, g in enumerate(views):
            idx = np.asarray(list(g))
            if idx.size and not np.issubdtype(idx.dtype, np.integer):
                raise InvalidProblem(f"views[{m}] = {g!r:.60}: expected integer feature indices")
            idx = idx.astype(np.intp)
            bad = (idx < 0) | (idx >= n_features)
            if bad.any():
                raise InvalidProblem(
                    f"views[{m}] = {g!r:.60}: feature index {int(idx[bad][0])} out of range "
                    f"(there are {n_features} features, valid 0..{n_features - 1})"
                )
            q[m, idx] = 1.0
        return q
    v = as_float_array("visibility", visibility, ndim=(2, 3))  # type: ignore[arg-type]
    if v.shape[0] < 1 or v.shape[1] != n_features or (v.ndim == 3 and v.shape[2] != n_hyp):
        want = f"(n_views, {n_features}) or (n_views, {n_features}, {n_hyp})"
        raise InvalidProblem(
            f"visibility: expected shape {want} for {n_features} features and {n_hyp} "
            f"hypotheses, got {v.shape}"
        )
    check_finite("visibility", v)
    check_nonnegative("visibility", v)
    if (v > 1).any():
        where = tuple(int(i) for i in np.argwhere(v > 1)[0])
        raise InvalidProblem(
            f"visibility{list(where)} = {float(v[where])!r}: probabilities must be <= 1"
        )
    if v.ndim == 2:
        v = np.broadcast_to(v[:, :, None], (*v.shape, n_hyp))
    return np.array(v, dtype=np.float64)


def _chunk_slices(n: int, per_item: int) -> list[slice]:
    step = max(1, _CHUNK_FLOATS // max(per_item, 1))
    return [slice(i, min(i + step, n)) for i in range(0, n, step)]


class FeatureModel:
    """Observation model over ``K`` conditionally independent features revealed by views.

    Implements :class:`activeclass.ObservationModel`, so ``ac.Problem(model)`` and every planner
    work on it unchanged. See the module docstring for the likelihood and the estimators.

    Parameters
    ----------
    features : sequence of Categorical, Gaussian or Continuous
        The ``K`` features; all must have the same number of hypotheses ``N``.
    views : sequence of sequences of int, optional
        Deterministic map ``G``: ``views[m]`` lists the features view ``m`` always shows.
    visibility : array-like of shape (n_views, K) or (n_views, K, N), optional
        Stochastic map: ``visibility[m, k(, h)] = P(feature k visible from view m (| h))``.
        Exactly one of ``views`` and ``visibility`` is given.
    exact_limit : int, default EXACT_LIMIT
        Views whose joint outcome space has at most this many elements (and no continuous
        feature) are enumerated exactly.
    n_mc_samples : int, default 512
        Monte Carlo samples per hypothesis for the other views.
    seed : int, default 0
        Seed of the cached Monte Carlo samples (view ``m`` uses ``default_rng([seed, m])``).
    estimator : {"posterior", "pointwise"}, default "posterior"

    Examples
    --------
    Two classes, one binary feature and one Gaussian feature; view 0 shows the binary feature,
    view 1 shows both:

    >>> import activeclass as ac
    >>> f0 = Categorical([[0.9, 0.1], [0.2, 0.8]])
    >>> f1 = Gaussian(mean=[0.0, 2.0], std=[1.0, 1.0])
    >>> model = FeatureModel([f0, f1], views=[[0], [0, 1]])
    >>> problem = ac.Problem(model)
    >>> b = ac.update(problem, problem.initial_belief(), 0, [1.0, float("nan")])
    >>> b.probs.round(4)  # 0.1 / (0.1 + 0.8)
    array([0.1111, 0.8889])
    >>> model.exact_views
    array([ True, False])
    """

    def __init__(
        self,
        features: Sequence[Feature],
        *,
        views: Sequence[Sequence[int]] | None = None,
        visibility: ArrayLike | None = None,
        exact_limit: int = EXACT_LIMIT,
        n_mc_samples: int = 512,
        seed: int = 0,
        estimator: Literal["posterior", "pointwise"] = "posterior",
    ) -> None:
        feats = tuple(features)
        if not feats:
            raise InvalidProblem("features: expected at least one feature, got none")
        for k, f in enumerate(feats):
            if not isinstance(f, (Categorical, Gaussian, Continuous)):
                raise InvalidProblem(
                    f"features[{k}] = {f!r:.60}: expected Categorical, Gaussian or Continuous"
                )
        sizes = [f.n_hypotheses for f in feats]
        if len(set(sizes)) != 1:
            raise InvalidProblem(
                "features: disagree on the number of hypotheses: "
                + ", ".join(f"feature {k} has {s}" for k, s in enumerate(sizes))
            )
        for name, val, lo in (("exact_limit", exact_limit, 1), ("n_mc_samples", n_mc_samples, 2)):
            check_int(name, val, minimum=lo)  # options: InvalidArgument
        check_int("seed", seed)
        if estimator not in ("posterior", "pointwise"):
            raise InvalidArgument(f"estimator = {estimator!r}: expected 'posterior' or 'pointwise'")
        n = sizes[0]
        k_feat = len(feats)
        self._features = feats
        self._n = n
        self._k = k_feat
        self._exact_limit = int(exact_limit)
        self._n_mc = int(n_mc_samples)
        self._seed = int(seed)
        self._estimator: Literal["posterior", "pointwise"] = estimator

        q = _parse_visibility(views, visibility, k_feat, n)
        self._q = _readonly(q)
        with np.errstate(divide="ignore"):
            self._log_q = _readonly(np.log(q))
            self._log_1mq = _readonly(np.log1p(-q))
        self._possible = _readonly(q.max(axis=2) > 0)  # (M, K)
        self._maybe_hidden = _readonly(q.min(axis=2) < 1)  # (M, K)

        kinds, n_values = self._set_blocks(feats, n)
        self._set_outcome_space(kinds, n_values, k_feat)
        self._mc_cache: NDArray[np.float64] | None = None

    def _set_blocks(
        self, feats: tuple[Feature, ...], n: int
    ) -> tuple[NDArray[np.str_], NDArray[np.intp]]:
        """Feature blocks, so the likelihood is vectorized per feature kind; returns each
        feature's kind and each categorical feature's number of values."""
        kinds = np.array([f.kind for f in feats])
        self._cat_idx = np.flatnonzero(kinds == "categorical")
        self._gauss_idx = np.flatnonzero(kinds == "gaussian")
        self._cont_idx = np.flatnonzero(kinds == "continuous")
        cats = [feats[k] for k in self._cat_idx]
        n_values = np.array([c.n_values for c in cats], dtype=np.intp)  # type: ignore[union-attr]
        v_max = int(n_values.max()) if cats else 1
        table = np.zeros((len(cats), v_max, n))
        for i, c in enumerate(cats):
            table[i, : c.n_values] = c.probs.T  # type: ignore[union-attr]
        self._cat_n_values = n_values
        self._cat_probs = table
        with np.errstate(divide="ignore"):
            self._cat_logp = np.log(table)
        self._cat_unseen = -np.log(np.maximum(n_values, 1)).astype(np.float64)
        self._g_mean = np.array([feats[k].mean for k in self._gauss_idx]).reshape(-1, n)  # type: ignore[union-attr]
        self._g_std = np.array([feats[k].std for k in self._gauss_idx]).reshape(-1, n)  # type: ignore[union-attr]
        self._g_lognorm = -np.log(self._g_std) - 0.5 * _LOG_2PI
        return kinds, n_values

    def _set_outcome_space(
        self, kinds: NDArray[np.str_], n_values: NDArray[np.intp], k_feat: int
    ) -> None:
        """The joint outcome space per view, which views are enumerated exactly (and their
        table) and which are estimated by Monte Carlo."""
        # Joint outcome space per view: states of feature k at view m are "hidden" (if possible)
        # and each of its values (if it may be visible); continuous features make it infinite.
        n_states = np.ones((self.n_views, k_feat), dtype=object)
        continuous = np.zeros(self.n_views, dtype=bool)
        is_cat = kinds == "categorical"
        vals = np.zeros(k_feat, dtype=np.intp)
        vals[self._cat_idx] = n_values
        for m in range(self.n_views):
            poss = self._possible[m]
            continuous[m] = bool((poss & ~is_cat).any())
            st = np.where(poss & is_cat, vals, 0) + np.where(self._maybe_hidden[m] | ~poss, 1, 0)
            n_states[m] = [int(s) for s in st]
        self._n_states = n_states
        self._view_continuous = continuous
        counts = [None if continuous[m] else math.prod(n_states[m]) for m in range(self.n_views)]
        self._outcome_counts: tuple[int | None, ...] = tuple(counts)
        exact = np.array([c is not None and c <= self._exact_limit for c in counts])
        self._exact = _readonly(exact)
        self._exact_idx = np.flatnonzero(exact)
        self._mc_idx = np.flatnonzero(~exact)
        self._exact_model: TabularModel | None = None
        if self._exact_idx.size:
            self._exact_model = TabularModel(
                [np.exp(self._enumerated_log_likelihood(int(m))) for m in self._exact_idx]
            )

    # -- description -------------------------------------------------------------------------
    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N``."""
        return self._n

    @property
    def n_views(self) -> int:
        """Number of views ``M``."""
        return int(self._q.shape[0])

    @property
    def n_features(self) -> int:
        """Number of features ``K``."""
        return self._k

    @property
    def n_outcomes(self) -> int:
        """Joint outcomes of the largest view when every feature is categorical, else 0."""
        if self._view_continuous.any():
            return 0
        return int(max(c for c in self._outcome_counts if c is not None))

    @property
    def enumerable(self) -> bool:
        """Whether every view shows categorical features only (its outcomes can be listed;
        :meth:`to_tabular` still refuses a view with more than ``exact_limit`` of them)."""
        return not bool(self._view_continuous.any())

    @property
    def outcome_shape(self) -> tuple[int, ...]:
        """``(K,)``: an outcome is the vector of the ``K`` feature values (NaN = not visible)."""
        return (self._k,)

    @property
    def features(self) -> tuple[Feature, ...]:
        """The ``K`` features."""
        return self._features

    @property
    def visibility(self) -> NDArray[np.float64]:
        """Read-only ``(M, K, N)`` array ``P(feature k visible from view m | h)``."""
        return self._q

    @property
    def exact_views(self) -> NDArray[np.bool_]:
        """``(M,)`` bool: views whose objectives are computed by enumeration."""
        return self._exact

    @property
    def n_mc_samples(self) -> int:
        """Monte Carlo samples per view for information gain beyond :data:`EXACT_LIMIT`."""
        return self._n_mc

    @property
    def seed(self) -> int:
        """Seed of the Monte Carlo estimates."""
        return self._seed

    @property
    def estimator(self) -> str:
        """The information-gain estimator's name."""
        return self._estimator

    @property
    def exact_limit(self) -> int:
        """Most joint outcomes of a view for which information gain is exact."""
        return self._exact_limit

    def outcome_count(self, view: int) -> int | None:
        """Number of joint outcomes of ``view`` (``None`` if it may show a continuous feature)."""
        return self._outcome_counts[self._check_view(view)]

    def with_visibility(self, visibility: ArrayLike) -> FeatureModel:
        """The same features and settings with another visibility array (another view set)."""
        return FeatureModel(
            self._features,
            visibility=visibility,
            exact_limit=self._exact_limit,
            n_mc_samples=self._n_mc,
            seed=self._seed,
            estimator=self._estimator,
        )

    def __repr__(self) -> str:
        return (
            f"FeatureModel(n_features={self._k}, n_views={self.n_views}, n_hypotheses={self._n}, "
            f"exact_views={int(self._exact.sum())}, n_mc_samples={self._n_mc})"
        )

    def _check_view(self, view: Any) -> int:
        if isinstance(view, bool) or not isinstance(view, (int, np.integer)):
            raise InvalidProblem(f"view = {view!r}: expected an integer view index")
        if not 0 <= int(view) < self.n_views:
            raise InvalidProblem(
                f"view = {int(view)}: out of range (there are {self.n_views} views)"
            )
        return int(view)

    # -- protocol ----------------------------------------------------------------------------
    def check_outcomes(self, name: str, outcomes: Any, n: int) -> NDArray[np.float64]:
        """Validate ``n`` outcomes: shape ``(n, K)`` (or ``(K,)`` when ``n == 1``), NaN = hidden."""
        x = as_float_array(name, outcomes)
        given = x.shape
        if x.ndim == 1 and n == 1:
            x = x[None]
        if x.ndim != 2 or x.shape[1] != self._k:
            raise InvalidProblem(
                f"{name}: expected shape ({n}, {self._k}) (one value per feature, NaN where "
                f"hidden; the model has {self._k} features), got {given}"
            )
        if x.shape[0] != n:
            raise InvalidProblem(f"{name}: expected {n} outcomes, got {x.shape[0]}")
        if np.isinf(x).any():
            idx = tuple(int(i) for i in np.argwhere(np.isinf(x))[0])
            raise InvalidProblem(
                f"{name}{list(idx)} = {float(x[idx])!r}: use NaN for a hidden feature"
            )
        if self._cat_idx.size:
            c = x[:, self._cat_idx]
            bad = ~np.isnan(c) & (np.mod(np.nan_to_num(c), 1) != 0)
            if bad.any():
                r, j = (int(i) for i in np.argwhere(bad)[0])
                k = int(self._cat_idx[j])
                raise InvalidProblem(
                    f"{name}[{r}, {k}] = {float(c[r, j])!r}: feature {k} is categorical, its values "
                    "are integer codes"
                )
        return x

    def log_likelihood(self, views: NDArray[np.intp], outcomes: Any) -> NDArray[np.float64]:
        """``log P(outcomes[b] | views[b], h)`` of shape ``(B, N)``; ``outcomes`` is ``(B, K)``."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        x = np.asarray(outcomes, dtype=np.float64).reshape(v.size, self._k)
        vis = ~np.isnan(x)
        out = np.where(vis[:, :, None], self._log_q[v], self._log_1mq[v]).sum(axis=1)
        xz = np.where(vis, x, 0.0)
        if self._gauss_idx.size:
            g = xz[:, self._gauss_idx]
            z = (g[:, :, None] - self._g_mean[None]) / self._g_std[None]
            lp = self._g_lognorm[None] - 0.5 * z * z
            out += np.where(vis[:, self._gauss_idx, None], lp, 0.0).sum(axis=1)
        if self._cat_idx.size:
            c = xz[:, self._cat_idx]
            seen = (c >= 0) & (c < self._cat_n_values[None])
            code = np.where(seen, c, 0).astype(np.intp)
            lp = self._cat_logp[np.arange(self._cat_idx.size)[None], code]  # (B, Kc, N)
            lp = np.where(seen[:, :, None], lp, self._cat_unseen[None, :, None])
            out += np.where(vis[:, self._cat_idx, None], lp, 0.0).sum(axis=1)
        for k in self._cont_idx:
            f = self._features[k]
            rows = vis[:, k]
            if rows.any():
                xs = x[rows, k]
                lp = np.stack([f.logpdf(h, xs) for h in range(self._n)], axis=-1)  # type: ignore[union-attr]
                out[rows] += lp
        return out

    def sample(
        self, views: NDArray[np.intp], hypotheses: NDArray[np.intp], *, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """One outcome per ``(views[b], hypotheses[b])``: a ``(B, K)`` array, NaN = hidden."""
        v = np.asarray(views, dtype=np.intp)
        h = np.asarray(hypotheses, dtype=np.intp)
        shape = np.broadcast_shapes(v.shape, h.shape)
        v = np.broadcast_to(v, shape).reshape(-1)
        h = np.broadcast_to(h, shape).reshape(-1)
        b = v.size
        x = np.empty((b, self._k))
        vis = rng.random((b, self._k)) < self._q[v, :, h]
        if self._gauss_idx.size:
            mu = self._g_mean[:, h].T
            sd = self._g_std[:, h].T
            x[:, self._gauss_idx] = mu + sd * rng.standard_normal(mu.shape)
        if self._cat_idx.size:
            cdf = np.cumsum(self._cat_probs[:, :, h], axis=1)  # (Kc, V, B)
            u = rng.random((self._cat_idx.size, b))
            code = (cdf <= u[:, None, :]).sum(axis=1)
            x[:, self._cat_idx] = np.minimum(code, self._cat_n_values[:, None] - 1).T
        for k in self._cont_idx:
            f = self._features[k]
            for hh in np.unique(h):
                rows = h == hh
                draw = f.dists[hh].rvs(size=int(rows.sum()), random_state=rng)  # type: ignore[union-attr]
                x[rows, k] = np.asarray(draw, dtype=np.float64).reshape(-1)
        x[~vis] = np.nan
        return x.reshape(*shape, self._k)

    def information_gain(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``I(H; O_m | b)`` in nats for every view, ``(M,)`` or ``(B, M)`` (not clipped).

        Exact for :attr:`exact_views`, otherwise the deterministic, cached Monte Carlo estimate.
        """
        return self._objective(probs, None, self._mc_table())[0]

    def information_gain_with_se(
        self,
        probs: NDArray[np.float64],
        *,
        n_samples: int | None = None,
        rng: np.random.Generator | None = None,
    ) -> MonteCarloEstimate:
        """Information gain with the Monte Carlo standard error of every view.

        Parameters
        ----------
        probs : ndarray of shape (N,) or (B, N)
        n_samples : int, optional
            Samples per hypothesis; default the model's ``n_mc_samples``.
        rng : numpy.random.Generator, optional
            Draw fresh samples from ``rng``. Default: the model's cached samples, so ``value``
            equals :meth:`information_gain` (then ``n_samples`` must be left at its default).
        """
        return self._estimate(probs, None, n_samples, rng)

    def expected_loss_after_with_se(
        self,
        probs: NDArray[np.float64],
        loss: NDArray[np.float64],
        *,
        n_samples: int | None = None,
        rng: np.random.Generator | None = None,
    ) -> MonteCarloEstimate:
        """:meth:`expected_loss_after` with Monte Carlo standard errors (as
        :meth:`information_gain_with_se`); ``loss`` has shape ``(D, N)``."""
        lo = as_float_array("loss", loss, ndim=2)
        if lo.shape[1] != self._n:
            raise InvalidProblem(f"loss: expected shape (n_decisions, {self._n}), got {lo.shape}")
        return self._estimate(probs, lo, n_samples, rng)

    def _estimate(
        self,
        probs: NDArray[np.float64],
        loss: NDArray[np.float64] | None,
        n_samples: int | None,
        rng: np.random.Generator | None,
    ) -> MonteCarloEstimate:
        p = self._check_probs(probs)
        if rng is None:
            if n_samples is not None and n_samples != self._n_mc:
                raise InvalidProblem(
                    f"n_samples = {n_samples}: the cached samples have {self._n_mc} per "
                    "hypothesis; pass rng to draw a different number"
                )
            table = self._mc_table()
            s = self._n_mc
        else:
            s = self._n_mc if n_samples is None else int(n_samples)
            if s < 2:
                raise InvalidProblem(f"n_samples = {n_samples!r}: expected an integer >= 2")
            table = self._draw_table(s, rng=rng) if self._mc_idx.size else None
        value, se = self._objective(p, loss, table)
        return MonteCarloEstimate(value, se, self._exact.copy(), s)

    def expected_loss_after(
        self, probs: NDArray[np.float64], loss: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Expected Bayes risk after each view, ``(M,)`` or ``(B, M)`` (exact or Monte Carlo)."""
        return self._objective(probs, np.asarray(loss, dtype=np.float64), self._mc_table())[0]

    # -- exact enumeration and the tabular form ----------------------------------------------
    def enumerate_outcomes(self, view: int) -> NDArray[np.float64]:
        """Every joint outcome of ``view`` as an ``(O_m, K)`` array, in :meth:`encode` order.

        Raises
        ------
        LimitExceeded
            If the view may show a continuous feature or has more than ``exact_limit`` outcomes.
        """
        m = self._check_view(view)
        count = self._outcome_counts[m]
        if count is None:
            raise LimitExceeded(
                f"view {m}: may show a continuous feature, its outcomes cannot be enumerated"
            )
        if count > self._exact_limit:
            raise LimitExceeded(
                f"view {m}: has {count} joint outcomes, more than exact_limit = {self._exact_limit}"
            )
        return self.decode(np.full(count, m), np.arange(count))

    def _radix(self, m: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        states = np.array(self._n_states[m], dtype=np.int64)
        strides = np.ones(self._k, dtype=np.int64)
        strides[:-1] = np.cumprod(states[::-1])[::-1][1:]
        return states, strides

    def decode(self, views: ArrayLike, indices: ArrayLike) -> NDArray[np.float64]:
        """Outcome arrays ``(B, K)`` of tabular outcome indices ``indices[b]`` at ``views[b]``."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        out = np.full((v.size, self._k), np.nan)
        for m in np.unique(v):
            if self._outcome_counts[int(m)] is None:
                raise LimitExceeded(f"view {int(m)}: may show a continuous feature, no table form")
            rows = v == m
            states, strides = self._radix(int(m))
            digit = (idx[rows, None] // strides[None]) % states[None]  # (b, K)
            shift = (self._maybe_hidden[m] | ~self._possible[m]).astype(np.int64)
            code = digit - shift[None]
            out[rows] = np.where(code >= 0, code, np.nan)
        return out

    def encode(self, views: ArrayLike, outcomes: ArrayLike) -> NDArray[np.intp]:
        """Tabular outcome indices ``(B,)`` of outcome arrays ``(B, K)`` (all-categorical views).

        Raises
        ------
        InvalidProblem
            If an outcome shows a feature its view cannot show, hides one it always shows, or
            has a categorical value outside the feature's table (the table has no such row).
        """
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        x = self.check_outcomes("outcomes", outcomes, v.size)
        out = np.zeros(v.size, dtype=np.intp)
        nv = np.zeros(self._k, dtype=np.int64)
        nv[self._cat_idx] = self._cat_n_values
        for m in np.unique(v):
            if self._outcome_counts[int(m)] is None:
                raise LimitExceeded(f"view {int(m)}: may show a continuous feature, no table form")
            rows = np.flatnonzero(v == m)
            _states, strides = self._radix(int(m))
            xm = x[rows]
            hidden = np.isnan(xm)
            shift = (self._maybe_hidden[m] | ~self._possible[m]).astype(np.int64)
            code = np.where(hidden, -1, np.nan_to_num(xm)).astype(np.int64)
            ok = np.where(
                hidden, shift[None] == 1, self._possible[m][None] & (code >= 0) & (code < nv)
            )
            if not ok.all():
                r, k = (int(i) for i in np.argwhere(~ok)[0])
                raise InvalidProblem(
                    f"outcomes[{int(rows[r])}, {k}] = {float(xm[r, k])!r}: impossible at view {int(m)} "
                    f"(feature {k}: visibility {self._q[m, k].min():.3g}..{self._q[m, k].max():.3g}"
                    f", {int(nv[k])} values)"
                )
            out[rows] = ((code + shift[None]) * strides[None]).sum(axis=1)
        return out

    def _enumerated_log_likelihood(self, m: int) -> NDArray[np.float64]:
        outcomes = self.enumerate_outcomes(m)
        return self.log_likelihood(np.full(outcomes.shape[0], m), outcomes)

    def to_tabular(self) -> TabularModel:
        """Compile to a :class:`~activeclass.TabularModel`; outcome ``o`` of view ``m`` is
        ``decode(m, o)``.

        Raises
        ------
        LimitExceeded
            If some view may show a continuous feature or has more than ``exact_limit`` joint
            outcomes (the message names the first such view).
        """
        if self._mc_idx.size:
            m = int(self._mc_idx[0])
            c = self._outcome_counts[m]
            why = "may show a continuous feature" if c is None else f"has {c} joint outcomes"
            raise LimitExceeded(
                f"view {m}: {why}; a table needs every view enumerable with at most "
                f"exact_limit = {self._exact_limit} outcomes ({self._mc_idx.size} views are not)"
            )
        assert self._exact_model is not None  # every view is exact
        return self._exact_model

    def to_problem(self, **problem_kwargs: Any) -> Any:
        """``ac.Problem(self.to_tabular(), **problem_kwargs)``: the compiled tabular problem."""
        from activeclass.problem import Problem

        return Problem(self.to_tabular(), **problem_kwargs)

    # -- Monte Carlo -------------------------------------------------------------------------
    def _draw_table(self, s: int, *, rng: np.random.Generator | None) -> NDArray[np.float64]:
        """``table[j, h', h, s] = log P(o_{j,h,s} | h')``, ``o_{j,h,s}`` drawn from ``h``.

        ``j`` runs over the Monte Carlo views. With ``rng=None`` view ``m`` uses
        ``default_rng([seed, m])``.
        """
        n, mc = self._n, self._mc_idx
        nbytes = 8 * mc.size * n * s * n
        if nbytes > MC_CACHE_BYTES:
            raise LimitExceeded(
                f"n_mc_samples = {s}: the Monte Carlo table would take {nbytes / 2**20:.0f} MiB "
                f"({mc.size} views x {n} x {s} x {n}), more than {MC_CACHE_BYTES / 2**20:.0f} MiB;"
                " use fewer samples"
            )
        table = np.empty((mc.size, n, n, s))
        hyps = np.repeat(np.arange(n), s)
        for j, m in enumerate(mc):  # once per model; every later query is vectorized
            g = np.random.default_rng([self._seed, int(m)]) if rng is None else rng
            views = np.full(n * s, m)
            x = self.sample(views, hyps, rng=g)
            # hypothesis axes before the long sample axis: the objectives reduce over h'
            # with whole (h, s) slabs instead of along a short last axis
            table[j] = self.log_likelihood(views, x).reshape(n, s, n).transpose(2, 0, 1)
        return table

    def _mc_table(self) -> NDArray[np.float64] | None:
        if not self._mc_idx.size:
            return None
        if self._mc_cache is None:
            t = self._draw_table(self._n_mc, rng=None)
            t.setflags(write=False)
            self._mc_cache = t
        return self._mc_cache

    def _check_probs(self, probs: ArrayLike) -> NDArray[np.float64]:
        p = as_float_array("probs", probs, ndim=(1, 2))
        if p.shape[-1] != self._n:
            raise InvalidProblem(
                f"probs: expected {self._n} hypotheses in the last axis, got shape {p.shape}"
            )
        return p

    def _objective(
        self,
        probs: NDArray[np.float64],
        loss: NDArray[np.float64] | None,
        table: NDArray[np.float64] | None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Information gain (``loss is None``) or expected loss after, with standard errors."""
        single = probs.ndim == 1
        p = probs[None] if single else probs
        n_batch = p.shape[0]
        value = np.empty((n_batch, self.n_views))
        se = np.zeros((n_batch, self.n_views))
        if self._exact_model is not None:
            if loss is None:
                value[:, self._exact_idx] = self._exact_model.information_gain(p)
            else:
                value[:, self._exact_idx] = self._exact_model.expected_loss_after(p, loss)
        if table is not None:
            v, e = self._mc_objective(p, loss, table)
            value[:, self._mc_idx] = v
            se[:, self._mc_idx] = e
        return (value[0], se[0]) if single else (value, se)

    def _mc_objective(
        self,
        p: NDArray[np.float64],
        loss: NDArray[np.float64] | None,
        table: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        n_batch = p.shape[0]
        n_mc, n, _, s = table.shape
        with np.errstate(divide="ignore"):
            log_b = np.log(p)  # (B, N)
        h_b = entr(p).sum(axis=1)  # (B,)
        value = np.empty((n_batch, n_mc))
        se = np.empty((n_batch, n_mc))
        pointwise = loss is None and self._estimator == "pointwise"
        zero_one = (
            loss is not None and loss.shape == (n, n) and bool(np.array_equal(loss, 1 - np.eye(n)))
        )
        if pointwise:
            diag = table[:, np.arange(n), np.arange(n)]  # (J, N, S): log P(o_{j,h,s} | h)
        per_item = n_mc * n * n * s * 3
        for sl in _chunk_slices(n_batch, per_item):
            # joint[b, j, h', h, s] = log b(h') + log P(o_{j,h,s} | h')
            joint = table[None] + log_b[sl][:, None, :, None, None]
            with np.errstate(invalid="ignore"):
                top = joint.max(axis=2)  # (b, J, N, S)
                joint -= top[:, :, None]
                # exp(-745) is the smallest double: clamping keeps 0 * -inf out of the sums
                np.maximum(joint, -745.0, out=joint)
                ex = np.exp(joint)
                z = ex.sum(axis=2)
                lse = top + np.log(z)  # log p(o | b)
                if pointwise:
                    term = diag[None] - lse
                elif loss is None:
                    # H(post) = log z - sum_h' ex * (joint - top) / z
                    term = h_b[sl, None, None, None] - (
                        np.log(z) - np.einsum("bjkhs,bjkhs->bjhs", ex, joint) / z
                    )
                elif zero_one:
                    term = 1.0 - 1.0 / z  # 1 - max_h' post, and max_h' ex = exp(0) = 1
                else:
                    risk = np.full(z.shape, np.inf)
                    for row in loss:  # D decisions, each one pass over the block
                        r = np.einsum("k,bjkhs->bjhs", row, ex)
                        np.minimum(risk, r, out=risk)
                    term = risk / z
            w = p[sl][:, None, :]  # (b, 1, N): stratum weights b(h)
            term = np.where((w > 0)[..., None], term, 0.0)  # strata of impossible classes
            mean = term.mean(axis=-1)  # (b, J, N)
            var = term.var(axis=-1, ddof=1)
            value[sl] = (w * mean).sum(axis=-1)
            se[sl] = np.sqrt((w * w * var).sum(axis=-1) / s)
        return value, se


class MonteCarloGain:
    """Information gain of every view for batches of beliefs, from one stored block of sampled
    likelihoods with common random numbers across views.

    For any :class:`~activeclass.observation.ObservationModel` (continuous outcomes included),
    ``n_samples`` outcomes of every view are drawn once from the uniform mixture
    :math:`q_j(o) = \\frac1N \\sum_h P(o \\mid h, j)`: draw ``s`` takes the hypothesis
    ``h_s = floor((s + 1/2) N / S)`` (stratified) and, with ``common=True``, the same generator
    stream for every view, so two views are compared on matched draws (common random numbers)
    and the noise of their difference is small. The block ``E[j, s, h] = P(o_{j,s} | h)``
    (each ``(j, s)`` row scaled by its largest entry) is stored, and for a belief ``b``

    .. math::
        \\hat I_j(b) = \\frac1S \\sum_s \\frac{p_b(o_{j,s})}{q_j(o_{j,s})}
        \\bigl(-\\log p_b(o_{j,s})\\bigr) - \\sum_h b(h) \\hat H(O_j \\mid h),

    with :math:`p_b = E b` and the conditional entropies estimated once from the same draws
    (importance weights :math:`P(o \\mid h) / q_j(o)`). Both terms are unbiased. A decision
    costs one product ``E.reshape(M S, N) @ b`` (the *floor*: a matrix product over the stored
    likelihood entries) plus ``O(M S)`` elementwise work, batched as one GEMM over beliefs. The
    price of the fixed proposal: a belief concentrated on a few hypotheses reweights the few
    draws from them, so the standard error grows as the belief sharpens (``S >= N`` keeps at
    least one draw per hypothesis).

    Parameters
    ----------
    model : ObservationModel
    n_samples : int
        Draws per view, ``S``.
    rng : numpy.random.Generator
    common : bool, default True
        Common random numbers across views (``False``: an independent stream per view).
    max_bytes : int, default 1 GiB
        Refuse (``LimitExceeded``) a block ``8 M S N`` bytes larger than this.
    """

    def __init__(
        self,
        model: Any,
        n_samples: int,
        *,
        rng: np.random.Generator,
        common: bool = True,
        max_bytes: int = 1 << 30,
    ) -> None:
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)):
            raise InvalidProblem(f"n_samples = {n_samples!r}: expected an integer >= 1")
        if n_samples < 1:
            raise InvalidProblem(f"n_samples = {n_samples!r}: expected an integer >= 1")
        m, n, s = int(model.n_views), int(model.n_hypotheses), int(n_samples)
        if 8 * m * s * n > max_bytes:
            raise LimitExceeded(
                f"n_samples = {s}: the block takes {8 * m * s * n / 2**20:.0f} MiB "
                f"({m} views x {s} x {n}), more than max_bytes = {max_bytes / 2**20:.0f} MiB"
            )
        hyps = np.minimum(((np.arange(s) + 0.5) * n / s).astype(np.intp), n - 1)
        seeds = rng.integers(2**63, size=1 if common else m)
        block = np.empty((m, s, n))
        shift = np.empty((m, s))
        for j in range(m):  # one pass per view at construction; every query is batched
            g = np.random.default_rng(int(seeds[0 if common else j]))
            views = np.full(s, j, dtype=np.intp)
            x = model.sample(views, hyps, rng=g)
            ll = np.asarray(model.log_likelihood(views, x), dtype=np.float64)  # (S, N)
            top = ll.max(axis=1, keepdims=True)
            block[j] = np.exp(ll - top)
            shift[j] = top[:, 0]
        q = block.mean(axis=2)  # (M, S): q_j(o_s), scaled like the rows
        with np.errstate(divide="ignore"):
            neg_log = -(np.log(block) + shift[:, :, None])
        cond = np.where(block > 0, block * neg_log, 0.0) / q[:, :, None]
        self.n_samples = s
        self._flat = np.ascontiguousarray(block.reshape(m * s, n))
        self._inv_q = (1.0 / q).reshape(m * s)
        self._shift = shift.reshape(m * s)
        self._cond = cond.mean(axis=1)  # (M, N): H(O_j | h)
        self._m = m

    @property
    def block(self) -> NDArray[np.float64]:
        """The stored likelihood block ``(M * S, N)`` (the floor is ``block @ b``)."""
        return self._flat

    def __call__(self, probs: ArrayLike) -> NDArray[np.float64]:
        """Estimated information gain ``(M,)`` or ``(B, M)`` of beliefs ``(N,)`` or ``(B, N)``."""
        p = np.asarray(probs, dtype=np.float64)
        single = p.ndim == 1
        pb = p[None] if single else p
        pred = self._flat @ pb.T  # (M S, B): p_b(o_s) up to each row's scale
        with np.errstate(divide="ignore", invalid="ignore"):
            term = np.where(pred > 0, pred * (-(np.log(pred) + self._shift[:, None])), 0.0)
        h_out = (term * self._inv_q[:, None]).reshape(self._m, self.n_samples, -1).mean(axis=1)
        ig = h_out.T - pb @ self._cond.T  # (B, M)
        return ig[0] if single else ig
