"""The evaluation harness: many policies x many episodes -> one tidy table.

:func:`evaluate` runs every policy on the same episodes (the same true hypotheses and the same
world realizations, episode by episode: common random numbers) and returns a
:class:`pandas.DataFrame` with one row per policy x episode x step.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._validation import (
    as_float_array,
    as_index_array,
    check_evaluation_size,
    check_finite,
    check_int,
)
from activeclass.errors import InvalidProblem
from activeclass.policies import Policy, make
from activeclass.problem import Problem
from activeclass.simulation import (
    _episode_streams,
    correct_decisions,
    draw_realization,
    run_episodes,
    simulate,
    step_bound,
)
from activeclass.stopping import StopRule, as_stop

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["COLUMNS", "episode_rng", "evaluate", "reset_rng"]

#: Columns of the table :func:`evaluate` returns, before user metrics.
COLUMNS = (
    "policy",
    "episode",
    "instance",
    "step",
    "view",
    "outcome",
    "hypothesis",
    "decision",
    "correct",
    "loss",
    "expected_loss",
    "entropy",
    "cost",
)


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """A fresh generator for episode ``episode`` of a run seeded with ``seed``.

    It is the ``episode``-th child of ``SeedSequence(seed)`` (as ``spawn`` would give), built
    anew on every call so its own ``spawn`` always yields the same policy, outcome and reset
    streams.
    """
    ss = np.random.SeedSequence(int(seed), spawn_key=(int(episode),))
    return np.random.Generator(np.random.PCG64(ss))


def reset_rng(seed: int, name: str) -> np.random.Generator:
    """The generator :func:`evaluate` resets the policy named ``name`` with."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))


def _policies(policies: str | Policy | Sequence[str | Policy]) -> list[Policy]:
    if isinstance(policies, (str, Policy)):
        items: list[Any] = [policies]
    elif isinstance(policies, Sequence):
        items = list(policies)
    else:
        raise InvalidProblem(
            f"policies: expected a policy name, a Policy or a sequence of them, got {policies!r}"
        )
    if not items:
        raise InvalidProblem("policies: give at least one policy")
    pols = [make(p) for p in items]
    names = [p.name for p in pols]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InvalidProblem(
            f"policies: names must be unique in one evaluation, {sorted(dup)} repeat; pass "
            "name=... to tell them apart"
        )
    return pols


def _hypothesis_indices(problem: Problem, name: str, value: Any) -> NDArray[np.intp]:
    arr = np.asarray(value)
    if arr.dtype.kind in "US" or arr.dtype == object:
        lookup = {h: i for i, h in enumerate(problem.hypotheses)}
        bad = [h for h in arr.ravel().tolist() if h not in lookup]
        if bad:
            raise InvalidProblem(f"{name}: unknown hypothesis name {bad[0]!r}")
        arr = np.array([lookup[h] for h in arr.ravel().tolist()], dtype=np.intp)
    return as_index_array(name, arr, problem.n_hypotheses, what="hypothesis").ravel()


