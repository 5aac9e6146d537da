"""
Writing your own policy
=======================

A policy chooses the next view for a *batch* of episodes at once: subclass
:class:`~activeclass.policies.Policy` and override ``select_batch(problem, belief, ctx)``,
returning one view per episode (``-1`` to stop). ``ctx`` is a
:class:`~activeclass.policies.StepContext`: which views are available, the view each episode
is at, what was seen so far, and one uniform number per episode (the only randomness a policy
may use, so batched and one-at-a-time runs choose identically).

This one takes the most informative view per unit of travel from where the vehicle is, a
hand-rolled cousin of the built-in ``cost-aware``. Registering it gives it a name usable
everywhere a policy name is (``evaluate``, sweep files, the command line in this process).
"""

import matplotlib.pyplot as plt
import numpy as np

import activeclass as ac
from activeclass.plot import performance
from activeclass.policies import Policy, argmax_available, register


class GainPerMetre(Policy):
    """Information gain divided by (travel from the current view + 0.1)."""

    name = "gain-per-metre"

    def select_batch(self, problem, belief, ctx):
        gain = ac.information_gain(
            problem, belief
        )  # (B, M): vectorized over the batch
        here = np.maximum(ctx.current, 0)
        travel = problem.travel_costs[here]  # (B, M)
        travel[ctx.current < 0] = problem.start_costs
        return argmax_available(gain / (travel + 0.1), ctx.available)


register("gain-per-metre", GainPerMetre, overwrite=True)

# A strip of 10 views along a hull; the informative ones are far from the start.
rng = np.random.default_rng(3)
m = 10
likelihood = rng.dirichlet([0.5, 0.5], size=(m, 3)).transpose(0, 2, 1)
pos = np.arange(m, dtype=float)
problem = ac.Problem(
    likelihood, costs=np.abs(pos[:, None] - pos[None]), start_costs=pos
)

policies = ["random", "ig-adaptive", "gain-per-metre"]
df = ac.evaluate(problem, policies, max_views=5, n_episodes=300, rng=0)
last = df[df.step == 5].groupby("policy")[["correct", "cost"]].mean()
print(last)

# %%
fig, ax = plt.subplots(figsize=(5, 3.2))
performance(df, "cost", ax=ax, error="sem", ylabel="travel so far")
