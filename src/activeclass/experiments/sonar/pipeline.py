"""The paper's sonar pipeline: threshold, predicted informativeness, view orderings, curves.

1. :func:`learn_threshold`: the brightness threshold minimizing misclassified pixels
   (target vs not) over labelled training frames, found exactly by sorting.
2. :class:`PoseKernelRegressor`: a Nadaraya-Watson regressor with a squared-exponential
   kernel on pose distance (position and heading), bandwidths by leave-one-out
   cross-validation; it predicts the expected number of target pixels of a test frame from
   the training frames' counts. (A small local implementation; the kernel predictors of
   :mod:`activeclass.models.kernel` can replace it.)
3. :func:`orderings`: ``predicted-informativeness``, ``random``, ``initial``,
   ``min-distance``, ``max-angle``.
4. :func:`cumulative_curves` and :func:`views_to_reach`: the cumulative number of correctly
   classified target pixels against the number of views, and the views needed to reach a
   target count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from activeclass.errors import InvalidProblem

__all__ = [
    "ORDERING_NAMES",
    "PoseKernelRegressor",
    "ThresholdResult",
    "correct_target_pixels",
    "cumulative_curves",
    "learn_threshold",
    "orderings",
    "pose_sq_distances",
    "view_angles",
    "views_to_reach",
]

#: Names of the orderings :func:`orderings` returns.
ORDERING_NAMES = ("predicted-informativeness", "random", "initial", "min-distance", "max-angle")


@dataclass(frozen=True)
class ThresholdResult:
    """A learned brightness threshold: pixels strictly brighter are classified as target.

    Attributes
    ----------
    threshold : float
    n_errors : int
        Misclassified pixels on the data it was learned from.
    n_pixels : int
    accuracy : float
        ``1 - n_errors / n_pixels``.
    """

    threshold: float
    n_errors: int
    n_pixels: int
    accuracy: float


def learn_threshold(images: np.ndarray, masks: np.ndarray) -> ThresholdResult:
    """Threshold minimizing misclassified pixels, found exactly.

    With pixels sorted by brightness, classifying the top ones as target gives, for a cut
    after the k-th pixel in ascending order, ``errors = (#target among the first k) +
    (#background after k)``; the minimum over cuts between distinct values is taken and the
    threshold is placed midway between the two values either side of the cut.

    Parameters
    ----------
    images : ndarray of shape (n_frames, rows, cols) or any shape
    masks : bool ndarray of the same shape
        True on target pixels.

    Returns
    -------
    ThresholdResult

    Examples
    --------
    >>> import numpy as np
    >>> res = learn_threshold(np.array([0.1, 0.2, 0.9, 1.0]), np.array([0, 0, 1, 1], bool))
    >>> float(res.threshold), res.n_errors
    (0.55, 0)
    """
    x = np.asarray(images, dtype=np.float64).ravel()
    y = np.asarray(masks).ravel()
    if x.shape != y.shape:
        raise InvalidProblem(
            f"images and masks must have the same shape, got {np.shape(images)} and {np.shape(masks)}"
        )
    if x.size == 0:
        raise InvalidProblem("learn_threshold needs at least one pixel, got 0")
    if not np.all(np.isfinite(x)):
        bad = int(np.flatnonzero(~np.isfinite(x))[0])
        raise InvalidProblem(f"images must be finite; flat index {bad} is {x[bad]!r}")
    y = y.astype(bool)
    n = x.size
    xs = np.sort(x)
    # Cut k in 0..n: the first k pixels (ascending) are background. Only cuts between
    # distinct values (or at the ends) are realizable by a threshold; at such a cut the
    # target pixels below it are those with a smaller value, whatever the order within ties,
    # so a sort of the values and one of the (few) target values suffice:
    # errors = targets below + background above = 2 * below + (n - k) - n_targets.
    valid = np.ones(n + 1, dtype=bool)
    valid[1:-1] = xs[1:] > xs[:-1]
    targets = np.sort(x[y])
    errors = np.empty(n + 1, dtype=np.int64)
    errors[:-1] = np.searchsorted(targets, xs, side="left")
    errors[-1] = targets.size
    errors *= 2
    errors -= np.arange(n + 1)
    errors += n - targets.size
    errors[~valid] = np.iinfo(np.int64).max
    k = int(np.argmin(errors))
    if k == 0:
        thr = float(xs[0]) - 1e-6
    elif k == x.size:
        thr = float(xs[-1])
    else:
        thr = 0.5 * float(xs[k - 1] + xs[k])
    n_err = int(errors[k])
    return ThresholdResult(
        threshold=thr, n_errors=n_err, n_pixels=int(x.size), accuracy=1.0 - n_err / x.size
    )


def correct_target_pixels(images: np.ndarray, masks: np.ndarray, threshold: float) -> np.ndarray:
    """Per frame, the number of target pixels classified as target, shape (n_frames,)."""
    images = np.asarray(images)
    masks = np.asarray(masks, dtype=bool)
    if images.shape != masks.shape or images.ndim != 3:
        raise InvalidProblem(
            f"images and masks must both have shape (n_frames, rows, cols), got {images.shape}"
            f" and {masks.shape}"
        )
    return ((images > threshold) & masks).sum(axis=(1, 2))


# -- kernel prediction ----------------------------------------------------------------------


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def pose_sq_distances(
    a: np.ndarray, b: np.ndarray, position_scale: float, heading_scale: float
) -> np.ndarray:
    """Scaled squared pose distances.

    :math:`d^2 = \\lVert p_a - p_b \\rVert^2 / \\ell_p^2 + \\operatorname{wrap}(\\psi_a - \\psi_b)^2 / \\ell_\\psi^2`.

    Parameters
    ----------
    a : ndarray of shape (n_a, 4)
    b : ndarray of shape (n_b, 4)
        Poses ``[x, y, z, heading]``.
    position_scale, heading_scale : float
        :math:`\\ell_p` (m) and :math:`\\ell_\\psi` (rad).

    Returns
    -------
    ndarray of shape (n_a, n_b)
    """
    dp2, dh2 = _pose_sq_parts(a, b)
    return dp2 / position_scale**2 + dh2 / heading_scale**2


def _pose_sq_parts(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unscaled squared position and wrapped heading differences, each of shape (n_a, n_b)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    dp = a[:, None, :3] - b[None, :, :3]
    return np.einsum("ijk,ijk->ij", dp, dp), _wrap(a[:, None, 3] - b[None, :, 3]) ** 2


def _nw(sq: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Nadaraya-Watson average over the last axis with weights exp(-sq / 2), stabilized."""
    logw = -0.5 * sq
    m = np.max(logw, axis=-1, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    w = np.exp(logw - m)
    return (w @ values) / w.sum(axis=-1)


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity
class PoseKernelRegressor:
    """Squared-exponential Nadaraya-Watson regression on poses.

    :math:`\\hat f(q) = \\sum_i w_i(q) y_i / \\sum_i w_i(q)` with
    :math:`w_i(q) = \\exp(-d^2(q, p_i) / 2)` and :func:`pose_sq_distances`.

    Build with :meth:`fit`, which picks ``(position_scale, heading_scale)`` on a grid by
    leave-one-out squared error.

    Attributes
    ----------
    poses : ndarray of shape (n_train, 4)
    values : ndarray of shape (n_train,)
    position_scale, heading_scale : float
    cv_error : float
        Leave-one-out mean squared error at the chosen bandwidths.
    """

    poses: np.ndarray
    values: np.ndarray
    position_scale: float
    heading_scale: float
    cv_error: float = float("nan")

    @classmethod
    def fit(
        cls,
        poses: np.ndarray,
        values: np.ndarray,
        *,
        position_scales: np.ndarray | None = None,
        heading_scales: np.ndarray | None = None,
    ) -> PoseKernelRegressor:
        """Fit, choosing the bandwidths by leave-one-out cross-validation.

        Parameters
        ----------
        poses : ndarray of shape (n_train, 4)
        values : ndarray of shape (n_train,)
        position_scales : ndarray, optional
            Candidate :math:`\\ell_p` (m); default 12 values log-spaced in [0.05, 5].
        heading_scales : ndarray, optional
            Candidate :math:`\\ell_\\psi` (rad); default 10 values log-spaced in [2, 180] deg.
        """
        poses = np.asarray(poses, dtype=float)
        values = np.asarray(values, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 4:
            raise InvalidProblem(f"poses must have shape (n_train, 4), got {poses.shape}")
        if values.shape != (poses.shape[0],):
            raise InvalidProblem(f"values must have shape ({poses.shape[0]},), got {values.shape}")
        if poses.shape[0] < 2:
            raise InvalidProblem(f"need at least 2 training poses, got {poses.shape[0]}")
        ps = np.geomspace(0.05, 5.0, 12) if position_scales is None else np.asarray(position_scales)
        hs = (
            np.deg2rad(np.geomspace(2.0, 180.0, 10))
            if heading_scales is None
            else np.asarray(heading_scales)
        )
        dp2, dh2 = _pose_sq_parts(poses, poses)
        # All (ps, hs) pairs at once: (P, H, n, n); the diagonal is excluded (leave-one-out).
        sq = dp2 / ps[:, None, None, None] ** 2 + dh2 / hs[None, :, None, None] ** 2
        n = poses.shape[0]
        sq[..., np.arange(n), np.arange(n)] = np.inf
        err = ((_nw(sq, values) - values) ** 2).mean(axis=-1)  # (P, H)
        i, j = np.unravel_index(int(np.argmin(err)), err.shape)
        return cls(
            poses=poses,
            values=values,
            position_scale=float(ps[i]),
            heading_scale=float(hs[j]),
            cv_error=float(err[i, j]),
        )

    def predict(self, poses: np.ndarray) -> np.ndarray:
        """Predicted values at ``poses`` of shape (n, 4); returns shape (n,)."""
        poses = np.asarray(poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 4:
            raise InvalidProblem(f"poses must have shape (n, 4), got {poses.shape}")
        sq = pose_sq_distances(poses, self.poses, self.position_scale, self.heading_scale)
        return _nw(sq, self.values)


# -- orderings ------------------------------------------------------------------------------


def view_angles(poses: np.ndarray, target_position: np.ndarray) -> np.ndarray:
    """Angle (rad) between the line of sight to the target and the hull normal (+z).

    Larger is more from the side (the paper's Figure 1 intuition), shape (n,).
    """
    los = np.asarray(poses, dtype=float)[:, :3] - np.asarray(target_position, dtype=float)
    return np.arccos(np.clip(los[:, 2] / np.linalg.norm(los, axis=1), -1.0, 1.0))


def orderings(
    predicted: np.ndarray,
    poses: np.ndarray,
    target_position: np.ndarray | None,
    *,
    rng: np.random.Generator,
    n_random: int = 100,
) -> dict[str, np.ndarray]:
    """The view orderings compared in the paper.

    Parameters
    ----------
    predicted : ndarray of shape (M,)
        Predicted informativeness of each test frame.
    poses : ndarray of shape (M, 4)
        Reported test poses.
    target_position : ndarray of shape (3,) or None
        Without it ``min-distance`` and ``max-angle`` are left out.
    rng : numpy.random.Generator
        For the random orderings (keyword-only).
    n_random : int
        Number of random orderings.

    Returns
    -------
    dict
        Name -> int array of shape (n_orderings, M); ``random`` has ``n_random`` rows, the
        others one. Ties keep recorded order (stable sorts).
    """
    predicted = np.asarray(predicted, dtype=float)
    m = predicted.shape[0]
    out: dict[str, np.ndarray] = {
        "predicted-informativeness": np.argsort(-predicted, kind="stable")[None, :],
        "random": rng.permuted(np.tile(np.arange(m), (n_random, 1)), axis=1),
        "initial": np.arange(m)[None, :],
    }
    if target_position is not None:
        dist = np.linalg.norm(np.asarray(poses)[:, :3] - np.asarray(target_position), axis=1)
        out["min-distance"] = np.argsort(dist, kind="stable")[None, :]
        out["max-angle"] = np.argsort(-view_angles(poses, target_position), kind="stable")[None, :]
    return out


def cumulative_curves(order: np.ndarray, per_view: np.ndarray) -> np.ndarray:
    """Cumulative metric along orderings.

    Parameters
    ----------
    order : int ndarray of shape (n_orderings, M)
    per_view : ndarray of shape (M,)

    Returns
    -------
    ndarray of shape (n_orderings, M)
        ``out[k, j]`` is the metric summed over the first ``j + 1`` views of ordering k.
    """
    return np.cumsum(np.asarray(per_view)[np.asarray(order)], axis=1)


def views_to_reach(curves: np.ndarray, target: float) -> np.ndarray:
    """Views needed for each curve to reach ``target``, shape (n_curves,); NaN if never."""
    curves = np.atleast_2d(np.asarray(curves, dtype=float))
    reached = curves >= target
    first = np.argmax(reached, axis=1) + 1.0
    return np.where(reached.any(axis=1), first, np.nan)