def evaluate(
    problem: Problem,
    policies: str | Policy | Sequence[str | Policy],
    *,
    n_views: int | None = None,
    stop: StopRule | None = None,
    n_episodes: int | None = None,
    seed: int = 0,
    hypotheses: ArrayLike | None = None,
    observations: ArrayLike | None = None,
    metrics: Mapping[str, ArrayLike] | None = None,
    random_orderings: int = 100,
    batched: bool = True,
    batch_size: int = 4096,
    progress: bool = False,
) -> pd.DataFrame:
    """Evaluate policies on many episodes; one row per policy x episode x step.

    Parameters
    ----------
    problem : Problem
    policies : name, Policy, or a sequence of them
        Names are looked up in :func:`activeclass.policies.make`.
    n_views, stop : int and/or StopRule
        When episodes stop (``n_views=k`` is ``MaxViews(k)``).
    n_episodes : int, optional
        Episodes per deterministic policy. Default: the number of instances when replaying
        ``observations``, otherwise 100.
    seed : int
        Root seed; episode ``e`` of every policy uses the ``e``-th spawned stream, so the same
        seed gives the same table and all policies face the same worlds.
    hypotheses : int or str array-like, optional
        Without ``observations``: true hypotheses, cycled over episodes (default: drawn from the
        prior). With ``observations``: required, shape ``(n_instances,)``, the true class of each
        recorded instance.
    observations : array-like of shape (n_instances, M, ...), optional
        Recorded outcomes ``observations[i][view]`` of test instances, replayed instead of
        sampled; episode ``e`` replays instance ``e % n_instances``.
    metrics : mapping of name -> array-like of shape (n_instances, M), or (N, M) when sampling
        A per-(instance, view) value; the table has its cumulative sum over the distinct views
        taken (e.g. correct feature correspondences, correctly classified pixels).
    random_orderings : int, default 100
        Stochastic policies (``policy.stochastic``, e.g. ``random``) run at least this many
        episodes, as the paper averages random orderings over 100 draws.
    batched : bool, default True
        Run episodes as array operations; ``False`` loops :func:`activeclass.simulate` (the
        slow reference path; identical results).
    batch_size : int
        Episodes per batch (bounds memory).
    progress : bool
        Show a progress bar over policies and batches.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS` plus one per metric. ``step`` 0 is the prior (``view`` and
        ``outcome`` -1); step ``t`` is the state after ``t`` views. ``correct`` means the
        decision is a best one for the true hypothesis; ``loss`` is its realized loss.
        ``df.attrs`` holds the hypothesis, view and decision names and the seed.
    """
    import pandas as pd  # imported here to keep `import activeclass` light for the CLI

    pols = _policies(policies)
    rule = as_stop(stop, n_views)
    t_max = step_bound(problem, rule)
    check_int("random_orderings", random_orderings, minimum=0)
    check_int("batch_size", batch_size, minimum=1)
    check_int("seed", seed, minimum=0)
    if metrics is not None and not isinstance(metrics, Mapping):
        raise InvalidProblem(
            f"metrics: expected a mapping of name -> array, got {type(metrics).__name__}"
        )

    replay = observations is not None
    inst_h: NDArray[np.intp] | None
    if replay:
        if problem.allow_revisit:
            raise InvalidProblem(
                "observations: replaying recorded outcomes needs allow_revisit=False"
            )
        obs: NDArray[Any] = np.asarray(observations)
        if obs.ndim < 2 or obs.shape[1] != problem.n_views:
            raise InvalidProblem(
                f"observations: expected shape (n_instances, {problem.n_views}, ...), got {obs.shape}"
            )
        if hypotheses is None:
            raise InvalidProblem(
                "hypotheses: required with observations (the true class of each instance)"
            )
        inst_h = _hypothesis_indices(problem, "hypotheses", hypotheses)
        if inst_h.size != obs.shape[0]:
            raise InvalidProblem(
                f"hypotheses: {inst_h.size} given for {obs.shape[0]} observed instances"
            )
        n_flat = int(obs.shape[0]) * int(obs.shape[1])
        flat = problem.model.check_outcomes(
            "observations", obs.reshape(n_flat, *obs.shape[2:]), n_flat
        )
        obs = np.asarray(flat).reshape(tuple(obs.shape))
        n_inst = obs.shape[0]
    else:
        inst_h = (
            None if hypotheses is None else _hypothesis_indices(problem, "hypotheses", hypotheses)
        )
        if inst_h is not None and inst_h.size == 0:
            raise InvalidProblem(
                "hypotheses: give at least one true hypothesis (or None to draw them)"
            )
        if inst_h is not None and (problem.prior[inst_h] == 0).any():
            bad = int(inst_h[problem.prior[inst_h] == 0][0])
            raise InvalidProblem(
                f"hypotheses: hypothesis {bad} ({problem.hypotheses[bad]!r}) has prior 0, so the "
                "model cannot explain what it shows; give it a positive prior"
            )
        n_inst = 0
    if n_episodes is None:
        n_episodes = n_inst if replay else 100
    check_int("n_episodes", n_episodes, minimum=1)

    met: dict[str, NDArray[np.float64]] = {}
    for k, v in (metrics or {}).items():
        arr = as_float_array(f"metrics[{k!r}]", v, ndim=2)
        rows_expected = n_inst if replay else problem.n_hypotheses
        if arr.shape != (rows_expected, problem.n_views):
            what = "n_instances" if replay else "n_hypotheses"
            raise InvalidProblem(
                f"metrics[{k!r}]: expected shape ({what}={rows_expected}, {problem.n_views}), "
                f"got {arr.shape}"
            )
        check_finite(f"metrics[{k!r}]", arr)
        if k in COLUMNS:
            raise InvalidProblem(f"metrics: name {k!r} clashes with a standard column")
        met[k] = arr

    max_eps = max([n_episodes] + [max(n_episodes, random_orderings) for p in pols if p.stochastic])
    check_evaluation_size(problem, pols, n_episodes, random_orderings, t_max, batch_size)

    # Per-episode world: true hypothesis, instance, realization and policy uniforms, shared by
    # every policy (common random numbers).
    truth = np.empty(max_eps, dtype=np.intp)
    instance = np.full(max_eps, -1, dtype=np.intp)
    realization: list[Any] = []
    policy_u = np.empty((max_eps, t_max))
    cdf = np.cumsum(problem.prior)
    for e in range(max_eps):
        g = episode_rng(seed, e)
        if replay:
            assert inst_h is not None
            instance[e] = e % n_inst
            truth[e] = inst_h[instance[e]]
        elif inst_h is not None:
            truth[e] = inst_h[e % inst_h.size]
        else:
            truth[e] = min(
                int(np.searchsorted(cdf, g.random() * cdf[-1], side="right")), cdf.size - 1
            )
        pu, orng = _episode_streams(g)
        if not replay and batched:
            realization.append(draw_realization(problem, int(truth[e]), t_max, rng=orng))
        policy_u[e] = pu.random(t_max)
    if replay:
        real_all = obs[instance]
    elif batched:
        real_all = np.stack(realization)
    met_rows = {k: v[instance] if replay else v[truth] for k, v in met.items()}

    bar = None
    if progress:
        from tqdm.auto import tqdm

        total = sum(max(n_episodes, random_orderings) if p.stochastic else n_episodes for p in pols)
        bar = tqdm(total=total, desc="evaluate", unit="episode")

    frames = []
    for pol in pols:
        n_eps = max(n_episodes, random_orderings) if pol.stochastic else n_episodes
        pol.reset(problem, rng=reset_rng(seed, pol.name))
        if batched:
            for s in range(0, n_eps, batch_size):
                sl = slice(s, min(s + batch_size, n_eps))
                rec = run_episodes(
                    problem,
                    pol,
                    truth[sl],
                    real_all[sl],
                    policy_u[sl],
                    rule,
                    metrics={k: v[sl] for k, v in met_rows.items()},
                )
                frames.append(
                    _frame(
                        problem,
                        pol.name,
                        rec,
                        np.arange(sl.start, sl.stop),
                        truth[sl],
                        instance[sl],
                    )
                )
                if bar is not None:
                    bar.update(sl.stop - sl.start)
        else:
            for e in range(n_eps):
                ep_obs = obs[instance[e]] if replay else None
                rng_e = episode_rng(seed, e)
                ep = simulate(
                    problem,
                    pol,
                    hypothesis=int(truth[e]),
                    stop=rule,
                    rng=rng_e,
                    observations=ep_obs,
                    reset=False,
                )
                frames.append(
                    _episode_frame(
                        problem, ep, e, int(instance[e]), {k: v[e] for k, v in met_rows.items()}
                    )
                )
                if bar is not None:
                    bar.update(1)
    if bar is not None:
        bar.close()
    df = pd.concat(frames, ignore_index=True)
    df.attrs.update(
        hypotheses=list(problem.hypotheses),
        views=list(problem.views),
        decisions=list(problem.decisions),
        seed=int(seed),
    )
    return df


