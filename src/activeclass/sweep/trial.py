"""Running one trial, and the compact encoding of its result table.

:func:`run_trial` is what every backend executes (in-process, a process pool, a Dask
worker): a pure function of the trial payload that never raises for an error inside the trial;
the error is returned as data so the sweep records it and goes on.
"""

from __future__ import annotations

import json
import os
import socket
import time
import traceback
import zlib
from collections.abc import Collection, Mapping
from typing import Any

import numpy as np
import pandas as pd

from activeclass.errors import LimitExceeded, echo
from activeclass.sweep.errors import StoreError

__all__ = [
    "MAX_RESULT_BYTES",
    "build_stop",
    "decode_table",
    "encode_table",
    "run_trial",
    "summarize",
]

#: Largest result table, as the JSON text inside the zlib stream (32 MiB, about 150,000 rows of
#: an evaluate table; a 1,000-episode, 24-view trial is 25,000). A trial with a larger table
#: fails with this limit; a stored blob that inflates beyond it is refused after inflating this
#: much (a third of a second), not decoded. Raise ``activeclass.sweep.trial.MAX_RESULT_BYTES``
#: to allow more.
MAX_RESULT_BYTES = 2**25
#: The dtype each standard evaluate column must have in a stored table (``outcome`` any).
_COLUMN_DTYPES = {
    "policy": ("str",),
    "episode": ("int64",),
    "instance": ("int64",),
    "step": ("int64",),
    "view": ("int64",),
    "hypothesis": ("int64",),
    "decision": ("int64",),
    "correct": ("bool",),
    "loss": ("float64", "int64"),
    "expected_loss": ("float64", "int64"),
    "entropy": ("float64", "int64"),
    "cost": ("float64", "int64"),
}
_DTYPES = ("bool", "int64", "float64", "object", "str")


def build_stop(stop: Mapping[str, Any]) -> Any:
    """The :class:`~activeclass.stopping.StopRule` of a stop mapping (rules combined with ``|``)."""
    from activeclass.stopping import Budget, ExpectedLossBelow, MaxViews

    rules: list[Any] = []
    if "max_views" in stop:
        rules.append(MaxViews(int(stop["max_views"])))
    if "expected_loss_below" in stop:
        rules.append(ExpectedLossBelow(float(stop["expected_loss_below"])))
    if "budget" in stop:
        rules.append(Budget(float(stop["budget"])))
    rule = rules[0]
    for r in rules[1:]:
        rule = rule | r
    return rule


