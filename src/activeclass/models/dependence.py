"""The conditional-independence assumption, a detector of dependent features and a remedy.

The assumption
    :class:`~activeclass.models.FeatureModel` (like the paper, Section 3) multiplies feature
    likelihoods: :math:`P(F_1, \\dots, F_K \\mid H) = \\prod_k P(F_k \\mid H)`. When two features
    are dependent given the class, the product counts their shared evidence twice. The worst case
    is a duplicate (the same detector response reported as two features): the model then
    believes a view showing both is worth :math:`I(H; F, F')` with two *independent* copies, while
    the truth is :math:`I(H; F)`. Information gain is overestimated, posteriors are overconfident
    (visible in :func:`activeclass.models.learn.calibration`), and the submodularity argument of
    Section 4 no longer applies to the real observations.

Detection
    :func:`conditional_mutual_information` estimates :math:`I(F_i; F_j \\mid H) = \\sum_h P(h)
    I(F_i; F_j \\mid H = h)` for every pair from training data: plug-in estimates with the
    Miller-Madow bias correction on discrete codes (continuous features are cut into
    ``n_bins`` pooled quantile bins), using the rows where both features are visible.
    :func:`find_dependent_features` flags pairs above a threshold (nats) and groups them.

Remedy
    :func:`merge_features` replaces every group by one feature: categorical members become a
    single categorical feature over their joint codes (exact for any dependence given enough
    data; "hidden" is one more state per member); a group containing a continuous feature keeps
    only its first continuous member (conservative: it drops, rather than double counts, the
    shared evidence). Refit the model on the merged data.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass.errors import InvalidProblem
from activeclass.models.learn import check_training_data
from activeclass.observation import neg_xlogx

__all__ = [
    "DependentFeatures",
    "Merged",
    "conditional_mutual_information",
    "find_dependent_features",
    "merge_features",
]


def _discretize(x: NDArray[np.float64], kinds: tuple[str, ...], n_bins: int) -> NDArray[np.int64]:
    """Codes ``(n, K)``: categorical codes as they are, continuous by pooled quantile bins; -1 hidden."""
    out = np.full(x.shape, -1, dtype=np.int64)
    for k, kind in enumerate(kinds):  # once per feature, at training time
        col = x[:, k]
        vis = ~np.isnan(col)
        if not vis.any():
            continue
        if kind == "categorical":
            out[vis, k] = col[vis].astype(np.int64)
        else:
            edges = np.unique(np.quantile(col[vis], np.linspace(0, 1, n_bins + 1)[1:-1]))
            out[vis, k] = np.searchsorted(edges, col[vis], side="right")
    return out


def _entropy_counts(c: NDArray[np.float64], axis: int) -> NDArray[np.float64]:
    tot = c.sum(axis=axis, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(c > 0, c / tot, 0.0)
    return neg_xlogx(p).sum(axis=axis)


def _cmi_pair(
    a: NDArray[np.int64], b: NDArray[np.int64], y: NDArray[np.intp], n_h: int
) -> tuple[float, float]:
    """Miller-Madow corrected ``I(A; B | H)`` and ``min(H(A | H), H(B | H))`` in nats."""
    if a.size == 0:
        return 0.0, 0.0
    ra, rb = int(a.max()) + 1, int(b.max()) + 1
    counts = np.bincount((y * ra + a) * rb + b, minlength=n_h * ra * rb)
    c = counts.reshape(n_h, ra * rb).astype(np.float64)
    n_cls = c.sum(axis=1)
    live = n_cls > 0
    c = c[live]
    n_cls = n_cls[live]
    ca = c.reshape(-1, ra, rb).sum(axis=2)
    cb = c.reshape(-1, ra, rb).sum(axis=1)
    h_a, h_b, h_ab = _entropy_counts(ca, 1), _entropy_counts(cb, 1), _entropy_counts(c, 1)
    # Miller-Madow: each plug-in entropy is low by (occupied cells - 1) / (2 n); corrected,
    # I = H(A) + H(B) - H(A, B) gains ((R_a - 1) + (R_b - 1) - (R_ab - 1)) / (2 n) <= 0.
    occ = lambda t: (t > 0).sum(axis=1) - 1  # noqa: E731
    mm = (occ(ca) + occ(cb) - occ(c)) / (2 * n_cls)
    mi = h_a + h_b - h_ab + mm
    w = n_cls / n_cls.sum()
    cmi = float(max((w * mi).sum(), 0.0))
    return cmi, float(min((w * h_a).sum(), (w * h_b).sum()))


#: Largest ``K * R`` (features x codes) for which every pair is counted at once
#: (:func:`_cmi_all_pairs` holds one ``(K R) x (K R)`` co-occurrence matrix per class).
_MAX_JOINT_CODES = 2048


def _cmi_all_pairs(
    codes: NDArray[np.int64], y: NDArray[np.intp], n_h: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`_cmi_pair` for every pair at once, when no value is hidden: per class, the
    co-occurrence counts of all (feature, code) pairs are one matrix product of one-hot codes."""
    n, k = codes.shape
    r = int(codes.max()) + 1
    onehot = np.zeros((n, k * r))
    onehot[np.arange(n)[:, None], np.arange(k)[None, :] * r + codes] = 1.0
    mi = np.zeros((k, k))
    h_single = np.zeros(k)
    n_all = 0.0
    for h in range(n_h):  # classes: few, each one product
        rows = onehot[y == h]
        n_cls = float(rows.shape[0])
        if n_cls == 0:
            continue
        joint = (rows.T @ rows).reshape(k, r, k, r).transpose(0, 2, 1, 3)  # (K, K, R, R)
        single = rows.sum(axis=0).reshape(k, r)  # (K, R)
        h_ab = _entropy_counts(joint.reshape(k, k, r * r), 2)
        h_a = _entropy_counts(single, 1)
        occ_ab = (joint > 0).reshape(k, k, r * r).sum(axis=2) - 1
        occ_a = (single > 0).sum(axis=1) - 1
        mm = (occ_a[:, None] + occ_a[None, :] - occ_ab) / (2 * n_cls)
        mi += n_cls * (h_a[:, None] + h_a[None, :] - h_ab + mm)
        h_single += n_cls * h_a
        n_all += n_cls
    cmi = np.maximum(mi / n_all, 0.0)
    np.fill_diagonal(cmi, 0.0)
    hmin = np.minimum(h_single[:, None], h_single[None, :]) / n_all
    with np.errstate(divide="ignore", invalid="ignore"):
        norm = np.where(hmin > 0, np.minimum(cmi / hmin, 1.0), np.nan)
    np.fill_diagonal(norm, np.nan)
    return cmi, norm


