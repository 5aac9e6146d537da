# An example sweep: greedy information gain vs. random orderings on random problems,
# over the number of classes and the view noise, 5 seeds, 50 episodes per trial.
#
#   activeclass sweep sweep-example.yaml --store results.sqlite --workers 2
#   activeclass sweep status --store results.sqlite
#   activeclass sweep export --store results.sqlite --out results.csv
#   activeclass sweep plot   --store results.sqlite --out figures/
name: example
description: information gain vs. random view orderings on random problems
episodes: 50
seeds: {start: 0, count: 5}
random_orderings: 50          # episodes of the stochastic 'random' policy (default 100)
problems:
  - generator: random         # activeclass.sweep.random_problem, drawn from each trial seed
    params: {n_views: 8, n_outcomes: 2}
    grid:
      n_hypotheses: [4, 8]
      noise: [0.05, 0.2]
policies:
  - ig-adaptive
  - ig-nonadaptive
  - expected-loss
  - random
stop:
  - {max_views: 5}
