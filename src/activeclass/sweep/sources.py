"""Problem sources of a sweep: built-in generators, ``module:function`` generators, files.

A generator is a callable returning a :class:`~activeclass.Problem` (or a mapping with a
``problem`` and optionally ``hypotheses``, ``observations``, ``metrics`` passed on to
:func:`activeclass.evaluate`). If it takes an ``rng`` keyword it receives a generator derived
from the trial seed (or from the reserved parameter ``problem_seed``), so every trial is a pure
function of its configuration.

Built-in names: ``random`` (:func:`random_problem`) and, from
:mod:`activeclass.theory.instances`, ``binary-search`` (the adaptivity-gap theorem's instance),
``all-subsets``, ``noiseless``, ``noisy``, ``ordered`` (Blackwell-ordered views) and
``class-pose``. Any other name of the form
``package.module:function`` is imported, on the driver to check the parameters and on each
worker to run the trial (so it must be importable there too); a sweep *file* may name one only
when its module is allowed (see :func:`activeclass.sweep.spec.load_sweep`).
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import zlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from activeclass.problem import MAX_DENSE_LOSS_ELEMENTS, Problem
from activeclass.sweep.errors import SweepError

__all__ = [
    "PROBLEM_SEED_PARAM",
    "available_generators",
    "build_problem",
    "is_registered",
    "load_problem_file",
    "problem_fingerprint",
    "problem_rng",
    "random_problem",
    "register_generator",
    "resolve_generator",
]

#: Reserved generator parameter: seed the problem with this instead of the trial seed (the
#: same problem for every trial seed; only the episodes then change with the seed).
PROBLEM_SEED_PARAM = "problem_seed"

_PROBLEM_STREAM = zlib.crc32(b"activeclass.sweep.problem")


def random_problem(
    n_hypotheses: int = 4,
    n_views: int = 6,
    n_outcomes: int = 2,
    noise: float = 0.1,
    travel: str = "unit",
    *,
    rng: np.random.Generator,
) -> Problem:
    """A random tabular problem with a controllable noise level.

    Every view ``m`` assigns each hypothesis ``h`` a signature outcome ``s[m, h]`` uniformly at
    random; the view shows the signature with probability ``1 - noise`` and each other outcome
    with probability ``noise / (n_outcomes - 1)``.

    Parameters
    ----------
    n_hypotheses, n_views, n_outcomes : int
        ``N >= 1``, ``M >= 1``, ``O >= 2``.
    noise : float in [0, 1 - 1/O]
        Probability that a view does not show the signature outcome.
    travel : {"unit", "planar"}
        ``unit``: every view costs 1. ``planar``: views are uniform points in the unit square,
        the start at the origin, and the cost of a move is the Euclidean distance.
    rng : numpy.random.Generator

    Returns
    -------
    Problem
        Likelihood of shape ``(n_views, n_outcomes, n_hypotheses)``.

    Examples
    --------
    >>> import numpy as np
    >>> p = random_problem(3, 5, 2, 0.2, rng=np.random.default_rng(0))
    >>> p.likelihood.shape, bool(np.allclose(p.likelihood.sum(axis=1), 1.0))
    ((5, 2, 3), True)
    """
    for name, value, low in (
        ("n_hypotheses", n_hypotheses, 1),
        ("n_views", n_views, 1),
        ("n_outcomes", n_outcomes, 2),
    ):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise SweepError(f"random_problem: {name} = {value!r} must be an integer >= {low}")
    o = int(n_outcomes)
    if not (0.0 <= float(noise) <= 1.0 - 1.0 / o):
        raise SweepError(f"random_problem: noise = {noise!r} must lie in [0, 1 - 1/{o}]")
    sig = rng.integers(o, size=(int(n_views), int(n_hypotheses)))
    lik = np.full((int(n_views), o, int(n_hypotheses)), float(noise) / (o - 1))
    m_idx, h_idx = np.indices(sig.shape)
    lik[m_idx, sig, h_idx] = 1.0 - float(noise)
    if travel == "unit":
        return Problem(lik)
    if travel == "planar":
        pts = rng.random((int(n_views), 2))
        dist = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
        return Problem(lik, costs=dist, start_costs=np.linalg.norm(pts, axis=1))
    raise SweepError(f"random_problem: travel = {travel!r} must be 'unit' or 'planar'")


# name -> callable or "module:attribute" (imported on first use)
_GENERATORS: dict[str, Callable[..., Any] | str] = {
    "random": random_problem,
    "binary-search": "activeclass.theory.instances:binary_search_instance",
    "all-subsets": "activeclass.theory.instances:all_subsets_instance",
    "noiseless": "activeclass.theory.instances:random_noiseless_instance",
    "noisy": "activeclass.theory.instances:random_noisy_instance",
    "ordered": "activeclass.theory.instances:random_ordered_instance",
    "class-pose": "activeclass.theory.instances:class_pose_instance",
}


def register_generator(
    name: str, func: Callable[..., Any] | str, *, overwrite: bool = False
) -> None:
    """Register a problem generator under ``name`` (a callable or ``"module:function"``).

    Registration happens in the calling process only; a sweep run on worker processes or a
    Dask cluster needs the generator importable by ``module:function`` there as well.
    """
    if not overwrite and name in _GENERATORS:
        raise SweepError(f"generator name {name!r} is already registered")
    _GENERATORS[name] = func


def available_generators() -> list[str]:
    """Registered generator names."""
    return sorted(_GENERATORS)


def is_registered(name: str) -> bool:
    """Whether ``name`` is a registered generator (not a ``module:function`` to import)."""
    return name in _GENERATORS


def _import(ref: str) -> Callable[..., Any]:
    mod, _, attr = ref.partition(":")
    try:
        obj: Any = importlib.import_module(mod)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise SweepError(f"generator {ref!r} cannot be imported: {exc}") from exc
    if not callable(obj):
        raise SweepError(f"generator {ref!r} is not callable")
    return obj


def resolve_generator(name: str) -> Callable[..., Any]:
    """The callable behind a generator name or a ``module:function`` reference."""
    if name in _GENERATORS:
        func = _GENERATORS[name]
        if isinstance(func, str):
            func = _import(func)
            _GENERATORS[name] = func
        return func
    if ":" in name:
        return _import(name)
    raise SweepError(
        f"unknown generator {name!r}; available: {', '.join(available_generators())} "
        "or 'package.module:function'"
    )


def check_params(name: str, params: Mapping[str, Any]) -> None:
    """Raise :class:`SweepError` if ``params`` do not fit the generator's signature."""
    func = resolve_generator(name)
    kwargs = {k: v for k, v in params.items() if k != PROBLEM_SEED_PARAM}
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):  # builtins without a signature: nothing to check
        return
    if "rng" in sig.parameters:
        kwargs["rng"] = None
    try:
        sig.bind(**kwargs)
    except TypeError as exc:
        accepted = [p for p in sig.parameters if p != "rng"]
        raise SweepError(
            f"generator {name!r}: {exc} (accepted parameters: {', '.join(accepted)}, "
            f"{PROBLEM_SEED_PARAM})"
        ) from exc


