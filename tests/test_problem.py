"""The Problem: defaults, costs, names, read-only arrays, pluggable observation models."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest
from hypothesis import given

import activeclass as ac
from activeclass.observation import TabularModel
from strategies import random_problem

LIK = np.array(
    [
        [[0.9, 0.2, 0.5], [0.1, 0.8, 0.5]],
        [[0.6, 0.6, 0.1], [0.4, 0.4, 0.9]],
    ]
)


def test_defaults() -> None:
    p = ac.Problem(LIK)
    assert (p.n_hypotheses, p.n_views, p.n_outcomes, p.n_decisions) == (3, 2, 2, 3)
    np.testing.assert_allclose(p.prior, np.full(3, 1 / 3))
    np.testing.assert_array_equal(p.loss, 1.0 - np.eye(3))
    assert p.is_01_loss
    assert p.has_unit_costs
    np.testing.assert_array_equal(p.travel_costs, np.ones((2, 2)))
    np.testing.assert_array_equal(p.start_costs, np.ones(2))
    assert p.hypotheses == ("h0", "h1", "h2")
    assert p.views == ("v0", "v1")
    assert p.decisions == p.hypotheses
    assert not p.allow_revisit
    assert p.is_tabular
    assert isinstance(p.model, TabularModel)
    np.testing.assert_array_equal(p.likelihood, LIK)
    assert "Problem(n_hypotheses=3, n_views=2" in repr(p)


def test_names_and_options() -> None:
    p = ac.Problem(
        LIK,
        hypotheses=["cube", "cone", "ball"],
        views=["north", "east"],
        allow_revisit=True,
    )
    assert p.hypotheses == ("cube", "cone", "ball")
    assert p.decisions == ("cube", "cone", "ball")
    assert p.views == ("north", "east")
    assert p.allow_revisit
    q = ac.Problem(LIK, loss=[[0, 1, 1], [5, 0, 0]], decisions=["mine", "clear"])
    assert q.n_decisions == 2
    assert q.decisions == ("mine", "clear")
    assert not q.is_01_loss
    # a non-default loss without names gets d0, d1, ...
    assert ac.Problem(LIK, loss=np.ones((2, 3))).decisions == ("d0", "d1")


def test_vector_costs() -> None:
    p = ac.Problem(LIK, costs=[2.0, 5.0])
    assert not p.has_unit_costs
    # the cost of a view does not depend on where the vehicle comes from
    np.testing.assert_array_equal(p.travel_costs, [[2.0, 5.0], [2.0, 5.0]])
    np.testing.assert_array_equal(p.start_costs, [2.0, 5.0])
    assert p.path_cost([1, 0]) == 7.0


def test_matrix_costs_and_start_costs() -> None:
    costs = [[0.0, 3.0], [4.0, 0.0]]
    p = ac.Problem(LIK, costs=costs)
    np.testing.assert_array_equal(p.travel_costs, costs)
    np.testing.assert_array_equal(p.start_costs, [0.0, 0.0])  # default with a matrix
    q = ac.Problem(LIK, costs=costs, start_costs=[1.0, 2.0])
    np.testing.assert_array_equal(q.start_costs, [1.0, 2.0])
    # path 0 -> 1 -> 0: start 1 + d01 3 + d10 4 = 8
    assert q.path_cost([0, 1, 0]) == 8.0
    assert q.path_cost([]) == 0.0
    # step_cost is vectorized; -1 means "not at any view yet"
    np.testing.assert_array_equal(q.step_cost([-1, 0, 1, -1], [1, 1, 0, 0]), [2.0, 3.0, 4.0, 1.0])


def test_with_prior_keeps_everything_else() -> None:
    p = ac.Problem(
        LIK,
        costs=[[0.0, 3.0], [4.0, 0.0]],
        start_costs=[1.0, 2.0],
        loss=[[0, 1, 1], [5, 0, 0]],
        hypotheses=["a", "b", "c"],
        decisions=["x", "y"],
        allow_revisit=True,
    )
    q = p.with_prior([0.5, 0.25, 0.25])
    np.testing.assert_array_equal(q.prior, [0.5, 0.25, 0.25])
    np.testing.assert_array_equal(q.travel_costs, p.travel_costs)
    np.testing.assert_array_equal(q.start_costs, p.start_costs)
    np.testing.assert_array_equal(q.loss, p.loss)
    assert (q.hypotheses, q.decisions, q.allow_revisit) == (p.hypotheses, p.decisions, True)
    assert q.model is p.model
    u = ac.Problem(LIK).with_prior([0.5, 0.25, 0.25])
    assert u.has_unit_costs


def test_arrays_are_read_only() -> None:
    p = ac.Problem(LIK, costs=[[0.0, 3.0], [4.0, 0.0]], start_costs=[1.0, 2.0])
    arrays = {
        "prior": p.prior,
        "log_prior": p.log_prior,
        "likelihood": p.likelihood,
        "loss": p.loss,
        "travel_costs": p.travel_costs,
        "start_costs": p.start_costs,
        "conditional_entropy": p.model.conditional_entropy,
        "initial_belief": p.initial_belief().log_probs,
        "initial_batch": p.initial_belief(2).log_probs,
    }
    for name, arr in arrays.items():
        assert not arr.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            arr.flat[0] = 0.5


def test_inputs_are_copied() -> None:
    """Mutating the caller's arrays afterwards does not change the problem."""
    lik = LIK.copy()
    prior = np.array([0.2, 0.3, 0.5])
    costs = np.array([1.0, 2.0])
    loss = 1.0 - np.eye(3)
    p = ac.Problem(lik, prior=prior, costs=costs, loss=loss)
    lik[0, 0, 0] = 0.0
    prior[0] = 0.9
    costs[0] = 99.0
    loss[0, 1] = 7.0
    assert p.likelihood[0, 0, 0] == 0.9
    assert p.prior[0] == 0.2
    assert p.start_costs[0] == 1.0
    assert p.loss[0, 1] == 1.0


