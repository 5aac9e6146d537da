"""Replaying real test images under the policies: the problems, the episode plan, the replay.

Every policy faces the same planned episodes (a random test instance and a random start view
each, common random numbers): the outcome of a view is the chosen model's outcome on the real
test image there. Known pose: views are absolute yaw bins and there is one problem per start
view (the first view costs the rotation from there). Unknown pose: hypotheses are class x
first-seen view, views are rotations relative to the first look, one problem. A policy whose
:meth:`~activeclass.policies.Policy.supports` refuses the problem is skipped with its reason.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

import activeclass as ac
from activeclass.errors import Error, InvalidProblem
from activeclass.experiments._threads import parallel_map
from activeclass.experiments.multiview import candidates as mvc
from activeclass.experiments.multiview import model as mvm
from activeclass.experiments.multiview.runs import BenchmarkRun
from activeclass.policies.base import unsupported
from activeclass.policies.registry import PolicySpec

__all__ = ["RunLog", "expand_unknown", "problems", "replay", "replay_policies"]


@dataclass
class RunLog:
    """What a run collects besides its episodes: notes, skipped policies, seconds.

    Attributes
    ----------
    notes : list of str
    skipped : dict of str to str
        Policy name -> why it did not run (its ``supports`` reason, or the error it raised).
    timings : dict of str to list of float
        Seconds per policy and replicate, and ``"<policy>/decisions"`` (views chosen).
    """

    notes: list[str] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    timings: dict[str, list[float]] = field(default_factory=dict)


def expand_unknown(obs: NDArray[Any]) -> NDArray[Any]:
    """``(n, M, ...)`` known-pose replays -> ``(n * M, M, ...)``: row ``i*M+s`` starts at view
    ``s`` and sees ``obs[i, (s + r) % M]`` after rotation ``r``."""
    n, m = obs.shape[:2]
    r = np.arange(m)
    return obs[:, (r[:, None] + r[None, :]) % m].reshape(n * m, m, *obs.shape[2:])


def problems(
    cand: mvc.Candidate, setting: str, classes: tuple[str, ...], view_deg: NDArray[np.float64]
) -> list[ac.Problem]:
    """Known pose: one problem per start view (the first view costs the rotation from there).
    Unknown pose: one problem (the start is part of the hypothesis)."""
    rot = mvm.rotation_costs(view_deg)
    m = len(view_deg)
    if cand.table is not None:
        if setting == "known":
            return [
                mvm.known_pose_problem(cand.table, classes, view_deg, start_view=s)
                for s in range(m)
            ]
        return [mvm.unknown_pose_problem(cand.table, classes, view_deg)]
    if setting == "known":
        model = cand.soft("known")
        return [
            ac.Problem(
                model,
                costs=rot,
                start_costs=rot[s],
                hypotheses=list(classes),
                views=[f"yaw {v:g}" for v in view_deg],
            )
            for s in range(m)
        ]
    model = cand.soft("unknown")
    step = 360.0 / m
    return [
        ac.Problem(
            model,
            costs=rot,
            start_costs=rot[0],
            hypotheses=[f"{c}@{s * step:g}" for c in classes for s in range(m)],
            views=[f"rotate {k * step:g}" for k in range(m)],
            classes=model.classes,
            class_names=list(classes),
        )
    ]


def _episode_plan(
    n_instances: int, n_starts: int, n_episodes: int, rng: np.random.Generator
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Random (instance, start view) per episode, balanced over instances."""
    inst = rng.permutation(np.resize(rng.permutation(n_instances), n_episodes))
    return inst.astype(np.intp), rng.integers(n_starts, size=n_episodes).astype(np.intp)


