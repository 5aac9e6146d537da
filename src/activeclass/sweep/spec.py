"""Sweep files: a grid (and/or a list) of trials, validated before anything runs.

A sweep file is YAML (or JSON), read with the project's one loader
(:func:`activeclass.untrusted.load_document`: the same scalar rules and the same size, node and
depth limits as problem files) and validated against :data:`SCHEMA` with :mod:`jsonschema`.
Example::

    name: noise-vs-classes
    episodes: 50                 # episodes per trial (or a list: a grid axis)
    seeds: {start: 0, count: 10} # or a list of seeds
    problems:
      - generator: random
        params: {n_views: 8}
        grid: {n_hypotheses: [4, 8], noise: [0.05, 0.2]}
      - file: my-problem.yaml    # relative to the sweep file
    policies:
      - ig-adaptive
      - name: cost-aware
        grid: {epsilon: [0.001, 0.01]}
    stop:
      - {max_views: 4}
      - {expected_loss_below: 0.05, max_views: 8}
    trials:                      # optional explicit trials, added to the grid
      - {problem: {generator: random}, policy: random, stop: {max_views: 2}, seed: 7}

The grid is problems x policies x stop x episodes x seeds; a ``grid`` inside a problem or a
policy is the product of its value lists. A policy entry is a registry name and keyword
overrides of its :class:`~activeclass.policies.PolicySpec` (``spec(name).make(**params)``, the
same object ``evaluate`` and the command line build from). Each trial runs
``activeclass.evaluate(problem, [policy], stop=..., n_episodes=..., rng=seed)``; a generated
problem is drawn from the trial seed too, so the trial is a pure function of its configuration.
Trust model: a sweep file is untrusted input. It may name registered generators
(:func:`~activeclass.sweep.sources.available_generators`) and problem files inside its own
folder; a ``package.module:function`` generator is imported only when its module is allowed
(``allow_imports``, on the command line ``--allow-import MODULE``), and ``check_sources=False``
(what ``sweep status`` uses) imports nothing at all. At most :data:`MAX_TRIALS` trials.

Its key is the SHA-256 of that configuration in canonical JSON (a problem file, a path or
``example:NAME``, enters by a fingerprint of the problem it holds): the same trial in two sweep files is the same row in a store.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from activeclass.errors import Error
from activeclass.sweep.errors import SweepError, SweepFileError
from activeclass.sweep.sources import (
    check_params,
    is_registered,
    load_problem_file,
    problem_fingerprint,
)
from activeclass.untrusted import FileRejected, load_document, schema_message

__all__ = [
    "FORMAT",
    "MAX_TRIALS",
    "SCHEMA",
    "Sweep",
    "Trial",
    "canonical_json",
    "load_sweep",
    "parse_sweep",
    "trial_key",
]

#: Version of the trial configuration; part of every key.
FORMAT = 1
#: Most trials one sweep file may expand to (checked before expanding; each trial holds its
#: configuration in memory). Raise ``activeclass.sweep.spec.MAX_TRIALS`` to allow more.
MAX_TRIALS = 100_000

_NAME = {"type": "string", "minLength": 1}
_PARAMS = {"type": "object"}
_GRID = {
    "type": "object",
    "additionalProperties": {"type": "array", "minItems": 1},
}
_SEED = {"type": "integer", "minimum": 0}
_SOURCE = {
    "type": "object",
    "properties": {
        "generator": _NAME,
        "file": _NAME,
        "params": _PARAMS,
        "grid": _GRID,
    },
    "additionalProperties": False,
}
_POLICY = {
    "anyOf": [
        _NAME,
        {
            "type": "object",
            "properties": {"name": _NAME, "params": _PARAMS, "grid": _GRID},
            "required": ["name"],
            "additionalProperties": False,
        },
    ]
}
_STOP = {
    "type": "object",
    "properties": {
        "max_views": {"type": "integer", "minimum": 0},
        "expected_loss_below": {"type": "number", "minimum": 0},
        "budget": {"type": "number", "minimum": 0},
    },
    "minProperties": 1,
    "additionalProperties": False,
}
_EPISODES = {"type": "integer", "minimum": 1}

#: JSON Schema of a sweep file.
SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "activeclass sweep",
    "type": "object",
    "properties": {
        "name": _NAME,
        "description": {"type": "string"},
        "episodes": {"anyOf": [_EPISODES, {"type": "array", "items": _EPISODES, "minItems": 1}]},
        "seeds": {
            "anyOf": [
                {"type": "array", "items": _SEED, "minItems": 1, "uniqueItems": True},
                {
                    "type": "object",
                    "properties": {"start": _SEED, "count": {"type": "integer", "minimum": 1}},
                    "required": ["count"],
                    "additionalProperties": False,
                },
            ]
        },
        "random_orderings": {"type": "integer", "minimum": 1},
        "problems": {"type": "array", "items": _SOURCE, "minItems": 1},
        "policies": {"type": "array", "items": _POLICY, "minItems": 1},
        "stop": {"anyOf": [_STOP, {"type": "array", "items": _STOP, "minItems": 1}]},
        "trials": {
            "type": "array",
            "minItems": 1,
            "items": {
                "type": "object",
                "properties": {
                    "problem": _SOURCE,
                    "policy": _POLICY,
                    "stop": _STOP,
                    "seed": _SEED,
                    "episodes": _EPISODES,
                },
                "required": ["problem", "policy", "stop"],
                "additionalProperties": False,
            },
        },
    },
    "additionalProperties": False,
    "anyOf": [{"required": ["problems"]}, {"required": ["trials"]}],
}


@dataclass(frozen=True)
class Trial:
    """One unit of work: one policy on one problem for ``episodes`` episodes with one seed.

    Attributes
    ----------
    key : str
        SHA-256 (hex) of ``config`` in canonical JSON.
    config : dict
        ``{"format", "problem", "policy", "stop", "episodes", "seed"}`` and, when given,
        ``"random_orderings"``; JSON-serializable, everything the result depends on.
    path : str or None
        Absolute path of the problem file, for file sources (not part of the key).
    """

    key: str
    config: dict[str, Any] = field(hash=False)
    path: str | None = None

    def payload(self) -> dict[str, Any]:
        """What a worker needs to run the trial (plain data, picklable)."""
        return {"key": self.key, "config": self.config, "path": self.path}

    @property
    def labels(self) -> dict[str, str]:
        """Short human-readable labels of the problem, policy and stop rule."""
        return trial_labels(self.config)


@dataclass(frozen=True)
class Sweep:
    """An expanded sweep file: its name, source path and trials in a deterministic order.

    ``imports`` lists the ``package.module:function`` generators its trials import (each was
    allowed by ``allow_imports``), so a runner can show them before anything runs.
    """

    name: str
    trials: tuple[Trial, ...]
    path: str | None = None
    imports: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.trials)

    def keys(self) -> list[str]:
        """The trials' keys, in order."""
        return [t.key for t in self.trials]


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and no whitespace; NaN/inf refused (they have no canonical form)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def trial_key(config: Mapping[str, Any]) -> str:
    """The key of a trial: SHA-256 of its canonical configuration."""
    return hashlib.sha256(canonical_json(config).encode()).hexdigest()


