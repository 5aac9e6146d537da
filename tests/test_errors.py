"""Every documented bad input raises the documented error, naming argument, index and value."""

from __future__ import annotations

import re

import numpy as np
import pytest

import activeclass as ac

LIK = np.array(
    [
        [[0.9, 0.2], [0.1, 0.8]],
        [[0.5, 0.5], [0.5, 0.5]],
        [[1.0, 0.0], [0.0, 1.0]],
    ]
)  # (M, O, N) = (3, 2, 2)


def problem(**kwargs: object) -> ac.Problem:
    return ac.Problem(LIK, **kwargs)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# the exception tree


def test_exception_tree() -> None:
    for exc in (ac.InvalidProblem, ac.ImpossibleObservation, ac.InfeasibleTarget):
        assert issubclass(exc, ac.Error)
        assert issubclass(exc, ValueError)
    assert issubclass(ac.LimitExceeded, ac.Error)
    assert issubclass(ac.Error, Exception)
    assert not issubclass(ac.Error, ValueError)
    # catching ValueError or ac.Error both work for a user error
    with pytest.raises(ValueError, match="prior"):
        problem(prior=[0.5, 0.6])
    with pytest.raises(ac.Error, match="prior"):
        problem(prior=[0.5, 0.6])


# ---------------------------------------------------------------------------------------------
# the likelihood


@pytest.mark.parametrize(
    ("value", "where"),
    [(np.nan, r"likelihood\[1, 0, 1\] = nan"), (np.inf, r"likelihood\[1, 0, 1\] = inf")],
)
def test_likelihood_not_finite(value: float, where: str) -> None:
    lik = LIK.copy()
    lik[1, 0, 1] = value
    with pytest.raises(ac.InvalidProblem, match=where + ": entries must be finite"):
        ac.Problem(lik)


def test_likelihood_negative() -> None:
    lik = LIK.copy()
    lik[2, 0, 1], lik[2, 1, 1] = -0.25, 1.25
    with pytest.raises(ac.InvalidProblem, match=r"likelihood\[2, 0, 1\] = -0.25: .* >= 0"):
        ac.Problem(lik)


def test_likelihood_not_summing_to_one_reports_the_worst_column() -> None:
    lik = LIK.copy()
    lik[0, 0, 0] = 0.9 + 1e-6  # off by 1e-6 (view 0, hypothesis 0)
    lik[1, 0, 1] = 0.5 + 0.1  # off by 0.1 (view 1, hypothesis 1): the worst
    with pytest.raises(
        ac.InvalidProblem,
        match=r"view 1, hypothesis 1 sum to 1\.1 .*within 1e-09.*worst of 2",
    ):
        ac.Problem(lik)
    # the tolerance is 1e-9: 1e-8 off is rejected, 5e-10 off is fine
    off = LIK.copy()
    off[2, 1, 0] += 1e-8
    with pytest.raises(ac.InvalidProblem, match=r"view 2, hypothesis 0 sum to 1\.00000001 "):
        ac.Problem(off)
    ok = LIK.copy()
    ok[0, 0, 0] += 5e-10
    ac.Problem(ok)


def test_likelihood_wrong_dimensions() -> None:
    with pytest.raises(ac.InvalidProblem, match=r"likelihood: expected a 3-D array.*\(2, 2\)"):
        ac.Problem(np.eye(2))
    with pytest.raises(ac.InvalidProblem, match=r"likelihood.*array of numbers"):
        ac.Problem([["a", "b"]])
    with pytest.raises(ac.InvalidProblem, match=r"views disagree.*view 1 has 3"):
        ac.Problem([np.ones((1, 2)), np.full((1, 3), 1.0)])


@pytest.mark.parametrize(
    ("shape", "what"), [((0, 2, 2), "view"), ((2, 0, 2), "outcome"), ((2, 2, 0), "hypothesis")]
)
def test_empty_sets(shape: tuple[int, int, int], what: str) -> None:
    with pytest.raises(ac.InvalidProblem, match=f"the {what} set is empty"):
        ac.Problem(np.zeros(shape))


