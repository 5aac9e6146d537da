"""Exact optimal policies: the theorem's values, Huffman codes, and slow references."""

from __future__ import annotations

import math

import numpy as np
import pytest
import theory_reference as ref

import activeclass as ac
from activeclass.theory import (
    adaptivity_gap,
    all_subsets_instance,
    binary_search_instance,
    optimal_ordering,
    optimal_policy,
    random_noiseless_instance,
    random_noisy_instance,
)
from problems import random_metric_costs


@pytest.mark.parametrize("n", [4, 8, 16])
def test_theorem_instance_adaptive_is_log2_n_and_fixed_set_is_n_minus_1(n: int) -> None:
    # Theorem 1 (Hollinger et al. 2010): binary search needs log2 N views on every path; a
    # fixed set must contain every tree feature, since the pair split at a node is told apart
    # with certainty by that node's feature only.
    p = binary_search_instance(n)
    ad = optimal_policy(p)
    fx = optimal_policy(p, adaptive=False, ordering=False)
    assert ad.expected_cost == pytest.approx(math.log2(n))
    assert ad.expected_loss == pytest.approx(0.0)
    assert fx.expected_cost == pytest.approx(n - 1)
    assert fx.views == tuple(range(n - 1))
    assert ad.tree is not None and ad.tree.depth() == int(math.log2(n))


def test_theorem_instance_fixed_ordering_and_gap() -> None:
    p = binary_search_instance(8)
    g = adaptivity_gap(p)
    assert (g.adaptive_cost, g.fixed_set_cost) == (3.0, 7.0)
    assert g.gap_fixed_set == pytest.approx(7 / 3)
    # the ordering variant lies between, and agrees with brute force over all 7! orderings
    # would be slow; N = 4 is checked against brute force below
    assert g.adaptive_cost <= g.fixed_order_cost <= g.fixed_set_cost
    p4 = binary_search_instance(4)
    assert optimal_ordering(p4).expected_cost == pytest.approx(ref.ordering_cost(p4, 0.0))


@pytest.mark.parametrize("n", [3, 5, 8])
def test_all_subsets_optimum_is_the_huffman_length(n: int) -> None:
    rng = np.random.default_rng(n)
    prior = rng.dirichlet(np.ones(n))
    p = all_subsets_instance(n, prior=prior)
    assert optimal_policy(p).expected_cost == pytest.approx(ref.huffman_length(prior), abs=1e-9)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("costs", ["unit", "per-view", "matrix"])
def test_adaptive_matches_plain_recursion_noiseless(seed: int, costs: str) -> None:
    rng = np.random.default_rng(seed)
    base = random_noiseless_instance(
        4, 4, n_outcomes=2, prior="dirichlet", separable=False, rng=rng
    )
    c = None if costs == "unit" else rng.integers(1, 4, 4).astype(float)
    if costs == "matrix":
        c = random_metric_costs(rng, 4)
    p = ac.Problem(base.likelihood, prior=base.prior, costs=c)
    assert optimal_policy(p).expected_cost == pytest.approx(ref.adaptive_cost(p, 0.0))
    fx = optimal_policy(p, adaptive=False)
    assert fx.expected_cost == pytest.approx(ref.fixed_set_cost(p, 0.0))
    assert fx.ordering is not None
    assert fx.ordering.expected_cost == pytest.approx(ref.ordering_cost(p, 0.0))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("costs", ["unit", "matrix"])
def test_adaptive_matches_plain_recursion_noisy(seed: int, costs: str) -> None:
    rng = np.random.default_rng(100 + seed)
    base = random_noisy_instance(3, 4, n_outcomes=2, concentration=0.4, rng=rng)
    c = None if costs == "unit" else random_metric_costs(rng, 4)
    p = ac.Problem(base.likelihood, prior=base.prior, costs=c)
    rows = list(ref.outcome_rows(p, tuple(range(4))))
    tau = max(float((p.loss @ b).min()) for _, b in rows) + 1e-7  # feasible for every order
    assert optimal_policy(p, tau=tau).expected_cost == pytest.approx(ref.adaptive_cost(p, tau))
    for budget in (1.0, 2.5):
        ad = optimal_policy(p, budget=budget)
        assert ad.expected_loss == pytest.approx(ref.budget_loss(p, budget), abs=1e-12)
        fx = optimal_policy(p, budget=budget, adaptive=False)
        assert fx.expected_loss == pytest.approx(ref.fixed_set_budget_loss(p, budget), abs=1e-12)
        assert ad.expected_loss <= fx.expected_loss + 1e-12


