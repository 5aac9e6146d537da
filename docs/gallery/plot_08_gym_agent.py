"""
A Gymnasium agent
=================

``activeclass/ActiveClassification-v0`` is a Gymnasium environment over any problem: actions
are the views, then one "decide d" action per decision; the reward is minus the travel cost
of each view and minus the loss of the decision. ``GymPolicy`` runs any agent (a callable from
observation to action) inside ``evaluate``, beside the built-in policies, on the same worlds.
"""

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import activeclass as ac
from activeclass.envs import (
    GymPolicy,
)  # importing activeclass.envs registers the id

problem = ac.load_problem("example:mine-or-rock")
env = gym.make(
    "activeclass/ActiveClassification-v0", problem=problem, max_views=3
)
obs, info = env.reset(seed=0)
print("observation:", obs)
print("action mask:", info["action_mask"])

# %%
# A scripted agent that sees the belief and which views it took (``observe_taken=True``):
# look from the two most telling aspects (az060, az240), then take the Bayes decision.
env = gym.make(
    "activeclass/ActiveClassification-v0",
    problem=problem,
    max_views=3,
    observe_taken=True,
)
m = problem.n_views


def agent(obs):
    for view in (1, 4):
        if not obs["taken"][view]:
            return view
    return m + ac.decide(
        problem, obs["belief"]
    )  # the "decide d" actions follow the views


returns = []
for seed in range(200):
    obs, info = env.reset(seed=seed)
    done, total = False, 0.0
    while not done:
        obs, reward, terminated, truncated, info = env.step(agent(obs))
        total += reward
        done = terminated or truncated
    returns.append(total)
print(f"mean return over 200 episodes: {np.mean(returns):.3f}")

# %%
# The same agent inside ``evaluate``, against greedy information gain.
scripted = GymPolicy(agent, name="scripted", observe_taken=True)
df = ac.evaluate(
    problem, [scripted, "ig-adaptive"], max_views=3, n_episodes=300, rng=0
)
last = df.sort_values("step").groupby(["policy", "episode"]).tail(1)
print(last.groupby("policy")[["step", "correct", "loss"]].mean())
fig, ax = plt.subplots(figsize=(5, 3))
ax.hist(returns, bins=20)
ax.set(xlabel="episode return", ylabel="episodes")
