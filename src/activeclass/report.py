"""Shared output helpers for experiments: performance curves and ``summary.json``.

Every experiment (the CLI's ``evaluate``, ``reproduce ...``, ``benchmark ...``, sweeps) reports
its results the same way: a list of *curves*, one per (experiment, test object, policy, metric),

.. code-block:: json

    {"experiment": "4a", "test_object": "cube", "policy": "ig-adaptive", "metric": "accuracy",
     "n_views": [0, 1, 2], "mean": [0.2, 0.61, 0.83], "sd": [0.4, 0.49, 0.38],
     "n_episodes": [100, 100, 100]}

and a ``headline`` of the few numbers a reader checks first, written by :func:`write_summary`
together with the software versions, the seed and the command line.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import sys
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from activeclass.errors import InvalidProblem

__all__ = [
    "curves_from_frame",
    "find_curve",
    "to_jsonable",
    "versions",
    "views_to_reach",
    "write_summary",
]

_VERSION_PACKAGES = (
    "numpy",
    "scipy",
    "pandas",
    "matplotlib",
    "opencv-python-headless",
    "scikit-learn",
)


def curves_from_frame(
    df: Any,
    metric: str,
    *,
    experiment: str,
    test_object: str | None = None,
    group: str = "policy",
    label: str | None = None,
    steps: Sequence[int] | None = None,
    carry_forward: bool = True,
    ddof: int = 1,
) -> list[dict[str, Any]]:
    """Mean and standard deviation of ``metric`` per number of views, one curve per group.

    Parameters
    ----------
    df : pandas.DataFrame
        A table from :func:`activeclass.evaluate`: columns ``group``, ``episode``, ``step``
        (number of views taken, 0 = the prior) and ``metric``. Booleans (``correct``) average to
        a fraction (accuracy).
    metric : str
        The column to summarize.
    experiment : str
        Written into every curve.
    test_object : str, optional
        Written into every curve (``null`` when not given).
    group : str, default "policy"
        The column that tells curves apart (written under the ``policy`` key).
    label : str, optional
        The metric's name in the curves (default ``metric``; e.g. ``"accuracy"`` for
        ``"correct"``).
    steps : sequence of int, optional
        Only these numbers of views (default: every step in the table).
    carry_forward : bool, default True
        An episode that stopped early (a loss threshold, a budget, no view left) keeps its last
        value at later steps, so every point averages the same episodes. ``False``: a point
        averages only the episodes that took that many views.
    ddof : int, default 1
        Delta degrees of freedom of the standard deviation (1: the sample sd). A point with a
        single episode has sd 0.

    Returns
    -------
    list of dict
        ``{experiment, test_object, policy, metric, n_views, mean, sd, n_episodes}``, in the order
        the groups first appear in ``df``; lists are plain Python numbers (JSON-ready).
    """
    import pandas as pd

    for col in (group, "episode", "step", metric):
        if col not in df.columns:
            raise InvalidProblem(
                f"df: no column {col!r} (columns: {', '.join(map(str, df.columns))})"
            )
    name = label or metric
    out: list[dict[str, Any]] = []
    for key, g in df.groupby(group, sort=False):
        # (episode x step) table of the metric
        vals = g[["episode", "step"]].assign(_v=g[metric].astype(float))
        wide = vals.pivot_table(index="episode", columns="step", values="_v", aggfunc="last")
        if carry_forward:
            last = int(wide.columns.max())
            if steps is not None and len(steps):
                last = max(last, max(int(x) for x in steps))  # stopped early: carry to the end
            wide = wide.reindex(columns=range(int(wide.columns.min()), last + 1))
            wide = wide.ffill(axis=1)
        if steps is not None:
            wide = wide.reindex(columns=[int(s) for s in steps])
            wide = wide.loc[:, wide.notna().any(axis=0)]
        count = wide.notna().sum(axis=0)
        mean = wide.mean(axis=0)
        sd = wide.std(axis=0, ddof=ddof).where(count > ddof, 0.0)
        out.append(
            {
                "experiment": experiment,
                "test_object": test_object,
                "policy": str(key[0] if isinstance(key, tuple) else key),
                "metric": name,
                "n_views": [int(s) for s in wide.columns],
                "mean": [float(x) for x in mean],
                "sd": [float(x) for x in pd.Series(sd).fillna(0.0)],
                "n_episodes": [int(c) for c in count],
            }
        )
    return out


def find_curve(curves: Sequence[Mapping[str, Any]], **match: Any) -> Mapping[str, Any]:
    """The one curve whose keys equal ``match`` (e.g. ``policy="random", metric="accuracy"``)."""
    hits = [c for c in curves if all(c.get(k) == v for k, v in match.items())]
    if len(hits) != 1:
        raise InvalidProblem(f"curves: {len(hits)} curves match {match!r}, expected exactly 1")
    return hits[0]


def views_to_reach(
    curve: Mapping[str, Any], target: float, *, decreasing: bool = False
) -> int | None:
    """The fewest views at which the curve's mean reaches ``target``, or ``None`` if it never does.

    ``decreasing=True`` for metrics where lower is better (expected loss, entropy): the first
    point with ``mean <= target``; otherwise the first with ``mean >= target``.

    >>> views_to_reach({"n_views": [0, 1, 2, 3], "mean": [0.2, 0.7, 0.9, 0.95]}, 0.9)
    2
    >>> views_to_reach({"n_views": [0, 1], "mean": [0.2, 0.7]}, 0.9) is None
    True
    """
    n = np.asarray(curve["n_views"])
    m = np.asarray(curve["mean"], dtype=float)
    if n.shape != m.shape:
        raise InvalidProblem(f"curve: n_views has {n.size} points but mean has {m.size}")
    hit = m <= target if decreasing else m >= target
    if not hit.any():
        return None
    return int(n[int(np.argmax(hit))])


def versions() -> dict[str, str]:
    """Versions of Python, activeclass and the installed scientific packages."""
    out = {"python": platform.python_version()}
    try:
        out["activeclass"] = metadata.version("activeclass")
    except metadata.PackageNotFoundError:
        from activeclass import __version__

        out["activeclass"] = __version__
    for pkg in _VERSION_PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            continue
    return out


def to_jsonable(obj: Any) -> Any:
    """``obj`` with numpy scalars/arrays, paths and tuples made JSON types; NaN/inf become null."""
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, Path):
        return str(obj)
    if obj is None or isinstance(obj, str):
        return obj
    raise InvalidProblem(f"cannot write {type(obj).__name__} {obj!r:.60} to JSON")


def _dumps(obj: Any, level: int = 0) -> str:
    """JSON with one key per line but lists of numbers and strings on one line (diff-friendly)."""
    pad, inner = " " * level, " " * (level + 1)
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f"{inner}{json.dumps(k)}: {_dumps(v, level + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, list) and any(isinstance(v, (dict, list)) for v in obj):
        items = [f"{inner}{_dumps(v, level + 1)}" for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(obj, allow_nan=False)


def write_summary(
    path: str | Path,
    curves: Sequence[Mapping[str, Any]],
    headline: Mapping[str, Any],
    *,
    seed: int | None = None,
    command: Sequence[str] | str | None = None,
    **extra: Any,
) -> Path:
    """Write ``summary.json``: curves, headline, versions, seed and command line.

    Parameters
    ----------
    path : str or Path
        The file (its folder is created). Written atomically (a temporary file, then renamed).
    curves : sequence of dict
        As from :func:`curves_from_frame`.
    headline : mapping
        The few numbers a reader checks first.
    seed : int, optional
    command : sequence of str or str, optional
        Default: this process's command line (``sys.argv``).
    **extra
        More top-level keys (configuration, wall time, file list, ...).

    Returns
    -------
    Path
    """
    p = Path(path)
    if command is None:
        command = [Path(sys.argv[0]).name, *sys.argv[1:]] if sys.argv and sys.argv[0] else []
    cmd = command if isinstance(command, str) else " ".join(str(c) for c in command)
    doc: dict[str, Any] = {
        "curves": list(curves),
        "headline": dict(headline),
        "seed": seed,
        "command": cmd,
        "versions": versions(),
        "created_utc": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
    }
    for k, v in extra.items():
        if k in doc:
            raise InvalidProblem(f"write_summary: extra key {k!r} clashes with a standard key")
        doc[k] = v
    text = _dumps(to_jsonable(doc))
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    tmp.write_text(text + "\n", encoding="utf-8")
    os.replace(tmp, p)
    return p
