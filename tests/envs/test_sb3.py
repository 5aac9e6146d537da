"""Stable-Baselines3 and sb3-contrib against the environment (run when they are installed).

The semantics these libraries rely on (``render_mode="rgb_array"``, ``action_masks()`` through
wrappers, terminal budget steps) are tested without them in ``test_active_classification.py``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")
sb3 = pytest.importorskip("stable_baselines3", reason="the 'rl' extra is not installed")
sb3_contrib = pytest.importorskip("sb3_contrib", reason="the 'rl' extra is not installed")

from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402

import activeclass as ac  # noqa: E402
from activeclass.envs import ENV_ID, ActiveClassificationEnv, GymPolicy  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("kwargs", [{}, {"observe_last": True, "observe_taken": True}])
def test_sb3_check_env(kwargs):
    check_env(ActiveClassificationEnv(**kwargs), warn=True)


def test_make_vec_env_masks_and_a_short_maskable_ppo_run():
    venv = make_vec_env(ENV_ID, n_envs=2, seed=0, env_kwargs={"observe_taken": True})
    assert is_masking_supported(venv)
    masks = get_action_masks(venv)
    assert masks.shape == (2, 6) and masks.all()
    model = sb3_contrib.MaskablePPO(
        "MultiInputPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0
    )
    model.learn(total_timesteps=64)
    pol = GymPolicy.from_model(model, observe_taken=True)
    assert pol.masked
    p = ac.envs.demo_problem()
    df = pol.score_own_decisions(p, ac.evaluate(p, pol, max_views=3, n_episodes=10, rng=0))
    for _, ep in df.groupby("episode"):
        views = ep.view.to_numpy()[1:]
        assert len(set(views.tolist())) == len(views)  # the mask: never a view twice
    venv.close()


def test_budget_step_is_terminal_in_a_vec_env():
    # DummyVecEnv resets on done and keeps the last observation only when truncated
    venv = make_vec_env(ENV_ID, n_envs=1, seed=0, env_kwargs={"max_views": 1})
    venv.reset()
    _, _, dones, infos = venv.step(np.array([0]))
    assert dones[0] and infos[0]["TimeLimit.truncated"] is False
    venv.close()


def test_maskable_ppo_example_runs(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "train_maskable_ppo.py"),
            "--timesteps",
            "512",
            "--eval-episodes",
            "40",
            "--seeds",
            "0,1,2",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    for name in ("maskable-ppo", "decide at once", "ig-adaptive tau=0.1", "maskable-ppo in env"):
        assert f"{name}: mean return" in out.stdout
    # the agent's return is a spread over training seeds, not one run
    assert "s.d. over 3 training seeds" in out.stdout
