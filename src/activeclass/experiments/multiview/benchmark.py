"""The multi-view benchmark: real test images replayed under the library's policies.

Pipeline (:func:`run_benchmark`, one :class:`~.runs.BenchmarkRun`: one data set, one pose
setting, the one :class:`~.config.MultiviewConfig`), repeated on ``replicates`` splits whose
training-yaw grid is shifted by ``spacing / replicates`` each time (other frames train and
test):

1. make the split (``sparse`` by default: test frames midway between training views) and
   group the test images into instances (a test sequence seen once at every view);
2. fit every candidate observation model of the config on the training images
   (:mod:`~activeclass.experiments.multiview.candidates`: calibrated soft scores, pose-aware
   templates, the hard-label tables as a baseline) and keep the one the planner does best
   with on held-out training instances in the test geometry (:mod:`.selection`,
   :mod:`.heldout`; ``--model logloss``: the best CV single-view log-loss) -- training data
   only;
3. replay episodes (:mod:`.replay`): a random test instance, a random start view; the policy
   chooses the views; the outcome of a view is the model's outcome on the real test image
   there. A policy whose ``supports`` refuses the model is skipped with its reason;
4. the protocol (:mod:`.stats`): accuracy curves pooled over replicates, paired differences
   against ``random`` on the same episodes with standard errors clustered by test sequence,
   views to 90% / 95% with cluster-bootstrap intervals, the hindsight oracle (the best ``k``
   views of each episode given the model), and a multiple-comparison bar;
5. write ``summary.json``, ``report.md``, ``episodes.csv.gz`` and figures
   (:mod:`activeclass.experiments.multiview.report`) --
   only at the end, so a failed run leaves nothing half-written.

Nothing here looks at test labels before step 3's scoring; test calibration is reported, never
used to choose.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from activeclass.errors import Error, InvalidProblem
from activeclass.experiments._threads import parallel_map
from activeclass.experiments.multiview import candidates as mvc
from activeclass.experiments.multiview import selection, stats
from activeclass.experiments.multiview.datasets import check_files
from activeclass.experiments.multiview.replay import RunLog, problems, replay
from activeclass.experiments.multiview.report import write_outputs
from activeclass.experiments.multiview.runs import BenchmarkRun
from activeclass.experiments.multiview.splits import (
    ReplayInstances,
    Split,
    group_instances,
    make_split,
)
from activeclass.experiments.multiview.traindata import descriptors_of, train_data
from activeclass.report import views_to_reach

__all__ = ["run_benchmark"]


@dataclass(frozen=True, eq=False)
class _Replicate:
    index: int
    offset_deg: float
    view_deg: NDArray[np.float64]
    classes: tuple[str, ...]
    chosen: str
    selection: dict[str, Any]
    scores: dict[str, dict[str, Any]]
    single_view_accuracy: float
    frame: pd.DataFrame
    planner_value: dict[str, tuple[pd.DataFrame | str, float]]
    oracle: list[float]
    n_test_instances: int
    n_train: int
    n_test: int
    stage_seconds: dict[str, float]


def run_benchmark(run: BenchmarkRun) -> dict[str, Any]:
    """Run the benchmark; write ``summary.json``, ``report.md``, ``episodes.csv.gz`` and figures
    (and ``manifest.csv`` when the images were scanned) to ``run.out``, all at the end.

    Returns
    -------
    dict
        The summary, as written, with ``curves`` and ``headline``.
    """
    from tqdm.auto import tqdm

    t_start, cpu_start = time.perf_counter(), time.process_time()
    cfg, man = run.config, run.manifest
    check_files(man)
    if len(man.labels) < 2:
        raise InvalidProblem(
            f"manifest: only one class ({man.labels[0]!r}); active classification needs two"
        )
    log = RunLog()
    n_rep = cfg.replicates if cfg.split == "sparse" else 1
    if n_rep < cfg.replicates:
        log.notes.append(f"split {cfg.split!r} has no yaw grid to shift: one replicate")
    with tqdm(
        total=n_rep * (len(cfg.candidates) + len(cfg.policies)),
        desc=f"multiview {run.setting}",
        unit="stage",
        disable=not run.progress,
        leave=False,
    ) as bar:
        reps = [_run_replicate(run, r, log, bar) for r in range(n_rep)]
    df = pd.concat([rp.frame for rp in reps], ignore_index=True)
    partial = sorted(set(df["policy"]) & set(log.skipped))
    if partial:  # ran in some replicates only: pooled curves would mix models
        log.notes.append(f"policies {partial} ran in some replicates only; left out of the tables")
        df = df[~df["policy"].isin(partial)]
    curves = stats.curves(df, f"multiview-{run.setting}-{cfg.split}")
    paired = stats.paired_differences(df)
    stop = stats.stopping(df, cfg.stop_at)
    headline = _headline(reps, curves, paired, stop)
    summary = _summary(run, reps, df, paired, log)
    summary["stopping"] = stop
    summary["planner_value"] = _planner_value(reps)
    summary["predicted"] = _predicted(reps, df)
    summary["timings"]["total_s"] = round(time.perf_counter() - t_start, 2)
    summary["timings"]["total_cpu_s"] = round(time.process_time() - cpu_start, 2)
    write_outputs(run, summary, curves, headline, df)
    summary["curves"] = curves
    summary["headline"] = headline
    return summary


def _headline(
    reps: list[_Replicate],
    curves: list[dict[str, Any]],
    paired: list[dict[str, Any]],
    stop: dict[str, Any],
) -> dict[str, Any]:
    acc = {c["policy"]: c for c in curves if c["metric"] == "accuracy"}
    k_oracle = min(len(x.oracle) for x in reps)
    oracle = np.mean([rp.oracle[:k_oracle] for rp in reps], axis=0).tolist()
    return {
        "views_to_accuracy": {
            p: {str(t): views_to_reach(c, t) for t in stats.TARGETS} for p, c in acc.items()
        },
        "accuracy_at": {
            p: {
                str(k): (c["mean"][k - 1] if len(c["mean"]) >= k else None) for k in (1, 2, 3, 4, 5)
            }
            for p, c in acc.items()
        },
        "single_view_accuracy": float(np.mean([rp.single_view_accuracy for rp in reps])),
        "oracle_accuracy_at": {str(k + 1): v for k, v in enumerate(oracle)},
        "ig_adaptive_minus_random": {
            str(p["n_views"]): {"difference": p["difference"], "se": p["se"]}
            for p in paired
            if p["policy"] == "ig-adaptive"
        },
        "chosen_models": [rp.chosen for rp in reps],
        # per replicate: True/False from the planner check (--model auto), None otherwise
        "planner_trusted": [rp.selection.get("planner_trusted") for rp in reps],
        "stop_at": {
            p["policy"]: {
                "views": p["views"],
                "accuracy": p["accuracy"],
                "views_difference": p["views_difference"],
                "views_difference_se": p["views_difference_se"],
            }
            for p in stop["policies"]
        },
    }


def _summary(
    run: BenchmarkRun,
    reps: list[_Replicate],
    df: pd.DataFrame,
    paired: list[dict[str, Any]],
    log: RunLog,
) -> dict[str, Any]:
    boot_rng = np.random.default_rng(np.random.SeedSequence([run.seed, 99]))
    intervals = stats.views_intervals(df, rng=boot_rng)
    # the sweep is a baseline, not a contender: it does not enter the family of comparisons
    comps = [p for p in paired if 2 <= p["n_views"] <= 4 and p["policy"] != "sweep"]
    z_bar = stats.bonferroni_z(len(comps))
    rep0 = reps[0]
    return {
        "title": f"Multi-view active classification on {run.dataset}: {run.setting} pose, "
        f"{run.config.split} split",
        "config": run.record(),
        "dataset": {
            "n_images": len(run.manifest),
            "n_classes": len(rep0.classes),
            "classes": list(rep0.classes),
            "n_views": len(rep0.view_deg),
            "spacing_deg": 360.0 / len(rep0.view_deg),
            "n_train": rep0.n_train,
            "n_test": rep0.n_test,
            "n_test_instances": rep0.n_test_instances,
            "n_test_sequences": int(df["sequence"].nunique()),
            "n_hypotheses": len(rep0.classes)
            * (len(rep0.view_deg) if run.setting == "unknown" else 1),
        },
        "replicates": [
            {
                "index": rp.index,
                "offset_deg": rp.offset_deg,
                "chosen_model": rp.chosen,
                "selection": rp.selection,
                "single_view_accuracy": rp.single_view_accuracy,
                "oracle_accuracy": rp.oracle,
                "models": rp.scores,
            }
            for rp in reps
        ],
        "paired_differences": paired,
        "multiple_comparisons": {
            "n_comparisons": len(comps),
            "bonferroni_z": z_bar,
            "surviving": [
                f"{p['policy']}@{p['n_views']}"
                for p in comps
                if p["z"] is not None and abs(p["z"]) >= z_bar
            ],
        },
        "views_to_accuracy_intervals": intervals,
        "skipped_policies": log.skipped,
        "timings": _policy_seconds(log.timings),
        "stages": _stage_seconds(reps, log.timings),
        "notes": log.notes,
    }


def _policy_seconds(timings: dict[str, list[float]]) -> dict[str, Any]:
    return {
        p: {
            "seconds": round(float(np.sum(v)), 2),
            "ms_per_decision": round(
                1e3 * float(np.sum(v)) / max(float(np.sum(timings[f"{p}/decisions"])), 1.0), 3
            ),
        }
        for p, v in timings.items()
        if not p.endswith("/decisions")
    }


def _stage_seconds(reps: list[_Replicate], timings: dict[str, list[float]]) -> dict[str, Any]:
    """Wall seconds of every stage, summed over replicates: the descriptors, each candidate's
    fit, the candidates' scoring, the choice of the model (its held-out replays), the problems,
    the policies' replay, the planner-value table, the oracle; then each policy's own replay
    (``replay <policy>``: the policies replay side by side on the machine's cores, so their
    own seconds overlap and add up to more than the ``replay`` stage)."""
    out: dict[str, float] = {}
    for rp in reps:
        for k, sec in rp.stage_seconds.items():
            out[k] = out.get(k, 0.0) + sec
    for p, per_rep in timings.items():
        if not p.endswith("/decisions"):
            out[f"replay {p}"] = float(np.sum(per_rep))
    return {k: {"seconds": round(v, 2)} for k, v in out.items()}


# -- one replicate ----------------------------------------------------------------------------


def _split(run: BenchmarkRun, r: int) -> tuple[float, Split, ReplayInstances, tuple[str, ...]]:
    """Replicate ``r``'s grid offset, split, test instances and training classes."""
    cfg = run.config
    spacing = 360.0 / max(2, round(360.0 / run.train_spacing))
    offset = r * spacing / cfg.replicates if cfg.split == "sparse" else 0.0
    split = make_split(
        run.manifest,
        cfg.split,
        train_spacing=run.train_spacing,
        cross_train=cfg.cross_train,
        offset_deg=offset,
    )
    inst = group_instances(run.manifest, split)
    classes = tuple(sorted(set(run.manifest.table["label"].to_numpy()[split.train])))
    if len(classes) < 2:
        raise InvalidProblem(
            f"manifest: the training split has {len(classes)} class ({list(classes)}); "
            "need at least two"
        )
    return offset, split, inst, classes


