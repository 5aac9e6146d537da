"""The one config of the real-data experiment, its command-line options and its presets.

:class:`MultiviewConfig` holds every option of a multiview run, from which data sets to the
episode caps; each field carries its command-line flag and help in its metadata, so
:func:`add_arguments` writes the same parser for ``reproduce multiview`` and for the two
presets ``benchmark multiview`` and ``benchmark turntable`` (:data:`PRESETS`: other defaults
of the same config, nothing else). Adding an option is one field here: the parsers, the
validation message and ``summary.json`` follow from it.

Two kinds of metadata bind an option to the policies without naming them in code:
``policy_kwarg = (policy, keyword)`` makes the option a keyword of that policy's spec
(``sweep_step`` is ``sweep``'s ``step``), and ``episode_cap = (family, default)`` caps the
episodes of every policy of a :attr:`~activeclass.policies.PolicySpec.family`
(``lookahead_episodes`` caps every ``lookahead-*``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from activeclass._deprecation import add_old_flag
from activeclass.errors import InvalidArgument
from activeclass.experiments.multiview import candidates as mvc
from activeclass.experiments.multiview.policies import DEFAULT_POLICIES
from activeclass.experiments.multiview.splits import SPLIT_KINDS
from activeclass.policies.registry import PolicySpec, spec

__all__ = [
    "DATASETS",
    "DEFAULT_TRAIN_SPACING",
    "PRESETS",
    "SELECT_POSES",
    "SETTINGS",
    "MultiviewConfig",
    "Preset",
    "add_arguments",
    "config_from_args",
    "preset_config",
    "preset_defaults",
]

#: Data set name -> (path under the shared data folder, training spacing in degrees).
#: COIL-20 trains every 60 degrees: at 30 degrees random views reach 0.99 at two views, so no
#: policy can show anything.
DATASETS: dict[str, tuple[str, float]] = {
    "turntable": ("marine-debris-fls/turntable-cropped", 30.0),
    "coil20": ("coil20/COIL20.mat", 60.0),
}
#: Training spacing of a manifest given with ``--manifest`` (degrees).
DEFAULT_TRAIN_SPACING = 30.0
#: Pose settings: ``known`` (hypotheses are classes) or ``unknown`` (class x pose).
SETTINGS = ("known", "unknown")
#: Pose settings of the held-out replays that choose the model (``--select-pose``): ``known``
#: whatever the run's setting, or ``run``, the run's own.
SELECT_POSES = ("known", "run")


def _names(text: str) -> tuple[str, ...]:
    return tuple(p.strip() for p in text.split(",") if p.strip())


def _settings(text: str) -> tuple[str, ...]:
    return SETTINGS if text.strip() == "both" else _names(text)


def _option(
    default: Any = None,
    *,
    help: str,
    flag: str | None = None,
    parse: Callable[[str], Any] | None = None,
    metavar: str | None = None,
    default_factory: Callable[[], Any] | None = None,
    **binding: Any,
) -> Any:
    """A config field with its command-line flag (``--field-name`` by default)."""
    meta = {"help": help, "flag": flag, "parse": parse, "metavar": metavar, **binding}
    if default_factory is not None:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class MultiviewConfig:
    """Every setting of the ``multiview`` experiment and its ``benchmark`` presets.

    The runs are every data set of ``datasets`` found under the data folder (and the
    ``manifest``, when given) times every pose setting of ``settings``; each replays the
    same policies on ``replicates`` splits. See the fields' help (``activeclass reproduce
    multiview --help``) for each option.

    Raises
    ------
    InvalidArgument
        An option out of range or naming an unknown data set, setting, candidate or policy,
        or nothing to run (no data set and no manifest).
    """

    datasets: tuple[str, ...] = _option(
        tuple(DATASETS),
        help="comma-separated data sets looked for under --data (" + ", ".join(DATASETS) + "; "
        "absent ones are noted and skipped)",
        parse=_names,
        metavar="NAMES",
    )
    manifest: str | None = _option(
        help="a manifest CSV (path,label,view_deg,...) to run as well (see 'activeclass "
        "dataset manifest')",
        metavar="FILE",
    )
    settings: tuple[str, ...] = _option(
        SETTINGS,
        help="known pose (absolute yaw views), unknown pose (class x start yaw, views relative "
        "to the first look), or both (known,unknown): one run each",
        flag="--setting",
        parse=_settings,
        metavar="known|unknown|both",
    )
    split: str = _option("sparse", help="train/test split: " + ", ".join(SPLIT_KINDS))
    train_spacing: float | None = _option(
        help="degrees between training viewpoints (= view bin width); default the data set's "
        f"({', '.join(f'{k} {v[1]:g}' for k, v in DATASETS.items())}, a manifest "
        f"{DEFAULT_TRAIN_SPACING:g})",
        parse=float,
        metavar="DEG",
    )
    episodes: int = _option(300, help="episodes per policy and replicate", parse=int)
    replicates: int = _option(
        3, help="replicate splits with the training-yaw grid shifted by spacing/R", parse=int
    )
    model: str = _option(
        "auto",
        help="auto (the model ig-adaptive does best with on held-out training instances, "
        "checked against random), logloss (best training-CV log-loss) or a candidate name",
        metavar="NAME",
    )
    select_pose: str = _option(
        "known",
        help="pose setting of the held-out training replays that choose the model (--model "
        "auto): known (every run), or run (the run's own: with unknown pose the unknown-pose "
        "planner; about 20 times the cost at 1,200 hypotheses)",
        metavar="known|run",
    )
    candidates: tuple[str, ...] = _option(
        help="comma-separated candidate models fitted and reported (any of "
        + ", ".join(mvc.CANDIDATES)
        + ")",
        parse=_names,
        metavar="NAMES",
        default_factory=mvc.default_candidates,
    )
    temper: float | None = _option(
        help="tempering exponent of soft models (default: fitted on training folds)",
        parse=float,
        old_flag="--tau",  # the old spelling; --tau is a loss threshold everywhere else
    )
    n_samples: int | None = _option(
        help="Monte Carlo samples per (view, class) of soft models (default 16 known, 8 "
        "unknown pose)",
        parse=int,
    )
    policies: tuple[str, ...] = _option(
        DEFAULT_POLICIES,
        help="comma-separated policy names (any registered name)",
        parse=_names,
        metavar="NAMES",
    )
    max_views: int | None = _option(help="views per episode (default every view)", parse=int)
    stop_at: float = _option(
        0.05,
        help="confidence stopping reported beside the fixed-k curves: each episode stops at "
        "the first view where the expected 0/1 loss (1 - max posterior) is at most LOSS, or "
        "at the view cap (--max-views)",
        parse=float,
        metavar="LOSS",
    )
    lookahead_episodes: int | None = _option(
        help="episode cap per replicate of every lookahead-* policy (default 100)",
        parse=int,
        episode_cap=("lookahead", 100),
    )
    ec2_episodes: int | None = _option(
        help="episode cap per replicate of ec2 (default none)", parse=int, episode_cap=("ec2", None)
    )
    cross_train: str = _option(
        "object", help="training-sequence prefix of the cross split", metavar="PREFIX"
    )
    sweep_step: int = _option(
        1, help="sweep rotation in view bins", parse=int, policy_kwarg=("sweep", "step")
    )
    planner_table: bool = _option(
        True,
        help="no planner-value table (random and ig-adaptive with every fitted candidate on "
        "the test episodes; the costliest report with unknown pose)",
        flag="--no-planner-table",
    )
    figures: bool = _option(True, help="no figures", flag="--no-figures")

    def __post_init__(self) -> None:
        for name in ("datasets", "settings", "candidates", "policies"):
            value = getattr(self, name)
            if isinstance(value, str) or not all(isinstance(v, str) for v in value):
                raise InvalidArgument(f"{name}: expected a sequence of names, got {value!r}")
            object.__setattr__(self, name, tuple(value))
        self._check_names()
        self._check_numbers()

    def _check_names(self) -> None:
        def among(name: str, values: tuple[str, ...], known: Any) -> None:
            bad = [v for v in values if v not in known]
            if bad or len(set(values)) != len(values):
                raise InvalidArgument(
                    f"{name}: expected distinct names from {list(known)}, got {list(values)}"
                )

        among("datasets", self.datasets, DATASETS)
        if not self.datasets and self.manifest is None:
            raise InvalidArgument("datasets: none and no manifest: nothing to run (give one)")
        among("settings", self.settings, SETTINGS)
        if not self.settings:
            raise InvalidArgument(f"settings: give at least one of {list(SETTINGS)}")
        if self.split not in SPLIT_KINDS:
            raise InvalidArgument(f"split: expected one of {list(SPLIT_KINDS)}, got {self.split!r}")
        if self.select_pose not in SELECT_POSES:
            raise InvalidArgument(
                f"select_pose: expected one of {list(SELECT_POSES)}, got {self.select_pose!r}"
            )
        among("candidates", self.candidates, mvc.CANDIDATES)
        if not self.candidates:
            raise InvalidArgument("candidates: give at least one")
        if self.model not in ("auto", "logloss") and self.model not in mvc.CANDIDATES:
            raise InvalidArgument(
                f"model: expected 'auto', 'logloss' or one of {list(mvc.CANDIDATES)}, got "
                f"{self.model!r}"
            )
        if not self.policies or len(set(self.policies)) != len(self.policies):
            raise InvalidArgument(f"policies: expected distinct names, got {list(self.policies)}")
        for name in self.policies:
            spec(name)  # an unknown name: InvalidArgument with the closest registered one

    def _check_numbers(self) -> None:
        def at_least(name: str, lo: int, *, optional: bool = False) -> None:
            v = getattr(self, name)
            if optional and v is None:
                return
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise InvalidArgument(f"{name}: must be an integer >= {lo}, got {v!r}")

        for name in ("episodes", "replicates", "sweep_step"):
            at_least(name, 1)
        for name in ("max_views", "lookahead_episodes", "ec2_episodes"):
            at_least(name, 1, optional=True)
        at_least("n_samples", 2, optional=True)
        if self.temper is not None and not (math.isfinite(self.temper) and self.temper > 0):
            raise InvalidArgument(f"temper: must be > 0, got {self.temper!r}")
        st = self.stop_at
        if isinstance(st, bool) or not isinstance(st, (int, float)) or not 0 < st < 1:
            raise InvalidArgument(f"stop_at: must be in (0, 1), got {st!r}")
        ts = self.train_spacing
        if ts is not None and not (math.isfinite(ts) and 0 < ts <= 180):
            raise InvalidArgument(f"train_spacing: must be in (0, 180] degrees, got {ts!r}")

    @classmethod
    def quick(cls) -> MultiviewConfig:
        """One replicate, 60 episodes, the three policies of the headline, no planner-value
        table."""
        return cls(
            episodes=60,
            replicates=1,
            policies=("random", "ig-first-then-random", "ig-adaptive"),
            planner_table=False,
        )

    def spacing_of(self, dataset: str) -> float:
        """The training spacing of a run on ``dataset`` (a name of :data:`DATASETS`, or
        ``"manifest"``)."""
        if self.train_spacing is not None:
            return float(self.train_spacing)
        return DATASETS[dataset][1] if dataset in DATASETS else DEFAULT_TRAIN_SPACING

    def policy_specs(self) -> tuple[PolicySpec, ...]:
        """The policies' specs, with the options bound to their keywords (``policy_kwarg``)."""
        bound: dict[str, dict[str, Any]] = {}
        for f in dataclasses.fields(self):
            if "policy_kwarg" in f.metadata:
                pol, kw = f.metadata["policy_kwarg"]
                bound.setdefault(pol, {})[kw] = getattr(self, f.name)
        out = []
        for name in self.policies:
            s = spec(name)
            out.append(s.replace(**bound[name]) if name in bound else s)
        return tuple(out)

    def episode_cap(self, policy: PolicySpec) -> int | None:
        """Episodes per replicate of ``policy`` (``None``: every planned episode), from the
        option whose ``episode_cap`` names its family."""
        for f in dataclasses.fields(self):
            if "episode_cap" in f.metadata:
                family, default = f.metadata["episode_cap"]
                if family == policy.family:
                    value = getattr(self, f.name)
                    return default if value is None else int(value)
        return None


