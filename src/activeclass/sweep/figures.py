"""Standard figures of a sweep store: each metric against the number of views, per policy.

One figure per problem x stop rule x metric (``correct`` as accuracy, ``expected_loss``,
``entropy``, ``cost``), mean +- 1 sd over every episode of every seed (an episode that stopped
early keeps its final value). Curves come from :func:`activeclass.report.curves_from_frame`
and are drawn with :func:`activeclass.plot.curves`; ``summary.json``
(:func:`activeclass.report.write_summary`) holds them as numbers.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pandas as pd

from activeclass.sweep.errors import SweepError

__all__ = ["METRICS", "curve_list", "plot_store"]

#: Metrics drawn by default: column of the evaluation table -> axis label.
METRICS = {
    "correct": "accuracy",
    "expected_loss": "expected loss",
    "entropy": "entropy (nats)",
    "cost": "travel cost",
}


def curve_list(df: pd.DataFrame, metric: str, test_object: str) -> list[dict[str, Any]]:
    """Curves ``{policy, metric, n_views, mean, sd, n_episodes, ...}`` of a sweep table.

    Episodes are told apart by ``(trial, episode)`` (episode numbers restart in every trial);
    curves are per ``policy_label``.
    """
    from activeclass.report import curves_from_frame

    tab = df.assign(episode=df.groupby(["trial", "episode"], sort=False).ngroup())
    return curves_from_frame(
        tab, metric, experiment="sweep", test_object=test_object, group="policy_label"
    )


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=-]+", "_", text).strip("_")[:120] or "x"


def plot_store(store: Any, out_dir: str | Path, *, metrics: list[str] | None = None) -> list[Path]:
    """Draw the standard figures of every done trial in ``store`` into ``out_dir``.

    Returns the PNG paths written; ``out_dir/summary.json`` holds the curves and a headline
    (trials done and failed).
    """
    try:
        import matplotlib  # noqa: F401
    except ImportError as exc:
        raise SweepError("sweep plot needs matplotlib: pip install 'activeclass[plot]'") from exc
    from activeclass.plot import curves as plot_curves
    from activeclass.report import write_summary

    df = store.results_frame()
    if df.empty:
        raise SweepError(f"store {str(store.path)!r} has no finished trials to plot")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    summary: list[dict[str, Any]] = []
    for (prob, stop), g in df.groupby(["problem", "stop"], sort=True):
        for metric in metrics or list(METRICS):
            if metric not in g.columns:
                continue
            cs = curve_list(g, metric, str(prob))
            for c in cs:
                c["stop"] = str(stop)
            path = out / f"{_slug(str(prob))}__{_slug(str(stop))}__{metric}.png"
            plot_curves(cs, title=f"{prob}\nstop {stop}", ylabel=METRICS.get(metric), path=path)
            written.append(path)
            summary.extend(cs)
    trials = store.trials_frame()
    headline = {
        "trials_done": int((trials["status"] == "done").sum()),
        "trials_failed": int((trials["status"] == "failed").sum()),
        "episodes": int(df.groupby(["trial", "episode"]).ngroups),
    }
    write_summary(out / "summary.json", summary, headline, store=str(store.path))
    return written