def _fmt_params(params: Mapping[str, Any]) -> str:
    return ",".join(f"{k}={canonical_json(v)}" for k, v in params.items())


def trial_labels(config: Mapping[str, Any]) -> dict[str, str]:
    """``{"problem", "policy", "stop"}`` labels, e.g. ``random(n_hypotheses=4,noise=0.1)``."""
    src = config["problem"]
    if "file" in src:
        prob = str(src["file"])
    else:
        p = src.get("params", {})
        prob = f"{src['generator']}({_fmt_params(p)})" if p else str(src["generator"])
    pol = config["policy"]
    polname = f"{pol['name']}({_fmt_params(pol['params'])})" if pol["params"] else pol["name"]
    stop = _fmt_params(config["stop"])
    return {"problem": prob, "policy": polname, "stop": stop}


# -- loading -------------------------------------------------------------------------------


def load_sweep(
    path: str | Path, *, allow_imports: Collection[str] = (), check_sources: bool = True
) -> Sweep:
    """Read, validate and expand a sweep file.

    The file is untrusted: it is read with the project's one loader
    (:func:`activeclass.untrusted.load_document`, the same rules and limits as problem files),
    its problem files must lie inside its folder, and it may name ``package.module:function``
    generators only from modules in ``allow_imports``.

    Parameters
    ----------
    path : str or Path
    allow_imports : collection of str
        Modules (a name allows its sub-modules too) whose ``module:function`` generators the
        sweep may import. Default none: only registered generators and problem files.
    check_sources : bool, default True
        Import nothing at all when False: the trials and their keys are computed without
        checking generator parameters (what ``sweep status`` needs).

    Raises
    ------
    SweepFileError
        The file is missing, not YAML, beyond a limit, breaks the schema, or names an import it
        is not allowed; the message names the file and the offending key (e.g.
        ``problems[0].params.noise``).
    """
    p = Path(path)
    try:
        data = load_document(p)
    except FileRejected as exc:
        where = f": {exc.key}" if exc.key else ""
        raise SweepFileError(f"sweep file {str(p)!r}{where}: {exc.reason}") from exc
    except OSError as exc:
        raise SweepFileError(f"sweep file {str(p)!r}: cannot read it ({exc.strerror})") from exc
    return parse_sweep(
        data,
        base_dir=p.parent,
        source=str(p),
        default_name=p.stem,
        allow_imports=allow_imports,
        check_sources=check_sources,
    )


