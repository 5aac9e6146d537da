"""
Comparing policies with ``evaluate``
====================================

``evaluate`` runs every policy on the same worlds (episode ``e`` of every policy sees the same
true hypothesis and the same outcome at every view), so differences between policies are not
sampling noise between them. The table has one row per policy x episode x step.
"""

import matplotlib.pyplot as plt

import activeclass as ac
from activeclass.plot import performance

problem = ac.load_problem("example:polyhedra-toy")
print(problem.n_hypotheses, "hypotheses,", problem.n_views, "views")

df = ac.evaluate(
    problem,
    ["random", "ig-nonadaptive", "ig-adaptive", "expected-loss"],
    max_views=6,
    n_episodes=300,
    rng=0,
)
print(df.head())
print(df[df.step == 1].groupby("policy").correct.mean())

# %%
# The paper's figure type: accuracy against the number of views, mean and one standard error.
fig, ax = plt.subplots()
performance(df, "correct", ax=ax, error="sem", title="polyhedra-toy")