def _fit_candidates(
    run: BenchmarkRun,
    r: int,
    data: mvc.TrainData,
    log: RunLog,
    bar: Any,
    stages: dict[str, float],
) -> dict[str, mvc.Candidate]:
    """Every candidate of the config whose descriptor is there, fitted on training only."""
    cfg = run.config
    rng = np.random.default_rng(np.random.SeedSequence([run.seed, r]))
    n_samples = cfg.n_samples or (16 if run.setting == "known" else 8)
    fitted: dict[str, mvc.Candidate] = {}
    for spec in map(mvc.candidate, cfg.candidates):
        bar.set_postfix_str(f"fit {spec.name}")
        bar.update(1)
        if spec.descriptor not in data.train_x:
            if spec.needs_colour and not data.colour:
                log.notes.append(
                    f"replicate {r}: model {spec.name} skipped: it reads colour and the "
                    "training images are grayscale"
                )
            continue
        t0 = time.perf_counter()
        try:
            fitted[spec.name] = mvc.fit_candidate(
                spec, data, n_samples=n_samples, tau=cfg.temper, rng=rng
            )
        except (Error, ImportError) as exc:
            log.notes.append(f"replicate {r}: model {spec.name} skipped: {exc}")
        stages[f"fit {spec.name}"] = time.perf_counter() - t0
    if not fitted:
        raise InvalidProblem("model: none of the candidate models could be fitted")
    return fitted


