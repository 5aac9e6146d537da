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


# -- evaluate_by_step: values after each number of views ------------------------------------


def _by_enumeration(
    p: ac.Problem, policy: str, k: int, world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Reference: every full outcome vector replayed through ac.evaluate, each episode weighted
    by its probability under ``world`` given its true hypothesis; ``(k + 1, N)`` accuracy
    (``correct``) and cumulative views."""
    import itertools

    m, o, n = p.likelihood.shape
    vecs = np.array(list(itertools.product(range(o), repeat=m)))  # (O^M, M)
    obs = np.tile(vecs, (n, 1))
    truth = np.repeat(np.arange(n), len(vecs))
    weight = np.prod(world[np.arange(m)[None, :], obs, truth[:, None]], axis=1)  # (E,)
    df = ac.evaluate(p, [policy], max_views=k, hypotheses=truth, observations=obs, rng=0)
    wide = df.pivot(index="episode", columns="step", values="correct").to_numpy(float)
    acc = np.stack([(weight[truth == h, None] * wide[truth == h]).sum(axis=0) for h in range(n)])
    return acc.T, weight


@pytest.mark.parametrize("policy", ["ig-adaptive", "ig-nonadaptive"])
def test_evaluate_by_step_matches_enumerating_every_outcome(policy: str) -> None:
    from activeclass.theory.tree import evaluate_by_step

    p = random_noisy_instance(3, 4, rng=np.random.default_rng(3))
    world = random_noisy_instance(3, 4, rng=np.random.default_rng(4)).likelihood
    for w in (None, world):
        ref, _ = _by_enumeration(p, policy, 3, p.likelihood if w is None else w)
        sv = evaluate_by_step(p, policy, max_views=3, world=w)
        assert sv.correct.shape == (4, 3) and sv.complete
        np.testing.assert_allclose(sv.correct, ref, atol=1e-12)
        np.testing.assert_allclose(sv.views, np.arange(4)[:, None] * np.ones((1, 3)))


def test_evaluate_by_step_splits_ties_and_sums_metrics() -> None:
    from activeclass.theory.tree import evaluate_by_step

    # view 0 says nothing; view 1 tells h0 from {h1, h2}; view 2 tells h1 from h2
    lik = np.array(
        [
            [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]],
            [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]],
            [[0.5, 1.0, 0.0], [0.5, 0.0, 1.0]],
        ]
    )
    p = ac.Problem(lik)
    order = ac.policies.FixedOrder()
    first = evaluate_by_step(p, order, max_views=3)
    split = evaluate_by_step(p, order, max_views=3, ties="split", metrics={"v": np.ones((3, 3))})
    # prior, and after the uninformative view: a three-way tie
    np.testing.assert_allclose(first.correct[:2], [[1, 0, 0], [1, 0, 0]])
    np.testing.assert_allclose(split.correct[:2], np.full((2, 3), 1 / 3))
    np.testing.assert_allclose(split.correct[2], [1.0, 0.5, 0.5])  # h1/h2 still tied
    np.testing.assert_allclose(split.correct[3], [1.0, 1.0, 1.0])
    np.testing.assert_allclose(split.metrics["v"], np.arange(4)[:, None] * np.ones((1, 3)))


def test_evaluate_by_step_truncates_and_refuses() -> None:
    from activeclass.errors import InvalidProblem, LimitExceeded
    from activeclass.theory.tree import evaluate_by_step

    p = random_noisy_instance(3, 6, rng=np.random.default_rng(0))
    cut = evaluate_by_step(p, "ig-adaptive", max_views=6, max_nodes=20, truncate=True)
    assert not cut.complete and cut.correct.shape[0] - 1 < 6 and cut.n_nodes <= 20
    full = evaluate_by_step(p, "ig-adaptive", max_views=6)
    np.testing.assert_allclose(cut.correct, full.correct[: cut.correct.shape[0]])
    with pytest.raises(LimitExceeded, match="max_nodes"):
        evaluate_by_step(p, "ig-adaptive", max_views=6, max_nodes=20)
    with pytest.raises(InvalidProblem, match="stochastic"):
        evaluate_by_step(p, "random", max_views=2)
    with pytest.raises(InvalidProblem, match="ties"):
        evaluate_by_step(p, "ig-adaptive", max_views=2, ties="last")
    with pytest.raises(InvalidProblem, match=r"world\[0, 1, 0\]"):
        lik = p.likelihood.copy()
        lik[0, 1, 0], lik[0, 0, 0] = 0.0, 1.0
        evaluate_by_step(ac.Problem(lik), "ig-adaptive", max_views=1, world=p.likelihood)
    with pytest.raises(InvalidProblem, match="metrics"):
        evaluate_by_step(p, "ig-adaptive", max_views=1, metrics={"x": np.ones((2, 2))})
