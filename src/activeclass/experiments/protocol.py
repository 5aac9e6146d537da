"""The one interface every experiment implements, and the registry that lists them.

An *experiment* is a client of the library that turns data (rendered, simulated or real) into
a ``summary.json`` and figures, and says which of the paper's claims it checks. The runner
behind ``activeclass reproduce`` (:mod:`activeclass.experiments.runner`, with the page in
:mod:`activeclass.experiments.page`) knows nothing of
any experiment's insides: it iterates over :func:`registry`, builds each one's command-line
parser from :meth:`Experiment.add_arguments`, calls :meth:`Experiment.run` and sets
:meth:`Experiment.claims` beside the paper on the page.

Writing your own
----------------
Subclass :class:`Experiment`, give it a frozen config dataclass with a ``quick()`` class
method, and register it through the ``activeclass.experiments`` entry-point group of your
package (``pyproject.toml``)::

    [project.entry-points."activeclass.experiments"]
    my-experiment = "my_package.experiment:MyExperiment"

It then appears in ``activeclass reproduce my-experiment`` and ``activeclass reproduce all``.
Entry points name code in installed packages, chosen by whoever installed them; nothing in a
data or sweep file can add one.
"""

from __future__ import annotations

import abc
import argparse
import dataclasses
import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any, ClassVar

from activeclass.errors import Error, InvalidArgument

__all__ = [
    "BUILTIN",
    "ENTRY_POINT_GROUP",
    "Claim",
    "ClaimRow",
    "Experiment",
    "ExperimentSkipped",
    "RunContext",
    "get",
    "get_in",
    "output_dir",
    "registry",
]

#: The entry-point group through which installed packages add experiments.
ENTRY_POINT_GROUP = "activeclass.experiments"

#: The experiments that ship with the package, in the order of the page: name -> "module:attr".
BUILTIN: dict[str, str] = {
    "theory": "activeclass.theory.experiment:TheoryExperiment",
    "polyhedra": "activeclass.experiments.polyhedra.experiment:PolyhedraExperiment",
    "sonar": "activeclass.experiments.sonar.experiment:SonarExperiment",
    "multiview": "activeclass.experiments.multiview.experiment:MultiviewExperiment",
}


class ExperimentSkipped(Error):
    """Raised by :meth:`Experiment.run` when it has nothing to do here (its data is absent).

    The runner records the stage as ``skipped`` with this message; it is not a failure.
    """


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims an experiment checks.

    Attributes
    ----------
    key : str
        Stable identifier (``"five-class-adaptive"``), unique within the experiment.
    paper : str
        The claim in the paper's words, with its section.
    """

    key: str
    paper: str


@dataclass(frozen=True)
class ClaimRow:
    """A claim set beside this run's numbers (one row of the page's paper-vs-ours table).

    Attributes
    ----------
    claim : str
        The :attr:`Claim.key` it answers (several rows may answer one claim).
    what : str
        What the row compares (``"expected views to zero loss, N = 8"``).
    paper : str
        The paper's number or statement for it.
    ours : str
        What this run measured, in words and numbers.
    verdict : str
        ``"reproduced"``, ``"partly"``, ``"not reproduced"`` or ``"not comparable"``.
    """

    claim: str
    what: str
    paper: str
    ours: str
    verdict: str = "not comparable"

    VERDICTS: ClassVar[tuple[str, ...]] = (
        "reproduced",
        "partly",
        "not reproduced",
        "not comparable",
    )

    def __post_init__(self) -> None:
        if self.verdict not in self.VERDICTS:
            raise InvalidArgument(f"verdict = {self.verdict!r}: expected one of {self.VERDICTS}")


@dataclass(frozen=True)
class RunContext:
    """What the runner gives every experiment.

    Attributes
    ----------
    out : Path
        This experiment's own output directory (``DIR/<name>/``); it writes ``summary.json``
        and its figures there.
    seed : int
        Root seed; the experiment derives every stream from it.
    quick : bool
        Whether the config came from :meth:`Experiment.default_config` with ``quick=True``
        (recorded on the page).
    data_dir : Path or None
        Root of the real data sets (``shared/data``, see
        :func:`activeclass.experiments.runner.shared_data_root`), or ``None`` when none was
        found; an experiment looks for its own data set below it.
    progress : bool
        Whether the experiment may draw progress bars (on stderr).
    cache_dir : Path or None
        Where an experiment may cache expensive intermediate results (``None``: no cache).
    """

    out: Path
    seed: int = 0
    quick: bool = False
    data_dir: Path | None = None
    progress: bool = True
    cache_dir: Path | None = None


class Experiment(abc.ABC):
    """Base class of every experiment (see the module docstring).

    Attributes
    ----------
    name : str
        Command and output sub-directory name (``activeclass reproduce NAME``).
    title : str
        One line for the page and ``--help``.
    claims_checked : tuple of Claim
        The paper's claims this experiment checks (data, next to the experiment).
    config_type : type
        A frozen dataclass of the experiment's settings; ``config_type()`` is the full run and
        ``config_type.quick()`` the quick one.
    data_help : str or None
        When the experiment reads real data below :attr:`RunContext.data_dir`: the help of
        ``reproduce NAME --data DIR``. ``None`` (default): no ``--data`` option is generated,
        and the experiment may add its own.
    """

    name: ClassVar[str]
    title: ClassVar[str]
    claims_checked: ClassVar[tuple[Claim, ...]] = ()
    config_type: ClassVar[type]
    data_help: ClassVar[str | None] = None

    def default_config(self, *, quick: bool = False) -> Any:
        """The full (or quick) config."""
        ct: Any = self.config_type
        return ct.quick() if quick else ct()

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:  # noqa: B027
        """Add this experiment's own options to ``reproduce NAME`` (default: none)."""

    def config_from_args(self, args: argparse.Namespace) -> Any:
        """The config for parsed arguments: the default (``--quick`` aware) with every option
        :meth:`add_arguments` added and the user gave replacing its field of the same name."""
        config = self.default_config(quick=bool(getattr(args, "quick", False)))
        fields = {f.name for f in dataclasses.fields(config)}
        changes = {k: v for k, v in vars(args).items() if k in fields and v is not None}
        return dataclasses.replace(config, **changes) if changes else config

    @abc.abstractmethod
    def run(self, ctx: RunContext, config: Any) -> Mapping[str, Any]:
        """Run the experiment, write ``ctx.out/summary.json`` and figures, return the summary.

        Raise :class:`ExperimentSkipped` when there is nothing to do (data absent) and an
        :class:`activeclass.Error` for bad settings; anything else marks the stage failed.
        """

    def claims(self, summary: Mapping[str, Any]) -> list[ClaimRow]:
        """This run's :class:`ClaimRow` s for :attr:`claims_checked` from one ``summary.json``.

        Called by the page for every ``summary.json`` below the experiment's folder, so it
        must accept any mapping (missing keys give fewer rows, never an exception).
        """
        return []

    def describe(self, summary: Mapping[str, Any]) -> list[str]:
        """A few lines printed by ``reproduce NAME`` after a run (default: none)."""
        return []

    def claim(self, key: str) -> Claim:
        """The :class:`Claim` with ``key`` among :attr:`claims_checked`."""
        for c in self.claims_checked:
            if c.key == key:
                return c
        raise KeyError(f"{self.name}: no claim {key!r}")


