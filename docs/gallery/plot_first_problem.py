"""
Your first problem and a belief update
======================================

Two hypotheses (mine, rock) and two views: view 0 reports the truth with probability 0.9,
view 1 is uninformative.
"""

import numpy as np

import activeclass as ac

likelihood = np.array([[[0.9, 0.1], [0.1, 0.9]], [[0.5, 0.5], [0.5, 0.5]]])
problem = ac.Problem(likelihood, hypotheses=["mine", "rock"])
b = problem.initial_belief()
print(ac.information_gain(problem, b))