def _choose(
    run: BenchmarkRun,
    r: int,
    fitted: dict[str, mvc.Candidate],
    scores: dict[str, Any],
    classes: tuple[str, ...],
    view_deg: NDArray[np.float64],
) -> tuple[str, dict[str, Any]]:
    """The model and how it was chosen (``rule``, ``why``, ``planner_trusted``); with
    ``auto``, every candidate's held-out replay goes to its ``scores[name]["heldout"]``."""
    model = run.config.model
    if model == "auto":
        seed = int(np.random.SeedSequence([run.seed, r, 2]).generate_state(1)[0])
        n_ep = min(run.config.episodes, selection.DECISION_EPISODES)
        pose = run.setting if run.config.select_pose == "run" else "known"
        held = parallel_map(  # independent replays, each from the same seed: any order
            lambda cand: selection.decision_score(
                cand, classes, view_deg, seed=seed, setting=pose, n_episodes=n_ep
            ),
            list(fitted.values()),
        )
        for name, h in zip(fitted, held, strict=True):
            scores[name]["heldout"] = h
        decisions = {n: scores[n]["heldout"] for n in fitted}
        name, why, trusted = selection.choose_by_decisions(decisions, scores)
        return name, {"rule": "decisions", "why": why, "planner_trusted": trusted}
    if model == "logloss":
        name = selection.choose(scores, list(fitted))
        return name, {"rule": "logloss", "why": "lowest CV log-loss", "planner_trusted": None}
    if model in fitted:
        return model, {"rule": "given", "why": "--model", "planner_trusted": None}
    raise InvalidProblem(f"model {model!r} could not be fitted on this data (see notes)")


