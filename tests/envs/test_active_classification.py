"""The Gymnasium environment and the agent wrapper."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import activeclass as ac

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from activeclass.envs import ENV_ID, ActiveClassificationEnv, GymPolicy  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _problem(**kw) -> ac.Problem:
    lik = np.array(
        [
            [[1.0, 0.0, 0.5], [0.0, 1.0, 0.5]],
            [[0.9, 0.9, 0.1], [0.1, 0.1, 0.9]],
        ]
    )
    return ac.Problem(lik, costs=[0.5, 2.0], **kw)


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"observe_last": True},
        {"observe_taken": True, "decide": "auto"},
        {"observe_last": True, "observe_taken": True},
    ],
)
def test_passes_gymnasium_env_checker(kwargs):
    check_env(ActiveClassificationEnv(_problem(), **kwargs), skip_render_check=True)
    check_env(ActiveClassificationEnv(**kwargs), skip_render_check=True)  # default problem


def test_registered_id_makes_the_env():
    env = gym.make(ENV_ID, problem=_problem(), max_views=2)
    obs, _info = env.reset(seed=3)
    assert obs.shape == (3,)
    np.testing.assert_allclose(obs, 1 / 3)
    env.close()


def test_rewards_are_minus_travel_cost_then_minus_loss():
    env = ActiveClassificationEnv(_problem())
    _, info = env.reset(seed=0)
    assert info["action_mask"].tolist() == [1, 1, 1, 1, 1]
    _, r, term, trunc, info = env.step(0)
    assert r == -0.5 and not term and not trunc
    assert info["action_mask"].tolist() == [0, 1, 1, 1, 1]
    h = env._hypothesis
    decision = 2 + 0  # decide hypothesis 0
    _obs, r, term, trunc, info = env.step(decision)
    assert term and not trunc
    assert r == -float(h != 0)
    assert info["hypothesis"] == h and info["forced_decision"] is False
    with pytest.raises(ac.InvalidProblem, match="reset"):
        env.step(0)


def test_masked_view_costs_a_penalty_without_observation_and_budget_truncates():
    env = ActiveClassificationEnv(_problem(), max_views=2, invalid_penalty=3.0)
    env.reset(seed=1)
    b1, *_ = env.step(1)
    b2, r, term, trunc, info = env.step(1)  # already taken
    np.testing.assert_array_equal(b1, b2)
    assert info["invalid_action"] is True
    # the budget (2 steps) is used up: truncated, the Bayes decision is charged
    assert trunc and not term and info["forced_decision"] is True
    assert r == pytest.approx(-3.0 - info["loss"])


def test_auto_decide_with_a_stop_rule_terminates():
    env = ActiveClassificationEnv(
        _problem(), decide="auto", stop=ac.stopping.ExpectedLossBelow(0.6)
    )
    assert env.action_space.n == 2
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(0)
    # view 0 tells h0 from h1 with certainty, so the risk drops to at most 0.5
    assert term and not trunc and info["forced_decision"]
    assert r == pytest.approx(-0.5 - info["loss"])


def test_reset_draws_the_truth_from_the_prior():
    env = ActiveClassificationEnv(_problem(prior=[0.8, 0.1, 0.1]))
    hs = []
    for s in range(400):
        env.reset(seed=s)
        hs.append(env._hypothesis)
    assert np.mean(np.array(hs) == 0) == pytest.approx(0.8, abs=0.06)


def test_bad_arguments():
    with pytest.raises(ac.InvalidProblem, match="decide"):
        ActiveClassificationEnv(_problem(), decide="never")
    with pytest.raises(ac.InvalidProblem, match="max_views"):
        ActiveClassificationEnv(_problem(), max_views=0)
    with pytest.raises(ac.InvalidProblem, match="Problem"):
        ActiveClassificationEnv(problem="nope")
    env = ActiveClassificationEnv(_problem())
    env.reset(seed=0)
    with pytest.raises(ac.InvalidProblem, match="action"):
        env.step(9)


def test_gym_policy_runs_in_evaluate_beside_builtin_policies():
    p = _problem()

    def ig_agent(obs):
        return int(np.argmax(ac.information_gain(p, obs)))

    df = ac.evaluate(
        p, [GymPolicy(ig_agent, name="agent"), "ig-adaptive"], n_views=1, n_episodes=20
    )
    a = df[df.policy == "agent"].view.to_numpy()
    b = df[df.policy == "ig-adaptive"].view.to_numpy()
    np.testing.assert_array_equal(a, b)
    # a decide action stops the episode at once
    df = ac.evaluate(p, GymPolicy(lambda obs: 2, name="decider"), n_views=2, n_episodes=3)
    assert df.step.max() == 0


def test_example_trains_and_compares(tmp_path):
    pytest.importorskip("matplotlib")
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "train_tabular_agent.py"),
            "--episodes",
            "300",
            "--eval-episodes",
            "50",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    assert "q-learning: mean return" in out.stdout
    assert "ig-adaptive tau=0.4: mean return" in out.stdout
    assert (tmp_path / "rl_vs_ig.png").stat().st_size > 1000
