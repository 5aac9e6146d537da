"""Greedy information gain (adaptive, offline), expected loss, cost-aware, lookahead, path-rh."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.special import entr

import activeclass as ac
from activeclass.policies import (
    CostAware,
    GreedyInformationGain,
    Lookahead,
    PathRecedingHorizon,
)


def decisive_problem() -> ac.Problem:
    """Four hypotheses; view 3 identifies the hypothesis exactly, the others are noisy halves."""
    m, n = 6, 4
    lik = np.zeros((m, n, n))
    for v in range(m):
        if v == 3:
            lik[v] = np.eye(n)
        else:
            split = (np.arange(n) + v) % 2
            lik[v, 0] = np.where(split == 0, 0.7, 0.3)
            lik[v, 1] = 1 - lik[v, 0]
    return ac.Problem(lik)


@pytest.mark.parametrize(
    "name", ["ig-adaptive", "ig-nonadaptive", "expected-loss", "lookahead-1", "cost-aware"]
)
def test_greedy_policies_take_the_decisive_view_first(name):
    p = decisive_problem()
    df = ac.evaluate(p, name, n_views=1, n_episodes=20, seed=0)
    assert (df[df.step == 1].view == 3).all()


def test_lookahead_two_takes_the_decisive_view_within_its_horizon():
    # any two-view tree containing view 3 reaches zero loss, so the tie may put it second
    df = ac.evaluate(decisive_problem(), "lookahead-2", n_views=2, n_episodes=20, seed=0)
    took = df[df.step > 0].groupby("episode").view.apply(lambda v: 3 in set(v))
    assert took.all()
    assert (df[df.step == 2].expected_loss == 0).all()


def test_random_does_not_always_take_the_decisive_view_first():
    df = ac.evaluate(decisive_problem(), "random", n_views=1, n_episodes=1, seed=0)
    first = df[df.step == 1].view
    assert len(first) == 100  # random_orderings
    assert 0.05 < (first == 3).mean() < 0.35  # about 1/6


def noiseless_binary_problem(seed: int, m: int = 8, n: int = 6) -> ac.Problem:
    rng = np.random.default_rng(seed)
    bits = rng.integers(0, 2, size=(m, n))
    lik = np.stack([1 - bits, bits], axis=1).astype(float)
    return ac.Problem(lik, prior=rng.dirichlet(np.ones(n)))


@pytest.mark.parametrize("seed", range(5))
def test_cost_aware_equals_ig_adaptive_with_unit_costs_noiseless_binary(seed):
    p = noiseless_binary_problem(seed)
    df = ac.evaluate(p, ["cost-aware", "ig-adaptive"], n_views=5, n_episodes=30, seed=seed)
    a = df[df.policy == "cost-aware"].view.to_numpy()
    b = df[df.policy == "ig-adaptive"].view.to_numpy()
    np.testing.assert_array_equal(a, b)


def test_cost_aware_prefers_a_near_view_over_a_marginally_better_far_one():
    # view 0: IG slightly better but far; view 1 nearly as good and close to the start view 2
    lik = np.array(
        [
            [[0.92, 0.08], [0.08, 0.92]],
            [[0.9, 0.1], [0.1, 0.9]],
            [[0.5, 0.5], [0.5, 0.5]],
        ]
    )
    costs = np.array([[0, 10, 10], [10, 0, 1], [10, 1, 0]], dtype=float)
    p = ac.Problem(lik, costs=costs, start_costs=[10.0, 10.0, 0.0])
    ig = ac.information_gain(p, p.initial_belief())
    assert ig[0] > ig[1]
    # start at view 2 (free), then choose
    df = ac.evaluate(
        p,
        [
            ac.policies.FixedOrder([2], name="first"),
        ],
        n_views=1,
        n_episodes=1,
    )
    assert df.view.iloc[-1] == 2
    ctx = ac.policies.history_context(p, [(2, 0)])
    b = ac.update(p, p.initial_belief(), 2, 0)
    assert CostAware().select(p, b, [(2, 0)]) == 1
    assert GreedyInformationGain().select(p, b, [(2, 0)]) == 0
    assert ctx.current.tolist() == [2]


def test_cost_aware_rejects_bad_epsilon():
    with pytest.raises(ac.InvalidProblem, match="epsilon"):
        CostAware(epsilon=0.0)


def _random_problem(seed: int, m: int = 5, o: int = 3, n: int = 4) -> ac.Problem:
    rng = np.random.default_rng(seed)
    lik = rng.dirichlet(np.full(o, 0.6), size=(m, n)).transpose(0, 2, 1)
    return ac.Problem(lik, prior=rng.dirichlet(np.ones(n)))


@pytest.mark.parametrize("seed", range(4))
def test_lookahead_depth_one_equals_the_greedy_policies(seed):
    p = _random_problem(seed)
    la_ig = Lookahead(1, "ig", name="la-ig")
    la_loss = Lookahead(1, "loss", name="la-loss")
    df = ac.evaluate(
        p, [la_ig, "ig-adaptive", la_loss, "expected-loss"], n_views=4, n_episodes=25, seed=seed
    )
    v = {k: g.view.to_numpy() for k, g in df.groupby("policy")}
    np.testing.assert_array_equal(v["la-ig"], v["ig-adaptive"])
    np.testing.assert_array_equal(v["la-loss"], v["expected-loss"])


def _brute_force_value(
    p: ac.Problem, b: np.ndarray, avail: set[int], depth: int, objective: str
) -> float:
    """Exact expectimax by plain recursion over views and outcomes."""
    if depth == 0 or not avail:
        return -(b @ p.loss.T).min() if objective == "loss" else -entr(b).sum()
    best = -np.inf
    for v in avail:
        total = 0.0
        for o in range(p.n_outcomes):
            joint = b * p.likelihood[v, o]
            po = joint.sum()
            if po > 0:
                total += po * _brute_force_value(p, joint / po, avail - {v}, depth - 1, objective)
        best = max(best, total)
    return best


@pytest.mark.parametrize(("seed", "objective"), [(0, "loss"), (1, "ig"), (2, "loss")])
def test_lookahead_two_matches_brute_force_expectimax(seed, objective):
    p = _random_problem(seed, m=4, o=2, n=3)
    b = p.prior
    la = Lookahead(2, objective)
    q = la._q(p, b[None], np.ones((1, 4), dtype=bool), 2)[0]
    for v in range(4):
        ref = 0.0
        for o in range(2):
            joint = b * p.likelihood[v, o]
            po = joint.sum()
            if po > 0:
                ref += po * _brute_force_value(p, joint / po, set(range(4)) - {v}, 1, objective)
        assert q[v] == pytest.approx(ref, abs=1e-12)
    assert q.max() == pytest.approx(
        _brute_force_value(p, b, set(range(4)), 2, objective), abs=1e-12
    )


def test_lookahead_refuses_huge_trees():
    p = ac.Problem(np.full((40, 2, 3), 0.5))
    with pytest.raises(ac.LimitExceeded, match="lower the depth"):
        ac.evaluate(p, "lookahead-6", n_views=1, n_episodes=1)


def _set_ig_brute(p: ac.Problem, views: tuple[int, ...]) -> float:
    """I(H; O_A) by enumerating every joint outcome of the set."""
    prior = p.prior
    h_o = 0.0
    for outs in itertools.product(range(p.n_outcomes), repeat=len(views)):
        joint = prior.copy()
        for v, o in zip(views, outs, strict=True):
            joint = joint * p.likelihood[v, o]
        h_o += entr(joint.sum())
    cond = sum(prior @ p.model.conditional_entropy[v] for v in views)
    return h_o - cond


@given(st.integers(0, 10_000))
def test_set_information_gain_exact_equals_enumeration(seed):
    from activeclass.setfunctions import set_information_gain

    p = _random_problem(seed, m=4, o=3, n=4)
    for k in range(1, 4):
        views = tuple(range(k))
        assert set_information_gain(p, views) == pytest.approx(_set_ig_brute(p, views), abs=1e-10)


def test_set_information_gain_monte_carlo_is_close_to_exact():
    from activeclass.setfunctions import set_information_gain

    p = _random_problem(11, m=8, o=3, n=4)
    exact = _set_ig_brute(p, tuple(range(8)))
    mc = set_information_gain(
        p, range(8), max_tuples=50, n_samples=20000, rng=np.random.default_rng(0)
    )
    assert mc == pytest.approx(exact, abs=0.03)
    with pytest.raises(ac.InvalidProblem, match="rng"):
        set_information_gain(p, range(8), max_tuples=50)


@given(st.integers(0, 10_000), st.booleans())
def test_lazy_greedy_gives_the_same_order_as_plain_greedy(seed, noiseless):
    from activeclass.setfunctions import greedy_order

    p = (
        noiseless_binary_problem(seed, m=10, n=6)
        if noiseless
        else _random_problem(seed, m=9, o=2, n=5)
    )
    lazy = greedy_order(p, 6, lazy=True)
    plain = greedy_order(p, 6, lazy=False)
    assert lazy.order == plain.order
    assert lazy.gains == pytest.approx(plain.gains, abs=0)
    assert lazy.n_evaluations <= plain.n_evaluations


def test_lazy_greedy_saves_evaluations_on_many_views():
    from activeclass.setfunctions import greedy_order

    rng = np.random.default_rng(0)
    lik = rng.dirichlet(np.ones(2), size=(200, 20)).transpose(0, 2, 1)
    p = ac.Problem(lik)
    lazy = greedy_order(p, 6, lazy=True)
    plain = greedy_order(p, 6, lazy=False)
    assert lazy.order == plain.order
    assert plain.n_evaluations >= 3 * lazy.n_evaluations


@pytest.mark.parametrize("seed", range(6))
def test_greedy_set_is_within_one_minus_one_over_e_of_the_best_set(seed):
    from activeclass.setfunctions import greedy_order

    p = _random_problem(seed, m=6, o=2, n=4)
    for k in (2, 3):
        g = greedy_order(p, k).value
        best = max(_set_ig_brute(p, c) for c in itertools.combinations(range(6), k))
        assert g >= (1 - 1 / np.e) * best - 1e-12
        assert g <= best + 1e-12


def test_nonadaptive_order_is_fixed_across_episodes_and_adaptive_is_not():
    p = _random_problem(5, m=6, o=3, n=5)
    df = ac.evaluate(p, ["ig-nonadaptive", "ig-adaptive"], n_views=6, n_episodes=40, seed=2)
    na = {tuple(g.view.tolist()) for _, g in df[df.policy == "ig-nonadaptive"].groupby("episode")}
    ad = {tuple(g.view.tolist()) for _, g in df[df.policy == "ig-adaptive"].groupby("episode")}
    assert len(na) == 1
    assert len(ad) > 1


def test_path_receding_horizon_respects_the_horizon_and_runs_in_the_harness():
    # views on a line at unit spacing, the vehicle starts at view 0; view 5 is the most
    # informative but 5 away, view 2 is informative and 2 away
    m = 6
    pos = np.arange(m, dtype=float)
    costs = np.abs(pos[:, None] - pos[None, :])
    lik = np.full((m, 2, 2), 0.5)
    lik[5] = [[0.95, 0.05], [0.05, 0.95]]
    lik[2] = [[0.8, 0.2], [0.2, 0.8]]
    p = ac.Problem(lik, costs=costs, start_costs=pos)
    near = PathRecedingHorizon(horizon_cost=2.0)
    far = PathRecedingHorizon(horizon_cost=10.0, name="path-far")
    df = ac.evaluate(p, [near, far], n_views=2, n_episodes=3, seed=0)
    first = df[df.step == 1].groupby("policy").view.unique()
    assert first["path-rh"].tolist() == [2]  # view 5 lies beyond the horizon
    assert first["path-far"].tolist() == [5]  # same set {2, 5}: the better first view


def test_path_receding_horizon_rejects_bad_horizon():
    with pytest.raises(ac.InvalidProblem, match="horizon_cost"):
        PathRecedingHorizon(horizon_cost=-1.0)


def test_enumerating_planners_compile_a_feature_model():
    from activeclass.models import Categorical, FeatureModel

    model = FeatureModel(
        [Categorical([[0.2, 0.8], [0.6, 0.4]]), Categorical([[0.7, 0.3], [0.1, 0.9]])],
        visibility=[[[1, 1], [0, 0]], [[0, 0], [1, 1]], [[1, 1], [1, 1]]],
    )
    feat, table = ac.Problem(model), model.to_problem()
    names = ["ig-nonadaptive", "lookahead-2", "path-rh"]
    # the same recorded worlds, as feature vectors and as table codes
    rng = np.random.default_rng(0)
    truth = rng.integers(2, size=15)
    views = np.tile(np.arange(3), 15)
    worlds = model.sample(views, np.repeat(truth, 3), rng=rng)  # (45, K)
    codes = model.encode(views, worlds).reshape(15, 3)
    kw = dict(n_views=3, hypotheses=truth, seed=4)
    a = ac.evaluate(feat, names, observations=worlds.reshape(15, 3, -1), **kw)
    b = ac.evaluate(table, names, observations=codes, **kw)
    np.testing.assert_array_equal(a.view, b.view)
    np.testing.assert_allclose(a.expected_loss, b.expected_loss, atol=1e-12)
    assert feat.tabular() is feat.tabular()  # compiled once


def test_offline_greedy_samples_a_continuous_feature_model():
    from activeclass.models import Categorical, FeatureModel, Gaussian
    from activeclass.setfunctions import greedy_order

    model = FeatureModel(
        [Categorical([[0.2, 0.8], [0.6, 0.4]]), Gaussian(mean=[1.0, 1.6], std=[0.3, 0.5])],
        visibility=[[[1, 1], [0, 0]], [[0, 0], [1, 0.4]], [[1, 1], [1, 1]]],
    )
    p = ac.Problem(model)
    with pytest.raises(ac.InvalidProblem, match="rng"):
        greedy_order(p, 2)
    lazy = greedy_order(p, 3, lazy=True, n_samples=400, rng=np.random.default_rng(0))
    plain = greedy_order(p, 3, lazy=False, n_samples=400, rng=np.random.default_rng(0))
    assert not lazy.exact and lazy.order == plain.order
    # the first gain is the model's own one-step IG at the prior, up to Monte Carlo error
    ig0 = ac.information_gain(p, p.prior)
    assert lazy.order[0] == int(np.argmax(ig0))
    assert lazy.gains[0] == pytest.approx(ig0.max(), abs=0.05)
    df = ac.evaluate(p, ["ig-nonadaptive", "random"], n_views=2, n_episodes=30, seed=0)
    assert set(df.policy) == {"ig-nonadaptive", "random"}