def _jsonable(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def encode_table(df: pd.DataFrame) -> bytes:
    """A result table as zlib-compressed, column-oriented JSON.

    Floats are written with ``repr`` precision, so :func:`decode_table` gives back the exact
    values.
    """
    if df.attrs:  # pandas deep-copies attrs on every column access: drop them once
        df = df.copy(deep=False)
        df.attrs = {}
    cols = []
    for name in df.columns:
        s = df[name]
        kind = s.dtype.kind
        if kind in "iub":
            values = s.to_numpy().tolist()
            dtype = "bool" if kind == "b" else "int64"
        elif kind == "f":
            values = s.to_numpy(dtype=np.float64).tolist()
            dtype = "float64"
        else:
            values = [_jsonable(v) for v in s.tolist()]
            dtype = "object" if any(isinstance(v, list) for v in values) else "str"
        cols.append({"name": str(name), "dtype": dtype, "values": values})
    text = json.dumps({"n_rows": len(df), "columns": cols}, separators=(",", ":")).encode()
    if len(text) > MAX_RESULT_BYTES:
        raise LimitExceeded(
            f"result table: {len(df)} rows are {len(text)} bytes of JSON, beyond the limit "
            f"MAX_RESULT_BYTES = {MAX_RESULT_BYTES} (fewer episodes per trial, or raise "
            "activeclass.sweep.trial.MAX_RESULT_BYTES)"
        )
    return zlib.compress(text, 6)


def _inflate(blob: Any) -> bytes:
    """The JSON text of a stored table, inflated within :data:`MAX_RESULT_BYTES`."""
    if blob is None:
        raise StoreError("no result table stored (NULL)")
    if not isinstance(blob, bytes):
        raise StoreError(f"the result is a {type(blob).__name__}, not a compressed table")
    d = zlib.decompressobj()
    try:
        text = d.decompress(blob, MAX_RESULT_BYTES + 1)
    except zlib.error as exc:
        raise StoreError(f"the result is not a zlib stream or is damaged ({exc})") from exc
    if len(text) > MAX_RESULT_BYTES:
        raise StoreError(
            f"the result table inflates beyond the limit MAX_RESULT_BYTES = {MAX_RESULT_BYTES} "
            f"bytes ({len(blob)} compressed); refused before decoding (raise "
            "activeclass.sweep.trial.MAX_RESULT_BYTES to read it)"
        )
    if not d.eof:
        raise StoreError(f"the result's zlib stream is truncated ({len(blob)} bytes)")
    return text


def _column(c: Any, i: int, n_rows: int) -> tuple[str, Any]:
    """Column ``i`` of a stored table as a name and the values pandas takes."""
    if not isinstance(c, dict) or not {"name", "dtype", "values"} <= c.keys():
        raise StoreError(f"column {i} is not a name, dtype and values")
    name, dtype, v = c["name"], c["dtype"], c["values"]
    if not isinstance(name, str) or dtype not in _DTYPES or not isinstance(v, list):
        raise StoreError(f"column {i} ({echo(name)}) has a bad name, dtype {echo(dtype)} or values")
    if len(v) != n_rows:
        raise StoreError(f"column {name!r} has {len(v)} values for n_rows = {n_rows}")
    want = _COLUMN_DTYPES.get(name)
    if want is not None and dtype not in want:
        raise StoreError(f"column {name!r} has dtype {dtype}, expected {' or '.join(want)}")
    if dtype == "object":
        return name, pd.Series([tuple(x) if isinstance(x, list) else x for x in v], dtype=object)
    if dtype == "str":
        if not all(isinstance(x, str) for x in v):
            raise StoreError(f"column {name!r}: dtype str holds values that are not strings")
        return name, pd.Series(v, dtype=object).astype(str)
    try:
        arr = np.asarray(v)
    except (TypeError, ValueError) as exc:
        raise StoreError(f"column {name!r}: values are not {dtype}s ({exc})") from exc
    kinds = {"bool": "b", "int64": "iu", "float64": "iuf"}[dtype]
    if arr.shape != (n_rows,) or (n_rows and arr.dtype.kind not in kinds):
        raise StoreError(f"column {name!r}: values are not {dtype}s (got {arr.dtype})")
    if arr.dtype.kind == "u" and dtype == "int64" and arr.max() > np.iinfo(np.int64).max:
        raise StoreError(f"column {name!r}: a value does not fit int64")
    return name, arr.astype(dtype)


def decode_table(blob: bytes, *, required: Collection[str] = ()) -> pd.DataFrame:
    """Inverse of :func:`encode_table` (list outcomes come back as tuples).

    The blob is untrusted (a store file may come from anyone): it is inflated within
    :data:`MAX_RESULT_BYTES`, and the table must be what :func:`encode_table` writes: columns
    of a known dtype with ``n_rows`` values each, the standard evaluate columns (when present)
    of their dtype, and every column in ``required`` (the store requires
    :data:`activeclass.evaluation.COLUMNS`).

    Raises
    ------
    StoreError
        The reason in one line (the store adds its path and the trial).
    """
    text = _inflate(blob)
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:  # UnicodeDecodeError is a ValueError
        raise StoreError(f"the result is not a JSON table ({type(exc).__name__})") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("columns"), list):
        raise StoreError("the result table has no 'columns' list")
    n_rows = doc.get("n_rows")
    if isinstance(n_rows, bool) or not isinstance(n_rows, int) or n_rows < 0:
        raise StoreError(f"the result table's n_rows is {echo(n_rows)}, not a count")
    data = dict(_column(c, i, n_rows) for i, c in enumerate(doc["columns"]))
    if len(data) != len(doc["columns"]):
        raise StoreError("the result table repeats a column name")
    missing = [c for c in required if c not in data]
    if missing:
        raise StoreError(f"the result table lacks the column(s) {', '.join(missing)}")
    return pd.DataFrame(data, index=pd.RangeIndex(n_rows))