#: Policies and views of the planner-value table (item 6 of issue 23).
_PV_POLICIES = ("random", "ig-adaptive")
_PV_VIEWS = 4


def _planner_value_frames(
    run: BenchmarkRun,
    r: int,
    fitted: dict[str, mvc.Candidate],
    chosen: str,
    df: pd.DataFrame,
    rows: NDArray[np.intp],
    hyp_known: NDArray[np.intp],
    classes: tuple[str, ...],
    split: Split,
    inst: ReplayInstances,
) -> dict[str, pd.DataFrame | str]:
    """``random`` and ``ig-adaptive`` at 1..4 views with every fitted candidate on the
    replicate's planned test episodes (the chosen model's rows are the run's own), or why they
    could not run. Reported, never used to choose."""
    from activeclass.experiments.multiview.replay import replay_policies
    from activeclass.policies.registry import spec

    if not run.config.planner_table:
        return {}
    n_views = min(_PV_VIEWS, split.n_views)
    held = np.array([lab in classes for lab in inst.label])

    def one(name: str) -> pd.DataFrame | str:
        if name == chosen and set(_PV_POLICIES) <= set(df["policy"]):
            return df[df["policy"].isin(_PV_POLICIES) & (df["step"] <= n_views)]
        cand = fitted[name]
        sub = RunLog()
        try:
            f = replay_policies(
                [spec(p) for p in _PV_POLICIES],
                problems(cand, run.setting, classes, split.view_deg),
                cand.test_obs[rows],
                hyp_known,
                setting=run.setting,
                n_episodes=run.config.episodes,
                n_views=n_views,
                seed=run.seed,
                rng=np.random.default_rng(np.random.SeedSequence([run.seed, r, 1])),
                log=sub,
            )
        except Error as exc:
            return f"{type(exc).__name__}: {exc}"
        if sub.skipped:
            return "; ".join(f"{p}: {why}" for p, why in sub.skipped.items())
        f["replicate"] = r
        f["sequence"] = inst.sequence[held][f["instance"].to_numpy()]
        return f

    # the candidates' replays are independent (each its own problems and seeded streams):
    # on the machine's cores, in order
    names = list(fitted)
    return dict(zip(names, parallel_map(one, names), strict=True))


