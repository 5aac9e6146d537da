"""Feature correspondences between noisy depth maps and per-view class templates.

A *template* is the feature set of the noise-free depth map of one class at one viewpoint. A
noisy render of class ``h`` at view ``m`` is matched against the template of every candidate
class at the same view ``m``:

1. nearest-neighbour search of each test descriptor among the template's descriptors, kept if
   it passes Lowe's ratio test (nearest distance < ``ratio`` x second-nearest), and
2. optionally (``max_offset_px``, off by default, as in the paper's description) kept only if
   the two keypoints lie within ``max_offset_px`` pixels of each other: template and test share
   the viewpoint, so a true correspondence cannot move far.

Matches to the true class's template are *correct* correspondences, matches to another class's
template are *false* ones. From several noisy training renders per (class, view),
:func:`fit_observation_model` learns the expected correct and false counts and the observation
model the planners use: the outcome at view ``m`` is the class whose template gets the most
correspondences (ties broken by the mean ratio-test margin), or "none" when no match survives,
and :math:`P(o \\mid h, m)` is the additively smoothed confusion over the training renders.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from activeclass.errors import InvalidProblem
from activeclass.experiments.polyhedra.features import (
    Features,
    depth_to_intensity,
    detect,
    make_detector,
    resolve_detector,
)
from activeclass.experiments.polyhedra.geometry import add_noise

__all__ = [
    "ALPHA_GRID",
    "CorrespondenceTable",
    "ObservationFit",
    "choose_alpha",
    "extract_templates",
    "fit_observation_model",
    "loo_log_likelihood",
    "match_counts",
    "matched_keypoints",
    "measure_correspondences",
    "outcomes",
]


def _stack_templates(templates: Sequence[Features]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pad templates to one array: descriptors (T, K, D), points (T, K, 2), valid mask (T, K)."""
    k = max([len(t) for t in templates] + [1])
    dims = templates[0].descriptors.shape[1]
    desc = np.zeros((len(templates), k, dims), dtype=np.float64)
    pts = np.zeros((len(templates), k, 2), dtype=np.float64)
    valid = np.zeros((len(templates), k), dtype=bool)
    for i, t in enumerate(templates):
        desc[i, : len(t)] = t.descriptors
        pts[i, : len(t)] = t.points
        valid[i, : len(t)] = True
    return desc, pts, valid


def _match_mask(
    query: Features,
    templates: Sequence[Features],
    *,
    ratio: float,
    max_offset_px: float | None,
) -> tuple[np.ndarray, np.ndarray]:
    """Accepted matches ``ok`` (T, Q) and distance ratios ``d1 / d2`` (T, Q; 1 where rejected)."""
    n_t, n_q = len(templates), len(query)
    desc, pts, valid = _stack_templates(templates)
    if n_q == 0 or desc.shape[1] < 2:
        return np.zeros((n_t, n_q), dtype=bool), np.ones((n_t, n_q))
    q = query.descriptors.astype(np.float64)
    # squared distances (T, Q, K) by the expansion |q|^2 + |t|^2 - 2 q.t
    d2 = (
        np.sum(q**2, axis=1)[None, :, None]
        + np.sum(desc**2, axis=2)[:, None, :]
        - 2.0 * np.einsum("qd,tkd->tqk", q, desc)
    )
    d2 = np.where(valid[:, None, :], np.maximum(d2, 0.0), np.inf)
    order = np.argsort(d2, axis=2)[:, :, :2]
    nearest = np.take_along_axis(d2, order, axis=2)  # (T, Q, 2)
    d_1, d_2 = np.sqrt(nearest[..., 0]), np.sqrt(nearest[..., 1])
    ok = np.isfinite(d_2) & (d_1 < ratio * d_2)
    if max_offset_px is not None:
        matched_pts = np.take_along_axis(pts, order[..., :1], axis=1)  # (T, Q, 2)
        offset = np.linalg.norm(matched_pts - query.points[None, :, :], axis=2)
        ok &= offset <= max_offset_px
    rel = np.divide(d_1, d_2, out=np.ones_like(d_1), where=ok & (d_2 > 0))
    return ok, rel


