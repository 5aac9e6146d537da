"""Stopping rules: when an episode stops looking and decides.

* :class:`MaxViews` — a view budget,
* :class:`ExpectedLossBelow` — the Bayes risk is at most ``tau`` (the paper's threshold),
* :class:`Budget` — a travel-cost budget: a view is only available while its travel cost fits in
  what is left, and the episode stops when no view fits.

Rules combine with ``|`` (stop when any fires). Every episode also stops when no view is
available. The decision at the stop is :func:`activeclass.decide`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from activeclass._validation import check_int
from activeclass.errors import InvalidArgument
from activeclass.problem import Problem

__all__ = ["AnyOf", "Budget", "ExpectedLossBelow", "MaxViews", "StopRule", "as_stop"]


class StopRule:
    """Base class. ``should_stop`` is checked before every view, including the first."""

    def should_stop(
        self, problem: Problem, n_taken: NDArray[np.intp], expected_loss: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Which of ``B`` episodes stop now, shape ``(B,)``."""
        return np.zeros(n_taken.shape, dtype=bool)

    def budget(self) -> float | None:
        """The travel budget this rule imposes, if any."""
        return None

    def max_views(self) -> int | None:
        """An upper bound on the number of views, if the rule gives one."""
        return None

    def __or__(self, other: StopRule) -> AnyOf:
        if not isinstance(other, StopRule):
            return NotImplemented
        return AnyOf((self, other))


@dataclass(frozen=True)
class MaxViews(StopRule):
    """Stop after ``k`` views."""

    k: int

    def __post_init__(self) -> None:
        check_int("MaxViews: k", self.k, minimum=0)

    def should_stop(
        self, problem: Problem, n_taken: NDArray[np.intp], expected_loss: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        return np.asarray(n_taken >= self.k)

    def max_views(self) -> int | None:
        return int(self.k)


@dataclass(frozen=True)
class ExpectedLossBelow(StopRule):
    """Stop as soon as the Bayes risk of deciding is at most ``tau``."""

    tau: float

    def __post_init__(self) -> None:
        if not np.isfinite(_number("ExpectedLossBelow", "tau", self.tau)) or self.tau < 0:
            raise InvalidArgument(f"ExpectedLossBelow: tau = {self.tau!r} must be finite and >= 0")

    def should_stop(
        self, problem: Problem, n_taken: NDArray[np.intp], expected_loss: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        return np.asarray(expected_loss <= self.tau)


@dataclass(frozen=True)
class Budget(StopRule):
    """A travel-cost budget ``c``: views whose cost does not fit are unavailable."""

    c: float

    def __post_init__(self) -> None:
        if not np.isfinite(_number("Budget", "c", self.c)) or self.c < 0:
            raise InvalidArgument(f"Budget: c = {self.c!r} must be finite and >= 0")

    def budget(self) -> float | None:
        return float(self.c)


@dataclass(frozen=True)
class AnyOf(StopRule):
    """Stop when any of ``rules`` fires; the tightest budget and view bound apply."""

    rules: tuple[StopRule, ...]

    def should_stop(
        self, problem: Problem, n_taken: NDArray[np.intp], expected_loss: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        out = np.zeros(n_taken.shape, dtype=bool)
        for r in self.rules:
            out |= r.should_stop(problem, n_taken, expected_loss)
        return out

    def budget(self) -> float | None:
        b = [x for r in self.rules if (x := r.budget()) is not None]
        return min(b) if b else None

    def max_views(self) -> int | None:
        k = [x for r in self.rules if (x := r.max_views()) is not None]
        return min(k) if k else None

    def __or__(self, other: StopRule) -> AnyOf:
        if not isinstance(other, StopRule):
            return NotImplemented
        return AnyOf((*self.rules, other))


def _number(rule: str, name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidArgument(f"{rule}: {name} = {value!r} must be a number")
    return float(value)


def as_stop(stop: StopRule | None, max_views: int | None) -> StopRule:
    """Combine an explicit rule and a ``max_views`` shorthand into one rule."""
    rules: list[StopRule] = []
    if max_views is not None:
        rules.append(MaxViews(max_views))
    if stop is not None:
        if not isinstance(stop, StopRule):
            raise InvalidArgument(f"stop: expected a StopRule (MaxViews, ...), got {stop!r}")
        rules.append(stop)
    if not rules:
        raise InvalidArgument("give max_views or a stop rule (e.g. ac.stopping.MaxViews(5))")
    return rules[0] if len(rules) == 1 else AnyOf(tuple(rules))
