"""Problem files: an active-classification problem as YAML or JSON, arrays inline or in an .npz.

Format (version 1)
------------------
A mapping with these keys (only ``likelihood`` is required); the JSON Schema is
``activeclass/schemas/problem.schema.json`` (:func:`schema`).

``version``
    ``1`` (optional).
``description``
    Free text.
``hypotheses``, ``views``, ``decisions``
    Names (unique, non-empty strings). Default ``h0, h1, ...``, ``v0, ...``; decisions default to
    the hypothesis names under the default 0/1 loss, otherwise ``d0, ...``.
``outcomes``
    Outcome names: one list shared by every view, or one list per view. Used by
    ``activeclass plan --observed VIEW=OUTCOME``; default: outcomes are numbered.
``layout``
    Axis order of ``likelihood``: ``view-outcome-hypothesis`` (default; ``likelihood[m][o][h] =
    P(o | m, h)``, as :class:`activeclass.Problem` takes it) or ``view-hypothesis-outcome``
    (``likelihood[m][h]`` is the outcome distribution of hypothesis ``h`` at view ``m``, one
    row that sums to 1).
``likelihood``
    One table per view; views may have different numbers of outcomes (a ragged list), padded with
    zero-probability outcomes.
``prior``
    ``(N,)``, default uniform; must sum to 1.
``costs``
    ``(M,)`` per-view costs or an ``(M, M)`` travel-cost matrix (``costs[i][j]`` = cost of view
    ``j`` right after view ``i``); default 1 per view.
``start_costs``
    ``(M,)`` cost of the first view (default 0 with a matrix, else the per-view cost).
``loss``
    ``(D, N)``, ``loss[d][h]`` = cost of deciding ``d`` when ``h`` is true; default 0/1.
``allow_revisit``
    Whether a view may be taken again (default false).
``classes``, ``class_names``
    The class of each hypothesis (``N`` integers ``0..C-1``, every class non-empty) and the
    ``C`` class names (default ``c0, c1, ...``): hypotheses that differ only in a nuisance (a
    pose) share a class, the default loss and decisions are then the classes, and information
    is measured about the class (:class:`activeclass.Problem`).
``arrays``
    An ``.npz`` file (path relative to the problem file, inside its folder) holding arrays; any
    array field may then be ``{npz: KEY}``, the array stored under ``KEY``. Only the referenced
    members are read, each after its ``.npy`` header is checked (real numbers only, no pickles,
    within :data:`activeclass.untrusted.MAX_ARRAY_ELEMENTS`).

A small example (``activeclass/examples/mine-or-rock.yaml`` is a full one)::

    hypotheses: [mine, rock]
    views: [front, side]
    layout: view-hypothesis-outcome
    likelihood:
      - [[0.9, 0.1], [0.2, 0.8]]   # front: P(o | mine), P(o | rock)
      - [[0.5, 0.5], [0.5, 0.5]]   # side: uninformative

Files are parsed with the project's one loader, :func:`activeclass.untrusted.load_document`
(``yaml.safe_load`` semantics, no Python objects, YAML 1.2 scalars: ``1e-3`` is a number, only
``true``/``false`` are booleans, so ``no`` is a name; duplicate keys rejected; or ``json``),
within the size, node and depth limits of :mod:`activeclass.untrusted`. Every error is an
:class:`activeclass.InvalidProblem` (a :class:`ProblemFileError`) naming the file and the key path
in it, e.g. ``p.yaml: likelihood[3][1]: probabilities for view 3, hypothesis 1 sum to 0.7, must
sum to 1``.
"""

from __future__ import annotations

import copy
import difflib
import functools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from activeclass import _schema
from activeclass.errors import InvalidProblem
from activeclass.observation import LIKELIHOOD_TOL
from activeclass.problem import MAX_MAGNITUDE, PRIOR_TOL, Problem
from activeclass.untrusted import (
    FileErrorMixin,
    FileRejected,
    check_elements,
    confined_file,
    load_document,
    read_npz,
    schema_message,
)

__all__ = [
    "FORMAT_VERSION",
    "LAYOUTS",
    "ProblemFile",
    "ProblemFileError",
    "example_names",
    "example_path",
    "load_problem",
    "read_problem_file",
    "resolve_problem_path",
    "save_problem",
    "schema",
]

