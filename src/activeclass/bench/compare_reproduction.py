"""Compare two ``activeclass reproduce all`` output folders, number by number.

    python -m activeclass.bench.compare_reproduction BASE AFTER [--rename turntable=multiview]

Every ``summary.json`` below ``BASE`` is paired with the same relative path below ``AFTER``
(after the folder renames given with ``--rename``); every numeric leaf (and every bool and
string leaf) of the pair is compared. Leaves that are expected to change from run to run are
ignored: versions, timestamps, the command line, wall times and timings (``VOLATILE``);
paths below either folder are compared relative to it. Prints one line per difference and a
total; exits 1 when anything differs.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

#: Key paths (regular expressions on the dotted path) that may differ between runs.
VOLATILE = (
    r"(^|\.)versions(\.|$)",
    r"(^|\.)created_utc$",
    r"(^|\.)command$",
    r"(^|\.)wall_time_s(\.|$)",
    r"(^|\.)timings(_s)?(\.|$)",
    r"(^|\.)wall_s$",
    r"(^|\.)elapsed_s$",
    r"(^|\.)seconds(\.|$)",
    r"(^|\.)time_s$",
    r"(^|\.)cached_stages(\[|\.|$)",
)


def leaves(obj: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """``(dotted path, leaf)`` of a JSON document."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from leaves(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from leaves(v, f"{prefix}[{i}]")
    else:
        yield prefix, obj


def _relative(value: Any, roots: list[tuple[str, str]], renames: dict[str, str]) -> Any:
    if not isinstance(value, str):
        return value
    for root, name in roots:
        if value.startswith(root + "/"):
            rel = value[len(root) + 1 :]
            for old, new in renames.items():
                if rel == old or rel.startswith(old + "/"):
                    rel = new + rel[len(old) :]
            return f"{name}/{rel}"
    return value


def _volatile(path: str, extra: tuple[str, ...]) -> bool:
    return any(re.search(p, path) for p in (*VOLATILE, *extra))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b and type(a) is type(b)) or (
        isinstance(a, (int, float))
        and isinstance(b, (int, float))
        and not isinstance(a, bool)
        and not isinstance(b, bool)
        and a == b
    )


def compare(
    base: Path, after: Path, renames: dict[str, str], ignore: tuple[str, ...]
) -> tuple[int, int, list[str]]:
    """(leaves compared, numeric leaves compared, difference lines)."""
    lines: list[str] = []
    n_leaves = n_numbers = 0
    for b in sorted(base.rglob("summary.json")):
        rel = b.relative_to(base).as_posix()
        rel_after = rel
        for old, new in renames.items():
            if rel_after == old or rel_after.startswith(old + "/"):
                rel_after = new + rel_after[len(old) :]
        a = after / rel_after
        if not a.is_file():
            lines.append(f"{rel}: missing in AFTER ({rel_after})")
            continue
        da = dict(leaves(json.loads(b.read_text())))
        db = dict(leaves(json.loads(a.read_text())))
        # paths written into a summary name their own output folder: compare them relative to it
        roots = [(str(base.resolve()), "DIR"), (str(after.resolve()), "DIR")]
        da = {k: _relative(v, roots, renames) for k, v in da.items()}
        db = {k: _relative(v, roots, {}) for k, v in db.items()}
        for path in sorted(set(da) | set(db)):
            if _volatile(path, ignore):
                continue
            if path not in db:
                lines.append(f"{rel}: {path}: removed (was {da[path]!r:.80})")
                continue
            if path not in da:
                lines.append(f"{rel_after}: {path}: added ({db[path]!r:.80})")
                continue
            n_leaves += 1
            x, y = da[path], db[path]
            if isinstance(x, (int, float)) and not isinstance(x, bool):
                n_numbers += 1
            if not _same(x, y):
                lines.append(f"{rel}: {path}: {x!r:.80} -> {y!r:.80}")
    for a in sorted(after.rglob("summary.json")):
        rel = a.relative_to(after).as_posix()
        back = rel
        for old, new in renames.items():
            if back == new or back.startswith(new + "/"):
                back = old + back[len(new) :]
        if not (base / back).is_file():
            lines.append(f"{rel}: only in AFTER")
    return n_leaves, n_numbers, lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("base", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--rename", action="append", default=[], metavar="OLD=NEW")
    parser.add_argument(
        "--ignore", action="append", default=[], metavar="REGEX", help="more volatile key paths"
    )
    args = parser.parse_args(argv)
    renames = dict(r.split("=", 1) for r in args.rename)
    n_leaves, n_numbers, lines = compare(args.base, args.after, renames, tuple(args.ignore))
    for line in lines:
        print(line)
    numeric = [ln for ln in lines if "->" in ln]
    print(
        f"compared {n_leaves} leaves ({n_numbers} numbers) of the summaries below {args.base}: "
        f"{len(numeric)} changed values, {len(lines) - len(numeric)} added/removed/missing"
    )
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