def test_empty_view_list() -> None:
    with pytest.raises(ac.InvalidProblem, match="the view set is empty"):
        ac.Problem([])


# ---------------------------------------------------------------------------------------------
# prior, costs, loss, names


def test_prior_errors() -> None:
    with pytest.raises(ac.InvalidProblem, match=r"prior: sums to 1\.1, must sum to 1 within"):
        problem(prior=[0.5, 0.6])
    with pytest.raises(ac.InvalidProblem, match=r"prior: expected shape \(2,\).*got \(3,\)"):
        problem(prior=[0.5, 0.25, 0.25])
    with pytest.raises(ac.InvalidProblem, match=r"prior\[1\] = -0.5: entries must be >= 0"):
        problem(prior=[1.5, -0.5])
    with pytest.raises(ac.InvalidProblem, match=r"prior\[0\] = nan: entries must be finite"):
        problem(prior=[np.nan, 0.5])
    with pytest.raises(ac.InvalidProblem, match=r"prior: expected a 1-D array"):
        problem(prior=[[0.5, 0.5]])


def test_cost_errors() -> None:
    with pytest.raises(ac.InvalidProblem, match=r"costs: expected shape \(3,\) or \(3, 3\)"):
        problem(costs=[1.0, 2.0])
    with pytest.raises(ac.InvalidProblem, match=r"costs: expected shape \(3, 3\).*\(3, 2\)"):
        problem(costs=np.ones((3, 2)))
    with pytest.raises(ac.InvalidProblem, match=r"costs: expected a 1-D or 2-D array"):
        problem(costs=np.ones((3, 3, 3)))
    with pytest.raises(ac.InvalidProblem, match=r"costs\[1\] = -2.0: entries must be >= 0"):
        problem(costs=[1.0, -2.0, 0.0])
    with pytest.raises(ac.InvalidProblem, match=r"costs\[2, 0\] = -1.0: entries must be >= 0"):
        problem(costs=[[0, 1, 1], [1, 0, 1], [-1, 1, 0]])
    with pytest.raises(ac.InvalidProblem, match=r"costs\[0, 1\] = inf: entries must be finite"):
        problem(costs=[[0, np.inf, 1], [1, 0, 1], [1, 1, 0]])
    with pytest.raises(ac.InvalidProblem, match=r"start_costs: expected shape \(3,\), got \(2,\)"):
        problem(costs=np.ones((3, 3)), start_costs=[1.0, 2.0])
    with pytest.raises(ac.InvalidProblem, match=r"start_costs\[2\] = -1.0: entries must be >= 0"):
        problem(costs=np.ones((3, 3)), start_costs=[1.0, 2.0, -1.0])
    with pytest.raises(ac.InvalidProblem, match=r"start_costs\[0\] = nan"):
        problem(start_costs=[np.nan, 1.0, 1.0])


def test_loss_errors() -> None:
    with pytest.raises(
        ac.InvalidProblem, match=r"loss: expected shape \(n_decisions, 2\).*\(2, 3\)"
    ):
        problem(loss=np.ones((2, 3)))
    with pytest.raises(ac.InvalidProblem, match=r"n_decisions >= 1, got \(0, 2\)"):
        problem(loss=np.ones((0, 2)))
    with pytest.raises(ac.InvalidProblem, match=r"loss: expected a 2-D array"):
        problem(loss=[0.0, 1.0])
    with pytest.raises(ac.InvalidProblem, match=r"loss\[0, 1\] = -1.0: entries must be >= 0"):
        problem(loss=[[0, -1], [1, 0]])
    with pytest.raises(ac.InvalidProblem, match=r"loss\[1, 0\] = nan"):
        problem(loss=[[0, 1], [np.nan, 0]])


