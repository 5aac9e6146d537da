"""The sonar experiment end to end (``run``, the ``reproduce sonar`` command, several seeds),
with tiny settings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from activeclass.experiments import runner
from activeclass.experiments.sonar.config import ORDERING_POLICIES, SonarSettings
from activeclass.experiments.sonar.data import write_log_dir
from activeclass.experiments.sonar.evaluation import run_orderings
from activeclass.experiments.sonar.experiment import run, simulate_data


def main(argv: list[str]) -> int:
    """``activeclass reproduce sonar ARGV`` (the generated parser)."""
    return runner.main(argv, name="sonar")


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
        "predicted_vs_measured.png",
        "detection_predicted_vs_measured.png",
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
    # the model's prediction beside the measurement: headline, and the curves in comparison
    pvm = hl["predicted_vs_measured"]
    assert set(pvm["views_to_target"]["15_pixels"]) == set(ORDERING_POLICIES)
    assert "path-rh" not in pvm["detection"] and "ig-adaptive" in pvm["detection"]
    errors = pvm["detection"]["ig-adaptive"]["absent"]["error_rate"]
    assert 0 <= errors["predicted"] <= 1 and errors["measured"] == pytest.approx(
        next(r for r in det if r["policy"] == "ig-adaptive")["false_alarm_rate"]
    )
    rows = doc["predicted_vs_measured"]["comparison"]
    assert {r["experiment"] for r in rows} == {"sonar-orderings", "sonar-detection"}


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


def test_a_bad_option_on_the_command_line_is_an_invalid_argument() -> None:
    import argparse

    from activeclass.errors import InvalidArgument, InvalidProblem
    from activeclass.experiments.sonar.experiment import SonarExperiment

    args = argparse.Namespace(quick=True, n_random=0, repeats=None, log_dir=None)
    with pytest.raises(InvalidArgument, match="--n-random must be >= 1, got 0") as info:
        SonarExperiment().config_from_args(args)
    assert not isinstance(info.value, InvalidProblem)