def test_prior_with_zeros() -> None:
    p = ac.Problem(LIK, prior=[0.0, 0.5, 0.5])
    b = p.initial_belief()
    np.testing.assert_array_equal(b.support, [False, True, True])
    assert p.log_prior[0] == -np.inf


def test_problem_from_observation_model() -> None:
    model = TabularModel(LIK)
    p = ac.Problem(model, prior=[0.2, 0.3, 0.5])
    assert p.model is model
    np.testing.assert_array_equal(p.likelihood, LIK)


class _ConstantModel:
    """A minimal non-tabular ObservationModel: every view is uninformative, one outcome."""

    n_hypotheses = 2
    n_views = 3
    n_outcomes = 0

    def log_likelihood(self, views: np.ndarray, outcomes: object) -> np.ndarray:
        return np.zeros((len(views), 2))

    def sample(self, views: np.ndarray, hypotheses: np.ndarray, *, rng: np.random.Generator):
        return np.zeros(np.shape(views))

    def check_outcomes(self, name: str, outcomes: object, n: int) -> object:
        return np.broadcast_to(np.asarray(outcomes, dtype=float), (n,))

    def information_gain(self, probs: np.ndarray) -> np.ndarray:
        return np.zeros((*probs.shape[:-1], 3))

    def expected_loss_after(self, probs: np.ndarray, loss: np.ndarray) -> np.ndarray:
        return np.broadcast_to((probs @ loss.T).min(axis=-1)[..., None], (*probs.shape[:-1], 3))


def test_problem_with_a_custom_model_goes_through_the_protocol() -> None:
    model = _ConstantModel()
    assert isinstance(model, ac.ObservationModel)
    p = ac.Problem(model)
    assert not p.is_tabular
    assert (p.n_hypotheses, p.n_views) == (2, 3)
    with pytest.raises(ac.InvalidProblem, match="not a table"):
        _ = p.likelihood
    b = p.initial_belief()
    np.testing.assert_array_equal(ac.information_gain(p, b), np.zeros(3))
    np.testing.assert_array_equal(ac.expected_loss_after(p, b), np.full(3, 0.5))
    np.testing.assert_allclose(ac.update(p, b, 2, 0.7).probs, [0.5, 0.5])


