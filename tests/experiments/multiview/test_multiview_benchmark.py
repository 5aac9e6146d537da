"""End to end: the benchmark and the CLI on synthetic trees and on a subset of the real data."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from activeclass.errors import InvalidProblem
from activeclass.experiments.multiview.benchmark import (
    BenchmarkConfig,
    run_benchmark,
    views_to_accuracy,
)
from activeclass.experiments.multiview.cli import main
from activeclass.experiments.multiview.datasets import Manifest, scan_turntable, write_manifest

FAST = ("random", "sweep", "ig-adaptive", "ig-nonadaptive", "ig-cost-aware")


def _check_outputs(out: Path, summary: dict, *, policies: tuple[str, ...], n_views: int) -> None:
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["headline"] == json.loads(json.dumps(summary["headline"]))
    hl = on_disk["headline"]
    assert set(hl["views_to_accuracy"]) == set(policies)
    for p in policies:
        for t in ("0.9", "0.95"):
            k = hl["views_to_accuracy"][p][t]
            assert k is None or 1 <= k <= n_views
        assert set(hl["accuracy_at"][p]) == {"1", "3", "5"}
    assert 0.0 <= hl["single_view_accuracy"] <= 1.0
    acc = [c for c in on_disk["curves"] if c["metric"] == "accuracy"]
    assert {c["policy"] for c in acc} == set(policies)
    for c in acc:
        assert c["n_views"] == list(range(1, n_views + 1))
        assert all(0.0 <= x <= 1.0 for x in c["mean"])
        # the headline is read off the curve
        assert hl["views_to_accuracy"][c["policy"]]["0.9"] == views_to_accuracy(c["mean"], 0.9)
    cost = {c["policy"]: c["mean"] for c in on_disk["curves"] if c["metric"] == "rotation_cost_deg"}
    assert all(np.all(np.diff(v) >= 0) for v in cost.values())  # cumulative rotation
    assert cost["sweep"][0] == 0.0  # sweep starts where the sensor is
    report = (out / "report.md").read_text()
    assert "Single-view accuracy of the split" in report
    assert "confusion matrix" in report
    for m in ("confusion", "kernel", "kernel-iso"):
        assert m in on_disk["observation_model"]["models"]


@pytest.mark.parametrize("setting", ["known", "unknown"])
def test_benchmark_on_synthetic_tree(tmp_path: Path, turntable_tree: Path, setting: str) -> None:
    manifest = write_manifest(scan_turntable(turntable_tree), tmp_path / "m.csv")
    cfg = BenchmarkConfig(
        manifest=str(manifest),
        out=str(tmp_path / "out"),
        setting=setting,
        train_spacing=60,
        episodes=24,
        policies=FAST,
        figures=False,
        descriptor="pixels",
    )
    summary = run_benchmark(cfg)
    _check_outputs(tmp_path / "out", summary, policies=FAST, n_views=6)
    assert summary["dataset"]["n_hypotheses"] == (3 * 6 if setting == "unknown" else 3)
    # the default model is chosen on the training split: the best cross-validated likelihood
    models = summary["observation_model"]["models"]
    best = max(models, key=lambda k: models[k]["cv_loglik"])
    assert summary["observation_model"]["chosen"] == best


def test_benchmark_is_reproducible(tmp_path: Path, turntable_tree: Path) -> None:
    manifest = write_manifest(scan_turntable(turntable_tree), tmp_path / "m.csv")
    runs = []
    for i in range(2):
        cfg = BenchmarkConfig(
            manifest=str(manifest),
            out=str(tmp_path / f"o{i}"),
            train_spacing=90,
            episodes=16,
            policies=("random", "ig-adaptive"),
            figures=False,
            descriptor="pixels",
            seed=3,
        )
        runs.append(run_benchmark(cfg)["curves"])
    assert runs[0] == runs[1]


def test_config_rejects_bad_values(tmp_path: Path) -> None:
    with pytest.raises(InvalidProblem, match="setting"):
        BenchmarkConfig(manifest="m.csv", out="o", setting="sideways")
    with pytest.raises(InvalidProblem, match="episodes"):
        BenchmarkConfig(manifest="m.csv", out="o", episodes=0)
    with pytest.raises(InvalidProblem, match="model"):
        BenchmarkConfig(manifest="m.csv", out="o", model="svm")


def test_cli_manifest_and_benchmark(tmp_path: Path, turntable_tree: Path, capsys) -> None:
    out_csv = tmp_path / "m.csv"
    assert (
        main(
            [
                "dataset",
                "manifest",
                str(turntable_tree),
                "--format",
                "turntable",
                "--out",
                str(out_csv),
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["images"] == 3 * 2 * 24
    rc = main(
        [
            "benchmark",
            "multiview",
            "--manifest",
            str(out_csv),
            "--out",
            str(tmp_path / "b"),
            "--train-spacing",
            "90",
            "--episodes",
            "12",
            "--policies",
            "random,sweep",
            "--no-figures",
            "--descriptor",
            "pixels",
            "--setting",
            "both",
        ]
    )
    assert rc == 0
    assert (tmp_path / "b" / "known" / "summary.json").is_file()
    assert (tmp_path / "b" / "unknown" / "report.md").is_file()
    assert "views to 90%/95%" in capsys.readouterr().out
    # a user error is one line on stderr and exit code 2
    assert (
        main(
            [
                "benchmark",
                "multiview",
                "--manifest",
                str(tmp_path / "none.csv"),
                "--out",
                str(tmp_path / "x"),
            ]
        )
        == 2
    )
    assert "no such file" in capsys.readouterr().err


def _shared_data() -> Path:
    """``<repo>/../shared/data`` or ``$ACTIVECLASS_SHARED_DATA``."""
    env = os.environ.get("ACTIVECLASS_SHARED_DATA")
    if env:
        return Path(env)
    return (Path(__file__).resolve().parents[3] / ".." / "shared" / "data").resolve()


def _turntable_root() -> Path:
    root = _shared_data() / "marine-debris-fls" / "turntable-cropped"
    if not root.is_dir():
        pytest.skip(
            f"real sonar data not found at {root} (set ACTIVECLASS_SHARED_DATA); "
            "the suite passes without it"
        )
    return root


def test_turntable_subset_end_to_end(tmp_path: Path) -> None:
    root = _turntable_root()
    full = scan_turntable(root)
    t = full.table
    keep = t["label"].isin(["can", "large-tire", "plastic-bottle", "wrench"])
    manifest = write_manifest(Manifest(t[keep].reset_index(drop=True)), tmp_path / "m.csv")
    pytest.importorskip("matplotlib")
    cfg = BenchmarkConfig(
        manifest=str(manifest),
        out=str(tmp_path / "out"),
        episodes=48,
        policies=FAST,
        descriptor="pixels",
    )
    summary = run_benchmark(cfg)
    _check_outputs(tmp_path / "out", summary, policies=FAST, n_views=12)
    assert summary["dataset"]["n_classes"] == 4 and summary["dataset"]["n_views"] == 12
    # Known facts of this data: one sequence per (class, pose, crop), 12 sparse views each.
    assert summary["dataset"]["n_test_instances"] == 4 + 2 + 4 + 2
    assert summary["split"]["single_view_accuracy"] > 0.5  # 4 classes: chance is 0.25
    for f in ("accuracy.png", "informativeness_polar.png", "reliability.png"):
        assert (tmp_path / "out" / f).stat().st_size > 1000


def test_every_default_policy_runs(tmp_path: Path, turntable_tree: Path) -> None:
    from activeclass.experiments.multiview.policies import DEFAULT_POLICIES

    manifest = write_manifest(scan_turntable(turntable_tree), tmp_path / "m.csv")
    cfg = BenchmarkConfig(
        manifest=str(manifest),
        out=str(tmp_path / "out"),
        setting="unknown",
        train_spacing=90,
        episodes=8,
        figures=False,
        descriptor="pixels",
    )
    summary = run_benchmark(cfg)
    ran = {c["policy"] for c in summary["curves"]}
    skipped = {p for p in DEFAULT_POLICIES if any(f"policy {p} " in n for n in summary["notes"])}
    assert ran | skipped == set(DEFAULT_POLICIES) and "lookahead-2" in ran
    for c in summary["curves"]:
        # stopped episodes are carried forward: every step averages every episode
        assert len(set(c["n_episodes"])) == 1
