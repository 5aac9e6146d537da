"""The real-data benchmark as an Experiment: ``activeclass reproduce multiview``.

A minimal adapter (the issue-15 work replaces it with the benchmark's own quick mode): it finds
the marine-debris turntable images below the shared data folder, writes a manifest and runs
:func:`activeclass.experiments.multiview.benchmark.run_benchmark` per pose setting, into
``DIR/multiview/<setting>/``. The episode counts are the ones ``reproduce all`` always used.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from activeclass.experiments.protocol import (
    Claim,
    ClaimRow,
    Experiment,
    ExperimentSkipped,
    RunContext,
    get_in,
)
from activeclass.report import fmt

__all__ = ["MultiviewConfig", "MultiviewExperiment", "find_turntable"]


def find_turntable(path: Path) -> Path | None:
    """The turntable images at or below ``path``, or ``None``.

    ``path`` may be the shared data folder, ``marine-debris-fls/`` or ``turntable-cropped/``
    itself; the images are ``<class>/<sequence>-frame-NNN.png``.
    """
    for cand in (
        path / "marine-debris-fls" / "turntable-cropped",
        path / "turntable-cropped",
        path,
    ):
        if cand.is_dir() and next(cand.glob("*/*-frame-*.png"), None) is not None:
            return cand
    return None


@dataclass(frozen=True)
class MultiviewConfig:
    """Settings of the turntable run (per pose setting: episodes and the lookahead cap)."""

    settings: tuple[str, ...] = ("known", "unknown")
    episodes: int = 600
    lookahead_episodes_known: int = 300
    lookahead_episodes_unknown: int = 100

    @classmethod
    def quick(cls) -> MultiviewConfig:
        """Known pose only, 150 episodes per policy (40 for lookahead)."""
        return cls(settings=("known",), episodes=150, lookahead_episodes_known=40)


class MultiviewExperiment(Experiment):
    """The marine-debris sonar turntable benchmark (beyond the paper)."""

    name: ClassVar[str] = "multiview"
    title: ClassVar[str] = "Real sonar turntable benchmark (beyond the paper)"
    config_type: ClassVar[type] = MultiviewConfig
    data_help: ClassVar[str | None] = (
        "the shared data folder, marine-debris-fls/ or turntable-cropped/ (default: "
        "$ACTIVECLASS_SHARED_DATA, else <repo>/../shared/data)"
    )
    claims_checked: ClassVar[tuple[Claim, ...]] = (
        Claim(
            "informative-beats-random",
            "Not in the paper: real forward-looking sonar frames of 17 debris objects on a "
            "turntable (Valdenegro-Toro et al., arXiv:2503.22880); the paper's general claim is "
            "that informative views beat random ones.",
        ),
    )

    def run(self, ctx: RunContext, config: Any) -> Mapping[str, Any]:
        root = None if ctx.data_dir is None else find_turntable(ctx.data_dir)
        if root is None:
            raise ExperimentSkipped(
                "turntable data not found (give --data, or set ACTIVECLASS_SHARED_DATA to the "
                "folder holding marine-debris-fls/turntable-cropped)"
            )
        from activeclass.experiments.multiview import benchmark, datasets

        manifest = datasets.write_manifest(datasets.scan_turntable(root), ctx.out / "manifest.csv")
        done: dict[str, Any] = {}
        for setting in config.settings:
            known = setting == "known"
            cfg = benchmark.BenchmarkConfig(
                manifest=str(manifest),
                out=str(ctx.out / setting),
                setting=setting,
                episodes=config.episodes,
                lookahead_episodes=(
                    config.lookahead_episodes_known if known else config.lookahead_episodes_unknown
                ),
                seed=ctx.seed,
            )
            benchmark.run_benchmark(cfg)
            done[setting] = json.loads((ctx.out / setting / "summary.json").read_text())
        return {"data": str(root), "settings": done}

    def describe(self, summary: Mapping[str, Any]) -> list[str]:
        return [f"{r.what}: {r.ours}" for s in summary.get("settings", {}).values()
                for r in self.claims(s)]  # fmt: skip

    def claims(self, summary: Mapping[str, Any]) -> list[ClaimRow]:
        head = summary.get("headline", {})
        acc = get_in(head, "accuracy_at") or {}
        vta = get_in(head, "views_to_accuracy") or {}
        setting = get_in(summary, "config", "setting") or "?"
        key = "informative-beats-random"
        rows = []
        sv = get_in(head, "single_view_accuracy")
        if sv is not None:
            rows.append(
                ClaimRow(key, "single-view classifier accuracy", "not in the paper", fmt(sv))
            )
        for pol, a in acc.items():
            views = get_in(vta, pol, "0.9")
            reached = (
                "90% not reached" if views is None else f"90% reached after {fmt(views)} views"
            )
            rows.append(
                ClaimRow(
                    key,
                    f"accuracy, {pol} ({setting} pose)",
                    "not in the paper",
                    f"{fmt(get_in(a, '1'))} / {fmt(get_in(a, '3'))} / {fmt(get_in(a, '5'))} after "
                    f"1 / 3 / 5 views; {reached}",
                )
            )
        return rows
