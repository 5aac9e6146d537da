"""Run any Gymnasium-style agent (a callable from observation to action) inside the harness."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from activeclass.belief import Belief
from activeclass.policies.base import Policy, StepContext
from activeclass.problem import Problem

__all__ = ["GymPolicy"]


class GymPolicy(Policy):
    """Wrap ``agent(observation) -> action`` as a :class:`~activeclass.policies.Policy`.

    The observation is built exactly as :class:`ActiveClassificationEnv` builds it with the same
    ``observe_last`` / ``observe_taken`` flags. A decide action (index ``>= M``) stops the
    episode; the harness then takes the Bayes decision. A masked view also stops the episode
    (the environment would have charged a penalty).
    """

    def __init__(
        self,
        agent: Callable[[Any], Any],
        *,
        name: str = "gym-agent",
        observe_last: bool = False,
        observe_taken: bool = False,
    ) -> None:
        self.agent = agent
        self.name = name
        self.observe_last = observe_last
        self.observe_taken = observe_taken

    def observation(self, belief: NDArray[np.float64], ctx: StepContext, i: int) -> Any:
        """The environment's observation for episode ``i`` of the batch."""
        probs = np.clip(belief, 0.0, 1.0)
        if not (self.observe_last or self.observe_taken):
            return probs
        out: dict[str, Any] = {"belief": probs}
        if self.observe_last:
            if ctx.step == 0:
                out["last_view"], out["last_outcome"] = 0, 0
            else:
                out["last_view"] = int(ctx.views[i, -1]) + 1
                out["last_outcome"] = int(ctx.outcomes[i, -1]) + 1
        if self.observe_taken:
            out["taken"] = ctx.taken[i].astype(np.int8)
        return out

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        probs = belief.probs
        out = np.empty(ctx.n_batch, dtype=np.intp)
        for i in range(ctx.n_batch):
            a = int(self.agent(self.observation(probs[i], ctx, i)))
            ok = 0 <= a < problem.n_views and bool(ctx.available[i, a])
            out[i] = a if ok else -1
        return out
