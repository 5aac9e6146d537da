"""The same active-classification problem as a pomdp_py POMDP, planned with POUCT.

State = (hypothesis, views taken so far); view actions cost 0.01; after the ``k``-th view only
"declare h" actions are allowed, rewarding 1 if ``h`` is right and 0 otherwise; POUCT runs
``num_sims`` simulations per decision with horizon ``k + 1``. Our side is adaptive greedy IG for
``k`` views and then the MAP decision. Both replay the same world per episode (true hypothesis
and the outcome every view would show), so their accuracies are paired.

pomdp_py is a benchmark-only extra (``pip install 'activeclass[bench]'``), never needed by the
library. Its models draw from Python's ``random`` module, which is seeded here per episode.
"""

from __future__ import annotations

import random
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import binomtest

import activeclass as ac

__all__ = ["PomdpComparison", "compare", "wilson_interval"]


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (float(centre - half), float(centre + half))


def _build(
    problem: ac.Problem, k: int, rnd: random.Random, rollout: str = "random"
) -> tuple[Any, ...]:
    import pomdp_py

    lik = problem.likelihood
    log_lik = np.log(np.maximum(lik, 1e-300))
    m_views, n_out = lik.shape[0], lik.shape[1]

    class State(pomdp_py.State):
        def __init__(self, h: int, taken: tuple[int, ...], done: bool = False) -> None:
            self.h, self.taken, self.done = h, taken, done

        def __hash__(self) -> int:
            return hash((self.h, self.taken, self.done))

        def __eq__(self, other: object) -> bool:
            return isinstance(other, State) and (self.h, self.taken, self.done) == (
                other.h,
                other.taken,
                other.done,
            )

    class View(pomdp_py.Action):
        def __init__(self, m: int) -> None:
            self.m = m

        def __hash__(self) -> int:
            return hash(("view", self.m))

        def __eq__(self, other: object) -> bool:
            return isinstance(other, View) and other.m == self.m

    class Declare(pomdp_py.Action):
        def __init__(self, h: int) -> None:
            self.h = h

        def __hash__(self) -> int:
            return hash(("declare", self.h))

        def __eq__(self, other: object) -> bool:
            return isinstance(other, Declare) and other.h == self.h

    class Obs(pomdp_py.Observation):
        def __init__(self, o: int | None) -> None:
            self.o = o

        def __hash__(self) -> int:
            return hash(self.o)

        def __eq__(self, other: object) -> bool:
            return isinstance(other, Obs) and other.o == self.o

    views = [View(m) for m in range(m_views)]
    declares = [Declare(h) for h in range(problem.n_hypotheses)]
    none_obs = Obs(None)
    obs_by_o = [Obs(o) for o in range(n_out)]

    class Transition(pomdp_py.TransitionModel):
        def sample(self, state: State, action: Any) -> State:
            if state.done:
                return state
            if isinstance(action, View):
                return State(state.h, (*state.taken, action.m))
            return State(state.h, state.taken, True)

        def probability(self, next_state: State, state: State, action: Any) -> float:
            return 1.0 if next_state == self.sample(state, action) else 0.0

    class Observation(pomdp_py.ObservationModel):
        def probability(self, observation: Obs, next_state: State, action: Any) -> float:
            if isinstance(action, View):
                if observation.o is None:
                    return 0.0
                return float(lik[action.m, observation.o, next_state.h])
            return 1.0 if observation.o is None else 0.0

        def sample(self, next_state: State, action: Any) -> Obs:
            if isinstance(action, View):
                p = lik[action.m, :, next_state.h]
                u, acc = rnd.random(), 0.0
                for o in range(n_out):
                    acc += p[o]
                    if u < acc:
                        return obs_by_o[o]
                return obs_by_o[n_out - 1]
            return none_obs

    class Reward(pomdp_py.RewardModel):
        def sample(self, state: State, action: Any, next_state: State) -> float:
            if state.done:
                return 0.0
            if isinstance(action, View):
                return -0.01
            return 1.0 if action.h == state.h else 0.0

    class PolicyModel(pomdp_py.RolloutPolicy):
        def get_all_actions(self, state: State | None = None, history: Any = None) -> list[Any]:
            if state is not None:
                if state.done:
                    return declares  # no further effect; keeps rollouts well defined
                taken = set(state.taken)
            else:
                taken = {a.m for a, _ in (history or ()) if isinstance(a, View)}
            if len(taken) >= k:
                return declares
            return [v for v in views if v.m not in taken]

        def sample(self, state: State) -> Any:
            return rnd.choice(self.get_all_actions(state=state))

        def rollout(self, state: State, history: Any = None) -> Any:
            acts = self.get_all_actions(state=state, history=history)
            if rollout == "map" and acts is declares and not state.done:
                # declare the MAP class given the (real and simulated) history
                logp = np.log(problem.prior).copy()
                for a, o in history or ():
                    if isinstance(a, View) and o.o is not None:
                        logp += log_lik[a.m, o.o]
                return declares[int(np.argmax(logp))]
            return rnd.choice(acts)

    return State, View, Declare, Obs, Transition, Observation, Reward, PolicyModel, obs_by_o