def _where(path: Sequence[Any]) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "<top level>"


def _validate(data: Any, source: str) -> None:
    import jsonschema
    from jsonschema.exceptions import best_match

    validator = jsonschema.Draft202012Validator(SCHEMA)
    err = best_match(validator.iter_errors(data))
    if err is None:
        return
    if err.validator == "anyOf" and not err.absolute_path and isinstance(data, dict):
        raise SweepFileError(
            f"sweep file {source!r}: needs 'problems' (with 'policies' and 'stop') or 'trials'"
        )
    # For "a name or a mapping" (anyOf), report the branch whose type matched: the unknown key
    # inside the mapping, not "not valid under any of the given schemas".
    while err.validator in ("anyOf", "oneOf") and err.context:
        typed = [e for e in err.context if e.validator != "type"]
        if not typed:
            break
        err = best_match(typed)
    where = _where(list(err.absolute_path))
    msg = schema_message(err)
    raise SweepFileError(f"sweep file {source!r}: {where}: {msg}")


def _check_count(n: int, where: str, source: str) -> None:
    if n > MAX_TRIALS:
        raise SweepFileError(
            f"sweep file {source!r}: {where}: expands to {n} trials, beyond the limit "
            f"MAX_TRIALS = {MAX_TRIALS} (raise activeclass.sweep.spec.MAX_TRIALS to allow more)"
        )


def _seeds(data: Mapping[str, Any], source: str) -> Sequence[int]:
    s = data.get("seeds", [0])
    if isinstance(s, Mapping):
        start, count = int(s.get("start", 0)), int(s["count"])
        _check_count(count, "seeds.count", source)
        return range(start, start + count)
    return [int(x) for x in s]


def _grid_points(
    params: Mapping[str, Any], grid: Mapping[str, Sequence[Any]], where: str, source: str
) -> Iterator[dict[str, Any]]:
    clash = sorted(set(params) & set(grid))
    if clash:
        raise SweepFileError(
            f"sweep file {source!r}: {where}.grid.{clash[0]}: also given in {where}.params; "
            "give a parameter in one of them"
        )
    names = list(grid)
    _check_count(math.prod(len(grid[k]) for k in names), f"{where}.grid", source)
    for values in itertools.product(*(grid[k] for k in names)):
        yield {**params, **dict(zip(names, values, strict=True))}


def allowed_import(name: str, allow_imports: Collection[str]) -> bool:
    """Whether ``package.module:function`` is in one of the ``allow_imports`` modules."""
    mod = name.partition(":")[0]
    return any(mod == a or mod.startswith(a + ".") for a in allow_imports)