def _outcome_column(outcomes: NDArray[Any]) -> Any:
    if outcomes.ndim == 1:
        return outcomes
    return [tuple(np.asarray(o).ravel().tolist()) for o in outcomes]


def _frame(
    problem: Problem,
    name: str,
    rec: Any,
    episodes: NDArray[np.intp],
    truth: NDArray[np.intp],
    instance: NDArray[np.intp],
) -> pd.DataFrame:
    t_idx, b_idx = np.nonzero(rec.reached)
    order = np.lexsort((t_idx, b_idx))
    t_idx, b_idx = t_idx[order], b_idx[order]
    dec = rec.decisions[t_idx, b_idx]
    h = truth[b_idx]
    cols: dict[str, Any] = {
        "policy": name,
        "episode": episodes[b_idx],
        "instance": instance[b_idx],
        "step": t_idx,
        "view": rec.views[t_idx, b_idx],
        "outcome": _outcome_column(rec.outcomes[t_idx, b_idx]),
        "hypothesis": h,
        "decision": dec,
        "correct": correct_decisions(problem, dec, h),
        "loss": problem.decision_loss(dec, h),
        "expected_loss": rec.expected_losses[t_idx, b_idx],
        "entropy": rec.entropies[t_idx, b_idx],
        "cost": rec.costs[t_idx, b_idx],
    }
    for k, v in rec.metrics.items():
        cols[k] = v[t_idx, b_idx]
    import pandas as pd

    return pd.DataFrame(cols)


def _episode_frame(
    problem: Problem,
    ep: Any,
    episode: int,
    instance: int,
    metric_rows: Mapping[str, NDArray[np.float64]],
) -> pd.DataFrame:
    t = ep.n_views
    views = np.concatenate([[-1], ep.views]).astype(np.intp)
    out0 = np.full((1, *ep.outcomes.shape[1:]), -1, dtype=ep.outcomes.dtype)
    outcomes = np.concatenate([out0, ep.outcomes])
    h = np.full(t + 1, ep.hypothesis, dtype=np.intp)
    cols: dict[str, Any] = {
        "policy": ep.policy,
        "episode": np.full(t + 1, episode),
        "instance": np.full(t + 1, instance),
        "step": np.arange(t + 1),
        "view": views,
        "outcome": _outcome_column(outcomes),
        "hypothesis": h,
        "decision": ep.decisions,
        "correct": correct_decisions(problem, ep.decisions, h),
        "loss": problem.decision_loss(ep.decisions, h),
        "expected_loss": ep.expected_losses,
        "entropy": ep.entropies,
        "cost": ep.costs,
    }
    first_look = np.zeros(ep.views.size, dtype=bool)
    if ep.views.size:
        first_look[np.unique(ep.views, return_index=True)[1]] = True
    for k, v in metric_rows.items():
        cols[k] = np.concatenate([[0.0], np.cumsum(np.where(first_look, v[ep.views], 0.0))])
    import pandas as pd

    return pd.DataFrame(cols)
