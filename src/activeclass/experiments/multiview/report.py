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
    lines += _stopping_table(summary)
    lines += _predicted_table(summary)
    lines += _selection_table(summary)
    lines += _planner_value_table(summary)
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
        f"# {summary['title']}",
        "",
        f"Manifest `{cfg['manifest']}`: {ds['n_images']} images, {ds['n_classes']} classes, "
        f"{ds['n_views']} views {ds['spacing_deg']:g} deg apart, {ds['n_hypotheses']} "
        f"hypotheses; {len(summary['replicates'])} replicate split(s) (yaw grid shifted), "
        f"{cfg['episodes']} episodes per policy and replicate, {ds['n_test_sequences']} test "
        f"sequences (the clusters of every standard error). Models chosen on training data only "
        f"({_rules(summary)}): {', '.join(hl['chosen_models'])}. Single-view test accuracy of "
        f"the chosen model: {hl['single_view_accuracy']:.3f}.{_trust_sentence(hl)}",
    ]


def _trust_sentence(hl: dict[str, Any]) -> str:
    """What the planner check said, when it said anything (``--model auto``)."""
    flags = hl.get("planner_trusted", [])
    failed = [i for i, t in enumerate(flags) if t is False]
    if not failed:
        return ""
    which = "every replicate" if len(failed) == len(flags) else f"replicate(s) {failed}"
    return (
        f" **The planner check failed in {which}**: on held-out training instances no "
        "candidate's ig-adaptive matched random, so on this data the views should be chosen at "
        "random; the ig rows below are shown for the record, not as a recommendation."
    )


def _rules(summary: dict[str, Any]) -> str:
    """How the replicates' models were chosen, in words."""
    names = {
        "decisions": "the planner on held-out training instances",
        "logloss": "CV log-loss",
        "given": "given with --model",
    }
    rules = dict.fromkeys(names.get(rp["selection"]["rule"], "?") for rp in summary["replicates"])
    return ", ".join(rules)


