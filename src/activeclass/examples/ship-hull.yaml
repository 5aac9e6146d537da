# activeclass problem file: an object found on a ship hull, seen by an imaging sonar.
#
# Twelve views on a 1.5 m ring around the object (every 30 degrees). Each look is summarized as
# one of four outcomes. A hull fitting (e.g. an anode) looks elongated broadside but compact,
# like a mine, end-on; the mine is clearest from around 30 degrees; marine growth returns
# diffusely. Moving between views costs the arc length in metres plus 0.1 per look, so the
# views are not free: compare ig-adaptive with cost-aware and path-rh.
# The likelihood, travel-cost matrix and start costs live in ship-hull.npz beside this file.
# The numbers are made up for illustration (not measured).
#
#   activeclass evaluate example:ship-hull --policies random,ig-adaptive,cost-aware \
#       --max-views 6 --episodes 200 --seed 0 --out results/ship-hull
version: 1
description: >-
  Ship-hull inspection: mine, hull fitting or marine growth; twelve sonar views on a ring,
  with a travel-cost matrix (arrays in ship-hull.npz).
hypotheses: [mine, hull-fitting, marine-growth]
views: [az000, az030, az060, az090, az120, az150, az180, az210, az240, az270, az300, az330]
outcomes: [bright-compact, bright-elongated, diffuse, weak]
prior: [0.2, 0.4, 0.4]
arrays: ship-hull.npz
likelihood: {npz: likelihood}    # (12 views, 4 outcomes, 3 hypotheses)
costs: {npz: costs}              # (12, 12): costs[i][j] = metres from view i to view j, + 0.1
start_costs: {npz: start_costs}  # (12,): the vehicle arrives near az000
allow_revisit: false