def conditional_mutual_information(
    X: ArrayLike,
    y: ArrayLike,
    *,
    kinds: Sequence[str] | str,
    n_bins: int = 8,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pairwise ``I(F_i; F_j | H)`` estimated from training observations.

    Parameters
    ----------
    X : array-like of shape (n, K)
        Feature values, NaN where hidden.
    y : array-like of shape (n,)
    kinds : "categorical", "gaussian", or a sequence of K of them
    n_bins : int, default 8
        Quantile bins for continuous features.

    Returns
    -------
    cmi : ndarray of shape (K, K)
        Symmetric, nats, 0 on the diagonal.
    normalized : ndarray of shape (K, K)
        ``cmi / min(H(F_i | H), H(F_j | H))`` in ``[0, 1]`` (1 for exact duplicates), NaN when a
        feature is constant given the class.
    """
    data = check_training_data(X, y, None, kinds=kinds)
    if isinstance(n_bins, bool) or not isinstance(n_bins, (int, np.integer)) or n_bins < 2:
        raise InvalidProblem(f"n_bins = {n_bins!r}: expected an integer >= 2")
    codes = _discretize(data.X, data.kinds, int(n_bins))
    k = codes.shape[1]
    if (codes >= 0).all() and k * (int(codes.max()) + 1) <= _MAX_JOINT_CODES:
        return _cmi_all_pairs(codes, data.y, data.n_hypotheses)
    cmi = np.zeros((k, k))
    norm = np.full((k, k), np.nan)
    for i in range(k):  # K (K - 1) / 2 pairs, each one bincount
        for j in range(i + 1, k):
            both = (codes[:, i] >= 0) & (codes[:, j] >= 0)
            v, h = _cmi_pair(codes[both, i], codes[both, j], data.y[both], data.n_hypotheses)
            cmi[i, j] = cmi[j, i] = v
            if h > 0:
                norm[i, j] = norm[j, i] = min(v / h, 1.0)
    return cmi, norm


@dataclass(frozen=True, eq=False)
class DependentFeatures:
    """Pairs of features whose conditional mutual information exceeds the threshold.

    Attributes
    ----------
    pairs : tuple of (i, j, cmi_nats)
        Sorted by decreasing dependence.
    groups : tuple of tuple of int
        Connected components of the flagged pairs (each of size >= 2).
    cmi, normalized : ndarray of shape (K, K)
        As returned by :func:`conditional_mutual_information`.
    threshold : float
    """

    pairs: tuple[tuple[int, int, float], ...]
    groups: tuple[tuple[int, ...], ...]
    cmi: NDArray[np.float64]
    normalized: NDArray[np.float64]
    threshold: float


def find_dependent_features(
    X: ArrayLike,
    y: ArrayLike,
    *,
    kinds: Sequence[str] | str,
    threshold: float = 0.05,
    n_bins: int = 8,
) -> DependentFeatures:
    """Flag feature pairs with ``I(F_i; F_j | H) > threshold`` nats and group them.

    Examples
    --------
    A duplicated binary feature is flagged; an independent one is not:

    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> y = rng.integers(2, size=2000)
    >>> a = (rng.random(2000) < np.where(y == 1, 0.8, 0.3)).astype(float)
    >>> c = (rng.random(2000) < 0.5).astype(float)
    >>> found = find_dependent_features(np.c_[a, a, c], y, kinds="categorical")
    >>> found.groups
    ((0, 1),)
    """
    if not (np.isfinite(threshold) and threshold >= 0):
        raise InvalidProblem(f"threshold = {threshold!r}: expected a number >= 0 (nats)")
    cmi, norm = conditional_mutual_information(X, y, kinds=kinds, n_bins=n_bins)
    k = cmi.shape[0]
    iu, ju = np.triu_indices(k, 1)
    hit = cmi[iu, ju] > threshold
    order = np.argsort(-cmi[iu, ju][hit], kind="stable")
    pairs = tuple(
        (int(iu[hit][o]), int(ju[hit][o]), float(cmi[iu[hit][o], ju[hit][o]])) for o in order
    )
    parent = list(range(k))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j, _ in pairs:
        parent[root(i)] = root(j)
    comps: dict[int, list[int]] = {}
    for i in range(k):
        comps.setdefault(root(i), []).append(i)
    groups = tuple(sorted(tuple(g) for g in comps.values() if len(g) > 1))
    return DependentFeatures(pairs, groups, cmi, norm, float(threshold))


@dataclass(frozen=True, eq=False)
class Merged:
    """Training data with each dependent group replaced by one feature.

    Attributes
    ----------
    X : ndarray of shape (n, K')
    kinds : tuple of str, length K'
    sources : tuple of tuple of int
        ``sources[k']``: the original features behind new feature ``k'``.
    """

    X: NDArray[np.float64]
    kinds: tuple[str, ...]
    sources: tuple[tuple[int, ...], ...]


def merge_features(
    X: ArrayLike,
    groups: Sequence[Sequence[int]],
    *,
    kinds: Sequence[str] | str,
) -> Merged:
    """Replace every group of dependent features by one feature (see the module docstring).

    The merged feature takes the place of the group's first member; it is hidden when every
    member is hidden. Joint codes of a categorical group are mixed-radix over the members'
    states (0 = hidden, ``1 + v`` = value ``v``), with the radices of the given ``X``: apply the
    same merge to training and test data together, or test codes may differ.
    """
    x = np.asarray(X, dtype=np.float64)
    if x.ndim != 2:
        raise InvalidProblem(f"X: expected a 2-D array, got shape {x.shape}")
    k = x.shape[1]
    kk = (kinds,) * k if isinstance(kinds, str) else tuple(kinds)
    if len(kk) != k:
        raise InvalidProblem(f"kinds: expected {k} kinds, one per column of X, got {len(kk)}")
    seen: set[int] = set()
    norm_groups: list[tuple[int, ...]] = []
    for g_i, g in enumerate(groups):
        members = tuple(int(i) for i in g)
        for i in members:
            if not 0 <= i < k:
                raise InvalidProblem(f"groups[{g_i}]: feature {i} out of range for {k} features")
            if i in seen:
                raise InvalidProblem(f"groups[{g_i}]: feature {i} is in more than one group")
            seen.add(i)
        if len(members) >= 2:
            norm_groups.append(members)
    first = {g[0]: g for g in norm_groups}
    cols: list[NDArray[np.float64]] = []
    out_kinds: list[str] = []
    sources: list[tuple[int, ...]] = []
    for i in range(k):
        if i in seen and i not in first:
            continue
        g = first.get(i, (i,))
        if len(g) == 1:
            cols.append(x[:, i])
            out_kinds.append(kk[i])
        elif all(kk[j] == "categorical" for j in g):
            states = np.where(np.isnan(x[:, g]), 0, np.nan_to_num(x[:, g]) + 1).astype(np.int64)
            radix = states.max(axis=0) + 1
            code = np.zeros(x.shape[0], dtype=np.int64)
            for j in range(len(g)):
                code = code * radix[j] + states[:, j]
            # code 0 = every member hidden; re-index the occupied joint states as 0..R-1 so the
            # table stays small
            _, dense = np.unique(code[code > 0], return_inverse=True)
            col = np.full(x.shape[0], np.nan)
            col[code > 0] = dense
            cols.append(col)
            out_kinds.append("categorical")
        else:
            keep = next(j for j in g if kk[j] != "categorical")
            cols.append(x[:, keep])
            out_kinds.append(kk[keep])
        sources.append(g)
    return Merged(np.stack(cols, axis=1), tuple(out_kinds), tuple(sources))
