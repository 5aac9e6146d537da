"""The paper's view-selection score for the polyhedra experiment.

Section 5.1 ranks views by "the number of expected salient features corresponding to the true
object minus the expected number of false correspondences". Computed for the *true* class this
would need the answer before classifying, so the planning version takes the expectation over the
current belief :math:`b`:

.. math:: s_m(b) = \\sum_h b(h) \\left( \\bar c_{m,h} - \\bar f_{m,h} \\right),

with :math:`\\bar c_{m,h}` and :math:`\\bar f_{m,h}` the expected correct and false
correspondences of class :math:`h` at view :math:`m` (learned from training renders,
:class:`~activeclass.experiments.polyhedra.correspondence.ObservationFit`). ``score-nonadaptive`` ranks the
views once by :math:`s_m(\\text{prior})`; ``score-adaptive`` re-scores after every outcome;
``score-oracle`` ranks by the true class's :math:`\\bar c - \\bar f`, an upper reference that no
real planner can run.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray

from activeclass.belief import Belief
from activeclass.errors import InvalidProblem
from activeclass.policies.base import Policy, StepContext, argmax_available
from activeclass.problem import Problem

__all__ = ["CorrespondenceScore", "OracleCorrespondenceScore"]


def _check_table(name: str, table: NDArray[np.float64], problem: Problem) -> None:
    want = (problem.n_views, problem.n_hypotheses)
    if table.shape != want:
        raise InvalidProblem(f"{name} has shape {table.shape}, the problem needs {want}")


class CorrespondenceScore(Policy):
    """Greedy on expected correct minus expected false correspondences under the belief.

    Parameters
    ----------
    expected_correct : array-like of shape (n_views, n_hypotheses)
    expected_false : array-like of shape (n_views, n_hypotheses)
    adaptive : bool, default False
        ``False``: one ordering from the prior (``score-nonadaptive``); ``True``: re-score with
        the current belief at every step (``score-adaptive``).

    Examples
    --------
    >>> import activeclass as ac
    >>> problem = ac.Problem(np.full((3, 2, 2), 0.5))
    >>> pol = CorrespondenceScore([[1, 1], [5, 0], [2, 2]], [[0, 0], [0, 0], [0, 0]])
    >>> pol.reset(problem, rng=np.random.default_rng(0))
    >>> pol.select(problem, problem.initial_belief(), [])    # prior score 1, 2.5, 2
    1
    >>> pol.select(problem, problem.initial_belief(), [(1, 0)])
    2
    """

    stochastic = False

    def __init__(
        self,
        expected_correct: NDArray[np.float64] | list[list[float]],
        expected_false: NDArray[np.float64] | list[list[float]],
        *,
        adaptive: bool = False,
    ) -> None:
        self.expected_correct = np.asarray(expected_correct, dtype=float)
        self.expected_false = np.asarray(expected_false, dtype=float)
        self.adaptive = bool(adaptive)
        self.name = "score-adaptive" if adaptive else "score-nonadaptive"
        self._prior_score: NDArray[np.float64] | None = None

    @property
    def net(self) -> NDArray[np.float64]:
        """Expected correct minus expected false correspondences, shape (n_views, n_hyp)."""
        return self.expected_correct - self.expected_false

    def reset(self, problem: Problem, *, rng: np.random.Generator) -> None:
        _check_table("expected_correct", self.expected_correct, problem)
        _check_table("expected_false", self.expected_false, problem)
        self._prior_score = self.net @ problem.prior

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        if self._prior_score is None:  # used without reset: check the tables first
            self.reset(problem, rng=np.random.default_rng(0))
        if self.adaptive:
            scores = np.atleast_2d(belief.probs) @ self.net.T  # (B, M)
        else:
            prior_score = cast(NDArray[np.float64], self._prior_score)  # set by reset
            scores = np.broadcast_to(prior_score, ctx.available.shape)
        return argmax_available(scores, ctx.available)


class OracleCorrespondenceScore(Policy):
    """Views ranked by the TRUE class's expected correct minus false correspondences.

    Not a realizable planner (it is told the answer); reported as ``score-oracle``, an upper
    reference for the correspondence-count metric.

    Parameters
    ----------
    expected_correct, expected_false : array-like of shape (n_views, n_hypotheses)
    true_class : int
        Index of the hypothesis every episode run with this policy is drawn from.
    """

    stochastic = False
    name = "score-oracle"

    def __init__(
        self,
        expected_correct: NDArray[np.float64] | list[list[float]],
        expected_false: NDArray[np.float64] | list[list[float]],
        true_class: int,
    ) -> None:
        self.expected_correct = np.asarray(expected_correct, dtype=float)
        self.expected_false = np.asarray(expected_false, dtype=float)
        self.true_class = int(true_class)

    def reset(self, problem: Problem, *, rng: np.random.Generator) -> None:
        _check_table("expected_correct", self.expected_correct, problem)
        _check_table("expected_false", self.expected_false, problem)
        if not 0 <= self.true_class < problem.n_hypotheses:
            raise InvalidProblem(
                f"true_class must lie in [0, {problem.n_hypotheses}), got {self.true_class}"
            )

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        net = self.expected_correct[:, self.true_class] - self.expected_false[:, self.true_class]
        return argmax_available(np.broadcast_to(net, ctx.available.shape), ctx.available)
