"""Learn a :class:`~activeclass.models.FeatureModel` from labelled training observations.

Training data are ``n`` observations, one row each: the view it was taken from, the true class
and the ``K`` feature values (NaN where the feature was not visible), the same representation
the model uses for outcomes.

Estimators
    - Categorical features: ``P(F_k = v | h) = (n_{hv} + alpha) / (n_h + alpha V_k)`` (Laplace
      smoothing, ``alpha = 1``), pooled over views (the paper's :math:`P(F_k \\mid H)` does not
      depend on the view). ``V_k`` is the largest training code plus one unless given; a code
      never seen in training is handled by the model (class-independent, see
      :mod:`~activeclass.models.feature`). scikit-learn's ``CategoricalNB`` does the counting
      when it is installed (``backend="auto"``); the numpy path gives identical tables.
    - Gaussian features: per-class mean and (ddof 0) variance of the visible values
      (scikit-learn's ``GaussianNB``), with the variance floor
      ``var >= max(var_floor * pooled_var_k, min_var)``, so a class in which the feature is
      constant keeps a finite density. A feature with zero pooled variance (the same constant
      in every class, hence no information) gets unit variance, so a test value off the
      constant cannot produce huge log-densities that cancel badly. A class in which the
      feature was never visible gets the pooled mean and variance (the feature is then
      uninformative about that class).
    - Visibility: ``q[m, k, h] = (seen + a) / (n_{mh} + 2a)`` (``a = visibility_alpha``), per
      class (``visibility="class"``) or pooled over classes (``"view"``). A feature never visible
      from view ``m`` in any training observation gets ``q = 0`` exactly (it is not in
      :math:`G(m)`); a class never observed from view ``m`` gets the pooled rate of that view.

Bad input
    A class with no training observation, a view with none, or arrays whose sizes disagree raise
    :class:`~activeclass.InvalidProblem` naming the sizes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import logsumexp

from activeclass._validation import as_float_array
from activeclass.errors import InvalidProblem
from activeclass.models.feature import Categorical, Feature, FeatureModel, Gaussian

__all__ = [
    "Calibration",
    "TrainingData",
    "calibration",
    "check_training_data",
    "fit_feature_model",
    "fit_features",
    "fit_visibility",
]

Kind = Literal["categorical", "gaussian"]


@dataclass(frozen=True, eq=False)
class TrainingData:
    """Validated training observations.

    Attributes
    ----------
    X : ndarray of shape (n, K)
        Feature values, NaN where hidden.
    y : ndarray of shape (n,), int
        True class of each observation, in ``0 .. n_hypotheses - 1``.
    views : ndarray of shape (n,), int
        View of each observation, in ``0 .. n_views - 1``.
    kinds : tuple of str, length K
    n_hypotheses, n_views : int
    """

    X: NDArray[np.float64]
    y: NDArray[np.intp]
    views: NDArray[np.intp]
    kinds: tuple[str, ...]
    n_hypotheses: int
    n_views: int


def _labels(name: str, value: ArrayLike, n: int, size: int | None, what: str) -> NDArray[np.intp]:
    arr = np.asarray(value)
    if arr.ndim != 1 or arr.shape[0] != n:
        raise InvalidProblem(
            f"{name}: expected shape ({n},), one {what} per row of X ({n} rows), got {arr.shape}"
        )
    if arr.size and not (
        np.issubdtype(arr.dtype, np.integer)
        or (np.issubdtype(arr.dtype, np.floating) and np.all(np.mod(arr, 1) == 0))
    ):
        raise InvalidProblem(f"{name}: expected integer {what} indices, got dtype {arr.dtype}")
    out = arr.astype(np.intp)
    if out.size and out.min() < 0:
        raise InvalidProblem(f"{name}[{int(np.argmin(out))}] = {int(out.min())}: must be >= 0")
    if size is not None and out.size and out.max() >= size:
        i = int(np.argmax(out))
        raise InvalidProblem(
            f"{name}[{i}] = {int(out[i])}: out of range for {size} {what}s (0..{size - 1})"
        )
    return out


def check_training_data(
    X: ArrayLike,
    y: ArrayLike,
    views: ArrayLike | None = None,
    *,
    kinds: Sequence[str] | str,
    n_hypotheses: int | None = None,
    n_views: int | None = None,
) -> TrainingData:
    """Validate training observations (see the module docstring for the errors)."""
    x = as_float_array("X", X, ndim=2)
    n, k = x.shape
    if n == 0 or k == 0:
        raise InvalidProblem(f"X: expected shape (n_observations, n_features) >= 1, got {x.shape}")
    if np.isinf(x).any():
        idx = tuple(int(i) for i in np.argwhere(np.isinf(x))[0])
        raise InvalidProblem(f"X{list(idx)} = {float(x[idx])!r}: use NaN for a hidden feature")
    kk = (kinds,) * k if isinstance(kinds, str) else tuple(kinds)
    if len(kk) != k:
        raise InvalidProblem(f"kinds: expected {k} kinds, one per column of X, got {len(kk)}")
    for i, kind in enumerate(kk):
        if kind not in ("categorical", "gaussian"):
            raise InvalidProblem(f"kinds[{i}] = {kind!r}: expected 'categorical' or 'gaussian'")
    yy = _labels("y", y, n, n_hypotheses, "class")
    vv = _labels("views", np.zeros(n, np.intp) if views is None else views, n, n_views, "view")
    n_h = int(yy.max()) + 1 if n_hypotheses is None else int(n_hypotheses)
    n_v = int(vv.max()) + 1 if n_views is None else int(n_views)
    missing = np.flatnonzero(np.bincount(yy, minlength=n_h) == 0)
    if missing.size:
        raise InvalidProblem(
            f"y: class(es) {missing.tolist()} of {n_h} have no training observations; every "
            "class needs at least one (or pass n_hypotheses to drop trailing classes)"
        )
    missing_v = np.flatnonzero(np.bincount(vv, minlength=n_v) == 0)
    if missing_v.size:
        raise InvalidProblem(
            f"views: view(s) {missing_v.tolist()[:10]} of {n_v} have no training observations"
        )
    for j in np.flatnonzero(np.array(kk) == "categorical"):
        col = x[:, j]
        vis = col[~np.isnan(col)]
        if vis.size and ((vis < 0).any() or (np.mod(vis, 1) != 0).any()):
            bad = vis[(vis < 0) | (np.mod(vis, 1) != 0)][0]
            raise InvalidProblem(
                f"X[:, {j}]: categorical feature {j} has value {float(bad)!r}; codes must be integers >= 0"
            )
    return TrainingData(x, yy, vv, kk, n_h, n_v)


def _use_sklearn(backend: str) -> bool:
    if backend not in ("auto", "sklearn", "numpy"):
        raise InvalidProblem(f"backend = {backend!r}: expected 'auto', 'sklearn' or 'numpy'")
    if backend == "numpy":
        return False
    try:
        import sklearn  # noqa: F401
    except ImportError:
        if backend == "sklearn":
            raise
        return False
    return True


def _categorical_table(
    x: NDArray[np.float64], y: NDArray[np.intp], n_h: int, n_values: int, alpha: float, sk: bool
) -> NDArray[np.float64]:
    if sk and x.size:
        from sklearn.naive_bayes import CategoricalNB

        nb = CategoricalNB(alpha=alpha, min_categories=n_values, fit_prior=False)
        nb.fit(x.astype(np.intp).reshape(-1, 1), y)
        table = np.full((n_h, n_values), 1.0 / n_values)  # classes never seen: uniform
        table[nb.classes_] = np.exp(nb.feature_log_prob_[0])
        return table
    counts = np.bincount(y * n_values + x.astype(np.intp), minlength=n_h * n_values)
    counts = counts.reshape(n_h, n_values).astype(np.float64)
    return (counts + alpha) / (counts.sum(axis=1, keepdims=True) + alpha * n_values)


def _gaussian_params(
    x: NDArray[np.float64], y: NDArray[np.intp], n_h: int, sk: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-class mean and ddof-0 variance; NaN for classes without data."""
    mean = np.full(n_h, np.nan)
    var = np.full(n_h, np.nan)
    if not x.size:
        return mean, var
    if sk:
        from sklearn.naive_bayes import GaussianNB

        nb = GaussianNB(var_smoothing=0.0).fit(x.reshape(-1, 1), y)
        mean[nb.classes_] = nb.theta_[:, 0]
        var[nb.classes_] = nb.var_[:, 0]
        return mean, var
    cnt = np.bincount(y, minlength=n_h).astype(np.float64)
    s1 = np.bincount(y, weights=x, minlength=n_h)
    have = cnt > 0
    mean[have] = s1[have] / cnt[have]
    dev = x - mean[y]
    var[have] = np.bincount(y, weights=dev * dev, minlength=n_h)[have] / cnt[have]
    return mean, var


