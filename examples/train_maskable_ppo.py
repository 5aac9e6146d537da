"""Train sb3-contrib's MaskablePPO on a problem where looking pays, and compare it with greedy IG.

The agent sees the belief and the views taken (``observe_taken``), gets the action mask from
the environment's ``action_masks()`` (so it never picks a view twice), and learns when to
look and when to decide. The default problem, ``example:polyhedra-toy-rl``, charges 0.02 a
look: deciding at once loses 0.8 on average, a few good looks far less.

The trained model then runs through ``ac.evaluate`` beside ``random`` and ``ig-adaptive``
stopping at a few risk thresholds, on the same episodes; :meth:`GymPolicy.score_own_decisions`
charges the agent's own decision, not the Bayes decision, so the return printed for it is what
the environment pays. The same model is also run in the environment itself as a check.

One training run says little (one seed gave -0.155, a rerun -0.180): the agent is trained once
per seed of ``--seeds`` (default three) and evaluated on the same episodes each time, and the
mean return is printed as mean ± s.d. over the seeds, with each seed's value; the baselines do
not depend on the training seed.

Run: ``python examples/train_maskable_ppo.py [--timesteps 100000] [--seeds 0,1,2]
[--problem PROBLEM]`` (needs ``pip install -e '.[rl]'``: gymnasium, stable-baselines3,
sb3-contrib and torch; see the guide's reinforcement-learning page for a CPU-only torch).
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


def train(problem: ac.Problem, timesteps: int, seed: int):
    """MaskablePPO trained on ``problem`` for ``timesteps`` environment steps."""
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.env_util import make_vec_env

    kwargs = {"problem": problem, "observe_taken": True}
    # SB3 passes render_mode="rgb_array" and finds action_masks() through gym.make's wrappers
    venv = make_vec_env(ENV_ID, n_envs=4, seed=seed, env_kwargs=kwargs)
    model = MaskablePPO("MultiInputPolicy", venv, n_steps=256, seed=seed, verbose=0)
    model.learn(total_timesteps=timesteps)
    return model


def baselines(problem: ac.Problem, kw: dict) -> dict[str, float]:
    """Mean returns of random views, deciding at once and ig-adaptive at three thresholds."""
    frames = [ac.evaluate(problem, "random", random_orderings=kw["n_episodes"], **kw)]
    decide_now = ac.evaluate(problem, "random", stop=ac.stopping.MaxViews(0), **kw)
    frames.append(decide_now.assign(policy="decide at once"))
    for tau in (0.05, 0.1, 0.2):
        ig = ac.policies.GreedyInformationGain(name=f"ig-adaptive tau={tau}")
        frames.append(ac.evaluate(problem, ig, stop=ac.stopping.ExpectedLossBelow(tau), **kw))
    return mean_return(pd.concat(frames, ignore_index=True)).to_dict()


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="example:polyhedra-toy-rl")
    parser.add_argument("--timesteps", type=int, default=100_000, help="training env steps")
    parser.add_argument("--eval-episodes", type=int, default=2000)
    parser.add_argument("--seeds", default="0,1,2", help="training seeds (default 0,1,2)")
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]

    problem = ac.load_problem(args.problem)
    # the same evaluation episodes for every training seed and every baseline
    kw = {"max_views": problem.n_views, "n_episodes": args.eval_episodes, "rng": 10**6}
    per_seed: dict[str, list[float]] = {"maskable-ppo": [], "maskable-ppo in env": []}
    views = []
    for seed in seeds:
        model = train(problem, args.timesteps, seed)
        agent = GymPolicy.from_model(model, name="maskable-ppo", observe_taken=True)
        df = agent.score_own_decisions(problem, ac.evaluate(problem, agent, **kw))
        per_seed["maskable-ppo"].append(float(mean_return(df)["maskable-ppo"]))
        per_seed["maskable-ppo in env"].append(
            env_return(model, problem, args.eval_episodes, seed=2 * 10**6)
        )
        views.append(float(df.groupby("episode").step.max().mean()))
        print(f"seed {seed}: maskable-ppo mean return {per_seed['maskable-ppo'][-1]:+.4f}")

    summary: dict[str, float] = {}
    for name, values in per_seed.items():
        v = np.asarray(values)
        sd = float(v.std(ddof=1)) if len(v) > 1 else float("nan")
        summary[name], summary[f"{name} sd"] = float(v.mean()), sd
        each = ", ".join(f"{x:+.3f}" for x in v)
        where = " (other episodes, same models)" if name.endswith("in env") else ""
        print(
            f"{name:>22}: mean return {v.mean():+.4f} ± {sd:.4f} (s.d. over {len(v)} training "
            f"seeds: {each}){where}"
        )
    for name, value in sorted(baselines(problem, kw).items(), key=lambda kv: -kv[1]):
        summary[name] = value
        print(f"{name:>22}: mean return {value:+.4f}")
    print(f"maskable-ppo takes {np.mean(views):.2f} views on average (of {problem.n_views})")
    return summary


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