@dataclass(frozen=True)
class Preset:
    """A ``benchmark`` command: the same config with other defaults.

    Attributes
    ----------
    help : str
        One line for ``--help``.
    fields : mapping
        Config fields the preset sets (anything the user gives overrides them).
    out : str or None
        Default output folder (``None``: ``--out`` is required).
    """

    help: str
    fields: Mapping[str, Any]
    out: str | None = None


#: The ``benchmark`` commands, by name.
PRESETS: dict[str, Preset] = {
    "multiview": Preset(
        "active classification on a multi-view image manifest (give --manifest)",
        {"datasets": (), "settings": ("known",)},
    ),
    "turntable": Preset(
        "the marine-debris sonar turntable benchmark",
        {"datasets": ("turntable",), "settings": ("known",)},
        out="results/turntable",
    ),
}


def preset_defaults(name: str | None = None, *, quick: bool = False) -> dict[str, Any]:
    """The field values a preset of :data:`PRESETS` starts from (``None``: ``reproduce
    multiview``'s, the config's own defaults), not yet validated (``benchmark multiview``
    needs a manifest)."""
    base = dataclasses.asdict(MultiviewConfig.quick() if quick else MultiviewConfig())
    return {**base, **({} if name is None else PRESETS[name].fields)}


def preset_config(
    name: str | None = None, *, quick: bool = False, **changes: Any
) -> MultiviewConfig:
    """A preset's config with ``changes``, validated once, at the end."""
    return MultiviewConfig(**{**preset_defaults(name, quick=quick), **changes})