def fit_features(
    X: ArrayLike,
    y: ArrayLike,
    *,
    kinds: Sequence[str] | str,
    n_hypotheses: int | None = None,
    n_values: Sequence[int | None] | int | None = None,
    alpha: float = 1.0,
    var_floor: float = 1e-3,
    min_var: float = 1e-12,
    backend: Literal["auto", "sklearn", "numpy"] = "auto",
) -> tuple[Feature, ...]:
    """Estimate ``P(F_k | H)`` for every feature from training observations.

    Parameters
    ----------
    X : array-like of shape (n, K)
        Feature values, NaN where hidden (hidden values are ignored).
    y : array-like of shape (n,)
        Class of each row.
    kinds : "categorical", "gaussian", or a sequence of K of them
    n_hypotheses : int, optional
        Default ``max(y) + 1``; every class needs an observation.
    n_values : int or sequence of (int or None), optional
        Number of categories per categorical feature; default the largest code seen plus one.
    alpha : float, default 1
        Laplace smoothing of the categorical tables (``> 0``).
    var_floor, min_var : float
        Gaussian variance floor ``max(var_floor * pooled_var_k, min_var)``.
    backend : {"auto", "sklearn", "numpy"}
        Who counts; both give the same estimates.

    Returns
    -------
    tuple of Categorical or Gaussian, length K
    """
    data = check_training_data(X, y, None, kinds=kinds, n_hypotheses=n_hypotheses)
    if not (np.isfinite(alpha) and alpha > 0):
        raise InvalidProblem(f"alpha = {alpha!r}: Laplace smoothing needs alpha > 0")
    if not (np.isfinite(var_floor) and var_floor >= 0 and np.isfinite(min_var) and min_var > 0):
        raise InvalidProblem(
            f"var_floor = {var_floor!r}, min_var = {min_var!r}: need var_floor >= 0, min_var > 0"
        )
    k = data.X.shape[1]
    nv: list[int | None]
    if n_values is None or isinstance(n_values, (int, np.integer)):
        nv = [None if n_values is None else int(n_values)] * k
    else:
        nv = [None if v is None else int(v) for v in n_values]
        if len(nv) != k:
            raise InvalidProblem(f"n_values: expected {k} entries, one per feature, got {len(nv)}")
    sk = _use_sklearn(backend)
    n_h = data.n_hypotheses
    out: list[Feature] = []
    for j in range(k):  # features differ in kind; this runs once, at training time
        col = data.X[:, j]
        vis = ~np.isnan(col)
        xs, ys = col[vis], data.y[vis]
        if data.kinds[j] == "categorical":
            seen = int(xs.max()) + 1 if xs.size else 1
            v = seen if nv[j] is None else nv[j]
            if v is None or v < seen:
                raise InvalidProblem(
                    f"n_values[{j}] = {v}: feature {j} has training code {seen - 1}, need at "
                    f"least {seen} values"
                )
            out.append(Categorical(_categorical_table(xs, ys, n_h, v, alpha, sk), name=f"f{j}"))
        else:
            mean, var = _gaussian_params(xs, ys, n_h, sk)
            pooled_var = float(xs.var()) if xs.size else 1.0
            pooled_mean = float(xs.mean()) if xs.size else 0.0
            missing = np.isnan(mean)
            mean[missing] = pooled_mean
            var[missing] = pooled_var
            # a constant feature is the same under every class: unit variance keeps test values
            # off the constant from producing huge, cancelling log-densities
            floor = var_floor * pooled_var if pooled_var > 0 else 1.0
            var = np.maximum(var, max(floor, min_var))
            out.append(Gaussian(mean, np.sqrt(var), min_std=float(np.sqrt(min_var)), name=f"f{j}"))
    return tuple(out)


