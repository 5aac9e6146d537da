"""What a benchmark run writes and prints: the files at the end, ``report.md``, console lines.

:func:`write_outputs` writes everything of one run at the end (``manifest.csv`` when the
images were scanned, figures, ``episodes.csv.gz``, ``report.md``, ``summary.json`` through
:func:`activeclass.report.write_summary`), so a failed run leaves nothing half-written.
:func:`markdown` is the report, one section per function; :func:`summary_lines` what the
``benchmark`` commands print.
"""

from __future__ import annotations

import math
import time
from typing import Any

import pandas as pd

from activeclass.experiments.multiview.runs import BenchmarkRun

__all__ = ["markdown", "summary_lines", "write_outputs"]


def write_outputs(
    run: BenchmarkRun,
    summary: dict[str, Any],
    curves: list[dict[str, Any]],
    headline: dict[str, Any],
    df: pd.DataFrame,
) -> None:
    """Write the run's files to ``run.out``; adds ``figures`` and ``timings.figures_s`` to
    ``summary``."""
    from activeclass.report import write_summary

    out = run.out
    out.mkdir(parents=True, exist_ok=True)
    if run.manifest_path is None:
        from activeclass.experiments.multiview.datasets import write_manifest

        write_manifest(run.manifest, out / "manifest.csv")
    figures: list[str] = []
    t_fig = time.perf_counter()
    full = {**summary, "curves": curves, "headline": headline}
    if run.config.figures:
        try:
            from activeclass.experiments.multiview import figures as mvf

            figures = mvf.write_figures(out, full)
        except ImportError as exc:
            summary["notes"].append(f"figures skipped: {exc}")
    summary["figures"] = figures
    summary["timings"]["figures_s"] = round(time.perf_counter() - t_fig, 2)
    df.to_csv(out / "episodes.csv.gz", index=False)
    (out / "report.md").write_text(markdown({**summary, "curves": curves, "headline": headline}))
    write_summary(out / "summary.json", curves, headline, seed=run.seed, **summary)


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, float) and not math.isfinite(x):
        return "n/a"
    return f"{x:.{digits}f}" if isinstance(x, float) else str(x)


def markdown(summary: dict[str, Any]) -> str:
    """``report.md`` of one run from its summary (with ``curves`` and ``headline``)."""
    lines = _intro(summary)
    lines += _accuracy_table(summary)
    lines += _paired_table(summary)
    lines += _models_table(summary)
    if summary["skipped_policies"]:
        lines += ["", "## Skipped policies", ""]
        lines += [f"- {p}: {why}" for p, why in summary["skipped_policies"].items()]
    lines += _timings(summary)
    if summary["notes"]:
        lines += ["", "## Notes", "", *[f"- {n}" for n in summary["notes"]]]
    lines += ["", *[f"![{f}]({f})" for f in summary.get("figures", [])], ""]
    return "\n".join(lines)


def _intro(summary: dict[str, Any]) -> list[str]:
    cfg, ds, hl = summary["config"], summary["dataset"], summary["headline"]
    return [
        f"# Multi-view active classification: {cfg['setting']} pose, {cfg['split']} split",
        "",
        f"Manifest `{cfg['manifest']}`: {ds['n_images']} images, {ds['n_classes']} classes, "
        f"{ds['n_views']} views {ds['spacing_deg']:g} deg apart, {ds['n_hypotheses']} "
        f"hypotheses; {len(summary['replicates'])} replicate split(s) (yaw grid shifted), "
        f"{cfg['episodes']} episodes per policy and replicate, {ds['n_test_sequences']} test "
        f"sequences (the clusters of every standard error). Models chosen by training-only "
        f"cross-validation: {', '.join(hl['chosen_models'])}. Single-view test accuracy of the "
        f"chosen model: {hl['single_view_accuracy']:.3f}.",
    ]


def _accuracy_table(summary: dict[str, Any]) -> list[str]:
    hl = summary["headline"]
    lines = [
        "",
        "## Accuracy after k views (pooled over replicates)",
        "",
        "| policy | k=1 | k=2 | k=3 | k=4 | views to 90% [95% interval] | views to 95% [interval] |",
        "|---|---|---|---|---|---|---|",
    ]
    iv = summary["views_to_accuracy_intervals"]
    for p, a in hl["accuracy_at"].items():
        cells = [_fmt(a[str(k)]) for k in (1, 2, 3, 4)]
        v = [
            f"{iv[p][t]['views'] or 'never'} [{iv[p][t]['interval'][0] or 'never'}, "
            f"{iv[p][t]['interval'][1] or 'never'}]"
            for t in ("0.9", "0.95")
        ]
        lines.append(f"| {p} | " + " | ".join(cells) + f" | {v[0]} | {v[1]} |")
    orc = hl["oracle_accuracy_at"]
    lines.append(
        "| *hindsight oracle* | "
        + " | ".join(_fmt(orc.get(str(k))) for k in (1, 2, 3, 4))
        + " | | |"
    )
    return [
        *lines,
        "",
        "The hindsight oracle takes, for each episode, the best k views given the model and the "
        "recorded outcomes: the room any policy has with this model.",
    ]