@dataclass(frozen=True, eq=False)
class _Episodes:
    """The planned episodes of one replicate and what each one replays."""

    setting: str
    inst: NDArray[np.intp]  # (E,) test instance
    start: NDArray[np.intp]  # (E,) start view
    obs: NDArray[Any]  # (I, M, ...) known pose, or (I * M, M, ...) unknown pose
    hyp: NDArray[np.intp]  # (I,) class, or (I * M,) class x start

    def replayed(self, sel: NDArray[np.intp]) -> tuple[NDArray[Any], NDArray[np.intp]]:
        """Outcomes and true hypotheses of the episodes ``sel``."""
        if self.setting == "known":
            return self.obs[self.inst[sel]], self.hyp[self.inst[sel]]
        rows = self.inst[sel] * self.obs.shape[1] + self.start[sel]
        return self.obs[rows], self.hyp[rows]


def replay(
    run: BenchmarkRun,
    probs: list[ac.Problem],
    obs_known: NDArray[Any],
    hyp_known: NDArray[np.intp],
    n_views: int,
    rng: np.random.Generator,
    log: RunLog,
    bar: Any,
) -> pd.DataFrame:
    """Every policy of the run on the same planned episodes, one row per (policy, episode,
    step ``1..n_views``); a policy that stops early keeps its last decision."""
    cfg = run.config
    return replay_policies(
        cfg.policy_specs(),
        probs,
        obs_known,
        hyp_known,
        setting=run.setting,
        n_episodes=cfg.episodes,
        n_views=n_views,
        seed=run.seed,
        rng=rng,
        log=log,
        cap=cfg.episode_cap,
        bar=bar,
    )


def replay_policies(
    specs: Sequence[PolicySpec],
    probs: list[ac.Problem],
    obs_known: NDArray[Any],
    hyp_known: NDArray[np.intp],
    *,
    setting: str,
    n_episodes: int,
    n_views: int,
    seed: int,
    rng: np.random.Generator,
    log: RunLog,
    cap: Callable[[PolicySpec], int | None] | None = None,
    bar: Any = None,
) -> pd.DataFrame:
    """``specs`` on ``n_episodes`` planned episodes of the instances ``obs_known`` ``(I, M,
    ...)`` (true classes ``hyp_known``), one row per (policy, episode, step ``1..n_views``).

    ``probs`` are the problems of :func:`problems` (one per start view with known pose); a
    policy that ``log.skipped`` names, or that refuses the problem, is skipped (the reason
    goes to ``log.skipped``); ``cap(spec)`` limits a policy to the plan's first episodes.
    The plan (instance, start view) comes from ``rng`` alone, so every policy and every call
    with the same ``rng`` state faces the same episodes.
    """
    m = obs_known.shape[1]
    inst, start = _episode_plan(len(obs_known), m, n_episodes, rng)
    if setting == "unknown":
        hyp_u = hyp_known[:, None] * m + np.arange(m)[None, :]
        eps = _Episodes("unknown", inst, start, expand_unknown(obs_known), hyp_u.ravel())
    else:
        eps = _Episodes("known", inst, start, obs_known, hyp_known)
    todo: list[tuple[PolicySpec, int]] = []
    for spec in specs:
        if spec.name in log.skipped:
            continue
        n_ep = n_episodes
        limit = None if cap is None else cap(spec)
        if limit is not None and limit < n_ep:
            n_ep = limit
            log.notes.append(f"{spec.name}: the first {n_ep} episodes of each replicate's plan")
        todo.append((spec, n_ep))
    if bar is not None:
        bar.set_postfix_str(", ".join(spec.name for spec, _ in todo))

    def one(item: tuple[PolicySpec, int]) -> _PolicyRun:
        out = _run_policy(item[0], probs, eps, n_views, item[1], seed)
        if bar is not None:
            bar.update(1)
        return out

    # each policy replays the plan with its own seed and writes only its own frames: the
    # policies run on the machine's cores, the longest first by the seconds they took in an
    # earlier replicate (spec order the first time), and the log takes their results in spec
    # order
    last = [log.timings.get(spec.name, [0.0])[-1] for spec, _ in todo]
    first = sorted(range(len(todo)), key=lambda i: -last[i])
    ran = dict(zip(first, parallel_map(one, [todo[i] for i in first]), strict=True))
    frames = []
    for (spec, n_ep), res in zip(todo, (ran[i] for i in range(len(todo))), strict=True):
        if res.skipped is not None:
            log.skipped[spec.name] = res.skipped
            continue
        frames += res.frames
        log.timings.setdefault(spec.name, []).append(res.seconds)
        log.timings.setdefault(f"{spec.name}/decisions", []).append(float(n_ep * n_views))
    if bar is not None:
        bar.update(len(specs) - len(todo))
    if not frames:
        raise InvalidProblem("policies: none of the requested policies could run")
    out = pd.concat(frames, ignore_index=True)
    return _carry_forward(out[out["step"] >= 1], n_views)