def matched_keypoints(
    query: Features,
    templates: Sequence[Features],
    *,
    ratio: float = 0.8,
    max_offset_px: float | None = None,
) -> np.ndarray:
    """Which query keypoints correspond to each template; bool array of shape (n_templates, Q).

    Same rule as :func:`match_counts` (whose counts are the row sums).
    """
    return _match_mask(query, templates, ratio=ratio, max_offset_px=max_offset_px)[0]


def match_counts(
    query: Features,
    templates: Sequence[Features],
    *,
    ratio: float = 0.8,
    max_offset_px: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Correspondences of ``query`` with each template (ratio test and offset gate).

    Parameters
    ----------
    query : Features
        Features of the test image.
    templates : sequence of Features, length n_templates
        One template per candidate class, all from the same viewpoint as ``query``.
    ratio : float, default 0.8
        Lowe's ratio-test threshold in (0, 1]. A template with fewer than two descriptors
        admits no ratio test and yields no correspondences.
    max_offset_px : float or None, default None
        Largest allowed distance between matched keypoints, in pixels.

    Returns
    -------
    counts : ndarray of shape (n_templates,), int64
        Number of query descriptors matched to each template.
    margin : ndarray of shape (n_templates,), float64
        Mean of ``1 - d1 / d2`` over the surviving matches (0 when there are none), in [0, 1];
        larger means more distinctive matches. Used only to break ties between classes.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> desc = rng.normal(size=(5, 8)).astype(np.float32)
    >>> pts = rng.uniform(0, 64, size=(5, 2)).astype(np.float32)
    >>> tmpl = Features(pts, np.ones(5, np.float32), desc)
    >>> ambiguous = Features(pts, np.ones(5, np.float32), np.repeat(desc[:1], 5, axis=0))
    >>> counts, margin = match_counts(tmpl, [tmpl, ambiguous])  # d1 == d2 fails the ratio test
    >>> counts.tolist()
    [5, 0]
    """
    if not 0 < ratio <= 1:
        raise InvalidProblem(f"ratio must lie in (0, 1], got {ratio!r}")
    if max_offset_px is not None and not max_offset_px >= 0:
        raise InvalidProblem(f"max_offset_px must be >= 0 or None, got {max_offset_px!r}")
    n_t = len(templates)
    if n_t == 0:
        raise InvalidProblem("templates must not be empty")
    for i, t in enumerate(templates):
        if t.descriptors.shape[1] != query.descriptors.shape[1]:
            raise InvalidProblem(
                f"templates[{i}] has {t.descriptors.shape[1]}-dimensional descriptors, "
                f"the query has {query.descriptors.shape[1]}"
            )
    ok, rel = _match_mask(query, templates, ratio=ratio, max_offset_px=max_offset_px)
    counts = ok.sum(axis=1)
    margin_sum = np.where(ok, 1.0 - rel, 0.0).sum(axis=1)
    margin = np.divide(margin_sum, counts, out=np.zeros(n_t), where=counts > 0)
    return counts.astype(np.int64), margin


@dataclass(frozen=True, eq=False)
class CorrespondenceTable:
    """Correspondence counts of noisy renders against every class's template.

    Attributes
    ----------
    classes : tuple of str, length n_classes
        Class names; index ``h`` of the axes below.
    counts : ndarray of shape (n_classes, n_views, n_renders, n_classes), int64
        ``counts[h, m, r, j]``: correspondences of noisy render ``r`` of class ``h`` at view
        ``m`` with the template of class ``j`` at view ``m``.
    margin : ndarray of shape (n_classes, n_views, n_renders, n_classes), float64
        Mean ratio-test margin of those correspondences (tie-breaker, see :func:`match_counts`).
    n_keypoints : ndarray of shape (n_classes, n_views, n_renders), int64
        Keypoints detected in each noisy render.
    detector : str
        The detector that ran.
    """

    classes: tuple[str, ...]
    counts: np.ndarray = field(repr=False)
    margin: np.ndarray = field(repr=False)
    n_keypoints: np.ndarray = field(repr=False)
    detector: str = "sift"

    @property
    def n_views(self) -> int:
        """Number of views ``M``."""
        return int(self.counts.shape[1])

    @property
    def n_renders(self) -> int:
        """Number of renders per class and view."""
        return int(self.counts.shape[2])

    def subset(self, classes: Sequence[str]) -> CorrespondenceTable:
        """The table restricted to ``classes`` (as true classes and as templates), in that order."""
        idx = []
        for i, c in enumerate(classes):
            if c not in self.classes:
                raise InvalidProblem(f"classes[{i}] = {c!r} is not one of {self.classes}")
            idx.append(self.classes.index(c))
        ix = np.asarray(idx)
        return CorrespondenceTable(
            classes=tuple(classes),
            counts=self.counts[ix][..., ix],
            margin=self.margin[ix][..., ix],
            n_keypoints=self.n_keypoints[ix],
            detector=self.detector,
        )

    def correct(self) -> np.ndarray:
        """Correct correspondences ``counts[h, m, r, h]``; shape (n_classes, n_views, n_renders)."""
        n = len(self.classes)
        return self.counts[np.arange(n), :, :, np.arange(n)]

    def false(self) -> np.ndarray:
        """False correspondences (to every other class); shape (n_classes, n_views, n_renders)."""
        return self.counts.sum(axis=3) - self.correct()


def outcomes(counts: np.ndarray, margin: np.ndarray) -> np.ndarray:
    """Observed outcome per render: the best-matching class, or ``n_classes`` for "none".

    Parameters
    ----------
    counts, margin : ndarray of shape (..., n_classes)
        Correspondence counts and margins against each class's template (last axis).

    Returns
    -------
    ndarray of shape (...), int64
        ``argmax_j counts[..., j]`` with ties broken by the larger margin (then the lower
        index); ``n_classes`` where every count is zero.

    Examples
    --------
    >>> outcomes(np.array([[2, 3], [2, 2], [0, 0]]), np.array([[.5, .1], [.2, .4], [0, 0]]))
    array([1, 1, 2])
    """
    counts = np.asarray(counts)
    # 0.999 * margin < 1, so adding it never reorders different counts
    key = counts + 0.999 * np.asarray(margin)
    best = np.argmax(key, axis=-1)
    return np.where(counts.sum(axis=-1) > 0, best, counts.shape[-1]).astype(np.int64)


@dataclass(frozen=True, eq=False)
class ObservationFit:
    """What the planners learn from training renders.

    Attributes
    ----------
    classes : tuple of str, length N
    likelihood : ndarray of shape (M, N + 1, N)
        ``likelihood[m, o, h] = P(outcome o at view m | class h)``; outcome ``N`` is "none".
    expected_correct : ndarray of shape (M, N)
        Mean correct correspondences of class ``h`` at view ``m``.
    expected_false : ndarray of shape (M, N)
        Mean false correspondences of class ``h`` at view ``m`` (summed over other classes).
    confusion_counts : ndarray of shape (M, N + 1, N), int64
        Raw outcome counts behind ``likelihood``.
    alpha : float
        Additive smoothing used.
    """

    classes: tuple[str, ...]
    likelihood: np.ndarray = field(repr=False)
    expected_correct: np.ndarray = field(repr=False)
    expected_false: np.ndarray = field(repr=False)
    confusion_counts: np.ndarray = field(repr=False)
    alpha: float = 1.0

    @property
    def outcome_names(self) -> list[str]:
        """The class names, then ``none``."""
        return [*self.classes, "none"]


#: The smoothing values :func:`choose_alpha` compares: 41 log-spaced from 0.001 to 10.
ALPHA_GRID: tuple[float, ...] = tuple(float(a) for a in np.geomspace(1e-3, 10.0, 41))


def _confusion(table: CorrespondenceTable) -> np.ndarray:
    """Outcome counts of the renders, ``(M, N + 1, N)`` int64 (see :func:`fit_observation_model`)."""
    n = len(table.classes)
    obs = outcomes(table.counts, table.margin)  # (N, M, R)
    onehot = obs[..., None] == np.arange(n + 1)  # (N, M, R, N+1)
    return onehot.sum(axis=2).transpose(1, 2, 0).astype(np.int64)


def loo_log_likelihood(confusion_counts: np.ndarray, alphas: Sequence[float]) -> np.ndarray:
    """Mean leave-one-render-out log-likelihood of the training outcomes, per smoothing value.

    Render ``r`` of class ``h`` at view ``m`` is predicted by the smoothed confusion of the
    other renders of its (view, class) cell,
    :math:`(C_{m,o,h} - 1 + \\alpha) / (R - 1 + \\alpha (N + 1))`; the mean is over every
    training render (nats per render).

    Parameters
    ----------
    confusion_counts : ndarray of shape (M, N + 1, N)
        As :attr:`ObservationFit.confusion_counts`, at least two renders per cell.
    alphas : sequence of float
        Smoothing values, each > 0.

    Returns
    -------
    ndarray of shape (len(alphas),)
    """
    conf = np.asarray(confusion_counts, dtype=np.float64)
    renders = conf.sum(axis=1, keepdims=True)  # (M, 1, N)
    if (renders < 2).any():
        raise InvalidProblem("confusion_counts: leave-one-out needs at least 2 renders per cell")
    a = np.asarray(alphas, dtype=np.float64)
    if a.ndim != 1 or not (a > 0).all():
        raise InvalidProblem(f"alphas: expected positive numbers, got {alphas!r}")
    k = conf.shape[1]
    num = conf[None] - 1.0 + a[:, None, None, None]  # (A, M, O, N)
    den = renders[None] - 1.0 + a[:, None, None, None] * k
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(conf[None] > 0, conf[None] * np.log(num / den), 0.0)
    return np.asarray(terms.sum(axis=(1, 2, 3)) / renders.sum())


def choose_alpha(table: CorrespondenceTable, grid: Sequence[float] = ALPHA_GRID) -> float:
    """The smoothing of :data:`ALPHA_GRID` (or ``grid``) with the best leave-one-render-out
    log-likelihood on ``table`` (training renders only; :func:`loo_log_likelihood`)."""
    scores = loo_log_likelihood(_confusion(table), grid)
    return float(grid[int(np.argmax(scores))])


def fit_observation_model(
    table: CorrespondenceTable, *, alpha: float | str = 1.0
) -> ObservationFit:
    """Learn expected correspondences and the smoothed confusion model from training renders.

    .. math:: P(o \\mid h, m) = \\frac{C_{m,o,h} + \\alpha}{R + \\alpha (N + 1)}

    where :math:`C_{m,o,h}` counts the training renders of class :math:`h` at view :math:`m`
    whose outcome (:func:`outcomes`) is :math:`o`, and :math:`R` is the number of renders.

    Parameters
    ----------
    table : CorrespondenceTable
        Training renders.
    alpha : float or "cv", default 1.0
        Additive (Laplace) smoothing, > 0 so no outcome is impossible; ``"cv"`` chooses it by
        leave-one-render-out log-likelihood on ``table`` (:func:`choose_alpha`).

    Returns
    -------
    ObservationFit
    """
    if isinstance(alpha, str):
        if alpha != "cv":
            raise InvalidProblem(f"alpha must be a number > 0 or 'cv', got {alpha!r}")
        alpha = choose_alpha(table)
    if not alpha > 0:
        raise InvalidProblem(f"alpha must be > 0, got {alpha!r}")
    n = len(table.classes)
    conf = _confusion(table)
    lik = (conf + alpha) / (table.n_renders + alpha * (n + 1))
    return ObservationFit(
        classes=table.classes,
        likelihood=lik,
        expected_correct=table.correct().mean(axis=2).T,
        expected_false=table.false().mean(axis=2).T,
        confusion_counts=conf,
        alpha=float(alpha),
    )


def extract_templates(
    clean: np.ndarray,
    *,
    detector: str = "auto",
    near: float = 2.0,
    far: float = 4.0,
    workers: int | None = None,
) -> list[list[Features]]:
    """Template features of noise-free depth maps.

    Parameters
    ----------
    clean : ndarray of shape (n_classes, n_views, H, W)
        Noise-free depth maps (metres).
    detector : {"auto", "surf", "sift", "orb"}
    near, far : float
        Depth-to-intensity range, see :func:`~activeclass.experiments.polyhedra.features.depth_to_intensity`.
    workers : int, optional
        Images processed at once on that many threads (default: the available cores); the
        features do not depend on it.

    Returns
    -------
    list (n_classes) of list (n_views) of Features
    """
    import threading

    from activeclass.experiments._threads import thread_map

    resolved = resolve_detector(detector)
    images = depth_to_intensity(clean, near=near, far=far)
    local = threading.local()  # one detector per thread: OpenCV's objects are not shared

    def one(image: np.ndarray) -> Features:
        engine = getattr(local, "engine", None)
        if engine is None:
            engine = local.engine = make_detector(resolved)
        return detect(image, resolved, engine=engine)

    n_views = images.shape[1]
    flat = thread_map(one, list(images.reshape(-1, *images.shape[2:])), workers=workers)
    return [flat[h * n_views : (h + 1) * n_views] for h in range(images.shape[0])]


def measure_correspondences(
    clean: np.ndarray,
    templates: Sequence[Sequence[Features]],
    classes: Sequence[str],
    *,
    n_renders: int,
    sigma: float = 0.25,
    detector: str = "auto",
    ratio: float = 0.8,
    max_offset_px: float | None = None,
    near: float = 2.0,
    far: float = 4.0,
    rng: np.random.Generator,
    progress: bool = False,
    description: str = "renders",
    workers: int | None = None,
) -> CorrespondenceTable:
    """Render noisy depth maps, detect features and count correspondences with every template.

    Each (class, view) pair draws its noise from its own child generator of ``rng`` (via
    ``Generator.spawn``), so the renders of one pair do not depend on how many others there are.

    Parameters
    ----------
    clean : ndarray of shape (n_classes, n_views, H, W)
        Noise-free depth maps of the classes (metres).
    templates : list (n_classes) of list (n_views) of Features
        From :func:`extract_templates` on ``clean``.
    classes : sequence of str, length n_classes
    n_renders : int
        Noisy renders per (class, view).
    sigma : float, default 0.25
        Depth noise standard deviation in metres.
    detector, ratio, max_offset_px, near, far
        See :func:`match_counts` and :func:`extract_templates`.
    rng : numpy.random.Generator
    progress : bool, default False
        Show a tqdm progress bar.
    description : str
        Progress bar label.
    workers : int, optional
        (Class, view) pairs processed at once on that many threads (default: the available
        cores); the table does not depend on it.

    Returns
    -------
    CorrespondenceTable
    """
    n_classes, n_views = clean.shape[:2]
    if len(classes) != n_classes:
        raise InvalidProblem(f"classes has {len(classes)} names but clean has {n_classes} classes")
    if int(n_renders) != n_renders or n_renders < 1:
        raise InvalidProblem(f"n_renders must be a positive integer, got {n_renders!r}")
    resolved = resolve_detector(detector)
    counts = np.zeros((n_classes, n_views, n_renders, n_classes), dtype=np.int64)
    margin = np.zeros(counts.shape)
    n_kp = np.zeros((n_classes, n_views, n_renders), dtype=np.int64)
    streams = rng.spawn(n_classes * n_views)
    import threading

    from tqdm.auto import tqdm

    from activeclass.experiments._threads import thread_map

    bar = tqdm(
        total=n_classes * n_views * n_renders,
        desc=description,
        disable=not progress,
        leave=False,
        mininterval=1.0,
    )
    local = threading.local()  # one detector per thread: OpenCV's objects are not shared

    def pair(hm: tuple[int, int]) -> None:
        # (class, view) pairs are independent: their own stream, their own output cells
        h, m = hm
        engine = getattr(local, "engine", None)
        if engine is None:
            engine = local.engine = make_detector(resolved)
        view_templates = [templates[j][m] for j in range(n_classes)]
        noisy = add_noise(
            np.broadcast_to(clean[h, m], (n_renders, *clean.shape[2:])),
            sigma,
            rng=streams[h * n_views + m],
        )
        images = depth_to_intensity(noisy, near=near, far=far)
        for r in range(n_renders):
            feats = detect(images[r], resolved, engine=engine)
            n_kp[h, m, r] = len(feats)
            counts[h, m, r], margin[h, m, r] = match_counts(
                feats, view_templates, ratio=ratio, max_offset_px=max_offset_px
            )
        bar.update(n_renders)

    thread_map(pair, [(h, m) for h in range(n_classes) for m in range(n_views)], workers=workers)
    bar.close()
    return CorrespondenceTable(
        classes=tuple(classes), counts=counts, margin=margin, n_keypoints=n_kp, detector=resolved
    )
