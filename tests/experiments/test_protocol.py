"""The Experiment protocol: the registry (with entry points), generated parsers, claim rows."""

from __future__ import annotations

import argparse
import json
import textwrap
from pathlib import Path
from typing import Any

import pytest

from activeclass.cli import main as cli_main
from activeclass.errors import InvalidArgument
from activeclass.experiments import protocol, runner
from activeclass.experiments.protocol import BUILTIN, ClaimRow, Experiment

PLUGIN = """
from dataclasses import dataclass
import json

from activeclass.experiments.protocol import Claim, ClaimRow, Experiment


@dataclass(frozen=True)
class ThirdConfig:
    size: int = 5

    @classmethod
    def quick(cls):
        return cls(size=2)


class ThirdExperiment(Experiment):
    name = "third-party"
    title = "A user's own experiment"
    config_type = ThirdConfig
    claims_checked = (Claim("size", "The size is what was asked for."),)

    def add_arguments(self, parser):
        parser.add_argument("--size", type=int, default=None)

    def run(self, ctx, config):
        doc = {"headline": {"size": config.size, "seed": ctx.seed}}
        (ctx.out / "summary.json").write_text(json.dumps(doc))
        return doc

    def describe(self, summary):
        return [f"size {summary['headline']['size']}"]

    def claims(self, summary):
        size = summary.get("headline", {}).get("size")
        return [] if size is None else [ClaimRow("size", "size", "asked", str(size), "reproduced")]
"""