def test_name_errors() -> None:
    with pytest.raises(ac.InvalidProblem, match="hypotheses: expected 2 names, got 1"):
        problem(hypotheses=["a"])
    with pytest.raises(ac.InvalidProblem, match="views: expected 3 names, got 2"):
        problem(views=["a", "b"])
    with pytest.raises(ac.InvalidProblem, match="views: duplicate name 'a'"):
        problem(views=["a", "b", "a"])
    with pytest.raises(ac.InvalidProblem, match=r"hypotheses: .*got the string 'ab'"):
        problem(hypotheses="ab")
    with pytest.raises(ac.InvalidProblem, match=r"hypotheses\[1\] = 3: names must be non-empty"):
        problem(hypotheses=["a", 3])
    with pytest.raises(ac.InvalidProblem, match=r"views\[0\] = '': names must be non-empty"):
        problem(views=["", "b", "c"])
    with pytest.raises(ac.InvalidProblem, match="decisions: expected 3 names, got 2"):
        problem(loss=np.ones((3, 2)), decisions=["a", "b"])
    with pytest.raises(ac.InvalidProblem, match="decisions: expected 2 names, got 3"):
        problem(decisions=["a", "b", "c"])


def test_n_batch_errors() -> None:
    p = problem()
    for bad in (0, -1, 2.5, True, "3"):
        with pytest.raises(ac.InvalidProblem, match=r"n_batch: expected a positive integer"):
            p.initial_belief(bad)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# update: view and outcome indices, impossible observations


@pytest.mark.parametrize(
    ("view", "message"),
    [
        (3, r"view = 3: view index out of range \(there are 3 views, valid indices 0..2\)"),
        (-1, r"view = -1: view index out of range"),
        (0.5, r"view: expected integer view indices, got 0.5"),
        (np.inf, r"view: expected integer view indices, got inf"),
        (np.nan, r"view: expected integer view indices, got nan"),
        (True, r"view: expected integer view indices, got True"),
        ("0", r"view: expected integer view indices, got '0'"),
        ([0, 1], r"view: a single belief takes one view, got shape \(2,\)"),
    ],
)
def test_update_bad_view(view: object, message: str) -> None:
    p = problem()
    with pytest.raises(ac.InvalidProblem, match=message):
        ac.update(p, p.initial_belief(), view, 0)


@pytest.mark.parametrize(
    ("outcome", "message"),
    [
        (
            2,
            r"outcome = 2: outcome index out of range \(there are 2 outcomes, valid indices 0..1\)",
        ),
        (-3, r"outcome = -3: outcome index out of range"),
        (1.5, r"outcome: expected integer outcome indices, got 1.5"),
        (
            [0, 1],
            r"outcome: expected one outcome index or an array of shape \(1,\), got shape \(2,\)",
        ),
    ],
)
def test_update_bad_outcome(outcome: object, message: str) -> None:
    p = problem()
    with pytest.raises(ac.InvalidProblem, match=message):
        ac.update(p, p.initial_belief(), 0, outcome)


def test_update_bad_batch_indices() -> None:
    p = problem()
    bb = p.initial_belief(3)
    with pytest.raises(ac.InvalidProblem, match=r"view\[1\] = 7: view index out of range"):
        ac.update(p, bb, [0, 7, 1], [0, 0, 0])
    with pytest.raises(ac.InvalidProblem, match=r"outcome\[2\] = 5: outcome index out of range"):
        ac.update(p, bb, [0, 1, 1], [0, 0, 5])
    with pytest.raises(ac.InvalidProblem, match=r"view: expected shape \(3,\) for a batch of 3"):
        ac.update(p, bb, [0, 1], 0)
    with pytest.raises(ac.InvalidProblem, match=r"outcome: .*shape \(3,\), got shape \(2,\)"):
        ac.update(p, bb, 0, [0, 1])
    with pytest.raises(ac.InvalidProblem, match=r"outcome: .*shape \(3,\), got shape \(3, 1\)"):
        ac.update(p, bb, 0, [[0], [1], [0]])


