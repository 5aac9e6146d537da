"""End to end: the benchmark protocol, the CLI and the experiment, on synthetic trees and on a
subset of the real data (skipped without it)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from activeclass.experiments.multiview.benchmark import run_benchmark
from activeclass.experiments.multiview.cli import main
from activeclass.experiments.multiview.config import MultiviewConfig
from activeclass.experiments.multiview.datasets import Manifest, scan_turntable, write_manifest
from activeclass.experiments.multiview.runs import BenchmarkRun, plan_runs
from activeclass.experiments.multiview.selection import choose_by_decisions
from activeclass.report import views_to_reach

FAST = ("random", "ig-first-then-random", "ig-adaptive", "sweep")


def _run(manifest: Path, out: Path, *, setting: str = "known", seed: int = 0, **options):
    """The one run of a manifest under one setting, written to ``out`` itself."""
    cfg = MultiviewConfig(datasets=(), manifest=str(manifest), settings=(setting,), **options)
    runs, absent = plan_runs(cfg, data_dir=None, out=out, seed=seed, nested=False)
    assert len(runs) == 1 and absent == [] and runs[0].out == out
    return runs[0]


def _check_outputs(out: Path, summary: dict, *, policies: tuple[str, ...], n_views: int) -> None:
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["headline"] == json.loads(json.dumps(summary["headline"]))
    hl = on_disk["headline"]
    assert set(hl["views_to_accuracy"]) == set(policies)
    acc = [c for c in on_disk["curves"] if c["metric"] == "accuracy"]
    assert {c["policy"] for c in acc} == set(policies)
    for c in acc:
        assert c["n_views"] == list(range(1, n_views + 1))
        assert all(0.0 <= x <= 1.0 for x in c["mean"])
        # the headline is read off the curve
        assert hl["views_to_accuracy"][c["policy"]]["0.9"] == views_to_reach(c, 0.9)
    cost = {c["policy"]: c["mean"] for c in on_disk["curves"] if c["metric"] == "rotation_cost_deg"}
    assert all(np.all(np.diff(v) >= 0) for v in cost.values())  # cumulative rotation
    if "sweep" in cost:
        assert cost["sweep"][0] == 0.0  # sweep starts where the sensor is
    pd_rows = on_disk["paired_differences"]
    assert {r["policy"] for r in pd_rows} == set(policies) - {"random"}
    for r in pd_rows:
        assert r["difference"] == pytest.approx(r["accuracy"] - r["accuracy_baseline"])
    assert all(0.0 <= v <= 1.0 for v in hl["oracle_accuracy_at"].values())
    report = (out / "report.md").read_text()
    assert "Paired differences against random" in report and "hindsight oracle" in report


@pytest.mark.parametrize(
    ("setting", "select_pose"), [("known", "known"), ("unknown", "known"), ("unknown", "run")]
)
def test_benchmark_on_synthetic_tree(
    tmp_path: Path, turntable_tree: Path, setting: str, select_pose: str
) -> None:
    manifest = write_manifest(scan_turntable(turntable_tree), tmp_path / "m.csv")
    run = _run(
        manifest,
        tmp_path / "out",
        setting=setting,
        select_pose=select_pose,
        train_spacing=60,
        episodes=12,
        replicates=2,
        policies=FAST,
        candidates=("templates-wpixels", "kde-pixels", "logreg-pixels", "confusion"),
        figures=False,
    )
    summary = run_benchmark(run)
    assert summary["config"]["manifest"] == str(manifest)  # read, not written again
    assert not (tmp_path / "out" / "manifest.csv").exists()
    _check_outputs(tmp_path / "out", summary, policies=FAST, n_views=6)
    for rep in summary["replicates"]:
        for name, m in rep["models"].items():
            rho = m["spearman_cells_vs_test_accuracy"]
            assert rho is None or -1.0 <= rho <= 1.0, name
        kde = rep["models"]["kde-pixels"]["params"]
        assert kde["bandwidth"] > 0 and 0 < kde["floor"] <= 1
    assert summary["dataset"]["n_hypotheses"] == (3 * 6 if setting == "unknown" else 3)
    assert len(summary["replicates"]) == 2
    offsets = [r["offset_deg"] for r in summary["replicates"]]
    assert offsets == [0.0, 30.0]  # the yaw grid shifts by spacing / replicates
    for rep in summary["replicates"]:
        # the default model is chosen on the training split by the planner's held-out replay
        models = rep["models"]
        held = {k: m["heldout"] for k, m in models.items()}
        assert rep["selection"]["rule"] == "decisions"
        name, why, trusted = choose_by_decisions(held, models)
        assert rep["chosen_model"] == name and rep["selection"]["why"] == why
        assert rep["selection"]["planner_trusted"] is trusted
        for h in held.values():
            if "error" not in h:
                assert set(h["accuracy"]) == {"random", "ig-adaptive"}
                assert len(h["z"]) == 4
                # the check: ig-adaptive at least matches random over 1..4 held-out views,
                # and its per-view IG does not rank the held-out accuracy backwards
                rho = h["spearman_ig_vs_heldout_accuracy"]
                matches = h["difference_mean_1_to_k"] >= -1e-12
                assert h["passes"] is (matches and not (rho is not None and rho < 0))
    assert summary["headline"]["planner_trusted"] == [
        r["selection"]["planner_trusted"] for r in summary["replicates"]
    ]
    # confidence stopping, the planner-value table, predicted against measured, the title
    stop = summary["stopping"]
    assert stop["threshold"] == 0.05 and stop["cap"] == 6
    for p in stop["policies"]:
        assert 1 <= p["views"] <= 6 and 0 <= p["accuracy"] <= 1 and 0 <= p["reached"] <= 1
    assert set(summary["planner_value"]) == {
        "templates-wpixels", "kde-pixels", "logreg-pixels", "confusion",
    }  # fmt: skip
    for row in summary["planner_value"].values():
        assert "error" in row or len(row["random"]) == len(row["z"]) == 4
        if "error" in row:
            continue
        assert set(row["views_to_95"]) == {"random", "ig-adaptive"}
        for pol, k in row["views_to_95"].items():  # the first of 1..4 at 95%, or None
            reached = [i + 1 for i, a in enumerate(row[pol]) if a >= 0.95]
            assert k == (reached[0] if reached else None)
    assert set(summary["predicted"]["policies"]) == set(FAST)
    assert summary["title"].startswith("Multi-view active classification on manifest")
    report = (tmp_path / "out" / "report.md").read_text()
    for section in ("Confidence stopping", "Planner value", "Predicted against measured",
                    "Model selection on held-out"):  # fmt: skip
        assert section in report
    # the held-out replays choose in the known-pose setting unless --select-pose run
    replay_pose = setting if select_pose == "run" else "known"
    assert f"The replays run in the {replay_pose}-pose setting" in report


def test_benchmark_is_reproducible(tmp_path: Path, turntable_tree: Path) -> None:
    manifest = write_manifest(scan_turntable(turntable_tree), tmp_path / "m.csv")
    runs = []
    for i in range(2):
        run = _run(
            manifest,
            tmp_path / f"o{i}",
            seed=3,
            train_spacing=90,
            episodes=8,
            replicates=1,
            policies=("random", "ig-adaptive"),
            candidates=("templates-wpixels",),
            figures=False,
        )
        runs.append(run_benchmark(run)["curves"])
    assert runs[0] == runs[1]


def test_unsupported_policies_are_skipped_with_their_reason(
    tmp_path: Path, turntable_tree: Path
) -> None:
    # the templates' outcomes are score vectors: exact lookahead (it enumerates outcomes) and
    # ec2 (a table) say so through supports(); the sampled lookahead draws outcomes from the
    # model and runs. Before the capability, every lookahead* was skipped by its name, and
    # lookahead-1-s4 with it.
    manifest = write_manifest(scan_turntable(turntable_tree), tmp_path / "m.csv")
    run = _run(
        manifest,
        tmp_path / "out",
        train_spacing=90,
        episodes=6,
        replicates=1,
        model="templates-wpixels",
        candidates=("templates-wpixels",),
        policies=("random", "lookahead-2", "ec2", "lookahead-1-s4", "ig-adaptive"),
        figures=False,
    )
    summary = run_benchmark(run)
    skipped = summary["skipped_policies"]
    assert set(skipped) == {"lookahead-2", "ec2"}
    assert "enumerates every outcome" in skipped["lookahead-2"]
    assert "SoftScoreModel" in skipped["lookahead-2"] and "tabular" in skipped["ec2"]
    ran = {c["policy"] for c in summary["curves"]}
    assert ran == {"random", "lookahead-1-s4", "ig-adaptive"}
    # lookahead-1-s4 is in the lookahead family: the episode cap applies to it (6 < 100: none)
    assert summary["timings"]["lookahead-1-s4"]["seconds"] >= 0
    stages = {"descriptors", "fit templates-wpixels", "score candidates", "choose model",
              "problems", "replay", "planner table", "oracle"}  # fmt: skip
    assert stages | {f"replay {p}" for p in ran} == set(summary["stages"])
    report = (tmp_path / "out" / "report.md").read_text()
    assert (
        "## Skipped policies" in report
        and "lookahead-1-s4" not in report.split("## Skipped")[1].split("##")[0]
    )


def test_lookahead_episode_cap_is_by_family(tmp_path: Path, turntable_tree: Path) -> None:
    manifest = write_manifest(scan_turntable(turntable_tree), tmp_path / "m.csv")
    run = _run(
        manifest,
        tmp_path / "out",
        train_spacing=90,
        episodes=8,
        replicates=1,
        candidates=("confusion",),
        policies=("random", "lookahead-1-s4", "lookahead-1"),
        lookahead_episodes=3,
        figures=False,
    )
    summary = run_benchmark(run)
    assert summary["skipped_policies"] == {}  # a table: both lookaheads run
    per = {c["policy"]: c["n_episodes"][0] for c in summary["curves"] if c["metric"] == "accuracy"}
    assert per == {"random": 8, "lookahead-1-s4": 3, "lookahead-1": 3}
    assert any("lookahead-1-s4: the first 3 episodes" in n for n in summary["notes"])


def _bad_manifests(tmp_path: Path, turntable_tree: Path) -> dict[str, tuple[Path, str]]:
    from PIL import Image

    full = scan_turntable(turntable_tree).table
    out: dict[str, tuple[Path, str]] = {}
    one = full[full["label"] == "alpha"].reset_index(drop=True)
    out["one class"] = (write_manifest(Manifest(one), tmp_path / "one.csv"), "only one class")
    missing = full.copy()
    missing.loc[5, "path"] = str(tmp_path / "gone.png")
    out["missing"] = (write_manifest(Manifest(missing), tmp_path / "missing.csv"), "no such file")
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not a png at all")
    unreadable = full.copy()
    unreadable.loc[0, "path"] = str(junk)
    out["unreadable"] = (
        write_manifest(Manifest(unreadable), tmp_path / "unreadable.csv"),
        r"manifest row 0: image .* not a readable image",
    )
    # a decompression bomb: a tiny file whose header claims 5000 x 5000 pixels (PIL itself
    # only warns below 89M pixels; our cap refuses it before decoding)
    bomb = tmp_path / "bomb.png"
    Image.new("1", (5000, 5000)).save(bomb, optimize=True)
    assert bomb.stat().st_size < 1_000_000
    bombed = full.copy()
    bombed.loc[0, "path"] = str(bomb)
    out["bomb"] = (
        write_manifest(Manifest(bombed), tmp_path / "bomb.csv"),
        r"manifest row 0: .*5000 x 5000 pixels is above the limit",
    )
    return out


@pytest.mark.parametrize("case", ["one class", "missing", "unreadable", "bomb"])
def test_bad_input_is_one_line_exit_2_and_nothing_written(
    tmp_path: Path, turntable_tree: Path, case: str, capsys: pytest.CaptureFixture[str]
) -> None:
    manifest, match = _bad_manifests(tmp_path, turntable_tree)[case]
    out = tmp_path / "out"
    rc = main(
        [
            "benchmark",
            "multiview",
            "--manifest",
            str(manifest),
            "--out",
            str(out),
            "--train-spacing",
            "90",
            "--episodes",
            "4",
            "--replicates",
            "1",
            "--no-figures",
            "--no-progress",
            "--policies",
            "random",
        ]
    )
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("activeclass: error:") and len(err.strip().splitlines()) == 1
    import re

    assert re.search(match, err), err
    assert not out.exists()  # nothing written half-way


def test_mixed_sizes_and_modes_are_read(tmp_path: Path) -> None:
    from PIL import Image

    from activeclass.experiments.multiview.datasets import load_images

    a, b = tmp_path / "a.png", tmp_path / "b.png"
    Image.new("RGB", (10, 7), (255, 0, 0)).save(a)
    Image.new("L", (5, 9), 128).save(b)
    imgs = load_images([str(a), str(b)], rows=[3, 4])
    assert imgs[0].shape == (7, 10) and imgs[1].shape == (9, 5)
    assert 0.0 <= imgs[0].min() and imgs[1].max() <= 1.0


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
            "6",
            "--replicates",
            "1",
            "--policies",
            "random,sweep",
            "--no-figures",
            "--no-progress",
            "--candidates",
            "templates-wpixels,confusion",
            "--setting",
            "both",
        ]
    )
    assert rc == 0
    assert (tmp_path / "b" / "known" / "summary.json").is_file()
    assert (tmp_path / "b" / "unknown" / "report.md").is_file()
    assert "views to 90%/95%" in capsys.readouterr().out
    rc = main(
        [
            "benchmark",
            "turntable",
            "--data",
            str(turntable_tree),
            "--out",
            str(tmp_path / "t"),
            "--train-spacing",
            "90",
            "--episodes",
            "4",
            "--replicates",
            "1",
            "--policies",
            "random",
            "--no-figures",
            "--no-progress",
            "--candidates",
            "confusion",
        ]
    )
    assert rc == 0 and (tmp_path / "t" / "manifest.csv").is_file()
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


def test_experiment_runs_on_a_shared_data_layout(tmp_path: Path) -> None:
    pytest.importorskip("PIL")
    from activeclass.experiments import protocol
    from activeclass.experiments.multiview.experiment import MultiviewExperiment

    from .conftest import write_turntable

    data = tmp_path / "data"
    write_turntable(data / "marine-debris-fls" / "turntable-cropped")
    exp = MultiviewExperiment()
    assert exp.name == "multiview" and protocol.BUILTIN["multiview"].endswith("MultiviewExperiment")
    cfg = MultiviewConfig(
        datasets=("turntable", "coil20"),
        settings=("known",),
        episodes=6,
        replicates=1,
        policies=("random", "ig-adaptive"),
        candidates=("logreg-pixels", "confusion"),
        figures=False,
    )
    ctx = protocol.RunContext(out=tmp_path / "out", data_dir=data, progress=False)
    summary = exp.run(ctx, cfg)
    assert set(summary["headline"]["runs"]) == {"turntable-known"}
    assert summary["headline"]["datasets_absent"] == ["coil20"]
    on_disk = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert {c["experiment"] for c in on_disk["curves"]} == {"multiview-turntable-known"}
    rows = exp.claims(on_disk)
    assert len(rows) == 1 and rows[0].claim == "views-pay-on-real-data"
    assert rows[0].verdict in ("reproduced", "partly", "not reproduced")
    trusted = on_disk["headline"]["runs"]["turntable-known"]["planner_trusted"]
    assert len(trusted) == 1 and trusted[0] in (True, False)
    assert ("planner check failed" in rows[0].ours) is (trusted[0] is False)
    with pytest.raises(
        protocol.ExperimentSkipped, match="real multi-view data not found: nothing under"
    ):
        exp.run(protocol.RunContext(out=tmp_path / "o2", data_dir=tmp_path / "nothing"), cfg)
    assert MultiviewConfig.quick().replicates == 1 and not MultiviewConfig.quick().planner_table


def _shared_data() -> Path:
    """``<repo>/../shared/data`` or ``$ACTIVECLASS_SHARED_DATA``."""
    env = os.environ.get("ACTIVECLASS_SHARED_DATA")
    if env:
        return Path(env)
    return (Path(__file__).resolve().parents[3] / ".." / "shared" / "data").resolve()


def test_turntable_subset_end_to_end(tmp_path: Path) -> None:
    root = _shared_data() / "marine-debris-fls" / "turntable-cropped"
    if not root.is_dir():
        pytest.skip(
            f"real sonar data not found at {root} (set ACTIVECLASS_SHARED_DATA); "
            "the suite passes without it"
        )
    pytest.importorskip("matplotlib")
    t = scan_turntable(root).table
    keep = t["label"].isin(["can", "large-tire", "plastic-bottle", "wrench"])
    run = BenchmarkRun(
        MultiviewConfig(episodes=24, replicates=1, policies=FAST),
        Manifest(t[keep].reset_index(drop=True)),
        tmp_path / "out",
        dataset="turntable",
    )
    summary = run_benchmark(run)
    _check_outputs(tmp_path / "out", summary, policies=FAST, n_views=12)
    assert summary["dataset"]["n_classes"] == 4 and summary["dataset"]["n_views"] == 12
    # Known facts of this data: one sequence per (class, pose, crop), 12 sparse views each.
    assert summary["dataset"]["n_test_instances"] == 4 + 2 + 4 + 2
    assert summary["headline"]["single_view_accuracy"] > 0.5  # 4 classes: chance is 0.25
    for f in ("accuracy.png", "ig_vs_accuracy.png", "reliability.png"):
        assert (tmp_path / "out" / f).stat().st_size > 1000
    assert (tmp_path / "out" / "manifest.csv").is_file()
