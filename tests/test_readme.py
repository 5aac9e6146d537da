"""The numbers in the README's API tour, recomputed (the README quotes them for hand checks)."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac


def _problem(**kw) -> ac.Problem:
    likelihood = np.array([[[0.9, 0.1], [0.1, 0.9]], [[0.5, 0.5], [0.5, 0.5]]])
    return ac.Problem(likelihood, **kw)


def test_api_tour_values():
    problem = _problem(hypotheses=["mine", "rock"])
    b = problem.initial_belief()
    assert ac.entropy(b) == pytest.approx(np.log(2))
    np.testing.assert_allclose(ac.information_gain(problem, b), [0.368064, 0.0], atol=5e-7)
    assert ac.expected_loss(problem, b) == pytest.approx(0.5)
    np.testing.assert_allclose(ac.expected_loss_after(problem, b), [0.1, 0.5])
    b = ac.update(problem, b, view=0, outcome=0)
    np.testing.assert_allclose(b.probs, [0.9, 0.1])
    assert ac.decide(problem, b) == 0
    p = _problem(prior=[0.1, 0.9], loss=[[0, 1], [100, 0]])
    assert ac.decide(p, p.initial_belief()) == 0


def test_api_tour_harness_values():
    problem = _problem(hypotheses=["mine", "rock"])
    df = ac.evaluate(
        problem, ["random", "ig-adaptive", "lookahead-2"], max_views=2, n_episodes=1000, rng=0
    )
    acc = df[df.step == 1].groupby("policy").correct.mean()
    assert acc.to_dict() == pytest.approx(
        {"ig-adaptive": 0.908, "lookahead-2": 0.908, "random": 0.728}
    )
    ep = ac.simulate(
        problem, "ig-adaptive", hypothesis=0, max_views=1, rng=np.random.default_rng(0)
    )
    assert ep.views.tolist() == [0] and ep.decision == 0


def test_conformance_checker_example():
    from activeclass.utils import check_observation_model, check_policy

    problem = _problem(hypotheses=["mine", "rock"])

    class GainPerView(ac.policies.Policy):
        name = "my-gain"

        def select_batch(self, problem, belief, ctx):
            ig = ac.information_gain(problem, belief)
            return ac.policies.argmax_available(ig, ctx.available)

    class AlwaysFirst(ac.policies.Policy):
        name = "always-first"

        def select_batch(self, problem, belief, ctx):
            return np.zeros(ctx.n_batch, dtype=np.intp)

    assert str(check_policy(GainPerView(), problem)).startswith("my-gain: 6 checks passed")
    assert str(check_observation_model(problem.model)).startswith("TabularModel: 7 checks passed")
    with pytest.raises(ac.ConformanceError) as err:
        check_policy(AlwaysFirst(), problem)
    # the counterexample is a real repeat, not the masked edge case of no view available
    assert str(err.value) == (
        "check_policy_returns_available: policy 'always-first' chose view 0, which it took "
        "already, for episode 0 at step 1 (views taken [0], belief [0.9, 0.1], available [1])"
    )
