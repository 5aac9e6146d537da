"""Generalized binary search."""

from __future__ import annotations

import math

import numpy as np
import pytest

import activeclass as ac
from activeclass.policies.gbs import GeneralizedBinarySearch, expected_mass_removed
from activeclass.theory import (
    binary_search_instance,
    evaluate_exactly,
    optimal_policy,
    random_noiseless_instance,
)


def test_registry_name() -> None:
    assert ac.policies.make("gbs").name == "gbs"
    assert isinstance(ac.policies.make("gbs"), GeneralizedBinarySearch)


@pytest.mark.parametrize("n", [4, 8, 16])
def test_gbs_is_binary_search_on_the_theorem_instance(n: int) -> None:
    ev = evaluate_exactly(binary_search_instance(n), GeneralizedBinarySearch())
    assert ev.expected_cost == pytest.approx(math.log2(n))


@pytest.mark.parametrize("seed", range(12))
def test_gbs_bound_against_the_exact_optimum(seed: int) -> None:
    # Golovin and Krause (2011): c(GBS) <= c(opt) (ln(1 / p_min) + 1)
    rng = np.random.default_rng(seed)
    costs = "unit" if seed % 2 else "random"
    p = random_noiseless_instance(
        6, 7, n_outcomes=2 + seed % 3, prior="dirichlet", costs=costs, separable=False, rng=rng
    )
    opt = optimal_policy(p).expected_cost
    ev = evaluate_exactly(p, GeneralizedBinarySearch())
    pmin = float(p.prior.min())
    assert ev.target_probability == pytest.approx(1.0)
    assert opt <= ev.expected_cost + 1e-9
    assert ev.expected_cost <= opt * (math.log(1 / pmin) + 1) + 1e-9


def test_stops_when_version_space_is_final() -> None:
    # h1 and h2 cannot be told apart: after view 0 shows outcome 1, nothing is left to learn
    p = ac.Problem([[[1, 0, 0], [0, 1, 1]], [[1, 0, 0], [0, 1, 1]]])
    ep = ac.simulate(p, "gbs", hypothesis=1, max_views=2, rng=np.random.default_rng(0))
    assert ep.views.tolist() == [0]


def test_batched_equals_single() -> None:
    rng = np.random.default_rng(3)
    p = random_noiseless_instance(6, 8, n_outcomes=3, prior="dirichlet", rng=rng)
    a = ac.evaluate(p, ["gbs"], max_views=8, n_episodes=40, rng=2, batched=True)
    b = ac.evaluate(p, ["gbs"], max_views=8, n_episodes=40, rng=2, batched=False)
    assert a.view.tolist() == b.view.tolist()


def test_mass_removed_batch_matches_rows() -> None:
    rng = np.random.default_rng(4)
    p = random_noiseless_instance(5, 6, rng=rng)
    probs = rng.dirichlet(np.ones(5), size=4)
    probs[:, 0] = 0.0
    probs /= probs.sum(1, keepdims=True)
    batch = expected_mass_removed(p, ac.Belief.from_probs(probs))
    rows = [expected_mass_removed(p, ac.Belief.from_probs(r)) for r in probs]
    assert np.allclose(batch, rows)
