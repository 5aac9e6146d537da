"""The observation-model protocol and its tabular implementation: tables, padding, sampling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.special import entr
from scipy.stats import chisquare

import activeclass as ac
from activeclass.observation import TabularModel, neg_xlogx
from strategies import (
    ProblemCase,
    beliefs_for,
    likelihood_array,
    random_belief_probs,
    random_likelihood,
    random_problem_case,
    seeds,
)

# ---------------------------------------------------------------------------------------------
# the table and its derived arrays


def test_tabular_model_is_an_observation_model() -> None:
    model = TabularModel([[[0.9, 0.2], [0.1, 0.8]]])
    assert isinstance(model, ac.ObservationModel)
    assert (model.n_views, model.n_outcomes, model.n_hypotheses) == (1, 2, 2)
    assert "TabularModel(n_views=1" in repr(model)


@given(likelihood_array())
def test_derived_tables(lik: np.ndarray) -> None:
    model = TabularModel(lik)
    np.testing.assert_array_equal(model.likelihood, lik)
    np.testing.assert_allclose(model.conditional_entropy, entr(lik).sum(axis=1), atol=1e-15)
    with np.errstate(divide="ignore"):
        np.testing.assert_array_equal(model.log_likelihood_table, np.log(lik))
    for arr in (model.likelihood, model.conditional_entropy, model.log_likelihood_table):
        assert not arr.flags.writeable


def test_log_likelihood_is_batched_and_minus_inf_at_zero() -> None:
    model = TabularModel([[[1.0, 0.25], [0.0, 0.75]], [[0.5, 0.5], [0.5, 0.5]]])
    ll = model.log_likelihood(np.array([0, 1, 0]), np.array([1, 0, 0]))
    assert ll.shape == (3, 2)
    np.testing.assert_allclose(
        ll, [[-np.inf, np.log(0.75)], [np.log(0.5)] * 2, [0.0, np.log(0.25)]]
    )


@given(random_problem_case())
def test_predictive_is_a_distribution(case: ProblemCase) -> None:
    problem = case.problem
    b = beliefs_for(problem, case.rng, 3)
    pred = problem.model.predictive(b)
    assert pred.shape == (3, problem.n_views, problem.n_outcomes)
    assert np.all(pred >= 0)
    np.testing.assert_allclose(pred.sum(axis=-1), 1.0, atol=1e-12)
    # P(o | m, b) = sum_h b(h) P(o | m, h), entry by entry
    np.testing.assert_allclose(
        pred, np.einsum("moh,bh->bmo", problem.likelihood, b), rtol=1e-12, atol=1e-15
    )


def test_neg_xlogx_matches_entr() -> None:
    x = np.array([[0.0, 1e-300, 5e-324, 0.25], [0.5, 1.0, 0.999999, 1e-12]])
    np.testing.assert_array_equal(neg_xlogx(x), entr(x))
    assert neg_xlogx(np.zeros(3)).tolist() == [0.0, 0.0, 0.0]


# ---------------------------------------------------------------------------------------------
# padded outcomes


def padded_problem() -> ac.Problem:
    # view 0 has 3 outcomes, view 1 has 2, view 2 has 1 (it always reports outcome 0)
    return ac.Problem(
        [
            np.array([[0.7, 0.1, 0.2], [0.2, 0.3, 0.4], [0.1, 0.6, 0.4]]),
            np.array([[0.9, 0.5, 0.1], [0.1, 0.5, 0.9]]),
            np.array([[1.0, 1.0, 1.0]]),
        ],
        loss=[[0.0, 1.0, 2.0], [3.0, 0.0, 1.0]],
    )


def test_padded_views_pad_with_zero_probability() -> None:
    p = padded_problem()
    assert (p.n_views, p.n_outcomes, p.n_hypotheses) == (3, 3, 3)
    np.testing.assert_array_equal(p.likelihood[1, 2], 0.0)
    np.testing.assert_array_equal(p.likelihood[2, 1:], 0.0)
    np.testing.assert_array_equal(p.likelihood[1, :2], [[0.9, 0.5, 0.1], [0.1, 0.5, 0.9]])


def test_padded_views_score_like_unpadded() -> None:
    """Each padded view's IG and expected loss after equal those of the view on its own."""
    p = padded_problem()
    b = np.array([0.2, 0.5, 0.3])
    ig = ac.information_gain(p, b)
    ela = ac.expected_loss_after(p, b)
    views = [
        np.array([[0.7, 0.1, 0.2], [0.2, 0.3, 0.4], [0.1, 0.6, 0.4]]),
        np.array([[0.9, 0.5, 0.1], [0.1, 0.5, 0.9]]),
        np.array([[1.0, 1.0, 1.0]]),
    ]
    for m, v in enumerate(views):
        alone = ac.Problem(v[None], loss=p.loss)
        assert alone.n_outcomes == v.shape[0]
        assert ig[m] == pytest.approx(ac.information_gain(alone, b)[0], abs=1e-14)
        assert ela[m] == pytest.approx(ac.expected_loss_after(alone, b)[0], abs=1e-14)
    assert ig[2] == 0.0  # one outcome: nothing to learn
    assert ela[2] == pytest.approx(ac.expected_loss(p, b), abs=1e-15)