def _planner_value(reps: list[_Replicate]) -> dict[str, Any]:
    """The planner-value table: per candidate fitted in every replicate, single-view test
    accuracy, ``random`` and ``ig-adaptive`` accuracy at 1..4 views pooled over replicates, the
    views each takes to 95% within them (``None``: not within 4), their paired difference and
    its z (s.e. clustered by test sequence)."""
    out: dict[str, Any] = {}
    names = [n for n in reps[0].planner_value if all(n in rp.planner_value for rp in reps)]
    for name in names:
        parts = [rp.planner_value[name] for rp in reps]
        errors = [f for f, _ in parts if isinstance(f, str)]
        if errors:
            out[name] = {"error": errors[0]}
            continue
        f = pd.concat([p for p, _ in parts if not isinstance(p, str)], ignore_index=True)
        steps = sorted(int(k) for k in f["step"].unique())
        acc = f.groupby(["policy", "step"])["correct"].mean()
        paired = [
            p for p in stats.paired_differences(f, steps=steps) if p["policy"] == "ig-adaptive"
        ]
        curves = {p: [float(acc[p, k]) for k in steps] for p in _PV_POLICIES}
        out[name] = {
            "single_view_accuracy": float(np.mean([a for _, a in parts])),
            **curves,
            "views_to_95": {
                p: views_to_reach({"n_views": steps, "mean": c}, 0.95) for p, c in curves.items()
            },
            "difference": [p["difference"] for p in paired],
            "se": [p["se"] for p in paired],
            "z": [p["z"] for p in paired],
        }
    return out


def _predicted(reps: list[_Replicate], df: pd.DataFrame) -> dict[str, Any]:
    """The chosen model's predicted accuracy at 1..4 views beside the measured one, per policy:
    ``model`` (the mean of its own max posterior on the test episodes: what it believes its
    accuracy is), ``heldout`` (``random``/``ig-adaptive`` on its held-out training replay,
    mean over replicates) and ``measured``; with an explanation of the gaps at 2 views."""
    pol: dict[str, dict[str, list[float]]] = {}
    d = df[(df["step"] >= 1) & (df["step"] <= _PV_VIEWS)]
    for p, g in d.groupby("policy", sort=False):
        by = g.groupby("step")
        pol[str(p)] = {
            "model": (1.0 - by["expected_loss"].mean()).round(6).tolist(),
            "measured": by["correct"].mean().round(6).tolist(),
        }
    held = [rp.scores[rp.chosen].get("heldout", {}) for rp in reps]
    if all("accuracy" in h for h in held):
        for p in ("random", "ig-adaptive"):
            if p in pol:
                pol[p]["heldout"] = np.mean([h["accuracy"][p] for h in held], axis=0).tolist()
    text, over, held_low = [], False, False
    for p, rows in pol.items():
        if p not in ("random", "ig-adaptive") or len(rows["measured"]) < 2:
            continue
        gap = rows["model"][1] - rows["measured"][1]
        over |= gap > 0
        line = (
            f"{p} at 2 views: the model predicts {rows['model'][1]:.3f}, measured "
            f"{rows['measured'][1]:.3f} ({'over' if gap > 0 else 'under'}-confident by "
            f"{abs(gap):.3f})"
        )
        if "heldout" in rows:
            held_low |= rows["heldout"][1] < rows["measured"][1]
            line += f"; the held-out training replay gives {rows['heldout'][1]:.3f}"
        text.append(line)
    why = []
    if over:
        why.append(
            "where the model is over-confident it counts the views of one object as "
            "independent given the class, while their errors are correlated (a test "
            "instance's shared nuisance); tempering (--temper) corrects that only on average"
        )
    if held_low:
        why.append(
            "a held-out replay below the measured curve reflects its twice-as-wide angular "
            "gap (pessimistic about accuracy)"
        )
    explanation = (
        "; ".join(text) + "." + (" " + "; ".join(why).capitalize() + "." if why else "")
        if text
        else "No random/ig-adaptive curves to compare."
    )
    return {"policies": pol, "explanation": explanation}


