"""Fuzz the error contract: generated inputs against the API, the file readers and the CLI.

``python -m activeclass.bench.fuzz [--quick] [--seed S] [--json FILE]``

Every generated input is classified:

``accepted``
    The call returned and its result passed the invariant checks (a belief sums to 1, an
    information gain lies in ``[0, H(b)]``, a loaded problem holds what its file says...).
``documented``
    It raised an :class:`activeclass.Error` (the CLI: exit 2 with one ``activeclass: error:``
    line and no traceback).
``undocumented``
    Any other exception, a crash of the worker process, or a traceback on the command line.
``silent``
    It returned, but the result breaks an invariant or ignores part of the input (a complex
    array cast to real, a masked array's mask dropped, ``allow_revisit="false"`` taken as true,
    a sweep file importing a module it was not allowed to, a refused store file modified).
``hang``
    No answer within :data:`TIMEOUT` seconds.

Inputs run in worker processes under a memory cap (``resource.setrlimit(RLIMIT_AS)``,
:data:`MEMORY_CAP` bytes, counting the interpreter); a worker that dies is restarted after the
input that killed it, which counts as undocumented. The *resource* cases (alias bombs, lying
``.npz`` headers, huge sizes) run one per fresh process and report their time and peak memory;
each must be refused within :data:`RESOURCE_SECONDS` and the cap.

The target (issues 16 and 24): 0 undocumented, 0 silent, 0 hangs, every resource case within
its time (:data:`RESOURCE_SECONDS`, or its entry in :data:`RESOURCE_TARGETS`) and the cap.

Categories: ``api`` (the core functions), ``problem-file``, ``npz``, ``sweep-file`` (readers),
``store`` (damaged bytes, schema objects we did not create, hostile result blobs and configs),
``cli`` (the commands, one short error line), ``harness`` (user policies and models that raise
or return bad views inside ``evaluate``), ``env`` (the Gymnasium environment's actions, seeds
and arguments), ``overflow`` (costs and losses whose sums would overflow), ``models``
(degenerate inputs to the score models and MAT readers), ``sweep-run`` (``workers`` values and
claims of dead owners: a sweep must finish what they held).
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import warnings
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "CATEGORIES",
    "MEMORY_CAP",
    "RESOURCE_SECONDS",
    "RESOURCE_TARGETS",
    "TIMEOUT",
    "alias_bomb",
    "main",
    "resource_cases",
]

#: Address-space cap of every worker process, in bytes (the interpreter included).
MEMORY_CAP = 2**30
#: Seconds one input may take before it counts as a hang.
TIMEOUT = 20.0
#: Seconds within which each resource case must be refused.
RESOURCE_SECONDS = 1.0

#: Inputs per category in a full run (``--quick`` runs a tenth).
CATEGORIES: dict[str, int] = {
    "api": 4000,
    "problem-file": 3000,
    "npz": 800,
    "sweep-file": 1400,
    "store": 600,
    "cli": 600,
    "harness": 600,
    "env": 600,
    "overflow": 400,
    "models": 400,
    "sweep-run": 150,
}
#: Seconds within which a resource case must be refused, where it is not
#: :data:`RESOURCE_SECONDS`: the ragged YAML table must be read up to its second view to be
#: known ragged (40,000 rows, 120,000 parser events; libyaml alone takes about 0.35 s for them
#: on a loaded 2-core machine, the checks as much again).
RESOURCE_TARGETS: dict[str, float] = {"ragged-padding-13GiB": 2.0}

OUTCOMES = ("accepted", "documented", "undocumented", "silent", "hang")


class _Silent(Exception):
    """An invariant broke: the input was accepted with a wrong result."""


class _Hang(Exception):
    pass


def alias_bomb(levels: int = 7, width: int = 10) -> str:
    """A YAML document of ``levels`` levels of ``width`` aliases (``width**levels`` values)."""
    lines = ["a0: &a0 [" + ",".join(["x"] * width) + "]"]
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


# -- generators --------------------------------------------------------------------------------

_WEIRD_SCALARS: list[Any] = [
    None, True, "x", "no", "", -1, 0, 1, 2, 7, 1.5, -0.2, 1e300, -1e300, 2**63, 10**30,
    float("nan"), float("inf"), [], {}, [[]], {"npz": "zz"}, "1e-3", 1e-320,
]  # fmt: skip
_TOKENS = [
    ":", "- ", "[", "]", "{", "}", ",", "&a ", "*a ", "!!python/object/apply:os.system ['id']",
    "1e400", "-0.2", ".nan", "no", "9" * 400, "\t", "? [1, 2]\n: 3\n", "\n", "'", '"', "\\u0000",
    "likelihod", "<<: *a\n", "~", "0x1F", "!!binary aGVsbG8=", "%YAML 1.1\n---\n",
]  # fmt: skip


def _valid_doc(rng: np.random.Generator) -> dict[str, Any]:
    """A small valid problem document."""
    m, o, n = (int(x) for x in (rng.integers(1, 4), rng.integers(2, 4), rng.integers(1, 4)))
    like = rng.dirichlet(np.ones(o), size=(m, n))  # (M, N, O)
    doc: dict[str, Any] = {}
    if rng.random() < 0.5:
        doc["layout"] = "view-hypothesis-outcome"
        doc["likelihood"] = like.tolist()
    else:
        doc["likelihood"] = like.transpose(0, 2, 1).tolist()
    if rng.random() < 0.5:
        doc["prior"] = rng.dirichlet(np.ones(n)).tolist()
    if rng.random() < 0.4:
        doc["costs"] = rng.random(m).round(3).tolist()
    if rng.random() < 0.4:
        doc["hypotheses"] = [f"h{i}" for i in range(n)]
    if rng.random() < 0.3:
        doc["views"] = [f"v{i}" for i in range(m)]
    if rng.random() < 0.3:
        doc["loss"] = (1 - np.eye(n) + rng.random((n, n)).round(2)).tolist()
    if rng.random() < 0.3:
        doc["allow_revisit"] = bool(rng.random() < 0.5)
    return doc


def _leaves(x: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    yield path
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _leaves(v, (*path, i))


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    parent[path[-1]] = value
    return doc


def _mutate_doc(doc: Any, rng: np.random.Generator) -> Any:
    for _ in range(int(rng.integers(1, 4))):
        paths = list(_leaves(doc))
        path = paths[int(rng.integers(len(paths)))]
        r = rng.random()
        if r < 0.55:
            doc = _set(doc, path, _WEIRD_SCALARS[int(rng.integers(len(_WEIRD_SCALARS)))])
        elif r < 0.7 and path:
            parent = doc
            for p in path[:-1]:
                parent = parent[p]
            with contextlib.suppress(KeyError, IndexError, TypeError):
                del parent[path[-1]]
        elif r < 0.8 and isinstance(doc, dict):
            doc["likelihod" if rng.random() < 0.5 else "colour"] = 1
        elif r < 0.9:
            deep: Any = 0.5
            for _ in range(int(rng.integers(2, 80))):
                deep = [deep]
            doc = _set(doc, path, deep)
        else:
            with contextlib.suppress(Exception):
                doc = _set(doc, path, [_WEIRD_SCALARS[int(rng.integers(5))]] * 3)
    return doc


def _mutate_text(text: str, rng: np.random.Generator) -> bytes:
    data = text
    for _ in range(int(rng.integers(1, 4))):
        i = int(rng.integers(0, len(data) + 1))
        r = rng.random()
        if r < 0.35:
            data = data[:i] + _TOKENS[int(rng.integers(len(_TOKENS)))] + data[i:]
        elif r < 0.6:
            j = min(len(data), i + int(rng.integers(1, 20)))
            data = data[:i] + data[j:]
        elif r < 0.8:
            j = min(len(data), i + int(rng.integers(1, 40)))
            data = data[:i] + data[i:j] * int(rng.integers(2, 5)) + data[j:]
        else:
            data = data[:i] + chr(int(rng.integers(0, 0x250))) + data[i:]
    raw = data.encode("utf-8", "surrogatepass")
    if rng.random() < 0.05:
        raw = raw + b"\xff\xfe"
    return raw


def _dump(doc: Any, rng: np.random.Generator) -> tuple[str, str]:
    import yaml

    if rng.random() < 0.35:
        return ".json", json.dumps(doc)
    return ".yaml", yaml.safe_dump(doc, default_flow_style=bool(rng.random() < 0.5))


# -- checks ------------------------------------------------------------------------------------


def _check_problem(p: Any, doc: Any = None) -> None:
    like = p.likelihood
    if not (np.isfinite(like).all() and (like >= 0).all()):
        raise _Silent("likelihood not finite/non-negative")
    if not np.allclose(like.sum(axis=1), 1.0, atol=1e-6):
        raise _Silent("likelihood columns do not sum to 1")
    if not (np.isfinite(p.prior).all() and abs(p.prior.sum() - 1) < 1e-6):
        raise _Silent("prior not a distribution")
    if isinstance(doc, dict):
        if p.allow_revisit != (doc.get("allow_revisit") is True):
            raise _Silent("allow_revisit differs from the file")
        for key in ("hypotheses", "views"):
            if isinstance(doc.get(key), list) and list(getattr(p, key)) != doc[key]:
                raise _Silent(f"{key} differ from the file")


def _check_belief(b: Any, n: int) -> None:
    probs = np.asarray(b.probs)
    if probs.shape[-1] != n or not np.isfinite(probs).all() or (probs < 0).any():
        raise _Silent("belief not a distribution")
    if not np.allclose(probs.sum(axis=-1), 1.0, atol=1e-9):
        raise _Silent("belief does not sum to 1")


# -- categories --------------------------------------------------------------------------------


def _rand_array(rng: np.random.Generator, shape: tuple[int, ...]) -> Any:
    base = rng.dirichlet(np.ones(shape[1]), size=(shape[0], shape[2])).transpose(0, 2, 1)
    r = rng.random()
    if r < 0.4:
        return base
    if r < 0.5:
        return base.astype(complex) + (1j if rng.random() < 0.5 else 0)
    if r < 0.6:
        return np.ma.masked_array(base, mask=rng.random(base.shape) < 0.3)
    if r < 0.65:
        return base.astype(object)
    if r < 0.75:
        return base.tolist()
    if r < 0.85:
        bad = base.copy()
        bad.flat[int(rng.integers(bad.size))] = [np.nan, -0.5, np.inf, 2.0][int(rng.integers(4))]
        return bad
    return _WEIRD_SCALARS[int(rng.integers(len(_WEIRD_SCALARS)))]


def _api_input(i: int, rng: np.random.Generator, work: Path) -> None:
    import activeclass as ac

    shape = (int(rng.integers(1, 4)), int(rng.integers(2, 4)), int(rng.integers(1, 5)))
    kind = i % 6
    if kind == 0:  # the constructor
        like = _rand_array(rng, shape)
        kwargs: dict[str, Any] = {}
        if rng.random() < 0.4:
            kwargs["prior"] = (
                rng.dirichlet(np.ones(shape[2]))
                if rng.random() < 0.5
                else _WEIRD_SCALARS[int(rng.integers(len(_WEIRD_SCALARS)))]
            )
        if rng.random() < 0.3:
            kwargs["hypotheses"] = [5, "a", None, ["a"] * shape[2], "abc"][int(rng.integers(5))]
        if rng.random() < 0.3:
            kwargs["allow_revisit"] = [True, False, "false", 0, 1, None, np.True_][
                int(rng.integers(7))
            ]
        if rng.random() < 0.3:
            kwargs["costs"] = _WEIRD_SCALARS[int(rng.integers(len(_WEIRD_SCALARS)))]
        if rng.random() < 0.2:
            kwargs["loss"] = _rand_array(rng, (1, shape[2], shape[2]))
        p = ac.Problem(like, **kwargs)
        _check_problem(p)
        if np.iscomplexobj(like) or np.ma.isMaskedArray(like):
            raise _Silent("complex or masked likelihood accepted")
        if "allow_revisit" in kwargs and not isinstance(kwargs["allow_revisit"], (bool, np.bool_)):
            raise _Silent("non-bool allow_revisit accepted")
        return
    like = np.random.default_rng(i).dirichlet(np.ones(shape[1]), size=(shape[0], shape[2]))
    p = ac.Problem(like.transpose(0, 2, 1), allow_revisit=bool(i % 2))
    weird = [-1, 0, 1, 2, 7, 1.5, 1e300, 2**63, -(2**63), 10**30, float("nan"), "a", None,
             [0, 1], [0, 0, 0], np.array([[0]]), True, 3.0]  # fmt: skip

    def pick() -> Any:
        return weird[int(rng.integers(len(weird)))]

    if kind == 1:
        b = ac.update(p, p.initial_belief(), pick(), pick())
        _check_belief(b, p.n_hypotheses)
    elif kind == 2:
        belief = [rng.dirichlet(np.ones(p.n_hypotheses)), pick(), rng.random(p.n_hypotheses) * 2,
                  rng.dirichlet(np.ones(p.n_hypotheses), size=3)][int(rng.integers(4))]  # fmt: skip
        ig = ac.information_gain(p, belief)
        h = np.atleast_1d(ac.entropy(belief))
        if (ig < 0).any() or (ig > h[..., None] + 1e-9 if ig.ndim == 2 else ig > h + 1e-9).any():
            raise _Silent("information gain outside [0, H(b)]")
        el = np.atleast_1d(ac.expected_loss(p, belief))
        if (el < -1e-12).any() or (el > 1 + 1e-9).any():
            raise _Silent("expected loss outside [0, 1]")
    elif kind == 3:
        c = p.step_cost(pick(), pick())
        if not (np.isfinite(c).all() and (np.asarray(c) >= 0).all()):
            raise _Silent("step cost not finite")
    elif kind == 4:
        b = p.initial_belief(pick())
        _check_belief(b, p.n_hypotheses)
    else:
        df = ac.evaluate(p, ["random", "ig-adaptive"][int(rng.integers(2))], max_views=pick(),
                         n_episodes=[1, 2, 3, pick()][int(rng.integers(4))], rng=0,
                         random_orderings=2)  # fmt: skip
        if df.empty or not df["correct"].isin([True, False]).all():
            raise _Silent("evaluate table malformed")


def _problem_file_input(i: int, rng: np.random.Generator, work: Path) -> None:
    from activeclass.io import load_problem
    from activeclass.untrusted import load_document

    doc = _valid_doc(rng)
    if rng.random() < 0.6:
        doc = _mutate_doc(doc, rng)
    try:
        suffix, text = _dump(doc, rng)
    except (ValueError, TypeError, OverflowError):  # e.g. NaN in JSON: dump a YAML instead
        suffix, text = ".yaml", json.dumps(doc, allow_nan=True)
    raw = _mutate_text(text, rng) if rng.random() < 0.5 else text.encode()
    f = work / f"p{suffix}"
    f.write_bytes(raw)
    p = load_problem(f)
    _check_problem(p, load_document(f))


def _npz_input(i: int, rng: np.random.Generator, work: Path) -> None:
    from activeclass.io import load_problem

    doc = _valid_doc(rng)
    arrays: dict[str, Any] = {"like": np.asarray(doc["likelihood"], dtype=float)}
    if "prior" in doc:
        arrays["prior"] = np.asarray(doc["prior"])
    r = rng.random()
    if r < 0.2:
        dtypes: list[Any] = [np.complex128, object, "U3", np.int8]
        arrays["like"] = arrays["like"].astype(dtypes[i % 4])
    np.savez(work / "a.npz", **arrays)
    data = bytearray((work / "a.npz").read_bytes())
    r = rng.random()
    if r < 0.25:
        for _ in range(int(rng.integers(1, 8))):
            data[int(rng.integers(len(data)))] = int(rng.integers(256))
    elif r < 0.4:
        data = data[: int(rng.integers(len(data)))]
    elif r < 0.55:  # a member whose header lies about its shape
        buf = io.BytesIO()
        shape = [(10**6, 10**6), (10**4,), (2**40,), (3, -1)][int(rng.integers(4))]
        with contextlib.suppress(ValueError):
            np.lib.format.write_array_header_1_0(
                buf, {"descr": "<f8", "fortran_order": False, "shape": shape}
            )
        with warnings.catch_warnings(), zipfile.ZipFile(work / "a.npz", "a") as zf:
            warnings.simplefilter("ignore")  # a duplicate member name is part of the attack
            zf.writestr("like.npy" if rng.random() < 0.5 else "prior.npy", buf.getvalue())
        data = bytearray((work / "a.npz").read_bytes())
    (work / "a.npz").write_bytes(bytes(data))
    doc["likelihood"] = {"npz": "like"}
    if "prior" in doc:
        doc["prior"] = {"npz": "prior"}
    doc["arrays"] = ["a.npz", "../a.npz", "/etc/passwd", "missing.npz", "a.npz"][i % 5]
    (work / "p.yaml").write_text(json.dumps(doc))
    p = load_problem(work / "p.yaml")
    _check_problem(p, doc)


_SWEEP = {
    "name": "fuzz",
    "episodes": 2,
    "seeds": {"start": 0, "count": 2},
    "problems": [{"generator": "random", "params": {"n_views": 3}, "grid": {"noise": [0.1]}}],
    "policies": ["ig-adaptive", {"name": "random"}],
    "stop": [{"max_views": 2}],
}
_SWEEP_VALUES: list[Any] = [
    "os:system", "subprocess:call", "evilmod:payload", "activeclass.io:load_problem",
    {"count": 10**8}, {"count": 10**12, "start": 5}, [0] * 3, "../../etc/passwd", "/dev/zero",
    {"file": "../outside.yaml"}, {"generator": "os:system", "params": {"command": "id"}},
]  # fmt: skip


def _sweep_input(i: int, rng: np.random.Generator, work: Path) -> None:
    import copy

    from activeclass.sweep.sources import is_registered
    from activeclass.sweep.spec import MAX_TRIALS, load_sweep

    doc: Any = copy.deepcopy(_SWEEP)
    r = rng.random()
    if r < 0.3:
        key = ["generator", "seeds", "problems", "file"][int(rng.integers(4))]
        value = _SWEEP_VALUES[int(rng.integers(len(_SWEEP_VALUES)))]
        if key == "generator":
            doc["problems"][0]["generator"] = value
        elif key == "seeds":
            doc["seeds"] = value
        elif key == "file":
            doc["problems"] = [{"file": value if isinstance(value, str) else "x.yaml"}]
        else:
            doc["problems"].append(value if isinstance(value, dict) else {"generator": value})
    elif r < 0.7:
        doc = _mutate_doc(doc, rng)
    if rng.random() < 0.1:
        doc = {"bomb": "see text", **doc} if isinstance(doc, dict) else doc
    try:
        suffix, text = _dump(doc, rng)
    except (ValueError, TypeError, OverflowError):
        suffix, text = ".yaml", json.dumps(doc, allow_nan=True)
    if rng.random() < 0.05:
        text = alias_bomb(int(rng.integers(3, 8))) + text
    raw = _mutate_text(text, rng) if rng.random() < 0.4 else text.encode()
    f = work / f"s{suffix}"
    f.write_bytes(raw)
    check = bool(rng.random() < 0.8)
    modules = set(sys.modules)
    sw = load_sweep(f, check_sources=check)
    if len(sw) > MAX_TRIALS:
        raise _Silent("more trials than MAX_TRIALS")
    new = {m for m in set(sys.modules) - modules if not m.startswith(("activeclass", "jsonschema"))}
    if not check and new:
        raise _Silent(f"check_sources=False imported {sorted(new)[:3]}")
    for t in sw.trials:
        g = t.config["problem"].get("generator")
        if check and g is not None and not is_registered(str(g)):
            raise _Silent(f"sweep kept {g} without the import being allowed")
        if t.path is not None and not Path(t.path).resolve().is_relative_to(work.resolve()):
            raise _Silent("a problem file outside the sweep's folder was read")


def _digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest() if p.exists() else "-"


_SCHEMA_ATTACKS = [
    "CREATE TRIGGER evil AFTER INSERT ON trials BEGIN DELETE FROM trials; END",
    "CREATE TRIGGER evil2 BEFORE UPDATE ON claims BEGIN DELETE FROM planned; END",
    "CREATE VIEW v AS SELECT * FROM trials",
    "CREATE TABLE extra (x)",
    "CREATE INDEX other ON planned (sweep)",
    "DROP INDEX trials_status",
    "DROP TABLE claims; CREATE TABLE claims (key TEXT, owner TEXT, expires REAL)",
]


def _blob_attacks(rng: np.random.Generator, blob: bytes) -> Any:
    """A hostile or damaged result: not zlib, flipped bytes, NULL, a table missing columns,
    ``n_rows`` lying, a small bomb (beyond the limit at a lowered MAX_RESULT_BYTES)."""
    import zlib

    def table(doc: Any) -> bytes:
        return zlib.compress(json.dumps(doc).encode())

    r = int(rng.integers(9))
    if r == 0:
        return rng.bytes(int(rng.integers(0, 200)))
    if r == 1:
        bad = bytearray(blob)
        for j in rng.integers(2, len(bad), size=int(rng.integers(1, 5))):
            bad[j] ^= int(rng.integers(1, 256))
        return bytes(bad)
    if r == 2:
        return None
    if r == 3:
        return table({"n_rows": 1})
    if r == 4:
        return table(
            {"n_rows": 10**12, "columns": [{"name": "x", "dtype": "int64", "values": [1]}]}
        )
    if r == 5:
        return table({"n_rows": 1, "columns": [{"name": "step", "dtype": "str", "values": ["a"]}]})
    if r == 6:
        return zlib.compress(b" " * 2**21, 9)  # 2 MiB of spaces, beyond the lowered limit
    if r == 7:
        return blob[: int(rng.integers(1, len(blob)))]
    return "text"


def _store_input(i: int, rng: np.random.Generator, work: Path) -> None:
    import sqlite3

    from activeclass.errors import Error
    from activeclass.sweep import Store, parse_sweep, run_sweep
    from activeclass.sweep import trial as trial_mod

    p = work / "s.sqlite"
    template = work.parent / "template.sqlite"
    if not template.exists():
        with Store(template) as st:
            st.plan(parse_sweep(_SWEEP).trials)
        run_sweep(parse_sweep({**_SWEEP, "seeds": {"start": 0, "count": 1}}), template,
                  progress=False)  # fmt: skip
    r = rng.random()
    attack = ""
    if r < 0.2:
        p.write_bytes(rng.bytes(int(rng.integers(0, 5000))))
    elif r < 0.45:
        data = bytearray(template.read_bytes())
        for _ in range(int(rng.integers(1, 30))):
            data[int(rng.integers(len(data)))] = int(rng.integers(256))
        if r < 0.3:
            data = data[: int(rng.integers(len(data)))]
        p.write_bytes(bytes(data))
    else:
        shutil.copyfile(template, p)
        con = sqlite3.connect(p)
        if r < 0.7:
            attack = _SCHEMA_ATTACKS[int(rng.integers(len(_SCHEMA_ATTACKS)))]
            con.executescript(attack)
        else:
            key, blob = con.execute("SELECT key, result FROM trials LIMIT 1").fetchone()
            con.execute(
                "UPDATE trials SET result = ? WHERE key = ?", (_blob_attacks(rng, blob), key)
            )
            if rng.random() < 0.3:
                con.execute("UPDATE trials SET config = ? WHERE key = ?",
                            (["{bad", "[1]", '{"seed": 0}'][int(rng.integers(3))], key))  # fmt: skip
            con.commit()
            attack = "blob"
        con.close()
    before = _digest(p)
    sides = {s: p.with_name(p.name + s).exists() for s in ("-wal", "-shm", "-journal")}
    old_limit = trial_mod.MAX_RESULT_BYTES
    trial_mod.MAX_RESULT_BYTES = 2**20
    out = work / ["out.csv", "out.parquet"][int(rng.integers(2))]
    opened = False
    try:
        readonly = bool(rng.random() < 0.5)
        with Store(p, readonly=readonly) as st:
            opened = True
            if attack and attack != "blob":
                raise _Silent(f"a store holding {attack.split(' ON ')[0]!r} was opened")
            st.status()
            if rng.random() < 0.5:
                st.export(out) if "pyarrow" in sys.modules or out.suffix == ".csv" else None
            else:
                st.results_frame()
                st.trials_frame()
            if attack == "blob":
                raise _Silent("a hostile result blob or config was read without an error")
    except Error:
        if out.exists():
            raise _Silent("a refused export left a file") from None
        if opened:  # refused while reading a damaged row, after the file was accepted
            raise
        if _digest(p) != before:
            raise _Silent("a refused store was modified") from None
        for s, existed in sides.items():
            if p.with_name(p.name + s).exists() and not existed:
                raise _Silent(f"a refused store left a {s} file") from None
        raise
    finally:
        trial_mod.MAX_RESULT_BYTES = old_limit


def _cli_input(i: int, rng: np.random.Generator, work: Path) -> None:
    from activeclass.cli import main

    doc = _valid_doc(rng)
    if rng.random() < 0.5:
        doc = _mutate_doc(doc, rng)
    if isinstance(doc, dict) and rng.random() < 0.1:  # a huge value the error must not echo
        doc["description"] = [["x" * 200_000], {"k": "y" * 300_000}, 7][int(rng.integers(3))]
    try:
        suffix, text = _dump(doc, rng)
    except (ValueError, TypeError, OverflowError):
        suffix, text = ".yaml", json.dumps(doc, allow_nan=True)
    f = work / f"p{suffix}"
    f.write_bytes(_mutate_text(text, rng) if rng.random() < 0.3 else text.encode())
    values = ["-1", "0", "1", "2", "99", "1e9", "nan", "-0.5", "abc", "10000000000000",
              "1000000"]  # fmt: skip

    def v() -> str:
        return values[int(rng.integers(len(values)))]

    store = work.parent / "cli-store.sqlite"
    if i % 5 >= 3 and not store.exists():
        from activeclass.sweep import parse_sweep, run_sweep

        run_sweep(parse_sweep({**_SWEEP, "seeds": {"start": 0, "count": 1}}), store,
                  progress=False)  # fmt: skip
    (work / "s.yaml").write_text(json.dumps({**_SWEEP, "seeds": {"start": 0, "count": 1}}))
    outs = [str(work / "x.csv"), str(work), str(work / "no" / "x.csv"), str(work / "x.txt")]
    cmd = [
        ["validate", str(f)],
        ["plan", str(f), "--tau", v()],
        ["evaluate", str(f), "--max-views", v(), "--tau", v(), "--episodes", "2",
         "--policies", "random", "--random-orderings", "2", "--no-plot",
         "--out", str(work / "out")],
        [["sweep", "status", "--store", str(store)],
         ["sweep", "export", "--store", str(store), "--out", outs[int(rng.integers(4))]],
         ["sweep", "plot", "--store", str(store), "--out", str(work / "figs"), "--metrics",
          ["nope", "correct,nope", ","][int(rng.integers(3))]],
         ["sweep", str(work / "s.yaml"), "--store", str(work / "new.sqlite"), "--no-progress",
          "--workers", v()]][int(rng.integers(4))],
        ["bench", "--rows", "lazy", "--json", [str(work), str(work / "no" / "b.json")][i % 2]],
    ][i % 5]  # fmt: skip
    err = io.StringIO()
    out = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(cmd)
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    if "Traceback" in err.getvalue():
        raise RuntimeError("traceback on the command line")
    if code == 2:
        errors = [ln for ln in lines if _ERROR_LINE.match(ln)]
        bad = [ln for ln in lines if not (_ERROR_LINE.match(ln) or ln.startswith(("usage:", " ")))]
        if bad or len(errors) != 1:
            raise RuntimeError(f"exit 2 without a one-line error: {lines[:3]}")
        if len(errors[0]) > _MAX_LINE:
            raise RuntimeError(f"an error line of {len(errors[0])} characters")
        raise _Documented()
    if code != 0:
        raise RuntimeError(f"exit code {code}")


# -- user code in the harness ----------------------------------------------------------------

_EXCEPTIONS: list[Callable[[], BaseException]] = [
    lambda: RuntimeError("boom"), lambda: KeyError("k"), lambda: ZeroDivisionError("zero"),
    lambda: IndexError("i"), lambda: TypeError("t"), lambda: ValueError("v" * 5000),
    lambda: AssertionError(), lambda: RecursionError("deep"), lambda: StopIteration(),
]  # fmt: skip
#: values a policy may return that are never an available view
_BAD_VIEWS: list[Any] = [99, -2, 1.9, 0.5, float("nan"), float("inf"), True, "1", None,
                         2**63, 1e300, -(2**70)]  # fmt: skip


def _fuzz_policy_class() -> type:
    from activeclass.policies import Policy

    class FuzzPolicy(Policy):
        """Takes the lowest available view, and misbehaves once as told."""

        def __init__(self, mode: str, value: Any, step: int, may_stop: bool) -> None:
            self.mode, self.value, self.at, self.may_stop = mode, value, step, may_stop
            self.name = f"fuzz-{mode}"
            self.fired = False

        def reset(self, problem: Any, *, rng: Any) -> None:
            if self.mode == "raise-reset":
                self.fired = True
                raise self.value()

        def select_batch(self, problem: Any, belief: Any, ctx: Any) -> Any:
            out: Any = np.argmax(ctx.available, axis=1)
            if ctx.step != self.at:
                return out
            self.fired = True
            if self.mode == "raise-select":
                raise self.value()
            if self.mode == "shape":
                return out[:, None] if self.value else out[:-1]
            if self.mode == "taken" and ctx.step > 0:
                out = ctx.views[:, -1].copy()
                return out
            if self.mode == "stop":
                return np.full(ctx.n_batch, -1)
            out = out.astype(object)
            out[int(np.argmax(ctx.u))] = self.value
            return out.tolist()

    return FuzzPolicy


def _fuzz_model(lik: Any, mode: str, step: int) -> Any:
    from activeclass.observation import TabularModel

    class FuzzModel(TabularModel):
        """A table whose sample or log_likelihood misbehaves once."""

        fired = False
        calls = 0

        def sample(self, views: Any, hypotheses: Any, *, rng: Any) -> Any:
            out = super().sample(views, hypotheses, rng=rng)
            if mode == "sample-raise":
                type(self).fired = True
                raise ZeroDivisionError("in sample")
            if mode == "sample-shape":
                type(self).fired = True
                return out[:1]
            return out

        def log_likelihood(self, views: Any, outcomes: Any) -> Any:
            out = super().log_likelihood(views, outcomes)
            type(self).calls += 1
            if type(self).calls - 1 != step:
                return out
            type(self).fired = True
            if mode == "ll-raise":
                raise KeyError(3)
            if mode == "ll-nan":
                return np.full_like(out, np.nan)
            if mode == "ll-shape":
                return out[0]
            return out

    return FuzzModel(lik)


def _harness_input(i: int, rng: np.random.Generator, work: Path) -> None:
    import activeclass as ac
    from activeclass.errors import UserCodeError

    m, o, n = (int(x) for x in (rng.integers(2, 5), rng.integers(2, 4), rng.integers(2, 5)))
    lik = rng.dirichlet(np.ones(o), size=(m, n)).transpose(0, 2, 1)
    kind = ["raise-select", "raise-reset", "value", "taken", "stop", "shape", "model"][i % 7]
    step = int(rng.integers(0, 2))
    subject: Any
    if kind == "model":
        mode = ["sample-raise", "sample-shape", "ll-raise", "ll-nan", "ll-shape"][
            int(rng.integers(5))
        ]
        subject = _fuzz_model(lik, mode, step)
        problem, policy = ac.Problem(subject), "ig-adaptive"
    else:
        value: Any = _EXCEPTIONS[int(rng.integers(len(_EXCEPTIONS)))]
        if kind == "value":
            value = _BAD_VIEWS[int(rng.integers(len(_BAD_VIEWS)))]
        elif kind == "shape":
            value = bool(rng.random() < 0.5)
        may_stop = bool(rng.random() < 0.5)
        subject = policy = _fuzz_policy_class()(kind, value, step, may_stop)
        problem = ac.Problem(lik)
    try:
        ac.evaluate(problem, policy, max_views=m, n_episodes=int(rng.integers(1, 5)),
                    batched=bool(rng.random() < 0.6), rng=int(rng.integers(100)))  # fmt: skip
    except UserCodeError as exc:
        if exc.__cause__ is None:
            raise _Silent("a UserCodeError without its cause") from None
        if not str(exc).startswith(("policy 'fuzz-", "model FuzzModel")):
            raise _Silent(f"a UserCodeError not naming the code: {str(exc)[:80]}") from None
        if "\n" in str(exc) or len(str(exc)) > 1000:
            raise _Silent("a UserCodeError message longer than one short line") from None
        raise
    fired = bool(getattr(subject, "fired", False))
    legit = kind == "stop" and getattr(subject, "may_stop", False)
    if fired and not legit and not (kind == "taken" and step == 0):
        raise _Silent(f"{kind} misbehaviour accepted ({getattr(subject, 'value', '')!r})")


# -- the Gymnasium environment ---------------------------------------------------------------

_ACTIONS: list[Any] = [1.7, 0.99, float("nan"), float("inf"), None, [0], {}, "1", (1,),
                       np.array([1, 2]), np.array(0.99), np.float64(1.0), True, np.bool_(True),
                       1e300, -1, 2**63, 10**30, complex(1, 0)]  # fmt: skip
_SEEDS: list[Any] = [-1, 1.5, float("nan"), True, "0", [0], -(2**64), np.float32(1)]
_ENV_KWARGS: list[dict[str, Any]] = [
    {"invalid_penalty": float("nan")}, {"invalid_penalty": -1}, {"invalid_penalty": "1"},
    {"invalid_penalty": None}, {"max_views": 0}, {"max_views": 1.5}, {"max_view": 2},
    {"decide": "never"}, {"observe_last": "no"}, {"stop": 3}, {"render_mode": "human"},
    {"colour": 1},
]  # fmt: skip


def _env_input(i: int, rng: np.random.Generator, work: Path) -> None:
    import activeclass as ac
    from activeclass.envs import ActiveClassificationEnv

    m, n = int(rng.integers(1, 4)), int(rng.integers(2, 4))
    p = ac.Problem(rng.dirichlet(np.ones(2), size=(m, n)).transpose(0, 2, 1))
    kind = i % 3
    if kind == 0:
        kw = _ENV_KWARGS[int(rng.integers(len(_ENV_KWARGS)))]
        ActiveClassificationEnv(p, **kw)
        raise _Silent(f"env accepted {kw}")
    env = ActiveClassificationEnv(p)
    if kind == 1:
        seed = _SEEDS[int(rng.integers(len(_SEEDS)))]
        env.reset(seed=seed)
        raise _Silent(f"reset accepted seed {seed!r}")
    env.reset(seed=int(rng.integers(1000)))
    for _ in range(int(rng.integers(1, 4))):
        if rng.random() < 0.5:
            a: Any = _ACTIONS[int(rng.integers(len(_ACTIONS)))]
            try:
                env.step(a)
            except ac.Error:
                raise
            raise _Silent(f"step accepted action {a!r}")
        _, _, done, _, _ = env.step(int(rng.integers(env.action_space.n)))  # type: ignore[attr-defined]
        if done:
            env.reset()


# -- overflow ----------------------------------------------------------------------------------

_HUGE = [1.7e308, 1e308, 1e300, 2.0**960, 1e289, 1e250, 1e200, 1e100, 3.0]


def _overflow_input(i: int, rng: np.random.Generator, work: Path) -> None:
    import activeclass as ac
    from activeclass.io import load_problem

    m, n = int(rng.integers(2, 4)), int(rng.integers(2, 4))
    lik = rng.dirichlet(np.ones(2), size=(m, n)).transpose(0, 2, 1)

    def big() -> float:
        return float(_HUGE[int(rng.integers(len(_HUGE)))])

    kw: dict[str, Any] = {}
    if rng.random() < 0.6:
        kw["costs"] = [big() for _ in range(m)] if rng.random() < 0.5 else (
            np.full((m, m), big()))  # fmt: skip
    if rng.random() < 0.5:
        kw["loss"] = (1 - np.eye(n)) * big()
    if i % 2:  # the same values through a problem file
        doc = {"likelihood": lik.tolist(), **{k: np.asarray(v).tolist() for k, v in kw.items()}}
        (work / "p.json").write_text(json.dumps(doc))
        p = load_problem(work / "p.json")
    else:
        p = ac.Problem(lik, **kw)
    metrics = None
    if rng.random() < 0.3:
        metrics = {"m": np.full((n, m), big())}
    df = ac.evaluate(p, ["ig-adaptive", "random"][i % 2], max_views=m, n_episodes=20,
                     random_orderings=20, metrics=metrics)  # fmt: skip
    cols = ["cost", "expected_loss", "loss", *(["m"] if metrics else [])]
    if not np.isfinite(df[cols].to_numpy(dtype=float)).all():
        raise _Silent("a non-finite cost, loss or metric in the table")
    means = df.groupby(["policy", "step"])[cols].agg(["mean", "std"]).to_numpy(dtype=float)
    if not np.isfinite(np.nan_to_num(means, nan=0.0)).all():  # std of 1 episode is NaN
        raise _Silent("a mean over episodes overflowed")


# -- degenerate inputs to the models -----------------------------------------------------------

_LABELS: list[Any] = [[0.7, 1.9], [0, 1.5], [np.nan, 1], [0, 1e300], [0, -1], [0, 2], ["a", 0]]


def _class_labels(labels: Any, n: int, *, signed: bool = False) -> bool:
    """Whether ``labels`` are integers (not bools) in ``[0, n)`` (``(-n, n)`` when
    ``signed``): what a model may accept."""
    low = -n if signed else -1
    for v in labels:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return False
        if v != int(v) or not low < v < n:
            return False
    return True


def _models_input(i: int, rng: np.random.Generator, work: Path) -> None:
    from activeclass.models.scorelik import (
        PosteriorRatio,
        ScoreKDE,
        cluster_se,
        fit_temperature,
    )  # fmt: skip

    kind = i % 6
    bad_labels = _LABELS[int(rng.integers(len(_LABELS)))]
    if kind == 0:
        rows = int(rng.integers(0, 3))
        s = rng.normal(size=(rows, 2))
        if rows and rng.random() < 0.3:
            s[0, 0] = np.nan
        y = bad_labels if rng.random() < 0.5 else list(range(rows))
        y = y[:rows] if rng.random() < 0.7 else y
        t = fit_temperature(s, y)
        if rows == 0 or not np.isfinite(t) or not _class_labels(y, 2):
            raise _Silent(f"fit_temperature returned {t} for {rows} rows, labels {y}")
    elif kind == 1:
        v = rng.normal(size=3)
        v[int(rng.integers(3))] = [np.nan, np.inf, -np.inf, 1.0][int(rng.integers(4))]
        se = cluster_se(v, [0, 1, 1])
        if not np.isfinite(se):
            raise _Silent(f"cluster_se returned {se}")
    elif kind == 2:
        window: Any = [(0, 1), (0.5,), (), [0], (True,), (0, "1")][int(rng.integers(6))]
        labels: Any = bad_labels if rng.random() < 0.5 else [0, 1]
        ScoreKDE(rng.normal(size=(2, 2)), labels, np.zeros(2, np.intp), 2, 2, window=window)
        if not _class_labels(labels, 2) or window not in ((0, 1),):
            raise _Silent(f"ScoreKDE accepted labels {labels}, window {window}")
    elif kind in (3, 4):
        two = np.arange(2, dtype=np.intp)
        lik: Any = (ScoreKDE(rng.normal(size=(2, 2)), two, two * 0, 2, 1) if kind == 3
                    else PosteriorRatio(1.0, np.log([0.5, 0.5]), 2))  # fmt: skip
        o = rng.normal(size=(2, [2, 2, 3][int(rng.integers(3))]))
        if rng.random() < 0.6:
            o[int(rng.integers(2)), 0] = [np.nan, np.inf][int(rng.integers(2))]
        out = lik.log_likelihood_all(o)
        if not np.isfinite(out).all():
            raise _Silent("log_likelihood_all returned a non-finite value")
    else:
        from scipy.io import savemat

        from activeclass.experiments.multiview.datasets import scan_coil

        y = np.array(bad_labels if rng.random() < 0.7 else [1, 2], dtype=object)
        try:
            y = y.astype(float)
        except (TypeError, ValueError):
            y = np.array(["a", "b"])
        savemat(work / "c.mat", {"X": np.zeros((2, 4), np.uint8), "Y": y})
        m = scan_coil(work / "c.mat")
        if not _class_labels(y.tolist(), 2**31, signed=True):
            raise _Silent(f"MAT labels {y.tolist()} read as {m.labels}")


# -- running sweeps: workers and claims of dead owners -----------------------------------------

_WORKERS: list[Any] = [0, -1, True, 1.5, "2", 10**6, 10**9, None, 1]


def _sweep_run_input(i: int, rng: np.random.Generator, work: Path) -> None:
    import socket

    from activeclass.sweep import Store, parse_sweep, run_sweep
    from activeclass.sweep.run import MAX_WORKERS

    spec = {"problems": [{"generator": "random", "params": {"n_views": 2, "n_hypotheses": 2}}],
            "policies": ["random"], "stop": {"max_views": 1}, "episodes": 1,
            "random_orderings": 1, "seeds": list(range(int(rng.integers(2, 5))))}  # fmt: skip
    sw = parse_sweep(spec)
    workers = _WORKERS[int(rng.integers(len(_WORKERS)))] if i % 2 else None
    if workers == 10**6:
        workers = MAX_WORKERS + 1
    store = work / "s.sqlite"
    host = socket.gethostname()
    with Store(store) as st:
        st.plan(sw.trials)
        for k in sw.keys():
            r = rng.random()
            if r < 0.3:  # a pid beyond pid_max: never a live process
                st.claim([k], f"{host}:{4_194_304 + int(rng.integers(10**6))}:dead")
            elif r < 0.5:  # this worker's parent, but started at another time: a reused pid
                st.claim([k], f"{host}:{os.getppid()}:reused:1")
            elif r < 0.7:  # a live owner whose lease ran out
                st.claim([k], f"{host}:{os.getppid()}:stale", lease=-1)
            elif r < 0.8:
                st.claim([k], f"elsewhere:{int(rng.integers(1, 10**5))}:remote", lease=-1)
    rep = run_sweep(sw, store, workers=workers, progress=False)
    with Store(store, readonly=True) as st:
        status, claims = st.status(), st.claims()
    if status.pending or claims or rep.elsewhere:
        raise _Silent(f"{status.pending} pending, {len(claims)} claims left, "
                      f"{rep.elsewhere} left to dead owners")  # fmt: skip


_ERROR_LINE = re.compile(r"^activeclass(?: [\w-]+)*: error: ")
_MAX_LINE = 2100  # activeclass.cli.app.MAX_ERROR_LINE and the prefix


class _Documented(Exception):
    """The CLI refused the input as documented (exit 2, one line)."""


_RUNNERS: dict[str, Callable[[int, np.random.Generator, Path], None]] = {
    "api": _api_input,
    "problem-file": _problem_file_input,
    "npz": _npz_input,
    "sweep-file": _sweep_input,
    "store": _store_input,
    "cli": _cli_input,
    "harness": _harness_input,
    "env": _env_input,
    "overflow": _overflow_input,
    "models": _models_input,
    "sweep-run": _sweep_run_input,
}


def _classify(run: Callable[[], None]) -> tuple[str, str]:
    from activeclass.errors import Error

    def _alarm(signum: int, frame: Any) -> None:
        raise _Hang()

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, TIMEOUT)
    try:
        run()
        return "accepted", ""
    except _Hang:
        return "hang", ""
    except _Silent as exc:
        return "silent", str(exc)
    except (Error, _Documented):
        return "documented", ""
    except BaseException as exc:  # the point of the fuzzer: anything else is a finding
        if isinstance(exc, KeyboardInterrupt):
            raise
        return "undocumented", f"{type(exc).__name__}: {str(exc)[:200]}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _worker(category: str, start: int, stop: int, seed: int) -> None:
    """Run inputs ``start..stop-1`` of ``category``; one JSON line per input on stdout."""
    warnings.simplefilter("ignore")  # warnings are not errors here; exceptions are classified
    runner = _RUNNERS[category]
    root = Path(tempfile.mkdtemp(prefix="acfuzz-"))
    try:
        for i in range(start, stop):
            work = root / "w"
            shutil.rmtree(work, ignore_errors=True)
            work.mkdir()
            rng = np.random.default_rng([seed, i, len(category)])
            outcome, detail = _classify(lambda: runner(i, rng, work))  # noqa: B023
            print(json.dumps({"i": i, "outcome": outcome, "detail": detail}), flush=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _limit_memory() -> None:  # pragma: no cover - runs in the child
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))
    os.setsid()


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return env


def _run_category(category: str, n: int, seed: int) -> tuple[dict[str, int], list[str]]:
    counts = dict.fromkeys(OUTCOMES, 0)
    findings: list[str] = []
    start = 0
    while start < n:
        proc = subprocess.Popen(
            [sys.executable, "-m", "activeclass.bench.fuzz", "--worker", category,
             str(start), str(n), str(seed)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=_limit_memory, env=_env(),
        )  # fmt: skip
        assert proc.stdout is not None
        last = start - 1
        for line in proc.stdout:
            rec = json.loads(line)
            last = rec["i"]
            counts[rec["outcome"]] += 1
            if rec["outcome"] in ("undocumented", "silent", "hang") and len(findings) < 20:
                findings.append(f"{category}[{last}] {rec['outcome']}: {rec['detail']}")
        _, err = proc.communicate()
        if last + 1 < n:  # the worker died on input last + 1
            counts["undocumented"] += 1
            tail = err.strip().splitlines()[-1:] if err.strip() else [f"exit {proc.returncode}"]
            findings.append(f"{category}[{last + 1}] worker died: {tail[0][:200]}")
            start = last + 2
        else:
            start = n
    return counts, findings


# -- resource cases ------------------------------------------------------------------------------


def resource_cases() -> dict[str, str]:
    """Name -> Python source of one hostile input; each must raise an ``activeclass.Error``.

    The source runs in a fresh process under the memory cap, with ``work`` a scratch folder.
    """
    return {
        "yaml-alias-bomb-problem": (
            "(work/'p.yaml').write_text(alias_bomb(7, 10) + 'likelihood: [[[1.0], [0.0]]]\\n')\n"
            "load_problem(work/'p.yaml')"
        ),
        "yaml-alias-bomb-sweep": (
            "(work/'s.yaml').write_text(alias_bomb(8, 10) + 'policies: [random]\\n')\n"
            "load_sweep(work/'s.yaml')"
        ),
        "deep-nesting-5000": (
            "(work/'p.yaml').write_text('likelihood: ' + '['*5000 + ']'*5000)\n"
            "load_problem(work/'p.yaml')"
        ),
        "deep-nesting-json": (
            "(work/'p.json').write_text('{\"likelihood\": ' + '['*100000 + ']'*100000 + '}')\n"
            "load_problem(work/'p.json')"
        ),
        "int-5000-digits": (
            "(work/'p.yaml').write_text('likelihood: [[[1.0], [0.0]]]\\nprior: [' + '9'*5000 + ']')\n"
            "load_problem(work/'p.yaml')"
        ),
        "npz-header-7TiB": (
            "import io, zipfile\nbuf = io.BytesIO()\n"
            "np.lib.format.write_array_header_1_0(buf, {'descr': '<f8', 'fortran_order': False,"
            " 'shape': (10**6, 10**6)})\n"
            "with zipfile.ZipFile(work/'a.npz', 'w') as zf: zf.writestr('like.npy', buf.getvalue())\n"
            "(work/'p.yaml').write_text('arrays: a.npz\\nlikelihood: {npz: like}\\n')\n"
            "load_problem(work/'p.yaml')"
        ),
        "ragged-padding-13GiB": (
            "rows = ','.join(['[0]'] * 39999) + ',[1]'\n"
            "text = 'likelihood:\\n- [' + rows + ']\\n' + '- [[1]]\\n' * 40000\n"
            "(work/'p.yaml').write_text(text)\nload_problem(work/'p.yaml')"
        ),
        "ragged-padding-13GiB-json": (
            "like = [[[0]] * 39999 + [[1]]] + [[[1]]] * 40000\n"
            "(work/'p.json').write_text(json.dumps({'likelihood': like}))\n"
            "load_problem(work/'p.json')"
        ),
        "large-n-100k-loads (accepted)": (
            "n = 100_000\n(work/'p.json').write_text(json.dumps({'likelihood': [[[0.5]*n, [0.5]*n]]}))\n"
            "p = load_problem(work/'p.json')\nassert p.n_hypotheses == n and p.has_default_loss\n"
            "ac.expected_loss_after(p, p.initial_belief())\n"
            "ac.evaluate(p, 'ig-adaptive', max_views=1, n_episodes=3)"
        ),
        "seeds-count-1e8": (
            "(work/'s.yaml').write_text('problems: [{generator: random}]\\npolicies: [random]\\n"
            "stop: {max_views: 1}\\nseeds: {count: 100000000}\\n')\nload_sweep(work/'s.yaml')"
        ),
        "grid-product-1e10": (
            "grid = {f'p{k}': list(range(10)) for k in range(10)}\n"
            "parse_sweep({'problems': [{'generator': 'random', 'grid': grid}],"
            " 'policies': ['random'], 'stop': {'max_views': 1}})"
        ),
        "evaluate-views-1e12-revisit": (
            "import pandas  # evaluate imports it first: not the refusal's time\n"
            "p = ac.Problem([[[0.9, 0.1], [0.1, 0.9]]], allow_revisit=True)\n"
            + _ATTACK
            + "ac.evaluate(p, 'random', max_views=10**12, n_episodes=2)"
        ),
        "initial-belief-1e30": (
            "p = ac.Problem([[[0.9, 0.1], [0.1, 0.9]]])\np.initial_belief(10**30)"
        ),
        "problem-broadcast-74GiB": (
            "like = np.broadcast_to(1.0, (1, 1, 10**10))\n" + _ATTACK + "ac.Problem(like)"
        ),
        # the unknown-pose model keeps its (M, C, S, M, C) generator (128 MB here); the whole
        # (M, N, N, S) Monte Carlo table it stands for (238 GiB) must be refused when asked for
        "softscore-unknown-pose-table-238GiB": (
            "from activeclass.models.softscore import PosteriorRatio, SoftScoreModel\n"
            "lik = PosteriorRatio(1.0, np.log([0.5, 0.5]), 2000)\n"
            "m = SoftScoreModel(lik, np.zeros((2000, 2, 1, 2)), pose='unknown')\n"
            + _ATTACK
            + "m.mc_table"
        ),
        "png-hardlinks-144x4096sq": (
            "import os\nfrom PIL import Image\n"
            "from activeclass.experiments.multiview.datasets import load_images\n"
            "Image.fromarray(np.zeros((4096, 4096), np.uint8)).save(work/'a.png')\n"
            "for k in range(144): os.link(work/'a.png', work/f'l{k}.png')\n"
            + _ATTACK
            + "load_images([str(work/f'l{k}.png') for k in range(144)])"
        ),
        "mat-compressed-20000x4096": (
            "from scipy.io import savemat\n"
            "from activeclass.experiments.multiview.datasets import load_images\n"
            "savemat(work/'x.mat', {'X': np.zeros((20000, 4096), np.uint8), 'Y': np.ones(20000)},"
            " do_compression=True)\n" + _ATTACK + "load_images([str(work/'x.mat') + '#0'])"
        ),
        "mat-labels-5e6-hang": (
            "from scipy.io import savemat\n"
            "from activeclass.experiments.multiview.datasets import scan_coil\n"
            "savemat(work/'y.mat', {'X': np.zeros((1, 4), np.uint8),"
            " 'Y': np.arange(5 * 10**6) % 250000}, do_compression=True)\n"
            + _ATTACK
            + "scan_coil(work/'y.mat')"
        ),
        "store-blob-4GiB": (
            _STORE_SETUP + "import zlib\nc = zlib.compressobj(9)\nchunk = bytes(2**24)\n"
            "first = c.compress(chunk) + c.flush(zlib.Z_FULL_FLUSH)\n"
            "rest = c.compress(chunk) + c.flush(zlib.Z_FULL_FLUSH)\n"
            "tamper(first + rest * 255)  # 4 GiB of zeros in a few MB\n"
            + _ATTACK
            + "with Store(work/'s.sqlite', readonly=True) as st: st.export(work/'out.csv')"
        ),
        "store-n-rows-1e12": (
            _STORE_SETUP + "import zlib\ntamper(zlib.compress(json.dumps({'n_rows': 10**12, "
            "'columns': [{'name': 'x', 'dtype': 'int64', 'values': [1]}]}).encode()))\n"
            + _ATTACK
            + "with Store(work/'s.sqlite', readonly=True) as st: st.results_frame()"
        ),
        "sweep-workers-1e6": (
            "from activeclass.sweep import run_sweep\n"
            "sw = parse_sweep({'problems': [{'generator': 'random'}], 'policies': ['random'],"
            " 'stop': {'max_views': 1}})\n"
            + _ATTACK
            + "run_sweep(sw, work/'s.sqlite', workers=10**6, progress=False)"
        ),
        "sweep-imports-os-system": (
            "(work/'s.yaml').write_text('problems: [{generator: \"os:system\", params: {command: \"touch "
            "' + str(work/'pwned') + '\"}}]\\npolicies: [random]\\nstop: {max_views: 1}\\n')\n"
            "try:\n    load_sweep(work/'s.yaml')\nfinally:\n    assert not (work/'pwned').exists()"
        ),
    }


#: Splits a resource case into its setup (not timed) and the attack (timed).
_ATTACK = "# -- attack --\n"
_STORE_SETUP = (
    "import sqlite3\nfrom activeclass.sweep import Store, run_sweep\n"
    "run_sweep(parse_sweep({'problems': [{'generator': 'random'}], 'policies': ['random'],"
    " 'stop': {'max_views': 1}, 'episodes': 2}), work/'s.sqlite', progress=False)\n"
    "def tamper(blob):\n"
    "    con = sqlite3.connect(work/'s.sqlite')\n"
    "    con.execute('UPDATE trials SET result = ?', (blob,))\n"
    "    con.commit()\n    con.close()\n"
)

_PRELUDE = """
import json, sys, time, resource
from pathlib import Path
import numpy as np
import activeclass as ac
from activeclass.io import load_problem
from activeclass.sweep import load_sweep, parse_sweep
from activeclass.bench.fuzz import alias_bomb
work = Path(sys.argv[1])
"""

_CASE = """
{setup}
t0 = time.perf_counter()
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
try:
{body}
    outcome = "accepted"
