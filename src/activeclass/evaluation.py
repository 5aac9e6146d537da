"""The evaluation harness: many policies x many episodes -> one tidy table.

:func:`evaluate` runs every policy on the same episodes (the same true hypotheses and the same
world realizations, episode by episode: common random numbers) and returns a
:class:`pandas.DataFrame` with one row per policy x episode x step. It is four steps, each a
function of its own: ``_check_inputs`` (every argument check), ``_draw_worlds`` (the
episodes, a frozen :class:`Worlds`), then per policy the batched ``_run_batched`` or the
reference ``_run_reference`` (a loop of :func:`activeclass.simulate`, bit-identical).
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._deprecation import UNSET, renamed, renamed_seed
from activeclass._usercode import checked_outcomes, reset_policy
from activeclass._validation import (
    as_float_array,
    as_index_array,
    check_evaluation_size,
    check_finite,
    check_int,
)
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.policies import Policy, make
from activeclass.policies.base import unsupported
from activeclass.problem import Problem, check_magnitude
from activeclass.simulation import (
    _episode_streams,
    _realization,
    _simulate_episode,
    correct_decisions,
    run_episodes,
    step_bound,
)
from activeclass.stopping import StopRule, as_stop

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["COLUMNS", "Worlds", "episode_rng", "evaluate", "reset_rng"]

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
        raise InvalidArgument(
            f"policies: expected a policy name, a Policy or a sequence of them, got {policies!r}"
        )
    if not items:
        raise InvalidArgument("policies: give at least one policy")
    pols = [make(p) for p in items]
    names = [p.name for p in pols]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InvalidArgument(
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
    max_views: int | None = None,
    stop: StopRule | None = None,
    n_episodes: int | None = None,
    rng: np.random.Generator | int = 0,
    hypotheses: ArrayLike | None = None,
    observations: ArrayLike | None = None,
    metrics: Mapping[str, ArrayLike] | None = None,
    random_orderings: int = 100,
    batched: bool = True,
    batch_size: int = 4096,
    progress: bool = False,
    n_views: Any = UNSET,
    seed: Any = UNSET,
) -> pd.DataFrame:
    """Evaluate policies on many episodes; one row per policy x episode x step.

    Parameters
    ----------
    problem : Problem
    policies : name, Policy, or a sequence of them
        Names are looked up in :func:`activeclass.policies.make`.
    max_views, stop : int and/or StopRule
        When episodes stop (``max_views=k`` is ``MaxViews(k)``).
    n_episodes : int, optional
        Episodes per deterministic policy. Default: the number of instances when replaying
        ``observations``, otherwise 100.
    rng : int >= 0 or numpy.random.Generator, default 0
        The run's randomness, as a root seed (a ``Generator`` gives one draw of it:
        :func:`~activeclass.utils.validation.root_seed`); episode ``e`` of every policy uses
        the ``e``-th spawned stream, so the same seed gives the same table and all policies
        face the same worlds.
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
    n_views, seed
        Deprecated spellings of ``max_views`` and ``rng`` (a :class:`FutureWarning`; removed
        in 0.3).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS` plus one per metric. ``step`` 0 is the prior (``view`` and
        ``outcome`` -1); step ``t`` is the state after ``t`` views. ``correct`` means the
        decision is a best one for the true hypothesis; ``loss`` is its realized loss.
        ``df.attrs`` holds the hypothesis, view and decision names and the seed.

    Raises
    ------
    InvalidArgument
        An option of the wrong type or value (``max_views``, ``stop``, ``rng``, ``n_episodes``,
        ``batch_size``, the policies), or a policy whose
        :meth:`~activeclass.policies.Policy.supports` gives a reason it cannot run on
        ``problem`` (exact lookahead on continuous outcomes, ``ec2`` without a table): the
        message names the policy and the reason, before any episode runs.
    InvalidProblem
        Data that the problem cannot explain: ``hypotheses``, ``observations`` or ``metrics``
        of the wrong shape or value (a subclass of ``InvalidArgument``).
    """
    import pandas as pd  # imported here to keep `import activeclass` light for the CLI

    max_views = renamed("evaluate", "n_views", "max_views", n_views, max_views, None)
    seed = renamed_seed("evaluate", rng, seed)
    inputs = _check_inputs(
        problem,
        policies,
        max_views=max_views,
        stop=stop,
        n_episodes=n_episodes,
        seed=seed,
        hypotheses=hypotheses,
        observations=observations,
        metrics=metrics,
        random_orderings=random_orderings,
        batch_size=batch_size,
    )
    worlds = _draw_worlds(problem, inputs, seed=seed, batched=batched)

    bar = None
    if progress:
        from tqdm.auto import tqdm

        total = sum(inputs.episodes_of(p) for p in inputs.policies)
        bar = tqdm(total=total, desc="evaluate", unit="episode")
    frames = []
    for pol in inputs.policies:
        reset_policy(pol, problem, reset_rng(seed, pol.name))
        if batched:
            frames += _run_batched(problem, pol, inputs, worlds, batch_size=batch_size, bar=bar)
        else:
            frames += _run_reference(problem, pol, inputs, worlds, seed=seed, bar=bar)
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


@dataclass(frozen=True, eq=False)
class _Inputs:
    """What :func:`_check_inputs` accepted, in the harness's terms."""

    policies: list[Policy]
    rule: StopRule
    t_max: int  # the most views any episode can take
    n_episodes: int  # per deterministic policy
    random_orderings: int
    #: recorded outcomes (n_instances, M, ...) when replaying, else None
    observations: NDArray[Any] | None
    #: true hypothesis index per instance (replay) or per cycle of episodes, or None (prior)
    hypotheses: NDArray[np.intp] | None
    metrics: dict[str, NDArray[np.float64]]  # (n_instances or N, M) each

    @property
    def replay(self) -> bool:
        return self.observations is not None

    def episodes_of(self, policy: Policy) -> int:
        """Episodes ``policy`` runs (stochastic policies at least ``random_orderings``)."""
        if policy.stochastic:
            return max(self.n_episodes, self.random_orderings)
        return self.n_episodes


def _check_inputs(
    problem: Problem,
    policies: str | Policy | Sequence[str | Policy],
    *,
    max_views: int | None,
    stop: StopRule | None,
    n_episodes: int | None,
    seed: int,
    hypotheses: ArrayLike | None,
    observations: ArrayLike | None,
    metrics: Mapping[str, ArrayLike] | None,
    random_orderings: int,
    batch_size: int,
) -> _Inputs:
    """Every check of :func:`evaluate`'s arguments, in one place; raises ``InvalidArgument``
    for options and ``InvalidProblem`` for data the problem cannot explain."""
    pols = _policies(policies)
    for pol in pols:
        reason = unsupported(pol, problem)
        if reason is not None:
            raise InvalidArgument(f"policies: {pol.name!r} cannot run on this problem: {reason}")
    rule = as_stop(stop, max_views)
    t_max = step_bound(problem, rule)
    check_int("random_orderings", random_orderings, minimum=0)
    check_int("batch_size", batch_size, minimum=1)
    if metrics is not None and not isinstance(metrics, Mapping):
        raise InvalidArgument(
            f"metrics: expected a mapping of name -> array, got {type(metrics).__name__}"
        )

    obs, inst_h, n_inst = _instances(problem, hypotheses, observations)
    if n_episodes is None:
        n_episodes = n_inst if obs is not None else 100
    check_int("n_episodes", n_episodes, minimum=1)

    met = _metrics(problem, metrics, n_inst if obs is not None else None)
    check_evaluation_size(problem, pols, int(n_episodes), random_orderings, t_max, batch_size)
    return _Inputs(
        policies=pols,
        rule=rule,
        t_max=t_max,
        n_episodes=int(n_episodes),
        random_orderings=int(random_orderings),
        observations=obs,
        hypotheses=inst_h,
        metrics=met,
    )


def _instances(
    problem: Problem, hypotheses: ArrayLike | None, observations: ArrayLike | None
) -> tuple[NDArray[Any] | None, NDArray[np.intp] | None, int]:
    """The recorded outcomes (checked against the model) and true hypothesis of each
    instance when replaying, or the true hypotheses to cycle (``None``: drawn from the prior);
    returns ``(observations, hypotheses, n_instances)``."""
    obs: NDArray[Any] | None = None
    inst_h: NDArray[np.intp] | None
    if observations is not None:
        if problem.allow_revisit:
            raise InvalidProblem(
                "observations: replaying recorded outcomes needs allow_revisit=False"
            )
        obs = np.asarray(observations)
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
        flat = checked_outcomes(
            problem.model, "observations", obs.reshape(n_flat, *obs.shape[2:]), n_flat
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
    return obs, inst_h, n_inst


def _metrics(
    problem: Problem, metrics: Mapping[str, ArrayLike] | None, n_inst: int | None
) -> dict[str, NDArray[np.float64]]:
    """Each metric as an ``(n_instances, M)`` array when replaying (``n_inst`` given) or
    ``(N, M)`` when sampling, finite, summable and not named like a standard column."""
    met: dict[str, NDArray[np.float64]] = {}
    for k, v in (metrics or {}).items():
        arr = as_float_array(f"metrics[{k!r}]", v, ndim=2)
        rows_expected = n_inst if n_inst is not None else problem.n_hypotheses
        if arr.shape != (rows_expected, problem.n_views):
            what = "n_instances" if n_inst is not None else "n_hypotheses"
            raise InvalidProblem(
                f"metrics[{k!r}]: expected shape ({what}={rows_expected}, {problem.n_views}), "
                f"got {arr.shape}"
            )
        check_finite(f"metrics[{k!r}]", arr)
        check_magnitude(f"metrics[{k!r}]", arr)  # summed over each episode's views
        if k in COLUMNS:
            raise InvalidArgument(f"metrics: name {k!r} clashes with a standard column")
        met[k] = arr
    return met


@dataclass(frozen=True, eq=False)
class Worlds:
    """The episodes every policy of one :func:`evaluate` call faces (common random numbers).

    Episode ``e`` is drawn from :func:`episode_rng` ``(seed, e)``: its true hypothesis (from the
    prior unless given), then its policy and outcome streams.

    Attributes
    ----------
    truth : int ndarray of shape (E,)
        True hypothesis of each episode.
    instance : int ndarray of shape (E,)
        Replayed instance of each episode, ``-1`` when outcomes are sampled.
    realizations : ndarray of shape (E, M, ...) or, with revisits, (E, T, M, ...), or None
        What every view shows in each episode (the recorded outcomes when replaying). ``None``
        on the reference path with sampled outcomes: :func:`activeclass.simulate` draws the same
        realization from the episode's own stream.
    policy_u : float ndarray of shape (E, T)
        The policy's uniform number per episode and step.
    metrics : dict of name -> float ndarray of shape (E, M)
        Each metric's per-view values for each episode's instance (or true hypothesis).
    """

    truth: NDArray[np.intp]
    instance: NDArray[np.intp]
    realizations: NDArray[Any] | None
    policy_u: NDArray[np.float64]
    metrics: dict[str, NDArray[np.float64]]


def _draw_worlds(problem: Problem, inputs: _Inputs, *, seed: int, batched: bool) -> Worlds:
    """Draw the world of every episode any policy runs (the most a stochastic policy needs)."""
    max_eps = max(inputs.episodes_of(p) for p in inputs.policies)
    t_max = inputs.t_max
    inst_h = inputs.hypotheses
    truth = np.empty(max_eps, dtype=np.intp)
    instance = np.full(max_eps, -1, dtype=np.intp)
    realization: list[Any] = []
    policy_u = np.empty((max_eps, t_max))
    cdf = np.cumsum(problem.prior)
    obs = inputs.observations
    for e in range(max_eps):
        g = episode_rng(seed, e)
        if obs is not None:
            assert inst_h is not None  # _check_inputs requires hypotheses with observations
            instance[e] = e % obs.shape[0]
            truth[e] = inst_h[instance[e]]
        elif inst_h is not None:
            truth[e] = inst_h[e % inst_h.size]
        else:
            truth[e] = min(
                int(np.searchsorted(cdf, g.random() * cdf[-1], side="right")), cdf.size - 1
            )
        pu, orng = _episode_streams(g)
        if obs is None and batched:
            realization.append(_realization(problem, int(truth[e]), t_max, rng=orng, episode=e))
        policy_u[e] = pu.random(t_max)
    real: NDArray[Any] | None = None
    if obs is not None:
        real = obs[instance]
    elif batched:
        real = np.stack(realization)
    rows = instance if obs is not None else truth
    return Worlds(
        truth=truth,
        instance=instance,
        realizations=real,
        policy_u=policy_u,
        metrics={k: v[rows] for k, v in inputs.metrics.items()},
    )


def _run_batched(
    problem: Problem,
    pol: Policy,
    inputs: _Inputs,
    worlds: Worlds,
    *,
    batch_size: int,
    bar: Any,
) -> list[pd.DataFrame]:
    """The fast path: ``pol``'s episodes in batches of ``batch_size`` through run_episodes."""
    assert worlds.realizations is not None  # _draw_worlds draws them for the batched path
    frames = []
    n_eps = inputs.episodes_of(pol)
    for s in range(0, n_eps, batch_size):
        sl = slice(s, min(s + batch_size, n_eps))
        rec = run_episodes(
            problem,
            pol,
            worlds.truth[sl],
            worlds.realizations[sl],
            worlds.policy_u[sl],
            inputs.rule,
            metrics={k: v[sl] for k, v in worlds.metrics.items()},
            episodes=np.arange(sl.start, sl.stop, dtype=np.intp),
        )
        frames.append(
            _frame(
                problem,
                pol.name,
                rec,
                np.arange(sl.start, sl.stop),
                worlds.truth[sl],
                worlds.instance[sl],
            )
        )
        if bar is not None:
            bar.update(sl.stop - sl.start)
    return frames


def _run_reference(
    problem: Problem,
    pol: Policy,
    inputs: _Inputs,
    worlds: Worlds,
    *,
    seed: int,
    bar: Any,
) -> list[pd.DataFrame]:
    """The reference path: one :func:`activeclass.simulate` call per episode."""
    frames = []
    obs = inputs.observations
    for e in range(inputs.episodes_of(pol)):
        ep = _simulate_episode(
            problem,
            pol,
            hypothesis=int(worlds.truth[e]),
            stop=inputs.rule,
            max_views=None,
            rng=episode_rng(seed, e),
            observations=None if obs is None else obs[worlds.instance[e]],
            reset=False,
            episode=e,
        )
        frames.append(
            _episode_frame(
                problem,
                ep,
                e,
                int(worlds.instance[e]),
                {k: v[e] for k, v in worlds.metrics.items()},
            )
        )
        if bar is not None:
            bar.update(1)
    return frames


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
    t = ep.n_taken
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
