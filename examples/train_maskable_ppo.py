"""Train sb3-contrib's MaskablePPO on a problem where looking pays, and compare it with greedy IG.

The agent sees the belief and the views taken (``observe_taken``), gets the action mask from
the environment's ``action_masks()`` (so it never picks a view twice), and learns when to
look and when to decide. The default problem, ``example:polyhedra-toy-rl``, charges 0.02 a
look: deciding at once loses 0.8 on average, a few good looks far less.

The trained model then runs through ``ac.evaluate`` beside ``random`` and ``ig-adaptive``
stopping at a few risk thresholds, on the same episodes; :meth:`GymPolicy.score_own_decisions`
charges the agent's own decision, not the Bayes decision, so the return printed for it is what
the environment pays. The same model is also run in the environment itself as a check.

Run: ``python examples/train_maskable_ppo.py [--timesteps 100000] [--problem PROBLEM]``
(needs ``pip install -e '.[rl]'``: gymnasium, stable-baselines3, sb3-contrib and torch).
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

import activeclass as ac
from activeclass.envs import ENV_ID, ActiveClassificationEnv, GymPolicy


def mean_return(df: pd.DataFrame) -> pd.Series:
    """Mean of ``-(travel cost + loss)`` of each policy's episodes."""
    last = df.groupby(["policy", "episode"]).tail(1)
    return (-(last.cost + last.loss)).groupby(last.policy).mean()


def env_return(model, problem: ac.Problem, episodes: int, seed: int) -> float:
    """Mean return of the model acting in the environment itself (masked, deterministic)."""
    env = ActiveClassificationEnv(problem, observe_taken=True)
    total = 0.0
    for e in range(episodes):
        obs, _ = env.reset(seed=seed + e)
        done = False
        while not done:
            action, _ = model.predict(obs, action_masks=env.action_masks(), deterministic=True)
            obs, r, term, trunc, _ = env.step(int(action))
            total += r
            done = term or trunc
    return total / episodes


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="example:polyhedra-toy-rl")
    parser.add_argument("--timesteps", type=int, default=100_000, help="training env steps")
    parser.add_argument("--eval-episodes", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.env_util import make_vec_env

    problem = ac.load_problem(args.problem)
    kwargs = {"problem": problem, "observe_taken": True}
    # SB3 passes render_mode="rgb_array" and finds action_masks() through gym.make's wrappers
    venv = make_vec_env(ENV_ID, n_envs=4, seed=args.seed, env_kwargs=kwargs)
    model = MaskablePPO("MultiInputPolicy", venv, n_steps=256, seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.timesteps)

    agent = GymPolicy.from_model(model, name="maskable-ppo", observe_taken=True)
    kw = {"n_views": problem.n_views, "n_episodes": args.eval_episodes, "seed": args.seed + 1}
    frames = [ac.evaluate(problem, [agent, "random"], random_orderings=args.eval_episodes, **kw)]
    frames[0] = agent.score_own_decisions(problem, frames[0])
    decide_now = ac.evaluate(problem, "random", stop=ac.stopping.MaxViews(0), **kw)
    frames.append(decide_now.assign(policy="decide at once"))
    for tau in (0.05, 0.1, 0.2):
        ig = ac.policies.GreedyInformationGain(name=f"ig-adaptive tau={tau}")
        frames.append(ac.evaluate(problem, ig, stop=ac.stopping.ExpectedLossBelow(tau), **kw))
    summary = mean_return(pd.concat(frames, ignore_index=True)).to_dict()
    for name, value in sorted(summary.items(), key=lambda kv: -kv[1]):
        print(f"{name:>22}: mean return {value:+.4f}")
    in_env = env_return(model, problem, args.eval_episodes, seed=10**6 + args.seed)
    print(f"{'maskable-ppo in env':>22}: mean return {in_env:+.4f} (other episodes, same model)")
    summary["maskable-ppo in env"] = in_env
    views = frames[0][frames[0].policy == "maskable-ppo"].groupby("episode").step.max()
    print(f"maskable-ppo takes {views.mean():.2f} views on average (of {problem.n_views})")
    return summary


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