def _sources(
    src: Mapping[str, Any],
    where: str,
    base_dir: Path,
    source: str,
    allow_imports: Collection[str] = (),
    check_sources: bool = True,
) -> list[tuple[dict[str, Any], str | None]]:
    """Expand one problem source into canonical ``(config, absolute path)`` pairs."""
    has_gen, has_file = "generator" in src, "file" in src
    if has_gen == has_file:
        raise SweepFileError(
            f"sweep file {source!r}: {where}: give exactly one of 'generator' and 'file'"
        )
    if has_file:
        extra = sorted(set(src) - {"file"})
        if extra:
            raise SweepFileError(
                f"sweep file {source!r}: {where}.{extra[0]}: not allowed with 'file' "
                "(a problem file is one problem)"
            )
        try:
            problem, fpath = load_problem_file(str(src["file"]), base_dir, root=base_dir)
        except (Error, OSError) as exc:
            raise SweepFileError(f"sweep file {source!r}: {where}.file: {exc}") from exc
        if not problem.is_tabular:
            raise SweepFileError(
                f"sweep file {source!r}: {where}.file: the problem has no likelihood table"
            )
        cfg = {"file": str(src["file"]), "fingerprint": problem_fingerprint(problem)}
        return [(cfg, str(fpath))]
    name = src["generator"]
    imported = not is_registered(name)
    if imported and ":" not in name:
        check_sources = True  # an unknown name: let check_params say so, with the names
    elif imported and check_sources and not allowed_import(name, allow_imports):
        mod = name.partition(":")[0]
        raise SweepFileError(
            f"sweep file {source!r}: {where}.generator: {name!r} would import module {mod!r}; "
            "a sweep file may name only registered generators and problem files unless the "
            f"import is allowed (activeclass sweep ... --allow-import {mod.split('.')[0]}, or "
            "load_sweep(..., allow_imports=[...]))"
        )
    out: list[tuple[dict[str, Any], str | None]] = []
    for params in _grid_points(src.get("params", {}), src.get("grid", {}), where, source):
        if not check_sources:
            out.append(({"generator": name, "params": params}, None))
            continue
        try:
            check_params(name, params)
        except SweepError as exc:
            raise SweepFileError(f"sweep file {source!r}: {where}.generator: {exc}") from exc
        out.append(({"generator": name, "params": params}, None))
    return out


def _policies(pol: Any, where: str, source: str) -> list[dict[str, Any]]:
    """The policy entries of a grid point: a registry name (its
    :class:`~activeclass.policies.PolicySpec`) and keyword overrides, each built once here so a
    bad name or option fails before anything runs."""
    from activeclass.policies import spec

    if isinstance(pol, str):
        pol = {"name": pol}
    out = []
    for params in _grid_points(pol.get("params", {}), pol.get("grid", {}), where, source):
        try:
            spec(pol["name"]).make(**params)
        except Error as exc:
            raise SweepFileError(f"sweep file {source!r}: {where}: {exc}") from exc
        except (TypeError, ValueError) as exc:
            raise SweepFileError(
                f"sweep file {source!r}: {where}: policy {pol['name']!r}: {exc}"
            ) from exc
        out.append({"name": pol["name"], "params": params})
    return out


def _check_json(data: Any, source: str) -> None:
    try:
        canonical_json(data)
    except (TypeError, ValueError) as exc:
        # YAML can hold dates, NaN and non-string keys that JSON (and a key) cannot.
        raise SweepFileError(
            f"sweep file {source!r}: holds a value with no JSON form ({exc}); use plain "
            "numbers, strings, lists and mappings"
        ) from exc


