"""Curve records: a table's metric per number of views, and the views a curve needs to reach a target.

A curve is ``{experiment, test_object, policy, metric, n_views, mean, sd, n_episodes}`` (see
:mod:`activeclass.report`, which re-exports these functions and writes curves to
``summary.json``). This module is below both :mod:`activeclass.report` and
:mod:`activeclass.plot`: the figures draw curves, and the report writes figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from activeclass.errors import InvalidProblem

__all__ = ["curves_from_frame", "find_curve", "views_to_reach"]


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
    # the columns used, without df.attrs: pandas deep-copies attrs on every operation
    frame = pd.DataFrame(
        {
            "_g": df[group].to_numpy(),
            "episode": df["episode"].to_numpy(),
            "step": df["step"].to_numpy(),
            "_v": df[metric].astype(float).to_numpy(),
        }
    )
    for key, g in frame.groupby("_g", sort=False):
        wide = _wide(g)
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


def _wide(g: Any) -> Any:
    """The (episode x step) table of ``g._v``, as ``pivot_table(aggfunc="last")`` makes it.

    When every (episode, step) pair is unique and no value is NaN (the harness's tables) the
    frame is built from numpy directly, with the same values, labels and memory layout as the
    pivot (so every statistic computed from it is the same to the last bit); otherwise it is
    the pivot itself.
    """
    import pandas as pd

    ep = g["episode"].to_numpy()
    st = g["step"].to_numpy()
    v = g["_v"].to_numpy()
    eps, row = np.unique(ep, return_inverse=True)
    steps, col = np.unique(st, return_inverse=True)
    if np.isnan(v).any() or np.unique(row * steps.size + col).size != v.size:
        vals = g[["episode", "step", "_v"]]
        return vals.pivot_table(index="episode", columns="step", values="_v", aggfunc="last")
    table = np.full((eps.size, steps.size), np.nan)
    table[row, col] = v
    return pd.DataFrame(
        table,
        index=pd.Index(eps, name="episode"),
        columns=pd.Index(steps, name="step"),
        copy=False,  # the pivot's layout: the block is this array transposed
    )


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
