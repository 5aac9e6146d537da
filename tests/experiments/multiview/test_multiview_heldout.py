"""Held-out training instances: the test geometry rebuilt from training rows, and the model that
replays them."""

from __future__ import annotations

import numpy as np
import pytest

from activeclass.errors import InvalidProblem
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
    probs = heldout_problems(model, rows, ("a", "b"), np.array([0.0, 180.0]))
    assert len(probs) == 2 and probs[1].start_costs.tolist() == [180.0, 0.0]