def add_arguments(parser: argparse.ArgumentParser, defaults: Mapping[str, Any]) -> None:
    """One option per field of :class:`MultiviewConfig`; each defaults to ``None`` (not given),
    and its help shows the value in ``defaults`` (:func:`preset_defaults`)."""
    for f in dataclasses.fields(MultiviewConfig):
        md = f.metadata
        flag = md["flag"] or "--" + f.name.replace("_", "-")
        value = defaults[f.name]
        if isinstance(value, bool):
            parser.add_argument(flag, dest=f.name, action="store_const", const=not value,
                                default=None, help=md["help"])  # fmt: skip
            continue
        shown = ",".join(value) if isinstance(value, tuple) else value
        text = md["help"] if value is None else f"{md['help']} (default {shown or 'none'})"
        parser.add_argument(
            flag,
            dest=f.name,
            type=md["parse"] or str,
            default=None,
            metavar=md["metavar"],
            help=text.replace("%", "%%"),
        )
        if md.get("old_flag"):
            add_old_flag(parser, md["old_flag"], flag, dest=f.name, type=md["parse"] or str)


def config_from_args(args: argparse.Namespace, preset: str | None = None) -> MultiviewConfig:
    """The config of parsed arguments: the preset's (``--quick`` aware) default with every
    option the user gave replacing its field."""
    names = {f.name for f in dataclasses.fields(MultiviewConfig)}
    given = {k: v for k, v in vars(args).items() if k in names and v is not None}
    return preset_config(preset, quick=bool(getattr(args, "quick", False)), **given)
