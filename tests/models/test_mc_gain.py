"""MonteCarloGain: unbiased importance-weighted IG from one stored block, common random numbers."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.bench.core import random_problem
from activeclass.errors import LimitExceeded
from activeclass.models import FeatureModel, Gaussian, MonteCarloGain


def test_estimate_converges_to_exact_information_gain() -> None:
    rng = np.random.default_rng(0)
    p = random_problem(6, 5, 4, rng=rng)
    b = rng.dirichlet(np.ones(6), size=3)
    exact = ac.information_gain(p, b)
    errs = [
        float(np.abs(MonteCarloGain(p.model, s, rng=np.random.default_rng(1))(b) - exact).max())
        for s in (60, 6000, 60000)
    ]
    assert errs[2] < errs[0] / 5 and errs[2] < 2e-3


def test_mean_over_seeds_is_unbiased() -> None:
    rng = np.random.default_rng(3)
    p = random_problem(4, 3, 3, rng=rng)
    b = rng.dirichlet(np.ones(4))
    est = np.mean(
        [MonteCarloGain(p.model, 64, rng=np.random.default_rng(s))(b) for s in range(300)], axis=0
    )
    np.testing.assert_allclose(est, ac.information_gain(p, b), atol=4e-3)


def test_batched_equals_single_and_floor_block_shape() -> None:
    p = random_problem(5, 4, 2, rng=np.random.default_rng(2))
    g = MonteCarloGain(p.model, 32, rng=np.random.default_rng(0))
    b = np.random.default_rng(1).dirichlet(np.ones(5), size=4)
    np.testing.assert_allclose(g(b), np.stack([g(row) for row in b]), atol=1e-14)
    assert g.block.shape == (4 * 32, 5)


def test_common_random_numbers_shrink_the_noise_of_view_differences() -> None:
    # views that are small perturbations of one view: their IG differences are tiny, and
    # matched draws estimate them with far less variance than independent streams
    rng = np.random.default_rng(4)
    base = rng.dirichlet(np.ones(3), size=5).T  # (O, N)
    lik = np.stack([0.95 * base + 0.05 * rng.dirichlet(np.ones(3), size=5).T for _ in range(4)])
    p = ac.Problem(lik)
    b = np.full(5, 0.2)
    diffs = {True: [], False: []}
    for common in (True, False):
        for s in range(40):
            g = MonteCarloGain(p.model, 64, rng=np.random.default_rng(s), common=common)
            v = g(b)
            diffs[common].append(v[1:] - v[0])
    assert np.var(diffs[True], axis=0).sum() < 0.25 * np.var(diffs[False], axis=0).sum()


def test_continuous_feature_model_runs_and_refuses_huge_blocks() -> None:
    model = FeatureModel(
        [Gaussian(mean=[0.0, 1.0, 3.0], std=[1.0, 1.0, 1.0])], visibility=[[1.0], [0.5]]
    )
    g = MonteCarloGain(model, 256, rng=np.random.default_rng(0))
    ig = g(np.array([0.2, 0.3, 0.5]))
    assert ig.shape == (2,) and ig[0] > ig[1] > 0  # the half-visible view tells less
    ref = model.information_gain_with_se(
        np.array([0.2, 0.3, 0.5]), n_samples=4096, rng=np.random.default_rng(1)
    )
    np.testing.assert_allclose(ig, ref.value, atol=0.08)
    with pytest.raises(LimitExceeded, match="n_samples = 256"):
        MonteCarloGain(model, 256, rng=np.random.default_rng(0), max_bytes=1000)
    with pytest.raises(ac.InvalidProblem, match="n_samples"):
        MonteCarloGain(model, 0, rng=np.random.default_rng(0))