@pytest.fixture
def third_party(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An installed distribution whose entry point adds ``third-party`` (and a broken one)."""
    site = tmp_path / "site"
    (site / "third_pkg").mkdir(parents=True)
    (site / "third_pkg" / "__init__.py").write_text(PLUGIN)
    info = site / "third_pkg-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: third-pkg\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        textwrap.dedent(
            """\
            [activeclass.experiments]
            third-party = third_pkg:ThirdExperiment
            broken = third_pkg:NoSuchThing
            """
        )
    )
    monkeypatch.syspath_prepend(str(site))
    return site


def test_builtin_experiments_in_page_order() -> None:
    found = protocol.registry(entry_points=False)
    assert list(found) == ["theory", "polyhedra", "sonar", "multiview"] == list(BUILTIN)
    for name, exp in found.items():
        assert isinstance(exp, Experiment), exp
        assert exp.name == name and exp.title and exp.claims_checked
        keys = [c.key for c in exp.claims_checked]
        assert len(set(keys)) == len(keys)


def test_entry_point_experiment_appears_in_reproduce_all(
    third_party: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    found = protocol.registry()
    assert list(found)[:4] == list(BUILTIN)
    assert found["third-party"].title == "A user's own experiment"  # type: ignore[union-attr]
    assert isinstance(found["broken"], Exception)  # listed, with the reason, not raised
    out = tmp_path / "out"
    code = cli_main(["reproduce", "all", "--quick", "--out", str(out), "--stages", "third-party"])
    assert code == 0
    doc = json.loads((out / "index.json").read_text())
    by = {s["name"]: s for s in doc["stages"]}
    assert list(by)[:4] == list(BUILTIN) and {"third-party", "broken"} <= set(by)
    assert by["third-party"]["record"]["status"] == "ok"
    assert by["third-party"]["parts"][0]["headline"] == {"size": 2, "seed": 0}  # quick config
    assert by["third-party"]["parts"][0]["claims"][0]["verdict"] == "reproduced"
    assert by["theory"]["record"]["status"] == "not run"
    html = (out / "index.html").read_text()
    assert "A user&#x27;s own experiment" in html and "The size is what was asked for." in html
    # the generated `reproduce NAME` parser has the common options and the experiment's own
    assert cli_main(["reproduce", "third-party", "--out", str(out), "--size", "7"]) == 0
    assert "size 7" in capsys.readouterr().out
    assert json.loads((out / "third-party" / "summary.json").read_text())["headline"]["size"] == 7
    # a broken plug-in is reported when used, not at start-up
    assert cli_main(["reproduce", "broken", "--out", str(out)]) == 2
    assert "experiment 'broken' is unavailable" in capsys.readouterr().err


def _parsed(name: str, *words: str) -> tuple[Experiment, argparse.Namespace]:
    parser = argparse.ArgumentParser()
    runner.register(parser.add_subparsers(dest="sub"))
    exp = protocol.get(name)
    return exp, parser.parse_args([name, *words])


def test_generated_parsers_map_options_to_config_fields() -> None:
    exp, args = _parsed("polyhedra", "--quick", "--n-train", "3", "--no-extras", "--seed", "4")
    cfg = exp.config_from_args(args)
    assert (cfg.n_train, cfg.n_test, cfg.extras) == (3, 12, False)  # quick n_test kept
    assert args.seed == 4 and args.out == "results" and args.cache is None
    exp, args = _parsed("polyhedra")
    assert exp.config_from_args(args) == exp.default_config()
    exp, args = _parsed("sonar", "--n-random", "5", "--repeats", "2", "--data", "logs")
    cfg = exp.config_from_args(args)
    assert (cfg.settings.n_random, cfg.repeats, cfg.log_dir) == (5, 2, "logs")
    exp, args = _parsed("theory", "--quick", "--n-instances", "4")
    assert exp.config_from_args(args) == type(exp.default_config())(
        sizes=(2, 4, 8, 16), n_instances=4
    )
    exp, args = _parsed("multiview", "--data", "somewhere")
    assert args.data == "somewhere" and not hasattr(_parsed("theory")[1], "data")


@pytest.mark.parametrize("name", list(BUILTIN))
def test_claims_accept_any_summary(name: str) -> None:
    exp = protocol.get(name)
    for summary in ({}, {"headline": {}}, {"headline": {"instances": "?"}}, {"config": 3}):
        assert exp.claims(summary) == []


def test_claim_rows_of_hand_made_summaries() -> None:
    theory = protocol.get("theory")
    rows = theory.claims(
        {"headline": {"instances": [
            {"n_hypotheses": 4, "adaptive_cost": 2.0, "fixed_set_cost": 3.0},
            {"n_hypotheses": 8, "adaptive_cost": 3.0, "fixed_set_cost": 6.0},
        ]}}
    )  # fmt: skip
    assert [r.verdict for r in rows] == ["reproduced", "not reproduced"]
    assert rows[0].paper == "adaptive log2 N = 2, non-adaptive N - 1 = 3"
    sonar = protocol.get("sonar")
    head = {
        "views_to_target": {"15_pixels": {"random": 40.0, "predicted-informativeness": 10.0}},
        "reduction_vs_random": {"15_pixels": 0.75},
    }
    (row,) = sonar.claims({"headline": head})
    assert (row.verdict, row.ours) == ("reproduced", "random 40, informative 10 (-75%)")
    assert row.paper == "random 38, informative 8 (-79%)"
    head["reduction_vs_random"]["15_pixels"] = 0.1
    assert sonar.claims({"headline": head})[0].verdict == "partly"
    poly = protocol.get("polyhedra")
    ahead = {"mean_gap_adaptive_minus_nonadaptive": 0.01, "fraction_adaptive_gt_nonadaptive": 0.6,
             "fraction_adaptive_lt_nonadaptive": 0.1}  # fmt: skip
    rows = poly.claims({"headline": {"adaptive_ahead_4a": {"cube": ahead},
                                     "adaptive_ahead_4b": {"cube": ahead}, "detector": "sift"}})  # fmt: skip
    assert [(r.claim, r.verdict) for r in rows] == [
        ("two-class-adaptivity", "reproduced"),
        ("five-class-adaptivity", "reproduced"),
        ("detector", "not comparable"),
    ]
    for exp, r in ((theory, theory.claims({})), (poly, rows)):
        assert {x.claim for x in r} <= {c.key for c in exp.claims_checked}


def test_claim_row_verdict_and_unknown_names() -> None:
    with pytest.raises(InvalidArgument, match="verdict = 'maybe'"):
        ClaimRow("k", "what", "paper", "ours", "maybe")
    with pytest.raises(Exception, match="experiment = 'nope': unknown"):
        protocol.get("nope")
    with pytest.raises(KeyError, match="no claim 'nope'"):
        protocol.get("theory").claim("nope")


def test_output_dir_is_named_after_the_experiment(tmp_path: Path) -> None:
    exp: Any = protocol.get("multiview")
    assert protocol.output_dir(tmp_path, exp) == tmp_path / "multiview"
    assert (tmp_path / "multiview").is_dir()


# -- StageTimer ------------------------------------------------------------------------------


def _clock(*ticks: float) -> Any:
    it = iter(ticks)
    return lambda: next(it)


def test_timer_charges_nested_blocks_exclusively_and_the_rest_to_other() -> None:
    # made at 0; planning 1..9 with figures 2..5 inside and rendering 6..7 inside; summary at 10
    timer = protocol.StageTimer(clock=_clock(0, 1, 2, 5, 6, 7, 9, 10))
    with timer.timed("planning", "search"):
        with timer.timed("figures"):
            pass
        with timer.timed("rendering_and_features"):
            pass
    s = timer.summary()
    assert s == {
        "total_s": 10.0,
        "planning_s": 4.0,  # 1..2, 5..6, 7..9
        "rendering_and_features_s": 1.0,
        "figures_s": 3.0,
        "other_s": 2.0,  # 0..1 and 9..10
        "parts": {"search_s": 8.0},  # the part is the block's whole time
    }
    assert timer.recorded


def test_timer_adds_outside_seconds_and_uses_the_given_wall_time() -> None:
    timer = protocol.StageTimer(clock=_clock(0, 99))
    assert not timer.recorded
    timer.add("planning", 1.5, part="ig")
    timer.add("planning", 0.5, part="ig")
    timer.add("other", 0.25)
    s = timer.summary(wall_s=4.0)
    assert s["total_s"] == 4.0 and s["planning_s"] == 2.0 and s["parts"] == {"ig_s": 2.0}
    assert s["other_s"] == 2.0  # the untimed rest (2.0) covers the 0.25 added as other
    assert sum(s[f"{k}_s"] for k in protocol.TIMING_CATEGORIES) == s["total_s"]


def test_timer_counts_an_open_block_up_to_now_and_a_raising_block() -> None:
    timer = protocol.StageTimer(clock=_clock(0, 1, 3, 4, 6, 7))
    with pytest.raises(RuntimeError), timer.timed("figures"):  # 1..3
        raise RuntimeError
    with timer.timed("planning"):  # 4..
        s = timer.summary()  # at 6, the block still open
    assert s["figures_s"] == 2.0 and s["planning_s"] == 2.0 and s["total_s"] == 6.0


def test_timer_bad_category_and_seconds() -> None:
    timer = protocol.StageTimer()
    with pytest.raises(InvalidArgument, match=r"category = 'drawing': expected one of"):
        with timer.timed("drawing"):
            pass
    with pytest.raises(InvalidArgument, match="category = 'planing'"):
        timer.add("planing", 1.0)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(InvalidArgument, match="seconds = "):
            timer.add("planning", bad)
    assert not timer.recorded


def test_run_context_times_into_its_own_timer() -> None:
    a, b = protocol.RunContext(out=Path("a")), protocol.RunContext(out=Path("a"))
    assert a == b and a.timer is not b.timer
    with a.timed("planning"):
        pass
    assert a.timer.recorded and not b.timer.recorded


def test_timer_add_inside_a_block_moves_time_from_its_category() -> None:
    # a stage whose inner loop reports its own planning seconds (as the multiview benchmark)
    timer = protocol.StageTimer(clock=_clock(0, 1, 9, 10))
    with timer.timed("rendering_and_features"):  # 1..9
        timer.add("planning", 3.0, part="policies")
    s = timer.summary()
    assert (s["rendering_and_features_s"], s["planning_s"], s["other_s"]) == (5.0, 3.0, 2.0)
    assert s["parts"] == {"policies_s": 3.0}
    assert sum(s[f"{k}_s"] for k in protocol.TIMING_CATEGORIES) == s["total_s"] == 10.0
