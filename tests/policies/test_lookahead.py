"""Lookahead: depth one is greedy, depth two is brute-force expectimax, ties, size limit."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.special import entr

import activeclass as ac
from activeclass.policies import Lookahead
from problems import decisive_problem, pose_problem, random_problem


def test_lookahead_two_takes_the_decisive_view_within_its_horizon():
    # any two-view tree containing view 3 reaches zero loss, so the tie may put it second
    df = ac.evaluate(decisive_problem(), "lookahead-2", max_views=2, n_episodes=20, rng=0)
    took = df[df.step > 0].groupby("episode").view.apply(lambda v: 3 in set(v))
    assert took.all()
    assert (df[df.step == 2].expected_loss == 0).all()


@pytest.mark.parametrize("seed", range(4))
def test_lookahead_depth_one_equals_the_greedy_policies(seed):
    p = random_problem(seed)
    la_ig = Lookahead(1, "ig", name="la-ig")
    la_loss = Lookahead(1, "loss", name="la-loss")
    df = ac.evaluate(
        p, [la_ig, "ig-adaptive", la_loss, "expected-loss"], max_views=4, n_episodes=25, rng=seed
    )
    v = {k: g.view.to_numpy() for k, g in df.groupby("policy")}
    np.testing.assert_array_equal(v["la-ig"], v["ig-adaptive"])
    np.testing.assert_array_equal(v["la-loss"], v["expected-loss"])


def _brute_force_value(
    p: ac.Problem, b: np.ndarray, avail: set[int], depth: int, objective: str
) -> float:
    """Exact expectimax by plain recursion over views and outcomes."""
    if depth == 0 or not avail:
        if objective == "loss":
            return -(b @ p.loss.T).min()
        mass = b if p.classes is None else np.bincount(p.classes, weights=b)
        return -entr(mass).sum()  # the class posterior's entropy on a grouped problem
    best = -np.inf
    for v in avail:
        total = 0.0
        for o in range(p.n_outcomes):
            joint = b * p.likelihood[v, o]
            po = joint.sum()
            if po > 0:
                total += po * _brute_force_value(p, joint / po, avail - {v}, depth - 1, objective)
        best = max(best, total)
    return best


@pytest.mark.parametrize(("seed", "objective"), [(0, "loss"), (1, "ig"), (2, "loss")])
def test_lookahead_two_matches_brute_force_expectimax(seed, objective):
    p = random_problem(seed, m=4, o=2, n=3)
    b = p.prior
    la = Lookahead(2, objective)
    q = la._q(p, b[None], np.ones((1, 4), dtype=bool), 2)[0]
    for v in range(4):
        ref = 0.0
        for o in range(2):
            joint = b * p.likelihood[v, o]
            po = joint.sum()
            if po > 0:
                ref += po * _brute_force_value(p, joint / po, set(range(4)) - {v}, 1, objective)
        assert q[v] == pytest.approx(ref, abs=1e-12)
    assert q.max() == pytest.approx(
        _brute_force_value(p, b, set(range(4)), 2, objective), abs=1e-12
    )


def test_lookahead_refuses_huge_trees():
    p = ac.Problem(np.full((40, 2, 3), 0.5))
    pol = ac.policies.make("lookahead-6")
    # declared before anything runs (evaluate refuses with the reason) ...
    assert "lower the depth" in pol.supports(p)
    assert ac.policies.make("lookahead-1").supports(p) is None
    with pytest.raises(ac.InvalidArgument, match=r"'lookahead-6' cannot run.*lower the depth"):
        ac.evaluate(p, "lookahead-6", max_views=1, n_episodes=1)
    # ... and still refused by the planner itself when called directly, naming the sampled
    # variant, a registered policy that plans this problem
    ctx = ac.policies.history_context(p, [])
    with pytest.raises(ac.LimitExceeded, match="sampled variant 'lookahead-6-s16'") as err:
        pol.select_batch(p, p.initial_belief(1), ctx)
    name = re.search(r"'(lookahead-6-s16)'", str(err.value)).group(1)  # type: ignore[union-attr]
    sampled = ac.policies.make(name)
    assert sampled.name == name and sampled.supports(p) is None


def test_lookahead_three_breaks_ties_with_true_shorter_horizon_values():
    bits = np.array(
        [
            [0, 0, 1, 0, 0],
            [1, 1, 1, 0, 1],
            [0, 1, 0, 0, 0],
            [0, 0, 0, 0, 0],
            [1, 1, 0, 1, 0],
            [0, 0, 1, 0, 1],
        ]
    )
    p = ac.Problem(np.stack([1 - bits, bits], axis=1).astype(float))
    la = ac.policies.Lookahead(3)
    full = np.ones((1, 6), dtype=bool)
    q3 = la._q(p, p.prior[None], full, 3)[0]
    q2 = la._q(p, p.prior[None], full, 2)[0]
    tied = q3 >= q3.max() - 1e-12
    best2 = np.where(tied, q2, -np.inf)
    expected = int(np.flatnonzero(best2 >= best2.max() - 1e-12)[0])
    assert expected == 4
    assert la.select(p, p.initial_belief(), []) == expected


@pytest.mark.parametrize(("seed", "objective"), [(3, "ig"), (4, "loss")])
def test_lookahead_two_matches_brute_force_on_grouped_hypotheses(seed, objective):
    base = random_problem(seed, m=4, o=2, n=4)
    p = ac.Problem(base.likelihood, prior=base.prior, classes=[1, 0, 1, 0])
    b = p.prior
    q = Lookahead(2, objective)._q(p, b[None], np.ones((1, 4), dtype=bool), 2)[0]
    assert q.max() == pytest.approx(
        _brute_force_value(p, b, set(range(4)), 2, objective), abs=1e-12
    )


@pytest.mark.parametrize("name", ["lookahead-2", "lookahead-2-s4"])
def test_lookahead_on_the_class_skips_the_pose_view(name):
    p = pose_problem()
    for objective, target, first in (("ig", None, 1), ("loss", None, 1), ("ig", "hypothesis", 0)):
        pol = ac.policies.make(name, objective=objective, target=target)
        df = ac.evaluate(p, [pol], max_views=1, n_episodes=10, rng=0)
        assert set(df[df.step == 1].view) == {first}, (objective, target)
