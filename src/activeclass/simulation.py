"""Running episodes: a policy chooses views, the world answers, the belief follows.

One engine, :func:`run_episodes`, runs ``B`` episodes at once as array operations; the public
:func:`simulate` runs one episode through the same engine, so the batched harness and a loop of
``simulate`` calls give identical results for the same streams.

Randomness. An episode's generator is split with ``rng.spawn`` into a policy stream (one
uniform number per step, ``StepContext.u``), an outcome stream and, for :func:`simulate` with
``reset=True``, a reset stream. Without
revisits the outcome stream draws one *realization* of the world up front, the outcome every
view would show (``model.sample`` at every view), and an episode reads from it; replaying
recorded data is the same thing with the realization given. So two policies run on the same
episode seed see the same world (common random numbers), whatever order they take views in.
With revisits the realization holds one independent outcome per (look, view).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._deprecation import UNSET, deprecated, renamed
from activeclass._usercode import (
    checked_log_likelihood,
    checked_outcomes,
    checked_views,
    raise_from_user,
    reset_policy,
)
from activeclass._validation import as_index_array
from activeclass.belief import Belief, logsumexp
from activeclass.errors import (
    ConformanceError,
    ImpossibleObservation,
    InvalidArgument,
    InvalidProblem,
    echo,
)
from activeclass.objectives import bayes_risks
from activeclass.observation import neg_xlogx as entr
from activeclass.policies import Policy, StepContext, make
from activeclass.problem import Problem
from activeclass.stopping import StopRule, as_stop

__all__ = ["BatchRecord", "Episode", "draw_realization", "run_episodes", "simulate", "step_bound"]

# Travel-budget comparisons tolerate this much rounding.
_BUDGET_EPS = 1e-9


@dataclass(frozen=True, eq=False)
class Episode:
    """The record of one episode (``T`` views taken).

    Attributes
    ----------
    policy : str
    hypothesis : int
        The true hypothesis.
    views : int ndarray of shape (T,)
    outcomes : ndarray of shape (T, ...)
    beliefs : float ndarray of shape (T + 1, N)
        Probabilities before any view and after each.
    decisions, expected_losses, entropies, costs : ndarrays of shape (T + 1,)
        Bayes decision, Bayes risk, entropy (nats) and cumulative travel cost at each step.
    decision : int
        The decision at the stop (``decisions[-1]``).
    correct : bool
        Whether the decision is a best decision for the true hypothesis.
    loss : float
        The realized loss ``loss[decision, hypothesis]``.
    """

    policy: str
    hypothesis: int
    views: NDArray[np.intp]
    outcomes: NDArray[Any]
    beliefs: NDArray[np.float64]
    decisions: NDArray[np.intp]
    expected_losses: NDArray[np.float64]
    entropies: NDArray[np.float64]
    costs: NDArray[np.float64]
    decision: int
    correct: bool
    loss: float

    @property
    def n_taken(self) -> int:
        """Number of views taken (``n_views`` is only ever the views a problem has)."""
        return int(self.views.size)

    @property
    def n_views(self) -> int:
        """Deprecated spelling of :attr:`n_taken` (a :class:`FutureWarning`; removed in 0.3)."""
        deprecated("Episode.n_views", "Episode.n_taken")
        return self.n_taken


@dataclass(frozen=True, eq=False)
class BatchRecord:
    """Step-major arrays of ``B`` episodes run together; row ``t`` is the state after ``t`` views.

    ``reached[t, b]`` says whether episode ``b`` took at least ``t`` views (rows of a stopped
    episode past its stop are meaningless). Shapes are ``(T + 1, B)`` except ``beliefs``
    ``(T + 1, B, N)`` and ``outcomes`` ``(T + 1, B, ...)``; ``views[0]`` and ``outcomes[0]`` are
    placeholders (``-1``).
    """

    reached: NDArray[np.bool_]
    views: NDArray[np.intp]
    outcomes: NDArray[Any]
    beliefs: NDArray[np.float64]
    decisions: NDArray[np.intp]
    expected_losses: NDArray[np.float64]
    entropies: NDArray[np.float64]
    costs: NDArray[np.float64]
    metrics: dict[str, NDArray[np.float64]]

    @property
    def n_steps(self) -> NDArray[np.intp]:
        """Views taken by each episode, shape ``(B,)``."""
        return (self.reached.sum(axis=0) - 1).astype(np.intp)


def step_bound(problem: Problem, stop: StopRule) -> int:
    """The most views any episode can take under ``stop``."""
    k = stop.max_views()
    if problem.allow_revisit:
        if k is None:
            raise InvalidProblem(
                "with allow_revisit=True an episode could look forever: give max_views or "
                "ac.stopping.MaxViews(k) as part of the stopping rule"
            )
        return int(k)
    return problem.n_views if k is None else min(int(k), problem.n_views)


def draw_realization(
    problem: Problem, hypothesis: int, n_steps: int, *, rng: np.random.Generator
) -> NDArray[Any]:
    """What every view would show in one episode: shape ``(M, ...)``, or ``(n_steps, M, ...)``
    with revisits (one independent outcome per look)."""
    return _realization(problem, hypothesis, n_steps, rng=rng, episode=None)


def _realization(
    problem: Problem, hypothesis: int, n_steps: int, *, rng: np.random.Generator, episode: Any
) -> NDArray[Any]:
    """:func:`draw_realization`; a failing ``model.sample`` is named with ``episode``."""
    m = problem.n_views
    looks = max(n_steps, 1) if problem.allow_revisit else 1
    views = np.tile(np.arange(m, dtype=np.intp), looks)
    model = problem.model
    try:
        out = model.sample(views, np.full(views.size, hypothesis, dtype=np.intp), rng=rng)
    except Exception as exc:
        raise_from_user(exc, f"model {type(model).__name__}", "sample", episode)
    out = np.asarray(out)
    if out.shape[:1] != (views.size,):
        raise ConformanceError(
            "sample shape",
            f"model {type(model).__name__}: sample of {views.size} views returned shape "
            f"{out.shape}, expected ({views.size}, ...): one outcome per view",
            {"model": type(model).__name__, "shape": out.shape},
        )
    if problem.allow_revisit:
        return out.reshape(looks, m, *out.shape[1:])
    return out


def run_episodes(
    problem: Problem,
    policy: Policy,
    hypotheses: NDArray[np.intp],
    realizations: NDArray[Any],
    policy_u: NDArray[np.float64],
    stop: StopRule,
    *,
    metrics: Mapping[str, NDArray[np.float64]] | None = None,
    keep_beliefs: bool = False,
    episodes: NDArray[np.intp] | None = None,
) -> BatchRecord:
    """Run ``B`` episodes of an already-reset ``policy`` in lock step.

    Parameters
    ----------
    hypotheses : int ndarray of shape (B,)
        True hypothesis of each episode.
    realizations : ndarray of shape (B, M, ...) or, with revisits, (B, T, M, ...)
        The outcome each view (each look at a view) shows in each episode.
    policy_u : float ndarray of shape (B, T)
        The policy's uniform number per episode and step.
    metrics : mapping of name -> float ndarray of shape (B, M)
        Per-episode, per-view values; the record holds their cumulative sum over the distinct
        views taken (a repeated look at a view adds nothing).
    keep_beliefs : bool
        Keep every belief (memory ``(T + 1) * B * N``); off in the harness.
    episodes : int ndarray of shape (B,), optional
        The episode number of each row, for error messages (default ``0 .. B-1``).

    Raises
    ------
    UserCodeError
        The policy's ``select_batch`` or the model's ``log_likelihood`` raised (chained).
    ConformanceError
        The policy returned something other than one available integer view per episode (or
        ``-1`` without ``may_stop``), or the model a log-likelihood of the wrong shape or NaN.
    """
    b, m, n = hypotheses.size, problem.n_views, problem.n_hypotheses
    t_max = policy_u.shape[1]
    revisit = problem.allow_revisit
    oshape = realizations.shape[(3 if revisit else 2) :]
    budget = stop.budget()
    model = problem.model

    lp = np.broadcast_to(problem.log_prior, (b, n)).copy()
    taken = np.zeros((b, m), dtype=bool)
    looks = np.zeros((b, m), dtype=np.intp)
    current = np.full(b, -1, dtype=np.intp)
    cost = np.zeros(b)
    n_taken = np.zeros(b, dtype=np.intp)
    active = np.ones(b, dtype=bool)

    reached = np.zeros((t_max + 1, b), dtype=bool)
    views = np.full((t_max + 1, b), -1, dtype=np.intp)
    outcomes = np.full((t_max + 1, b, *oshape), -1, dtype=realizations.dtype)
    decisions = np.zeros((t_max + 1, b), dtype=np.intp)
    el = np.zeros((t_max + 1, b))
    ent = np.zeros((t_max + 1, b))
    costs = np.zeros((t_max + 1, b))
    beliefs = np.zeros((t_max + 1, b, n)) if keep_beliefs else np.zeros((0, b, n))
    met_vals = {k: np.asarray(v, dtype=np.float64) for k, v in (metrics or {}).items()}
    met_cum = {k: np.zeros(b) for k in met_vals}
    met_rec = {k: np.zeros((t_max + 1, b)) for k in met_vals}
    hist_views = np.zeros((b, t_max), dtype=np.intp)
    hist_out = np.zeros((b, t_max, *oshape), dtype=realizations.dtype)
    ep_ids = np.arange(b, dtype=np.intp) if episodes is None else np.asarray(episodes, np.intp)

    for t in range(t_max + 1):
        idx = np.flatnonzero(active)
        probs = np.exp(lp[idx])
        risks = bayes_risks(problem, probs)
        reached[t, idx] = True
        decisions[t, idx] = risks.argmin(axis=1)
        el[t, idx] = risks.min(axis=1)
        ent[t, idx] = entr(probs).sum(axis=1)
        costs[t, idx] = cost[idx]
        if keep_beliefs:
            beliefs[t, idx] = probs
        for k in met_vals:
            met_rec[k][t, idx] = met_cum[k][idx]
        if t == t_max:
            break
        stopping = stop.should_stop(problem, n_taken[idx], el[t, idx])
        avail = np.ones((idx.size, m), dtype=bool) if revisit else ~taken[idx]
        remaining = None
        if budget is not None:
            cur = current[idx]
            step_c = problem.step_costs_from(cur)
            remaining = budget - cost[idx]
            avail &= step_c <= remaining[:, None] + _BUDGET_EPS
        stopping |= ~avail.any(axis=1)
        go = ~stopping
        active[idx[stopping]] = False
        idx, avail = idx[go], avail[go]
        if idx.size == 0:
            break
        ctx = StepContext(
            available=avail,
            current=current[idx],
            step=t,
            taken=taken[idx],
            cost=cost[idx],
            u=policy_u[idx, t],
            views=hist_views[idx, :t],
            outcomes=hist_out[idx, :t],
            budget=None if remaining is None else remaining[go],
        )
        try:
            raw = policy.select_batch(problem, Belief.from_normalized(lp[idx]), ctx)
        except Exception as exc:
            raise_from_user(exc, f"policy {policy.name!r}", "select_batch", ep_ids[idx], t)
        chosen = checked_views(policy, raw, avail, ep_ids[idx], t)
        quit_ = chosen < 0
        if quit_.any():
            active[idx[quit_]] = False
            keep = ~quit_
            idx, chosen = idx[keep], chosen[keep]
            if idx.size == 0:
                break
        if revisit:
            o = realizations[idx, looks[idx, chosen], chosen]
        else:
            o = realizations[idx, chosen]
        ll = checked_log_likelihood(model, chosen, o, ep_ids[idx], t)
        new = lp[idx] + ll
        norm = logsumexp(new)
        if not np.isfinite(norm).all():
            j = int(np.argmax(~np.isfinite(norm)))
            if np.isnan(ll[j]).any() or np.isposinf(ll[j]).any():
                raise ConformanceError(
                    "log_likelihood values",
                    f"model {type(model).__name__}: log_likelihood of outcome {echo(o[j])} at "
                    f"view {int(chosen[j])} (episode {int(ep_ids[idx[j]])}, step {t}) holds NaN "
                    "or +inf; log-likelihoods are finite or -inf (probability 0)",
                    {"model": type(model).__name__, "episode": int(ep_ids[idx[j]]), "step": t},
                )
            raise ImpossibleObservation(
                f"episode {int(ep_ids[idx[j]])}: outcome {echo(o[j])} at view {int(chosen[j])} "
                f"(step {t}) has "
                "probability 0 under every hypothesis still possible (replayed observations must "
                "be possible under the model: smooth the likelihood; sampled ones come from a "
                "true hypothesis the prior rules out)"
            )
        lp[idx] = new - norm[:, None]
        cost[idx] += np.where(
            current[idx] < 0,
            problem.start_costs[chosen],
            problem.travel_costs[np.maximum(current[idx], 0), chosen],
        )
        current[idx] = chosen
        taken[idx, chosen] = True
        looks[idx, chosen] += 1
        n_taken[idx] += 1
        hist_views[idx, t] = chosen
        hist_out[idx, t] = o
        views[t + 1, idx] = chosen
        outcomes[t + 1, idx] = o
        first_look = looks[idx, chosen] == 1  # a view's metric value counts once
        for k, vals in met_vals.items():
            met_cum[k][idx] += np.where(first_look, vals[idx, chosen], 0.0)

    return BatchRecord(
        reached=reached,
        views=views,
        outcomes=outcomes,
        beliefs=beliefs,
        decisions=decisions,
        expected_losses=el,
        entropies=ent,
        costs=costs,
        metrics=met_rec,
    )


def _episode_streams(rng: np.random.Generator) -> tuple[np.random.Generator, np.random.Generator]:
    """The policy and outcome streams of an episode: its generator's first two spawned children.

    The reset stream, when :func:`simulate` needs one, is the third child (a later
    ``rng.spawn(1)`` gives the same child as the third of ``rng.spawn(3)``).
    """
    policy_rng, outcome_rng = rng.spawn(2)
    return policy_rng, outcome_rng


def correct_decisions(
    problem: Problem, decisions: NDArray[np.intp], hypotheses: NDArray[np.intp]
) -> NDArray[np.bool_]:
    """Whether each decision is a best decision for its true hypothesis."""
    if problem.has_default_loss:  # implicit 0/1 loss: only the true class is right
        return np.asarray(decisions) == problem.class_of(hypotheses)
    loss = problem.loss
    return loss[decisions, hypotheses] <= loss[:, hypotheses].min(axis=0) + 1e-12


def simulate(
    problem: Problem,
    policy: str | Policy,
    *,
    hypothesis: int,
    stop: StopRule | None = None,
    max_views: int | None = None,
    rng: np.random.Generator | int,
    observations: ArrayLike | None = None,
    reset: bool = True,
    n_views: Any = UNSET,
) -> Episode:
    """Run one episode of ``policy`` with true ``hypothesis``.

    Parameters
    ----------
    stop, max_views : StopRule and/or int
        When to stop (``max_views=k`` is ``MaxViews(k)``); at least one is needed.
    rng : numpy.random.Generator or int >= 0
        The episode's generator, or a seed of one (split into policy, outcome and reset
        streams).
    observations : array-like of shape (M, ...), optional
        Recorded outcomes of this object at every view, replayed instead of sampling.
    reset : bool, default True
        Call ``policy.reset`` (with the episode's reset stream) first. Pass ``False`` to reuse a
        policy already reset, as the harness does.
    n_views
        Deprecated spelling of ``max_views`` (a :class:`FutureWarning`; removed in 0.3).

    Raises
    ------
    InvalidArgument
        An option of the wrong type or value (``max_views``, ``stop``, ``rng``).
    InvalidProblem
        A ``hypothesis`` or ``observations`` the problem cannot explain.

    Examples
    --------
    >>> import numpy as np, activeclass as ac
    >>> p = ac.Problem([[[1.0, 0.0], [0.0, 1.0]], [[0.5, 0.5], [0.5, 0.5]]])
    >>> ep = ac.simulate(p, "ig-adaptive", hypothesis=1, max_views=1,
    ...                  rng=np.random.default_rng(0))
    >>> ep.views.tolist(), ep.decision, ep.correct
    ([0], 1, True)
    """
    max_views = renamed("simulate", "n_views", "max_views", n_views, max_views, None)
    gen: Any = rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) and rng >= 0:
        gen = np.random.default_rng(int(rng))
    return _simulate_episode(
        problem,
        policy,
        hypothesis=hypothesis,
        stop=stop,
        max_views=max_views,
        rng=gen,
        observations=observations,
        reset=reset,
        episode=0,
    )


def _simulate_episode(
    problem: Problem,
    policy: str | Policy,
    *,
    hypothesis: int,
    stop: StopRule | None,
    max_views: int | None,
    rng: np.random.Generator,
    observations: ArrayLike | None,
    reset: bool,
    episode: int,
) -> Episode:
    """:func:`simulate`, with the episode's number in the messages of user-code failures (the
    harness's reference path runs episode ``episode`` through it)."""
    if not isinstance(rng, np.random.Generator):
        raise InvalidArgument(
            f"rng: expected a numpy.random.Generator or an integer seed >= 0, got {rng!r}"
        )
    pol = make(policy)
    rule = as_stop(stop, max_views)
    hv = as_index_array("hypothesis", hypothesis, problem.n_hypotheses, what="hypothesis")
    if hv.ndim != 0:
        raise InvalidProblem(f"hypothesis: expected one hypothesis index, got shape {hv.shape}")
    h = int(hv)
    if problem.prior[h] == 0 and observations is None:
        raise InvalidProblem(
            f"hypothesis {h} ({problem.hypotheses[h]!r}) has prior 0; the model cannot explain "
            "what it shows"
        )
    t_max = step_bound(problem, rule)
    policy_rng, outcome_rng = _episode_streams(rng)
    if reset:
        reset_policy(pol, problem, rng.spawn(1)[0])
    if observations is None:
        real = _realization(problem, h, t_max, rng=outcome_rng, episode=episode)
    else:
        if problem.allow_revisit:
            raise InvalidProblem(
                "observations: replaying recorded outcomes needs allow_revisit=False "
                "(a recording has one outcome per view)"
            )
        real = np.asarray(observations)
        if real.shape[:1] != (problem.n_views,):
            raise InvalidProblem(
                f"observations: expected one outcome per view, shape ({problem.n_views}, ...), "
                f"got {real.shape}"
            )
        real = checked_outcomes(problem.model, "observations", real, problem.n_views)
    u = policy_rng.random(t_max)
    rec = run_episodes(
        problem,
        pol,
        np.array([h]),
        np.asarray(real)[None],
        u[None],
        rule,
        keep_beliefs=True,
        episodes=np.array([episode], dtype=np.intp),
    )
    t = int(rec.n_steps[0])
    dec = rec.decisions[: t + 1, 0]
    final = int(dec[-1])
    return Episode(
        policy=pol.name,
        hypothesis=h,
        views=rec.views[1 : t + 1, 0].copy(),
        outcomes=rec.outcomes[1 : t + 1, 0].copy(),
        beliefs=rec.beliefs[: t + 1, 0].copy(),
        decisions=dec.copy(),
        expected_losses=rec.expected_losses[: t + 1, 0].copy(),
        entropies=rec.entropies[: t + 1, 0].copy(),
        costs=rec.costs[: t + 1, 0].copy(),
        decision=final,
        correct=bool(correct_decisions(problem, np.array([final]), np.array([h]))[0]),
        loss=float(problem.decision_loss(final, h)),
    )
