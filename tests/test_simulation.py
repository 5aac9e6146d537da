"""simulate(): one episode, its record, replay, revisits, seeds."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac


def _problem(**kw) -> ac.Problem:
    rng = np.random.default_rng(1)
    lik = rng.dirichlet(np.full(3, 0.7), size=(6, 4)).transpose(0, 2, 1)
    return ac.Problem(lik, **kw)


def test_episode_record_is_consistent_with_bayes_updates():
    p = _problem()
    ep = ac.simulate(p, "ig-adaptive", hypothesis=2, max_views=5, rng=np.random.default_rng(7))
    assert ep.n_taken == 5 and len(set(ep.views.tolist())) == 5
    b = p.initial_belief()
    np.testing.assert_allclose(ep.beliefs[0], p.prior)
    for t, (v, o) in enumerate(zip(ep.views, ep.outcomes, strict=True)):
        b = ac.update(p, b, int(v), int(o))
        np.testing.assert_allclose(ep.beliefs[t + 1], b.probs, atol=1e-12)
        assert ep.decisions[t + 1] == ac.decide(p, b)
        assert ep.expected_losses[t + 1] == pytest.approx(ac.expected_loss(p, b))
        assert ep.entropies[t + 1] == pytest.approx(ac.entropy(b))
    assert ep.costs.tolist() == [0, 1, 2, 3, 4, 5]
    assert ep.decision == ep.decisions[-1]
    assert ep.correct == (ep.decision == 2)


def test_same_seed_same_episode_different_seed_different_outcomes():
    p = _problem()
    a = ac.simulate(p, "random", hypothesis=0, max_views=6, rng=np.random.default_rng(3))
    b = ac.simulate(p, "random", hypothesis=0, max_views=6, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(a.views, b.views)
    np.testing.assert_array_equal(a.outcomes, b.outcomes)
    diffs = [
        ac.simulate(
            p, "random", hypothesis=0, max_views=6, rng=np.random.default_rng(s)
        ).views.tolist()
        for s in range(10)
    ]
    assert len({tuple(d) for d in diffs}) > 1


def test_replayed_observations_are_used_as_given():
    p = _problem()
    obs = np.array([2, 0, 1, 1, 0, 2])
    ep = ac.simulate(
        p, "ig-adaptive", hypothesis=1, max_views=6, rng=np.random.default_rng(0), observations=obs
    )
    np.testing.assert_array_equal(ep.outcomes, obs[ep.views])
    b = p.initial_belief()
    for v in ep.views:
        b = ac.update(p, b, int(v), int(obs[v]))
    np.testing.assert_allclose(ep.beliefs[-1], b.probs, atol=1e-12)


def test_replay_errors():
    p = _problem()
    with pytest.raises(ac.InvalidProblem, match="one outcome per view"):
        ac.simulate(
            p,
            "random",
            hypothesis=0,
            max_views=2,
            rng=np.random.default_rng(0),
            observations=[0, 1],
        )
    with pytest.raises(ac.InvalidProblem, match="outcome index out of range"):
        ac.simulate(
            p,
            "random",
            hypothesis=0,
            max_views=2,
            rng=np.random.default_rng(0),
            observations=[0, 1, 2, 3, 0, 0],
        )
    noiseless = ac.Problem(np.stack([np.eye(2), np.eye(2)]))
    with pytest.raises(ac.ImpossibleObservation, match="replayed observations"):
        # view 0 says h0, view 1 says h1: impossible together
        ac.simulate(
            noiseless,
            "fixed",
            hypothesis=0,
            max_views=2,
            rng=np.random.default_rng(0),
            observations=[0, 1],
        )


def test_revisits_need_a_view_bound_and_take_repeated_looks():
    p = _problem(allow_revisit=True)
    with pytest.raises(ac.InvalidProblem, match="allow_revisit"):
        ac.simulate(
            p,
            "ig-adaptive",
            hypothesis=0,
            stop=ac.stopping.ExpectedLossBelow(0.1),
            rng=np.random.default_rng(0),
        )
    ep = ac.simulate(p, "ig-adaptive", hypothesis=0, max_views=20, rng=np.random.default_rng(0))
    assert ep.n_taken == 20
    assert len(set(ep.views.tolist())) < 20  # it looked again at some view
    # repeated looks at one view give independent outcomes
    one = ac.Problem([[[0.5, 0.5], [0.5, 0.5]]], allow_revisit=True)
    ep = ac.simulate(one, "fixed", hypothesis=0, max_views=40, rng=np.random.default_rng(0))
    assert 5 < int(ep.outcomes.sum()) < 35


def test_simulate_validates_arguments():
    p = _problem()
    with pytest.raises(ac.InvalidProblem, match="hypothesis"):
        ac.simulate(p, "random", hypothesis=9, max_views=1, rng=np.random.default_rng(0))
    with pytest.raises(ac.InvalidArgument, match="Generator or an integer seed"):
        ac.simulate(p, "random", hypothesis=0, max_views=1, rng=1.5)
    # a seed is a generator's seed: the same episode as default_rng(seed)
    a = ac.simulate(p, "random", hypothesis=0, max_views=3, rng=4)
    b = ac.simulate(p, "random", hypothesis=0, max_views=3, rng=np.random.default_rng(4))
    assert a.views.tolist() == b.views.tolist()


class _BadPolicy(ac.policies.Policy):
    name = "bad"

    def select_batch(self, problem, belief, ctx):
        return np.zeros(ctx.n_batch, dtype=np.intp)  # always view 0, even when taken


class _SelectOnly(ac.policies.Policy):
    """A user policy written with select() only: the highest-index view not yet taken."""

    name = "select-only"

    def select(self, problem, belief, history, *, available=None):
        return int(np.flatnonzero(available)[-1])


def test_policy_choosing_an_unavailable_view_is_an_error():
    with pytest.raises(
        ac.ConformanceError, match="returned view 0 for episode 0 at step 1: not available"
    ):
        ac.simulate(
            _problem(), _BadPolicy(), hypothesis=0, max_views=2, rng=np.random.default_rng(0)
        )


def test_a_select_only_policy_runs_in_the_batched_harness():
    df = ac.evaluate(_problem(), _SelectOnly(), max_views=3, n_episodes=4)
    assert df[df.step > 0].groupby("episode").view.apply(list).tolist() == [[5, 4, 3]] * 4


def test_simulate_takes_one_hypothesis():
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 3), prior=[1.0, 0.0])
    with pytest.raises(ac.InvalidProblem, match="one hypothesis"):
        ac.simulate(p, "random", hypothesis=[0, 1], max_views=1, rng=np.random.default_rng(0))
