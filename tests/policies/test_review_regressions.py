"""Regression tests for defects found in review (each reproducer from the review, now fixed)."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.setfunctions import greedy_order, set_information_gain


def _line_costs(m: int) -> np.ndarray:
    pos = np.arange(float(m))
    return np.abs(pos[:, None] - pos[None])


def test_path_rh_with_free_repeated_looks_plans_a_bounded_path():
    # zero diagonal + revisits: the horizon never shrinks, the path length must bound planning
    lik = np.array([[[0.55, 0.45], [0.45, 0.55]]] * 4)
    p = ac.Problem(lik, costs=_line_costs(4), allow_revisit=True)
    pol = ac.policies.PathRecedingHorizon(horizon_cost=2.0)
    pol.reset(p, rng=np.random.default_rng(0))
    calls = {"n": 0}
    original = ac.setfunctions.SetGain.add

    def counting_add(self, view):
        calls["n"] += 1
        return original(self, view)

    ac.setfunctions.SetGain.add = counting_add
    try:
        ac.simulate(p, pol, hypothesis=0, n_views=1, rng=np.random.default_rng(0), reset=False)
    finally:
        ac.setfunctions.SetGain.add = original
    # at most M candidates x M views per path
    assert calls["n"] <= 4 * 4


@pytest.mark.parametrize(
    ("policy", "expected"),
    [
        (ac.policies.FixedOrder([2, 0, 1]), [2, 0, 1, 2, 0, 1]),
        (ac.policies.SortedBy([1.0, 3.0, 2.0]), [1, 2, 0, 1, 2, 0]),
    ],
)
def test_ordered_policies_follow_their_order_with_revisits(policy, expected):
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 3), allow_revisit=True)
    ep = ac.simulate(p, policy, hypothesis=0, n_views=6, rng=np.random.default_rng(0))
    assert ep.views.tolist() == expected


def test_lookahead_three_breaks_ties_with_true_shorter_horizon_values():
    bits = np.array(
        [
            [0, 0, 1, 0, 0],
            [1, 1, 1, 0, 1],
            [0, 1, 0, 0, 0],
            [0, 0, 0, 0, 0],
            [1, 1, 0, 1, 0],
            [0, 0, 1, 0, 1],
        ]
    )
    p = ac.Problem(np.stack([1 - bits, bits], axis=1).astype(float))
    la = ac.policies.Lookahead(3)
    full = np.ones((1, 6), dtype=bool)
    q3 = la._q(p, p.prior[None], full, 3)[0]
    q2 = la._q(p, p.prior[None], full, 2)[0]
    tied = q3 >= q3.max() - 1e-12
    best2 = np.where(tied, q2, -np.inf)
    expected = int(np.flatnonzero(best2 >= best2.max() - 1e-12)[0])
    assert expected == 4
    assert la.select(p, p.initial_belief(), []) == expected


def test_lazy_equals_plain_greedy_in_the_monte_carlo_regime():
    r = np.random.default_rng(40)
    p = ac.Problem(r.dirichlet(np.full(2, 0.6), size=(4, 3)).transpose(0, 2, 1))
    kw = {"max_tuples": 2, "n_samples": 50}
    a = greedy_order(p, 4, lazy=True, rng=np.random.default_rng(0), **kw)
    b = greedy_order(p, 4, lazy=False, rng=np.random.default_rng(0), **kw)
    assert not a.exact
    assert a.order == b.order and a.gains == b.gains


def test_cost_aware_moves_when_repeated_looks_are_free():
    lik = np.array(
        [[[0.55, 0.45], [0.45, 0.55]], [[0.95, 0.05], [0.05, 0.95]], [[0.5, 0.5], [0.5, 0.5]]]
    )
    p = ac.Problem(lik, costs=_line_costs(3), allow_revisit=True)
    b = ac.update(p, p.initial_belief(), 0, 0)
    assert ac.policies.CostAware().select(p, b, [(0, 0)]) == 1


def test_set_information_gain_validates_views():
    p = ac.Problem(np.array([[[0.5, 0.5], [0.5, 0.5]], [[0.9, 0.1], [0.1, 0.9]]]))
    for bad in ([-1], [0.7], [1.7], [2]):
        with pytest.raises(ac.InvalidProblem, match="views"):
            set_information_gain(p, bad)
    with pytest.raises(ac.InvalidProblem, match="revisits"):
        set_information_gain(p, [1, 1])
    with pytest.raises(ac.InvalidProblem, match=r"k = 1\.5"):
        greedy_order(p, 1.5)


def test_metric_values_count_once_per_view_with_revisits():
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 2), allow_revisit=True)
    df = ac.evaluate(
        p,
        ac.policies.FixedOrder([0, 0, 1]),
        n_views=3,
        n_episodes=2,
        metrics={"px": np.array([[1.0, 10.0], [1.0, 10.0]])},
    )
    slow = ac.evaluate(
        p,
        ac.policies.FixedOrder([0, 0, 1]),
        n_views=3,
        n_episodes=2,
        metrics={"px": np.array([[1.0, 10.0], [1.0, 10.0]])},
        batched=False,
    )
    assert df[df.episode == 0].px.tolist() == [0, 1, 1, 11]
    assert df.px.tolist() == slow.px.tolist()


def test_bad_arguments_get_clear_errors():
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 3), prior=[1.0, 0.0])
    for kw, match in [
        ({"seed": -1}, "seed"),
        ({"seed": "a"}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"batch_size": 0}, "batch_size"),
        ({"hypotheses": []}, "at least one"),
        ({"random_orderings": -5}, "random_orderings"),
        ({"metrics": [1]}, "mapping"),
        ({"hypotheses": [1]}, "prior 0"),
    ]:
        with pytest.raises(ac.InvalidProblem, match=match):
            ac.evaluate(p, "random", n_views=1, **kw)
    with pytest.raises(ac.InvalidProblem, match="policies"):
        ac.evaluate(p, None, n_views=1)
    with pytest.raises(ac.InvalidProblem, match="at least one view"):
        ac.evaluate(p, ac.policies.FixedOrder([]), n_views=1)
    with pytest.raises(ac.InvalidProblem, match="reset"):
        ac.policies.FixedOrder().select(p, p.initial_belief(), [])
    for factory in (
        lambda: ac.policies.PathRecedingHorizon("x"),
        lambda: ac.policies.CostAware("x"),
    ):
        with pytest.raises(ac.InvalidProblem, match="number"):
            factory()
    with pytest.raises(ac.InvalidArgument, match="lookahead-2"):
        ac.policies.make("lookahead-2", foo=1)
    with pytest.raises(ac.InvalidProblem, match="one hypothesis"):
        ac.simulate(p, "random", hypothesis=[0, 1], n_views=1, rng=np.random.default_rng(0))
    with pytest.raises(ac.InvalidProblem, match="boolean mask"):
        ac.policies.GreedyInformationGain().select(p, p.initial_belief(), [], available=[True])
    # a probability array is accepted wherever a Belief is
    assert ac.policies.GreedyInformationGain().select(p, np.array([0.5, 0.5]), []) in (0, 1, 2)
