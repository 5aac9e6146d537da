"""
An asymmetric loss, and stopping at an expected loss
====================================================

If a missed mine costs 100 times a false alarm, a small belief in "mine" is already enough
to decide "mine". Stopping when the expected loss of the Bayes decision falls below ``tau``
turns that loss into a number of looks.
"""

import matplotlib.pyplot as plt
import numpy as np

import activeclass as ac
from activeclass.stopping import ExpectedLossBelow, MaxViews

likelihood = np.array([[[0.9, 0.1], [0.1, 0.9]]] * 6)  # six similar side views
loss = [[0, 1], [100, 0]]  # rows: decision "mine", "rock"; columns: truth
problem = ac.Problem(
    likelihood, prior=[0.1, 0.9], loss=loss, hypotheses=["mine", "rock"]
)
b = problem.initial_belief()
print(
    "decision with a 10% belief in mine:",
    problem.hypotheses[ac.decide(problem, b)],
)
print("expected loss of that decision:    ", ac.expected_loss(problem, b))

# %%
# Stop when the expected loss is at most ``tau``, or after six views.
rows = []
for tau in [0.5, 0.1, 0.02]:
    stop = ExpectedLossBelow(tau) | MaxViews(6)
    df = ac.evaluate(problem, "ig-adaptive", stop=stop, n_episodes=500, rng=0)
    last = df.sort_values("step").groupby("episode").tail(1)
    rows.append((tau, last.step.mean(), last.loss.mean()))
    print(
        f"tau={tau:<5} views used {last.step.mean():.2f}, "
        f"realized loss {last.loss.mean():.3f}"
    )

fig, ax = plt.subplots(figsize=(5, 3))
taus, views, losses = zip(*rows, strict=True)
ax.plot(views, losses, marker="o")
for t, v, lo in rows:
    ax.annotate(f"tau={t}", (v, lo), textcoords="offset points", xytext=(4, 4))
ax.set(xlabel="mean views used", ylabel="mean realized loss")
