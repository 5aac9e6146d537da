"""Held-out training instances: the test geometry rebuilt from training rows, and the model that
replays them."""

from __future__ import annotations

import numpy as np
import pytest

from activeclass.errors import InvalidProblem
from activeclass.experiments.multiview import model as mvm
from activeclass.experiments.multiview.heldout import (
    HeldOutRows,
    heldout_instances,
    heldout_problems,
)
from activeclass.observation import TabularModel


def test_instances_are_sequences_with_a_row_at_every_view() -> None:
    label = np.array([0, 0, 0, 1, 1, 1, 1])
    view = np.array([0, 1, 2, 0, 2, 0, 1])
    group = np.array(["a", "a", "a", "b", "b", "c", "c"])  # b lacks view 1, c lacks view 2
    inst = heldout_instances(label, view, group, 3)
    assert inst.rows.tolist() == [[0, 1, 2]] and inst.label.tolist() == [0]
    assert inst.group.tolist() == ["a"] and inst.n_left_out == 2
    with pytest.raises(InvalidProblem, match="no training sequence has a held-out row at all 4"):
        heldout_instances(label, view, group, 4)


def test_rows_update_the_belief_and_the_model_plans() -> None:
    lik = np.array([[[0.9, 0.2], [0.1, 0.8]], [[0.5, 0.5], [0.5, 0.5]]])  # (M, O, C)
    model = TabularModel(lik)
    rows = np.log(np.array([[[0.3, 0.6], [0.5, 0.5]], [[0.9, 0.1], [0.2, 0.2]]]))  # (R, M, C)
    held = HeldOutRows(model, rows)
    np.testing.assert_allclose(held.log_likelihood(np.array([1, 0]), np.array([0, 1])),
                               rows[[0, 1], [1, 0]])  # fmt: skip
    b = np.array([0.5, 0.5])
    np.testing.assert_allclose(held.information_gain(b), model.information_gain(b))
    assert held.information_gain(b)[0] > held.information_gain(b)[1] == pytest.approx(0.0)
    with pytest.raises(InvalidProblem, match=r"outcomes\[1\] = 2: expected a row in \[0, 2\)"):
        held.check_outcomes("outcomes", np.array([0, 2]), 2)
    with pytest.raises(InvalidProblem, match="recorded rows, not a sampler"):
        held.sample(np.array([0]), np.array([0]), rng=np.random.default_rng(0))
    with pytest.raises(InvalidProblem, match=r"rows: expected shape \(R >= 1, 2, 2\)"):
        HeldOutRows(model, rows[:, :1])
    planners = [mvm.known_pose_problem(lik, ("a", "b"), np.array([0.0, 180.0]), start_view=s)
                for s in range(2)]  # fmt: skip
    probs = heldout_problems(planners, rows)
    assert len(probs) == 2 and probs[1].start_costs.tolist() == [180.0, 0.0]
    assert isinstance(probs[0].model, HeldOutRows) and probs[0].hypotheses == ("a", "b")


def test_unknown_pose_rows_update_as_the_unknown_pose_model_reads_an_outcome() -> None:
    # a held-out row that is the table's own log-likelihood of an outcome must update every
    # (class, start) hypothesis exactly as the unknown-pose table does
    rng = np.random.default_rng(3)
    lik = rng.dirichlet(np.ones(4), size=(3, 2)).transpose(0, 2, 1)  # (M=3, O=4, C=2)
    view_deg = np.array([0.0, 120.0, 240.0])
    planner = mvm.unknown_pose_problem(lik, ("a", "b"), view_deg)
    rows = np.log(lik).transpose(1, 0, 2)  # (R = O, M, C): row o is outcome o at every view
    held = HeldOutRows(planner.model, rows, pose="unknown")
    views = np.array([0, 1, 2, 2, 1])
    outs = np.array([3, 0, 1, 2, 2])
    np.testing.assert_allclose(held.log_likelihood(views, outs),
                               planner.model.log_likelihood(views, outs), rtol=1e-12)  # fmt: skip
    b = rng.dirichlet(np.ones(6))
    np.testing.assert_allclose(held.class_information_gain(b, planner.classes),
                               planner.model.class_information_gain(b, planner.classes))  # fmt: skip
    (prob,) = heldout_problems([planner], rows, "unknown")
    assert prob.n_hypotheses == 6 and prob.classes.tolist() == [0, 0, 0, 1, 1, 1]
    with pytest.raises(InvalidProblem, match=r"rows: expected shape \(R >= 1, 3, 2\)"):
        HeldOutRows(planner.model, rows[:, :, :1], pose="unknown")
    with pytest.raises(InvalidProblem, match="pose: expected 'known' or 'unknown'"):
        HeldOutRows(planner.model, rows, pose="relative")
    # a model without a class gain does not claim one
    assert not hasattr(HeldOutRows(_NoClassGain(planner.model), rows, pose="unknown"),
                       "class_information_gain")  # fmt: skip


class _NoClassGain:
    """A planner exposing only what every observation model has."""

    def __init__(self, model: TabularModel) -> None:
        self.n_views, self.n_hypotheses = model.n_views, model.n_hypotheses
