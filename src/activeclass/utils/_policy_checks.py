"""Conformance checks of the :class:`~activeclass.policies.Policy` contract.

:func:`check_policy_supports` checks the capability hook first: ``supports(problem)`` returns
``None`` or a reason, the same one every time. Every other check runs only when the policy
supports the problem; otherwise it is reported as skipped with the policy's reason (a policy
that cannot run on a problem has no contract to keep there).

Every check resets the policy, runs a batch of episodes on the problem through the harness's
own engine (:func:`activeclass.simulation.run_episodes`, a pre-drawn world and one uniform
number per episode and step), records every call of ``select_batch`` and asks the policy again,
in the other ways the contract says must give the same answer. Besides the
states the episodes reach, every step adds a *masked* state: the same beliefs with a random
part of the available views withdrawn (as a travel budget would), one row with no view
available and one with a single view available.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from activeclass._deprecation import UNSET, renamed, renamed_seed
from activeclass._validation import check_int, root_seed
from activeclass.belief import Belief
from activeclass.errors import Error, InvalidArgument
from activeclass.policies.base import Policy, StepContext, unsupported
from activeclass.policies.registry import make
from activeclass.problem import Problem
from activeclass.simulation import draw_realization, run_episodes
from activeclass.stopping import MaxViews
from activeclass.utils._checks import CheckReport, fail, fmt_array, run_checks

__all__ = [
    "POLICY_CHECKS",
    "check_policy",
    "check_policy_batched_equals_single",
    "check_policy_grouping_independent",
    "check_policy_output",
    "check_policy_returns_available",
    "check_policy_seeded",
    "check_policy_supports",
]

_Check = Callable[..., tuple[tuple[str, str], ...]]


@dataclass(frozen=True, eq=False)
class _State:
    """One call of ``select_batch`` in the driver and what it returned."""

    label: str  # "step 2" or "step 2 (masked)"
    episodes: NDArray[np.intp]  # (B,) episode index of each row
    belief: Belief  # (B, N)
    ctx: StepContext
    chosen: NDArray[np.intp]  # (B,)


def _opts(where: str, max_views: Any, rng: Any, n_views: Any, seed: Any) -> dict[str, Any]:
    """The checks' ``max_views`` and ``rng`` options, old spellings resolved (``rng`` as the
    integer root seed, drawn once, so repeated runs of one check see the same worlds)."""
    max_views = renamed(where, "n_views", "max_views", n_views, max_views, None)
    return {"max_views": max_views, "rng": renamed_seed(where, rng, seed)}


def _settings(problem: Problem, n_episodes: int, max_views: int | None, rng: int) -> int:
    if not isinstance(problem, Problem):
        raise InvalidArgument(f"problem: expected an activeclass.Problem, got {problem!r:.60}")
    check_int("n_episodes", n_episodes, minimum=1)
    root_seed("rng", rng)
    if max_views is None:
        return problem.n_views
    check_int("max_views", max_views, minimum=1)
    return int(max_views) if problem.allow_revisit else min(int(max_views), problem.n_views)


def _copy_ctx(ctx: StepContext) -> dict[str, Any]:
    return {
        k: None if getattr(ctx, k) is None else np.array(getattr(ctx, k), copy=True)
        for k in ("available", "current", "taken", "cost", "u", "views", "outcomes", "budget")
    }


def _select(
    policy: Policy, problem: Problem, belief: Belief, ctx: StepContext, where: str
) -> NDArray[np.intp]:
    """``policy.select_batch`` with the output checks of :func:`check_policy_output`."""
    name = "check_policy_output"
    before_lp = np.array(belief.log_probs, copy=True)
    before = _copy_ctx(ctx)
    try:
        raw = policy.select_batch(problem, belief, ctx)
    except Error as exc:
        raise fail(name, f"policy {policy.name!r} raised at {where}: {exc}", where=where) from exc
    out = np.asarray(raw)
    b, m = ctx.n_batch, problem.n_views
    if out.shape != (b,):
        raise fail(
            name,
            f"policy {policy.name!r} returned shape {out.shape} at {where}, expected ({b},)",
            where=where,
        )
    if out.dtype.kind not in "iu":
        raise fail(
            name,
            f"policy {policy.name!r} returned dtype {out.dtype} at {where}, expected integers",
            where=where,
        )
    bad = (out < -1) | (out >= m)
    if bad.any():
        i = int(np.argmax(bad))
        raise fail(
            name,
            f"policy {policy.name!r} returned view {int(out[i])} for row {i} at {where}; views "
            f"are 0..{m - 1}, or -1 to stop",
            where=where,
            row=i,
            view=int(out[i]),
        )
    if not np.array_equal(before_lp, belief.log_probs, equal_nan=True):
        raise fail(name, f"policy {policy.name!r} changed the belief it was given at {where}")
    after = _copy_ctx(ctx)
    for k, v in before.items():
        w = after[k]
        if (v is None) != (w is None) or (
            v is not None and not np.array_equal(v, w, equal_nan=v.dtype.kind == "f")
        ):
            raise fail(name, f"policy {policy.name!r} changed ctx.{k} at {where}", field=k)
    return out.astype(np.intp)


class _Recorder(Policy):
    """Wraps the policy under test inside :func:`run_episodes` and records every call.

    At every step it also asks the policy about a *masked* copy of the state. A choice that is
    not available ends that episode here instead of raising inside the engine;
    :func:`check_policy_returns_available` reports it.
    """

    may_stop = True  # it ends episodes itself (see above); the checks judge the inner policy

    def __init__(self, policy: Policy, episodes: int, mask_rng: np.random.Generator) -> None:
        self.inner = policy
        self.name = policy.name
        self.states: list[_State] = []
        self._mask_rng = mask_rng
        self._rows = np.arange(episodes)

    def select_batch(self, problem: Problem, belief: Belief, ctx: StepContext) -> NDArray[np.intp]:
        idx = self._active(ctx)  # the episode index of each row
        label = f"step {ctx.step}"
        chosen = _select(self.inner, problem, belief, ctx, label)
        self.states.append(_State(label, idx, belief, ctx, chosen))

        masked = ctx.available & (self._mask_rng.random(ctx.available.shape) < 0.5)
        masked[0] = False  # a row with no view available
        if ctx.n_batch > 1:  # and one with a single view
            keep = np.flatnonzero(ctx.available[1])
            masked[1] = False
            masked[1, keep[self._mask_rng.integers(keep.size)]] = True
        mctx = replace(ctx, available=masked)
        mlabel = f"step {ctx.step} (masked)"
        self.states.append(
            _State(mlabel, idx, belief, mctx, _select(self.inner, problem, belief, mctx, mlabel))
        )

        ok = chosen >= 0
        ok[ok] = ctx.available[np.flatnonzero(ok), chosen[ok]]
        self._rows = idx[ok]
        return np.where(ok, chosen, -1).astype(np.intp)

    def _active(self, ctx: StepContext) -> NDArray[np.intp]:
        # Without a budget every running episode has taken the same number of views, so the
        # engine stops none of them between two calls: the rows are the ones kept last time.
        if self._rows.size != ctx.n_batch:
            raise RuntimeError(
                f"check_policy driver: expected {self._rows.size} running episodes, the engine "
                f"passed {ctx.n_batch}"
            )
        return self._rows.copy()


def _trace(
    policy: Policy,
    problem: Problem,
    *,
    n_episodes: int,
    max_views: int | None,
    rng: int,
    u_shift: float = 0.0,
) -> list[_State]:
    """Reset ``policy``, run ``n_episodes`` episodes through
    :func:`~activeclass.simulation.run_episodes` and record every ``select_batch`` call.

    The true hypotheses cycle over those the prior allows. ``u_shift`` moves every uniform
    number by that amount (mod 1), to test that a non-stochastic policy ignores them.
    """
    t_max = _settings(problem, n_episodes, max_views, rng)
    reset_ss, world_ss, mask_ss = np.random.SeedSequence(rng).spawn(3)
    try:
        policy.reset(problem, rng=np.random.default_rng(reset_ss))
    except Error as exc:
        raise fail("check_policy_output", f"policy {policy.name!r} raised in reset: {exc}") from exc
    world = np.random.default_rng(world_ss)
    b = int(n_episodes)
    possible = np.flatnonzero(problem.prior > 0)
    truth = possible[np.arange(b) % possible.size]
    real = np.stack([draw_realization(problem, int(h), t_max, rng=world) for h in truth])
    u = (world.random((b, t_max)) + u_shift) % 1.0
    rec = _Recorder(policy, b, np.random.default_rng(mask_ss))
    run_episodes(problem, rec, truth, real, u, MaxViews(t_max))
    return rec.states


def _describe(state: _State, row: int) -> dict[str, Any]:
    return {
        "where": state.label,
        "episode": int(state.episodes[row]),
        "belief": state.belief.probs[row].copy(),
        "available": state.ctx.available[row].copy(),
        "history": state.ctx.views[row].tolist(),
    }


def _context_text(d: dict[str, Any]) -> str:
    return (
        f"episode {d['episode']} at {d['where']} (views taken {d['history']}, belief "
        f"{fmt_array(d['belief'])}, available {fmt_array(np.flatnonzero(d['available']))})"
    )


def check_policy_supports(
    policy: Policy,
    problem: Problem,
    *,
    n_episodes: int = 12,
    max_views: int | None = None,
    rng: np.random.Generator | int = 0,
    n_views: Any = UNSET,
    seed: Any = UNSET,
) -> tuple[tuple[str, str], ...]:
    """``supports(problem)`` returns ``None`` or a reason (a non-empty string), raises
    nothing, and gives the same answer when asked again.

    A policy without its own ``supports`` inherits the default, ``None`` (every problem). When
    the answer is a reason, the other checks skip with it.

    Parameters and errors as :func:`check_policy_output` (``n_episodes``, ``max_views`` and
    ``rng`` are accepted for a uniform signature and unused).
    """
    name = "check_policy_supports"
    _settings(problem, n_episodes, **_opts(name, max_views, rng, n_views, seed))
    first = _support_reason(name, policy, problem)
    again = _support_reason(name, policy, problem)
    if again != first:
        raise fail(
            name,
            f"policy {policy.name!r}: supports(problem) answered {first!r:.80}, then "
            f"{again!r:.80} on the same problem",
        )
    if first is not None:
        return ((name, f"policy {policy.name!r} does not support this problem: {first}"),)
    return ()


def _support_reason(check: str, policy: Policy, problem: Problem) -> str | None:
    try:
        return unsupported(policy, problem)
    except Error as exc:
        raise fail(check, f"policy {policy.name!r}: supports(problem) raised: {exc}") from exc


def _when_supported(check: _Check) -> _Check:
    """Run ``check`` only on a problem the policy supports; otherwise skip with the reason."""

    @functools.wraps(check)
    def run(policy: Policy, problem: Problem, **kwargs: Any) -> tuple[tuple[str, str], ...]:
        reason = _support_reason(check.__name__, policy, problem)
        if reason is not None:
            return ((check.__name__, f"not run: policy {policy.name!r} does not support it"),)
        return check(policy, problem, **kwargs)

    return run


@_when_supported
def check_policy_output(
    policy: Policy,
    problem: Problem,
    *,
    n_episodes: int = 12,
    max_views: int | None = None,
    rng: np.random.Generator | int = 0,
    n_views: Any = UNSET,
    seed: Any = UNSET,
) -> tuple[tuple[str, str], ...]:
    """``reset`` and ``select_batch`` run without error, ``select_batch`` returns an integer
    array of shape ``(B,)`` with entries from ``-1`` to ``M-1`` and leaves the belief and the
    context it was given unchanged.

    Parameters
    ----------
    policy : Policy
    problem : Problem
        The problem to run episodes on (small: the checks call the policy many times).
    n_episodes : int, default 12
        Episodes run together; the true hypotheses cycle over those the prior allows.
    max_views : int, optional
        Views per episode (default every view; needed with revisits).
    rng : int >= 0 or numpy.random.Generator, default 0
        Seeds the reset stream, the worlds, the uniform numbers and the masks (a ``Generator``
        gives one root seed, :func:`activeclass.utils.validation.root_seed`).
    n_views, seed
        Deprecated spellings of ``max_views`` and ``rng`` (removed in 0.3).

    Returns
    -------
    tuple of (str, str)
        Parts skipped and why (empty when everything ran).

    Raises
    ------
    ConformanceError
        Naming the step, the row and the value.
    """
    _trace(
        policy,
        problem,
        n_episodes=n_episodes,
        **_opts("check_policy_output", max_views, rng, n_views, seed),
    )
    return ()


@_when_supported
def check_policy_returns_available(
    policy: Policy,
    problem: Problem,
    *,
    n_episodes: int = 12,
    max_views: int | None = None,
    rng: np.random.Generator | int = 0,
    n_views: Any = UNSET,
    seed: Any = UNSET,
) -> tuple[tuple[str, str], ...]:
    """Every returned view is available (``ctx.available``), and ``-1`` (stop) comes only when
    no view is available, unless the policy declares ``may_stop = True`` (a policy that stops
    once nothing is left to learn, or an order that leaves views out).

    Parameters and errors as :func:`check_policy_output`.
    """
    may_stop = bool(getattr(policy, "may_stop", False))
    states = _trace(
        policy,
        problem,
        n_episodes=n_episodes,
        **_opts("check_policy_returns_available", max_views, rng, n_views, seed),
    )
    # Of all unavailable choices, report the plainest: a view taken again, then one on the
    # real state, before the masked edge cases (a row with one view, or none, available).
    worst: tuple[int, _State, int] | None = None
    for st in states:
        rows = np.arange(st.ctx.n_batch)
        picked = st.chosen >= 0
        bad = picked.copy()
        bad[picked] = ~st.ctx.available[rows[picked], st.chosen[picked]]
        for row in np.flatnonzero(bad).tolist():
            repeat = int(st.chosen[row]) in st.ctx.views[row].tolist()
            rank = 0 if repeat else (1 if "masked" not in st.label else 2)
            if worst is None or rank < worst[0]:
                worst = (rank, st, row)
    if worst is not None:
        rank, st, row = worst
        d = _describe(st, row)
        why = "which it took already" if rank == 0 else "which is not available"
        raise fail(
            "check_policy_returns_available",
            f"policy {policy.name!r} chose view {int(st.chosen[row])}, {why}, for "
            f"{_context_text(d)}",
            view=int(st.chosen[row]),
            **d,
        )
    for st in states:
        early = (st.chosen < 0) & st.ctx.available.any(axis=1)
        if early.any() and not may_stop:
            i = int(np.argmax(early))
            d = _describe(st, i)
            raise fail(
                "check_policy_returns_available",
                f"policy {policy.name!r} returned -1 (stop) while views are available, for "
                f"{_context_text(d)}; a policy that stops early sets may_stop = True",
                view=-1,
                **d,
            )
    return ()


@_when_supported
def check_policy_batched_equals_single(
    policy: Policy,
    problem: Problem,
    *,
    n_episodes: int = 12,
    max_views: int | None = None,
    rng: np.random.Generator | int = 0,
    n_views: Any = UNSET,
    seed: Any = UNSET,
) -> tuple[tuple[str, str], ...]:
    """The choice for a batch, row by row, equals the choice for each episode alone: through
    ``select_batch`` on a batch of one and, for a policy that does not use ``ctx.u``
    (``stochastic = False``), through the single-episode ``select``.

    Parameters and errors as :func:`check_policy_output`.
    """
    name = "check_policy_batched_equals_single"
    skipped: tuple[tuple[str, str], ...] = ()
    if policy.stochastic:
        skipped = ((name, "select: a stochastic policy draws u from its reset stream there"),)
    for st in _trace(
        policy,
        problem,
        n_episodes=n_episodes,
        **_opts("check_policy_batched_equals_single", max_views, rng, n_views, seed),
    ):
        for i in range(st.ctx.n_batch):
            one = Belief.from_normalized(st.belief.log_probs[i : i + 1])
            alone = int(_select(policy, problem, one, st.ctx.row(i), st.label)[0])
            if alone != int(st.chosen[i]):
                d = _describe(st, i)
                raise fail(
                    name,
                    f"policy {policy.name!r} chose view {int(st.chosen[i])} in a batch of "
                    f"{st.ctx.n_batch} but {alone} for the episode alone, {_context_text(d)}",
                    batched=int(st.chosen[i]),
                    single=alone,
                    **d,
                )
            if policy.stochastic:
                continue
            try:
                via_select = int(
                    policy.select(
                        problem,
                        Belief.from_normalized(st.belief.log_probs[i]),
                        st.ctx.history(i),
                        available=st.ctx.available[i],
                    )
                )
            except Error as exc:
                raise fail(name, f"policy {policy.name!r}: select raised {exc}") from exc
            if via_select != int(st.chosen[i]):
                d = _describe(st, i)
                raise fail(
                    name,
                    f"policy {policy.name!r} chose view {int(st.chosen[i])} through select_batch "
                    f"but {via_select} through select, {_context_text(d)}",
                    batched=int(st.chosen[i]),
                    single=via_select,
                    **d,
                )
    return skipped


@_when_supported
def check_policy_grouping_independent(
    policy: Policy,
    problem: Problem,
    *,
    n_episodes: int = 12,
    max_views: int | None = None,
    rng: np.random.Generator | int = 0,
    n_views: Any = UNSET,
    seed: Any = UNSET,
) -> tuple[tuple[str, str], ...]:
    """The same episodes grouped differently (reversed, then split into two batches of
    unequal size) get the same choices.

    Parameters and errors as :func:`check_policy_output`.
    """
    name = "check_policy_grouping_independent"
    if n_episodes < 2:
        return ((name, "needs n_episodes >= 2"),)
    for st in _trace(
        policy,
        problem,
        n_episodes=n_episodes,
        **_opts("check_policy_grouping_independent", max_views, rng, n_views, seed),
    ):
        b = st.ctx.n_batch
        if b < 2:
            continue
        perm = np.arange(b)[::-1].copy()
        cut = max(1, b // 3)
        got = np.concatenate(
            [
                _select(
                    policy,
                    problem,
                    Belief.from_normalized(st.belief.log_probs[part]),
                    st.ctx.take(part),
                    st.label,
                )
                for part in (perm[:cut], perm[cut:])
            ]
        )
        want = st.chosen[perm]
        if not np.array_equal(got, want):
            j = int(np.argmax(got != want))
            i = int(perm[j])
            d = _describe(st, i)
            raise fail(
                name,
                f"policy {policy.name!r} chose view {int(want[j])} for an episode in one batch "
                f"of {b} but {int(got[j])} when the batch was reordered and split, "
                f"{_context_text(d)}",
                batched=int(want[j]),
                regrouped=int(got[j]),
                **d,
            )
    return ()


@_when_supported
def check_policy_seeded(
    policy: Policy,
    problem: Problem,
    *,
    n_episodes: int = 12,
    max_views: int | None = None,
    rng: np.random.Generator | int = 0,
    n_views: Any = UNSET,
    seed: Any = UNSET,
) -> tuple[tuple[str, str], ...]:
    """The same seed gives the same choices (reset again, every episode replayed), and a
    policy declaring ``stochastic = False`` chooses the same with other uniform numbers
    ``ctx.u``.

    Parameters and errors as :func:`check_policy_output`.
    """
    name = "check_policy_seeded"
    kw = {"n_episodes": n_episodes, **_opts(name, max_views, rng, n_views, seed)}
    first = _trace(policy, problem, **kw)
    runs = [("with the same seed", _trace(policy, problem, **kw))]
    if not policy.stochastic:
        runs.append(
            (
                "with other uniform numbers ctx.u (the policy says stochastic = False)",
                _trace(policy, problem, u_shift=0.5, **kw),
            )
        )
    for how, again in runs:
        for a, b in zip(first, again, strict=False):
            if a.label != b.label or not np.array_equal(a.chosen, b.chosen):
                if a.label != b.label or a.chosen.shape != b.chosen.shape:
                    raise fail(
                        name,
                        f"policy {policy.name!r}: episodes took another course {how} "
                        f"(first difference at {a.label})",
                    )
                i = int(np.argmax(a.chosen != b.chosen))
                d = _describe(a, i)
                raise fail(
                    name,
                    f"policy {policy.name!r} chose view {int(a.chosen[i])}, then {int(b.chosen[i])} "
                    f"{how}, {_context_text(d)}",
                    first=int(a.chosen[i]),
                    second=int(b.chosen[i]),
                    **d,
                )
        if len(first) != len(again):
            raise fail(name, f"policy {policy.name!r}: episodes ran another number of steps {how}")
    return ()


#: Every policy check, in the order :func:`check_policy` runs them.
POLICY_CHECKS = (
    check_policy_supports,
    check_policy_output,
    check_policy_returns_available,
    check_policy_batched_equals_single,
    check_policy_grouping_independent,
    check_policy_seeded,
)


def check_policy(
    policy: Policy | str,
    problem: Problem,
    *,
    n_episodes: int = 12,
    max_views: int | None = None,
    rng: np.random.Generator | int = 0,
    n_views: Any = UNSET,
    seed: Any = UNSET,
) -> CheckReport:
    """Check that a policy honours the :class:`~activeclass.policies.Policy` contract.

    Run it on your own policy before using it in :func:`activeclass.evaluate` (like
    scikit-learn's ``check_estimator`` or Gymnasium's ``check_env``). The checks, each also
    callable alone (:data:`POLICY_CHECKS`):

    * :func:`check_policy_supports`: the capability hook answers ``None`` or a reason, the
      same every time; with a reason, the checks below are skipped (reported with it);
    * :func:`check_policy_output`: ``select_batch`` returns ``(B,)`` integers in ``-1..M-1``
      and changes none of its inputs;
    * :func:`check_policy_returns_available`: returned views are available; ``-1`` only when
      none is (unless ``policy.may_stop``);
    * :func:`check_policy_batched_equals_single`: a batch's choices equal the one-episode
      choices row by row (``select_batch`` on one row, and ``select``);
    * :func:`check_policy_grouping_independent`: regrouping the episodes changes no choice;
    * :func:`check_policy_seeded`: the same seed gives the same choices; a non-stochastic
      policy ignores ``ctx.u``.

    Parameters
    ----------
    policy : Policy or registry name
    problem : Problem
        A small problem: the checks call the policy a few hundred times.
    n_episodes, max_views, rng
        As :func:`check_policy_output` (``n_views`` and ``seed``: their deprecated spellings).

    Returns
    -------
    CheckReport
        The checks that passed and the parts skipped.

    Raises
    ------
    ConformanceError
        At the first broken rule, naming the check, the episode, the step, the belief row and
        the views that disagree.

    Examples
    --------
    >>> import activeclass as ac
    >>> from activeclass.utils import check_policy
    >>> p = ac.Problem([[[0.9, 0.2], [0.1, 0.8]], [[0.6, 0.3], [0.4, 0.7]]])
    >>> print(check_policy("ig-adaptive", p))  # doctest: +ELLIPSIS
    ig-adaptive: 6 checks passed
    ...
    """
    pol = make(policy)
    return run_checks(
        pol.name,
        POLICY_CHECKS,
        pol,
        problem,
        n_episodes=n_episodes,
        **_opts("check_policy", max_views, rng, n_views, seed),
    )