def _paired_table(summary: dict[str, Any]) -> list[str]:
    lines = [
        "",
        "## Paired differences against random (same episodes)",
        "",
        "| policy | k | accuracy | random | difference | s.e. | z |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in summary["paired_differences"]:
        lines.append(
            f"| {p['policy']} | {p['n_views']} | {p['accuracy']:.3f} | "
            f"{p['accuracy_baseline']:.3f} | {p['difference']:+.3f} | {p['se']:.3f} | "
            f"{_fmt(p['z'], 2)} |"
        )
    mc, ds = summary["multiple_comparisons"], summary["dataset"]
    return [
        *lines,
        "",
        f"Standard errors are clustered by test sequence ({ds['n_test_sequences']} clusters). "
        f"Multiple comparisons: {mc['n_comparisons']} comparisons at 2-4 views; a Bonferroni "
        f"bar at family-wise 5% is |z| >= {mc['bonferroni_z']:.2f}; surviving: "
        f"{', '.join(mc['surviving']) or 'none'}.",
    ]


def _models_table(summary: dict[str, Any]) -> list[str]:
    lines = [
        "",
        "## Observation models (training-only choice; test columns reported, never used)",
        "",
        "| replicate | model | params | CV log-loss | CV ECE | CV acc | test log-loss | test ECE "
        "| test acc | Spearman(IG, test acc per view) | Spearman per (class, view) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for rp in summary["replicates"]:
        for k, s in rp["models"].items():
            mark = " **(chosen)**" if k == rp["chosen_model"] else ""
            params = ", ".join(f"{a}={b:.3g}" for a, b in s["params"].items())
            lines.append(
                f"| {rp['index']} | {k}{mark} | {params} | {s['cv_logloss']:.3f} | "
                f"{s['cv_ece']:.3f} | {s['cv_accuracy']:.3f} | {s['test_logloss']:.3f} | "
                f"{s['test_ece']:.3f} | {s['test_accuracy']:.3f} | "
                f"{_fmt(s['spearman_ig_vs_test_accuracy'], 2)} | "
                f"{_fmt(s.get('spearman_cells_vs_test_accuracy'), 2)} |"
            )
    return lines


def _timings(summary: dict[str, Any]) -> list[str]:
    t = summary["timings"]
    return [
        "",
        "## Timings",
        "",
        f"Total {t['total_s']:.0f} s wall, {t['total_cpu_s']:.0f} s CPU. Per policy "
        "(seconds; planning milliseconds per decision): "
        + "; ".join(
            f"{p} {v['seconds']:.1f} s, {v['ms_per_decision']:.2f} ms"
            for p, v in t.items()
            if isinstance(v, dict)
        )
        + ". Per stage (seconds, all replicates): "
        + "; ".join(f"{k} {v['seconds']:.1f}" for k, v in summary.get("stages", {}).items())
        + ".",
    ]


def summary_lines(summary: dict[str, Any], out: str) -> list[str]:
    """What ``activeclass benchmark ...`` prints after a run: the headline and the skips."""
    hl = summary["headline"]
    iv = summary["views_to_accuracy_intervals"]
    lines = [
        f"{summary['config']['setting']} pose, {summary['config']['split']} split, "
        f"{len(summary['replicates'])} replicate(s): models {', '.join(hl['chosen_models'])}; "
        f"single-view accuracy {hl['single_view_accuracy']:.3f}"
    ]
    for p, a in hl["accuracy_at"].items():
        v = iv[p]
        lines.append(
            f"  {p:22s} acc@1..4 "
            + " ".join("n/a" if a[k] is None else f"{a[k]:.3f}" for k in ("1", "2", "3", "4"))
            + f"  views to 90%/95%: {v['0.9']['views']}/{v['0.95']['views']}"
        )
    orc = hl["oracle_accuracy_at"]
    lines.append(
        "  hindsight oracle       acc@1..4 " + " ".join(f"{orc[k]:.3f}" for k in sorted(orc))
    )
    for p in summary["paired_differences"]:
        if p["policy"] in ("ig-adaptive", "ig-first-then-random") and 2 <= p["n_views"] <= 4:
            lines.append(
                f"  {p['policy']} - random at {p['n_views']} views: {p['difference']:+.3f} "
                f"(s.e. {p['se']:.3f}, {p['n_clusters']} sequences)"
            )
    lines += [f"  skipped {p}: {why}" for p, why in summary["skipped_policies"].items()]
    lines.append(f"  wrote {out}/summary.json, report.md ({summary['timings']['total_s']:.0f} s)")
    return lines
