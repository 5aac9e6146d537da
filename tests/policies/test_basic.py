"""Random, FixedOrder and SortedBy."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.policies import FixedOrder, Random, SortedBy, StepContext
from problems import decisive_problem


def _ctx(available: np.ndarray, u: np.ndarray) -> StepContext:
    b = available.shape[0]
    return StepContext(
        available=available,
        current=np.full(b, -1),
        step=0,
        taken=~available,
        cost=np.zeros(b),
        u=u,
        views=np.zeros((b, 0), dtype=np.intp),
        outcomes=np.zeros((b, 0), dtype=np.intp),
    )


def _problem(m: int = 6, n: int = 3) -> ac.Problem:
    rng = np.random.default_rng(3)
    lik = rng.dirichlet(np.ones(2), size=(m, n)).transpose(0, 2, 1)
    return ac.Problem(lik)


def test_random_is_uniform_over_available_views():
    p = _problem()
    avail = np.array([[True, False, True, True, False, True]])
    u = np.linspace(0, 1, 4000, endpoint=False)
    ctx = _ctx(np.repeat(avail, u.size, axis=0), u)
    views = Random().select_batch(p, p.initial_belief(u.size), ctx)
    counts = np.bincount(views, minlength=6)
    # four available views, 1000 uniform grid points each
    assert counts.tolist() == [1000, 0, 1000, 1000, 0, 1000]


def test_random_returns_minus_one_when_nothing_is_available():
    p = _problem()
    ctx = _ctx(np.zeros((2, 6), dtype=bool), np.array([0.1, 0.9]))
    assert Random().select_batch(p, p.initial_belief(2), ctx).tolist() == [-1, -1]


def test_random_single_select_needs_reset_and_uses_its_rng():
    p = _problem()
    pol = Random()
    with pytest.raises(ac.InvalidProblem, match="reset"):
        pol.select(p, p.initial_belief(), [])
    pol.reset(p, rng=np.random.default_rng(0))
    picks = {pol.select(p, p.initial_belief(), [(0, 1)]) for _ in range(60)}
    assert 0 not in picks and len(picks) == 5


def test_random_orderings_differ_between_episodes():
    p = _problem()
    df = ac.evaluate(p, "random", max_views=6, n_episodes=20, rng=1, random_orderings=20)
    orders = {tuple(g.view.tolist()[1:]) for _, g in df.groupby("episode")}
    assert len(orders) > 10
    # every episode is a permutation of the views
    assert all(sorted(o) == list(range(6)) for o in orders)


def test_fixed_order_follows_the_order_and_stops_when_exhausted():
    p = _problem()
    ep = ac.simulate(
        p, FixedOrder([4, 1, 2]), hypothesis=0, max_views=6, rng=np.random.default_rng(0)
    )
    assert ep.views.tolist() == [4, 1, 2]
    ep = ac.simulate(p, "fixed", hypothesis=0, max_views=3, rng=np.random.default_rng(0))
    assert ep.views.tolist() == [0, 1, 2]


def test_fixed_order_rejects_bad_views():
    p = _problem()
    with pytest.raises(ac.InvalidProblem, match="order"):
        ac.simulate(p, FixedOrder([0, 9]), hypothesis=0, max_views=2, rng=np.random.default_rng(0))


def test_sorted_by_key_both_directions():
    p = _problem()
    key = np.array([3.0, 1.0, 5.0, 1.0, 0.0, 2.0])
    down = ac.simulate(p, SortedBy(key), hypothesis=0, max_views=6, rng=np.random.default_rng(0))
    up = ac.simulate(
        p, SortedBy(key, descending=False), hypothesis=0, max_views=6, rng=np.random.default_rng(0)
    )
    assert down.views.tolist() == [2, 0, 5, 1, 3, 4]
    assert up.views.tolist() == [4, 1, 3, 5, 0, 2]  # ties keep index order


def test_sorted_by_callable_and_bad_key():
    p = _problem()
    ep = ac.simulate(
        p,
        SortedBy(lambda prob: -np.arange(prob.n_views)),
        hypothesis=0,
        max_views=2,
        rng=np.random.default_rng(0),
    )
    assert ep.views.tolist() == [0, 1]
    with pytest.raises(ac.InvalidProblem, match="one score per view"):
        ac.simulate(
            p, SortedBy([1.0, 2.0]), hypothesis=0, max_views=1, rng=np.random.default_rng(0)
        )


def test_random_does_not_always_take_the_decisive_view_first():
    df = ac.evaluate(decisive_problem(), "random", max_views=1, n_episodes=1, rng=0)
    first = df[df.step == 1].view
    assert len(first) == 100  # random_orderings
    assert 0.05 < (first == 3).mean() < 0.35  # about 1/6


@pytest.mark.parametrize(
    ("policy", "expected"),
    [
        (ac.policies.FixedOrder([2, 0, 1]), [2, 0, 1, 2, 0, 1]),
        (ac.policies.SortedBy([1.0, 3.0, 2.0]), [1, 2, 0, 1, 2, 0]),
    ],
)
def test_ordered_policies_follow_their_order_with_revisits(policy, expected):
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 3), allow_revisit=True)
    ep = ac.simulate(p, policy, hypothesis=0, max_views=6, rng=np.random.default_rng(0))
    assert ep.views.tolist() == expected


def test_fixed_order_needs_a_view_and_a_reset():
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 3), prior=[1.0, 0.0])
    with pytest.raises(ac.InvalidProblem, match="at least one view"):
        ac.evaluate(p, ac.policies.FixedOrder([]), max_views=1)
    with pytest.raises(ac.InvalidProblem, match="reset"):
        ac.policies.FixedOrder().select(p, p.initial_belief(), [])