def _run_replicate(run: BenchmarkRun, r: int, log: RunLog, bar: Any) -> _Replicate:
    cfg = run.config
    offset, split, inst, classes = _split(run, r)
    log.notes += [f"replicate {r}: {n}" for n in (*split.notes, *inst.notes)]
    specs = [mvc.candidate(c) for c in cfg.candidates]
    t0 = time.perf_counter()
    data = train_data(run.manifest, split, classes, descriptors_of(specs), log.notes)
    stages = {"descriptors": time.perf_counter() - t0}
    fitted = _fit_candidates(run, r, data, log, bar, stages)
    t0 = time.perf_counter()
    cidx = {c: i for i, c in enumerate(classes)}
    labels = run.manifest.table["label"].to_numpy()[split.test]
    test_label = np.array([cidx.get(c, -1) for c in labels], dtype=np.intp)
    scores = {
        k: selection.score_candidate(
            c, run.setting, test_label=test_label, test_view=split.test_view
        )
        for k, c in fitted.items()
    }
    stages["score candidates"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    chosen, how = _choose(run, r, fitted, scores, classes, split.view_deg)
    stages["choose model"] = time.perf_counter() - t0
    cand = fitted[chosen]
    keep = np.array([lab in cidx for lab in inst.label])
    rows = inst.rows[keep]
    hyp_known = np.array([cidx[lab] for lab in inst.label[keep]], dtype=np.intp)
    m = split.n_views
    n_views = m if cfg.max_views is None else min(cfg.max_views, m)
    t0 = time.perf_counter()
    probs = problems(cand, run.setting, classes, split.view_deg)
    stages["problems"] = time.perf_counter() - t0
    # the episode plan has its own stream: the same episodes whatever the models consumed
    plan_rng = np.random.default_rng(np.random.SeedSequence([run.seed, r, 1]))
    t0 = time.perf_counter()
    df = replay(run, probs, cand.test_obs[rows], hyp_known, n_views, plan_rng, log, bar)
    stages["replay"] = time.perf_counter() - t0
    df["replicate"] = r
    df["sequence"] = inst.sequence[keep][df["instance"].to_numpy()]
    df["instance"] = r * 1_000_000 + df["instance"].to_numpy()
    t0 = time.perf_counter()
    pv = _planner_value_frames(run, r, fitted, chosen, df, rows, hyp_known, classes, split, inst)
    stages["planner table"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ll, hc, truth = stats.oracle_log_lik(cand.test_ll, rows, hyp_known, len(classes), run.setting)
    oracle = stats.hindsight_oracle(ll, hc, truth, k_max=min(4, n_views))
    stages["oracle"] = time.perf_counter() - t0
    return _Replicate(
        index=r,
        offset_deg=offset,
        view_deg=split.view_deg,
        classes=classes,
        chosen=chosen,
        selection=how,
        scores=scores,
        single_view_accuracy=selection.single_view_accuracy(cand, test_label, split.test_view),
        frame=df,
        planner_value={
            k: (f, selection.single_view_accuracy(fitted[k], test_label, split.test_view))
            for k, f in pv.items()
        },
        oracle=oracle,
        n_test_instances=int(keep.sum()),
        n_train=len(split.train),
        n_test=len(split.test),
        stage_seconds=stages,
    )
