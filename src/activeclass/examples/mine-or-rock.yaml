# activeclass problem file: is the object on the seabed a mine or a rock?
#
# Six sonar aspects around the object. Each look is summarized as one of three outcomes.
# Missing a mine (declaring "rock" when it is a mine) costs 20 times a false alarm, so the
# Bayes decision declares "mine" well before the belief in "mine" passes 50%.
#
#   activeclass validate example:mine-or-rock
#   activeclass plan example:mine-or-rock --observed az060=mine-like
version: 1
description: >-
  Mine or rock: six sonar aspects, three outcomes per look, and an asymmetric loss
  (a missed mine costs 20 false alarms).
hypotheses: [mine, rock]
views: [az000, az060, az120, az180, az240, az300]
outcomes: [mine-like, rock-like, unclear]
decisions: [declare-mine, declare-rock]
prior: [0.2, 0.8]
# layout view-hypothesis-outcome: likelihood[view][hypothesis] is the distribution of the
# outcome (mine-like, rock-like, unclear) for that hypothesis at that view; each row sums to 1.
layout: view-hypothesis-outcome
likelihood:
  - [[0.60, 0.15, 0.25], [0.20, 0.55, 0.25]]  # az000: mine, rock
  - [[0.80, 0.05, 0.15], [0.10, 0.75, 0.15]]  # az060: the most telling aspect
  - [[0.45, 0.25, 0.30], [0.30, 0.40, 0.30]]  # az120
  - [[0.55, 0.20, 0.25], [0.25, 0.50, 0.25]]  # az180
  - [[0.75, 0.10, 0.15], [0.15, 0.70, 0.15]]  # az240
  - [[0.40, 0.30, 0.30], [0.35, 0.35, 0.30]]  # az300: nearly uninformative
# loss[decision][hypothesis]: rows declare-mine, declare-rock; columns mine, rock
loss:
  - [0, 1]
  - [20, 0]
allow_revisit: false
