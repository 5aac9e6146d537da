"""Receding-horizon path planning under a travel-cost horizon (``path-rh``), the paper's
"cost horizon": plan a path of views whose travel cost is at most ``horizon_cost`` and that
greedily maximizes the information gain of the path's set, take its first view, observe,
re-plan.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from activeclass._validation import check_int
from activeclass.belief import Belief
from activeclass.errors import InvalidArgument
from activeclass.objectives import information_gain
from activeclass.policies.base import TIE_TOL, Policy, StepContext, history_seed
from activeclass.problem import Problem
from activeclass.setfunctions import SetGain

__all__ = ["PathRecedingHorizon"]


class PathRecedingHorizon(Policy):
    """Greedy informative path within a cost horizon, re-planned after every view.

    For each affordable first view ``j`` (travel from the current view at most
    ``horizon_cost``), the path is completed greedily: repeatedly append the view of largest
    marginal set gain ``I(H; O_v | O_path, b)`` among those reachable from the path's end within
    the remaining horizon. The first view of the path with the largest set gain is taken; among
    paths of equal gain, the first view with the largest one-step gain (then the lowest index). If no view is within the horizon, the nearest available view is taken.

    Parameters
    ----------
    horizon_cost : float
        Travel-cost horizon of the planned path (in the problem's cost units, including the
        move to the first view).
    max_path_len : int, optional
        Most views on a planned path (default: the number of views). With revisits and a free
        repeated look (a zero diagonal in the travel costs) the horizon alone would not bound it.
    max_tuples, n_samples : int
        Exact/Monte Carlo switch of the set objective (small defaults keep re-planning cheap).
    seed : int, default 0
        Seed of the Monte Carlo estimate, combined with the episode's history by
        :func:`~activeclass.policies.history_seed`: the policy stays deterministic (the same
        history gives the same choice, in the harness and through :meth:`select`), and every
        candidate path of a step is scored on the same draws.

    The horizon is the only budget the planned path respects; a
    :class:`~activeclass.stopping.Budget` restricts the view actually taken.
    """

    def __init__(
        self,
        horizon_cost: float = 3.0,
        *,
        max_path_len: int | None = None,
        max_tuples: int = 512,
        n_samples: int = 256,
        seed: int = 0,
        name: str = "path-rh",
    ) -> None:
        if isinstance(horizon_cost, bool) or not isinstance(horizon_cost, (int, float, np.number)):
            raise InvalidArgument(f"horizon_cost = {horizon_cost!r}: must be a finite number >= 0")
        if not np.isfinite(horizon_cost) or horizon_cost < 0:
            raise InvalidArgument(f"horizon_cost = {horizon_cost!r}: must be finite and >= 0")
        if max_path_len is not None:
            check_int("max_path_len", max_path_len, minimum=1)
        self.max_path_len = max_path_len
        self.horizon_cost = float(horizon_cost)
        self.max_tuples = max_tuples
        self.n_samples = n_samples
        self.seed = check_int("seed", seed)
        self.name = name

    def _path_value(
        self,
        problem: Problem,
        b: NDArray[np.float64],
        first: int,
        budget: float,
        avail: NDArray[np.bool_],
        seed: np.random.SeedSequence,
    ) -> float:
        sg = SetGain(
            problem,
            b,
            max_tuples=self.max_tuples,
            n_samples=self.n_samples,
            rng=np.random.default_rng(seed),
        )
        sg.add(first)
        pool = avail.copy()
        if not problem.allow_revisit:
            pool[first] = False
        last = first
        travel = problem.travel_costs
        max_len = self.max_path_len or problem.n_views
        while len(sg.views) < max_len:
            reach = pool & (travel[last] <= budget)
            cand = np.flatnonzero(reach)
            if cand.size == 0:
                break
            g = sg.gains(cand)
            best = g.max()
            if best <= 0:
                break
            v = int(cand[np.argmax(g >= best - TIE_TOL * max(1.0, best))])
            budget -= travel[last, v]
            sg.add(v)
            if not problem.allow_revisit:
                pool[v] = False
            last = v
        return sg.value

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        probs = belief.probs
        out = np.full(ctx.n_batch, -1, dtype=np.intp)
        for i in range(ctx.n_batch):
            avail = ctx.available[i]
            if not avail.any():
                continue
            cur = int(ctx.current[i])
            step = problem.start_costs if cur < 0 else problem.travel_costs[cur]
            firsts = np.flatnonzero(avail & (step <= self.horizon_cost))
            if firsts.size == 0:
                cand = np.flatnonzero(avail)
                out[i] = int(cand[np.argmin(step[cand])])
                continue
            # seeded from the policy's seed and this episode's history (never ctx.u: the
            # policy is deterministic), so batched, regrouped and single choices agree
            seed = history_seed(self.seed, ctx, i)
            vals = np.array(
                [
                    self._path_value(
                        problem, probs[i], int(j), self.horizon_cost - step[j], avail, seed
                    )
                    for j in firsts
                ]
            )
            best = vals.max()
            tied = firsts[vals >= best - TIE_TOL * max(1.0, best)]
            if tied.size > 1:
                ig = information_gain(problem, probs[i])[tied]
                tied = tied[ig >= ig.max() - TIE_TOL * max(1.0, ig.max())]
            out[i] = int(tied[0])
        return out