def parse_sweep(
    data: Any,
    *,
    base_dir: str | Path = ".",
    source: str = "<sweep>",
    default_name: str = "sweep",
    allow_imports: Collection[str] = (),
    check_sources: bool = True,
) -> Sweep:
    """Validate a sweep given as plain data (a parsed YAML/JSON document) and expand it.

    Parameters
    ----------
    data : mapping
        The document.
    base_dir : path
        Directory that relative problem files are resolved against.
    source : str
        Name of the document in error messages.
    default_name : str
        Sweep name when the document has no ``name``.
    allow_imports, check_sources
        See :func:`load_sweep`.
    """
    _validate(data, source)
    _check_json(data, source)
    if "problems" in data:
        for k in ("policies", "stop"):
            if k not in data:
                raise SweepFileError(
                    f"sweep file {source!r}: {k}: required with 'problems' (the grid is "
                    "problems x policies x stop x episodes x seeds)"
                )
    base = Path(base_dir)
    common: dict[str, Any] = {"format": FORMAT}
    if "random_orderings" in data:
        common["random_orderings"] = int(data["random_orderings"])
    seeds = _seeds(data, source)
    eps = data.get("episodes", 100)
    episodes = [int(e) for e in (eps if isinstance(eps, list) else [eps])]
    configs: list[tuple[dict[str, Any], str | None]] = []

    where = (base, source, allow_imports, check_sources)
    configs += _grid_configs(data, common, episodes, seeds, where)
    configs += _listed_configs(data, common, episodes, seeds, where, len(configs))

    trials: dict[str, Trial] = {}
    for cfg, path in configs:
        key = trial_key(cfg)
        trials.setdefault(key, Trial(key=key, config=cfg, path=path))  # duplicates run once
    imports = sorted(
        {
            str(t.config["problem"]["generator"])
            for t in trials.values()
            if "generator" in t.config["problem"]
            and not is_registered(str(t.config["problem"]["generator"]))
        }
    )
    return Sweep(
        name=str(data.get("name", default_name)),
        trials=tuple(trials.values()),
        path=None if source.startswith("<") else source,
        imports=tuple(imports),
    )


_Where = tuple[Path, str, Collection[str], bool]  # base_dir, source, allow_imports, check_sources
_Config = tuple[dict[str, Any], "str | None"]


def _grid_configs(
    data: Mapping[str, Any],
    common: dict[str, Any],
    episodes: list[int],
    seeds: Sequence[int],
    where: _Where,
) -> list[_Config]:
    """The ``problems x policies x stop x episodes x seeds`` grid's trial configs."""
    base, source, allow_imports, check_sources = where
    configs: list[_Config] = []
    if "problems" not in data:
        return configs
    stops = data["stop"] if isinstance(data["stop"], list) else [data["stop"]]
    probs = [
        s
        for i, src in enumerate(data["problems"])
        for s in _sources(src, f"problems[{i}]", base, source, allow_imports, check_sources)
    ]
    pols = [
        p
        for i, pol in enumerate(data["policies"])
        for p in _policies(pol, f"policies[{i}]", source)
    ]
    _check_count(
        len(probs) * len(pols) * len(stops) * len(episodes) * len(seeds), "the grid", source
    )
    for (prob, path), pol, stop, n_eps, seed in itertools.product(
        probs, pols, stops, episodes, seeds
    ):
        cfg = {
            **common,
            "problem": prob,
            "policy": pol,
            "stop": dict(stop),
            "episodes": n_eps,
            "seed": seed,
        }
        configs.append((cfg, path))
    return configs


def _listed_configs(
    data: Mapping[str, Any],
    common: dict[str, Any],
    episodes: list[int],
    seeds: Sequence[int],
    where: _Where,
    n_before: int,
) -> list[_Config]:
    """The configs of the ``trials`` list (counted with the ``n_before`` of the grid)."""
    base, source, allow_imports, check_sources = where
    configs: list[_Config] = []
    for i, t in enumerate(data.get("trials", [])):
        at = f"trials[{i}]"
        sources = _sources(
            t["problem"], f"{at}.problem", base, source, allow_imports, check_sources
        )
        _check_count(n_before + len(configs) + len(sources), at, source)
        for prob, path in sources:
            for pol in _policies(t["policy"], f"{at}.policy", source):
                cfg = {
                    **common,
                    "problem": prob,
                    "policy": pol,
                    "stop": dict(t["stop"]),
                    "episodes": int(t.get("episodes", episodes[0])),
                    "seed": int(t.get("seed", seeds[0])),
                }
                configs.append((cfg, path))
    return configs
