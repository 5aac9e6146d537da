"""The ``multiview_scale`` bench row: the multiview benchmark at 1,200 unknown-pose hypotheses.

Two parts, both printed:

- ``multiview_table_vs_products``: one unknown-pose information-gain call on a wide belief
  (every hypothesis held) at ``C = 100`` classes x ``M = 12`` views (``N = 1,200``, ``S = 8``
  samples), the table path (the ``(M, N, N, S)`` table read one view at a time: what the model
  did before, and still does for a sharp belief: see ``SoftScoreModel._objective``) over
  the generator's matrix products that replace it otherwise; timed in alternating rounds (:func:`~activeclass.bench.timing.paired_ratio`).
- ``multiview_scale``: a default both-pose run of ``benchmark multiview`` on a generated
  ``100``-class x ``72``-view image set (:mod:`activeclass.bench.synthetic_views`; ``quick``:
  ``20 x 36``, one replicate), with the wall seconds of every stage (descriptors, each
  candidate's fit, scoring, problems, each policy's replay, the oracle) per pose, the total,
  and the load average before and after (the machine is shared: the total is a wall time).
  The target (``multiview_scale_total_s``, full run only) is 15 minutes.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from activeclass.bench.timing import paired_ratio

__all__ = ["format_rows", "row_multiview_scale", "run_scale", "table_vs_products"]


def _gain_model(n_classes: int, n_views: int, n_samples: int) -> Any:
    from activeclass.models.softscore import PosteriorRatio, SoftScoreModel

    rng = np.random.default_rng(20101001)
    lik = PosteriorRatio(1.0, np.log(np.full(n_classes, 1.0 / n_classes)), n_views)
    samples = rng.normal(scale=3.0, size=(n_views, n_classes, n_samples, n_classes))
    return SoftScoreModel(lik, samples, tau=0.5, pose="unknown")


def table_vs_products(n_classes: int, n_views: int = 12, rounds: int = 3) -> dict[str, Any]:
    """The wide-belief gain's table path over its matrix products (see the module docstring)."""
    import activeclass.models.softscore as softscore

    model = _gain_model(n_classes, n_views, 8)
    n = model.n_hypotheses
    b = np.random.default_rng(1).dirichlet(np.ones(n))
    names = ("_DENSE_MIN", "_DENSE_SHARE", "_CLASS_DENSE_FACTOR")
    rule = [getattr(softscore, k) for k in names]

    def forced(values: tuple[Any, ...]) -> Any:
        for k, v in zip(names, values, strict=True):
            setattr(softscore, k, v)
        try:
            return model.information_gain(b)
        finally:
            for k, v in zip(names, rule, strict=True):
                setattr(softscore, k, v)

    def table() -> Any:  # every belief takes the table path
        return forced((1 << 62, float("inf"), 0.0))

    def products() -> Any:
        return forced((0, *rule[1:]))

    diff = float(np.max(np.abs(table() - products())))
    r = paired_ratio(table, products, repeats=1, rounds=rounds)
    return {
        "multiview_table_vs_products": r.ratio,
        "multiview_table_vs_products_spread": [r.low, r.high],
        "multiview_table_s": r.first_s,
        "multiview_products_s": r.second_s,
        "multiview_products_max_abs_diff": diff,
        "multiview_gain_n_hypotheses": n,
    }


def run_scale(out: Path, *, n_classes: int, n_views: int, **changes: Any) -> dict[str, Any]:
    """Write the generated set under ``out``, run ``benchmark multiview`` on it with both pose
    settings and the defaults otherwise (or ``changes`` to the config); per setting, the
    stages' seconds and the total."""
    from activeclass.bench.synthetic_views import write_synthetic_manifest
    from activeclass.experiments.multiview.benchmark import run_benchmark
    from activeclass.experiments.multiview.config import preset_config
    from activeclass.experiments.multiview.runs import plan_runs

    manifest = write_synthetic_manifest(out / "images", n_classes=n_classes, n_views=n_views)
    cfg = preset_config(
        None,
        **{
            "manifest": str(manifest),
            "settings": ("known", "unknown"),
            "figures": False,
            **changes,
        },
    )
    runs, _ = plan_runs(cfg, data_dir=None, out=out / "runs", nested=False)
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    settings: dict[str, Any] = {}
    for run in runs:
        t_run = time.perf_counter()
        summary = run_benchmark(run)
        settings[run.setting] = {
            "n_hypotheses": summary["dataset"]["n_hypotheses"],
            "total_s": round(time.perf_counter() - t_run, 1),
            "stages_s": {k: v["seconds"] for k, v in summary["stages"].items()},
        }
    return {
        "total_s": round(time.perf_counter() - t0, 1),
        "load_avg_before": [round(x, 2) for x in load_before],
        "load_avg_after": [round(x, 2) for x in os.getloadavg()],
        "n_classes": n_classes,
        "n_views": n_views,
        "settings": settings,
    }


def row_multiview_scale(quick: bool) -> dict[str, Any]:
    """The row (see the module docstring)."""
    out = table_vs_products(30 if quick else 100)
    with tempfile.TemporaryDirectory() as tmp:
        if quick:
            scale = run_scale(Path(tmp), n_classes=20, n_views=36, replicates=1)
        else:
            scale = run_scale(Path(tmp), n_classes=100, n_views=72)
    out["multiview_scale"] = scale
    out["multiview_scale_quick_total_s" if quick else "multiview_scale_total_s"] = scale["total_s"]
    return out


def format_rows(res: dict[str, Any]) -> list[str]:
    """The row's lines under the bench table: the ratio, then every stage per pose setting."""
    sc = res["multiview_scale"]
    lines = [
        "",
        f"Unknown-pose gain, wide belief, N = {res['multiview_gain_n_hypotheses']}: table path "
        f"{res['multiview_table_s']:.3g} s, products {res['multiview_products_s']:.3g} s, "
        f"ratio {res['multiview_table_vs_products']:.3g} (rounds "
        f"{res['multiview_table_vs_products_spread'][0]:.3g}-"
        f"{res['multiview_table_vs_products_spread'][1]:.3g}), max |diff| "
        f"{res['multiview_products_max_abs_diff']:.2g}",
        "",
        f"benchmark multiview, both poses, {sc['n_classes']} classes x {sc['n_views']} views: "
        f"{sc['total_s']:.0f} s wall (load average {sc['load_avg_before']} before, "
        f"{sc['load_avg_after']} after)",
        "",
        "| pose | hypotheses | stage | seconds |",
        "|---|---|---|---|",
    ]
    for pose, st in sc["settings"].items():
        for stage, sec in st["stages_s"].items():
            lines.append(f"| {pose} | {st['n_hypotheses']} | {stage} | {sec:.1f} |")
        lines.append(f"| {pose} | {st['n_hypotheses']} | **total** | {st['total_s']:.1f} |")
    return lines
