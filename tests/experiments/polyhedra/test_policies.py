"""The paper's correspondence score as policies: orderings, adaptivity, oracle, equivalence."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.errors import InvalidProblem
from activeclass.experiments.polyhedra.policies import (
    CorrespondenceScore,
    OracleCorrespondenceScore,
)

# 3 views, 2 classes. Net score (correct - false) per (view, class):
#   view 0: [4, -4], view 1: [0, 3], view 2: [1, 1]
CORRECT = np.array([[5.0, 0.0], [1.0, 3.0], [2.0, 1.0]])
FALSE = np.array([[1.0, 4.0], [1.0, 0.0], [1.0, 0.0]])


def _problem(prior=None) -> ac.Problem:
    # view 0 is decisive (outcome = class), views 1 and 2 are noisy
    lik = np.array(
        [
            [[1.0, 0.0], [0.0, 1.0]],
            [[0.6, 0.4], [0.4, 0.6]],
            [[0.5, 0.5], [0.5, 0.5]],
        ]
    )
    return ac.Problem(lik, prior=prior)


def test_nonadaptive_orders_by_prior_expected_score() -> None:
    # prior (0.25, 0.75): scores view 0: 1 - 3 = -2, view 1: 2.25, view 2: 1 -> order 1, 2, 0
    problem = _problem([0.25, 0.75])
    pol = CorrespondenceScore(CORRECT, FALSE, adaptive=False)
    assert pol.name == "score-nonadaptive"
    pol.reset(problem, rng=np.random.default_rng(0))
    b = problem.initial_belief()
    assert pol.select(problem, b, []) == 1
    # whatever was observed, the order is fixed
    b2 = ac.update(problem, b, 1, 0)
    assert pol.select(problem, b2, [(1, 0)]) == 2
    assert pol.select(problem, b2, [(1, 0), (2, 1)]) == 0


def test_adaptive_rescores_with_the_belief() -> None:
    problem = _problem([0.25, 0.75])
    pol = CorrespondenceScore(CORRECT, FALSE, adaptive=True)
    assert pol.name == "score-adaptive"
    pol.reset(problem, rng=np.random.default_rng(0))
    b = problem.initial_belief()
    assert pol.select(problem, b, []) == 1  # same first choice as from the prior
    # after view 0 showed class 0 the belief is (1, 0): scores view 1: 0, view 2: 1 -> view 2
    b0 = ac.update(problem, b, 0, 0)
    assert pol.select(problem, b0, [(0, 0)]) == 2
    b1 = ac.update(problem, b, 0, 1)  # (0, 1): view 1 scores 3 -> view 1
    assert pol.select(problem, b1, [(0, 1)]) == 1


def test_oracle_uses_the_true_class() -> None:
    problem = _problem()
    oracle = OracleCorrespondenceScore(CORRECT, FALSE, true_class=0)
    assert oracle.name == "score-oracle"
    oracle.reset(problem, rng=np.random.default_rng(0))
    assert oracle.select(problem, problem.initial_belief(), []) == 0
    oracle1 = OracleCorrespondenceScore(CORRECT, FALSE, true_class=1)
    oracle1.reset(problem, rng=np.random.default_rng(0))
    assert oracle1.select(problem, problem.initial_belief(), []) == 1


def test_bad_shapes_and_classes() -> None:
    problem = _problem()
    with pytest.raises(InvalidProblem, match="expected_correct has shape"):
        CorrespondenceScore(CORRECT[:2], FALSE[:2]).reset(problem, rng=np.random.default_rng(0))
    with pytest.raises(InvalidProblem, match="true_class"):
        OracleCorrespondenceScore(CORRECT, FALSE, 5).reset(problem, rng=np.random.default_rng(0))


def test_batched_harness_equals_one_episode_reference() -> None:
    problem = _problem([0.4, 0.6])
    rng = np.random.default_rng(7)
    hyp = rng.integers(0, 2, size=12)
    obs = np.stack([problem.model.sample(np.arange(3), np.full(3, h), rng=rng) for h in hyp])
    kw = {"max_views": 3, "hypotheses": hyp, "observations": obs, "rng": 3}
    pols = [CorrespondenceScore(CORRECT, FALSE, adaptive=a) for a in (False, True)]
    fast = ac.evaluate(problem, pols, **kw)
    slow = ac.evaluate(problem, pols, batched=False, **kw)
    cols = ["policy", "episode", "step", "view", "outcome", "decision", "correct"]
    assert fast[cols].equals(slow[cols])


def test_tie_split_accuracy_matches_bayes_updates() -> None:
    from activeclass.experiments.predicted import tie_split_accuracy

    # view 2 is uninformative, so an episode that takes it first is still tied after one view
    problem = _problem()
    rng = np.random.default_rng(11)
    obs = np.stack([problem.model.sample(np.arange(3), np.full(3, 1), rng=rng) for _ in range(6)])
    df = ac.evaluate(
        problem,
        ["random"],
        max_views=3,
        hypotheses=np.full(6, 1),
        observations=obs,
        random_orderings=20,
        rng=4,
    )
    df = df.sort_values(["policy", "episode", "step"], kind="stable").reset_index(drop=True)
    got = tie_split_accuracy(problem, df)
    expected = []
    for _, ep in df.groupby("episode", sort=True):
        b = problem.initial_belief()
        for view, outcome in zip(ep["view"], ep["outcome"], strict=True):
            if view >= 0:
                b = ac.update(problem, b, int(view), int(outcome))
            p = b.probs
            tied = p >= p.max() - 1e-12
            expected.append(tied[1] / tied.sum())
    np.testing.assert_allclose(got, expected)
    assert 0.5 in got  # some episode is tied after its first view
