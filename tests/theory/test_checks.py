"""The paper-claim studies, on tiny settings."""

from __future__ import annotations

import math

import numpy as np

from activeclass.theory import checks


def test_ig_vs_bayes_risk_finds_disagreements() -> None:
    # The paper's "IG is equivalent to Bayes risk for 2 hypotheses under 0/1 loss" is false in
    # general: some random instance has an IG choice with strictly larger expected risk.
    res = checks.ig_vs_bayes_risk(200, rng=np.random.default_rng(0))
    assert 0.0 < res.same < 1.0 and res.max_regret > 1e-6


def test_greedy_bound_holds() -> None:
    res = checks.greedy_bound_check(8, n_views=5, k=2, rng=np.random.default_rng(1))
    assert res.holds and res.min_ratio >= 1 - 1 / math.e


def test_gbs_bound_and_ig_binary_unit_costs() -> None:
    res = checks.gbs_bound_check(6, n_hypotheses=5, n_views=6, rng=np.random.default_rng(2))
    s = res.summary()
    assert s["gbs_within_bound"] == 1.0
    # noiseless binary views at unit cost: IG picks what GBS picks, so the costs agree
    assert s["ig_equals_gbs"] == 1.0


def test_ig_gbs_agreement() -> None:
    binary = checks.ig_gbs_agreement(200, rng=np.random.default_rng(3))
    assert binary.same == 1.0
    ternary = checks.ig_gbs_agreement(400, n_outcomes=3, rng=np.random.default_rng(4))
    assert ternary.same < 1.0  # with three outcomes they can differ


def test_gap_study_orders_the_variants() -> None:
    df = checks.gap_study(
        2,
        settings={"noisy N=2": ("noisy", 2, 4), "noiseless N=4": ("noiseless", 4, 5)},
        rng=np.random.default_rng(5),
    )
    assert len(df) == 4
    assert (df.adaptive <= df.fixed_order + 1e-9).all()
    assert (df.fixed_order <= df.fixed_set + 1e-9).all()
    assert (df.loss_adaptive_b2 <= df.loss_fixed_b2 + 1e-12).all()
    summ = checks.gap_summary(df)
    assert list(summ.index) == ["noisy N=2", "noiseless N=4"]