def fit_visibility(
    X: ArrayLike,
    y: ArrayLike,
    views: ArrayLike,
    *,
    n_hypotheses: int | None = None,
    n_views: int | None = None,
    per_class: bool = True,
    alpha: float = 1.0,
) -> NDArray[np.float64]:
    """Estimate ``q[m, k, h] = P(feature k visible from view m | h)`` (see the module docstring).

    Returns
    -------
    ndarray of shape (n_views, K, n_hypotheses)
    """
    x = as_float_array("X", X, ndim=2)
    data = check_training_data(
        x, y, views, kinds="gaussian", n_hypotheses=n_hypotheses, n_views=n_views
    )
    if not (np.isfinite(alpha) and alpha >= 0):
        raise InvalidProblem(f"alpha = {alpha!r}: expected a number >= 0")
    n_v, n_h, k = data.n_views, data.n_hypotheses, x.shape[1]
    cell = data.views * n_h + data.y  # (n,)
    n_obs = np.bincount(cell, minlength=n_v * n_h).reshape(n_v, n_h).astype(np.float64)
    flat = np.zeros((n_v * n_h, k))
    np.add.at(flat, cell, (~np.isnan(x)).astype(np.float64))
    seen = flat.reshape(n_v, n_h, k).transpose(0, 2, 1)  # (M, K, N)
    pooled = (seen.sum(axis=2) + alpha) / (n_obs.sum(axis=1)[:, None] + 2 * alpha)  # (M, K)
    if per_class:
        with np.errstate(invalid="ignore", divide="ignore"):
            q = (seen + alpha) / (n_obs[:, None, :] + 2 * alpha)
        q = np.where(n_obs[:, None, :] > 0, q, pooled[:, :, None])
    else:
        q = np.broadcast_to(pooled[:, :, None], (n_v, k, n_h)).copy()
    never = seen.sum(axis=2) == 0  # (M, K): not in G(m)
    q[never] = 0.0
    return q