def test_padded_outcomes_are_never_sampled() -> None:
    p = padded_problem()
    rng = np.random.default_rng(11)
    n = 3000
    for m, n_real in ((1, 2), (2, 1)):
        for h in range(3):
            s = p.model.sample(np.full(n, m), np.full(n, h), rng=rng)
            assert s.max() < n_real


# ---------------------------------------------------------------------------------------------
# sampling


def sample_counts(model: TabularModel, view: int, hyp: int, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    s = model.sample(np.full(n, view), np.full(n, hyp), rng=rng)
    assert s.shape == (n,)
    assert s.dtype == np.intp
    return np.bincount(s, minlength=model.n_outcomes)


SAMPLING_TABLE = np.array(
    [
        [[0.5, 0.0, 0.1], [0.0, 0.3, 0.0], [0.2, 0.7, 0.0], [0.3, 0.0, 0.9]],
        [[0.0, 1.0, 0.25], [0.0, 0.0, 0.25], [0.0, 0.0, 0.25], [1.0, 0.0, 0.25]],
    ]
)


@pytest.mark.parametrize("view", [0, 1])
@pytest.mark.parametrize("hyp", [0, 1, 2])
def test_sampling_frequencies_match_likelihood(view: int, hyp: int) -> None:
    model = TabularModel(SAMPLING_TABLE)
    n = 20_000
    counts = sample_counts(model, view, hyp, n, seed=1234 + 10 * view + hyp)
    p = SAMPLING_TABLE[view, :, hyp]
    # zero-probability outcomes (including leading, middle and trailing ones) are never drawn
    assert counts[p == 0].sum() == 0
    pos = p > 0
    if pos.sum() > 1:
        # fixed seed: the p-value is deterministic; 1e-3 leaves room for a harmless change of
        # sampling algorithm while any mismatch of the distribution gives p ~ 0 at n = 20,000
        assert chisquare(counts[pos], n * p[pos]).pvalue > 1e-3
    else:
        assert counts[pos].sum() == n


def test_chi_square_check_has_power() -> None:
    """The frequency check above rejects a slightly wrong distribution (so it can fail)."""
    model = TabularModel(SAMPLING_TABLE)
    n = 20_000
    counts = sample_counts(model, 0, 0, n, seed=1234)
    wrong = np.array([0.48, 0.0, 0.2, 0.32])
    assert chisquare(counts[[0, 2, 3]], n * wrong[[0, 2, 3]]).pvalue < 1e-6


def test_sampling_mixed_batch() -> None:
    """A batch of different (view, hypothesis) pairs samples each pair from its own column."""
    model = TabularModel(SAMPLING_TABLE)
    rng = np.random.default_rng(5)
    n = 6000
    views = np.tile([0, 1, 0], n)
    hyps = np.tile([0, 1, 2], n)
    s = model.sample(views, hyps, rng=rng).reshape(n, 3)
    for j, (m, h) in enumerate(zip([0, 1, 0], [0, 1, 2], strict=True)):
        counts = np.bincount(s[:, j], minlength=4)
        p = SAMPLING_TABLE[m, :, h]
        assert counts[p == 0].sum() == 0
        if (p > 0).sum() > 1:
            assert chisquare(counts[p > 0], n * p[p > 0]).pvalue > 1e-3


def test_sampling_scalar_pair() -> None:
    model = TabularModel(SAMPLING_TABLE)
    s = model.sample(np.intp(1), np.intp(0), rng=np.random.default_rng(0))
    assert np.ndim(s) == 0
    assert int(s) == 3  # the only outcome with positive probability


def test_sampling_seeds() -> None:
    model = TabularModel(SAMPLING_TABLE)
    views, hyps = np.zeros(1000, np.intp), np.zeros(1000, np.intp)
    a = model.sample(views, hyps, rng=np.random.default_rng(42))
    b = model.sample(views, hyps, rng=np.random.default_rng(42))
    c = model.sample(views, hyps, rng=np.random.default_rng(43))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@given(random_problem_case())
def test_sampled_outcomes_are_possible(case: ProblemCase) -> None:
    """Every sampled outcome has positive likelihood under the hypothesis that produced it."""
    problem = case.problem
    rng = case.rng
    n = 200
    views = rng.integers(problem.n_views, size=n)
    hyps = rng.integers(problem.n_hypotheses, size=n)
    s = problem.model.sample(views, hyps, rng=rng)
    assert np.all(problem.likelihood[views, s, hyps] > 0)


class _FixedUniforms:
    """A stand-in Generator whose ``random`` returns given values (for the CDF's edge cases)."""

    def __init__(self, values: list[float]) -> None:
        self.values = np.array(values)

    def random(self, shape: tuple[int, ...]) -> np.ndarray:
        return np.resize(self.values, shape)


def test_sampling_edges_of_the_cdf() -> None:
    """u = 0 never picks a leading zero-probability outcome; u just below 1 never runs past
    the last positive outcome, even when the cumulative sum falls short of 1 by rounding."""
    tenth = np.full((10, 1), 0.1)  # cumsum(0.1 * 10) = 0.9999999999999999 < 1
    assert np.cumsum(tenth[:, 0])[-1] < 1.0
    model = TabularModel(
        [np.array([[0.0], [0.0], [0.5], [0.5]]), np.vstack([tenth, np.zeros((2, 1))])]
    )
    below_one = float(np.nextafter(1.0, 0.0))
    rng = _FixedUniforms([0.0, below_one])
    s0 = model.sample(np.zeros(2, np.intp), np.zeros(2, np.intp), rng=rng)  # type: ignore[arg-type]
    np.testing.assert_array_equal(s0, [2, 3])
    s1 = model.sample(np.ones(2, np.intp), np.zeros(2, np.intp), rng=rng)  # type: ignore[arg-type]
    np.testing.assert_array_equal(s1, [0, 9])


@given(st.lists(st.integers(1, 4), min_size=1, max_size=4), st.integers(1, 4), seeds)
def test_padded_problem_equals_its_views_alone(
    n_outcomes: list[int], n_hypotheses: int, seed: int
) -> None:
    """Views with different outcome counts: padding changes no objective and no update."""
    rng = np.random.default_rng(seed)
    views = [random_likelihood(rng, 1, o, n_hypotheses, zero_fraction=0.3)[0] for o in n_outcomes]
    loss = rng.gamma(1.0, size=(3, n_hypotheses))
    padded = ac.Problem(views, loss=loss)
    assert padded.n_outcomes == max(n_outcomes)
    b = random_belief_probs(rng, n_hypotheses)
    ig = ac.information_gain(padded, b)
    ela = ac.expected_loss_after(padded, b)
    for m, v in enumerate(views):
        alone = ac.Problem(v[None], loss=loss)
        assert ig[m] == pytest.approx(ac.information_gain(alone, b)[0], abs=1e-14)
        assert ela[m] == pytest.approx(ac.expected_loss_after(alone, b)[0], abs=1e-14)
        np.testing.assert_array_equal(padded.likelihood[m, v.shape[0] :], 0.0)
        for o in range(padded.n_outcomes):
            if o >= v.shape[0] or not np.any(v[o] * b > 0):
                with pytest.raises(ac.ImpossibleObservation):
                    ac.update(padded, b, m, o)
            else:
                np.testing.assert_allclose(
                    ac.update(padded, b, m, o).probs, ac.update(alone, b, 0, o).probs, atol=0
                )