def problem_rng(seed: int) -> np.random.Generator:
    """The generator a problem of a trial with seed ``seed`` is drawn with.

    It is independent of the episode streams :func:`activeclass.evaluate` derives from the
    same seed.
    """
    return np.random.default_rng(np.random.SeedSequence([int(seed), _PROBLEM_STREAM]))


def problem_fingerprint(problem: Problem) -> str:
    """SHA-256 (hex) of everything a tabular problem's results depend on.

    Likelihood, prior, travel and start costs, loss, ``allow_revisit`` and the names: a problem
    file enters a trial key by this, so editing a comment does not rerun it and editing an
    ``.npz`` array it refers to does.
    """
    h = hashlib.sha256()
    n = problem.n_hypotheses
    # The implicit 0/1 loss enters as its dense matrix while that is small (so keys of stores
    # written before it was implicit stay valid), else as a marker.
    dense = not problem.has_default_loss or n * n <= MAX_DENSE_LOSS_ELEMENTS
    arrays = [problem.likelihood, problem.prior, problem.travel_costs, problem.start_costs]
    for arr in [*arrays, problem.loss] if dense else arrays:
        a = np.ascontiguousarray(arr, dtype=np.float64)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    if not dense:
        h.update(f"implicit 0/1 loss ({n}, {n})".encode())
    names = [
        problem.hypotheses,
        problem.views,
        problem.decisions,
        problem.allow_revisit,
        problem.has_unit_costs,
    ]
    h.update(repr(names).encode())
    return h.hexdigest()