#: Version of the problem-file format this module reads and writes.
FORMAT_VERSION = 1
#: Axis orders accepted for ``likelihood`` (``layout`` key).
LAYOUTS = ("view-outcome-hypothesis", "view-hypothesis-outcome")
_ARRAY_FIELDS = ("likelihood", "prior", "costs", "start_costs", "loss")
_SUFFIXES = (".yaml", ".yml", ".json")


class ProblemFileError(FileErrorMixin, InvalidProblem):
    """A problem file is unreadable or invalid.

    Attributes
    ----------
    file : str
        The file.
    key : str or None
        The key path in the file (``likelihood[3][1]``), when the error is at one entry.
    reason : str
        The message without the file and key.
    """


@dataclass(frozen=True)
class ProblemFile:
    """A loaded problem file: the :class:`~activeclass.Problem` and what only the file holds.

    Attributes
    ----------
    problem : Problem
    path : Path
    description : str or None
    outcomes : tuple of tuple of str, or None
        Outcome names per view (``outcomes[m][o]``), when the file names them.
    """

    problem: Problem
    path: Path
    description: str | None = None
    outcomes: tuple[tuple[str, ...], ...] | None = None


# -- paths ---------------------------------------------------------------------------------


def _key(parts: Sequence[str | int]) -> str:
    """``("likelihood", 3, 1)`` -> ``"likelihood[3][1]"``; ``("costs", "npz")`` -> ``costs.npz``."""
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += f".{p}" if out else str(p)
    return out


def example_names() -> list[str]:
    """Names of the example problems shipped with the package (``mine-or-rock``, ...).

    Other files in ``activeclass/examples`` (e.g. sweep files) are not listed: a problem file is
    a mapping with a ``likelihood`` key.
    """
    root = Path(str(resources.files("activeclass") / "examples"))
    names = []
    for e in sorted(root.iterdir()):
        if e.suffix not in _SUFFIXES:
            continue
        try:
            data = _parse(e)
        except ProblemFileError:
            continue
        if isinstance(data, dict) and "likelihood" in data:
            names.append(e.stem)
    return names


def example_path(name: str) -> Path:
    """Path of the shipped example problem ``name`` (without or with its suffix)."""
    root = Path(str(resources.files("activeclass") / "examples"))
    stem = Path(name).stem if Path(name).suffix in _SUFFIXES else name
    for suffix in _SUFFIXES:
        p = root / f"{stem}{suffix}"
        if p.is_file() and "/" not in stem and stem in example_names():
            return p
    raise InvalidProblem(
        f"example {name!r}: no such shipped example; available: {', '.join(example_names())}"
    )


def resolve_problem_path(spec: str | Path) -> Path:
    """A problem path, or ``example:NAME`` for a shipped example."""
    s = str(spec)
    if s.startswith("example:"):
        return example_path(s[len("example:") :])
    return Path(s)


def schema() -> dict[str, Any]:
    """The JSON Schema of problem files (a fresh dict)."""
    return copy.deepcopy(_schema_dict())


@functools.cache
def _schema_dict() -> dict[str, Any]:
    """The schema as read once (shared: never modify it; :func:`schema` gives a copy)."""
    text = (resources.files("activeclass") / "schemas" / "problem.schema.json").read_text("utf-8")
    out: dict[str, Any] = json.loads(text)
    return out


# -- parsing -------------------------------------------------------------------------------


def _parse(path: Path) -> Any:
    """The document in ``path``, read with the project's one loader (:mod:`activeclass.untrusted`)."""
    try:
        return load_document(path)
    except FileRejected as exc:
        raise ProblemFileError(path, exc.key, exc.reason) from exc


def _unknown_keys(path: Path, data: dict[Any, Any]) -> None:
    """A misspelled top-level key, with the nearest allowed key ("did you mean")."""
    allowed = list(_schema_dict()["properties"])
    for k in data:
        if k not in allowed:
            near = difflib.get_close_matches(str(k), allowed, n=1)
            hint = (
                f"; did you mean {near[0]!r}?"
                if near
                else f"; the allowed keys are {', '.join(allowed)}"
            )
            raise ProblemFileError(path, None, f"unknown key {k!r}{hint}")


