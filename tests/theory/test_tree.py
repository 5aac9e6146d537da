"""Policy trees in the harness and the exact evaluation of any deterministic policy."""

from __future__ import annotations

import math

import numpy as np
import pytest

import activeclass as ac
from activeclass.theory import (
    binary_search_instance,
    evaluate_exactly,
    optimal_policy,
    random_noiseless_instance,
    random_noisy_instance,
)
from problems import random_metric_costs


def test_greedy_ig_reaches_log2_n_with_uniform_prior_but_not_with_a_skewed_one() -> None:
    for n in (4, 8, 16):
        ev = evaluate_exactly(binary_search_instance(n), "ig-adaptive", tau=0.0)
        assert ev.expected_cost == pytest.approx(math.log2(n))
    # A skewed prior (found by a seeded search): the optimum is still 3 views on every path,
    # but greedy IG starts with a deeper feature and pays more.
    prior = np.array([0.015, 0.001, 0.225, 0.169, 0.242, 0.246, 0.001, 0.101])
    p = binary_search_instance(8).with_prior(prior / prior.sum())
    assert optimal_policy(p).expected_cost == pytest.approx(3.0)
    assert evaluate_exactly(p, "ig-adaptive", tau=0.0).expected_cost > 3.0 + 1e-6


def test_tree_policy_runs_in_the_harness() -> None:
    p = binary_search_instance(8)
    res = optimal_policy(p)
    df = ac.evaluate(p, [res.policy()], max_views=p.n_views, n_episodes=40, rng=3)
    last = df.groupby("episode").tail(1)
    assert (last.cost == 3.0).all() and last.correct.all()
    fx = optimal_policy(p, adaptive=False)
    df = ac.evaluate(p, [fx.policy(), fx.ordering.policy()], max_views=7, n_episodes=30, rng=3)
    last = df.groupby(["policy", "episode"]).tail(1)
    assert (last[last.policy == "optimal-fixed-set"].cost == 7.0).all()
    assert last.correct.all()


def test_noisy_tree_policy_cost_matches_in_expectation() -> None:
    rng = np.random.default_rng(7)
    p = random_noisy_instance(2, 5, concentration=0.5, rng=rng)
    res = optimal_policy(p, budget=3.0)
    df = ac.evaluate(p, [res.policy()], max_views=5, n_episodes=3000, rng=1)
    last = df.groupby("episode").tail(1)
    assert last.expected_loss.mean() == pytest.approx(res.expected_loss, abs=0.02)
    assert (last.cost <= 3.0 + 1e-9).all()


def test_tree_policy_with_a_travel_matrix_in_the_harness() -> None:
    rng = np.random.default_rng(11)
    base = random_noiseless_instance(6, 5, prior="dirichlet", rng=rng)
    p = ac.Problem(base.likelihood, prior=base.prior, costs=random_metric_costs(rng, 5))
    res = optimal_policy(p)
    df = ac.evaluate(p, [res.policy()], max_views=5, n_episodes=4000, rng=2)
    last = df.groupby("episode").tail(1)
    assert last.correct.all()
    assert last.cost.mean() == pytest.approx(res.expected_cost, rel=0.03)


def test_exact_evaluation_under_a_budget_reproduces_the_optimum() -> None:
    p = random_noisy_instance(3, 5, rng=np.random.default_rng(0))
    res = optimal_policy(p, budget=2.5)
    ev = evaluate_exactly(p, res.policy(), tau=None, budget=2.5)
    assert ev.expected_loss == pytest.approx(res.expected_loss)
    assert ev.expected_cost == pytest.approx(res.expected_cost)
    greedy = evaluate_exactly(p, "ig-adaptive", tau=None, budget=2.5)
    assert greedy.expected_loss >= res.expected_loss - 1e-12