def test_impossible_observation_single() -> None:
    p = problem()
    # view 2 is noiseless: outcome 1 rules out h0; then outcome 0 at view 2 is impossible
    b = ac.update(p, p.initial_belief(), 2, 1)
    np.testing.assert_array_equal(b.probs, [0.0, 1.0])
    with pytest.raises(ac.ImpossibleObservation, match=r"outcome 0 at view 2 has probability 0"):
        ac.update(p, b, 2, 0)
    # it is an Error and a ValueError, never a NaN belief
    with pytest.raises(ac.Error):
        ac.update(p, [0.0, 1.0], 2, 0)
    with pytest.raises(ValueError, match="1 of 2"):
        ac.update(p, [0.0, 1.0], 2, 0)


def test_impossible_observation_batch_row() -> None:
    p = problem()
    bb = ac.Belief.from_probs([[0.5, 0.5], [0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(ac.ImpossibleObservation, match=r"batch row 1: outcome 0 at view 2"):
        ac.update(p, bb, [0, 2, 2], [0, 0, 0])
    with pytest.raises(ac.ImpossibleObservation, match=r"batch row 2: outcome 1 at view 2"):
        ac.update(p, bb, 2, [0, 1, 1])


# ---------------------------------------------------------------------------------------------
# beliefs


@pytest.mark.parametrize(
    "func",
    [
        lambda p, b: ac.information_gain(p, b),
        lambda p, b: ac.expected_loss(p, b),
        lambda p, b: ac.expected_loss_after(p, b),
        lambda p, b: ac.decide(p, b),
        lambda p, b: ac.version_space(p, b),
        lambda p, b: ac.update(p, b, 0, 0),
    ],
    ids=[
        "information_gain",
        "expected_loss",
        "expected_loss_after",
        "decide",
        "version_space",
        "update",
    ],
)
def test_bad_belief_arrays_everywhere(func) -> None:  # type: ignore[no-untyped-def]
    p = problem()
    cases = [
        ([0.2, 0.3, 0.5], r"belief: expected the last axis to have 2 hypotheses, got shape \(3,\)"),
        ([0.5, np.nan], r"belief\[1\] = nan: entries must be finite"),
        ([np.inf, 0.0], r"belief\[0\] = inf: entries must be finite"),
        ([1.5, -0.5], r"belief\[1\] = -0.5: entries must be >= 0"),
        ([0.5, 0.6], r"belief: probabilities sum to 1\.1, must sum to 1 within 1e-06"),
        ([[0.5, 0.5], [0.7, 0.7]], r"belief\[1\]: probabilities sum to 1\.4"),
        ([[[0.5, 0.5]]], r"belief: expected a 1-D or 2-D array"),
        (["a", "b"], r"belief: expected an array of numbers"),
        (ac.Belief.from_probs([0.2, 0.3, 0.5]), r"belief: has 3 hypotheses, the problem has 2"),
    ]
    for bad, message in cases:
        with pytest.raises(ac.InvalidProblem, match=message):
            func(p, bad)


def test_bad_belief_constructors() -> None:
    with pytest.raises(ac.InvalidProblem, match=r"probs: probabilities sum to 1\.1"):
        ac.Belief.from_probs([0.5, 0.6])
    with pytest.raises(ac.InvalidProblem, match=r"probs\[1\]: probabilities sum to 1\.1"):
        ac.Belief.from_probs([[0.5, 0.5], [0.5, 0.6]])
    with pytest.raises(ac.InvalidProblem, match="probs: the hypothesis set is empty"):
        ac.Belief.from_probs(np.zeros((2, 0)))
    with pytest.raises(ac.InvalidProblem, match=r"probs\[0, 1\] = -0.1"):
        ac.Belief.from_probs([[1.1, -0.1]])
    with pytest.raises(ac.InvalidProblem, match=r"log_probs\[1\] = nan: must be finite or -inf"):
        ac.Belief([0.0, np.nan])
    with pytest.raises(ac.InvalidProblem, match=r"log_probs\[0, 0\] = inf"):
        ac.Belief([[np.inf, 0.0]])
    with pytest.raises(ac.InvalidProblem, match="log_probs: row 1 rules out every hypothesis"):
        ac.Belief([[0.0, 0.0], [-np.inf, -np.inf]])
    with pytest.raises(ac.InvalidProblem, match="log_probs: the hypothesis set is empty"):
        ac.Belief(np.zeros(0))
    with pytest.raises(ac.InvalidProblem, match="log_probs: expected a 1-D or 2-D array"):
        ac.Belief(np.zeros((1, 1, 1)))
    with pytest.raises(ac.InvalidProblem, match="belief: the hypothesis set is empty"):
        ac.entropy(np.zeros(0))
    with pytest.raises(ac.InvalidProblem, match=r"belief\[0\] = -0.5"):
        ac.entropy([-0.5, 1.5])


def test_messages_name_plain_values() -> None:
    """Values in messages read as numbers (``-0.5``), not as ``np.float64(-0.5)``."""
    with pytest.raises(ac.InvalidProblem) as info:
        problem(prior=[1.5, -0.5])
    assert "np.float64" not in str(info.value)
    assert re.search(r"= -0\.5\b", str(info.value))


def test_step_and_path_cost_errors() -> None:
    p = problem(costs=np.ones((3, 3)))
    with pytest.raises(ac.InvalidProblem, match=r"current = 3: view index out of range"):
        p.step_cost(3, 0)
    with pytest.raises(ac.InvalidProblem, match=r"current\[1\] = -2: view index out of range"):
        p.step_cost([-1, -2], [0, 0])
    with pytest.raises(ac.InvalidProblem, match=r"current: expected integer view indices"):
        p.step_cost(0.5, 0)
    with pytest.raises(ac.InvalidProblem, match=r"view = 3: view index out of range"):
        p.step_cost(0, 3)
    with pytest.raises(ac.InvalidProblem, match=r"views\[2\] = 5: view index out of range"):
        p.path_cost([0, 1, 5])


# ---------------------------------------------------------------------------------------------
# the error contract under hostile arguments (issue 16): only activeclass errors, never a numpy
# or Python exception, and nothing silently accepted


def test_names_that_are_not_a_sequence() -> None:
    with pytest.raises(
        ac.InvalidProblem, match=r"hypotheses: expected a sequence of 2 names, got 5"
    ):
        problem(hypotheses=5)


@pytest.mark.parametrize(
    ("like", "match"),
    [
        (
            LIK.astype(complex),
            r"likelihood: expected an array of real numbers, got dtype complex128",
        ),
        (
            [*LIK.tolist(), [[1j, 0], [0, 1]]],
            r"likelihood\[3\]: expected real numbers, got complex",
        ),
        (np.ma.masked_array(LIK, mask=LIK < 0.15), r"likelihood: a masked array is not accepted"),
        (LIK.astype(object), r"likelihood: expected an array of real numbers, got dtype object"),
    ],
)
def test_complex_masked_and_object_arrays_are_refused(like: object, match: str) -> None:
    with pytest.raises(ac.InvalidProblem, match=match):
        ac.Problem(like)  # type: ignore[arg-type]
    with pytest.raises(ac.InvalidProblem, match="prior: a masked array"):
        problem(prior=np.ma.masked_array([0.5, 0.5], mask=[True, False]))


@pytest.mark.parametrize("value", ["false", "true", 0, 1, None, "no"])
def test_allow_revisit_must_be_a_bool(value: object) -> None:
    with pytest.raises(
        ac.InvalidProblem,
        match=rf"allow_revisit = {re.escape(repr(value))}: expected True or False",
    ):
        problem(allow_revisit=value)
    assert problem(allow_revisit=np.True_).allow_revisit is True


def test_huge_numbers_are_invalid_problems_not_overflow() -> None:
    with pytest.raises(ac.InvalidProblem, match=r"prior: a number is too large for a float64"):
        problem(prior=[10**400, 0])
    with pytest.raises(ac.InvalidProblem, match=r"prior\[0\] = inf: entries must be finite"):
        problem(prior=[1e400, 0])


def test_huge_indices_are_reported_as_given() -> None:
    p = problem()
    with pytest.raises(ac.InvalidProblem, match=r"outcome = 1e\+300: outcome index out of range"):
        ac.update(p, p.initial_belief(), 0, 1e300)
    with pytest.raises(ac.InvalidProblem, match=r"view = 9223372036854775808: view index out"):
        ac.update(p, p.initial_belief(), np.uint64(2**63), 0)
    with pytest.raises(ac.InvalidProblem, match=r"current = 1e\+300: view index out of range"):
        p.step_cost(1e300, 0)


def test_step_cost_shapes_that_do_not_broadcast() -> None:
    with pytest.raises(ac.InvalidProblem, match=r"current, view: shapes \(2,\) and \(3,\) do not"):
        problem().step_cost([0, 1], [0, 0, 0])


def test_size_limits_are_limit_exceeded_with_the_limit_named(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from activeclass import _validation

    p = problem()
    with pytest.raises(
        ac.LimitExceeded, match=r"n_batch = 10{30}: .*MAX_BATCH_ELEMENTS = 2147483648"
    ):
        p.initial_belief(10**30)
    r = problem(allow_revisit=True)
    with pytest.raises(
        ac.LimitExceeded, match=r"table rows is beyond the limit MAX_EVALUATION_ROWS"
    ):
        ac.evaluate(r, "random", max_views=10**12, n_episodes=2)
    monkeypatch.setattr(_validation, "MAX_BATCH_ELEMENTS", 1000)  # 20 x 100 x 3 outcomes drawn
    with pytest.raises(ac.LimitExceeded, match=r"= 6000 drawn outcomes is beyond the limit"):
        ac.evaluate(r, "random", max_views=100, n_episodes=20, random_orderings=0)


def test_limits_are_overridable(monkeypatch: pytest.MonkeyPatch) -> None:
    from activeclass import _validation

    monkeypatch.setattr(_validation, "MAX_EVALUATION_ROWS", 10)
    with pytest.raises(ac.LimitExceeded, match="MAX_EVALUATION_ROWS = 10 "):
        ac.evaluate(problem(), "ig-adaptive", max_views=3, n_episodes=5)
    monkeypatch.setattr(_validation, "MAX_EVALUATION_ROWS", 100)
    assert len(ac.evaluate(problem(), "ig-adaptive", max_views=3, n_episodes=5)) <= 100


def test_evaluate_with_more_views_than_the_problem_is_fine() -> None:
    df = ac.evaluate(problem(), "ig-adaptive", max_views=2**63, n_episodes=2)
    assert df["step"].max() <= 3


def test_echo_cuts_long_values_and_survives_a_failing_repr():
    from activeclass.errors import MAX_ECHO_CHARS, echo

    assert echo("abc") == "'abc'"
    long = echo("x" * 10_000)
    assert len(long) <= MAX_ECHO_CHARS + 30 and long.endswith("... (10002 characters)")

    class Bad:
        def __repr__(self):
            raise RuntimeError("no")

    assert echo(Bad()) == "<Bad (repr raised RuntimeError)>"


def test_the_command_line_cuts_an_overlong_error_line():
    from activeclass.cli.app import MAX_ERROR_LINE, one_line

    assert one_line("short") == "short"
    cut = one_line("y" * 10**6)
    assert len(cut) <= MAX_ERROR_LINE and cut.endswith("... (1000000 characters)")
