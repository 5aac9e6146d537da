"""Objectives: entropy, information gain, Bayes risk, the decision and the version space.

Every fast (vectorized) objective is checked against a slow reference written here with plain
Python loops, outcome by outcome, straight from the definitions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import activeclass as ac
from strategies import ProblemCase, belief_for, beliefs_for, random_problem_case

# ---------------------------------------------------------------------------------------------
# slow, obviously-correct references (lists and loops, no numpy vectorization)


def ref_entropy(b: list[float]) -> float:
    """H(b) = -sum_h b(h) log b(h), with 0 log 0 = 0."""
    return -sum(p * math.log(p) for p in b if p > 0)


def ref_posterior(
    lik: np.ndarray, b: list[float], view: int, outcome: int
) -> tuple[float, list[float]]:
    """(P(o | b), b'(h) = b(h) P(o | m, h) / P(o | b)); the posterior is [] when P(o) = 0."""
    joint = [b[h] * float(lik[view, outcome, h]) for h in range(len(b))]
    p_o = sum(joint)
    return p_o, ([j / p_o for j in joint] if p_o > 0 else [])


def ref_information_gain(problem: ac.Problem, b: list[float]) -> list[float]:
    """I(H; O_m | b) = H(b) - sum_o P(o) H(b | o), enumerated outcome by outcome."""
    lik = problem.likelihood
    out = []
    for m in range(problem.n_views):
        expected_posterior_entropy = 0.0
        for o in range(problem.n_outcomes):
            p_o, post = ref_posterior(lik, b, m, o)
            if p_o > 0:
                expected_posterior_entropy += p_o * ref_entropy(post)
        out.append(ref_entropy(b) - expected_posterior_entropy)
    return out


def ref_expected_loss(problem: ac.Problem, b: list[float]) -> tuple[float, int]:
    """(min_d sum_h loss[d, h] b(h), the first minimizing d)."""
    loss = problem.loss
    best, best_d = math.inf, -1
    for d in range(problem.n_decisions):
        risk = sum(float(loss[d, h]) * b[h] for h in range(len(b)))
        if risk < best:
            best, best_d = risk, d
    return best, best_d


def ref_expected_loss_after(problem: ac.Problem, b: list[float]) -> list[float]:
    """sum_o P(o) * (Bayes risk of the posterior after o), enumerated with explicit loops."""
    lik = problem.likelihood
    out = []
    for m in range(problem.n_views):
        total = 0.0
        for o in range(problem.n_outcomes):
            p_o, post = ref_posterior(lik, b, m, o)
            if p_o > 0:
                total += p_o * ref_expected_loss(problem, post)[0]
        out.append(total)
    return out


def risks(problem: ac.Problem, b: np.ndarray) -> np.ndarray:
    """Risk of every decision, ``(D,)`` or ``(B, D)``, by explicit sums (for tie checks)."""
    return np.einsum("dh,...h->...d", problem.loss, b)


def assert_bayes_decision(problem: ac.Problem, b: np.ndarray, decision: np.ndarray) -> None:
    """``decision`` attains the minimum risk (up to rounding) for every row of ``b``.

    Where the minimum is unique by more than 1e-9 the decision must be exactly that one.
    """
    r = np.atleast_2d(risks(problem, b))
    dec = np.atleast_1d(decision)
    rows = np.arange(r.shape[0])
    np.testing.assert_allclose(r[rows, dec], r.min(axis=1), rtol=0, atol=1e-12)
    srt = np.sort(r, axis=1)
    clear = (srt[:, 1] - srt[:, 0] > 1e-9) if r.shape[1] > 1 else np.ones(len(r), bool)
    np.testing.assert_array_equal(dec[clear], r.argmin(axis=1)[clear])


# ---------------------------------------------------------------------------------------------
# hand-computed values


def test_entropy_hand_values() -> None:
    # H([1/2, 1/4, 1/4]) = 1/2 ln 2 + 2 * 1/4 ln 4 = 1/2 ln 2 + ln 2 = 1.5 ln 2
    assert ac.entropy([0.5, 0.25, 0.25]) == pytest.approx(1.5 * math.log(2), abs=1e-15)
    # a certain belief has no entropy; 0 log 0 = 0, not NaN
    assert ac.entropy([0.0, 1.0, 0.0]) == 0.0
    # uniform over N: ln N; batched input gives one value per row
    np.testing.assert_allclose(
        ac.entropy(np.full((2, 4), 0.25)), [math.log(4), math.log(4)], rtol=1e-15
    )
    assert ac.entropy(ac.Belief.from_probs([0.5, 0.5])) == pytest.approx(math.log(2))


def test_information_gain_hand_values() -> None:
    # View 0: P(o0 | h0) = 0.9, P(o0 | h1) = 0.2, uniform prior.
    #   P(o0) = (0.9 + 0.2) / 2 = 0.55, P(o1) = 0.45.
    #   Posterior after o0: (0.45, 0.10) / 0.55 = (9/11, 2/11); after o1: (0.05, 0.40) / 0.45
    #   = (1/9, 8/9). IG = ln 2 - 0.55 H(9/11, 2/11) - 0.45 H(1/9, 8/9)
    #   = 0.693147 - 0.55 * 0.473981 - 0.45 * 0.348832 = 0.275396 nats.
    #   (The same as H(O) - sum_h b(h) H(O | h) = 0.688139 - (0.325083 + 0.500402) / 2.)
    # View 1 is noiseless (the identity): IG = H(prior) = ln 2.
    # View 2 is uninformative (the same column for both hypotheses): IG = 0.
    lik = [
        [[0.9, 0.2], [0.1, 0.8]],
        [[1.0, 0.0], [0.0, 1.0]],
        [[0.3, 0.3], [0.7, 0.7]],
    ]
    p = ac.Problem(lik)
    h = lambda *q: -sum(x * math.log(x) for x in q)  # noqa: E731
    by_hand = math.log(2) - 0.55 * h(9 / 11, 2 / 11) - 0.45 * h(1 / 9, 8 / 9)
    assert by_hand == pytest.approx(0.275396, abs=1e-6)
    np.testing.assert_allclose(
        ac.information_gain(p, p.initial_belief()), [by_hand, math.log(2), 0.0], atol=1e-15
    )
    # With prior (0.7, 0.3) the noiseless view gains H(0.7) = 0.610864 nats.
    p2 = p.with_prior([0.7, 0.3])
    assert ac.information_gain(p2, p2.initial_belief())[1] == pytest.approx(h(0.7, 0.3), abs=1e-15)
    assert h(0.7, 0.3) == pytest.approx(0.610864, abs=1e-6)


def test_expected_loss_and_decision_hand_values() -> None:
    lik = [[[0.9, 0.2], [0.1, 0.8]]]
    # 0/1 loss, prior (0.7, 0.3): deciding h0 risks 0.3, deciding h1 risks 0.7.
    p = ac.Problem(lik, prior=[0.7, 0.3])
    assert ac.expected_loss(p, p.initial_belief()) == pytest.approx(0.3, abs=1e-15)
    assert ac.decide(p, p.initial_belief()) == 0
    # Asymmetric loss: rows are "decide mine", "decide rock"; columns the truth (mine, rock).
    # A missed mine costs 100, a false alarm 1. Prior (0.1, 0.9):
    #   risk(mine) = 0 * 0.1 + 1 * 0.9 = 0.9; risk(rock) = 100 * 0.1 + 0 * 0.9 = 10.
    # So the decision is "mine" (0) with risk 0.9, although the MAP class is "rock".
    loss = [[0.0, 1.0], [100.0, 0.0]]
    pa = ac.Problem(lik, prior=[0.1, 0.9], loss=loss, decisions=["mine", "rock"])
    assert ac.decide(pa, pa.initial_belief()) == 0
    assert ac.expected_loss(pa, pa.initial_belief()) == pytest.approx(0.9, abs=1e-15)
    p01 = ac.Problem(lik, prior=[0.1, 0.9])
    assert ac.decide(p01, p01.initial_belief()) == 1
    assert ac.expected_loss(p01, p01.initial_belief()) == pytest.approx(0.1, abs=1e-15)
    # The decision flips where the two risks cross: 1 - q = 100 q at q = 1/101.
    assert ac.decide(pa, [0.5 / 101, 1 - 0.5 / 101]) == 1
    assert ac.decide(pa, [2 / 101, 1 - 2 / 101]) == 0


def test_expected_loss_after_hand_values() -> None:
    # View 0 as above, uniform prior, 0/1 loss. Joint P(o, h):
    #   o0: (0.45, 0.10) -> best decision h0, risk 0.10;  o1: (0.05, 0.40) -> h1, risk 0.05.
    #   Expected loss after = 0.10 + 0.05 = 0.15 (before the view it is 0.5).
    # View 1 (uninformative) leaves the risk at 0.5.
    lik = [[[0.9, 0.2], [0.1, 0.8]], [[0.5, 0.5], [0.5, 0.5]]]
    p = ac.Problem(lik)
    np.testing.assert_allclose(
        ac.expected_loss_after(p, p.initial_belief()), [0.15, 0.5], atol=1e-15
    )
    # Asymmetric loss (missed mine 100, false alarm 1), same view and prior:
    #   o0: decide mine risks 1 * 0.10 = 0.10, rock 100 * 0.45 = 45   -> 0.10
    #   o1: decide mine risks 1 * 0.40 = 0.40, rock 100 * 0.05 = 5    -> 0.40
    #   Expected loss after = 0.5, the same as now (mine risks 0.5, rock 50): with this loss
    #   the view can never change the decision ("mine"), so it is worth nothing.
    pa = ac.Problem(lik, loss=[[0.0, 1.0], [100.0, 0.0]])
    np.testing.assert_allclose(
        ac.expected_loss_after(pa, pa.initial_belief()), [0.5, 0.5], atol=1e-15
    )
    assert ac.expected_loss(pa, pa.initial_belief()) == pytest.approx(0.5, abs=1e-15)
    # A noiseless view brings the 0/1 risk to 0.
    pn = ac.Problem([[[1.0, 0.0], [0.0, 1.0]]])
    np.testing.assert_allclose(ac.expected_loss_after(pn, pn.initial_belief()), [0.0], atol=0)


def test_version_space_noiseless() -> None:
    # Three hypotheses; view 0 tells h0 apart, view 1 tells h2 apart (noiseless).
    lik = [
        [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]],
        [[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    ]
    p = ac.Problem(lik)
    b = p.initial_belief()
    np.testing.assert_array_equal(ac.version_space(p, b), [True, True, True])
    b = ac.update(p, b, 0, 1)  # not h0
    np.testing.assert_array_equal(ac.version_space(p, b), [False, True, True])
    b = ac.update(p, b, 1, 0)  # not h2
    np.testing.assert_array_equal(ac.version_space(p, b), [False, True, False])
    assert ac.expected_loss(p, b) == 0.0
    # probability arrays and batches work too
    np.testing.assert_array_equal(ac.version_space(p, [0.5, 0.0, 0.5]), [True, False, True])
    np.testing.assert_array_equal(
        ac.version_space(p, [[0.5, 0.0, 0.5], [0.0, 1.0, 0.0]]),
        [[True, False, True], [False, True, False]],
    )


def test_return_types() -> None:
    p = ac.Problem([[[0.9, 0.2], [0.1, 0.8]]])
    b = p.initial_belief()
    assert isinstance(ac.entropy(b), float)
    assert isinstance(ac.expected_loss(p, b), float)
    assert isinstance(ac.decide(p, b), int)
    assert ac.information_gain(p, b).shape == (1,)
    assert ac.expected_loss_after(p, b).shape == (1,)
    bb = p.initial_belief(3)
    assert np.shape(ac.entropy(bb)) == (3,)
    assert np.shape(ac.expected_loss(p, bb)) == (3,)
    assert np.shape(ac.decide(p, bb)) == (3,)
    assert ac.information_gain(p, bb).shape == (3, 1)
    assert ac.expected_loss_after(p, bb).shape == (3, 1)


# ---------------------------------------------------------------------------------------------
# properties on random problems


@given(random_problem_case(), st.booleans())
def test_information_gain_matches_reference(case: ProblemCase, zeros: bool) -> None:
    problem = case.problem
    b = belief_for(problem, case.rng, zeros=zeros)
    fast = ac.information_gain(problem, b)
    ref = ref_information_gain(problem, list(b))
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)
    # the same through a Belief
    np.testing.assert_allclose(
        ac.information_gain(problem, ac.Belief.from_probs(b)), ref, rtol=0, atol=1e-12
    )


@given(random_problem_case())
def test_information_gain_bounds(case: ProblemCase) -> None:
    problem = case.problem
    b = beliefs_for(problem, case.rng, 4)
    ig = ac.information_gain(problem, b)
    h = ac.entropy(b)
    assert ig.shape == (4, problem.n_views)
    assert np.all(ig >= 0.0)
    assert np.all(ig <= h[:, None])
    # the unclipped model value is within rounding of the clipped one
    raw = problem.model.information_gain(b)
    np.testing.assert_allclose(raw, ig, rtol=0, atol=1e-12)


@given(random_problem_case(), st.integers(0, 3))
def test_uninformative_view_gains_zero(case: ProblemCase, which: int) -> None:
    problem = case.problem
    rng = case.rng
    lik = np.array(problem.likelihood)
    m = which % problem.n_views
    column = rng.dirichlet(np.ones(problem.n_outcomes))
    lik[m] = column[:, None]  # the same outcome distribution for every hypothesis
    p = ac.Problem(lik, prior=problem.prior, loss=problem.loss)
    b = beliefs_for(p, rng, 3)
    raw = p.model.information_gain(b)[:, m]
    assert np.all(np.abs(raw) <= 1e-12)
    ig = ac.information_gain(p, b)[:, m]
    assert np.all(ig >= 0.0)
    assert np.all(ig <= 1e-12)
    # ... and it cannot lower the expected loss
    np.testing.assert_allclose(
        ac.expected_loss_after(p, b)[:, m], ac.expected_loss(p, b), rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("general", [False, True], ids=["01-loss", "general-loss"])
@given(data=st.data())
def test_expected_loss_after_matches_reference(general: bool, data: st.DataObject) -> None:
    case = data.draw(random_problem_case(general_loss=general))
    problem = case.problem
    b = belief_for(problem, case.rng)
    fast = ac.expected_loss_after(problem, b)
    ref = ref_expected_loss_after(problem, list(b))
    np.testing.assert_allclose(fast, ref, rtol=1e-12, atol=1e-12)
    # observing never increases the Bayes risk in expectation
    assert np.all(fast <= ac.expected_loss(problem, b) + 1e-12)


@pytest.mark.parametrize("general", [False, True], ids=["01-loss", "general-loss"])
@given(data=st.data())
def test_expected_loss_and_decide_match_reference(general: bool, data: st.DataObject) -> None:
    case = data.draw(random_problem_case(general_loss=general))
    problem = case.problem
    b = belief_for(problem, case.rng)
    ref_loss, _ = ref_expected_loss(problem, list(b))
    assert ac.expected_loss(problem, b) == pytest.approx(ref_loss, rel=1e-12, abs=1e-12)
    assert_bayes_decision(problem, b, np.asarray(ac.decide(problem, b)))


@given(random_problem_case())
def test_entropy_matches_reference(case: ProblemCase) -> None:
    b = beliefs_for(case.problem, case.rng, 3)
    np.testing.assert_allclose(
        ac.entropy(b), [ref_entropy(list(row)) for row in b], rtol=1e-13, atol=1e-15
    )


@given(random_problem_case(), st.integers(1, 6))
def test_batched_objectives_equal_per_belief(case: ProblemCase, n_batch: int) -> None:
    problem = case.problem
    bs = beliefs_for(problem, case.rng, n_batch)
    batch = ac.Belief.from_probs(bs)
    ig = ac.information_gain(problem, batch)
    el = ac.expected_loss(problem, batch)
    ela = ac.expected_loss_after(problem, batch)
    dec = ac.decide(problem, batch)
    ent = ac.entropy(batch)
    vs = ac.version_space(problem, batch)
    for i in range(n_batch):
        single = ac.Belief.from_probs(bs[i])
        np.testing.assert_allclose(ig[i], ac.information_gain(problem, single), atol=1e-13)
        assert el[i] == pytest.approx(ac.expected_loss(problem, single), abs=1e-13)
        np.testing.assert_allclose(ela[i], ac.expected_loss_after(problem, single), atol=1e-13)
        assert ent[i] == pytest.approx(ac.entropy(single), abs=1e-13)
        np.testing.assert_array_equal(vs[i], ac.version_space(problem, single))
        d_single = ac.decide(problem, single)
        if dec[i] != d_single:  # only a rounding-level tie may split them
            r = risks(problem, bs[i])
            assert abs(r[dec[i]] - r[d_single]) <= 1e-12
    assert_bayes_decision(problem, bs, np.asarray(dec))
    # a probability array gives the same as the Belief
    np.testing.assert_allclose(ac.information_gain(problem, bs), ig, atol=1e-13)


@given(random_problem_case())
def test_information_gain_is_expected_entropy_drop_after_update(case: ProblemCase) -> None:
    """IG computed by the core equals H(b) - E_o[H(update(b, m, o))] through ac.update."""
    problem = case.problem
    b = ac.Belief.from_probs(belief_for(problem, case.rng))
    pred = problem.model.predictive(b.probs)  # (M, O)
    for m in range(problem.n_views):
        after = 0.0
        for o in range(problem.n_outcomes):
            if pred[m, o] > 0:
                after += pred[m, o] * ac.entropy(ac.update(problem, b, m, o))
        assert ac.information_gain(problem, b)[m] == pytest.approx(ac.entropy(b) - after, abs=1e-12)


def test_large_problem_against_reference() -> None:
    """A bigger instance (N = 30, M = 12, O = 5) than hypothesis draws, both losses."""
    from strategies import random_belief_probs, random_likelihood

    rng = np.random.default_rng(7)
    lik = random_likelihood(rng, 12, 5, 30, zero_fraction=0.2, noiseless_fraction=0.2)
    for loss in (None, rng.gamma(1.0, size=(4, 30))):
        p = ac.Problem(lik, loss=loss)
        b = random_belief_probs(rng, 30)
        np.testing.assert_allclose(
            ac.information_gain(p, b), ref_information_gain(p, list(b)), atol=1e-12
        )
        np.testing.assert_allclose(
            ac.expected_loss_after(p, b), ref_expected_loss_after(p, list(b)), atol=1e-12
        )


def test_expected_loss_after_chunked_batch(monkeypatch: pytest.MonkeyPatch) -> None:
    """The chunked batch path (tiny chunk size forces several chunks) equals the per-row path."""
    import activeclass.observation as obs

    monkeypatch.setattr(obs, "_CHUNK_FLOATS", 50)
    rng = np.random.default_rng(3)
    from strategies import random_belief_probs, random_likelihood

    lik = random_likelihood(rng, 3, 3, 4)
    for loss in (None, rng.gamma(1.0, size=(3, 4))):
        p = ac.Problem(lik, loss=loss)
        bs = random_belief_probs(rng, 4, 7)
        batch = ac.expected_loss_after(p, bs)
        for i in range(7):
            np.testing.assert_allclose(
                batch[i], ref_expected_loss_after(p, list(bs[i])), atol=1e-12
            )


def test_information_gain_when_the_likeliest_outcome_is_nearly_impossible() -> None:
    """The fast path infers one outcome's probability by normalization (the one likeliest on
    average over hypotheses); when the belief makes exactly that outcome rare, the result still
    matches the enumerated reference to rounding level."""
    # outcome 0 has the largest mean likelihood (0.5 + 1e-9 vs 0.5 - 1e-9) but is ~impossible
    # under h1, which carries almost all the belief
    lik = np.array([[[1.0, 2e-9], [0.0, 1.0 - 2e-9]]])
    p = ac.Problem(lik)
    for b in ([1e-12, 1 - 1e-12], [1e-300, 1.0], [0.0, 1.0], [0.5, 0.5]):
        fast = ac.information_gain(p, b)
        ref = ref_information_gain(p, list(np.asarray(b) / np.sum(b)))
        np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-14)


# ---------------------------------------------------------------------------------------------
# grouped hypotheses: information about the class


def ref_class_information_gain(problem: ac.Problem, b: list[float]) -> list[float]:
    """I(C; O_m | b) = H(b_C) - sum_o P(o) H(class posterior | o), outcome by outcome."""
    lik = problem.likelihood
    cls = problem.class_of(np.arange(problem.n_hypotheses)).tolist()
    n_c = problem.n_classes

    def class_entropy(post: list[float]) -> float:
        mass = [0.0] * n_c
        for h, p in enumerate(post):
            mass[cls[h]] += p
        return ref_entropy(mass)

    out = []
    for m in range(problem.n_views):
        after = 0.0
        for o in range(problem.n_outcomes):
            p_o, post = ref_posterior(lik, b, m, o)
            if p_o > 0:
                after += p_o * class_entropy(post)
        out.append(class_entropy(b) - after)
    return out


def grouped(problem: ac.Problem, classes: np.ndarray) -> ac.Problem:
    return ac.Problem(
        problem.likelihood,
        prior=problem.prior,
        costs=None if problem.has_unit_costs else problem.travel_costs,
        start_costs=problem.start_costs,
        classes=classes,
    )


def random_classes(n: int, rng: np.random.Generator) -> np.ndarray:
    """A random partition of ``n`` hypotheses into 1..n non-empty classes (any order)."""
    k = int(rng.integers(1, n + 1))
    cls = np.concatenate([np.arange(k), rng.integers(0, k, size=n - k)])
    return rng.permutation(cls)


@given(random_problem_case(general_loss=False), st.booleans())
def test_class_information_gain_matches_enumeration(case: ProblemCase, zeros: bool) -> None:
    rng = case.rng
    p = grouped(case.problem, random_classes(case.problem.n_hypotheses, rng))
    b = belief_for(p, rng, zeros=zeros)
    got = ac.information_gain(p, b)
    np.testing.assert_allclose(
        got, np.clip(ref_class_information_gain(p, b.tolist()), 0, None), atol=1e-12
    )
    # never above the joint gain, which stays available by name
    joint = ac.information_gain(p, b, target="hypothesis")
    np.testing.assert_allclose(joint, ac.information_gain(case.problem, b), atol=1e-12)
    assert (got <= joint + 1e-12).all()
    # batched = single
    bb = beliefs_for(p, rng, 3, zeros=zeros)
    np.testing.assert_allclose(
        ac.information_gain(p, bb), np.stack([ac.information_gain(p, x) for x in bb]), atol=1e-13
    )


@given(random_problem_case(general_loss=False))
def test_class_gain_equals_joint_gain_when_every_class_has_one_hypothesis(
    case: ProblemCase,
) -> None:
    rng = case.rng
    n = case.problem.n_hypotheses
    p = grouped(case.problem, rng.permutation(n))
    b = belief_for(p, rng)
    np.testing.assert_allclose(
        ac.information_gain(p, b), ac.information_gain(case.problem, b), atol=1e-12
    )
    assert ac.information_gain(case.problem, b, target="class").tolist() == (
        ac.information_gain(case.problem, b).tolist()
    )


def test_pose_only_view_gains_nothing_about_the_class() -> None:
    # two classes x two poses: view 0 reads the pose, view 1 the class
    lik = [[[1, 0, 1, 0], [0, 1, 0, 1]], [[0.8, 0.8, 0.3, 0.3], [0.2, 0.2, 0.7, 0.7]]]
    p = ac.Problem(lik, classes=[0, 0, 1, 1], class_names=["mine", "rock"])
    b = p.initial_belief()
    cls = ac.information_gain(p, b)
    joint = ac.information_gain(p, b, target="hypothesis")
    assert cls[0] == 0.0 and cls[1] > 0.1
    assert joint[0] == pytest.approx(math.log(2)) and joint[0] > joint[1]


def test_grouped_decision_and_losses_are_over_classes() -> None:
    rng = np.random.default_rng(5)
    lik = rng.dirichlet(np.ones(3), size=(4, 6)).transpose(0, 2, 1)
    cls = np.array([2, 0, 1, 0, 2, 2])
    p = ac.Problem(lik, classes=cls)
    dense = ac.Problem(lik, loss=(np.arange(3)[:, None] != cls[None, :]).astype(float))
    assert p.has_default_loss and p.is_01_loss and p.n_decisions == 3
    np.testing.assert_array_equal(p.loss, dense.loss)
    for b in [rng.dirichlet(np.ones(6)) for _ in range(5)] + [rng.dirichlet(np.ones(6), size=4)]:
        np.testing.assert_array_equal(ac.decide(p, b), ac.decide(dense, b))
        np.testing.assert_allclose(ac.expected_loss(p, b), ac.expected_loss(dense, b), atol=1e-15)
        np.testing.assert_allclose(
            ac.expected_loss_after(p, b), ac.expected_loss_after(dense, b), atol=1e-14
        )
        np.testing.assert_allclose(
            ac.objectives.bayes_risks(p, b),
            1.0 - np.stack([b[..., cls == c].sum(-1) for c in range(3)], -1),
        )


def test_information_gain_target_errors_and_models_without_a_class_gain() -> None:
    p = ac.Problem([[[0.9, 0.1], [0.1, 0.9]]], classes=[0, 1])
    with pytest.raises(ac.InvalidArgument, match="target = 'pose'"):
        ac.information_gain(p, p.initial_belief(), target="pose")

    from activeclass.models import FeatureModel, Gaussian

    model = FeatureModel([Gaussian([0.0, 1.0], [1.0, 1.0])], views=[[0]])
    g = ac.Problem(model, classes=[0, 0])
    with pytest.raises(ac.InvalidProblem, match="target='hypothesis'"):
        ac.information_gain(g, g.initial_belief())
    assert "class_information_gain" in ac.objectives.class_gain_reason(g)
    assert "use ig-adaptive-joint" in ac.policies.make("ig-adaptive").supports(g)
    assert ac.policies.make("ig-adaptive-joint").supports(g) is None
    assert ac.information_gain(g, g.initial_belief(), target="hypothesis").shape == (1,)


def test_ungrouped_problems_keep_the_kernel_path() -> None:
    # the default target of an ungrouped problem is the hypothesis, served by the kernel
    p = ac.Problem(np.random.default_rng(1).dirichlet(np.ones(2), size=(24, 5)).transpose(0, 2, 1))
    from activeclass.observation import _kernels

    assert (p._ig_kernel is not None) == (_kernels is not None)
    assert ac.Problem(p.likelihood, classes=[0, 0, 1, 1, 1])._ig_kernel is None


def test_class_gain_of_a_sharp_belief_reads_its_support(monkeypatch: pytest.MonkeyPatch) -> None:
    import activeclass.observation as obs

    rng = np.random.default_rng(11)
    n, m, o = 40, 5, 6
    lik = rng.dirichlet(np.ones(o), size=(m, n)).transpose(0, 2, 1)  # (M, O, N)
    p = ac.Problem(lik, classes=rng.permutation(np.arange(n) % 8))
    probs = rng.dirichlet(np.ones(n), size=5)
    for i, k in enumerate((1, 2, 3, 7, 10)):  # 10 * 4 = 40: the last one is still sharp
        probs[i, rng.permutation(n)[k:]] = 0.0
    probs /= probs.sum(axis=1, keepdims=True)
    model = p.model
    support = model.class_information_gain(probs, p.classes)
    for b, got in zip(probs, support, strict=True):
        np.testing.assert_allclose(got, ref_class_information_gain(p, b.tolist()), atol=1e-12)
    monkeypatch.setattr(obs, "_SHARP_SHARE", n + 1)  # every belief takes the product
    np.testing.assert_allclose(support, model.class_information_gain(probs, p.classes), atol=1e-14)
    # a wide belief missing whole classes: its entropies over the classes it holds
    wide = rng.dirichlet(np.ones(n), size=3)
    wide[0, np.isin(p.classes, [1, 4, 6])] = 0.0
    wide[1, p.classes == 7] = 0.0
    wide /= wide.sum(axis=1, keepdims=True)
    for b, got in zip(wide, model.class_information_gain(wide, p.classes), strict=True):
        np.testing.assert_allclose(got, ref_class_information_gain(p, b.tolist()), atol=1e-12)
