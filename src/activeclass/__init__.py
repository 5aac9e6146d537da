"""activeclass: active classification after Hollinger, Mitra and Sukhatme (ISER 2010).

An autonomous vehicle must decide what an object is from several views, and it controls which
views it takes. This package holds the model (:class:`Problem`), beliefs and their Bayes update,
the objectives planners score views with, the policies, the evaluation harness, and executable
theory; experiments live in their own subpackages and are clients of this core.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # what the names are, for type checkers and IDEs; loaded lazily below
    from activeclass import policies, stopping
    from activeclass.belief import Belief, update
    from activeclass.errors import (
        ConformanceError,
        Error,
        ImpossibleObservation,
        InfeasibleTarget,
        InvalidArgument,
        InvalidProblem,
        LimitExceeded,
    )
    from activeclass.evaluation import evaluate
    from activeclass.io import load_problem, save_problem
    from activeclass.objectives import (
        decide,
        entropy,
        expected_loss,
        expected_loss_after,
        information_gain,
        version_space,
    )
    from activeclass.observation import ObservationModel, TabularModel
    from activeclass.problem import Problem
    from activeclass.simulation import Episode, simulate

__version__ = "0.1.0"

# Public name -> the module that defines it. Nothing is imported until a name is first used,
# so ``activeclass --help`` and ``import activeclass`` stay fast (numpy, scipy and pandas load
# with the first name that needs them).
_LAZY: dict[str, str] = {
    "Belief": "activeclass.belief",
    "update": "activeclass.belief",
    "ConformanceError": "activeclass.errors",
    "Error": "activeclass.errors",
    "ImpossibleObservation": "activeclass.errors",
    "InfeasibleTarget": "activeclass.errors",
    "InvalidArgument": "activeclass.errors",
    "InvalidProblem": "activeclass.errors",
    "LimitExceeded": "activeclass.errors",
    "evaluate": "activeclass.evaluation",
    "load_problem": "activeclass.io",
    "save_problem": "activeclass.io",
    "decide": "activeclass.objectives",
    "entropy": "activeclass.objectives",
    "expected_loss": "activeclass.objectives",
    "expected_loss_after": "activeclass.objectives",
    "information_gain": "activeclass.objectives",
    "version_space": "activeclass.objectives",
    "ObservationModel": "activeclass.observation",
    "TabularModel": "activeclass.observation",
    "Problem": "activeclass.problem",
    "Episode": "activeclass.simulation",
    "simulate": "activeclass.simulation",
}
# Subpackages and modules reachable as attributes (``ac.policies``, ``ac.plot``, ...).
_SUBMODULES = (
    "policies",
    "stopping",
    "plot",
    "io",
    "report",
    "theory",
    "models",
    "envs",
    "bench",
    "utils",
)

__all__ = [
    "Belief",
    "ConformanceError",
    "Episode",
    "Error",
    "ImpossibleObservation",
    "InfeasibleTarget",
    "InvalidArgument",
    "InvalidProblem",
    "LimitExceeded",
    "ObservationModel",
    "Problem",
    "TabularModel",
    "__version__",
    "decide",
    "entropy",
    "evaluate",
    "expected_loss",
    "expected_loss_after",
    "information_gain",
    "load_problem",
    "policies",
    "save_problem",
    "simulate",
    "stopping",
    "update",
    "version_space",
]


def __getattr__(name: str) -> object:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f"activeclass.{name}")
    else:
        raise AttributeError(f"module 'activeclass' has no attribute {name!r}")
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY, *_SUBMODULES})