def _diff_cell(diff: float, se: float) -> str:
    """A paired difference and its s.e.; ``identical`` when every episode agrees (a difference
    and s.e. of exactly 0 say nothing about noise: the two policies made the same decisions)."""
    if diff == 0 and se == 0:
        return "identical"
    return f"{diff:+.3f} (s.e. {se:.3f})"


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
        same = p["difference"] == 0 and p["se"] == 0
        cells = ("identical", "0") if same else (f"{p['difference']:+.3f}", f"{p['se']:.3f}")
        lines.append(
            f"| {p['policy']} | {p['n_views']} | {p['accuracy']:.3f} | "
            f"{p['accuracy_baseline']:.3f} | {cells[0]} | {cells[1]} | {_fmt(p['z'], 2)} |"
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


def _stopping_table(summary: dict[str, Any]) -> list[str]:
    st = summary.get("stopping")
    if st is None:
        return []
    lines = [
        "",
        f"## Confidence stopping (stop at expected 0/1 loss <= {st['threshold']:g}, cap "
        f"{st['cap']} views)",
        "",
        "| policy | mean views | accuracy | rotation (deg) | stopped by confidence | views - random "
        "| accuracy - random | rotation - random |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p in st["policies"]:
        d = [
            "" if p[f"{n}_difference"] is None
            else _diff_cell(p[f"{n}_difference"], p[f"{n}_difference_se"])
            for n in ("views", "accuracy", "rotation")
        ]  # fmt: skip
        lines.append(
            f"| {p['policy']} | {p['views']:.2f} ({p['views_se']:.2f}) | {p['accuracy']:.3f} "
            f"({p['accuracy_se']:.3f}) | {p['rotation_deg']:.0f} | {p['reached']:.2f} | "
            + " | ".join(d)
            + " |"
        )
    return [
        *lines,
        "",
        "The same episodes as the fixed-k tables, each cut at its first confident view (a "
        "policy's choices do not depend on when it stops). Rotation is the travel cost in "
        "degrees; ig-cost-aware is the policy that weighs it.",
    ]


def _predicted_table(summary: dict[str, Any]) -> list[str]:
    pred = summary.get("predicted")
    if not pred:
        return []
    lines = [
        "",
        "## Predicted against measured accuracy (chosen model)",
        "",
        "| policy | source | k=1 | k=2 | k=3 | k=4 |",
        "|---|---|---|---|---|---|",
    ]
    labels = {
        "model": "model (mean max posterior, test episodes)",
        "heldout": "held-out training replay",
        "measured": "measured (test)",
    }
    for pol, rows in pred["policies"].items():
        for src, label in labels.items():
            if src in rows:
                lines.append(
                    f"| {pol} | {label} | " + " | ".join(_fmt(x) for x in rows[src][:4]) + " |"
                )
    return [*lines, "", pred["explanation"]]


def _selection_table(summary: dict[str, Any]) -> list[str]:
    lines = [
        "",
        "## Model selection on held-out training instances (training only)",
        "",
        "| replicate | model | ig-adaptive acc 1..4 | random acc 1..4 | mean diff (s.e.) | "
        "Spearman(IG, held-out acc per view) | check | score |",
        "|---|---|---|---|---|---|---|---|",
    ]
    any_rows = False
    for rp in summary["replicates"]:
        for k, s in rp["models"].items():
            h = s.get("heldout")
            if h is None:
                continue
            any_rows = True
            mark = " **(chosen)**" if k == rp["chosen_model"] else ""
            if "error" in h:
                lines.append(f"| {rp['index']} | {k}{mark} | {h['error']} | | | | | |")
                continue
            acc = h["accuracy"]
            lines.append(
                f"| {rp['index']} | {k}{mark} | "
                + " ".join(f"{x:.2f}" for x in acc["ig-adaptive"])
                + " | "
                + " ".join(f"{x:.2f}" for x in acc["random"])
                + f" | {_diff_cell(h['difference_mean_1_to_k'], h['se_mean_1_to_k'])} | "
                f"{_fmt(h['spearman_ig_vs_heldout_accuracy'], 2)} | "
                f"{'pass' if h['passes'] else 'fail'} | {h['score']:.3f} |"
            )
    if not any_rows:
        return []
    why = [f"- replicate {rp['index']}: {rp['selection']['why']}" for rp in summary["replicates"]]
    cfg = summary["config"]
    pose = cfg["setting"] if cfg.get("select_pose") == "run" else "known"
    start = (
        "from a random start view of each training sequence, as a test episode starts, "
        "with the start unknown to the planner (--select-pose run)"
        if pose == "unknown"
        else "from every start view, with the pose known"
        + (" (--select-pose run gives the run's own setting)" if cfg["setting"] != pose else "")
    )
    return [
        *lines,
        "",
        "Each training image is scored by the model of the other fold, midway between two "
        "training views as a test frame is, at twice the test frames' angular gap "
        f"(interpolation; pessimistic). The replays run in the {pose}-pose setting, {start}.",
        "",
        *why,
    ]


def _planner_value_table(summary: dict[str, Any]) -> list[str]:
    pv = summary.get("planner_value")
    if not pv:
        return []
    lines = [
        "",
        "## Planner value per candidate model (test; reported, never used to choose)",
        "",
        "| model | single-view acc | random 1..4 | ig-adaptive 1..4 | views to 95%: random / "
        "ig | ig - random 1..4 (z) |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in pv.items():
        if "error" in row:
            lines.append(f"| {name} | {row['error']} | | | | |")
            continue
        v95 = row.get("views_to_95", {})  # summaries before it was recorded have none
        reach = " / ".join(
            "n/a" if p not in v95 else (">4" if v95[p] is None else str(v95[p]))
            for p in ("random", "ig-adaptive")
        )
        diffs = " ".join(
            "same" if d == 0 and z is None else f"{d:+.3f} ({_fmt(z, 1)})"
            for d, z in zip(row["difference"], row["z"], strict=True)
        )
        lines.append(
            f"| {name} | {row['single_view_accuracy']:.3f} | "
            + " ".join(f"{x:.3f}" for x in row["random"])
            + " | "
            + " ".join(f"{x:.3f}" for x in row["ig-adaptive"])
            + f" | {reach} | {diffs} |"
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
        + ". Per stage (wall seconds, all replicates; the policies replay side by side on "
        "the cores, so their own seconds overlap): "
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
                f"  {p['policy']} - random at {p['n_views']} views: "
                f"{_diff_cell(p['difference'], p['se'])}, {p['n_clusters']} sequences"
            )
    st = summary.get("stopping")
    if st is not None:
        for p in st["policies"]:
            if p["policy"] in ("random", "ig-adaptive"):
                vs = (
                    ""
                    if p["views_difference"] is None
                    else f", views vs random {_diff_cell(p['views_difference'], p['views_difference_se'])}"
                )
                lines.append(
                    f"  stop at loss <= {st['threshold']:g}: {p['policy']} {p['views']:.2f} views, "
                    f"accuracy {p['accuracy']:.3f}{vs}"
                )
    lines += [f"  skipped {p}: {why}" for p, why in summary["skipped_policies"].items()]
    lines.append(f"  wrote {out}/summary.json, report.md ({summary['timings']['total_s']:.0f} s)")
    return lines