@given(random_problem())
def test_random_problems_are_consistent(p: ac.Problem) -> None:
    n, m, o = p.n_hypotheses, p.n_views, p.n_outcomes
    assert p.likelihood.shape == (m, o, n)
    np.testing.assert_allclose(p.likelihood.sum(axis=1), 1.0, atol=1e-9)
    assert p.prior.shape == (n,)
    assert p.loss.shape == (p.n_decisions, n)
    assert p.travel_costs.shape == (m, m)
    assert p.start_costs.shape == (m,)
    assert len(p.hypotheses) == n and len(p.views) == m and len(p.decisions) == p.n_decisions
    np.testing.assert_allclose(p.initial_belief().probs, p.prior, atol=1e-15)
    assert p.initial_belief(3).shape == (3, n)


def test_step_costs_from_rows_are_start_or_travel_costs():
    costs = np.array([[0.0, 2.0, 5.0], [2.0, 0.0, 1.0], [5.0, 1.0, 0.0]])
    p = ac.Problem(np.full((3, 2, 2), 0.5), costs=costs, start_costs=[1.0, 3.0, 4.0])
    out = p.step_costs_from([-1, 2, 0])
    np.testing.assert_array_equal(out, [[1.0, 3.0, 4.0], costs[2], costs[0]])
    for cur, row in zip([-1, 2, 0], out, strict=True):
        np.testing.assert_array_equal(row, [p.step_cost(cur, v) for v in range(3)])


# -- the implicit 0/1 loss (issue 16) --------------------------------------------------------


def test_default_loss_is_implicit_and_matches_the_dense_matrix() -> None:
    rng = np.random.default_rng(3)
    like = rng.dirichlet(np.ones(3), size=(4, 5)).transpose(0, 2, 1)  # (M, O, N) = (4, 3, 5)
    implicit = ac.Problem(like)
    dense = ac.Problem(like, loss=1.0 - np.eye(5))
    assert implicit.has_default_loss and not dense.has_default_loss
    assert implicit.is_01_loss and dense.is_01_loss
    assert implicit.n_decisions == 5
    np.testing.assert_array_equal(implicit.loss, dense.loss)
    d, h = np.meshgrid(np.arange(5), np.arange(5), indexing="ij")
    np.testing.assert_array_equal(implicit.decision_loss(d, h), dense.loss)
    probs = rng.dirichlet(np.ones(5), size=7)
    # the implicit path of expected_loss_after against the explicit-matrix reference path
    np.testing.assert_array_equal(
        ac.expected_loss_after(implicit, probs), ac.expected_loss_after(dense, probs)
    )
    np.testing.assert_array_equal(
        ac.expected_loss_after(implicit, probs[0]), ac.expected_loss_after(dense, probs[0])
    )
    a = ac.evaluate(implicit, ["ig-adaptive", "random"], max_views=3, n_episodes=20, rng=1)
    b = ac.evaluate(dense, ["ig-adaptive", "random"], max_views=3, n_episodes=20, rng=1)
    pd.testing.assert_frame_equal(a, b)


def test_many_hypotheses_need_no_n_by_n_matrix() -> None:
    n = 50_000  # a dense 0/1 loss would be 20 GB
    like = np.full((1, 2, n), 0.5)
    p = ac.Problem(like)
    assert float(ac.expected_loss_after(p, p.initial_belief())[0]) == pytest.approx(1 - 1 / n)
    df = ac.evaluate(p, "ig-adaptive", max_views=1, n_episodes=2)
    assert set(df["loss"]) <= {0.0, 1.0}
    with pytest.raises(ac.LimitExceeded, match=r"loss: the default 0/1 loss of 50000 hypotheses"):
        p.loss  # noqa: B018


# -- grouped hypotheses ---------------------------------------------------------------------


def _pose_lik(n: int = 6) -> np.ndarray:
    return np.random.default_rng(0).dirichlet(np.ones(2), size=(3, n)).transpose(0, 2, 1)


