"""Greedy policies: information gain (adaptive and offline), Bayes-risk reduction, cost-aware."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from activeclass.belief import Belief
from activeclass.errors import InvalidArgument
from activeclass.objectives import (
    TARGETS,
    class_gain_reason,
    expected_loss_after,
    information_gain,
    target_is_class,
)
from activeclass.policies.base import Policy, StepContext, argmax_available
from activeclass.policies.basic import OrderedPolicy
from activeclass.problem import Problem

if TYPE_CHECKING:
    from activeclass.setfunctions import GreedyResult

__all__ = ["CostAware", "GreedyExpectedLoss", "GreedyInformationGain"]


class GreedyInformationGain(Policy):
    """Greedy information gain (``ig-adaptive`` / ``ig-nonadaptive``; about every hypothesis,
    ``ig-adaptive-joint`` / ``ig-nonadaptive-joint``).

    On a problem with classes (``Problem(..., classes=...)``) the gain is about the class,
    ``I(C; O_m | b)``, by default: a view that only pins down a nuisance (the pose) is worth
    nothing. ``target="hypothesis"`` (the ``-joint`` names) keeps the joint ``I(H; O_m | b)``
    over every hypothesis. On a problem without classes the two are the same policy.

    Parameters
    ----------
    adaptive : bool, default True
        ``True``: re-plan after every outcome, taking the view of largest one-step information
        gain ``I(H; O_m | b)`` under the current belief (receding horizon, one-step lookahead).
        ``False``: an ordering computed once, offline, from the prior, by greedy maximization of
        the set objective ``I(H; O_A)`` with lazy (Minoux) evaluation; exact over joint outcomes
        while they are few, a seeded Monte Carlo estimate otherwise (see
        :mod:`activeclass.setfunctions`). For conditionally independent outcomes the set
        objective is monotone submodular, so the greedy set is within ``1 - 1/e`` of the best set
        of its size.
    horizon : int, optional
        Length of the offline ordering with revisits allowed (default: the number of views).
    max_tuples, n_samples : int
        Exact/Monte Carlo switch of the offline set objective.
    target : {"class", "hypothesis"} or None, default None
        What the gain is about (:data:`activeclass.objectives.TARGETS`); None: the class when
        the problem has classes.
    """

    def __init__(
        self,
        adaptive: bool = True,
        *,
        horizon: int | None = None,
        max_tuples: int = 4096,
        n_samples: int = 2048,
        target: str | None = None,
        name: str | None = None,
    ) -> None:
        if target is not None and target not in TARGETS:
            raise InvalidArgument(
                f"target = {target!r}: expected one of {list(TARGETS)} or None (the class when "
                "the problem has classes)"
            )
        self.adaptive = bool(adaptive)
        self.horizon = horizon
        self.max_tuples = max_tuples
        self.n_samples = n_samples
        self.target = target
        base = "ig-adaptive" if self.adaptive else "ig-nonadaptive"
        self.name = name or (base + "-joint" if target == "hypothesis" else base)
        self.order: NDArray[np.intp] | None = None
        self._plan: tuple[object, tuple[object, ...], GreedyResult] | None = None

    def supports(self, problem: Problem) -> str | None:
        """Every problem, except a grouped one whose model cannot give the gain about the
        class (no ``class_information_gain`` and no table): then the ``-joint`` policy runs."""
        if not target_is_class(problem, self.target):
            return None
        reason = class_gain_reason(problem)
        return None if reason is None else f"{self.name}: {reason} (use {self.name}-joint)"

    def reset(self, problem: Problem, *, rng: np.random.Generator) -> None:
        if self.adaptive:
            return
        from activeclass.setfunctions import greedy_order

        k = self.horizon if problem.allow_revisit and self.horizon else problem.n_views
        # The ordering depends on the model, the prior, revisits, k and the generator's state
        # only (not on travel or start costs): problems that share them -- one per start view
        # in a benchmark -- reuse the last plan, which is what computing it afresh would give.
        key = (
            problem.prior.tobytes(),
            problem.allow_revisit,
            k,
            self.max_tuples,
            self.n_samples,
            repr(rng.bit_generator.state),
            target_is_class(problem, self.target),
            None if problem.classes is None else problem.classes.tobytes(),
        )
        cached = self._plan
        if cached is not None and cached[0] is problem.model and cached[1] == key:
            res = cached[2]
        else:
            res = greedy_order(
                problem,
                k,
                lazy=True,
                max_tuples=self.max_tuples,
                n_samples=self.n_samples,
                rng=rng,
                target=self.target,
            )
            self._plan = (problem.model, key, res)
        OrderedPolicy._set_order(self, problem, np.array(res.order, dtype=np.intp))  # type: ignore[arg-type]
        self.result = res

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        if self.adaptive:
            ig = (
                information_gain(problem, belief)
                if self.target is None
                else information_gain(problem, belief, target=self.target)
            )
            return argmax_available(ig, ctx.available)
        # the offline (multi)set order, followed like any fixed order
        return OrderedPolicy.select_batch(self, problem, belief, ctx)  # type: ignore[arg-type]


class GreedyExpectedLoss(Policy):
    """One step of Bayes-risk reduction: the view minimizing ``expected_loss_after`` (``expected-loss``)."""

    name = "expected-loss"

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        return argmax_available(-expected_loss_after(problem, belief), ctx.available)


class CostAware(Policy):
    """Information gain per unit of travel (``cost-aware``).

    Takes the view maximizing ``I(H; O_m | b) / (d(current, m) + epsilon)``, so a vehicle does not
    cross the hull for a marginally better view. ``epsilon`` is the cost of a look itself: it keeps
    a zero-cost move finite and stops a free revisit of the current view from looking infinitely
    attractive (with a tiny epsilon, a vehicle allowed to look again for free would never move).

    Parameters
    ----------
    epsilon : float, optional
        Added to every travel cost (in the problem's cost units). Default: the cheapest positive
        move of the problem (1 with unit costs, which then leaves the IG ranking unchanged).
    """

    def __init__(self, epsilon: float | None = None, *, name: str = "cost-aware") -> None:
        if epsilon is not None:
            if isinstance(epsilon, bool) or not isinstance(epsilon, (int, float, np.number)):
                raise InvalidArgument(f"epsilon = {epsilon!r}: must be a positive finite number")
            if not np.isfinite(epsilon) or epsilon <= 0:
                raise InvalidArgument(f"epsilon = {epsilon!r}: must be a positive finite number")
        self.epsilon = None if epsilon is None else float(epsilon)
        self.name = name
        self._eps = 1.0

    def reset(self, problem: Problem, *, rng: np.random.Generator) -> None:
        if self.epsilon is not None:
            self._eps = self.epsilon
            return
        costs = np.concatenate([problem.travel_costs.ravel(), problem.start_costs])
        positive = costs[costs > 0]
        self._eps = float(positive.min()) if positive.size else 1.0

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        ig = information_gain(problem, belief)
        cur = ctx.current
        costs = problem.step_costs_from(cur)
        return argmax_available(ig / (costs + self._eps), ctx.available)