def fit_feature_model(
    X: ArrayLike,
    y: ArrayLike,
    views: ArrayLike,
    *,
    kinds: Sequence[str] | str,
    n_hypotheses: int | None = None,
    n_views: int | None = None,
    n_values: Sequence[int | None] | int | None = None,
    alpha: float = 1.0,
    var_floor: float = 1e-3,
    min_var: float = 1e-12,
    visibility: Literal["class", "view"] | ArrayLike = "class",
    visibility_alpha: float = 1.0,
    backend: Literal["auto", "sklearn", "numpy"] = "auto",
    **model_kwargs: Any,
) -> FeatureModel:
    """Learn features (:func:`fit_features`) and visibility (:func:`fit_visibility`) in one call.

    ``visibility`` is ``"class"`` (per-class rates), ``"view"`` (pooled over classes) or a fixed
    visibility array passed to the model unchanged. ``model_kwargs`` go to
    :class:`FeatureModel` (``exact_limit``, ``n_mc_samples``, ``seed``, ``estimator``).

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[0.0], [0.0], [1.0], [1.0], [np.nan]])
    >>> model = fit_feature_model(X, [0, 0, 1, 1, 1], [0, 0, 0, 0, 0], kinds="categorical")
    >>> model.features[0].probs.round(3)  # Laplace: (2 + 1) / (2 + 2), (0 + 1) / (2 + 2)
    array([[0.75, 0.25],
           [0.25, 0.75]])
    >>> model.visibility[0, 0].round(3)  # (2 + 1) / (2 + 2), (2 + 1) / (3 + 2)
    array([0.75, 0.6 ])
    """
    data = check_training_data(X, y, views, kinds=kinds, n_hypotheses=n_hypotheses, n_views=n_views)
    feats = fit_features(
        data.X,
        data.y,
        kinds=data.kinds,
        n_hypotheses=data.n_hypotheses,
        n_values=n_values,
        alpha=alpha,
        var_floor=var_floor,
        min_var=min_var,
        backend=backend,
    )
    if isinstance(visibility, str):
        if visibility not in ("class", "view"):
            raise InvalidProblem(
                f"visibility = {visibility!r}: expected 'class', 'view' or an array"
            )
        q = fit_visibility(
            data.X,
            data.y,
            data.views,
            n_hypotheses=data.n_hypotheses,
            n_views=data.n_views,
            per_class=visibility == "class",
            alpha=visibility_alpha,
        )
    else:
        q = np.asarray(visibility, dtype=np.float64)
    return FeatureModel(feats, visibility=q, **model_kwargs)