def test_classes_group_hypotheses_and_set_the_decisions() -> None:
    p = ac.Problem(_pose_lik(), classes=[1, 0, 1, 0, 2, 2], class_names=["a", "b", "c"])
    assert p.has_classes and p.n_classes == 3 and p.n_decisions == 3
    assert p.class_names == ("a", "b", "c") and p.decisions == ("a", "b", "c")
    assert p.classes.tolist() == [1, 0, 1, 0, 2, 2] and not p.classes.flags.writeable
    assert p.class_of([0, 1, 4]).tolist() == [1, 0, 2]
    b = np.array([0.1, 0.2, 0.3, 0.1, 0.2, 0.1])
    np.testing.assert_allclose(p.class_probs(b), [0.3, 0.4, 0.3])
    # reversed: [0.1, 0.2, 0.1, 0.3, 0.2, 0.1] -> class 0 = 0.2 + 0.3, 1 = 0.1 + 0.1, 2 = 0.3
    np.testing.assert_allclose(
        p.class_probs(np.stack([b, b[::-1]])), [[0.3, 0.4, 0.3], [0.5, 0.2, 0.3]]
    )
    np.testing.assert_array_equal(p.decision_loss([0, 0, 2], [1, 2, 5]), [0.0, 1.0, 0.0])
    # default names c0..; every hypothesis its own class when ungrouped
    q = ac.Problem(_pose_lik(), classes=[0, 0, 1, 1, 1, 1])
    assert q.class_names == ("c0", "c1")
    u = ac.Problem(_pose_lik())
    assert not u.has_classes and u.classes is None and u.n_classes == 6
    assert u.class_names == u.hypotheses and u.class_probs(b) is b
    # explicit decisions name the classes; an explicit loss keeps its own decisions
    r = ac.Problem(_pose_lik(), classes=[0, 0, 1, 1, 1, 1], decisions=["x", "y"])
    assert r.decisions == ("x", "y")
    s = ac.Problem(_pose_lik(), classes=[0, 0, 1, 1, 1, 1], loss=1 - np.eye(6))
    assert s.n_decisions == 6 and not s.is_01_loss


def test_with_prior_and_pickling_keep_the_classes() -> None:
    import pickle

    p = ac.Problem(_pose_lik(), classes=[0, 0, 1, 1, 2, 2], class_names=["a", "b", "c"])
    for q in (p.with_prior(np.full(6, 1 / 6)), pickle.loads(pickle.dumps(p))):
        assert q.classes.tolist() == p.classes.tolist() and q.class_names == p.class_names
        np.testing.assert_allclose(
            ac.information_gain(q, q.initial_belief()), ac.information_gain(p, p.initial_belief())
        )
    assert "n_classes=3" in repr(p)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"classes": [0, 1, 0]}, r"classes: expected shape \(6,\)"),
        ({"classes": 0}, r"classes: expected shape \(6,\).*a scalar"),
        ({"classes": [0, 0, 1, 1, 3, 3]}, r"class 2 \('c2'\) has no hypothesis"),
        ({"classes": [0, 0, 1, 1, 9, 9]}, r"classes\[4\] = 9: unknown class"),
        (
            {"classes": [0, 0, 1, 1, 2, 2], "class_names": ["a", "b"]},
            r"classes\[4\] = 2: unknown class \(class_names has 2 names",
        ),
        (
            {"classes": [0, 0, 0, 0, 0, 0], "class_names": ["a", "b"]},
            r"class 1 \('b'\) has no hypothesis",
        ),
        ({"classes": [0, 0, 1, 1, -1, 1]}, r"classes\[4\] = -1: class indices must be >= 0"),
        ({"classes": [0, 0.5, 1, 1, 1, 1]}, "classes: expected integer class indices"),
        ({"classes": [True] * 6}, "classes: expected integer class indices"),
        ({"classes": ["a"] * 6}, "classes: expected integer class indices"),
        ({"class_names": ["a", "b"]}, "class_names: given without classes"),
        ({"classes": [0] * 6, "class_names": "ab"}, "class_names: expected a sequence"),
        ({"classes": [0, 0, 1, 1, 1, 1], "class_names": ["a", "a"]}, "duplicate name 'a'"),
        ({"classes": [0, 0, 1, 1, 1, 1], "decisions": ["x"]}, "decisions: expected 2 names"),
    ],
)
def test_bad_classes_are_named(kwargs: dict, match: str) -> None:
    with pytest.raises(ac.InvalidProblem, match=match):
        ac.Problem(_pose_lik(), **kwargs)


