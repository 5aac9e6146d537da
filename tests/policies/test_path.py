"""path-rh: the receding-horizon path planner."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.policies import PathRecedingHorizon
from problems import line_costs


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
    df = ac.evaluate(p, [near, far], max_views=2, n_episodes=3, rng=0)
    first = df[df.step == 1].groupby("policy").view.unique()
    assert first["path-rh"].tolist() == [2]  # view 5 lies beyond the horizon
    assert first["path-far"].tolist() == [5]  # same set {2, 5}: the better first view


def test_path_receding_horizon_rejects_bad_horizon():
    with pytest.raises(ac.InvalidArgument, match="horizon_cost"):
        PathRecedingHorizon(horizon_cost=-1.0)
    with pytest.raises(ac.InvalidArgument, match=r"seed = 1\.5"):
        PathRecedingHorizon(seed=1.5)  # type: ignore[arg-type]


def test_monte_carlo_path_rh_select_matches_the_harness_and_ignores_u():
    # max_tuples = 1 forces the Monte Carlo set objective from the second view on
    rng = np.random.default_rng(5)
    lik = rng.dirichlet(np.full(3, 0.7), size=(5, 3)).transpose(0, 2, 1)
    p = ac.Problem(lik, costs=line_costs(5))
    pol = PathRecedingHorizon(horizon_cost=3.0, max_tuples=1, n_samples=32)
    df = ac.evaluate(p, [pol], max_views=3, n_episodes=4, rng=1)
    assert len(df[df.step >= 1]) == 12
    for _, ep in df[df.step >= 1].groupby("episode"):
        ep = ep.sort_values("step")
        history: list = []
        belief = p.initial_belief()
        for v, o in zip(ep.view.tolist(), ep.outcome.tolist(), strict=True):
            assert pol.select(p, belief, history) == v
            belief = ac.belief.update(p, belief, int(v), int(o))
            history.append((int(v), int(o)))


def test_path_rh_with_free_repeated_looks_plans_a_bounded_path():
    # zero diagonal + revisits: the horizon never shrinks, the path length must bound planning
    lik = np.array([[[0.55, 0.45], [0.45, 0.55]]] * 4)
    p = ac.Problem(lik, costs=line_costs(4), allow_revisit=True)
    pol = ac.policies.PathRecedingHorizon(horizon_cost=2.0)
    pol.reset(p, rng=np.random.default_rng(0))
    calls = {"n": 0}
    original = ac.setfunctions.SetGain.add

    def counting_add(self, view):
        calls["n"] += 1
        return original(self, view)

    ac.setfunctions.SetGain.add = counting_add
    try:
        ac.simulate(p, pol, hypothesis=0, max_views=1, rng=np.random.default_rng(0), reset=False)
    finally:
        ac.setfunctions.SetGain.add = original
    # at most M candidates x M views per path
    assert calls["n"] <= 4 * 4


def test_path_receding_horizon_rejects_a_horizon_that_is_not_a_number():
    with pytest.raises(ac.InvalidArgument, match="number"):
        ac.policies.PathRecedingHorizon("x")
