"""Continuous locations: predict informativeness or likelihood parameters at untried views.

The paper (Section 5.2) predicted how informative a sonar frame would be from the hand-labelled
training frames, "weighted by their distance ... A squared exponential weighting was used":
a Nadaraya-Watson estimator. :class:`NadarayaWatson` is that estimator, with the bandwidth
chosen by leave-one-out cross-validation; :class:`GaussianProcess` is the principled version
(scikit-learn's ``GaussianProcessRegressor``, ``Constant * RBF + White`` kernel with
hyperparameters fitted by marginal likelihood). Both predict a mean and a standard deviation.

Locations are rows of ``d`` numbers, e.g. ``(x, y, z, heading)``. Each dimension has a scale
(default: its standard deviation, so the dimensions are comparable); ``circular`` dimensions
(headings) are compared by their wrapped difference (Nadaraya-Watson) or embedded as
``(cos, sin)`` (Gaussian process), with period ``period`` (default ``2 pi``; 360 for degrees).

:func:`interpolate_visibility` carries a :class:`~activeclass.models.FeatureModel` from its
training views to new locations by predicting the visibility parameters there;
:func:`predict_information_gain` predicts the gain of untried locations from the gains of the
training views.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import logsumexp

from activeclass._validation import as_float_array, check_finite
from activeclass.errors import InvalidProblem
from activeclass.models.feature import FeatureModel

__all__ = [
    "GaussianProcess",
    "NadarayaWatson",
    "interpolate_visibility",
    "predict_information_gain",
]

_CHUNK_FLOATS = 1 << 22


def _check_x(name: str, x: ArrayLike, d: int | None) -> NDArray[np.float64]:
    arr = as_float_array(name, x, ndim=(1, 2))
    if arr.ndim == 1:
        arr = arr[:, None]
    check_finite(name, arr)
    if d is not None and arr.shape[1] != d:
        raise InvalidProblem(
            f"{name}: expected {d} columns (the dimension of the training locations), got "
            f"shape {arr.shape}"
        )
    return arr


def _circular_dims(circular: Sequence[int] | None, d: int) -> NDArray[np.intp]:
    c = np.asarray([] if circular is None else list(circular), dtype=np.intp).reshape(-1)
    bad = (c < 0) | (c >= d)
    if bad.any():
        raise InvalidProblem(
            f"circular: dimension {int(c[bad][0])} out of range for {d}-dimensional locations"
        )
    return np.unique(c)


def _combine(per_dim: NDArray[np.float64], mult: NDArray[np.float64]) -> NDArray[np.float64]:
    """``sum_j per_dim[j] / mult[j]**2`` (an infinite multiplier drops dimension ``j``)."""
    d2 = np.tensordot(1.0 / mult**2, per_dim, axes=1)
    np.fill_diagonal(d2, np.inf)  # leave one out
    return d2


def _loo_error(d2: NDArray[np.float64], bw: float, ys: NDArray[np.float64]) -> float:
    """Mean leave-one-out squared error (``d2`` has ``inf`` on its diagonal)."""
    lw = -0.5 * d2 / bw**2
    w = np.exp(lw - logsumexp(lw, axis=1, keepdims=True))
    return float(((w @ ys - ys) ** 2).sum(axis=1).mean())


class NadarayaWatson:
    """Squared-exponential Nadaraya-Watson regression with cross-validated bandwidth.

    .. math:: \\hat y(x) = \\frac{\\sum_i w_i(x)\\, y_i}{\\sum_i w_i(x)}, \\qquad
              w_i(x) = \\exp\\left(-\\frac{\\lVert (x - x_i) / s \\rVert^2}{2 \\beta^2}\\right),

    with per-dimension scales ``s`` (wrapped differences on circular dimensions) and bandwidth
    ``beta``. Weights are normalized in log space, so a location far from every training point
    gets its nearest neighbours' value rather than ``0 / 0``.

    Parameters
    ----------
    bandwidth : float, optional
        ``beta`` in scaled units. ``None``: leave-one-out cross-validation over
        ``n_candidates`` values log-spaced between 1/50 and 2 times the median scaled distance
        between training points (the LOO squared error of standardized outputs is minimized).
    scales : sequence of float, optional
        Default: the standard deviation of each dimension (circular: the circular standard
        deviation, in radians of the period); 1 for a constant dimension.
    circular : sequence of int, optional
        Dimensions that wrap around with ``period``.
    period : float, default 2 pi
    n_candidates : int, default 30
    per_dimension : bool, default False
        With ``bandwidth=None``, also cross-validate each dimension's scale (coordinate search
        over ``x 1/4 .. x 4`` of the initial scale, or dropping the dimension: scale ``inf``),
        two rounds, re-choosing the bandwidth after each. ``scales_`` holds the result.

    Attributes
    ----------
    bandwidth_ : float
    scales_ : ndarray of shape (d,)
    cv_bandwidths_, cv_errors_ : ndarray of shape (n_candidates,) (only when cross-validated)
    cv_error_ : float
        The chosen model's leave-one-out squared error (standardized outputs).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.linspace(0, 1, 30)
    >>> nw = NadarayaWatson().fit(x, np.sin(2 * np.pi * x))
    >>> mean, std = nw.predict([[0.25]], return_std=True)
    >>> bool(abs(mean[0] - 1.0) < 0.1)
    True
    """

    def __init__(
        self,
        bandwidth: float | None = None,
        *,
        scales: Sequence[float] | None = None,
        circular: Sequence[int] | None = None,
        period: float = 2 * np.pi,
        n_candidates: int = 30,
        per_dimension: bool = False,
    ) -> None:
        self.bandwidth = bandwidth
        self.scales = scales
        self.circular = circular
        self.period = period
        self.n_candidates = n_candidates
        self.per_dimension = per_dimension

    # -- distances ---------------------------------------------------------------------------
    def _diff(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        diff = a[:, None, :] - b[None, :, :]
        if self._circ.size:
            p = self.period
            diff[..., self._circ] = (diff[..., self._circ] + p / 2) % p - p / 2
        return diff

    def _per_dim_sq(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(d, len(a), len(b))`` squared differences in units of the initial scales."""
        diff = self._diff(a, b) / self.scales_
        return np.moveaxis(diff * diff, -1, 0)

    def _sq_dist(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """Squared scaled distances ``(len(a), len(b))`` (a dropped dimension has scale inf)."""
        diff = self._diff(a, b) / self.scales_
        return (diff * diff).sum(axis=-1)

    def fit(self, X: ArrayLike, y: ArrayLike) -> NadarayaWatson:
        """Store the training locations ``X (n, d)`` and values ``y (n,)`` or ``(n, p)``."""
        x = _check_x("X", X, None)
        yy = as_float_array("y", y, ndim=(1, 2))
        check_finite("y", yy)
        if yy.shape[0] != x.shape[0]:
            raise InvalidProblem(
                f"y: expected {x.shape[0]} rows, one per location in X, got shape {yy.shape}"
            )
        if x.shape[0] < 2:
            raise InvalidProblem(f"X: need at least 2 training locations, got {x.shape[0]}")
        if not (np.isfinite(self.period) and self.period > 0):
            raise InvalidProblem(f"period = {self.period!r}: must be positive")
        d = x.shape[1]
        self._circ = _circular_dims(self.circular, d)
        if self.scales is None:
            s = x.std(axis=0)
            if self._circ.size:
                ang = x[:, self._circ] * (2 * np.pi / self.period)
                r = np.hypot(np.cos(ang).mean(axis=0), np.sin(ang).mean(axis=0))
                circ_sd = np.sqrt(-2 * np.log(np.clip(r, 1e-12, 1.0)))
                s[self._circ] = circ_sd * self.period / (2 * np.pi)
            s = np.where(s > 0, s, 1.0)
        else:
            s = as_float_array("scales", self.scales, ndim=1)
            if s.shape != (d,) or not (np.isfinite(s).all() and (s > 0).all()):
                raise InvalidProblem(
                    f"scales: expected {d} positive numbers, one per dimension, got {self.scales!r}"
                )
        self.scales_ = s
        self.X_ = x
        self.y_ = yy
        self._multi = yy.ndim == 2
        y2 = yy if self._multi else yy[:, None]
        self._y2 = y2
        if self.bandwidth is not None:
            bw = float(self.bandwidth)
            if not (np.isfinite(bw) and bw > 0):
                raise InvalidProblem(f"bandwidth = {self.bandwidth!r}: must be positive")
            self.bandwidth_ = bw
            return self
        sd = y2.std(axis=0)
        ys = y2 / np.where(sd > 0, sd, 1.0)
        per_dim = self._per_dim_sq(x, x)  # (d, n, n) squared scaled differences
        d2 = _combine(per_dim, np.ones(d))
        pos = d2[(d2 > 0) & np.isfinite(d2)]
        ref = float(np.sqrt(np.median(pos))) if pos.size else 1.0
        cands = np.geomspace(ref / 50, 2 * ref, int(self.n_candidates))
        errors = np.array([_loo_error(d2, bw, ys) for bw in cands])
        bw = float(cands[int(np.argmin(errors))])
        if self.per_dimension and d > 1:
            # coordinate search on each dimension's scale (x 1/4 .. 4, or dropped), then the
            # bandwidth again; the LOO error never increases
            factors = np.array([0.25, 0.5, 1.0, 2.0, 4.0, np.inf])
            mult = np.ones(d)
            best = float(errors.min())
            for _ in range(2):
                for j in range(d):
                    trial = []
                    for f in factors:
                        m = mult.copy()
                        m[j] = mult[j] * f
                        trial.append(_loo_error(_combine(per_dim, m), bw, ys))
                    k = int(np.argmin(trial))
                    if trial[k] < best:
                        best, mult[j] = trial[k], mult[j] * factors[k]
                d2 = _combine(per_dim, mult)
                errors = np.array([_loo_error(d2, c, ys) for c in cands])
                if errors.min() < best:
                    best, bw = float(errors.min()), float(cands[int(np.argmin(errors))])
            self.scales_ = s * mult
            self.cv_error_ = best
        else:
            self.cv_error_ = float(errors.min())
        self.cv_bandwidths_ = cands
        self.cv_errors_ = errors
        self.bandwidth_ = bw
        return self

    def _weights(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        lw = -0.5 * self._sq_dist(x, self.X_) / self.bandwidth_**2
        return np.exp(lw - logsumexp(lw, axis=1, keepdims=True))

    def predict(
        self, X: ArrayLike, *, return_std: bool = False
    ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Predicted values at ``X (n_new, d)``: shape ``(n_new,)`` or ``(n_new, p)``.

        With ``return_std``, also the predictive standard deviation of a new observation,
        ``sqrt(s^2 (1 + sum_i w_i^2))`` with normalized weights ``w`` and the locally weighted
        variance ``s^2 = sum_i w_i (y_i - yhat)^2`` (spread of the neighbours plus the standard
        error of their weighted mean; ``1 / sum_i w_i^2`` is the effective number of neighbours).
        """
        if not hasattr(self, "bandwidth_"):
            raise InvalidProblem("NadarayaWatson: call fit(X, y) before predict")
        x = _check_x("X", X, self.X_.shape[1])
        n_new, n = x.shape[0], self.X_.shape[0]
        p = self._y2.shape[1]
        mean = np.empty((n_new, p))
        std = np.empty((n_new, p))
        step = max(1, _CHUNK_FLOATS // max(n * x.shape[1], 1))
        for i in range(0, n_new, step):
            w = self._weights(x[i : i + step])
            mu = w @ self._y2
            var = np.maximum(w @ (self._y2 * self._y2) - mu * mu, 0.0)
            mean[i : i + step] = mu
            std[i : i + step] = np.sqrt(var * (1.0 + (w * w).sum(axis=1, keepdims=True)))
        if not self._multi:
            mean, std = mean[:, 0], std[:, 0]
        return (mean, std) if return_std else mean

    def effective_sample_size(self, X: ArrayLike) -> NDArray[np.float64]:
        """``1 / sum_i w_i(x)^2`` at every row of ``X``: how many training points a prediction
        rests on (1 far from the data)."""
        x = _check_x("X", X, self.X_.shape[1])
        w = self._weights(x)
        return 1.0 / (w * w).sum(axis=1)


class GaussianProcess:
    """Gaussian-process regression of a value over locations (scikit-learn, optional).

    Kernel ``Constant * RBF(anisotropic) + White``; hyperparameters by maximum marginal
    likelihood. Linear dimensions are standardized, circular ones embedded as
    ``(cos, sin)`` of ``2 pi x / period``. Far from the data the standard deviation returns to
    the prior's, unlike Nadaraya-Watson.

    Parameters
    ----------
    circular : sequence of int, optional
    period : float, default 2 pi
    n_restarts : int, default 0
        Extra optimizer restarts (they need ``rng`` in :meth:`fit`).
    normalize_y : bool, default True
    """

    def __init__(
        self,
        *,
        circular: Sequence[int] | None = None,
        period: float = 2 * np.pi,
        n_restarts: int = 0,
        normalize_y: bool = True,
    ) -> None:
        self.circular = circular
        self.period = period
        self.n_restarts = n_restarts
        self.normalize_y = normalize_y

    def _embed(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        lin = np.setdiff1d(np.arange(x.shape[1]), self._circ)
        parts = [(x[:, lin] - self._mu) / self._sd]
        if self._circ.size:
            ang = x[:, self._circ] * (2 * np.pi / self.period)
            parts += [np.cos(ang), np.sin(ang)]
        return np.concatenate(parts, axis=1)

    def fit(
        self, X: ArrayLike, y: ArrayLike, *, rng: np.random.Generator | None = None
    ) -> GaussianProcess:
        """Fit to locations ``X (n, d)`` and values ``y (n,)`` or ``(n, p)``."""
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        x = _check_x("X", X, None)
        yy = as_float_array("y", y, ndim=(1, 2))
        check_finite("y", yy)
        if yy.shape[0] != x.shape[0]:
            raise InvalidProblem(
                f"y: expected {x.shape[0]} rows, one per location in X, got shape {yy.shape}"
            )
        if self.n_restarts and rng is None:
            raise InvalidProblem("rng: optimizer restarts are random; pass rng to fit")
        self._circ = _circular_dims(self.circular, x.shape[1])
        lin = np.setdiff1d(np.arange(x.shape[1]), self._circ)
        self._mu = x[:, lin].mean(axis=0)
        sd = x[:, lin].std(axis=0)
        self._sd = np.where(sd > 0, sd, 1.0)
        self._d = x.shape[1]
        z = self._embed(x)
        kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(
            np.ones(z.shape[1]), (1e-2, 1e3)
        ) + WhiteKernel(1e-2, (1e-8, 1e1))
        seed = None if rng is None else int(rng.integers(2**31 - 1))
        self.gp_ = GaussianProcessRegressor(
            kernel,
            normalize_y=self.normalize_y,
            n_restarts_optimizer=int(self.n_restarts),
            random_state=seed,
        ).fit(z, yy)
        return self

    def predict(
        self, X: ArrayLike, *, return_std: bool = False
    ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Posterior mean (and predictive standard deviation, observation noise included)."""
        if not hasattr(self, "gp_"):
            raise InvalidProblem("GaussianProcess: call fit(X, y) before predict")
        x = _check_x("X", X, self._d)
        res = self.gp_.predict(self._embed(x), return_std=return_std)
        if return_std:
            mean, std = res
            return np.asarray(mean), np.asarray(std)
        return np.asarray(res)


def interpolate_visibility(
    model: FeatureModel,
    locations: ArrayLike,
    new_locations: ArrayLike,
    *,
    predictor: Any = None,
) -> FeatureModel:
    """The model's features seen from ``new_locations``, visibility predicted from its views.

    Parameters
    ----------
    model : FeatureModel
        Its view ``m`` was taken at ``locations[m]``.
    locations : array-like of shape (model.n_views, d)
    new_locations : array-like of shape (n_new, d)
    predictor : object with ``fit(X, y)`` and ``predict(X)``, optional
        Default ``NadarayaWatson()``. Predictions are clipped to ``[0, 1]``.

    Returns
    -------
    FeatureModel with ``n_new`` views.
    """
    loc = _check_x("locations", locations, None)
    if loc.shape[0] != model.n_views:
        raise InvalidProblem(
            f"locations: expected {model.n_views} rows, one per view of the model, got "
            f"{loc.shape[0]}"
        )
    new = _check_x("new_locations", new_locations, loc.shape[1])
    m, k, n = model.visibility.shape
    pred = NadarayaWatson() if predictor is None else predictor
    pred.fit(loc, model.visibility.reshape(m, k * n))
    q = np.clip(np.asarray(pred.predict(new)).reshape(new.shape[0], k, n), 0.0, 1.0)
    return model.with_visibility(q)


def predict_information_gain(
    model: FeatureModel,
    locations: ArrayLike,
    new_locations: ArrayLike,
    *,
    probs: ArrayLike | None = None,
    predictor: Any = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Predicted information gain (mean, std) of untried locations from the model's views.

    The gain of every training view under ``probs`` (default uniform) is regressed on its
    location with ``predictor`` (default ``NadarayaWatson()``) and predicted at
    ``new_locations``, shape ``(n_new,)`` each.
    """
    loc = _check_x("locations", locations, None)
    if loc.shape[0] != model.n_views:
        raise InvalidProblem(
            f"locations: expected {model.n_views} rows, one per view of the model, got "
            f"{loc.shape[0]}"
        )
    n = model.n_hypotheses
    p = np.full(n, 1.0 / n) if probs is None else as_float_array("probs", probs, ndim=1)
    ig = model.information_gain(p)
    pred = NadarayaWatson() if predictor is None else predictor
    pred.fit(loc, ig)
    mean, std = pred.predict(new_locations, return_std=True)
    return np.asarray(mean), np.asarray(std)