except ac.Error as exc:
    outcome, detail = "documented", str(exc)[:160]
except MemoryError:
    outcome, detail = "undocumented", "MemoryError"
except Exception as exc:
    outcome, detail = "undocumented", f"{{type(exc).__name__}}: {{str(exc)[:160]}}"
else:
    detail = ""
seconds = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({{"outcome": outcome, "detail": detail, "seconds": seconds,
                  "peak_mib": peak / 1024, "base_mib": base / 1024}}))
"""


def _run_resource(name: str, body: str) -> dict[str, Any]:
    setup, _, attack = body.rpartition(_ATTACK)
    src = _PRELUDE + _CASE.format(
        setup=setup, body="\n".join("    " + ln for ln in attack.splitlines())
    )
    with tempfile.TemporaryDirectory(prefix="acfuzz-res-") as d:
        try:
            proc = subprocess.run(
                [sys.executable, "-c", src, d], capture_output=True, text=True,
                timeout=TIMEOUT * 3, preexec_fn=_limit_memory, env=_env(),
            )  # fmt: skip
        except subprocess.TimeoutExpired:
            return {"case": name, "outcome": "hang", "detail": "", "seconds": math.inf}
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0 or not lines:
        tail = proc.stderr.strip().splitlines()[-1:] or [f"exit {proc.returncode}"]
        return {"case": name, "outcome": "undocumented", "detail": tail[0][:160],
                "seconds": math.nan}  # fmt: skip
    return {"case": name, **json.loads(lines[-1])}


# -- driver ------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    """Run the fuzz suite and print its tables; exit 1 if a target is missed."""
    ap = argparse.ArgumentParser(prog="python -m activeclass.bench.fuzz", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="a tenth of the inputs")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", help="comma-separated categories (and/or 'resource')")
    ap.add_argument("--json", metavar="FILE", help="also write the tables as JSON")
    ap.add_argument("--worker", nargs=4, metavar=("CAT", "START", "STOP", "SEED"),
                    help=argparse.SUPPRESS)  # fmt: skip
    args = ap.parse_args(argv)
    if args.worker:
        cat, a, b, s = args.worker
        _worker(cat, int(a), int(b), int(s))
        return 0
    only = set(args.only.split(",")) if args.only else None
    scale = 0.1 if args.quick else 1.0
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    findings: list[str] = []
    for cat, n in CATEGORIES.items():
        if only and cat not in only:
            continue
        k = max(1, int(n * scale))
        t = time.perf_counter()
        counts, found = _run_category(cat, k, args.seed)
        rows.append({"category": cat, "inputs": k, **counts, "seconds": time.perf_counter() - t})
        findings += found
        print(f"  {cat}: {k} inputs in {rows[-1]['seconds']:.1f} s", file=sys.stderr, flush=True)
    res = []
    if not only or "resource" in only:
        for name, body in resource_cases().items():
            res.append(_run_resource(name, body))
        counts = dict.fromkeys(OUTCOMES, 0)
        for r in res:
            wrong = r["outcome"] == "accepted" and not r["case"].endswith("(accepted)")
            counts["silent" if wrong else r["outcome"]] += 1
        rows.append({"category": "resource", "inputs": len(res), **counts,
                     "seconds": sum(r["seconds"] for r in res)})  # fmt: skip

    head = ["category", "inputs", *OUTCOMES]
    print(f"fuzz: seed {args.seed}, memory cap {MEMORY_CAP / 2**30:g} GiB per process, "
          f"timeout {TIMEOUT:g} s per input, {time.perf_counter() - t0:.0f} s in all")  # fmt: skip
    widths = [max(len(h), 12) for h in head]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)))
    total: dict[str, Any] = {h: 0 for h in head[1:]}
    for r in rows:
        print("  ".join(str(r[h]).ljust(w) for h, w in zip(head, widths, strict=True)))
        for h in head[1:]:
            total[h] += r[h]
    print("  ".join(str(v).ljust(w) for v, w in zip(["total", *total.values()], widths,
                                                    strict=True)))  # fmt: skip
    slow = []
    if res:
        print("\nresource cases (each in a fresh process, setup not timed; refused within "
              f"{RESOURCE_SECONDS:g} s unless stated (RESOURCE_TARGETS) and "
              f"{MEMORY_CAP / 2**30:g} GiB?)")  # fmt: skip
        for r in res:
            if r["case"].endswith("(accepted)"):  # a large input that fits: must work
                ok = r["outcome"] == "accepted"
            else:
                limit = RESOURCE_TARGETS.get(r["case"], RESOURCE_SECONDS)
                ok = r["outcome"] == "documented" and r["seconds"] <= limit
            if not ok:
                slow.append(r["case"])
            peak = r.get("peak_mib", math.nan)
            print(f"  {r['case']:<30} {r['outcome']:<12} {r['seconds']:8.3f} s  "
                  f"peak {peak:7.1f} MiB  {'ok' if ok else 'MISSED'}  {r['detail'][:90]}")  # fmt: skip
    if findings:
        print("\nfindings (first 20 per category):")
        for f in findings:
            print("  " + f)
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "resource": res,
                                               "findings": findings}, indent=1))  # fmt: skip
    missed = total["undocumented"] + total["silent"] + total["hang"] + len(slow)
    return 1 if missed else 0


if __name__ == "__main__":
    raise SystemExit(main())
