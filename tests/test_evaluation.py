"""evaluate(): the tidy table, seeds, common random numbers, replay, metrics, the fast path."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import activeclass as ac
from activeclass.evaluation import COLUMNS


def _problem(m: int = 6, n: int = 4, o: int = 3, seed: int = 2, **kw) -> ac.Problem:
    rng = np.random.default_rng(seed)
    lik = rng.dirichlet(np.full(o, 0.7), size=(m, n)).transpose(0, 2, 1)
    return ac.Problem(lik, **kw)


ALL = [
    "random",
    "fixed",
    "ig-adaptive",
    "ig-nonadaptive",
    "expected-loss",
    "lookahead-2",
    "cost-aware",
    "path-rh",
]


def test_every_policy_runs_through_evaluate_and_the_table_is_tidy():
    p = _problem()
    df = ac.evaluate(p, ALL, max_views=3, n_episodes=8, rng=0)
    assert tuple(df.columns) == COLUMNS
    assert set(df.policy) == set(ALL)
    per = df.groupby("policy").episode.nunique()
    assert per["random"] == 100 and per["ig-adaptive"] == 8
    assert (df.groupby(["policy", "episode"]).step.apply(list).map(len) == 4).all()
    first = df[df.step == 0]
    assert (first.view == -1).all() and (first.cost == 0).all()
    assert df.attrs["hypotheses"] == list(p.hypotheses)


def test_same_seed_same_table_different_seed_different_table():
    p = _problem()
    a = ac.evaluate(p, ["random", "ig-adaptive"], max_views=4, n_episodes=10, rng=5)
    b = ac.evaluate(p, ["random", "ig-adaptive"], max_views=4, n_episodes=10, rng=5)
    c = ac.evaluate(p, ["random", "ig-adaptive"], max_views=4, n_episodes=10, rng=6)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert not a.equals(c)


@pytest.mark.parametrize("revisit", [False, True])
def test_batched_path_equals_looping_simulate(revisit):
    p = _problem(allow_revisit=revisit)
    pols = ["random", "ig-adaptive", "ig-nonadaptive", "lookahead-2", "cost-aware"]
    fast = ac.evaluate(p, pols, max_views=5, n_episodes=12, rng=3, random_orderings=15)
    slow = ac.evaluate(
        p, pols, max_views=5, n_episodes=12, rng=3, random_orderings=15, batched=False
    )
    pd.testing.assert_frame_equal(fast, slow, check_exact=True)


def test_batch_size_does_not_change_results():
    p = _problem()
    a = ac.evaluate(p, ["random", "ig-adaptive"], max_views=4, n_episodes=30, rng=1)
    b = ac.evaluate(p, ["random", "ig-adaptive"], max_views=4, n_episodes=30, rng=1, batch_size=7)
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_policies_face_the_same_worlds():
    p = _problem()
    df = ac.evaluate(p, ["fixed", "ig-adaptive"], max_views=6, n_episodes=10, rng=9)
    truth = df[df.step == 0].pivot(index="episode", columns="policy", values="hypothesis")
    assert (truth["fixed"] == truth["ig-adaptive"]).all()
    # after all six views both have seen the same outcomes, so the same belief and decision
    last = df[df.step == 6].pivot(index="episode", columns="policy", values="expected_loss")
    np.testing.assert_allclose(last["fixed"], last["ig-adaptive"], atol=1e-12)


def test_truths_drawn_from_the_prior_and_given_hypotheses_are_cycled():
    p = _problem(prior=[0.7, 0.1, 0.1, 0.1])
    df = ac.evaluate(p, "fixed", max_views=1, n_episodes=2000, rng=0)
    freq = df[df.step == 0].hypothesis.value_counts(normalize=True)
    assert freq[0] == pytest.approx(0.7, abs=0.03)
    df = ac.evaluate(p, "fixed", max_views=1, n_episodes=5, hypotheses=["h1", "h3"])
    assert df[df.step == 0].hypothesis.tolist() == [1, 3, 1, 3, 1]


def test_replay_and_metrics():
    p = _problem()
    obs = np.array([[0, 1, 2, 0, 1, 2], [2, 2, 1, 1, 0, 0]])
    pixels = np.array([[1.0, 2, 3, 4, 5, 6], [10, 20, 30, 40, 50, 60]])
    df = ac.evaluate(
        p,
        ["fixed", "random"],
        max_views=3,
        hypotheses=[0, 3],
        observations=obs,
        metrics={"pixels": pixels},
        random_orderings=10,
    )
    fixed = df[df.policy == "fixed"]
    assert fixed.episode.nunique() == 2
    inst1 = fixed[fixed.instance == 1]
    assert inst1.outcome.tolist() == [-1, 2, 2, 1]
    assert inst1.pixels.tolist() == [0, 10, 30, 60]
    assert (inst1.hypothesis == 3).all()
    rnd = df[df.policy == "random"]
    assert rnd.episode.nunique() == 10 and set(rnd.instance) == {0, 1}
    for _, g in rnd.groupby("episode"):
        i = g.instance.iloc[0]
        views = g.view.to_numpy()[1:]
        np.testing.assert_array_equal(g.outcome.to_numpy()[1:], obs[i, views])
        np.testing.assert_allclose(g.pixels.to_numpy()[1:], np.cumsum(pixels[i, views]))


def test_sampled_metrics_are_indexed_by_true_hypothesis():
    p = _problem()
    per_h = np.arange(4)[:, None] * np.ones((1, 6))
    df = ac.evaluate(p, "fixed", max_views=2, n_episodes=20, metrics={"score": per_h})
    last = df[df.step == 2]
    np.testing.assert_allclose(last.score, 2 * last.hypothesis)


def test_correct_follows_the_loss_for_grouped_decisions():
    # four hypotheses = 2 classes x 2 poses; decisions are classes
    lik = np.full((2, 2, 4), 0.5)
    lik[0] = [[1, 1, 0, 0], [0, 0, 1, 1]]
    loss = np.array([[0, 0, 1, 1], [1, 1, 0, 0]], dtype=float)
    p = ac.Problem(lik, loss=loss)
    df = ac.evaluate(p, "ig-adaptive", max_views=1, n_episodes=20)
    last = df[df.step == 1]
    assert last.correct.all() and (last.loss == 0).all()
    assert set(last.decision) <= {0, 1}


def test_evaluate_errors():
    p = _problem()
    with pytest.raises(ac.InvalidArgument, match="unique"):
        ac.evaluate(p, ["random", "random"], max_views=1)
    with pytest.raises(ac.InvalidArgument, match="at least one policy"):
        ac.evaluate(p, [], max_views=1)
    with pytest.raises(ac.InvalidProblem, match="hypotheses: required"):
        ac.evaluate(p, "fixed", max_views=1, observations=np.zeros((2, 6), dtype=int))
    with pytest.raises(ac.InvalidProblem, match="2 given for 3"):
        ac.evaluate(
            p, "fixed", max_views=1, observations=np.zeros((3, 6), dtype=int), hypotheses=[0, 1]
        )
    with pytest.raises(ac.InvalidProblem, match=r"expected shape \(n_instances, 6"):
        ac.evaluate(
            p, "fixed", max_views=1, observations=np.zeros((3, 5), dtype=int), hypotheses=[0, 1, 2]
        )
    with pytest.raises(ac.InvalidProblem, match=r"metrics\['x'\]"):
        ac.evaluate(p, "fixed", max_views=1, metrics={"x": np.zeros((2, 6))})
    with pytest.raises(ac.InvalidArgument, match="clashes"):
        ac.evaluate(p, "fixed", max_views=1, metrics={"cost": np.zeros((4, 6))})
    with pytest.raises(ac.InvalidProblem, match="unknown hypothesis name"):
        ac.evaluate(p, "fixed", max_views=1, hypotheses=["nope"])
    with pytest.raises(ac.InvalidArgument, match="n_episodes") as err:
        ac.evaluate(p, "fixed", max_views=1, n_episodes=0)
    assert not isinstance(err.value, ac.InvalidProblem)  # an option, not the problem


def test_metric_values_count_once_per_view_with_revisits():
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 2), allow_revisit=True)
    df = ac.evaluate(
        p,
        ac.policies.FixedOrder([0, 0, 1]),
        max_views=3,
        n_episodes=2,
        metrics={"px": np.array([[1.0, 10.0], [1.0, 10.0]])},
    )
    slow = ac.evaluate(
        p,
        ac.policies.FixedOrder([0, 0, 1]),
        max_views=3,
        n_episodes=2,
        metrics={"px": np.array([[1.0, 10.0], [1.0, 10.0]])},
        batched=False,
    )
    assert df[df.episode == 0].px.tolist() == [0, 1, 1, 11]
    assert df.px.tolist() == slow.px.tolist()


def test_bad_run_settings_get_clear_errors():
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 3), prior=[1.0, 0.0])
    option, data = ac.InvalidArgument, ac.InvalidProblem
    for kw, match, error in [
        ({"rng": -1}, "rng", option),
        ({"rng": "a"}, "rng", option),
        ({"rng": 1.5}, "rng", option),
        ({"rng": np.random.RandomState(0)}, "rng", option),
        ({"batch_size": 0}, "batch_size", option),
        ({"hypotheses": []}, "at least one", data),
        ({"random_orderings": -5}, "random_orderings", option),
        ({"metrics": [1]}, "mapping", option),
        ({"hypotheses": [1]}, "prior 0", data),
    ]:
        with pytest.raises(error, match=match) as err:
            ac.evaluate(p, "random", max_views=1, **kw)
        assert error is data or not isinstance(err.value, data), kw
    with pytest.raises(ac.InvalidArgument, match="policies"):
        ac.evaluate(p, None, max_views=1)


def _registered_policies(m: int) -> list[ac.policies.Policy]:
    # the patterns' placeholders stand for one concrete name each
    concrete = {
        "lookahead-<depth>": "lookahead-2",
        "lookahead-<depth>-s<samples>": "lookahead-2-s8",
    }
    names = [concrete.get(n, n) for n in ac.policies.available()]
    key = {"sorted": {"key": np.linspace(0.0, 1.0, m)}}
    return [ac.policies.make(n, **key.get(n, {})) for n in names]


@pytest.mark.parametrize("revisit", [False, True])
def test_batched_path_equals_looping_simulate_for_every_registered_policy(revisit):
    # the registry, not a hand-kept list: a newly registered policy is held to the same rule
    p = _problem(m=4, n=3, allow_revisit=revisit)
    pols = _registered_policies(p.n_views)
    assert {"sorted", "gbs", "ec2"} <= {q.name for q in pols}
    kw = dict(max_views=4, n_episodes=6, rng=5, random_orderings=7)
    fast = ac.evaluate(p, pols, **kw)
    slow = ac.evaluate(p, _registered_policies(p.n_views), batched=False, **kw)
    pd.testing.assert_frame_equal(fast, slow, check_exact=True)


def test_unsupported_policies_are_refused_with_their_reason_before_any_episode():
    from activeclass.models import Categorical, FeatureModel, Gaussian

    continuous = ac.Problem(
        FeatureModel(
            [Categorical([[0.7, 0.3], [0.2, 0.8]]), Gaussian(mean=[0.0, 1.0], std=[1.0, 1.0])],
            views=[[0], [1], [0, 1]],
        )
    )
    for name, match in [
        ("lookahead-2", r"'lookahead-2' cannot run on this problem: lookahead-2 enumerates"),
        ("ec2", r"'ec2' cannot run on this problem: ec2 needs a tabular model"),
        ("gbs", "gbs needs a tabular model"),
    ]:
        with pytest.raises(ac.InvalidArgument, match=match):
            ac.evaluate(continuous, ["random", name], max_views=2, n_episodes=2)
    # the sampled lookahead draws continuous outcomes from the model: it runs
    df = ac.evaluate(continuous, "lookahead-1-s4", max_views=2, n_episodes=4, rng=1)
    assert set(df.policy) == {"lookahead-1-s4"} and df.step.max() == 2

    class Picky(ac.policies.Policy):
        name = "picky"
        calls = 0

        def supports(self, problem):
            return None if problem.n_views > 3 else "needs more than three views"

        def select_batch(self, problem, belief, ctx):
            Picky.calls += 1
            return ac.policies.argmax_available(np.zeros(ctx.available.shape), ctx.available)

    with pytest.raises(ac.InvalidArgument, match=r"'picky' cannot run.*more than three views"):
        ac.evaluate(continuous, Picky(), max_views=1, n_episodes=1)
    assert Picky.calls == 0


# -- user code in the harness (issue 24, item 1) ------------------------------------------------


class _Returns(ac.policies.Policy):
    """A user policy returning ``value`` (or raising ``exc``) from select_batch."""

    def __init__(self, value=None, *, exc=None, in_reset=None, may_stop=False, name="mine"):
        self.value, self.exc, self.in_reset, self.may_stop, self.name = (
            value,
            exc,
            in_reset,
            may_stop,
            name,
        )

    def reset(self, problem, *, rng):
        if self.in_reset is not None:
            raise self.in_reset

    def select_batch(self, problem, belief, ctx):
        if self.exc is not None:
            raise self.exc
        if callable(self.value):
            return self.value(ctx)
        return np.full(ctx.n_batch, self.value)


@pytest.mark.parametrize("batched", [True, False])
@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyError("k"), ZeroDivisionError("zero")])
def test_an_exception_in_select_batch_names_the_policy_episode_and_step(batched, exc):
    where = r"episodes 0-3 at step 0" if batched else r"episode 0 at step 0"
    with pytest.raises(
        ac.errors.UserCodeError,
        match=rf"policy 'mine': select_batch raised {type(exc).__name__}: .*\({where}\)",
    ) as info:
        ac.evaluate(_problem(), _Returns(exc=exc), max_views=2, n_episodes=4, batched=batched)
    assert info.value.__cause__ is exc  # chained: the user's traceback is kept


def test_an_exception_in_reset_names_the_policy():
    err = ValueError("no table")
    with pytest.raises(
        ac.errors.UserCodeError, match="policy 'mine': reset raised ValueError: no table"
    ) as info:
        ac.evaluate(_problem(), _Returns(0, in_reset=err), max_views=2, n_episodes=2)
    assert info.value.__cause__ is err
    with pytest.raises(ac.errors.UserCodeError, match="policy 'mine': reset raised"):
        ac.simulate(_problem(), _Returns(0, in_reset=err), hypothesis=0, max_views=1,
                    rng=np.random.default_rng(0))  # fmt: skip


def test_an_activeclass_error_from_user_code_keeps_its_type_with_a_note():
    err = ac.InvalidArgument("needs a tabular model")
    with pytest.raises(ac.InvalidArgument, match="needs a tabular model") as info:
        ac.evaluate(_problem(), _Returns(exc=err), max_views=2, n_episodes=3)
    assert info.value is err
    assert "raised by policy 'mine'.select_batch (episodes 0-2 at step 0)" in err.__notes__


@pytest.mark.parametrize("batched", [True, False])
@pytest.mark.parametrize(
    ("value", "match"),
    [
        (99, r"returned view 99 for episode 0 at step 0: out of range \(there are 6 views"),
        (6, r"returned view 6 for episode 0 at step 0: out of range"),
        (-2, r"returned view -2 for episode 0 at step 0: out of range"),
        (1.9, r"returned view 1.9 for episode 0 at step 0: views are integers"),
        (float("nan"), r"returned view nan for episode 0 at step 0: views are integers"),
        (float("inf"), r"returned view inf for episode 0 at step 0: views are integers"),
        (True, r"returned view True for episode 0 at step 0: views are integers, got dtype bool"),
        ("1", r"returned view '1' for episode 0 at step 0: views are integers, got dtype <U1"),
        (-1, r"returned view -1 for episode 0 at step 0: -1 \(stop\) while views are still "
             r"available; a policy that stops early declares may_stop = True"),
    ],
)  # fmt: skip
def test_views_that_are_not_available_integers_are_a_conformance_error(batched, value, match):
    with pytest.raises(ac.ConformanceError, match=match):
        ac.evaluate(_problem(), _Returns(value), max_views=2, n_episodes=3, batched=batched)


def test_a_wrong_shape_and_a_view_taken_twice_are_conformance_errors():
    with pytest.raises(
        ac.ConformanceError, match=r"shape \(3, 1\) at step 0 \(episodes 0-2\), expected \(3,\)"
    ):
        ac.evaluate(_problem(), _Returns(lambda ctx: np.zeros((ctx.n_batch, 1), int)),
                    max_views=2, n_episodes=3)  # fmt: skip
    with pytest.raises(
        ac.ConformanceError, match="returned view 0 for episode 0 at step 1: not available"
    ):
        ac.evaluate(_problem(), _Returns(0), max_views=2, n_episodes=3)


def test_minus_one_stops_only_a_policy_that_may_stop_and_integral_floats_are_views():
    df = ac.evaluate(_problem(), _Returns(-1, may_stop=True), max_views=3, n_episodes=3)
    assert (df.step == 0).all()  # stopped before the first view
    df = ac.evaluate(_problem(), _Returns(lambda ctx: np.argmin(ctx.taken, axis=1).astype(float)),
                     max_views=3, n_episodes=3)  # fmt: skip
    assert df[df.step > 0].groupby("episode").view.apply(list).tolist() == [[0, 1, 2]] * 3


class _UserModel(ac.TabularModel):
    """A user observation model: a table whose ``method`` fails (raises, or returns ``bad``)."""

    def __init__(self, lik, method, *, exc=None, bad=None):
        super().__init__(lik)
        self._how = (method, exc, bad)

    def _maybe(self, name, result):
        method, exc, bad = self._how
        if name != method:
            return result
        if exc is not None:
            raise exc
        return bad(result)

    def sample(self, views, hypotheses, *, rng):
        return self._maybe("sample", super().sample(views, hypotheses, rng=rng))

    def log_likelihood(self, views, outcomes):
        return self._maybe("log_likelihood", super().log_likelihood(views, outcomes))

    def check_outcomes(self, name, outcomes, n):
        return self._maybe("check_outcomes", super().check_outcomes(name, outcomes, n))


def _user_problem(method, **kw):
    return ac.Problem(_UserModel(_problem().likelihood, method, **kw))


@pytest.mark.parametrize("batched", [True, False])
def test_exceptions_in_a_user_observation_model_name_it_and_the_episode(batched):
    err = ZeroDivisionError("division by zero")
    with pytest.raises(ac.errors.UserCodeError,
                       match=r"model _UserModel: sample raised ZeroDivisionError: division by "
                             r"zero \(episode 0\)") as info:  # fmt: skip
        ac.evaluate(_user_problem("sample", exc=err), "ig-adaptive", max_views=2, n_episodes=2,
                    batched=batched)  # fmt: skip
    assert info.value.__cause__ is err
    where = r"episodes 0-1 at step 0" if batched else r"episode 0 at step 0"
    with pytest.raises(ac.errors.UserCodeError,
                       match=rf"model _UserModel: log_likelihood raised KeyError: 3 \({where}\)"):  # fmt: skip
        ac.evaluate(_user_problem("log_likelihood", exc=KeyError(3)), "ig-adaptive", max_views=2,
                    n_episodes=2, batched=batched)  # fmt: skip
    obs = np.zeros((2, 6), dtype=int)
    with pytest.raises(ac.errors.UserCodeError, match="model _UserModel: check_outcomes raised"):
        ac.evaluate(_user_problem("check_outcomes", exc=TypeError("x")), "ig-adaptive",
                    max_views=2, observations=obs, hypotheses=[0, 1])  # fmt: skip


def test_a_user_model_returning_nan_or_a_wrong_shape_is_a_conformance_error():
    nan = _user_problem("log_likelihood", bad=lambda r: np.full_like(r, np.nan))
    with pytest.raises(ac.ConformanceError, match=r"log_likelihood of outcome .* holds NaN"):
        ac.evaluate(nan, "ig-adaptive", max_views=2, n_episodes=2)
    flat = _user_problem("log_likelihood", bad=lambda r: r[0])
    with pytest.raises(
        ac.ConformanceError, match=r"log_likelihood returned shape \(4,\) at step 0"
    ):
        ac.evaluate(flat, "ig-adaptive", max_views=2, n_episodes=2)
    short = _user_problem("sample", bad=lambda r: r[:1])
    with pytest.raises(ac.ConformanceError, match=r"sample of 6 views returned shape \(1,\)"):
        ac.evaluate(short, "ig-adaptive", max_views=2, n_episodes=2)


def test_metrics_whose_sums_would_overflow_are_refused():
    p = _problem()
    with pytest.raises(
        ac.InvalidProblem, match=r"metrics\['m'\]\[0, 0\] = 1e\+300: beyond MAX_MAGNITUDE"
    ):
        ac.evaluate(
            p, "ig-adaptive", max_views=2, n_episodes=2, metrics={"m": np.full((4, 6), 1e300)}
        )


def test_a_bool_in_a_returned_list_is_not_taken_as_view_1():
    with pytest.raises(
        ac.ConformanceError,
        match=r"returned view True for episode 1 at step 0: views are integers, not bools",
    ):
        ac.evaluate(
            _problem(), _Returns(lambda ctx: [0, True, 0][: ctx.n_batch]), max_views=1, n_episodes=3
        )
