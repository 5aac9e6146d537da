"""The real-data experiment ``multiview``: does choosing views pay on real multi-view images?

One experiment, one name everywhere (stage, output directory, ``activeclass reproduce
multiview``), one config (:class:`~activeclass.experiments.multiview.config.MultiviewConfig`)
and one parser for it (:func:`~activeclass.experiments.multiview.config.add_arguments`), which
``activeclass benchmark multiview`` and ``benchmark turntable`` share as presets. It runs
:func:`~activeclass.experiments.multiview.benchmark.run_benchmark` on every real data set it
finds under the shared data folder, with known and unknown pose:

``turntable``
    The marine-debris forward-looking-sonar turntable (``marine-debris-fls/turntable-cropped``),
    training views every 30 degrees (the ``benchmark turntable`` preset).
``coil20``
    COIL-20 (``coil20/COIL20.mat``) with training views every 60 degrees (at 30 degrees random
    views reach 0.99 at two views, so no policy can show anything) -- the ``benchmark
    multiview`` preset on its manifest.

Everything else (models, tempering, replicate splits) is the config's default, chosen by
training-only cross-validation; nothing is set per data set but the training spacing.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar

from activeclass.experiments.multiview.config import (
    DATASETS,
    MultiviewConfig,
    add_arguments,
    config_from_args,
    preset_defaults,
)
from activeclass.experiments.multiview.runs import find_datasets, find_turntable, plan_runs
from activeclass.experiments.protocol import Claim, ClaimRow, Experiment, RunContext

__all__ = ["DATASETS", "MultiviewConfig", "MultiviewExperiment", "find_datasets", "find_turntable"]


class MultiviewExperiment(Experiment):
    """Real multi-view images replayed under the library's policies (see the module docstring)."""

    name: ClassVar[str] = "multiview"
    title: ClassVar[str] = (
        "Real multi-view images: does choosing views pay? (sonar turntable, COIL-20)"
    )
    config_type: ClassVar[type] = MultiviewConfig
    data_help: ClassVar[str | None] = (
        "the shared data folder holding marine-debris-fls/turntable-cropped and/or "
        "coil20/COIL20.mat (default: $ACTIVECLASS_SHARED_DATA, else <repo>/../shared/data)"
    )
    claims_checked: ClassVar[tuple[Claim, ...]] = (
        Claim(
            "views-pay-on-real-data",
            "Choosing the next view by information gain classifies with fewer views than "
            "random views (Sections 4-5; the paper shows it on simulated and ship-hull data).",
        ),
    )

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Every option of :class:`MultiviewConfig` (the ``benchmark`` presets have the same)."""
        add_arguments(parser, preset_defaults())

    def config_from_args(self, args: argparse.Namespace) -> MultiviewConfig:
        return config_from_args(args)

    def run(self, ctx: RunContext, config: Any) -> Mapping[str, Any]:
        from activeclass.experiments.multiview.benchmark import run_benchmark
        from activeclass.report import write_summary

        cfg: MultiviewConfig = config
        runs, absent = plan_runs(
            cfg, data_dir=ctx.data_dir, out=ctx.out, seed=ctx.seed, progress=ctx.progress
        )
        curves: list[dict[str, Any]] = []
        digests: dict[str, dict[str, Any]] = {}
        for run in runs:
            # the rest of a run: images, descriptors, model fits and the statistics
            with ctx.timed("rendering_and_features"):
                s = run_benchmark(run)
                t = s["timings"]
                policy_s = sum(v["seconds"] for v in t.values() if isinstance(v, dict))
                ctx.timer.add("planning", policy_s)
                ctx.timer.add("figures", t.get("figures_s", 0.0))
            key = f"{run.dataset}-{run.setting}"
            curves += [{**c, "experiment": f"multiview-{key}"} for c in s["curves"]]
            digests[key] = _digest(s)
        headline = {"runs": digests, "datasets_absent": absent}
        write_summary(
            ctx.out / "summary.json",
            curves,
            headline,
            seed=ctx.seed,
            config=dataclasses.asdict(cfg),
        )
        return {"curves": curves, "headline": headline}

    def claims(self, summary: Mapping[str, Any]) -> list[ClaimRow]:
        claim = self.claim("views-pay-on-real-data")
        rows = []
        for key, r in summary.get("headline", {}).get("runs", {}).items():
            gains = r["ig_adaptive_minus_random"]
            ks = ("2", "3", "4") if key.endswith("-unknown") else ("2", "3")
            sig = [k for k in ks if k in gains and gains[k]["difference"] >= 2 * gains[k]["se"] > 0]
            v_ig, v_rnd = r["views_to_90"].get("ig-adaptive"), r["views_to_90"].get("random")
            fewer = v_ig is not None and (v_rnd is None or v_ig < v_rnd)
            ours = (
                f"{key}: ig-adaptive - random "
                + ", ".join(
                    f"{gains[k]['difference']:+.3f} (s.e. {gains[k]['se']:.3f}) at {k}"
                    for k in ks
                    if k in gains
                )
                + f"; views to 90%: ig-adaptive {v_ig or 'never'}, random {v_rnd or 'never'}; "
                f"oracle at 2 views {r['oracle_accuracy_at'].get('2', float('nan')):.3f}"
            )
            if False in r.get("planner_trusted", []):
                ours += "; the planner check failed on training data (choose views at random)"
            # a gain of 2 s.e. at every k and 90% in fewer views; any 2-s.e. gain is partial;
            # fewer views to 90% alone (within its interval) is not evidence
            verdict = (
                "reproduced"
                if len(sig) == len(ks) and fewer
                else ("partly" if sig else "not reproduced")
            )
            what = f"{key}: ig-adaptive minus random at {', '.join(ks)} views; views to 90%"
            rows.append(ClaimRow(claim.key, what, claim.paper, ours, verdict))
        return rows


def _digest(s: Mapping[str, Any]) -> dict[str, Any]:
    """The few numbers of one benchmark run that the experiment's headline keeps."""
    hl = s["headline"]
    iv = s["views_to_accuracy_intervals"]
    return {
        "chosen_models": hl["chosen_models"],
        "planner_trusted": hl.get("planner_trusted", []),
        "single_view_accuracy": hl["single_view_accuracy"],
        "accuracy_at": hl["accuracy_at"],
        "ig_adaptive_minus_random": hl["ig_adaptive_minus_random"],
        "oracle_accuracy_at": hl["oracle_accuracy_at"],
        "views_to_90": {p: v["0.9"]["views"] for p, v in iv.items()},
        "views_to_90_interval": {p: v["0.9"]["interval"] for p, v in iv.items()},
        "skipped_policies": s["skipped_policies"],
        "seconds": s["timings"]["total_s"],
    }
