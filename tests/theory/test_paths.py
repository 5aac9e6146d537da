"""Recursive greedy against exhaustive search and greedy-by-ratio."""

from __future__ import annotations

import math

import numpy as np
import pytest

import activeclass as ac
from activeclass.theory import (
    exhaustive_path,
    greedy_ratio_path,
    metric_closure,
    random_noisy_instance,
    recursive_greedy,
)


def _grid_problem(seed: int, m: int = 6) -> ac.Problem:
    rng = np.random.default_rng(seed)
    pts = rng.integers(0, 4, size=(m, 2))
    d = np.abs(pts[:, None] - pts[None]).sum(-1).astype(float) + 1.0
    np.fill_diagonal(d, 0.0)
    base = random_noisy_instance(3, m, concentration=0.5, rng=rng)
    return ac.Problem(base.likelihood, costs=d)


@pytest.mark.parametrize("seed", range(5))
def test_recursive_greedy_guarantee(seed: int) -> None:
    p = _grid_problem(seed)
    best = exhaustive_path(p, 5.0, 0)
    rg = recursive_greedy(p, 5.0, 0)
    k = len(best.path)
    assert rg.cost <= 5.0 + 1e-9 and rg.path[0] == 0
    assert rg.value >= best.value / (1 + math.ceil(math.log2(k))) - 1e-12
    assert rg.value <= best.value + 1e-12
    gr = greedy_ratio_path(p, 5.0, 0)
    assert gr.cost <= 5.0 + 1e-9 and gr.value <= best.value + 1e-12


def test_end_constraint() -> None:
    p = _grid_problem(0)
    rg = recursive_greedy(p, 6.0, 0, end=3)
    assert rg.path[-1] == 3 and rg.cost <= 6.0 + 1e-9
    ex = exhaustive_path(p, 6.0, 0, end=3)
    assert ex.path[-1] == 3 and rg.value <= ex.value + 1e-12


def test_metric_closure() -> None:
    d = np.array([[0, 1, 5], [1, 0, 1], [5, 1, 0]], dtype=float)
    closed, was = metric_closure(d)
    assert not was and closed[0, 2] == 2.0
    _, was2 = metric_closure(closed)
    assert was2


def test_errors() -> None:
    p = _grid_problem(1)
    with pytest.raises(ac.InvalidProblem, match="budget"):
        recursive_greedy(p, -1.0, 0)
    with pytest.raises(ac.InvalidProblem, match="start"):
        recursive_greedy(p, 3.0, 99)
    with pytest.raises(ac.LimitExceeded, match="exhaustive"):
        exhaustive_path(_grid_problem(2, m=11), 3.0, 0)
