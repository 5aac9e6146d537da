"""One config, one parser: reproduce multiview and the benchmark presets accept the same options
and build the same config from the same flags."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

import pytest

from activeclass import policies
from activeclass.errors import InvalidArgument
from activeclass.experiments import runner
from activeclass.experiments.multiview import candidates as mvc
from activeclass.experiments.multiview import cli
from activeclass.experiments.multiview.config import (
    PRESETS,
    MultiviewConfig,
    preset_config,
    preset_defaults,
)
from activeclass.experiments.multiview.experiment import MultiviewExperiment
from activeclass.experiments.multiview.policies import Sweep
from activeclass.experiments.multiview.runs import plan_runs

# A value for every option, none of them a default: (flag words, field, parsed value).
EVERY_OPTION: list[tuple[list[str], str, Any]] = [
    (["--datasets", "coil20"], "datasets", ("coil20",)),
    (["--manifest", "m.csv"], "manifest", "m.csv"),
    (["--setting", "unknown"], "settings", ("unknown",)),
    (["--split", "interleaved"], "split", "interleaved"),
    (["--train-spacing", "45"], "train_spacing", 45.0),
    (["--episodes", "7"], "episodes", 7),
    (["--replicates", "2"], "replicates", 2),
    (["--model", "confusion"], "model", "confusion"),
    (["--select-pose", "run"], "select_pose", "run"),
    (["--candidates", "confusion,kde-hog"], "candidates", ("confusion", "kde-hog")),
    (["--temper", "0.5"], "temper", 0.5),
    (["--n-samples", "4"], "n_samples", 4),
    (
        ["--policies", "random,lookahead-1-s4,sweep"],
        "policies",
        ("random", "lookahead-1-s4", "sweep"),
    ),
    (["--max-views", "3"], "max_views", 3),
    (["--stop-at", "0.1"], "stop_at", 0.1),
    (["--lookahead-episodes", "9"], "lookahead_episodes", 9),
    (["--ec2-episodes", "11"], "ec2_episodes", 11),
    (["--cross-train", "platform"], "cross_train", "platform"),
    (["--sweep-step", "2"], "sweep_step", 2),
    (["--no-planner-table"], "planner_table", False),
    (["--no-figures"], "figures", False),
]


def _reproduce(words: list[str]) -> MultiviewConfig:
    exp = MultiviewExperiment()
    parser = argparse.ArgumentParser()
    runner.add_experiment_parser(parser.add_subparsers(dest="stage"), exp)
    return exp.config_from_args(parser.parse_args(["multiview", *words]))


def _benchmark(preset: str, words: list[str]) -> MultiviewConfig:
    out = [] if preset == "turntable" else ["--out", "o"]
    args = cli.build_parser().parse_args(["benchmark", preset, *out, *words])
    assert args.func.args == (preset,)  # the preset's own runner
    return cli.preset_config(preset, args)


def test_the_option_table_covers_every_field() -> None:
    fields = {f.name for f in dataclasses.fields(MultiviewConfig)}
    assert {name for _, name, _ in EVERY_OPTION} == fields
    defaults = MultiviewConfig()
    assert all(getattr(defaults, name) != value for _, name, value in EVERY_OPTION)


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_preset_commands_accept_every_option_and_match_reproduce(preset: str) -> None:
    words = [w for flags, _, _ in EVERY_OPTION for w in flags]
    via_reproduce = _reproduce(words)
    assert via_reproduce == _benchmark(preset, words)
    for _, name, value in EVERY_OPTION:
        assert getattr(via_reproduce, name) == value, name
    # each option alone: the preset's defaults plus that one field, as reproduce with the
    # preset's fields given as flags
    preset_words = {"multiview": ["--datasets", "", "--setting", "known"],
                    "turntable": ["--datasets", "turntable", "--setting", "known"]}[preset]  # fmt: skip
    for flags, name, value in EVERY_OPTION:
        if preset == "multiview" and name != "manifest":
            flags = [*flags, "--manifest", "m.csv"]  # the multiview preset needs a manifest
        got = _benchmark(preset, flags)
        assert got == _reproduce([*preset_words, *flags]), name
        assert getattr(got, name) == value


def test_presets_are_the_config_with_other_defaults() -> None:
    assert _reproduce([]) == MultiviewConfig()
    assert _reproduce(["--setting", "both"]).settings == ("known", "unknown")
    assert _reproduce(["--quick"]) == MultiviewConfig.quick()
    tt = _benchmark("turntable", [])
    assert tt == dataclasses.replace(
        MultiviewConfig(), datasets=("turntable",), settings=("known",)
    )
    assert _benchmark("turntable", ["--quick"]).episodes == MultiviewConfig.quick().episodes
    mv = _benchmark("multiview", ["--manifest", "m.csv"])
    assert (mv.datasets, mv.manifest, mv.settings) == ((), "m.csv", ("known",))
    with pytest.raises(InvalidArgument, match="nothing to run"):
        _benchmark("multiview", [])
    assert preset_defaults("multiview")["datasets"] == ()
    assert preset_config("turntable", episodes=5).episodes == 5


def test_help_shows_the_presets_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["benchmark", "turntable", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--temper TEMPER" in text and "--candidates NAMES" in text
    assert "(default turntable)" in text and "(default known)" in text


def test_options_bound_to_policies_by_metadata() -> None:
    cfg = MultiviewConfig(policies=("random", "sweep", "lookahead-1-s4", "ec2"), sweep_step=3)
    specs = {s.name: s for s in cfg.policy_specs()}
    assert specs["sweep"].kwargs["step"] == 3 and specs["random"] is policies.spec("random")
    sweep = specs["sweep"].make()
    assert isinstance(sweep, Sweep) and sweep.step == 3 and sweep.name == "sweep"
    assert cfg.episode_cap(specs["lookahead-1-s4"]) == 100  # the family's default cap
    assert cfg.episode_cap(specs["ec2"]) is None and cfg.episode_cap(specs["random"]) is None
    capped = dataclasses.replace(cfg, lookahead_episodes=7, ec2_episodes=2)
    assert capped.episode_cap(specs["lookahead-1-s4"]) == 7
    assert capped.episode_cap(policies.spec("lookahead-3")) == 7
    assert capped.episode_cap(specs["ec2"]) == 2


def test_a_new_candidate_is_one_registry_entry() -> None:
    spec = mvc.register_candidate(
        mvc.CandidateSpec("hard-hog", "hog", "confusion", mvc.CANDIDATES["confusion"].fit, False)
    )
    try:
        assert "hard-hog" not in mvc.default_candidates()  # opt-in
        cfg = MultiviewConfig(candidates=("hard-hog",), model="hard-hog")  # valid in the config
        assert cfg.candidates == ("hard-hog",)
        assert "hard-hog" in _reproduce(["--candidates", "hard-hog"]).candidates
        assert mvc.candidate("hard-hog") is spec
    finally:
        del mvc.CANDIDATES["hard-hog"]
    with pytest.raises(InvalidArgument, match="candidates"):
        MultiviewConfig(candidates=("hard-hog",))


def test_plan_runs_layouts(tmp_path: Path, turntable_tree: Path) -> None:
    from activeclass.experiments.multiview.datasets import scan_turntable, write_manifest

    manifest = str(write_manifest(scan_turntable(turntable_tree), tmp_path / "m.csv"))
    cfg = MultiviewConfig(datasets=("turntable", "coil20"), manifest=manifest)
    runs, absent = plan_runs(cfg, data_dir=turntable_tree, out=tmp_path / "o")
    assert [(r.dataset, r.setting) for r in runs] == [
        ("turntable", "known"),
        ("turntable", "unknown"),
        ("manifest", "known"),
        ("manifest", "unknown"),
    ]
    assert absent == ["coil20"]
    assert runs[0].out == tmp_path / "o" / "turntable" / "known"
    assert runs[0].manifest is runs[1].manifest  # one data set, one manifest object
    assert runs[0].manifest_path is None and runs[2].manifest_path == manifest
    assert runs[0].train_spacing == 30.0 and runs[2].train_spacing == 30.0
    flat, _ = plan_runs(
        dataclasses.replace(cfg, datasets=(), settings=("known",)),
        data_dir=None,
        out=tmp_path / "o",
        nested=False,
    )
    assert [r.out for r in flat] == [tmp_path / "o"]
    record = flat[0].record()
    assert record["manifest"] == manifest and record["setting"] == "known"
    assert not {"datasets", "settings"} & set(record)


def test_config_rejects_bad_values() -> None:
    for kw, match in [
        ({"settings": ("sideways",)}, "settings"),
        ({"episodes": 0}, "episodes"),
        ({"model": "svm"}, "model"),
        ({"replicates": 0}, "replicates"),
        ({"candidates": ("nope",)}, "candidates"),
        ({"temper": -1.0}, "temper"),
        ({"policies": ("random", "nope")}, "unknown policy 'nope'"),
        ({"datasets": ("mnist",)}, "datasets"),
        ({"datasets": ()}, "nothing to run"),
        ({"train_spacing": 0.0}, "train_spacing"),
        ({"split": "random"}, "split"),
        ({"n_samples": 1}, "n_samples"),
        ({"stop_at": 0.0}, r"stop_at: must be in \(0, 1\), got 0.0"),
        ({"stop_at": 1.0}, "stop_at"),
        ({"stop_at": float("nan")}, "stop_at"),
        ({"select_pose": "unknown"}, r"select_pose: expected one of \['known', 'run'\]"),
    ]:
        with pytest.raises(InvalidArgument, match=match):
            MultiviewConfig(**kw)
