"""Train a tabular Q-learning agent on a tiny problem and compare it with greedy IG.

The agent sees the environment's observation (belief, last view and outcome, views taken) and
learns when to look and when to decide; its Q-table is keyed by the rounded belief and the set
of views taken. Both policies are then run through ``ac.evaluate`` on the same episodes and
scored by the environment's return, ``-(travel cost + loss)``.

Run: ``python examples/train_tabular_agent.py [--episodes 20000] [--out DIR]``
(needs the ``gym`` and ``plot`` extras).
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import pandas as pd

import activeclass as ac
from activeclass.envs import ActiveClassificationEnv, GymPolicy


def tiny_problem() -> ac.Problem:
    """Three hypotheses, three views (one uninformative), each look costs 0.05."""
    likelihood = np.array(
        [
            [[0.9, 0.5, 0.5], [0.1, 0.5, 0.5]],
            [[0.9, 0.9, 0.1], [0.1, 0.1, 0.9]],
            [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]],
        ]
    )
    return ac.Problem(likelihood, costs=np.full(3, 0.05), hypotheses=["cube", "tetra", "sphere"])


def key(obs: dict) -> tuple:
    return (tuple(np.round(obs["belief"], 2)), tuple(obs["taken"]))


def train(problem: ac.Problem, episodes: int, seed: int) -> dict:
    env = ActiveClassificationEnv(problem, observe_taken=True)
    rng = np.random.default_rng(seed)
    q: dict = defaultdict(lambda: np.zeros(env.action_space.n))
    alpha, gamma = 0.2, 1.0
    for ep in range(episodes):
        eps = max(0.05, 1.0 - ep / (0.7 * episodes))
        obs, info = env.reset(seed=int(rng.integers(2**31)))
        done = False
        while not done:
            k = key(obs)
            mask = info["action_mask"].astype(bool)
            if rng.random() < eps:
                a = int(rng.choice(np.flatnonzero(mask)))
            else:
                a = int(np.argmax(np.where(mask, q[k], -np.inf)))
            obs, r, term, trunc, info = env.step(a)
            done = term or trunc
            nxt = (
                0.0
                if done
                else np.max(np.where(info["action_mask"].astype(bool), q[key(obs)], -np.inf))
            )
            q[k][a] += alpha * (r + gamma * nxt - q[k][a])
    return dict(q)


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=20000, help="training episodes")
    parser.add_argument("--eval-episodes", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="directory for the figure")
    args = parser.parse_args(argv)

    problem = tiny_problem()
    q = train(problem, args.episodes, args.seed)
    n_actions = problem.n_views + problem.n_decisions

    def agent(obs: dict) -> int:
        values = q.get(key(obs), np.zeros(n_actions)).copy()
        values[: problem.n_views][obs["taken"].astype(bool)] = -np.inf  # the env's action mask
        return int(np.argmax(values))

    learned = GymPolicy(agent, name="q-learning", observe_taken=True)
    kw = dict(max_views=3, n_episodes=args.eval_episodes, rng=args.seed + 1)
    frames = [ac.evaluate(problem, [learned, "random"], random_orderings=args.eval_episodes, **kw)]
    # greedy IG that decides once the Bayes risk is at most tau, for a few thresholds
    for tau in (0.2, 0.3, 0.4):
        ig = ac.policies.GreedyInformationGain(name=f"ig-adaptive tau={tau}")
        frames.append(ac.evaluate(problem, ig, stop=ac.stopping.ExpectedLossBelow(tau), **kw))
    df = pd.concat(frames, ignore_index=True)
    last = df.groupby(["policy", "episode"]).tail(1)
    ret = -(last.cost + last.loss)
    summary = ret.groupby(last.policy).mean().to_dict()
    for name, value in summary.items():
        print(f"{name:>20}: mean return {value:+.4f}")
    if args.out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        args.out.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(figsize=(5, 3.5))
        names = list(summary)
        means = [summary[n] for n in names]
        sds = [ret[last.policy == n].std() / np.sqrt((last.policy == n).sum()) for n in names]
        ax.bar(names, means, yerr=sds)
        ax.tick_params(axis="x", labelrotation=30)
        ax.set_ylabel("mean return  -(cost + loss)")
        ax.set_title("Learned tabular agent vs greedy IG")
        fig.tight_layout()
        fig.savefig(args.out / "rl_vs_ig.png", dpi=120)
        plt.close(fig)
    return summary


if __name__ == "__main__":
    main()
