"""The planning bench rows: their references and smoke runs (timings are never asserted)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from activeclass.bench import planning, suite


def test_bounds_meet_the_exact_solver_on_the_rows_instances() -> None:
    assert planning._exact_agreement(np.random.default_rng(18)) <= 1e-9


def test_call_overhead_row_checks_its_bare_reference() -> None:
    from activeclass.observation import _kernels

    res = planning.row_call_overhead(quick=True)
    assert res["small_ig_vs_matvec"] == res["small_ig_call_s"] / res["small_matvec_s"]
    assert res["small_bare_numpy_ig_s"] > 0
    assert res["small_ig_kernel"] is (_kernels is not None)
    assert res["small_ig_numpy_call_s"] > 0 and res["small_ig_numpy_vs_matvec"] > 0
    for n in (100, 1000):
        assert res[f"ig_call_s_n{n}"] > 0
        assert res[f"ig_vs_matvec_n{n}"] > 0 and res[f"ig_numpy_vs_public_n{n}"] > 0


@pytest.mark.parametrize("o", [1, 2, 3, 6])
def test_information_gain_equals_its_pre_overhead_cut_reference_bit_for_bit(o: int) -> None:
    """The numpy path bit for bit; the public call (the compiled kernel when built) to 1e-13."""
    import activeclass as ac
    from activeclass.belief import as_probs
    from activeclass.bench.core import random_problem
    from activeclass.objectives import _numpy_information_gain

    rng = np.random.default_rng(o)
    p = random_problem(7, 9, o, rng=rng)
    probs = rng.dirichlet(np.full(7, 0.5), size=33)
    probs[0] = np.eye(7)[2]  # a certain belief: zero terms and clipping
    for b in (probs, probs[0], probs[5]):
        checked = as_probs(p, b)  # the public call checks and renormalizes, then computes
        ref = planning.reference_information_gain(p, checked)
        np.testing.assert_array_equal(_numpy_information_gain(p, b), ref)
        # IG is a difference of O(1) entropies: a few ulps of them is the absolute floor
        np.testing.assert_allclose(ac.information_gain(p, b), ref, rtol=1e-13, atol=1e-14)
        belief = ac.Belief.from_probs(b)
        ref = planning.reference_information_gain(p, belief.probs)
        np.testing.assert_array_equal(_numpy_information_gain(p, belief), ref)
        np.testing.assert_allclose(ac.information_gain(p, belief), ref, rtol=1e-13, atol=1e-14)


def test_timing_split_sums_the_stage_records(tmp_path) -> None:
    def rec(wall, timings):
        return {"record": {"wall_s": wall, "timings": timings}}

    stages = [
        rec(
            4.0,
            {
                "total_s": 4.0,
                "planning_s": 2.0,
                "rendering_and_features_s": 1.5,
                "figures_s": 0.5,
                "other_s": 0.0,
            },
        ),
        rec(3.0, {"total_s": 3.0, "planning_s": 0.75, "figures_s": 0.25, "other_s": 2.0}),
        rec(9.0, None),  # a stage without a split counts whole
    ]
    (tmp_path / "index.json").write_text(json.dumps({"stages": stages}))
    assert suite._timing_split(tmp_path) == {
        "planning_s": 2.75,
        "rendering_and_features_s": 1.5,
        "figures_s": 0.75,
        "other_s": 2.0,
        "unsplit_stage_s": 9.0,
    }
    assert suite._timing_split(tmp_path / "missing")["planning_s"] == 0.0


def test_pomdp_comparison_with_map_rollouts_runs_on_a_tiny_setting() -> None:
    pytest.importorskip("pomdp_py")
    from activeclass.bench.pomdp_compare import compare

    p = suite._random_problem(3, 5, 2, seed=0)
    r = compare(p, 2, n_episodes=3, num_sims=50, seed=1, rollout="map")
    assert r.rollout == "map" and r.num_sims == 50
    assert 0 <= r.pouct_correct <= 3 and r.ours_s_per_decision > 0
