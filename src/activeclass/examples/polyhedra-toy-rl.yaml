# activeclass problem file: which platonic solid is it, when every look costs something?
#
# The polyhedra-toy problem (five solids, eight views, a noisy single-view classifier per view)
# with a cost of 0.02 per look. With the unit costs of the other examples a look costs more
# than any decision can save (at most 0.8 here), so "decide at once" is optimal and a
# reinforcement-learning agent has nothing to learn; at 0.02 a look, a few well-chosen looks
# pay. The numbers are made up for illustration (not measured).
#
#   python examples/train_maskable_ppo.py          # sb3-contrib's MaskablePPO on this problem
#   activeclass evaluate example:polyhedra-toy-rl --policies random,ig-adaptive --tau 0.1 \
#       --max-views 8 --episodes 500 --seed 0 --out results/polyhedra-toy-rl
version: 1
description: >-
  Platonic solids, toy, 0.02 per look: looking pays, so an RL agent has something to learn.
hypotheses: [tetrahedron, cube, octahedron, dodecahedron, icosahedron]
views: [v0, v1, v2, v3, v4, v5, v6, v7]
outcomes: [reports-tetrahedron, reports-cube, reports-octahedron, reports-dodecahedron,
  reports-icosahedron]
# layout view-outcome-hypothesis (the default, as in ac.Problem): likelihood[view][outcome][h];
# each column (fixed view and hypothesis) sums to 1 over the outcomes.
layout: view-outcome-hypothesis
likelihood:
  - # view 0: rows are outcomes (reported class), columns hypotheses
    - [0.65, 0.03, 0.08, 0.03, 0.06]  # reports tetrahedron
    - [0.07, 0.80, 0.10, 0.13, 0.07]  # reports cube
    - [0.15, 0.08, 0.74, 0.04, 0.14]  # reports octahedron
    - [0.07, 0.05, 0.03, 0.47, 0.23]  # reports dodecahedron
    - [0.06, 0.04, 0.05, 0.33, 0.50]  # reports icosahedron
  - # view 1: rows are outcomes (reported class), columns hypotheses
    - [0.79, 0.09, 0.09, 0.01, 0.05]  # reports tetrahedron
    - [0.04, 0.36, 0.10, 0.06, 0.05]  # reports cube
    - [0.08, 0.32, 0.76, 0.02, 0.08]  # reports octahedron
    - [0.06, 0.18, 0.02, 0.75, 0.24]  # reports dodecahedron
    - [0.03, 0.05, 0.03, 0.16, 0.58]  # reports icosahedron
  - # view 2: rows are outcomes (reported class), columns hypotheses
    - [0.50, 0.12, 0.20, 0.03, 0.04]  # reports tetrahedron
    - [0.11, 0.48, 0.16, 0.09, 0.04]  # reports cube
    - [0.24, 0.24, 0.47, 0.05, 0.04]  # reports octahedron
    - [0.08, 0.10, 0.05, 0.58, 0.27]  # reports dodecahedron
    - [0.07, 0.06, 0.12, 0.25, 0.61]  # reports icosahedron
  - # view 3: rows are outcomes (reported class), columns hypotheses
    - [0.63, 0.01, 0.08, 0.04, 0.01]  # reports tetrahedron
    - [0.09, 0.85, 0.08, 0.06, 0.02]  # reports cube
    - [0.13, 0.08, 0.75, 0.02, 0.03]  # reports octahedron
    - [0.06, 0.04, 0.03, 0.66, 0.09]  # reports dodecahedron
    - [0.09, 0.02, 0.06, 0.22, 0.85]  # reports icosahedron
  - # view 4: rows are outcomes (reported class), columns hypotheses
    - [0.45, 0.11, 0.08, 0.13, 0.05]  # reports tetrahedron
    - [0.10, 0.42, 0.14, 0.14, 0.11]  # reports cube
    - [0.25, 0.21, 0.66, 0.08, 0.20]  # reports octahedron
    - [0.12, 0.15, 0.04, 0.37, 0.27]  # reports dodecahedron
    - [0.08, 0.11, 0.08, 0.28, 0.37]  # reports icosahedron
  - # view 5: rows are outcomes (reported class), columns hypotheses
    - [0.61, 0.06, 0.06, 0.03, 0.03]  # reports tetrahedron
    - [0.06, 0.58, 0.08, 0.06, 0.03]  # reports cube
    - [0.20, 0.23, 0.80, 0.03, 0.06]  # reports octahedron
    - [0.05, 0.09, 0.03, 0.67, 0.27]  # reports dodecahedron
    - [0.08, 0.04, 0.03, 0.21, 0.61]  # reports icosahedron
  - # view 6: rows are outcomes (reported class), columns hypotheses
    - [0.59, 0.08, 0.25, 0.04, 0.03]  # reports tetrahedron
    - [0.10, 0.48, 0.22, 0.18, 0.03]  # reports cube
    - [0.15, 0.17, 0.35, 0.10, 0.04]  # reports octahedron
    - [0.10, 0.20, 0.04, 0.45, 0.21]  # reports dodecahedron
    - [0.06, 0.07, 0.14, 0.23, 0.69]  # reports icosahedron
  - # view 7: rows are outcomes (reported class), columns hypotheses
    - [0.45, 0.08, 0.13, 0.02, 0.03]  # reports tetrahedron
    - [0.10, 0.54, 0.25, 0.07, 0.07]  # reports cube
    - [0.30, 0.19, 0.35, 0.04, 0.09]  # reports octahedron
    - [0.05, 0.13, 0.09, 0.76, 0.39]  # reports dodecahedron
    - [0.10, 0.06, 0.18, 0.11, 0.42]  # reports icosahedron
# each look costs 0.02 (per-view costs: the same from any view)
costs: [0.02, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02]
allow_revisit: false
