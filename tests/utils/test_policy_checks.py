"""check_policy: every registered policy passes, deliberately broken policies are caught."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass import policies
from activeclass.policies import Policy
from activeclass.utils import (
    POLICY_CHECKS,
    ConformanceError,
    check_policy,
    check_policy_batched_equals_single,
    check_policy_grouping_independent,
    check_policy_output,
    check_policy_returns_available,
    check_policy_seeded,
    parametrize_with_checks,
)


def _noisy(seed: int = 2, m: int = 4, n: int = 3, o: int = 3, **kw) -> ac.Problem:
    rng = np.random.default_rng(seed)
    lik = rng.dirichlet(np.full(o, 0.7), size=(m, n)).transpose(0, 2, 1)
    return ac.Problem(lik, **kw)


def _line_costs(m: int) -> np.ndarray:
    pos = np.arange(float(m))
    return np.abs(pos[:, None] - pos[None]) + 0.5


# Problems every registered policy is checked on: noisy, revisits, a travel matrix, and a
# noiseless one (where gbs and ec2 stop before the views run out).
PROBLEMS = {
    "noisy": lambda: _noisy(),
    "revisit": lambda: _noisy(seed=3, allow_revisit=True),
    "travel": lambda: _noisy(seed=4, costs=_line_costs(4), prior=[0.5, 0.3, 0.2]),
    "noiseless": lambda: ac.Problem(
        np.stack(
            [1 - (b := np.array([[0, 1, 1], [1, 0, 1], [0, 0, 1], [1, 1, 0]])), b], axis=1
        ).astype(float)
    ),
}


def _feature_problem(continuous: bool) -> ac.Problem:
    from activeclass.models import Categorical, FeatureModel, Gaussian

    second = (
        Gaussian(mean=[1.0, 1.6], std=[0.3, 0.5])
        if continuous
        else Categorical([[0.7, 0.3], [0.1, 0.9]])
    )
    model = FeatureModel(
        [Categorical([[0.2, 0.8], [0.6, 0.4]]), second],
        visibility=[[[1, 1], [0, 0]], [[0, 0], [1, 0.4]], [[1, 1], [1, 1]]],
    )
    return ac.Problem(model)


PROBLEMS["features"] = lambda: _feature_problem(continuous=False)
PROBLEMS["features-continuous"] = lambda: _feature_problem(continuous=True)

# (problem, policy) pairs the policy declares it cannot run on (supports gives a reason): gbs
# and ec2 need a tabular problem; exact lookahead enumerates outcomes. Every other pair must
# say None and pass every check.
REFUSES = {
    ("features", "gbs"),
    ("features", "ec2"),
    ("features-continuous", "gbs"),
    ("features-continuous", "ec2"),
    ("features-continuous", "lookahead-2"),
}
# Contract breaches the checker found and that are not fixed yet (strict: an xpass fails).
# (path-rh on the continuous features once read ctx.u; it now seeds from its history.)
BREACHES: dict[tuple[str, str], str] = {}


def _registered() -> list[str]:
    # the experiments' own specs too (sweep, ig-first-then-random, ig-cost-aware), imported
    # here so the list does not depend on which test module was collected first
    import activeclass.experiments.multiview.policies  # noqa: F401

    # the patterns' placeholders stand for one concrete name each
    concrete = {
        "lookahead-<depth>": "lookahead-2",
        "lookahead-<depth>-s<samples>": "lookahead-2-s8",
    }
    names = [concrete.get(n, n) for n in policies.available()]
    return names


def _make(name: str, problem: ac.Problem) -> Policy:
    if name == "sorted":  # the only built-in factory that needs an argument
        return policies.make(name, key=np.linspace(0.0, 1.0, problem.n_views))
    # fewer Monte Carlo samples where a set objective is estimated (continuous models): the
    # contract does not depend on the estimate's accuracy, and the test takes seconds
    if name == "ig-nonadaptive":
        return policies.make(name, n_samples=64)
    if name == "path-rh":
        return policies.make(name, n_samples=16)
    return policies.make(name)


def test_the_parametrization_covers_the_registry() -> None:
    # the batched = reference test once hard-coded five policies; this one cannot miss any
    names = set(_registered())
    assert {"sorted", "gbs", "ec2", "path-rh", "random", "lookahead-2"} <= names


@pytest.mark.parametrize("problem_name", sorted(PROBLEMS))
@pytest.mark.parametrize("name", _registered())
def test_every_registered_policy_conforms(
    name: str, problem_name: str, request: pytest.FixtureRequest
) -> None:
    problem = PROBLEMS[problem_name]()
    n_views = 4 if problem.allow_revisit else None
    policy = _make(name, problem)
    reason = policy.supports(problem)
    if (problem_name, name) in REFUSES:
        # the declared refusal: every other check is skipped with the reason ...
        assert isinstance(reason, str) and reason
        report = check_policy(policy, problem, n_episodes=6, max_views=n_views)
        assert report.skipped[0] == (
            "check_policy_supports",
            f"policy {name!r} does not support this problem: {reason}",
        )
        assert {c for c, _ in report.skipped} == {c.__name__ for c in POLICY_CHECKS}
        # ... and it is genuine: run anyway, the policy refuses the problem itself
        with pytest.raises(ConformanceError, match=rf"policy '{name}' raised (in reset|at step 0)"):
            check_policy_output.__wrapped__(policy, problem, n_episodes=6, max_views=n_views)
        return
    assert reason is None, reason
    if (problem_name, name) in BREACHES:
        request.applymarker(pytest.mark.xfail(strict=True, reason=BREACHES[problem_name, name]))
    report = check_policy(policy, problem, n_episodes=6, max_views=n_views)
    assert report.passed == tuple(c.__name__ for c in POLICY_CHECKS)


@pytest.mark.parametrize(
    "policy",
    [
        policies.EC2(mode="sampled", n_samples=64),
        policies.PathRecedingHorizon(max_tuples=2, n_samples=64),
    ],
    ids=["ec2-sampled", "path-rh-monte-carlo"],
)
def test_monte_carlo_planners_are_deterministic_functions_of_their_history(policy: Policy) -> None:
    # both once seeded their estimate from ctx.u while declaring stochastic = False
    report = check_policy(policy, _noisy(), n_episodes=6)
    assert report.passed == tuple(c.__name__ for c in POLICY_CHECKS)


def test_checks_run_alone_and_the_report_names_what_was_skipped() -> None:
    p = _noisy()
    for check in POLICY_CHECKS:
        assert check(policies.make("ig-adaptive"), p, n_episodes=4) == ()
    skipped = check_policy_batched_equals_single(policies.Random(), p, n_episodes=4)
    assert skipped and "stochastic" in skipped[0][1]
    assert "random: 6 checks passed" in str(check_policy("random", p, n_episodes=4))


# -- deliberately broken policies ----------------------------------------------------------


class TakesTakenViews(Policy):
    """Always view 0, taken or not."""

    name = "takes-taken"

    def select_batch(self, problem, belief, ctx):
        return np.zeros(ctx.n_batch, dtype=np.intp)


class DependsOnTheBatch(Policy):
    """Greedy IG on the batch's mean belief: a row's choice depends on the other rows."""

    name = "batch-mean"

    def select_batch(self, problem, belief, ctx):
        mean = belief.probs.mean(axis=0, keepdims=True)
        ig = np.repeat(ac.information_gain(problem, mean), ctx.n_batch, axis=0)
        return policies.argmax_available(ig, ctx.available)


class RowPosition(Policy):
    """The k-th available view for row k: right alone (row 0), wrong in a batch."""

    name = "row-position"

    def select_batch(self, problem, belief, ctx):
        rank = np.cumsum(ctx.available, axis=1) - 1
        k = np.arange(ctx.n_batch) % np.maximum(ctx.available.sum(axis=1), 1)
        hit = ctx.available & (rank == k[:, None])
        out = np.argmax(hit, axis=1).astype(np.intp)
        out[~ctx.available.any(axis=1)] = -1
        return out


class Stateful(Policy):
    """Counts its calls: the first available view on even calls, the last on odd ones."""

    name = "stateful"

    def __init__(self) -> None:
        self.calls = 0

    def select_batch(self, problem, belief, ctx):
        self.calls += 1
        score = np.arange(problem.n_views, dtype=float)
        score = -score if self.calls % 2 else score
        return policies.argmax_available(np.broadcast_to(score, ctx.available.shape), ctx.available)


class HiddenRandomness(Policy):
    """Reads ctx.u but says it is not stochastic."""

    name = "hidden-u"

    def select_batch(self, problem, belief, ctx):
        return policies.Random().select_batch(problem, belief, ctx)


class IgnoresItsSeed(Policy):
    """Plans in reset from something other than the generator it is given: here the number
    of resets so far (as a fresh unseeded generator would, but deterministically)."""

    name = "ignores-seed"

    def __init__(self) -> None:
        self.resets = 0

    def reset(self, problem, *, rng):
        self.resets += 1
        order = np.arange(problem.n_views)
        self.order = order if self.resets % 2 else order[::-1]

    def select_batch(self, problem, belief, ctx):
        score = np.broadcast_to(-np.argsort(self.order).astype(float), ctx.available.shape)
        return policies.argmax_available(score, ctx.available)


class StopsAtOnce(Policy):
    """Returns -1 at every step without declaring may_stop."""

    name = "stops"

    def select_batch(self, problem, belief, ctx):
        return np.full(ctx.n_batch, -1, dtype=np.intp)


class MutatesTheContext(Policy):
    name = "mutates"

    def select_batch(self, problem, belief, ctx):
        out = policies.argmax_available(np.zeros(ctx.available.shape), ctx.available)
        ctx.available[:, :] = False
        return out


class WrongShape(Policy):
    name = "wrong-shape"

    def select_batch(self, problem, belief, ctx):
        return np.zeros((ctx.n_batch, 1), dtype=np.intp)


class FloatViews(Policy):
    name = "float-views"

    def select_batch(self, problem, belief, ctx):
        return np.zeros(ctx.n_batch)


@pytest.mark.parametrize(
    ("policy", "check", "match"),
    [
        (
            TakesTakenViews(),
            check_policy_returns_available,
            # a real repeat is the counterexample, not the masked row with nothing available
            r"check_policy_returns_available: policy 'takes-taken' chose view 0, which it took "
            r"already, for episode 0 at step 1 \(views taken \[0\], belief \[",
        ),
        (
            StopsAtOnce(),
            check_policy_returns_available,
            r"returned -1 \(stop\) while views are available.*may_stop",
        ),
        (
            DependsOnTheBatch(),
            check_policy_batched_equals_single,
            r"check_policy_batched_equals_single: policy 'batch-mean' chose view \d in a batch "
            r"of \d+ but \d for the episode alone",
        ),
        (RowPosition(), check_policy_batched_equals_single, "for the episode alone"),
        (RowPosition(), check_policy_grouping_independent, "reordered and split"),
        (Stateful(), check_policy_grouping_independent, "reordered and split"),
        (HiddenRandomness(), check_policy_seeded, r"with other uniform numbers ctx\.u"),
        (IgnoresItsSeed(), check_policy_seeded, "with the same seed"),
        (MutatesTheContext(), check_policy_output, r"changed ctx\.available at step 0"),
        (WrongShape(), check_policy_output, r"returned shape \(\d+, 1\) at step 0"),
        (FloatViews(), check_policy_output, "expected integers"),
    ],
    ids=lambda v: getattr(v, "name", getattr(v, "__name__", "")),
)
def test_broken_policies_are_caught(policy: Policy, check, match: str) -> None:
    p = _noisy(m=5, n=4)
    with pytest.raises(ConformanceError, match=match) as err:
        check(policy, p, n_episodes=8)
    assert err.value.check == check.__name__
    assert isinstance(err.value, ac.Error) and isinstance(err.value, AssertionError)
    # check_policy stops at the same rule (or an earlier one)
    with pytest.raises(ConformanceError):
        check_policy(policy, p, n_episodes=8)


def test_the_counterexample_is_in_the_details() -> None:
    p = _noisy(m=5, n=4)
    with pytest.raises(ConformanceError) as err:
        check_policy_returns_available(TakesTakenViews(), p, n_episodes=4)
    d = err.value.details
    assert d["view"] == 0 and d["where"] == "step 1" and d["belief"].shape == (4,)
    assert not d["available"][0] and d["history"][0] == 0  # the view it takes again


def test_may_stop_lets_a_policy_stop_early() -> None:
    p = _noisy()
    stopper = StopsAtOnce()
    stopper.may_stop = True
    assert check_policy_returns_available(stopper, p, n_episodes=4) == ()
    # a fixed order that leaves views out declares it after reset; a full order does not
    part, full = policies.FixedOrder([2, 0]), policies.FixedOrder()
    part.reset(p, rng=np.random.default_rng(0))
    full.reset(p, rng=np.random.default_rng(0))
    assert part.may_stop and not full.may_stop
    assert policies.make("gbs").may_stop and not policies.make("gbs", stop_when_done=False).may_stop


def test_bad_arguments_are_clear_errors() -> None:
    p = _noisy()
    with pytest.raises(ac.InvalidArgument, match="n_episodes"):
        check_policy("fixed", p, n_episodes=0)
    with pytest.raises(ac.InvalidArgument, match=r"problem: expected an activeclass\.Problem"):
        check_policy("fixed", "not a problem")  # type: ignore[arg-type]
    with pytest.raises(ac.InvalidArgument, match="unknown policy"):
        check_policy("no-such-policy", p)
    with pytest.raises(ac.InvalidArgument, match="needs a problem"):
        parametrize_with_checks([policies.Random()])


@parametrize_with_checks(
    [(policies.make("ig-adaptive"), _noisy()), (policies.FixedOrder([1, 0]), _noisy())]
)
def test_parametrize_with_checks_gives_one_test_per_check(subject, check) -> None:
    check(subject)


def test_a_policy_written_with_select_only_conforms() -> None:
    # a policy overriding only select (the base class loops) passes the batched checks
    class OnlySelect(Policy):
        name = "only-select"

        def select(self, problem, belief, history, *, available=None):
            ig = ac.information_gain(problem, belief)
            return int(policies.argmax_available(ig[None], np.asarray(available)[None])[0])

    assert check_policy(OnlySelect(), _noisy(), n_episodes=4).passed


def test_an_unavailable_view_that_is_no_repeat_is_still_caught():
    # a policy that only errs on the masked states (it ignores ctx.available but never repeats)
    class IgnoresMask(Policy):
        name = "ignores-mask"

        def select_batch(self, problem, belief, ctx):
            taken = np.zeros(ctx.available.shape, dtype=bool)
            for i, views in enumerate(ctx.views):
                taken[i, views[views >= 0]] = True
            return np.argmax(~taken, axis=1).astype(np.intp)

    p = ac.Problem(np.full((3, 2, 2), 0.5))
    with pytest.raises(ac.ConformanceError, match=r"which is not available, for .*\(masked\)"):
        check_policy_returns_available(IgnoresMask(), p)


def test_the_supports_hook_is_checked() -> None:
    from activeclass.utils import check_policy_supports

    class Gain(Policy):
        name = "gain"

        def select_batch(self, problem, belief, ctx):
            return ac.policies.argmax_available(ac.information_gain(problem, belief), ctx.available)

    class Wavering(Gain):
        answers = iter([None, "changed its mind"])

        def supports(self, problem):
            return next(self.answers)

    class NotAString(Gain):
        def supports(self, problem):
            return 42

    class Raises(Gain):
        def supports(self, problem):
            raise ac.InvalidProblem("looked at the wrong thing")

    p = _noisy()
    assert check_policy_supports(Gain(), p) == ()  # the default: every problem
    for pol, match in [
        (Wavering(), "answered None, then 'changed its mind'"),
        (NotAString(), "must return None or a reason"),
        (Raises(), r"supports\(problem\) raised: looked at the wrong thing"),
    ]:
        with pytest.raises(ConformanceError, match=match):
            check_policy(pol, p, n_episodes=4)

    class NeedsFive(Gain):
        def supports(self, problem):
            return None if problem.n_views >= 5 else "needs five views"

    report = check_policy(NeedsFive(), p, n_episodes=4)
    assert report.skipped[0] == (
        "check_policy_supports",
        "policy 'gain' does not support this problem: needs five views",
    )
    assert len(report.skipped) == len(POLICY_CHECKS)
