"""Figures of the multi-view benchmark (matplotlib, Agg backend; an optional dependency).

Every title names the data set, the pose setting and what is plotted; legends sit outside the
data; each policy has its project-wide look (:func:`activeclass.plot.policy_style`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["dataset_title", "write_figures"]

#: Display names of the data sets the experiment knows (others show their folder name).
_SET_NAMES = {"turntable": "sonar turntable", "coil20": "COIL-20", "coil100": "COIL-100"}


def dataset_title(summary: dict[str, Any]) -> str:
    """``"COIL-20, known pose"``: the data set (``summary["dataset"]["name"]`` when the
    benchmark records it, else the output folder above the pose folder) and the pose."""
    cfg = summary["config"]
    name = summary.get("dataset", {}).get("name")
    if not name:
        out = Path(str(cfg.get("out", "")))
        name = out.parent.name if out.name in ("known", "unknown") else out.name
    return f"{_SET_NAMES.get(name, name or 'data')}, {cfg['setting']} pose"


def write_figures(out: Path, summary: dict[str, Any]) -> list[str]:
    """Write the benchmark's PNG figures to ``out``; returns their file names.

    * ``accuracy.png``: accuracy vs number of views (mean +- 1 cluster s.e., pooled over
      replicates) per policy, with the hindsight oracle and the single-view accuracy;
    * ``rotation_cost.png``: cumulative rotation (degrees) vs views;
    * ``ig_vs_accuracy.png``: per view, the chosen model's training-only information gain from
      the prior against the measured test accuracy there (first replicate);
    * ``reliability.png``: reliability diagrams of every candidate, training cross-validation
      and test (first replicate).
    """
    where = dataset_title(summary)
    names = _curve_figures(out, summary, where)
    rep = summary["replicates"][0]
    names.append(_ig_figure(out, rep, where))
    names.append(_reliability_figure(out, rep, where))
    return names


def _curve_figures(out: Path, summary: dict[str, Any], where: str) -> list[str]:
    """``accuracy.png`` and ``rotation_cost.png``: each policy's curve against views."""
    from matplotlib.figure import Figure

    from activeclass.plot import legend_outside, policy_style

    names = []
    cfg, hl = summary["config"], summary["headline"]
    setup = f"{cfg['split']} split, training views every {summary['dataset']['spacing_deg']:g} deg"
    policies = list(dict.fromkeys(c["policy"] for c in summary["curves"]))
    for metric, fname, ylabel in (
        ("accuracy", "accuracy.png", "accuracy"),
        ("rotation_cost_deg", "rotation_cost.png", "cumulative rotation (deg)"),
    ):
        fig = Figure(figsize=(7.6, 4.4), layout="constrained")
        ax = fig.subplots()
        sel = [c for c in summary["curves"] if c["metric"] == metric]
        dodge = np.linspace(-0.08, 0.08, len(sel)) if len(sel) > 1 else [0.0]
        for i, c in enumerate(sel):
            ax.errorbar(
                np.asarray(c["n_views"], dtype=float) + dodge[i],
                c["mean"],
                yerr=c["se"],
                ms=4,
                capsize=2,
                label=c["policy"],
                **policy_style(c["policy"], policies.index(c["policy"])),
            )
        if metric == "accuracy":
            orc = hl["oracle_accuracy_at"]
            if orc:
                ks = sorted(int(k) for k in orc)
                ax.plot(
                    ks,
                    [orc[str(k)] for k in ks],
                    label="hindsight oracle",
                    **policy_style("hindsight oracle"),
                )
            ax.axhline(hl["single_view_accuracy"], color="k", ls="--", lw=1, label="single view")
            ax.set_ylim(top=1.01)
        ax.set_xlabel("number of views")
        ax.set_ylabel(ylabel)
        what = "accuracy" if metric == "accuracy" else "rotation"
        ax.set_title(f"{where}: {what} vs views (mean ± 1 s.e.)\n{setup}", fontsize=9)
        ax.grid(alpha=0.3)
        legend_outside(ax)
        fig.savefig(out / fname, dpi=120)
        names.append(fname)
    return names


def _ig_figure(out: Path, rep: dict[str, Any], where: str) -> str:
    """``ig_vs_accuracy.png``: per view, the chosen model's gain from the prior against the
    measured test accuracy (first replicate)."""
    from matplotlib.figure import Figure

    from activeclass.plot import label_points

    s = rep["models"][rep["chosen_model"]]
    fig = Figure(figsize=(5.6, 4.4), layout="constrained")
    ax = fig.subplots()
    x, y = s["ig_from_prior_per_view"], s["test_accuracy_per_view"]
    ax.scatter(x, y, s=18, color="tab:blue")
    ax.margins(0.12)
    rho = s["spearman_ig_vs_test_accuracy"]
    corr = f", Spearman {rho:.2f}" if np.isfinite(rho) else ""
    ax.set_xlabel("training-only information gain from the prior (nats)")
    ax.set_ylabel("test accuracy at the view")
    ax.set_title(
        f"{where}: per-view information gain vs test accuracy\n"
        f"model {rep['chosen_model']}{corr}; labels: view index",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    label_points(ax, x, y, [str(m) for m in range(len(x))])
    fig.savefig(out / "ig_vs_accuracy.png", dpi=120)
    return "ig_vs_accuracy.png"


def _reliability_figure(out: Path, rep: dict[str, Any], where: str) -> str:
    """``reliability.png``: every candidate's reliability diagram, CV and test."""
    from matplotlib.figure import Figure

    from activeclass.plot import legend_outside, policy_style

    fig = Figure(figsize=(10.5, 4.4), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, part in zip(axes, ("cv", "test"), strict=True):
        ax.plot([0, 1], [0, 1], color="k", lw=0.8, ls=":", label="perfect calibration")
        for i, (k, sc) in enumerate(rep["models"].items()):
            rel = sc[f"{part}_reliability"]
            ok = np.asarray(rel["count"]) > 0
            conf = np.asarray(rel["confidence"], dtype=float)[ok]
            acc = np.asarray(rel["accuracy"], dtype=float)[ok]
            ece = f"ECE {sc['cv_ece']:.2f} CV, {sc['test_ece']:.2f} test"
            ax.plot(conf, acc, ms=3, label=f"{k} ({ece})", **policy_style(k, i))
        ax.set_xlabel("single-view posterior confidence")
        ax.set_title(
            "training cross-validation" if part == "cv" else "test (reported only)", fontsize=9
        )
        ax.grid(alpha=0.3)
    legend_outside(axes[1], fontsize=7)  # one legend for both panels: the same models
    axes[0].set_ylabel("fraction correct")
    fig.suptitle(f"{where}: reliability of the candidate models (first replicate)", fontsize=10)
    fig.savefig(out / "reliability.png", dpi=120)
    return "reliability.png"
