"""The sonar experiment end to end, through the library's harness, with tiny settings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from activeclass.experiments import runner
from activeclass.experiments.sonar.data import write_log_dir
from activeclass.experiments.sonar.experiment import (
    ORDERING_POLICIES,
    SonarSettings,
    build_detection_problem,
    run,
    run_orderings,
    simulate_data,
)
from activeclass.experiments.sonar.pipeline import cumulative_curves, orderings


def main(argv: list[str]) -> int:
    """``activeclass reproduce sonar ARGV`` (the generated parser)."""
    return runner.main(argv, name="sonar")


@pytest.fixture(scope="module")
def tiny_data():  # type: ignore[no-untyped-def]
    return simulate_data(SonarSettings.tiny(), rng=np.random.default_rng(0))


def test_harness_curves_equal_direct_orderings(tiny_data) -> None:  # type: ignore[no-untyped-def]
    settings = SonarSettings.tiny()
    res, problem = run_orderings(tiny_data, settings, seed=1)
    direct = orderings(
        res.predicted,
        tiny_data.test.poses,
        res.target_position,
        rng=np.random.default_rng(0),
        n_random=settings.n_random,
    )
    by_name = {c["policy"]: c for c in res.curves}
    assert set(by_name) == set(ORDERING_POLICIES)
    for name in ("predicted-informativeness", "initial", "min-distance", "max-angle"):
        expected = cumulative_curves(direct[name], res.correct)[0]
        np.testing.assert_allclose(by_name[name]["mean"][1:], expected)
        assert by_name[name]["n_views"] == list(range(problem.n_views + 1))
    # Random orderings: every curve ends at the total; the mean is linear in expectation.
    rnd = by_name["random"]
    assert rnd["n_episodes"][-1] == settings.n_random
    np.testing.assert_allclose(rnd["mean"][-1], res.correct.sum())
    assert rnd["sd"][-1] == pytest.approx(0.0, abs=1e-9)
    # The predicted ordering is at least as good as random at the start when it predicts
    # the informative frames (tiny data: the target is seen in a handful of frames).
    assert by_name["predicted-informativeness"]["mean"][3] >= rnd["mean"][3]


def test_detection_problem_is_a_valid_model(tiny_data) -> None:  # type: ignore[no-untyped-def]
    settings = SonarSettings.tiny()
    res, problem = run_orderings(tiny_data, settings, seed=0)
    p = build_detection_problem(tiny_data, res.threshold.threshold, res.regressor, settings)
    lik = p.likelihood
    np.testing.assert_array_equal(problem.likelihood, lik)  # the problem the harness ran
    assert lik.shape == (tiny_data.test.n_frames, len(settings.outcome_edges) + 1, 2)
    np.testing.assert_allclose(lik.sum(axis=1), 1.0)
    assert np.all(lik > 0)
    # Absent: the same at every view. Present: detections are more likely than under
    # "absent" at the view predicted to see the target best.
    np.testing.assert_allclose(lik[:, :, 0], lik[:1, :, 0].repeat(lik.shape[0], axis=0))
    best = int(np.argmax(res.predicted))
    assert lik[best, 1:, 1].sum() > lik[best, 1:, 0].sum()
    tc = p.travel_costs
    np.testing.assert_allclose(tc, tc.T)
    assert np.all(np.diag(tc) == 0) and np.all(p.start_costs >= 0)
    assert p.loss[0, 1] == settings.miss_cost and p.loss[1, 0] == settings.false_alarm_cost


def test_run_end_to_end_writes_figures_and_summary(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    head = run(tmp_path, settings=SonarSettings.tiny(), seed=0)
    out = tmp_path / "sonar"
    for name in (
        "performance.png",
        "performance.svg",
        "strip.png",
        "examples.png",
        "detection.png",
        "summary.json",
        "orderings.csv",
    ):
        assert (out / name).stat().st_size > 0, name
    doc = json.loads((out / "summary.json").read_text())
    policies = {c["policy"] for c in doc["curves"]}
    assert policies == set(ORDERING_POLICIES)
    for c in doc["curves"]:
        assert c["experiment"] == "sonar" and c["metric"] == "correct_target_pixels"
        assert len(c["n_views"]) == len(c["mean"]) == len(c["sd"])
        assert np.all(np.diff(c["mean"]) >= 0)  # cumulative
    hl = doc["headline"]
    assert set(hl["views_to_target"]) == {"15_pixels", "25_percent", "50_percent"}
    assert hl["views_to_target"] == head["views_to_target"]
    # Headline views agree with the curves they summarize.
    curve = next(c for c in doc["curves"] if c["policy"] == "predicted-informativeness")
    v = hl["views_to_target"]["25_percent"]["predicted-informativeness"]
    if v is not None:
        k = curve["n_views"].index(int(v))
        assert curve["mean"][k] >= hl["targets"]["25_percent"] > curve["mean"][k - 1]
    det = hl["detection"]["policies"]
    assert {r["policy"] for r in det} >= {"ig-adaptive", "cost-aware", "path-rh", "random"}
    assert all(0 <= r["error_rate"] <= 1 for r in det)


def test_cli_runs_the_same_pipeline_on_a_log_directory(tmp_path: Path, tiny_data) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("matplotlib")
    logs = write_log_dir(tiny_data, tmp_path / "logs")
    code = main(
        ["--data", str(logs), "--out", str(tmp_path / "out"), "--quick", "--n-random", "10"]
    )
    assert code == 0
    doc = json.loads((tmp_path / "out" / "sonar" / "summary.json").read_text())
    assert doc["headline"]["source"] == str(logs)
    assert doc["headline"]["test_frames"] == tiny_data.test.n_frames
    # A missing directory is a user error (exit 2), not a traceback.
    assert main(["--data", str(tmp_path / "missing"), "--out", str(tmp_path / "o2")]) == 2
    assert main(["--repeats", "0", "--out", str(tmp_path / "o3")]) == 2
    assert main(["--n-random", "0", "--out", str(tmp_path / "o4")]) == 2


def test_orderings_use_an_estimated_target_position_when_none_is_given(tiny_data) -> None:  # type: ignore[no-untyped-def]
    from dataclasses import replace

    settings = SonarSettings.tiny()
    res, _ = run_orderings(replace(tiny_data, target_position=None), settings, seed=0)
    assert res.target_position is not None
    assert np.linalg.norm(res.target_position[:2] - tiny_data.target_position[:2]) < 0.5
    assert {c["policy"] for c in res.curves} == set(ORDERING_POLICIES)
    # Without a target position or a sonar geometry, the two geometric orderings drop out.
    res2, _ = run_orderings(replace(tiny_data, target_position=None, config=None), settings, seed=0)
    assert {c["policy"] for c in res2.curves} == {
        "predicted-informativeness",
        "random",
        "initial",
    }


def test_across_seeds_reproduces_the_single_run() -> None:
    from activeclass.experiments.sonar.experiment import _data_rng, across_seeds

    settings = SonarSettings.tiny()
    acr = across_seeds(settings, [0, 1])
    # A run's data also has the detection passes; train and test are drawn first, so the
    # ordering results do not depend on them.
    full = simulate_data(settings, rng=_data_rng(0))
    res, _ = run_orderings(full, settings, seed=0)
    for tname, row in res.views_to_target.items():
        for name, v in row.items():
            assert acr["views_to_target"][tname][name][0] == v
    assert acr["total_correct_target_pixels"][0] == int(res.correct.sum())
    assert acr["seeds"] == [0, 1]
    assert len(acr["reduction_vs_random"]["50_percent"]) == 2


def test_bad_options_are_invalid_arguments_not_problems() -> None:
    import argparse

    from activeclass.errors import InvalidArgument, InvalidProblem
    from activeclass.experiments.sonar.experiment import SonarExperiment, SonarRun

    exp = SonarExperiment()
    args = argparse.Namespace(quick=True, n_random=0, repeats=None, log_dir=None)
    for make, match in (
        (lambda: SonarRun(repeats=0), "--repeats must be >= 1, got 0"),
        (lambda: exp.config_from_args(args), "--n-random must be >= 1, got 0"),
        (lambda: SonarSettings(count="pixels"), "count must be 'labelled' or 'correct'"),
    ):
        with pytest.raises(InvalidArgument, match=match) as info:
            make()
        assert not isinstance(info.value, InvalidProblem)
