"""Monotonicity and (adaptive) submodularity checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

import activeclass as ac
from activeclass.theory import (
    check_adaptive,
    check_set_function,
    random_noiseless_instance,
    random_noisy_instance,
)
from activeclass.theory.submodularity import adaptive_submodularity_counterexample


def test_information_gain_is_not_adaptive_submodular_noiseless() -> None:
    # 4 equiprobable hypotheses: T1 = {h1} vs rest gains H(1/4, 3/4) = 0.5623 nats a priori,
    # but ln 2 = 0.6931 once T2 = {h1, h2} vs {h3, h4} has shown {h1, h2}.
    rep = check_adaptive(adaptive_submodularity_counterexample(), "information-gain")
    assert rep.monotone and not rep.submodular
    v = rep.submodularity
    assert v is not None and v.view == 0 and v.before == () and v.after == ((1, 1),)
    h = -(0.25 * math.log(0.25) + 0.75 * math.log(0.75))
    assert v.gain_before == pytest.approx(h) and v.gain_before == pytest.approx(0.5623, abs=1e-4)
    assert v.gain_after == pytest.approx(math.log(2))
    assert "T1" in str(v) and "0.562" in str(v)


@pytest.mark.parametrize("seed", range(4))
def test_version_space_and_ec2_are_adaptive_submodular_noiseless(seed: int) -> None:
    p = random_noiseless_instance(
        5,
        4,
        n_outcomes=2 + seed % 2,
        prior="dirichlet",
        separable=False,
        rng=np.random.default_rng(seed),
    )
    for obj in ("version-space", "ec2"):
        rep = check_adaptive(p, obj)
        assert rep.monotone and rep.submodular, str(rep)


def test_ec2_adaptive_submodular_noisy() -> None:
    p = random_noisy_instance(3, 4, concentration=0.5, rng=np.random.default_rng(9))
    rep = check_adaptive(p, "ec2")
    assert rep.monotone and rep.submodular, str(rep)


@pytest.mark.parametrize("seed", range(4))
def test_information_gain_set_function_is_submodular(seed: int) -> None:
    # Krause and Guestrin (2005): conditionally independent outcomes
    p = random_noisy_instance(3, 5, concentration=0.5, rng=np.random.default_rng(seed))
    rep = check_set_function(p, "information-gain")
    assert rep.monotone and rep.submodular and rep.n_checked > 0


def test_expected_loss_is_not_submodular_in_general() -> None:
    found_set = found_adaptive = False
    for seed in range(10):
        p = random_noisy_instance(3, 4, concentration=0.5, rng=np.random.default_rng(seed))
        set_rep = check_set_function(p, "expected-loss")
        assert set_rep.monotone  # information never hurts in expectation
        found_set |= not set_rep.submodular
        found_adaptive |= not check_adaptive(p, "expected-loss", max_depth=2).submodular
    assert found_set and found_adaptive


def test_monotonicity_violation_is_reported() -> None:
    p = adaptive_submodularity_counterexample()
    rep = check_set_function(p, lambda prob, views: -len(views))
    assert not rep.monotone and rep.monotonicity is not None


def test_bad_objective() -> None:
    with pytest.raises(ac.InvalidProblem, match="objective"):
        check_adaptive(adaptive_submodularity_counterexample(), "entropy-ish")
