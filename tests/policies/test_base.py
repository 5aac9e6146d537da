"""The policy interface: single-episode select, its history context, beliefs as arrays."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac


def test_select_checks_the_available_mask():
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 3), prior=[1.0, 0.0])
    with pytest.raises(ac.InvalidProblem, match="boolean mask"):
        ac.policies.GreedyInformationGain().select(p, p.initial_belief(), [], available=[True])


def test_select_accepts_a_probability_array_wherever_a_belief_is():
    p = ac.Problem(np.array([[[0.9, 0.2], [0.1, 0.8]]] * 3), prior=[1.0, 0.0])
    assert ac.policies.GreedyInformationGain().select(p, np.array([0.5, 0.5]), []) in (0, 1, 2)