@dataclass(frozen=True, eq=False)
class _PolicyRun:
    """One policy's replay: its frames and wall seconds, or why it was skipped."""

    frames: list[pd.DataFrame]
    seconds: float
    skipped: str | None = None


def _run_policy(
    spec: PolicySpec,
    probs: list[ac.Problem],
    eps: _Episodes,
    n_views: int,
    n_ep: int,
    seed: int,
) -> _PolicyRun:
    """One policy's frames on the plan's first ``n_ep`` episodes, or why it is skipped."""
    try:
        policy = spec.make()
        reason = unsupported(policy, probs[0])
    except Error as exc:
        reason = f"{type(exc).__name__}: {exc}"
    if reason is not None:
        return _PolicyRun([], 0.0, reason)
    if eps.setting == "known":  # one problem per start view
        groups = [(p, np.flatnonzero(eps.start[:n_ep] == s)) for s, p in enumerate(probs)]
    else:
        groups = [(probs[0], np.arange(n_ep))]
    t0 = time.perf_counter()
    frames = []
    try:
        for problem, sel in groups:
            if not len(sel):
                continue
            obs, hyp = eps.replayed(sel)
            df = ac.evaluate(
                problem,
                [policy],
                max_views=n_views,
                n_episodes=len(sel),
                rng=seed,
                hypotheses=hyp,
                observations=obs,
                random_orderings=1,
            )
            e = df["episode"].to_numpy()
            df["episode"] = sel[e]
            df["instance"] = eps.inst[sel][e]
            df["start_view"] = eps.start[sel][e]
            frames.append(df)
    except (Error, MemoryError) as exc:
        return _PolicyRun([], 0.0, f"{type(exc).__name__}: {exc}")
    return _PolicyRun(frames, time.perf_counter() - t0)


def _carry_forward(df: pd.DataFrame, n_views: int) -> pd.DataFrame:
    """Give every episode a row for each step ``1..n_views``; a policy that stops early keeps
    its last decision (``view``/``outcome`` -1, ``stopped`` True)."""
    df = df.drop(columns=[c for c in ("outcome",) if c in df.columns])
    order = list(dict.fromkeys(df["policy"]))
    df = df.assign(policy=pd.Categorical(df["policy"], categories=order, ordered=True))
    df = df.sort_values(["policy", "episode", "step"])
    keys = df[["policy", "episode"]].drop_duplicates()
    full = keys.loc[keys.index.repeat(n_views)].reset_index(drop=True)
    full["step"] = np.tile(np.arange(1, n_views + 1), len(keys))
    merged = full.merge(df, on=["policy", "episode", "step"], how="left", indicator=True)
    merged["stopped"] = merged.pop("_merge").to_numpy() == "left_only"
    fill = [c for c in merged.columns if c not in ("policy", "episode", "step", "stopped")]
    merged[fill] = merged.groupby(["policy", "episode"], sort=False, observed=True)[fill].ffill()
    merged.loc[merged["stopped"], "view"] = -1
    for c in ("view", "instance", "hypothesis", "decision", "start_view"):
        if c in merged.columns:
            merged[c] = merged[c].astype(np.intp)
    merged["correct"] = merged["correct"].astype(bool)
    merged["policy"] = merged["policy"].astype(str)
    return merged