def _numeric_depth(value: Any) -> int | None:
    """The nesting depth of a non-empty list whose leaves are all numbers at one depth, else
    None (one linear pass; bools are not numbers, as in JSON Schema)."""
    depths: set[int] = set()
    todo: list[tuple[Any, int]] = [(value, 0)]
    while todo:
        x, d = todo.pop()
        if isinstance(x, list):
            if not x:
                return None
            todo.extend((y, d + 1) for y in x)
        elif type(x) in (int, float):
            depths.add(d)
            if len(depths) > 1:
                return None
        else:
            return None
    return depths.pop() if depths else None


def _skeleton(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with large all-number arrays shrunk to one number of the same nesting.

    JSON Schema validation walks every number in Python; an array already known to be numbers
    at a single depth can only fail the schema by its depth, which the skeleton keeps.
    """
    out = dict(data)
    for f in _ARRAY_FIELDS:
        v = out.get(f)
        if isinstance(v, list):
            d = _numeric_depth(v)
            if d is not None:
                sk: Any = 0.0
                for _ in range(d):
                    sk = [sk]
                out[f] = sk
    return out


def _schema_check(path: Path, data: Any) -> None:
    if isinstance(data, dict):
        _unknown_keys(path, data)
        data = _skeleton(data)
    if _schema.is_valid(data, _schema_dict()):
        return  # jsonschema (a quarter of a second to import) only words the errors
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema())
    errors = list(validator.iter_errors(data))
    if not errors:
        return
    best = jsonschema.exceptions.best_match(errors)
    # best_match may stop at an anyOf; its deepest sub-error names the entry
    while best.context:
        best = jsonschema.exceptions.best_match(best.context)
    parts = list(best.absolute_path)
    msg = schema_message(best)  # the value quoted, cut to a few hundred characters
    if best.validator == "additionalProperties" and not parts:
        allowed = ", ".join(schema()["properties"])
        msg = f"{msg}; the allowed keys are {allowed}"
    elif best.validator == "type" and isinstance(best.instance, str):
        try:
            float(best.instance)
            msg += " (quote-free numbers only: write 0.001, not '0.001')"
        except ValueError:
            pass
    raise ProblemFileError(path, _key(parts) or None, msg)


def _npz_arrays(path: Path, data: dict[str, Any], root: Path | None) -> dict[str, NDArray[Any]]:
    """The ``.npz`` arrays the file refers to (only those: other members are never read)."""
    refs = [f for f in _ARRAY_FIELDS if isinstance(data.get(f), dict)]
    if "arrays" not in data:
        if refs:
            raise ProblemFileError(
                path, f"{refs[0]}.npz", "refers to an .npz array but the file has no 'arrays' key"
            )
        return {}
    try:
        npz_path = confined_file(
            path.parent, str(data["arrays"]), file=path, key="arrays", root=root
        )
        wanted = {str(data[f]["npz"]): f"{f}.npz" for f in refs}
        arrays = read_npz(npz_path, wanted, file=path, key="arrays")
    except FileRejected as exc:
        raise ProblemFileError(path, exc.key, exc.reason) from exc
    held = arrays.pop("__names__")
    for f in refs:
        k = data[f]["npz"]
        if k not in arrays:
            raise ProblemFileError(
                path,
                f"{f}.npz",
                f"no array {k!r} in {npz_path.name} (it holds {', '.join(held) or 'nothing'})",
            )
    return arrays


def _check_entries(path: Path, name: str, arr: NDArray[np.float64]) -> None:
    """Finite, non-negative and within ``MAX_MAGNITUDE``, naming the first bad entry."""
    bad = ~np.isfinite(arr) | (arr < 0) | (arr > MAX_MAGNITUDE)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        v = float(arr[idx])
        why = (
            "must be finite"
            if not math.isfinite(v)
            else "must be >= 0"
            if v < 0
            else "must be at most activeclass.problem.MAX_MAGNITUDE = 2**960 (about 9.7e288), "
            "so that sums over paths and episodes stay finite"
        )
        raise ProblemFileError(path, _key([name, *idx]), f"is {v!r}; entries {why}")


def _likelihood(
    path: Path, raw: Any, arrays: dict[str, NDArray[Any]], layout: str, n_hyp: int | None
) -> tuple[NDArray[np.float64], list[int]]:
    """The ``(M, O, N)`` table from the file's likelihood in either layout, and the number of
    outcomes of each view; errors name the entry's key path."""
    vho = layout == "view-hypothesis-outcome"
    if isinstance(raw, dict):
        arr = np.asarray(arrays[raw["npz"]], dtype=np.float64)
        if arr.ndim != 3:
            raise ProblemFileError(
                path,
                "likelihood.npz",
                f"expected a 3-D array ({'views, hypotheses, outcomes' if vho else 'views, outcomes, hypotheses'}), got shape {arr.shape}",
            )
        tables = [arr[m] for m in range(arr.shape[0])]
    else:
        # the padded size, from the list lengths, before any view is converted
        dims = [(len(v), max((len(r) for r in v), default=0)) for v in raw]
        try:
            check_elements(
                path, "likelihood", (len(raw), max(d[0] for d in dims), max(d[1] for d in dims))
            )
        except FileRejected as exc:
            raise ProblemFileError(path, exc.key, exc.reason) from exc
        tables = []
        for m, view in enumerate(raw):
            widths = {len(row) for row in view}
            if len(widths) != 1:
                r = next(i for i, row in enumerate(view) if len(row) != len(view[0]))
                raise ProblemFileError(
                    path,
                    _key(["likelihood", m, r]),
                    f"has {len(view[r])} entries, but likelihood[{m}][0] has {len(view[0])} "
                    f"(each view's table must be rectangular)",
                )
            tables.append(_floats(path, _key(["likelihood", m]), view))
    # per view: (O_m, N) in either layout
    tables = [t.T if vho else t for t in tables]
    n = n_hyp if n_hyp is not None else tables[0].shape[1]
    for m, t in enumerate(tables):
        if t.shape[1] != n:
            src = "the hypotheses list" if n_hyp is not None else "view 0"
            where = f"likelihood[{m}]" if vho else f"likelihood[{m}][0]"
            axis = "hypothesis rows" if vho else "entries (one per hypothesis)"
            raise ProblemFileError(
                path, where, f"has {t.shape[1]} {axis}, expected {n} as in {src}"
            )
    for m, t in enumerate(tables):
        bad = ~np.isfinite(t) | (t < 0)
        if bad.any():
            o, h = (int(i) for i in np.argwhere(bad)[0])
            v = float(t[o, h])
            why = "must be finite" if not math.isfinite(v) else "must be >= 0"
            idx = [m, h, o] if vho else [m, o, h]
            raise ProblemFileError(
                path, _key(["likelihood", *idx]), f"is {v!r}; probabilities {why}"
            )
        sums = t.sum(axis=0)
        err = np.abs(sums - 1.0)
        if (err > LIKELIHOOD_TOL).any():
            h = int(np.argmax(err > LIKELIHOOD_TOL))
            key = f"likelihood[{m}][{h}]" if vho else f"likelihood[{m}][*][{h}]"
            raise ProblemFileError(
                path,
                key,
                f"probabilities for view {m}, hypothesis {h} sum to {sums[h]:.12g}, must sum "
                f"to 1 (within {LIKELIHOOD_TOL:g}) over the {t.shape[0]} outcomes",
            )
    n_out = max(t.shape[0] for t in tables)
    try:
        check_elements(path, "likelihood", (len(tables), n_out, n))  # after padding
    except FileRejected as exc:
        raise ProblemFileError(path, exc.key, exc.reason) from exc
    out = np.zeros((len(tables), n_out, n))
    for m, t in enumerate(tables):
        out[m, : t.shape[0]] = t
    return out, [int(t.shape[0]) for t in tables]


def _array(
    path: Path, data: dict[str, Any], name: str, arrays: dict[str, NDArray[Any]]
) -> NDArray[np.float64] | None:
    raw = data.get(name)
    if raw is None:
        return None
    if isinstance(raw, dict):
        return np.asarray(arrays[raw["npz"]], dtype=np.float64)
    if raw and isinstance(raw[0], list):
        lens = [len(r) if isinstance(r, list) else -1 for r in raw]
        if any(n != lens[0] for n in lens):
            r = next(i for i, n in enumerate(lens) if n != lens[0])
            raise ProblemFileError(
                path, _key([name, r]), f"has {lens[r]} entries, but {name}[0] has {lens[0]}"
            )
    return _floats(path, name, raw)


def _floats(path: Path, key: str, raw: Any) -> NDArray[np.float64]:
    """Nested lists of numbers as float64, naming ``key`` when a number has no float64 form."""
    try:
        return np.asarray(raw, dtype=np.float64)
    except OverflowError as exc:  # an integer beyond float64 (e.g. 10**400)
        raise ProblemFileError(
            path, key, f"holds a number too large for a float64 ({exc})"
        ) from exc
    except (TypeError, ValueError) as exc:
        raise ProblemFileError(
            path, key, f"expected numbers in a rectangular table ({exc})"
        ) from exc


def _names(
    path: Path, data: dict[str, Any], name: str, size: int, what: str
) -> tuple[str, ...] | None:
    names = data.get(name)
    if names is None:
        return None
    if len(names) != size:
        if name in ("views", "hypotheses"):
            # the names are usually right and the table short: say both counts
            raise ProblemFileError(
                path,
                "likelihood",
                f"has {size} {what}, but '{name}' names {len(names)}; the likelihood needs one "
                f"{'table per view' if name == 'views' else 'entry per hypothesis'}",
            )
        raise ProblemFileError(path, name, f"has {len(names)} names, expected {size} ({what})")
    seen: dict[str, int] = {}
    for i, n in enumerate(names):
        if n in seen:
            raise ProblemFileError(
                path, _key([name, i]), f"duplicate name {n!r} (also {name}[{seen[n]}])"
            )
        seen[n] = i
    return tuple(names)


def _outcome_names(path: Path, raw: Any, counts: list[int]) -> tuple[tuple[str, ...], ...] | None:
    """Outcome names per view; ``counts[m]`` is the number of outcomes of view ``m``."""
    if raw is None:
        return None
    n_out = max(counts)
    if all(isinstance(x, str) for x in raw):
        if len(raw) != n_out:
            raise ProblemFileError(
                path, "outcomes", f"has {len(raw)} names, expected {n_out} (outcomes per view)"
            )
        per_view = [list(raw[:c]) for c in counts]
        lists = [list(raw)]
    else:
        if any(isinstance(x, str) for x in raw):
            i = next(i for i, x in enumerate(raw) if isinstance(x, str))
            raise ProblemFileError(
                path,
                _key(["outcomes", i]),
                "mixes names and per-view lists; give one list of names or one list per view",
            )
        if len(raw) != len(counts):
            raise ProblemFileError(
                path, "outcomes", f"has {len(raw)} per-view lists, expected {len(counts)} (views)"
            )
        for m, (names, c) in enumerate(zip(raw, counts, strict=True)):
            if len(names) != c:
                raise ProblemFileError(
                    path,
                    _key(["outcomes", m]),
                    f"has {len(names)} names, view {m} has {c} outcomes",
                )
        per_view = [list(x) for x in raw]
        lists = per_view
    for li, names in enumerate(lists):
        seen: dict[str, int] = {}
        for i, n in enumerate(names):
            if n in seen:
                parts: list[str | int] = ["outcomes", i] if len(lists) == 1 else ["outcomes", li, i]
                raise ProblemFileError(path, _key(parts), f"duplicate outcome name {n!r}")
            seen[n] = i
    return tuple(tuple(v) for v in per_view)


def read_problem_file(path: str | Path, *, root: str | Path | None = None) -> ProblemFile:
    """Load and validate a problem file; the problem plus its description and outcome names.

    The file is untrusted input: it is read within the limits of :mod:`activeclass.untrusted`,
    and its ``arrays`` file must be a regular file inside the problem file's folder (or inside
    ``root``).

    Parameters
    ----------
    path : str or Path
        A ``.yaml``/``.yml`` or ``.json`` file, or ``example:NAME`` for a shipped example.
    root : str or Path, optional
        Folder the ``arrays`` file must lie in; default the problem file's folder.

    Raises
    ------
    ProblemFileError (an InvalidProblem)
        The file is not valid; the message names the file and the key path.
    OSError
        The file cannot be read (e.g. it does not exist).
    """
    p = resolve_problem_path(path)
    data = _parse(p)
    if not isinstance(data, dict):
        raise ProblemFileError(
            p,
            None,
            f"expected a mapping of keys (likelihood, prior, ...), got {type(data).__name__}",
        )
    _schema_check(p, data)
    arrays = _npz_arrays(p, data, None if root is None else Path(root))
    layout = data.get("layout", LAYOUTS[0])

    hyps = data.get("hypotheses")
    like, counts = _likelihood(
        p, data["likelihood"], arrays, layout, None if hyps is None else len(hyps)
    )
    m, _, n = like.shape
    hypotheses = _names(p, data, "hypotheses", n, "hypotheses")
    views = _names(p, data, "views", m, "views")
    outcomes = _outcome_names(p, data.get("outcomes"), counts)

    prior = _prior_entry(p, data, arrays, n)
    costs, start = _cost_entries(p, data, arrays, m)
    loss = _loss_entry(p, data, arrays, n)
    classes = data.get("classes")
    class_names = data.get("class_names")
    if loss is None and classes is not None:  # the default decisions are the classes
        n_dec = len(class_names) if class_names is not None else max(classes, default=-1) + 1
        what = "one per class"
    else:
        n_dec = n if loss is None else loss.shape[0]
        what = "one per loss row" if loss is not None else "one per hypothesis"
    decisions = _names(p, data, "decisions", n_dec, what)

    try:
        problem = Problem(
            like,
            prior=prior,
            costs=costs,
            start_costs=start,
            loss=loss,
            hypotheses=hypotheses,
            views=views,
            decisions=decisions,
            allow_revisit=bool(data.get("allow_revisit", False)),
            classes=classes,
            class_names=class_names,
        )
    except InvalidProblem as exc:  # anything the checks above missed, still with the file
        raise ProblemFileError(p, None, str(exc)) from exc
    return ProblemFile(
        problem=problem, path=p, description=data.get("description"), outcomes=outcomes
    )


def _prior_entry(p: Path, data: dict[str, Any], arrays: Any, n: int) -> Any:
    """The file's ``prior`` (``None`` when absent): ``n`` entries summing to 1."""
    prior = _array(p, data, "prior", arrays)
    if prior is not None:
        if prior.shape != (n,):
            raise ProblemFileError(
                p, "prior", f"expected {n} entries (one per hypothesis), got shape {prior.shape}"
            )
        _check_entries(p, "prior", prior)
        total = float(prior.sum())
        if abs(total - 1.0) > PRIOR_TOL:
            raise ProblemFileError(
                p, "prior", f"sums to {total:.12g}, must sum to 1 (within {PRIOR_TOL:g})"
            )
    return prior


def _cost_entries(p: Path, data: dict[str, Any], arrays: Any, m: int) -> tuple[Any, Any]:
    """The file's ``costs`` (per view or a matrix) and ``start_costs`` (``None`` when absent)."""
    costs = _array(p, data, "costs", arrays)
    if costs is not None:
        if costs.shape not in ((m,), (m, m)):
            raise ProblemFileError(
                p,
                "costs",
                f"expected {m} per-view costs or a {m} x {m} matrix, got shape {costs.shape}",
            )
        _check_entries(p, "costs", costs)
    start = _array(p, data, "start_costs", arrays)
    if start is not None:
        if start.shape != (m,):
            raise ProblemFileError(
                p, "start_costs", f"expected {m} entries (one per view), got shape {start.shape}"
            )
        _check_entries(p, "start_costs", start)
    return costs, start


def _loss_entry(p: Path, data: dict[str, Any], arrays: Any, n: int) -> Any:
    """The file's ``loss`` (``None`` when absent): one row per decision, ``n`` columns."""
    loss = _array(p, data, "loss", arrays)
    if loss is not None:
        if loss.ndim != 2 or loss.shape[1] != n:
            raise ProblemFileError(
                p,
                "loss",
                f"expected shape (n_decisions, {n}): one row per decision, one column per hypothesis; got {loss.shape}",
            )
        _check_entries(p, "loss", loss)
    return loss


def load_problem(path: str | Path, *, root: str | Path | None = None) -> Problem:
    """Load a problem file (see the module docstring for the format).

    >>> import activeclass as ac
    >>> from activeclass.io import load_problem
    >>> p = load_problem("example:mine-or-rock")
    >>> p.hypotheses, p.decisions
    (('mine', 'rock'), ('declare-mine', 'declare-rock'))
    """
    return read_problem_file(path, root=root).problem


# -- writing -------------------------------------------------------------------------------


def _per_view_costs(problem: Problem) -> NDArray[np.float64] | None:
    """The ``(M,)`` vector a problem was built from, if its costs are per view."""
    t, s = problem.travel_costs, problem.start_costs
    if np.array_equal(t, np.broadcast_to(t[0], t.shape)) and np.array_equal(t[0], s):
        return t[0]
    return None


def save_problem(
    problem: Problem,
    path: str | Path,
    *,
    description: str | None = None,
    outcomes: Sequence[str] | Sequence[Sequence[str]] | None = None,
    npz: bool | str | Path = False,
) -> Path:
    """Write ``problem`` as a problem file that :func:`load_problem` reads back unchanged.

    Parameters
    ----------
    problem : Problem
        A tabular problem (``problem.likelihood`` exists).
    path : str or Path
        ``.yaml``/``.yml`` or ``.json``.
    description : str, optional
    outcomes : names shared by all views, or one list per view, optional
    npz : bool or path, default False
        ``False``: arrays inline. ``True``: arrays in ``<stem>.npz`` beside the file; a path: that
        ``.npz`` (relative to the problem file's folder when relative).

    Returns
    -------
    Path
        The problem file written.
    """
    p = Path(path)
    if p.suffix.lower() not in _SUFFIXES:
        raise InvalidProblem(f"path: expected a .yaml, .yml or .json file name, got {str(p)!r}")
    like = problem.likelihood
    doc: dict[str, Any] = {"version": FORMAT_VERSION}
    if description:
        doc["description"] = description
    doc["hypotheses"] = list(problem.hypotheses)
    doc["views"] = list(problem.views)
    if outcomes is not None:
        doc["outcomes"] = [o if isinstance(o, str) else list(o) for o in outcomes]
    arrays: dict[str, NDArray[np.float64]] = {"likelihood": like, "prior": problem.prior}
    if not problem.has_unit_costs:
        vec = _per_view_costs(problem)
        if vec is not None:
            arrays["costs"] = vec
        else:
            arrays["costs"] = problem.travel_costs
            if problem.start_costs.any():
                arrays["start_costs"] = problem.start_costs
    if not (problem.is_01_loss and problem.decisions == problem.class_names):
        arrays["loss"] = problem.loss
        doc["decisions"] = list(problem.decisions)
    if problem.allow_revisit:
        doc["allow_revisit"] = True
    if problem.classes is not None:
        doc["classes"] = problem.classes.tolist()
        doc["class_names"] = list(problem.class_names)

    if npz is not False:
        npz_path = p.with_suffix(".npz") if npz is True else Path(npz)
        if npz is True:
            target, rel = npz_path, Path(npz_path.name)
        else:
            target = npz_path if npz_path.is_absolute() else p.parent / npz_path
            rel = npz_path
        target.parent.mkdir(parents=True, exist_ok=True)
        np.savez(target, **{k: np.asarray(v) for k, v in arrays.items()})  # type: ignore[arg-type]
        doc["arrays"] = rel.as_posix()
        for k in arrays:
            doc[k] = {"npz": k}
    else:
        for k, v in arrays.items():
            doc[k] = np.asarray(v).tolist()

    order = [
        "version",
        "description",
        "hypotheses",
        "views",
        "decisions",
        "outcomes",
        "arrays",
        "likelihood",
        "prior",
        "costs",
        "start_costs",
        "loss",
        "allow_revisit",
        "classes",
        "class_names",
    ]
    doc = {k: doc[k] for k in order if k in doc}
    p.parent.mkdir(parents=True, exist_ok=True)
    if p.suffix.lower() == ".json":
        p.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    else:
        text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)
        p.write_text("# activeclass problem file (see activeclass.io)\n" + text, encoding="utf-8")
    return p
