"""The per-path stopping target shared by the exact solvers and the exact policy evaluator.

A path (a history of (view, outcome) pairs) has *met the target* when

* its posterior Bayes risk ``min_d sum_h loss[d, h] b(h)`` is at most ``tau`` (up to
  :data:`RISK_EPS`), or
* the problem is noiseless, ``tau == 0``, and no view can shrink the version space any more: the
  version space is then the one that observing every view would leave (the paper's goal when
  the views cannot separate every hypothesis, Section 3.1).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from activeclass.errors import InvalidProblem
from activeclass.problem import Problem
from activeclass.theory.instances import is_noiseless

__all__ = ["RISK_EPS", "Target", "cost_structure"]

#: A posterior risk within this of ``tau`` counts as meeting it (rounding of Bayes updates).
RISK_EPS = 1e-9


def cost_structure(problem: Problem) -> tuple[bool, NDArray[np.float64]]:
    """``(is_matrix, per_view)``: whether costs depend on the previous view, and, if they do
    not, each view's cost."""
    travel, start = problem.travel_costs, problem.start_costs
    per_view = travel[0]
    flat = bool(np.allclose(travel, per_view[None, :]) and np.allclose(start, per_view))
    return (not flat), np.array(per_view if flat else start, dtype=np.float64)


class Target:
    """The stopping target of one problem and threshold ``tau``.

    Parameters
    ----------
    problem : Problem
        A tabular problem.
    tau : float
        Threshold on the posterior Bayes risk, ``>= 0``.
    """

    def __init__(self, problem: Problem, tau: float) -> None:
        if not problem.is_tabular:
            raise InvalidProblem("problem: the exact theory tools need a tabular likelihood")
        tau = float(tau)
        if not np.isfinite(tau) or tau < 0:
            raise InvalidProblem(f"tau = {tau!r}: must be finite and >= 0")
        self.problem = problem
        self.tau = tau
        self.lik = problem.likelihood
        self.loss_t = np.ascontiguousarray(problem.loss.T)
        self.noiseless = is_noiseless(problem)
        self.vs_mode = self.noiseless and tau == 0.0

    def risk(self, b: NDArray[np.float64]) -> NDArray[np.float64] | float:
        """Bayes risk of normalized beliefs of shape ``(N,)`` or ``(S, N)``."""
        r = (b @ self.loss_t).min(axis=-1)
        return float(r) if np.ndim(r) == 0 else r

    def informative_batch(self, b: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Views whose outcome could change each belief of ``b`` (shape ``(S, N)``): ``(S, M)``.

        A view leaves a belief unchanged under every outcome exactly when its likelihood
        columns agree on every hypothesis the belief allows.
        """
        sup = (b > 0)[:, None, None, :]
        hi = np.where(sup, self.lik[None], -np.inf).max(axis=-1)
        lo = np.where(sup, self.lik[None], np.inf).min(axis=-1)
        return (hi > lo).any(axis=-1)

    def met_batch(self, b: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each normalized belief of ``b`` (shape ``(S, N)``) meets the target: ``(S,)``."""
        ok = np.asarray(np.asarray(self.risk(b)) <= self.tau + RISK_EPS, dtype=bool)
        if self.vs_mode and not ok.all():
            rest = ~ok
            ok[rest] = ~self.informative_batch(b[rest]).any(axis=-1)
        return ok

    def describe(self) -> str:
        if self.vs_mode:
            return (
                "posterior risk 0, or the version space that observing every view would leave "
                "(noiseless, tau = 0)"
            )
        return f"posterior Bayes risk <= {self.tau:g} on every path"
