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

Where the time goes
-------------------
Inside :meth:`Experiment.run`, wrap each phase in ``with ctx.timed(CATEGORY):`` (one of
:data:`TIMING_CATEGORIES`; blocks may nest, the inner block's time is charged to the inner
category only) or report seconds measured by other means with ``ctx.timer.add(CATEGORY,
seconds)`` (inside a block they move from the block's category).
The runner prints each stage's split after it and, for ``reproduce all``, a table over the
stages; write ``timings=ctx.timer.summary()`` into ``summary.json`` to keep the split with
the numbers. A stage that times nothing is shown as "not recorded", never as all "other".
"""

from __future__ import annotations

import abc
import argparse
import contextlib
import dataclasses
import importlib
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, ClassVar

from activeclass.errors import Error, InvalidArgument

__all__ = [
    "BUILTIN",
    "ENTRY_POINT_GROUP",
    "TIMING_CATEGORIES",
    "Claim",
    "ClaimRow",
    "Experiment",
    "ExperimentSkipped",
    "RunContext",
    "StageTimer",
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


#: What a stage's wall time is split into: choosing views (policies, exact solvers, the
#: ``evaluate`` replays), producing the data the planners see (rendering, simulation, feature
#: extraction and matching, model fitting), drawing figures, and everything else (the rest of
#: the wall time is charged to ``"other"`` as well).
TIMING_CATEGORIES: tuple[str, ...] = ("planning", "rendering_and_features", "figures", "other")


class StageTimer:
    """Where one stage's wall time goes: seconds per category of :data:`TIMING_CATEGORIES`.

    The clock starts when the timer is made. Time inside :meth:`timed` blocks is charged to
    their category, exclusively (a nested block's time goes to the nested category only);
    :meth:`summary` charges the untimed rest of the wall time to ``"other"``.

    Parameters
    ----------
    clock : callable, default time.perf_counter
        Seconds as a float (a fake clock in tests).

    Examples
    --------
    >>> ticks = iter([0.0, 1.0, 3.0, 4.0, 4.5, 6.0])
    >>> timer = StageTimer(clock=lambda: next(ticks))
    >>> with timer.timed("planning"):  # 1.0 .. 4.5, of which 3.0 .. 4.0 drawing
    ...     with timer.timed("figures"):
    ...         pass
    >>> timer.add("rendering_and_features", 0.5)
    >>> s = timer.summary()  # at 6.0
    >>> s["total_s"], s["planning_s"], s["figures_s"], s["rendering_and_features_s"], s["other_s"]
    (6.0, 2.5, 1.0, 0.5, 2.0)
    """

    def __init__(self, *, clock: Callable[[], float] = time.perf_counter) -> None:
        self._clock = clock
        self._start = clock()
        self._mark = self._start
        self._stack: list[str] = []
        self._seconds = dict.fromkeys(TIMING_CATEGORIES, 0.0)
        self._parts: dict[str, float] = {}
        self._recorded = False

    @staticmethod
    def _check(category: str) -> None:
        if category not in TIMING_CATEGORIES:
            raise InvalidArgument(f"category = {category!r}: expected one of {TIMING_CATEGORIES}")

    def _charge(self, now: float) -> None:
        if self._stack:
            self._seconds[self._stack[-1]] += now - self._mark
        self._mark = now

    @contextlib.contextmanager
    def timed(self, category: str, part: str | None = None) -> Iterator[None]:
        """Charge the time spent in the ``with`` block to ``category``.

        Parameters
        ----------
        category : str
            One of :data:`TIMING_CATEGORIES`.
        part : str, optional
            Also record the block's whole time (nested blocks included) under ``part`` in
            :meth:`summary`'s ``"parts"`` (summed when a part is timed again).

        Raises
        ------
        InvalidArgument
            ``category`` is not one of :data:`TIMING_CATEGORIES`.
        """
        self._check(category)
        t0 = self._clock()
        self._charge(t0)
        self._stack.append(category)
        self._recorded = True
        try:
            yield
        finally:
            now = self._clock()
            self._charge(now)
            self._stack.pop()
            if part is not None:
                self._parts[part] = self._parts.get(part, 0.0) + (now - t0)

    def add(self, category: str, seconds: float, part: str | None = None) -> None:
        """Charge ``seconds`` measured by other means to ``category`` (and to ``part``, as in
        :meth:`timed`).

        Outside every block the seconds are added (they come out of the untimed rest,
        ``other``). Inside a :meth:`timed` block they are seconds spent in that block, moved
        from its category to ``category``: a stage that times its own inner loops can report
        them without nesting blocks, and the categories still sum to the wall time.

        Raises
        ------
        InvalidArgument
            An unknown ``category``, or ``seconds`` negative or not finite.
        """
        self._check(category)
        value = float(seconds)
        if not 0.0 <= value < float("inf"):
            raise InvalidArgument(f"seconds = {seconds!r}: expected a finite number >= 0")
        self._seconds[category] += value
        if self._stack:  # measured inside the open block: not the block's own time
            self._seconds[self._stack[-1]] -= value
        if part is not None:
            self._parts[part] = self._parts.get(part, 0.0) + value
        self._recorded = True

    @property
    def recorded(self) -> bool:
        """Whether anything was timed or added."""
        return self._recorded

    def elapsed(self) -> float:
        """Seconds since the timer was made."""
        return self._clock() - self._start

    def summary(self, wall_s: float | None = None, *, digits: int = 3) -> dict[str, Any]:
        """The split: ``total_s``, one ``<category>_s`` per category, and ``parts`` if any.

        Parameters
        ----------
        wall_s : float, optional
            The stage's wall time (default :meth:`elapsed`); what no block covered is added to
            ``other_s``, so the categories sum to it (up to rounding) unless added seconds
            exceed it.
        digits : int, default 3
            Rounding of every number.

        Returns
        -------
        dict
            ``{"total_s", "planning_s", "rendering_and_features_s", "figures_s", "other_s"}``
            and ``"parts": {name_s: seconds}`` when a part was named.
        """
        now = self._clock()
        seconds = dict(self._seconds)
        if self._stack:  # a block still open: charge it up to now
            seconds[self._stack[-1]] += now - self._mark
        total = now - self._start if wall_s is None else float(wall_s)
        timed = sum(v for k, v in seconds.items() if k != "other")
        seconds["other"] += max(total - timed - seconds["other"], 0.0)
        out: dict[str, Any] = {"total_s": round(total, digits)}
        out.update({f"{k}_s": round(v, digits) for k, v in seconds.items()})
        if self._parts:
            out["parts"] = {f"{k}_s": round(v, digits) for k, v in self._parts.items()}
        return out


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
    timer : StageTimer
        Where the stage records its time (:meth:`timed`); the runner reads it after
        :meth:`Experiment.run` returns. A fresh timer by default.
    """

    out: Path
    seed: int = 0
    quick: bool = False
    data_dir: Path | None = None
    progress: bool = True
    cache_dir: Path | None = None
    timer: StageTimer = field(default_factory=StageTimer, compare=False, repr=False)

    def timed(
        self, category: str, part: str | None = None
    ) -> contextlib.AbstractContextManager[None]:
        """``with ctx.timed("planning"):`` charges the block to a category, see
        :meth:`StageTimer.timed`."""
        return self.timer.timed(category, part)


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
