"""``activeclass theory ...`` end to end on small settings."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from activeclass.theory.cli import register


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="activeclass")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return int(args.func(args))


def test_gap(capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["theory", "gap", "--n", "8"]) == 0
    out = capsys.readouterr().out
    assert "optimal adaptive expected cost:          3" in out
    assert "optimal fixed set (all taken):           7" in out
    assert "take F1" in out


def test_optimal_on_a_problem_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    io = pytest.importorskip("activeclass.io")
    from activeclass.theory import binary_search_instance

    path = io.save_problem(binary_search_instance(4), tmp_path / "bs4.yaml")
    assert _run(["theory", "optimal", str(path), "--tau", "0"]) == 0
    out = capsys.readouterr().out
    assert "expected cost 2" in out and "decide h3" in out
    assert _run(["theory", "optimal", str(path), "--fixed"]) == 0
    assert "fixed-set optimum" in capsys.readouterr().out


def test_missing_file_is_a_clean_error(tmp_path: Path) -> None:
    import activeclass as ac

    with pytest.raises(ac.InvalidProblem, match="no such file"):
        _run(["theory", "optimal", str(tmp_path / "nope.yaml")])


def test_figures(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "fig"
    assert _run(["theory", "figures", "--out", str(out), "--n-instances", "1", "--max-n", "8"]) == 0
    for name in (
        "theorem_gap.png",
        "gap_study.png",
        "ec2_vs_ig.png",
        "gap_study.csv",
        "theorem_costs.csv",
        "summary.json",
    ):
        assert (out / name).stat().st_size > 0
    doc = json.loads((out / "summary.json").read_text())
    # the same headline schema as `reproduce theory` (activeclass.theory.experiment)
    last = doc["headline"]["instances"][-1]
    assert (last["n_hypotheses"], last["adaptive_cost"], last["fixed_set_cost"]) == (8, 3.0, 7.0)
    risk = doc["headline"]["class_pose_expected_risk_by_views"]
    ec2, ig = np.array(risk["ec2"]), np.array(risk["ig-adaptive"])
    assert np.argmax(ec2 < 0.1) < np.argmax(ig < 0.1)
