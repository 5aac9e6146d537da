"""Greedy information gain (adaptive, offline), expected loss, cost-aware; planners on feature models."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.policies import (
    CostAware,
    GreedyInformationGain,
)
from problems import (
    decisive_problem,
    line_costs,
    noiseless_binary_problem,
    pose_problem,
    random_problem,
)


@pytest.mark.parametrize(
    "name", ["ig-adaptive", "ig-nonadaptive", "expected-loss", "lookahead-1", "cost-aware"]
)
def test_greedy_policies_take_the_decisive_view_first(name):
    p = decisive_problem()
    df = ac.evaluate(p, name, max_views=1, n_episodes=20, rng=0)
    assert (df[df.step == 1].view == 3).all()


@pytest.mark.parametrize("seed", range(5))
def test_cost_aware_equals_ig_adaptive_with_unit_costs_noiseless_binary(seed):
    p = noiseless_binary_problem(seed)
    df = ac.evaluate(p, ["cost-aware", "ig-adaptive"], max_views=5, n_episodes=30, rng=seed)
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
        max_views=1,
        n_episodes=1,
    )
    assert df.view.iloc[-1] == 2
    ctx = ac.policies.history_context(p, [(2, 0)])
    b = ac.update(p, p.initial_belief(), 2, 0)
    assert CostAware().select(p, b, [(2, 0)]) == 1
    assert GreedyInformationGain().select(p, b, [(2, 0)]) == 0
    assert ctx.current.tolist() == [2]


def test_cost_aware_rejects_bad_epsilon():
    with pytest.raises(ac.InvalidArgument, match="epsilon"):
        CostAware(epsilon=0.0)


def test_nonadaptive_order_is_fixed_across_episodes_and_adaptive_is_not():
    p = random_problem(5, m=6, o=3, n=5)
    df = ac.evaluate(p, ["ig-nonadaptive", "ig-adaptive"], max_views=6, n_episodes=40, rng=2)
    na = {tuple(g.view.tolist()) for _, g in df[df.policy == "ig-nonadaptive"].groupby("episode")}
    ad = {tuple(g.view.tolist()) for _, g in df[df.policy == "ig-adaptive"].groupby("episode")}
    assert len(na) == 1
    assert len(ad) > 1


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
    kw = dict(max_views=3, hypotheses=truth, rng=4)
    a = ac.evaluate(feat, names, observations=worlds.reshape(15, 3, -1), **kw)
    b = ac.evaluate(table, names, observations=codes, **kw)
    np.testing.assert_array_equal(a.view, b.view)
    np.testing.assert_allclose(a.expected_loss, b.expected_loss, atol=1e-12)
    assert feat.tabular() is feat.tabular()  # compiled once


def test_cost_aware_moves_when_repeated_looks_are_free():
    lik = np.array(
        [[[0.55, 0.45], [0.45, 0.55]], [[0.95, 0.05], [0.05, 0.95]], [[0.5, 0.5], [0.5, 0.5]]]
    )
    p = ac.Problem(lik, costs=line_costs(3), allow_revisit=True)
    b = ac.update(p, p.initial_belief(), 0, 0)
    assert ac.policies.CostAware().select(p, b, [(0, 0)]) == 1


def test_cost_aware_rejects_an_epsilon_that_is_not_a_number():
    with pytest.raises(ac.InvalidArgument, match="number"):
        ac.policies.CostAware("x")


def test_offline_plan_is_reused_only_where_it_would_be_recomputed_equal(monkeypatch):
    """Problems differing only in start costs share the plan; another prior, model or seed
    recomputes it; a reused plan equals a fresh one (Monte Carlo regime: continuous outcomes)."""
    from activeclass import setfunctions
    from activeclass.models import FeatureModel, Gaussian

    rng = np.random.default_rng(0)
    model = FeatureModel(
        [Gaussian(mean=rng.normal(size=3) * 2, std=np.ones(3)) for _ in range(4)],
        visibility=np.eye(4),
    )
    calls = []
    real = setfunctions.greedy_order
    monkeypatch.setattr(
        setfunctions, "greedy_order", lambda *a, **k: calls.append(1) or real(*a, **k)
    )
    pol = ac.policies.make("ig-nonadaptive", n_samples=64)
    a = ac.Problem(model, start_costs=[0.0, 1.0, 2.0, 3.0])
    b = ac.Problem(model, start_costs=[3.0, 2.0, 1.0, 0.0])
    pol.reset(a, rng=np.random.default_rng(1))
    first = pol.order.copy()
    pol.reset(b, rng=np.random.default_rng(1))
    assert len(calls) == 1 and (pol.order == first).all()
    fresh = ac.policies.make("ig-nonadaptive", n_samples=64)
    fresh.reset(b, rng=np.random.default_rng(1))
    assert (fresh.order == first).all()
    pol.reset(b, rng=np.random.default_rng(2))  # another seed
    pol.reset(ac.Problem(model, prior=[0.7, 0.2, 0.1]), rng=np.random.default_rng(2))
    pol.reset(
        ac.Problem(FeatureModel(model.features, visibility=np.eye(4))), rng=np.random.default_rng(2)
    )
    assert len(calls) == 5  # a, the fresh policy, the new seed, prior and model


@pytest.mark.parametrize("name", ["ig-adaptive", "ig-nonadaptive", "cost-aware"])
def test_class_objective_skips_a_pose_only_view_that_the_joint_one_takes(name):
    p = pose_problem()
    ig = ac.information_gain(p, p.initial_belief(), target="hypothesis")
    assert ig.argmax() == 0  # the pose view has the highest joint gain
    df = ac.evaluate(p, [name], max_views=1, n_episodes=20, rng=0)
    assert set(df[df.step == 1].view) == {1}
    if name != "cost-aware":
        joint = ac.evaluate(p, [f"{name}-joint"], max_views=1, n_episodes=20, rng=0)
        assert set(joint[joint.step == 1].view) == {0}
        assert ac.policies.make(f"{name}-joint").target == "hypothesis"


def test_class_objective_batched_equals_single():
    p = pose_problem(n_classes=3, n_poses=3, accuracy=0.7)
    for name in ("ig-adaptive", "ig-nonadaptive", "ig-adaptive-joint"):
        a = ac.evaluate(p, [name], max_views=3, n_episodes=25, rng=3, batched=True)
        b = ac.evaluate(p, [name], max_views=3, n_episodes=25, rng=3, batched=False)
        assert a.view.tolist() == b.view.tolist()
        assert a.correct.tolist() == b.correct.tolist()


def test_bad_target_is_named():
    with pytest.raises(ac.InvalidArgument, match="target = 'pose'"):
        GreedyInformationGain(target="pose")
