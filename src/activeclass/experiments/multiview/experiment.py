"""The real-data experiment ``multiview``: does choosing views pay on real multi-view images?

One experiment, one name everywhere (stage, output directory, ``activeclass reproduce
multiview``). It runs :func:`~activeclass.experiments.multiview.benchmark.run_benchmark` on every
real data set it finds under the shared data folder, with known and unknown pose:

``turntable``
    The marine-debris forward-looking-sonar turntable (``marine-debris-fls/turntable-cropped``),
    training views every 30 degrees (the ``benchmark turntable`` preset).
``coil20``
    COIL-20 (``coil20/COIL20.mat``) with training views every 60 degrees (at 30 degrees random
    views reach 0.99 at two views, so no policy can show anything) -- the ``benchmark
    multiview`` preset on its manifest.

Everything else (models, tempering, replicate splits) is the benchmark's default, chosen by
training-only cross-validation; nothing is set per data set but the training spacing.
"""

from __future__ import annotations

import dataclasses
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
)

__all__ = ["DATASETS", "MultiviewConfig", "MultiviewExperiment", "find_datasets", "find_turntable"]

#: Data set name -> (path under the shared data folder, training spacing in degrees).
DATASETS: dict[str, tuple[str, float]] = {
    "turntable": ("marine-debris-fls/turntable-cropped", 30.0),
    "coil20": ("coil20/COIL20.mat", 60.0),
}


@dataclass(frozen=True)
class MultiviewConfig:
    """Settings of the ``multiview`` experiment.

    Attributes
    ----------
    datasets : tuple of str
        Names from :data:`DATASETS` (absent ones are skipped with a note).
    settings : tuple of str
        ``known`` and/or ``unknown`` pose.
    episodes : int
        Episodes per policy and replicate.
    replicates : int
        Replicate splits (shifted yaw grids).
    policies : tuple of str or None
        ``None``: the benchmark's defaults.
    figures : bool
    """

    datasets: tuple[str, ...] = tuple(DATASETS)
    settings: tuple[str, ...] = ("known", "unknown")
    episodes: int = 300
    replicates: int = 3
    policies: tuple[str, ...] | None = None
    figures: bool = True

    @classmethod
    def quick(cls) -> MultiviewConfig:
        """One replicate, 60 episodes, the three policies of the headline."""
        return cls(
            episodes=60, replicates=1, policies=("random", "ig-first-then-random", "ig-adaptive")
        )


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


def find_datasets(data_dir: Path | None) -> dict[str, Path]:
    """The data sets of :data:`DATASETS` present under ``data_dir``.

    The turntable is also found when ``data_dir`` is ``marine-debris-fls/`` or
    ``turntable-cropped/`` itself (:func:`find_turntable`).
    """
    if data_dir is None:
        return {}
    found = {}
    turntable = find_turntable(Path(data_dir))
    if turntable is not None:
        found["turntable"] = turntable
    for name, (rel, _) in DATASETS.items():
        p = Path(data_dir) / rel
        if name != "turntable" and p.exists():
            found[name] = p
    return found


def _manifest(name: str, path: Path) -> Any:
    from activeclass.experiments.multiview.datasets import scan_coil, scan_turntable

    return scan_turntable(path) if name == "turntable" else scan_coil(path)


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

    def run(self, ctx: RunContext, config: Any) -> Mapping[str, Any]:
        from activeclass.experiments.multiview.benchmark import BenchmarkConfig, run_benchmark
        from activeclass.report import write_summary

        cfg: MultiviewConfig = config
        found = find_datasets(ctx.data_dir)
        todo = [d for d in cfg.datasets if d in found]
        if not todo:
            where = (
                "no shared data folder" if ctx.data_dir is None else f"nothing under {ctx.data_dir}"
            )
            raise ExperimentSkipped(
                f"real multi-view data not found: {where} (looked for "
                + ", ".join(DATASETS[d][0] for d in cfg.datasets)
                + "; set ACTIVECLASS_SHARED_DATA or pass --data)"
            )
        curves: list[dict[str, Any]] = []
        runs: dict[str, dict[str, Any]] = {}
        for ds in todo:
            man = _manifest(ds, found[ds])
            for setting in cfg.settings:
                extra: dict[str, Any] = {} if cfg.policies is None else {"policies": cfg.policies}
                bc = BenchmarkConfig(
                    manifest=str(ctx.out / ds / setting / "manifest.csv"),
                    out=str(ctx.out / ds / setting),
                    setting=setting,
                    train_spacing=DATASETS[ds][1],
                    episodes=cfg.episodes,
                    replicates=cfg.replicates,
                    seed=ctx.seed,
                    figures=cfg.figures,
                    progress=ctx.progress,
                    **extra,
                )
                # the rest of a run: images, descriptors, model fits and the statistics
                with ctx.timed("rendering_and_features"):
                    s = run_benchmark(bc, manifest=man)
                    t = s["timings"]
                    policy_s = sum(v["seconds"] for v in t.values() if isinstance(v, dict))
                    ctx.timer.add("planning", policy_s)
                    ctx.timer.add("figures", t.get("figures_s", 0.0))
                key = f"{ds}-{setting}"
                curves += [{**c, "experiment": f"multiview-{key}"} for c in s["curves"]]
                runs[key] = _digest(s)
        skipped = [d for d in cfg.datasets if d not in found]
        headline = {"runs": runs, "datasets_absent": skipped}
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
        "single_view_accuracy": hl["single_view_accuracy"],
        "accuracy_at": hl["accuracy_at"],
        "ig_adaptive_minus_random": hl["ig_adaptive_minus_random"],
        "oracle_accuracy_at": hl["oracle_accuracy_at"],
        "views_to_90": {p: v["0.9"]["views"] for p, v in iv.items()},
        "views_to_90_interval": {p: v["0.9"]["interval"] for p, v in iv.items()},
        "skipped_policies": s["skipped_policies"],
        "seconds": s["timings"]["total_s"],
    }
