"""Instance generators."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.theory import (
    all_subsets_instance,
    binary_search_instance,
    class_pose_instance,
    is_noiseless,
    random_noiseless_instance,
    random_noisy_instance,
    random_ordered_instance,
)


def test_binary_search_instance_structure() -> None:
    p = binary_search_instance(8)
    assert (p.n_views, p.n_outcomes, p.n_hypotheses) == (7, 2, 8)
    lik = p.likelihood
    # F1 splits halves deterministically
    assert lik[0, 1].tolist() == [1, 1, 1, 1, 0, 0, 0, 0]
    # F3 (right child) splits h5, h6 | h7, h8 and is a fair coin on h1..h4
    assert lik[2, 1].tolist() == [0.5, 0.5, 0.5, 0.5, 1, 1, 0, 0]
    # every leaf feature is deterministic on exactly two hypotheses
    det = (lik == 0).any(axis=1).sum(axis=1)
    assert det.tolist() == [8, 4, 4, 2, 2, 2, 2]
    assert p.has_unit_costs and p.is_01_loss and not is_noiseless(p)


@pytest.mark.parametrize("bad", [3, 6, 1, 0])
def test_binary_search_instance_rejects_non_powers_of_two(bad: int) -> None:
    with pytest.raises(ac.InvalidProblem, match="n_hypotheses"):
        binary_search_instance(bad)


def test_all_subsets_instance() -> None:
    p = all_subsets_instance(4)
    assert p.n_views == 14 and is_noiseless(p)
    table = np.argmax(p.likelihood, axis=1)
    assert len({tuple(r) for r in table}) == 14  # every proper non-empty subset once
    with pytest.raises(ac.LimitExceeded, match="2\\^N - 2"):
        all_subsets_instance(13)


def test_random_generators_are_seeded() -> None:
    for make in (
        lambda r: random_noiseless_instance(5, 6, rng=r),
        lambda r: random_noisy_instance(3, 4, rng=r),
        lambda r: random_ordered_instance(3, 4, rng=r),
    ):
        a = make(np.random.default_rng(5)).likelihood
        b = make(np.random.default_rng(5)).likelihood
        c = make(np.random.default_rng(6)).likelihood
        assert np.array_equal(a, b) and not np.array_equal(a, c)
    with pytest.raises(ac.InvalidProblem, match="rng"):
        random_noisy_instance(3, 4, rng=5)  # type: ignore[arg-type]


def test_noiseless_generator_separates() -> None:
    p = random_noiseless_instance(8, 6, rng=np.random.default_rng(0))
    assert is_noiseless(p)
    table = np.argmax(p.likelihood, axis=1)
    assert np.unique(table, axis=1).shape[1] == 8


def test_ordered_instance_is_blackwell_ordered() -> None:
    # a garbling never gains information: I(H; O_m | b) is non-increasing in m for any belief
    p = random_ordered_instance(4, 5, rng=np.random.default_rng(1))
    beliefs = np.random.default_rng(2).dirichlet(np.ones(4), size=50)
    ig = ac.information_gain(p, beliefs)
    assert (np.diff(ig, axis=1) <= 1e-12).all()


def test_class_pose_instance() -> None:
    p = class_pose_instance(n_classes=2, n_poses=9)
    assert p.n_hypotheses == 18 and p.n_decisions == 2 and p.n_views == 5
    ig = ac.information_gain(p, p.initial_belief())
    assert ig[:2].min() > ig[2:].max()  # pose views look more informative to IG
