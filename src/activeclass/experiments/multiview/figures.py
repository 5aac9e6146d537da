"""Figures of the multi-view benchmark (matplotlib, Agg backend; an optional dependency)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_figures"]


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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    cfg, hl = summary["config"], summary["headline"]
    title = (
        f"{cfg['setting']} pose, {cfg['split']} split, {summary['dataset']['spacing_deg']:g} deg"
    )
    for metric, fname, ylabel in (
        ("accuracy", "accuracy.png", "accuracy"),
        ("rotation_cost_deg", "rotation_cost.png", "rotation (deg)"),
    ):
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        for c in summary["curves"]:
            if c["metric"] == metric:
                ax.errorbar(
                    c["n_views"],
                    c["mean"],
                    yerr=c["se"],
                    marker="o",
                    ms=3,
                    capsize=2,
                    label=c["policy"],
                )
        if metric == "accuracy":
            orc = hl["oracle_accuracy_at"]
            if orc:
                ks = sorted(int(k) for k in orc)
                ax.plot(ks, [orc[str(k)] for k in ks], "k:", marker="^", label="hindsight oracle")
            ax.axhline(hl["single_view_accuracy"], color="k", ls="--", lw=1, label="single view")
            ax.set_ylim(top=1.01)
        ax.set_xlabel("number of views")
        ax.set_ylabel(ylabel)
        ax.set_title(title + " (mean +- 1 s.e.)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / fname, dpi=120)
        plt.close(fig)
        names.append(fname)
    rep = summary["replicates"][0]
    s = rep["models"][rep["chosen_model"]]
    fig, ax = plt.subplots(figsize=(4.8, 4.0))
    ax.scatter(s["ig_from_prior_per_view"], s["test_accuracy_per_view"])
    for m, (x, y) in enumerate(
        zip(s["ig_from_prior_per_view"], s["test_accuracy_per_view"], strict=True)
    ):
        ax.annotate(str(m), (x, y), fontsize=7)
    rho = s["spearman_ig_vs_test_accuracy"]
    ax.set_xlabel("training-only information gain from the prior (nats)")
    ax.set_ylabel("test accuracy at the view")
    ax.set_title(
        f"{rep['chosen_model']}: Spearman {rho:.2f}" if np.isfinite(rho) else rep["chosen_model"],
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "ig_vs_accuracy.png", dpi=120)
    plt.close(fig)
    names.append("ig_vs_accuracy.png")
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.2), sharey=True)
    for ax, part in zip(axes, ("cv", "test"), strict=True):
        ax.plot([0, 1], [0, 1], color="k", lw=0.8, ls=":")
        for k, sc in rep["models"].items():
            rel = sc[f"{part}_reliability"]
            ok = np.asarray(rel["count"]) > 0
            conf = np.asarray(rel["confidence"], dtype=float)[ok]
            acc = np.asarray(rel["accuracy"], dtype=float)[ok]
            ax.plot(conf, acc, marker="o", ms=3, label=f"{k} (ECE {sc[f'{part}_ece']:.2f})")
        ax.set_xlabel("single-view posterior confidence")
        ax.set_title("training CV" if part == "cv" else "test (reported only)", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fraction correct")
    fig.tight_layout()
    fig.savefig(out / "reliability.png", dpi=120)
    plt.close(fig)
    names.append("reliability.png")
    return names