def summarize(df: pd.DataFrame) -> dict[str, float | int]:
    """Final-step accuracy, loss, number of views and cost, averaged over episodes."""
    if df.attrs:
        df = df.copy(deep=False)
        df.attrs = {}
    ep, step = df["episode"].to_numpy(), df["step"].to_numpy()
    order = np.lexsort((step, ep))
    e = ep[order]
    last = order[np.r_[e[1:] != e[:-1], True]]  # the final step of each episode
    return {
        "n_rows": len(df),
        "n_episodes": int(last.size),
        "accuracy": float(df["correct"].to_numpy()[last].mean()),
        "loss": float(df["loss"].to_numpy()[last].mean()),
        "views": float(step[last].mean()),
        "cost": float(df["cost"].to_numpy()[last].mean()),
    }


_CONTROLLER: Any = None


def _one_blas_thread() -> Any:
    """``threadpool_limits(1)`` as a context, with the library scan done once per process."""
    global _CONTROLLER
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1)


def execute(payload: Mapping[str, Any]) -> pd.DataFrame:
    """Run a trial and return its :func:`activeclass.evaluate` table (raises on error)."""
    from activeclass.evaluation import evaluate
    from activeclass.policies import spec
    from activeclass.sweep.sources import build_problem

    cfg = payload["config"]
    problem, extra = build_problem(cfg["problem"], seed=int(cfg["seed"]), path=payload.get("path"))
    policy = spec(cfg["policy"]["name"]).make(**cfg["policy"]["params"])
    kwargs: dict[str, Any] = dict(extra)
    if "random_orderings" in cfg:
        kwargs["random_orderings"] = int(cfg["random_orderings"])
    # One BLAS thread everywhere: parallelism comes from workers, and the same thread count
    # on every backend keeps the floating-point results identical.
    with _one_blas_thread():
        return evaluate(
            problem,
            [policy],
            stop=build_stop(cfg["stop"]),
            n_episodes=int(cfg["episodes"]),
            rng=int(cfg["seed"]),
            **kwargs,
        )


def _version() -> str:
    from activeclass import __version__

    return str(__version__)


def run_trial(payload: Mapping[str, Any]) -> dict[str, Any]:
    """Run one trial; never raises for an error inside the trial.

    Parameters
    ----------
    payload : mapping
        :meth:`Trial.payload`: ``{"key", "config", "path"}``.

    Returns
    -------
    dict
        ``key``, ``status`` (``"done"`` or ``"failed"``), ``error`` (one line, or None),
        ``traceback``, ``result`` (bytes from :func:`encode_table`, or None), ``summary``,
        ``started``/``finished`` (Unix time), ``seconds`` (wall time of the trial),
        ``worker`` (``host:pid``) and ``version`` (of activeclass on the worker).
    """
    started = time.time()
    t0 = time.perf_counter()
    out: dict[str, Any] = {
        "key": payload["key"],
        "status": "done",
        "error": None,
        "traceback": None,
        "result": None,
        "summary": None,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "version": _version(),
    }
    try:
        df = execute(payload)
        out["result"] = encode_table(df)
        out["summary"] = summarize(df)
    except Exception as exc:  # a failing trial is data, not a crash of the sweep
        out["status"] = "failed"
        first = str(exc).splitlines()[0] if str(exc) else ""
        out["error"] = f"{type(exc).__name__}: {first}" if first else type(exc).__name__
        out["traceback"] = traceback.format_exc()
    out["seconds"] = time.perf_counter() - t0
    out["started"] = started
    out["finished"] = time.time()
    return out
