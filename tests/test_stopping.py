"""Stopping rules stop exactly where they should."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.stopping import AnyOf, Budget, ExpectedLossBelow, MaxViews


def _problem(costs=None, start_costs=None) -> ac.Problem:
    rng = np.random.default_rng(0)
    lik = rng.dirichlet(np.full(3, 0.5), size=(8, 4)).transpose(0, 2, 1)
    return ac.Problem(lik, costs=costs, start_costs=start_costs)


@pytest.mark.parametrize("k", [0, 1, 3, 8])
def test_max_views_stops_after_exactly_k(k):
    df = ac.evaluate(_problem(), ["ig-adaptive", "random"], stop=MaxViews(k), n_episodes=10)
    assert (df.groupby(["policy", "episode"]).step.max() == k).all()


@pytest.mark.parametrize("tau", [0.0, 0.05, 0.2, 0.6])
def test_expected_loss_below_stops_at_the_first_step_at_or_under_tau(tau):
    df = ac.evaluate(_problem(), "ig-adaptive", stop=ExpectedLossBelow(tau), n_episodes=30, rng=4)
    for _, g in df.groupby("episode"):
        el = g.expected_loss.to_numpy()
        # every earlier step is above tau; the last is at or under tau unless views ran out
        assert (el[:-1] > tau).all()
        assert el[-1] <= tau or len(el) == 9


def test_budget_keeps_cumulative_cost_within_budget_and_stops_when_nothing_fits():
    pos = np.arange(8, dtype=float)
    costs = np.abs(pos[:, None] - pos[None, :]) + 0.5
    p = _problem(costs=costs, start_costs=np.full(8, 0.5))
    df = ac.evaluate(p, ["ig-adaptive", "random", "cost-aware"], stop=Budget(4.0), n_episodes=20)
    assert (df.cost <= 4.0 + 1e-9).all()
    for (_, _), g in df.groupby(["policy", "episode"]):
        last = g.iloc[-1]
        taken = set(g.view.iloc[1:])
        # nothing affordable remained at the stop
        remaining = 4.0 - last.cost
        others = [v for v in range(8) if v not in taken]
        assert all(costs[int(last.view), v] > remaining + 1e-9 for v in others)


def test_rules_combine_with_or():
    rule = MaxViews(2) | ExpectedLossBelow(0.0) | Budget(10.0)
    assert isinstance(rule, AnyOf)
    assert rule.max_views() == 2 and rule.budget() == 10.0
    df = ac.evaluate(_problem(), "ig-adaptive", stop=rule, n_episodes=5)
    assert df.step.max() == 2
    both = ac.evaluate(_problem(), "ig-adaptive", max_views=3, stop=MaxViews(1), n_episodes=5)
    assert both.step.max() == 1


def test_bad_rules_are_rejected():
    with pytest.raises(ac.InvalidArgument, match="MaxViews"):
        MaxViews(-1)
    with pytest.raises(ac.InvalidArgument, match="tau"):
        ExpectedLossBelow(float("nan"))
    with pytest.raises(ac.InvalidArgument, match="Budget"):
        Budget(-2.0)
    with pytest.raises(ac.InvalidArgument, match="must be a number"):
        ExpectedLossBelow("x")
    with pytest.raises(ac.InvalidArgument, match="must be a number"):
        Budget(None)
    with pytest.raises(ac.InvalidArgument, match="max_views or a stop rule"):
        ac.evaluate(_problem(), "random")
    with pytest.raises(ac.InvalidArgument, match="StopRule"):
        ac.evaluate(_problem(), "random", stop=3)
