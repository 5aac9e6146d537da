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
      the prior against the measured test accuracy there (first replicate).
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
    return names