def get_in(doc: Any, *keys: Any) -> Any:
    """``doc[k0][k1]...``, or ``None`` when a key is missing or a level is not a mapping.

    For :meth:`Experiment.claims`, which must accept a ``summary.json`` of any shape.

    >>> get_in({"a": {"b": 1}}, "a", "b"), get_in({"a": 2}, "a", "b"), get_in([], "a")
    (1, None, None)
    """
    for k in keys:
        if not isinstance(doc, Mapping) or k not in doc:
            return None
        doc = doc[k]
    return doc


def _load(target: str, origin: str) -> Experiment:
    module, _, attr = target.partition(":")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    exp = obj() if isinstance(obj, type) else obj
    if not isinstance(exp, Experiment):
        raise TypeError(f"{origin} ({target}) is not an activeclass Experiment")
    return exp


def registry(*, entry_points: bool = True) -> dict[str, Experiment | Exception]:
    """Every experiment by name: the built-in ones first, then installed entry points.

    An experiment whose module fails to import (a missing optional dependency) is listed with
    the exception instead, so the runner can report it as unavailable and go on.
    """
    found: dict[str, Experiment | Exception] = {}
    targets: list[tuple[str, str, str]] = [
        (name, target, f"built-in experiment {name!r}") for name, target in BUILTIN.items()
    ]
    if entry_points:
        for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
            if ep.name not in BUILTIN:
                targets.append((ep.name, ep.value, f"entry point {ep.name!r}"))
    for name, target, origin in targets:
        try:
            found[name] = _load(target, origin)
        except Exception as exc:  # an optional dependency missing, a broken plug-in
            found[name] = exc
    return found


def get(name: str, *, choices: Sequence[str] | None = None) -> Experiment:
    """The experiment called ``name``, or :class:`activeclass.Error` naming the known ones."""
    found = registry()
    if name not in found:
        known = ", ".join(choices or found)
        raise Error(f"experiment = {name!r}: unknown; known experiments: {known}")
    exp = found[name]
    if isinstance(exp, Exception):
        raise Error(f"experiment {name!r} is unavailable: {exp}")
    return exp


def output_dir(root: Path, exp: Experiment) -> Path:
    """``root / exp.name``, created."""
    out = Path(root) / exp.name
    out.mkdir(parents=True, exist_ok=True)
    return out
