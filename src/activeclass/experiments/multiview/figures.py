"""Figures of the multi-view benchmark (matplotlib, Agg backend; an optional dependency)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_figures"]


def write_figures(out: Path, summary: dict[str, Any], fit: Any, split: Any) -> list[str]:
    """Write the benchmark's PNG figures to ``out``; returns their file names.

    * ``accuracy.png``: accuracy vs number of views, mean +- 1 standard error over episodes, per
      policy, with the single-view accuracy of the classifier as a dashed line;
    * ``rotation_cost.png``: cumulative rotation (degrees) vs views;
    * ``informativeness_polar.png``: per-class information of each view (nats) around the turn,
      for the three most and the two least view-dependent classes;
    * ``reliability.png``: reliability diagrams of the observation models (training CV and test).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    cfg = summary["config"]
    title = (
        f"{cfg['setting']} pose, {cfg['split']} split, {summary['dataset']['spacing_deg']:g} deg"
    )

    for metric, fname, ylabel in (
        ("accuracy", "accuracy.png", "accuracy"),
        ("rotation_cost_deg", "rotation_cost.png", "rotation (deg)"),
    ):
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        for c in summary["curves"]:
            if c["metric"] != metric:
                continue
            x = np.asarray(c["n_views"])
            ax.errorbar(x, c["mean"], yerr=c["se"], marker="o", ms=3, capsize=2, label=c["policy"])
        if metric == "accuracy":
            ax.axhline(
                summary["split"]["single_view_accuracy"],
                color="k",
                ls="--",
                lw=1,
                label="single-view 1-NN",
            )
            ax.set_ylim(top=1.0)
        ax.set_xlabel("number of views")
        ax.set_ylabel(ylabel)
        ax.set_title(title + " (mean +- 1 s.e.)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / fname, dpi=120)
        plt.close(fig)
        names.append(fname)

    info = np.asarray([summary["informativeness"][c] for c in fit.classes])  # (C, M)
    pick = _polar_classes(info)
    theta = np.deg2rad(np.append(split.view_deg, split.view_deg[0]))
    ncol = 3
    nrow = int(np.ceil(len(pick) / ncol))
    fig = plt.figure(figsize=(3.2 * ncol, 3.2 * nrow + 0.6))
    for j, i in enumerate(pick):
        ax = fig.add_subplot(nrow, ncol, j + 1, projection="polar")
        ax.plot(theta, np.append(info[i], info[i][0]), marker="o", ms=3)
        ax.fill(theta, np.append(info[i], info[i][0]), alpha=0.2)
        ax.set_ylim(0, 1.05 * info[i].max())
        ax.set_title(fit.classes[i], fontsize=9)
        ax.tick_params(labelsize=6)
    fig.suptitle(
        "information of each view about the true class (nats, own radial scale)\n" + title,
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(out / "informativeness_polar.png", dpi=120)
    plt.close(fig)
    names.append("informativeness_polar.png")

    fig, axes = plt.subplots(1, 2, figsize=(9, 4.2), sharey=True)
    for ax, which in zip(axes, ("cv", "test"), strict=True):
        ax.plot([0, 1], [0, 1], color="k", lw=0.8, ls=":")
        for k, f in fit.models.items():
            rel = f.cv_reliability if which == "cv" else fit.test_calibration[k]["reliability"]
            ok = rel.count > 0
            ax.plot(
                rel.confidence[ok],
                rel.accuracy[ok],
                marker="o",
                ms=3,
                label=f"{k} (ECE {rel.ece:.2f})",
            )
        ax.set_xlabel("single-view posterior confidence")
        ax.set_title("training CV" if which == "cv" else "test (reported only)", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fraction correct")
    fig.tight_layout()
    fig.savefig(out / "reliability.png", dpi=120)
    plt.close(fig)
    names.append("reliability.png")
    return names


def _polar_classes(info: np.ndarray, k: int = 6) -> list[int]:
    """The ``k - 2`` most view-dependent classes (relative range) and the 2 least."""
    rel = (info.max(axis=1) - info.min(axis=1)) / np.maximum(info.mean(axis=1), 1e-12)
    order = np.argsort(rel)
    n_top = min(k - 2, len(order))
    top = [int(i) for i in order[::-1][:n_top]]
    rest = [int(i) for i in order if int(i) not in top][:2]
    return top + rest