def test_outcome_space_is_declared_and_defaults_for_undeclared_models() -> None:
    p = ac.Problem(LIK)
    assert (p.enumerable, p.outcome_shape, p.tabular_reason()) == (True, (), None)
    assert p.tabular() is p.model
    # a model without the hooks: n_outcomes = 0 means continuous (the earlier convention)
    cont = ac.Problem(_ConstantModel())
    assert not cont.enumerable and cont.outcome_shape is None
    assert "_ConstantModel whose outcomes are not enumerable" in cont.tabular_reason()
    with pytest.raises(ac.InvalidProblem, match="not enumerable"):
        cont.tabular()

    class Counted(_ConstantModel):
        """Integer outcomes 0, 1 without a to_tabular: the table is read off log_likelihood."""

        n_outcomes = 2

        def log_likelihood(self, views, outcomes):
            o = np.asarray(outcomes)
            p0 = np.where(np.asarray(views)[:, None] == 0, [0.9, 0.2], [0.5, 0.5])
            return np.log(np.where(o[:, None] == 0, p0, 1 - p0))

        def check_outcomes(self, name, outcomes, n):
            return np.broadcast_to(np.asarray(outcomes, dtype=np.intp), (n,))

    counted = ac.Problem(Counted())
    assert counted.enumerable and counted.outcome_shape == ()
    table = counted.tabular()
    assert table is counted.tabular()  # compiled once
    np.testing.assert_allclose(table.likelihood[0], [[0.9, 0.2], [0.1, 0.8]])
    np.testing.assert_allclose(table.likelihood[2], [[0.5, 0.5], [0.5, 0.5]])


# -- numeric overflow (issue 24, item 3) --------------------------------------------------------

_LIK2 = [[[0.9, 0.1], [0.1, 0.9]]] * 2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"costs": [1.7e308, 1.7e308]}, r"costs\[0\] = 1\.7e\+308: beyond MAX_MAGNITUDE"),
        ({"costs": [[0, 1e300], [1e300, 0]]}, r"costs\[0, 1\] = 1e\+300: beyond MAX_MAGNITUDE"),
        ({"start_costs": [0, 1e299]}, r"start_costs\[1\] = 1e\+299: beyond MAX_MAGNITUDE"),
        ({"loss": [[0, 1.7e308], [1.7e308, 0]]}, r"loss\[0, 1\] = 1\.7e\+308: beyond"),
    ],
)
def test_costs_and_losses_whose_sums_would_overflow_are_refused(kwargs, match):
    with pytest.raises(ac.InvalidProblem, match=match):
        ac.Problem(_LIK2, **kwargs)


def test_the_largest_allowed_costs_and_losses_keep_every_total_finite():
    from activeclass.problem import MAX_MAGNITUDE

    big = ac.Problem(
        _LIK2, costs=[MAX_MAGNITUDE] * 2, loss=[[0, MAX_MAGNITUDE], [MAX_MAGNITUDE, 0]]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow would warn
        df = ac.evaluate(big, ["ig-adaptive", "random"], max_views=2, n_episodes=50)
        means = df.groupby(["policy", "step"])[["cost", "expected_loss", "loss"]].mean()
    assert np.isfinite(df[["cost", "expected_loss", "loss"]].to_numpy()).all()
    assert np.isfinite(means.to_numpy()).all()
    assert df.cost.max() == 2 * MAX_MAGNITUDE


# -- memory limits (issue 24, item 8) -----------------------------------------------------------


def test_a_huge_broadcast_likelihood_is_refused_before_it_is_copied():
    with pytest.raises(
        ac.LimitExceeded,
        match=r"likelihood: the likelihood table of shape \(1, 1, 10000000000\) has 10000000000 "
        r"elements, beyond the limit MAX_TABLE_ELEMENTS = 268435456",
    ):
        ac.Problem(np.broadcast_to(1.0, (1, 1, 10**10)))  # 74.5 GiB once copied
    with pytest.raises(ac.LimitExceeded, match=r"likelihood\[0\]: a view's table of shape"):
        ac.Problem([np.broadcast_to(1.0, (1, 10**10))])
    # ragged views: one with 20,000 outcomes pads 16,000 views to 3.2e8 elements
    views = [np.full((20_000, 1), 1 / 20_000)] + [np.ones((1, 1))] * 15_999
    with pytest.raises(ac.LimitExceeded, match=r"the padded table of shape \(16000, 20000, 1\)"):
        ac.Problem(views)
    with pytest.raises(ac.LimitExceeded, match=r"the travel-cost matrix of 20000 views"):
        ac.Problem(np.broadcast_to(np.array([[1.0]]), (20_000, 1, 1)))