@dataclass(frozen=True)
class PomdpComparison:
    """Accuracy and planning time per decision of POUCT and of adaptive greedy IG.

    Attributes
    ----------
    k : int
        Views taken before the decision.
    n_episodes : int
    pouct_correct, ours_correct : int
        Correct decisions over the same episodes.
    pouct_interval, ours_interval : tuple of float
        95% Wilson intervals of the accuracies.
    p_ours_worse : float
        One-sided exact McNemar p-value for "ours is less accurate than POUCT" (paired).
    pouct_s_per_decision, ours_s_per_decision : float
        Median planning time per decision.
    """

    k: int
    n_episodes: int
    num_sims: int
    rollout: str
    pouct_correct: int
    ours_correct: int
    pouct_interval: tuple[float, float]
    ours_interval: tuple[float, float]
    p_ours_worse: float
    pouct_s_per_decision: float
    ours_s_per_decision: float

    @property
    def time_ratio(self) -> float:
        """POUCT planning time per decision over ours."""
        return self.pouct_s_per_decision / self.ours_s_per_decision


def compare(
    problem: ac.Problem,
    k: int,
    *,
    n_episodes: int = 200,
    num_sims: int = 2000,
    seed: int = 0,
    rollout: str = "random",
) -> PomdpComparison:
    """Run POUCT and greedy IG on the same ``n_episodes`` worlds, ``k`` views each.

    ``rollout="random"`` takes random actions in POUCT's rollouts; ``"map"`` takes random views
    and then declares the MAP class of the rollout's history. Both planners are timed
    interleaved, at every decision of every episode (ours: one ``select`` on the episode's
    current belief, right after POUCT's decision at the same step).
    """
    import pomdp_py

    rng = np.random.default_rng(seed)
    truths = rng.choice(problem.n_hypotheses, size=n_episodes, p=problem.prior)
    worlds = np.stack(
        [
            problem.model.sample(np.arange(problem.n_views), np.full(problem.n_views, h), rng=rng)
            for h in truths
        ]
    )
    # ours: greedy IG through the harness on the replayed worlds
    df = ac.evaluate(
        problem, "ig-adaptive", max_views=k, observations=worlds, hypotheses=truths, rng=seed
    )
    ours_ok = df[df.step == k].sort_values("episode").correct.to_numpy()
    ours_views = (
        df[(df.step >= 1) & (df.step <= k)]
        .sort_values(["episode", "step"])
        .view.to_numpy()
        .reshape(n_episodes, k)
    )
    policy = ac.policies.GreedyInformationGain()
    samples: list[float] = []

    pouct_ok = np.zeros(n_episodes, dtype=bool)
    times: list[float] = []
    for e in range(n_episodes):
        rnd = random.Random(seed * 1_000_003 + e)
        random.seed(seed * 1_000_003 + e)  # POUCT's own choices use the global module
        state_cls, view_cls, _, _, trans, obsm, rew, pol, obs_by_o = _build(
            problem, k, rnd, rollout
        )
        b = problem.initial_belief()
        hist: list[tuple[int, Any]] = []
        h = int(truths[e])
        init = pomdp_py.Histogram({state_cls(i, ()): float(p) for i, p in enumerate(problem.prior)})
        agent = pomdp_py.Agent(init, pol(), trans(), obsm(), rew())
        planner = pomdp_py.POUCT(
            max_depth=k + 1,
            num_sims=num_sims,
            discount_factor=1.0,
            exploration_const=1.0,
            rollout_policy=agent.policy_model,
        )
        for _step in range(k + 1):
            t0 = time.perf_counter()
            action = planner.plan(agent)
            times.append(time.perf_counter() - t0)
            if _step < k:  # our decision at the same step of the same world, timed next
                t0 = time.perf_counter()
                policy.select(problem, b, hist)
                samples.append(time.perf_counter() - t0)
                j = int(ours_views[e, _step])
                b = ac.update(problem, b, j, worlds[e, j])
                hist.append((j, worlds[e, j]))
            if not isinstance(action, view_cls):
                pouct_ok[e] = action.h == h
                break
            obs = obs_by_o[int(worlds[e, action.m])]
            # exact Bayes over the (deterministic) successor states; pomdp_py's
            # update_histogram_belief assumes a fixed state set, and ours grows with the views
            new: dict[Any, float] = {}
            for st in agent.cur_belief:
                nxt = agent.transition_model.sample(st, action)
                w = agent.cur_belief[st] * agent.observation_model.probability(obs, nxt, action)
                if w > 0:
                    new[nxt] = new.get(nxt, 0.0) + w
            z = sum(new.values())
            agent.set_belief(pomdp_py.Histogram({st: w / z for st, w in new.items()}))
            agent.update_history(action, obs)
            planner.update(agent, action, obs)
    po, ou = int(pouct_ok.sum()), int(ours_ok.sum())
    # paired: only discordant episodes carry information (exact McNemar)
    pouct_only = int((pouct_ok & ~ours_ok).sum())
    ours_only = int((~pouct_ok & ours_ok).sum())
    disc = pouct_only + ours_only
    p = binomtest(pouct_only, disc, 0.5, alternative="greater").pvalue if disc else 1.0
    return PomdpComparison(
        k=k,
        n_episodes=n_episodes,
        num_sims=num_sims,
        rollout=rollout,
        pouct_correct=po,
        ours_correct=ou,
        pouct_interval=wilson_interval(po, n_episodes),
        ours_interval=wilson_interval(ou, n_episodes),
        p_ours_worse=float(p),
        pouct_s_per_decision=float(np.median(times)),
        ours_s_per_decision=float(np.median(samples)),
    )
