"""activeclass: active classification after Hollinger, Mitra and Sukhatme (ISER 2010).

An autonomous vehicle must decide what an object is from several views, and it controls which
views it takes. This package holds the model (:class:`Problem`), beliefs and their Bayes update,
the objectives planners score views with, the policies, the evaluation harness, and executable
theory; experiments live in their own subpackages and are clients of this core.
"""

from __future__ import annotations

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
    # Modules with optional dependencies (plot -> matplotlib) load on first access only.
    if name in ("plot", "io", "report", "theory", "models", "envs", "bench", "utils"):
        import importlib

        return importlib.import_module(f"activeclass.{name}")
    raise AttributeError(f"module 'activeclass' has no attribute {name!r}")