@pytest.mark.parametrize("seed", range(4))
def test_fixed_set_and_ordering_match_brute_force(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    base = random_noisy_instance(3, 4, concentration=0.3, rng=rng)
    p = ac.Problem(base.likelihood, costs=rng.integers(1, 4, 4).astype(float))
    rows = list(ref.outcome_rows(p, tuple(range(4))))
    tau = max(float((p.loss @ b).min()) for _, b in rows) + 1e-7
    fx = optimal_policy(p, tau=tau, adaptive=False)
    assert fx.expected_cost == pytest.approx(ref.fixed_set_cost(p, tau))
    assert fx.ordering is not None
    assert fx.ordering.expected_cost == pytest.approx(ref.ordering_cost(p, tau))
    ad = optimal_policy(p, tau=tau)
    assert ad.expected_cost <= fx.ordering.expected_cost + 1e-9 <= fx.expected_cost + 2e-9


def test_version_space_target_when_views_cannot_separate() -> None:
    # h2 and h3 look identical in every view: the target is the version space {h2, h3}.
    lik = [[[1, 0, 0, 0], [0, 1, 1, 1]], [[1, 1, 0, 0], [0, 0, 1, 1]]]
    p = ac.Problem(lik)
    res = optimal_policy(p)
    assert res.expected_cost == pytest.approx(ref.adaptive_cost(p, 0.0))
    assert res.expected_loss == pytest.approx(0.25)  # {h2, h3} with probability 1/2, risk 1/2


def test_str_shows_costs_and_tree() -> None:
    text = str(optimal_policy(binary_search_instance(4)))
    assert "expected cost 2" in text and "take F1" in text and "decide h1" in text


def test_errors() -> None:
    rng = np.random.default_rng(0)
    p = random_noisy_instance(3, 3, rng=rng)
    with pytest.raises(ac.InfeasibleTarget, match="tau = 0"):
        optimal_policy(p, tau=0.0)
    with pytest.raises(ac.InfeasibleTarget, match="cannot be met"):
        optimal_policy(p, tau=1e-4, adaptive=False)
    with pytest.raises(ac.InvalidProblem, match="tau"):
        optimal_policy(p, tau=-1.0)
    with pytest.raises(ac.InvalidProblem, match="budget"):
        optimal_policy(p, budget=float("nan"))
    big = random_noisy_instance(2, 12, rng=rng)
    with pytest.raises(ac.LimitExceeded, match="max_states"):
        optimal_policy(big, budget=12.0, max_states=50)
    with pytest.raises(ac.LimitExceeded, match="views"):
        optimal_policy(random_noisy_instance(2, 20, rng=rng), budget=2.0, adaptive=False)
    with pytest.raises(ac.LimitExceeded, match="permutations"):
        optimal_ordering(random_noisy_instance(2, 9, rng=rng), tau=0.4)


def _sparse_noisy(seed: int) -> ac.Problem:
    """Noisy views whose columns have random supports, so certainty can be reachable."""
    rng = np.random.default_rng(seed)
    m, o, n = 4, 3, 3
    lik = rng.random((m, o, n)) * (rng.random((m, o, n)) < 0.5)
    lik[:, 0] += (lik.sum(axis=1) == 0) * 1.0  # every column needs some mass
    return ac.Problem(lik / lik.sum(axis=1, keepdims=True), prior=rng.dirichlet(np.ones(n)))


@pytest.mark.parametrize("seed", range(12))
def test_zero_risk_with_noisy_views_matches_plain_recursion(seed: int) -> None:
    # tau = 0 on a noisy problem exercises the general solver's branch and bound
    p = _sparse_noisy(seed)
    want = ref.adaptive_cost(p, 0.0)
    if math.isinf(want):
        with pytest.raises(ac.InfeasibleTarget):
            optimal_policy(p)
        return
    assert optimal_policy(p).expected_cost == pytest.approx(want)
    assert optimal_policy(p, adaptive=False).expected_cost == pytest.approx(
        ref.fixed_set_cost(p, 0.0)
    )


@pytest.mark.parametrize("seed", range(4))
def test_noiseless_budget_matches_plain_recursion(seed: int) -> None:
    rng = np.random.default_rng(300 + seed)
    base = random_noiseless_instance(6, 5, separable=False, prior="dirichlet", rng=rng)
    c = None if seed % 2 else random_metric_costs(rng, 5)
    p = ac.Problem(base.likelihood, prior=base.prior, costs=c)
    for budget in (1.0, 2.0, 3.5):
        ad = optimal_policy(p, budget=budget)
        fx = optimal_policy(p, budget=budget, adaptive=False)
        assert ad.expected_loss == pytest.approx(ref.budget_loss(p, budget), abs=1e-12)
        assert fx.expected_loss == pytest.approx(ref.fixed_set_budget_loss(p, budget), abs=1e-12)
