"""End to end: the polyhedra pipeline on tiny settings writes the documented files and keys."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import activeclass as ac
from activeclass.experiments import runner
from activeclass.experiments.polyhedra.experiment import PolyhedraConfig, run


def main(argv: list[str]) -> int:
    """``activeclass reproduce polyhedra ARGV`` (the generated parser)."""
    return runner.main(argv, name="polyhedra")


pytest.importorskip("cv2")
pytest.importorskip("matplotlib")
if not hasattr(ac, "evaluate"):
    pytest.skip(
        "the evaluation harness (ac.evaluate) is not available yet", allow_module_level=True
    )

TINY = PolyhedraConfig(
    resolution=48,
    n_azimuths=4,
    elevations_deg=(0.0, 30.0),
    n_train=2,
    n_test=2,
    n_random=3,
    predict_nodes=200,
    predict_episodes=10,
    check_permutations=2,
)
POLICIES = {"random", "score-nonadaptive", "score-oracle", "ig-nonadaptive", "ig-adaptive"}


def test_tiny_run_writes_documented_outputs(tmp_path: Path) -> None:
    summary = run(tmp_path, seed=1, config=TINY, progress=False)
    out = tmp_path / "polyhedra"
    for name in (
        "fig_4a_correspondences.png",
        "fig_4a_accuracy.png",
        "fig_4b_accuracy.png",
        "examples_features.png",
        "summary.json",
        "report.md",
    ):
        assert (out / name).stat().st_size > 0, name
    data = json.loads((out / "summary.json").read_text())
    assert {"curves", "headline", "config", "detector", "versions"} <= set(data)
    curve_keys = {"experiment", "test_object", "policy", "metric", "n_views", "mean", "sd"}
    for c in data["curves"]:
        assert curve_keys <= set(c)
        assert c["n_views"] == list(range(1, 9))
        assert len(c["mean"]) == len(c["sd"]) == 8
        assert all(s >= 0 for s in c["sd"])
    seen = {(c["experiment"], c["test_object"], c["metric"], c["policy"]) for c in data["curves"]}
    for exp in ("4a", "4b"):
        for obj in ("cube", "tetrahedron"):
            for metric in ("correct_correspondences", "accuracy"):
                assert {(exp, obj, metric, p) for p in POLICIES} <= seen
    # cumulative counts never decrease; accuracies are fractions; after all views every
    # policy that looks at every view (EC2 may stop once it has cut every edge) has seen the
    # same views of the same instances, so totals coincide
    for c in data["curves"]:
        m = np.asarray(c["mean"])
        if c["metric"] == "correct_correspondences":
            assert (np.diff(m) >= -1e-9).all()
        else:
            assert ((m >= 0) & (m <= 1)).all()
    for exp in ("4a", "4b"):
        finals = {
            c["mean"][-1]
            for c in data["curves"]
            if c["experiment"] == exp
            and c["test_object"] == "cube"
            and c["metric"] == "correct_correspondences"
            and c["policy"] in POLICIES
        }
        assert max(finals) - min(finals) < 1e-9
    head = data["headline"]
    assert head["detector"] in {"surf", "sift"}
    gain = head["gain_over_random_correct_correspondences"]["ig-nonadaptive"]["pooled"]
    assert {"best_relative_gain", "at_n_views"} <= set(gain)
    assert set(head["accuracy"]["4b"]["cube"]["ig-adaptive"]) == {"3_views", "6_views"}
    report = (out / "report.md").read_text()
    assert "35%" in report
    assert summary.out_dir == out and len(summary.files) == 7
    # the model's predicted curves beside the measured ones (issue 23 item 7)
    assert (out / "fig_predicted_vs_measured.png").stat().st_size > 0
    pvm = data["predicted_vs_measured"]
    rows = {
        (r["experiment"], r["test_object"], r["policy"], r["metric"]): r for r in pvm["comparison"]
    }
    for exp in ("4a", "4b"):
        for obj in ("cube", "tetrahedron"):
            for p in POLICIES:
                r = rows[(exp, obj, p, "accuracy")]
                assert r["n_views"] == list(range(1, 9))
                assert all(0 <= m <= 1 for m in r["predicted"])
                assert set(r["method"]) <= {"exact", "simulated"}
                np.testing.assert_allclose(
                    r["difference"], np.subtract(r["measured"], r["predicted"])
                )
    # the measured side is the summary's accuracy curves (with s.e. clustered by instance)
    for c in data["curves"]:
        r = rows.get((c["experiment"], c["test_object"], c["policy"], c["metric"]))
        if r is not None:
            np.testing.assert_allclose(r["measured"], c["mean"])
    tie = head["predicted_vs_measured"]["five_class_tie"]
    assert tie["n_views"] == 2 and {"predicted", "test_world", "measured"} <= set(
        tie["all classes"]
    )
    checks = data["model_checks"]
    assert {"dependence", "calibration", "calibration_cv_alpha", "shift", "adaptivity_gap"} <= set(
        checks
    )
    assert "## Which assumption breaks? (model checks)" in report
    assert "Predicted by the learned model vs measured" in report


def test_cache_reuse_gives_identical_results(tmp_path: Path) -> None:
    cfg = PolyhedraConfig(**{**TINY.__dict__, "extras": False})
    first = run(tmp_path, seed=2, config=cfg, progress=False)
    assert any((tmp_path / ".cache").glob("correspondences-test-*.npz"))
    second = run(tmp_path, seed=2, config=cfg, progress=False)
    assert first.curves == second.curves


def test_cli_quick_flag_with_tiny_overrides(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    code = main(
        [
            "--out",
            str(tmp_path),
            "--quick",
            "--resolution",
            "40",
            "--n-train",
            "2",
            "--n-test",
            "1",
            "--n-random",
            "2",
            "--no-extras",
            "--no-progress",
        ]
    )
    assert code == 0
    assert "best gain over random" in capsys.readouterr().out
    data = json.loads((tmp_path / "polyhedra" / "summary.json").read_text())
    assert data["quick"] is True and data["config"]["resolution"] == 40


def test_cli_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["--out", str(tmp_path), "--n-train", "0", "--no-progress"]) == 2
    assert "n_train must be a positive integer, got 0" in capsys.readouterr().err
    assert main(["--out", str(tmp_path), "--alpha", "-1", "--no-progress"]) == 2
    assert "expected a number > 0 or 'cv', got '-1'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"n_train": 0}, "n_train must be a positive integer"),
        ({"n_random": 1.5}, "n_random must be a positive integer"),
        ({"test_objects": ("sphere",)}, r"test_objects\[0\] = 'sphere'"),
        ({"distance": 0.5}, "distance must exceed 1 m"),
        ({"alpha": "loo"}, "alpha must be a number > 0 or 'cv'"),
        ({"alpha": 0.0}, "alpha must be a number > 0 or 'cv'"),
        ({"alpha": "cv", "n_train": 1}, "needs n_train >= 2"),
        ({"predict_views": 0}, "predict_views must be a positive integer or None"),
        ({"predict_nodes": True}, "predict_nodes must be a positive integer"),
    ],
)
def test_bad_settings_are_invalid_arguments_not_problems(change, match) -> None:
    with pytest.raises(ac.InvalidArgument, match=match) as info:
        PolyhedraConfig.quick(**change)
    assert not isinstance(info.value, ac.InvalidProblem)  # settings, not the model