# -- calibration -------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Calibration:
    """Calibration of a model's posteriors on held-out data.

    Attributes
    ----------
    bin_edges : ndarray of shape (n_bins + 1,)
        Confidence bins on ``[0, 1]``.
    confidence, accuracy : ndarray of shape (n_bins,)
        Mean top-class probability and fraction correct per bin (NaN for empty bins): the
        reliability diagram.
    count : ndarray of shape (n_bins,), int
    ece : float
        Expected calibration error ``sum_b (n_b / n) |accuracy_b - confidence_b|``.
    log_loss : float
        Mean ``-log P(true class | observations)``, nats.
    mean_log_likelihood : float
        Mean held-out ``log P(x | view, true class)`` per observation (a density for continuous
        features).
    accuracy_overall : float
        Fraction of MAP decisions that are correct.
    n : int
        Number of classified items (instances, or observations without ``instances``).
    """

    bin_edges: NDArray[np.float64]
    confidence: NDArray[np.float64]
    accuracy: NDArray[np.float64]
    count: NDArray[np.intp]
    ece: float
    log_loss: float
    mean_log_likelihood: float
    accuracy_overall: float
    n: int


def calibration(
    model: FeatureModel,
    X: ArrayLike,
    y: ArrayLike,
    views: ArrayLike,
    *,
    prior: ArrayLike | None = None,
    instances: ArrayLike | None = None,
    n_bins: int = 10,
) -> Calibration:
    """Reliability of ``model``'s posteriors on held-out observations.

    Each held-out observation (or, with ``instances``, all observations of one instance fused
    by recursive Bayes under the conditional-independence assumption) gives a posterior from
    ``prior`` (default uniform); its top-class probability is binned against whether the top
    class is right.

    Parameters
    ----------
    model : FeatureModel
    X : array-like of shape (n, K)
    y : array-like of shape (n,)
    views : array-like of shape (n,)
    prior : array-like of shape (N,), optional
    instances : array-like of shape (n,), optional
        Instance id of each observation; observations of one instance share its class.
    n_bins : int, default 10
    """
    n_h = model.n_hypotheses
    x = model.check_outcomes("X", X, len(np.asarray(X)))
    yy = _labels("y", y, x.shape[0], n_h, "class")
    vv = _labels("views", views, x.shape[0], model.n_views, "view")
    if isinstance(n_bins, bool) or not isinstance(n_bins, (int, np.integer)) or n_bins < 1:
        raise InvalidProblem(f"n_bins = {n_bins!r}: expected a positive integer")
    pri = np.full(n_h, 1.0 / n_h) if prior is None else as_float_array("prior", prior, ndim=1)
    if pri.shape != (n_h,):
        raise InvalidProblem(f"prior: expected shape ({n_h},), got {pri.shape}")
    ll = model.log_likelihood(vv, x)  # (n, N)
    mean_ll = float(ll[np.arange(yy.size), yy].mean())
    if instances is None:
        joint, labels = ll, yy
    else:
        inst = np.asarray(instances)
        if inst.shape != yy.shape:
            raise InvalidProblem(f"instances: expected shape {yy.shape}, got {inst.shape}")
        ids, code = np.unique(inst, return_inverse=True)
        joint = np.zeros((ids.size, n_h))
        np.add.at(joint, code, ll)
        labels = np.full(ids.size, -1)
        labels[code] = yy
        if (labels[code] != yy).any():
            i = int(np.argmax(labels[code] != yy))
            raise InvalidProblem(
                f"y[{i}] = {int(yy[i])}: instance {ids[code[i]]!r} has observations of "
                "different classes"
            )
    with np.errstate(divide="ignore"):
        lj = joint + np.log(pri)[None]
    norm = logsumexp(lj, axis=1)
    if not np.isfinite(norm).all():
        i = int(np.argmax(~np.isfinite(norm)))
        raise InvalidProblem(f"item {i}: its observations have probability 0 under every class")
    post = np.exp(lj - norm[:, None])
    top = post.argmax(axis=1)
    conf = post.max(axis=1)
    correct = (top == labels).astype(np.float64)
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    b = np.clip(np.searchsorted(edges, conf, side="right") - 1, 0, n_bins - 1)
    count = np.bincount(b, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        c_bin = np.bincount(b, weights=conf, minlength=n_bins) / count
        a_bin = np.bincount(b, weights=correct, minlength=n_bins) / count
    nz = count > 0
    ece = float((count[nz] / conf.size * np.abs(a_bin[nz] - c_bin[nz])).sum())
    with np.errstate(divide="ignore"):
        log_loss = float(-np.log(post[np.arange(labels.size), labels]).mean())
    return Calibration(
        edges,
        c_bin,
        a_bin,
        count.astype(np.intp),
        ece,
        log_loss,
        mean_ll,
        float(correct.mean()),
        int(conf.size),
    )