def load_problem_file(
    spec: str, base_dir: str | Path = ".", *, root: str | Path | None = None
) -> tuple[Problem, Path]:
    """Load a problem file (``example:NAME`` for a shipped one, else a path relative to
    ``base_dir``) with :func:`activeclass.io.load_problem`; returns it and its absolute path.

    With ``root``, the file (after resolving symbolic links) must be a regular file inside
    ``root``, and so must the ``.npz`` it refers to; shipped examples are always allowed.
    """
    from activeclass.io import load_problem, resolve_problem_path
    from activeclass.untrusted import FileRejected, confined_file

    if spec.startswith("example:"):
        path = resolve_problem_path(spec)
        return load_problem(path), path.resolve()
    if root is not None:
        try:
            path = confined_file(base_dir, spec, file="sweep file", key="file", root=root)
        except FileRejected as exc:
            raise SweepError(exc.reason) from exc
        return load_problem(path, root=root), path
    path = Path(spec)
    if not path.is_absolute():
        path = Path(base_dir) / path
    if not path.is_file():
        raise SweepError(f"no such problem file {str(path)!r}")
    return load_problem(path), path.resolve()


def build_problem(
    source: Mapping[str, Any], *, seed: int, path: str | None = None
) -> tuple[Problem, dict[str, Any]]:
    """The problem of one trial and extra keyword arguments for :func:`activeclass.evaluate`.

    Parameters
    ----------
    source : mapping
        ``{"generator": name, "params": {...}}`` or ``{"file": ..., "fingerprint": ...}``.
    seed : int
        The trial seed (the problem seed unless ``params`` has ``problem_seed``).
    path : str, optional
        Absolute path of a problem file (the ``file`` entry may be relative to the sweep file).
    """
    if "file" in source:
        problem, fpath = load_problem_file(path or str(source["file"]))
        digest = problem_fingerprint(problem)
        if digest != source["fingerprint"]:
            raise SweepError(
                f"problem file {str(fpath)!r} changed since the sweep was expanded "
                f"(fingerprint {digest[:12]}..., expected {str(source['fingerprint'])[:12]}...)"
            )
        return problem, {}
    name = str(source["generator"])
    params = dict(source.get("params", {}))
    pseed = params.pop(PROBLEM_SEED_PARAM, seed)
    func = resolve_generator(name)
    try:
        wants_rng = "rng" in inspect.signature(func).parameters
    except (TypeError, ValueError):
        wants_rng = False
    if wants_rng:
        params["rng"] = problem_rng(int(pseed))
    out = func(**params)
    if isinstance(out, Problem):
        return out, {}
    if isinstance(out, Mapping) and isinstance(out.get("problem"), Problem):
        extra = {k: out[k] for k in ("hypotheses", "observations", "metrics") if k in out}
        return out["problem"], extra
    if isinstance(getattr(out, "problem", None), Problem):
        return out.problem, {}
    raise SweepError(
        f"generator {name!r} returned {type(out).__name__}, expected an activeclass.Problem "
        "or a mapping with a 'problem'"
    )
