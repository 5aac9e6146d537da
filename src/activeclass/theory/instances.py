"""Problem generators for the theory: the adaptivity-gap theorem's instance, all-subsets tests,
random noiseless / noisy / Blackwell-ordered instances and a class x pose instance.

Every random generator takes ``rng: np.random.Generator`` (keyword-only) and nothing else is
random, so the same generator state gives the same problem.
"""

from __future__ import annotations

from itertools import product

import numpy as np
from numpy.typing import NDArray

from activeclass.errors import InvalidProblem, LimitExceeded
from activeclass.problem import Problem

__all__ = [
    "all_subsets_instance",
    "binary_search_instance",
    "class_pose_instance",
    "is_noiseless",
    "noiseless_outcomes",
    "random_noiseless_instance",
    "random_noisy_instance",
    "random_ordered_instance",
]

#: ``all_subsets_instance`` refuses ``N`` beyond this (``2^N - 2`` views).
MAX_ALL_SUBSETS = 12


def _positive_int(name: str, value: object, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidProblem(f"{name} = {value!r}: expected an integer >= {minimum}")
    return int(value)


def _check_rng(rng: object) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise InvalidProblem(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    return rng


def is_noiseless(problem: Problem) -> bool:
    """Whether every ``P(o | m, h)`` is 0 or 1 (each view shows one outcome per hypothesis)."""
    if not problem.is_tabular:
        return False
    lik = problem.likelihood
    return bool(np.all((lik == 0.0) | (lik == 1.0)))


def noiseless_outcomes(problem: Problem) -> NDArray[np.intp]:
    """The outcome each view shows under each hypothesis, shape ``(M, N)`` (noiseless only)."""
    if not is_noiseless(problem):
        raise InvalidProblem("problem: noiseless_outcomes needs a 0/1 likelihood table")
    return np.argmax(problem.likelihood, axis=1).astype(np.intp)


def binary_search_instance(n_hypotheses: int) -> Problem:
    """The construction of the adaptivity-gap theorem (Hollinger et al. 2010, Theorem 1).

    ``N = 2^k`` equiprobable hypotheses and ``N - 1`` binary features arranged as a complete
    binary tree in breadth-first order: feature ``F_1`` (view 0) separates the first half of the
    hypotheses (outcome 1) from the second half (outcome 0); the feature of a tree node covering
    the hypotheses ``[lo, hi)`` separates ``[lo, mid)`` (outcome 1) from ``[mid, hi)`` (outcome
    0) deterministically and shows a fair coin (probability 1/2) under every hypothesis outside
    ``[lo, hi)``. Unit costs, 0/1 loss. (The paper's text has index typos, e.g. ``F_3`` for
    ``F_2`` in the second feature's definition; this is what its proof uses.)

    The optimal adaptive policy is binary search (``log2 N`` views); a non-adaptive policy must
    take all ``N - 1`` views to reach zero loss on every path.

    Parameters
    ----------
    n_hypotheses : int
        ``N``, a power of two, at least 2.

    Returns
    -------
    Problem
        Likelihood of shape ``(N - 1, 2, N)``.

    Examples
    --------
    >>> p = binary_search_instance(4)
    >>> p.n_views, p.n_hypotheses
    (3, 4)
    >>> p.likelihood[1, 1].tolist()  # F_2: P(outcome 1 | h) splits h0 | h1, coin on h2, h3
    [1.0, 0.0, 0.5, 0.5]
    """
    n = _positive_int("n_hypotheses", n_hypotheses, 2)
    if n & (n - 1):
        raise InvalidProblem(f"n_hypotheses = {n}: must be a power of two (2, 4, 8, ...)")
    lik = np.full((n - 1, 2, n), 0.5)
    # breadth-first node v covers [lo, hi): node 0 is the root, children 2v+1, 2v+2
    bounds = [(0, n)]
    for v in range(n - 1):
        lo, hi = bounds[v]
        mid = (lo + hi) // 2
        lik[v, :, lo:hi] = 0.0
        lik[v, 1, lo:mid] = 1.0
        lik[v, 0, mid:hi] = 1.0
        bounds.extend([(lo, mid), (mid, hi)])
    return Problem(
        lik,
        views=[f"F{v + 1}" for v in range(n - 1)],
        hypotheses=[f"h{i + 1}" for i in range(n)],
    )


def all_subsets_instance(n_hypotheses: int, *, prior: NDArray[np.float64] | None = None) -> Problem:
    """Noiseless binary views testing every non-empty proper subset of hypotheses.

    View ``s`` (for ``s = 1 .. 2^N - 2``) shows 1 if the true hypothesis is in the subset whose
    bit mask is ``s`` and 0 otherwise. With unit costs the optimal adaptive policy is an optimal
    prefix code, so its expected cost is the expected codeword length of a Huffman code for the
    prior.

    Parameters
    ----------
    n_hypotheses : int
        ``N`` in ``2 .. MAX_ALL_SUBSETS``.
    prior : array-like of shape (N,), optional
        Default uniform.

    Returns
    -------
    Problem
        Likelihood of shape ``(2^N - 2, 2, N)``.
    """
    n = _positive_int("n_hypotheses", n_hypotheses, 2)
    if n > MAX_ALL_SUBSETS:
        raise LimitExceeded(
            f"n_hypotheses = {n}: all_subsets_instance builds 2^N - 2 views; refused beyond "
            f"N = {MAX_ALL_SUBSETS}"
        )
    masks = np.arange(1, 2**n - 1, dtype=np.int64)
    inside = ((masks[:, None] >> np.arange(n)[None, :]) & 1).astype(np.float64)  # (M, N)
    lik = np.stack([1.0 - inside, inside], axis=1)
    return Problem(lik, prior=prior)


def _random_prior(n: int, prior: str | NDArray[np.float64] | None, rng: np.random.Generator):
    if prior is None or (isinstance(prior, str) and prior == "uniform"):
        return None
    if isinstance(prior, str):
        if prior != "dirichlet":
            raise InvalidProblem(f"prior = {prior!r}: expected 'uniform', 'dirichlet' or an array")
        p = rng.dirichlet(np.ones(n))
        p = np.maximum(p, 1e-3)
        return p / p.sum()
    return np.asarray(prior, dtype=np.float64)


def _random_costs(m: int, costs: str | None, rng: np.random.Generator):
    if costs is None or costs == "unit":
        return None
    if costs == "random":
        return rng.integers(1, 5, size=m).astype(np.float64)
    if costs == "metric":
        pts = rng.random((m, 2)) * 4.0
        d = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
        return d + 0.5  # each view also costs 0.5 to take; still a metric plus a constant
    raise InvalidProblem(f"costs = {costs!r}: expected 'unit', 'random' or 'metric'")


def random_noiseless_instance(
    n_hypotheses: int,
    n_views: int,
    *,
    n_outcomes: int = 2,
    prior: str | NDArray[np.float64] | None = "uniform",
    costs: str | None = "unit",
    separable: bool = True,
    rng: np.random.Generator,
) -> Problem:
    """Random deterministic views: view ``m`` shows outcome ``T[m, h]`` under hypothesis ``h``.

    Parameters
    ----------
    n_hypotheses, n_views, n_outcomes : int
    prior : "uniform", "dirichlet" or array of shape (N,)
        A Dirichlet(1) prior is floored at 1e-3 so ``p_min`` stays positive.
    costs : "unit", "random" (integers 1..4 per view) or "metric" (Euclidean travel + 0.5)
    separable : bool, default True
        Redraw (up to 100 times) until all views together separate every pair of hypotheses.
    rng : numpy.random.Generator
    """
    rng = _check_rng(rng)
    n = _positive_int("n_hypotheses", n_hypotheses, 2)
    m = _positive_int("n_views", n_views)
    o = _positive_int("n_outcomes", n_outcomes, 2)
    for _ in range(100):
        table = rng.integers(0, o, size=(m, n))
        if not separable or np.unique(table, axis=1).shape[1] == n:
            break
    else:
        raise InvalidProblem(
            f"n_views = {m}: could not draw {m} {o}-ary views separating {n} hypotheses in 100 "
            "tries; add views or pass separable=False"
        )
    lik = (table[:, None, :] == np.arange(o)[None, :, None]).astype(np.float64)
    return Problem(lik, prior=_random_prior(n, prior, rng), costs=_random_costs(m, costs, rng))


def random_noisy_instance(
    n_hypotheses: int,
    n_views: int,
    *,
    n_outcomes: int = 2,
    concentration: float = 1.0,
    prior: str | NDArray[np.float64] | None = "uniform",
    costs: str | None = "unit",
    rng: np.random.Generator,
) -> Problem:
    """Random noisy views: each column ``P(o | m, h)`` is drawn from Dirichlet(``concentration``).

    Small ``concentration`` gives nearly deterministic views, large gives nearly uninformative.
    """
    rng = _check_rng(rng)
    n = _positive_int("n_hypotheses", n_hypotheses, 1)
    m = _positive_int("n_views", n_views)
    o = _positive_int("n_outcomes", n_outcomes, 2)
    if not np.isfinite(concentration) or concentration <= 0:
        raise InvalidProblem(f"concentration = {concentration!r}: must be positive and finite")
    lik = rng.dirichlet(np.full(o, float(concentration)), size=(m, n))  # (M, N, O)
    lik = np.maximum(lik, 1e-6)
    lik /= lik.sum(-1, keepdims=True)
    return Problem(
        np.transpose(lik, (0, 2, 1)),
        prior=_random_prior(n, prior, rng),
        costs=_random_costs(m, costs, rng),
    )


def random_ordered_instance(
    n_hypotheses: int,
    n_views: int,
    *,
    n_outcomes: int = 2,
    step_noise: float = 0.15,
    prior: str | NDArray[np.float64] | None = "uniform",
    rng: np.random.Generator,
) -> Problem:
    """Views with a strict informativeness order independent of the belief (Blackwell order).

    View 0 is a random, nearly deterministic channel ``L_0`` (O x N); view ``m`` is a garbling
    of view ``m - 1``, ``L_m = G L_{m-1}`` with ``G = (1 - e) I + e / O`` (``e = step_noise``),
    so under *every* belief view ``m - 1`` is at least as informative as view ``m`` for every
    decision problem (Blackwell, 1953). This is the setting of the paper's conjecture that
    adaptivity then brings no gain (Section 4.2).
    """
    rng = _check_rng(rng)
    n = _positive_int("n_hypotheses", n_hypotheses, 2)
    m = _positive_int("n_views", n_views)
    o = _positive_int("n_outcomes", n_outcomes, 2)
    if not 0.0 < step_noise < 1.0:
        raise InvalidProblem(f"step_noise = {step_noise!r}: must lie in (0, 1)")
    base = rng.dirichlet(np.full(o, 0.3), size=n).T  # (O, N)
    g = (1.0 - step_noise) * np.eye(o) + step_noise / o
    lik = np.empty((m, o, n))
    cur = base
    for j in range(m):
        lik[j] = cur
        cur = g @ cur
    lik = np.maximum(lik, 1e-9)
    lik /= lik.sum(1, keepdims=True)
    return Problem(lik, prior=_random_prior(n, prior, rng))


def class_pose_instance(
    n_classes: int = 2,
    n_poses: int = 9,
    *,
    pose_outcomes: int = 3,
    n_class_views: int = 3,
    class_accuracy: float = 0.95,
) -> Problem:
    """Hypotheses (class, pose) that share a decision: only the class matters.

    Pose views reveal one base-``pose_outcomes`` digit of the pose exactly and nothing about the
    class; class views report the class correctly with probability ``class_accuracy`` (errors
    spread uniformly over the other classes). The loss is 0/1 in the *class*
    (``loss[c, (c', p)] = [c != c']``), so pose views never change the decision, yet their
    information gain (``log pose_outcomes`` nats) can exceed a class view's: greedy information
    gain wastes views on them, while EC2 cuts the edges between decisions.

    Returns
    -------
    Problem
        ``N = n_classes * n_poses`` hypotheses ordered class-major; ``n_pose_digits +
        n_class_views`` views (pose views first); ``n_classes`` decisions.
    """
    c = _positive_int("n_classes", n_classes, 2)
    p = _positive_int("n_poses", n_poses, 1)
    k = _positive_int("pose_outcomes", pose_outcomes, 2)
    nc = _positive_int("n_class_views", n_class_views, 0) if n_class_views else 0
    if not 1.0 / c < class_accuracy <= 1.0:
        raise InvalidProblem(f"class_accuracy = {class_accuracy!r}: must lie in (1/n_classes, 1]")
    n_digits = 0
    while k**n_digits < p:
        n_digits += 1
    cls = np.repeat(np.arange(c), p)
    pose = np.tile(np.arange(p), c)
    o = max(k, c)
    views: list[NDArray[np.float64]] = []
    names: list[str] = []
    for dgt in range(n_digits):
        digit = (pose // k**dgt) % k
        lv = np.zeros((o, c * p))
        lv[digit, np.arange(c * p)] = 1.0
        views.append(lv)
        names.append(f"pose{dgt}")
    for j in range(nc):
        lv = np.zeros((o, c * p))
        lv[:c] = (1.0 - class_accuracy) / (c - 1)
        lv[cls, np.arange(c * p)] = class_accuracy
        views.append(lv)
        names.append(f"class{j}")
    loss = (cls[None, :] != np.arange(c)[:, None]).astype(np.float64)
    hyp = [f"c{ci}p{pi}" for ci, pi in product(range(c), range(p))]
    return Problem(
        np.stack(views),
        loss=loss,
        hypotheses=hyp,
        views=names,
        decisions=[f"c{ci}" for ci in range(c)],
    )
