"""The multi-view benchmark: real test images replayed under the library's policies.

Pipeline (:func:`run_benchmark`):

1. read the manifest, make the split (``sparse`` by default) and group the test images into
   instances (a test sequence seen once at every view);
2. for each candidate descriptor, fit on the training images and cross-validate the 1-NN
   classifier (:func:`activeclass.experiments.multiview.model.cross_validate`); the default descriptor is
   the one with the best cross-validated accuracy;
3. fit every observation model and keep the one with the best held-out log-likelihood
   (training split only); report every model's calibration on the training folds and, for
   information only, on the test images;
4. classify every test image once (its outcome), build the known-pose or unknown-pose problem
   and replay episodes: a random test instance, a random start view, the policy chooses the
   views, the outcome at each view is the classifier's answer on the real image there;
5. write ``summary.json``, figures and ``report.md``.

Nothing here looks at test labels before step 5's scoring.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

import activeclass as ac
from activeclass.errors import InvalidProblem
from activeclass.experiments.multiview import model as mvm
from activeclass.experiments.multiview.datasets import (
    SPLIT_KINDS,
    Manifest,
    group_instances,
    load_images,
    make_split,
    read_manifest,
)
from activeclass.experiments.multiview.descriptors import DESCRIPTORS, make_descriptor
from activeclass.experiments.multiview.policies import DEFAULT_POLICIES, Sweep

__all__ = [
    "DEFAULT_POLICIES",
    "SETTINGS",
    "BenchmarkConfig",
    "run_benchmark",
    "views_to_accuracy",
]

#: Pose settings: ``known`` (hypotheses are classes) or ``unknown`` (class x pose).
SETTINGS = ("known", "unknown")
_ACCURACY_TARGETS = (0.9, 0.95)


@dataclass(frozen=True)
class BenchmarkConfig:
    """Settings of one benchmark run.

    Attributes
    ----------
    manifest : str
        Manifest CSV (see :mod:`activeclass.experiments.multiview.datasets`).
    out : str
        Output directory.
    setting : {"known", "unknown"}
        Known pose (views are absolute yaw bins) or unknown pose (hypotheses class x initial
        yaw bin, actions relative rotations).
    split : {"sparse", "interleaved", "cross", "manifest"}
    train_spacing : float
        Degrees between training viewpoints (= view bin width).
    episodes : int
        Episodes per policy.
    descriptor, model : str
        ``"auto"`` chooses on the training split; otherwise a name from
        :data:`~activeclass.experiments.multiview.descriptors.DESCRIPTORS` / :data:`~.model.MODELS`.
    policies : tuple of str
        Output names (``ig-cost-aware`` is the harness's ``cost-aware``); ``ec2`` is skipped
        when the library does not provide it.
    max_views : int or None
        Views per episode (default all ``M`` views).
    lookahead_episodes : int or None
        Episode cap for ``lookahead-*``, whose tree has ``(M * O)**2 * N`` floats per belief;
        default 300 with known pose, 24 with unknown pose (``N = n_classes * M``).
    ec2_episodes : int or None
        Episode cap for ``ec2`` (sampled edge cutting; 512 realizations per episode and step):
        default uncapped with known pose, 200 with unknown pose.
    seed : int
    cross_train : str
        Training-sequence prefix for the ``cross`` split.
    sweep_step : int
        Rotation per step of ``sweep``, in view bins.
    figures : bool
        Write PNG figures (needs matplotlib).
    """

    manifest: str
    out: str
    setting: str = "known"
    split: str = "sparse"
    train_spacing: float = 30.0
    episodes: int = 600
    descriptor: str = "auto"
    model: str = "auto"
    policies: tuple[str, ...] = DEFAULT_POLICIES
    max_views: int | None = None
    lookahead_episodes: int | None = None
    ec2_episodes: int | None = None
    seed: int = 0
    cross_train: str = "object"
    sweep_step: int = 1
    figures: bool = True

    def __post_init__(self) -> None:
        if self.setting not in SETTINGS:
            raise InvalidProblem(f"setting: expected one of {list(SETTINGS)}, got {self.setting!r}")
        if self.split not in SPLIT_KINDS:
            raise InvalidProblem(f"split: expected one of {list(SPLIT_KINDS)}, got {self.split!r}")
        if self.episodes < 1:
            raise InvalidProblem(f"episodes: must be >= 1, got {self.episodes!r}")
        if self.descriptor != "auto" and self.descriptor not in DESCRIPTORS:
            raise InvalidProblem(
                f"descriptor: expected 'auto' or one of {list(DESCRIPTORS)}, got {self.descriptor!r}"
            )
        if self.model != "auto" and self.model not in mvm.MODELS:
            raise InvalidProblem(
                f"model: expected 'auto' or one of {list(mvm.MODELS)}, got {self.model!r}"
            )
        if self.max_views is not None and self.max_views < 1:
            raise InvalidProblem(f"max_views: must be >= 1, got {self.max_views!r}")


# -- policies and replay --------------------------------------------------------------------


def _make_policy(name: str, sweep_step: int) -> ac.policies.Policy | None:
    """The policy behind an output name; ``None`` when the library lacks it."""
    from activeclass import policies as acp

    if name == "sweep":
        return Sweep(sweep_step)
    if name == "ig-cost-aware":
        pol = acp.make("cost-aware")
        pol.name = "ig-cost-aware"
        return pol
    try:
        return acp.make(name)
    except InvalidProblem:
        if name == "ec2":
            return None
        raise


def views_to_accuracy(accuracy: Sequence[float], target: float) -> int | None:
    """Smallest number of views whose mean accuracy reaches ``target`` (None if never)."""
    hit = np.flatnonzero(np.asarray(accuracy) >= target - 1e-12)
    return int(hit[0]) + 1 if hit.size else None


# -- the run --------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Fitted:
    classes: tuple[str, ...]
    descriptor: str
    descriptor_cv: dict[str, float]
    model: mvm.ModelFit
    models: dict[str, mvm.ModelFit]
    test_pred: NDArray[np.intp]
    test_label: NDArray[np.intp]
    test_calibration: dict[str, dict[str, Any]]
    notes: tuple[str, ...] = field(default=())


def _fit(manifest: Manifest, split: Any, cfg: BenchmarkConfig) -> _Fitted:
    t = manifest.table
    classes = tuple(sorted(set(t["label"].to_numpy()[split.train])))
    cidx = {c: i for i, c in enumerate(classes)}
    c_n, m_n = len(classes), split.n_views
    paths = t["path"].to_numpy()
    train_imgs = load_images(paths[split.train])
    test_imgs = load_images(paths[split.test])
    lab = np.array([cidx[c] for c in t["label"].to_numpy()[split.train]], dtype=np.intp)
    seq = t["sequence"].to_numpy()[split.train].astype(str)
    yaw = t["view_deg"].to_numpy()[split.train]
    notes: list[str] = []
    cands = list(DESCRIPTORS) if cfg.descriptor == "auto" else [cfg.descriptor]
    fitted: dict[str, tuple[Any, NDArray[np.float64], mvm.CVRecords]] = {}
    for name in cands:
        try:
            desc = make_descriptor(name).fit(train_imgs)
            feats = desc.transform(train_imgs)
        except ImportError as exc:
            notes.append(f"descriptor {name} skipped: {exc}")
            continue
        rec = mvm.cross_validate(feats, lab, split.train_view, seq, yaw, n_classes=c_n, n_views=m_n)
        fitted[name] = (desc, feats, rec)
    if not fitted:
        raise InvalidProblem("descriptor: none of the candidate descriptors could be computed")
    descriptor_cv = {k: v[2].accuracy for k, v in fitted.items()}
    chosen = max(descriptor_cv, key=lambda k: descriptor_cv[k])
    desc, feats, rec = fitted[chosen]
    models = {k: mvm.fit_model(k, rec, n_classes=c_n, n_views=m_n) for k in mvm.MODELS}
    model_name = (
        max(models, key=lambda k: models[k].cv_loglik) if cfg.model == "auto" else cfg.model
    )
    # Test images: classified once; labels are used only for scoring from here on.
    test_feats = desc.transform(test_imgs)
    test_pred = np.argmin(mvm.class_distances(feats, lab, test_feats, c_n), axis=1).astype(np.intp)
    test_label = np.array(
        [cidx.get(c, -1) for c in t["label"].to_numpy()[split.test]], dtype=np.intp
    )
    calib = {}
    for k, f in models.items():
        rel, ll, acc = mvm.reliability(f.likelihood, split.test_view, test_pred, test_label)
        calib[k] = {"loglik": ll, "ece": rel.ece, "map_accuracy": acc, "reliability": rel}
    return _Fitted(
        classes,
        chosen,
        descriptor_cv,
        models[model_name],
        models,
        test_pred,
        test_label,
        calib,
        tuple(notes),
    )


def _episode_plan(
    n_instances: int, n_starts: int, n_episodes: int, rng: np.random.Generator
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Random (instance, start view) per episode, balanced over instances."""
    inst = rng.permutation(np.resize(rng.permutation(n_instances), n_episodes))
    return inst.astype(np.intp), rng.integers(n_starts, size=n_episodes).astype(np.intp)


def _run_policies(
    cfg: BenchmarkConfig,
    fit: _Fitted,
    view_deg: NDArray[np.float64],
    obs_known: NDArray[np.intp],
    hyp_known: NDArray[np.intp],
    n_views: int,
    timings: dict[str, float],
    notes: list[str],
) -> pd.DataFrame:
    """Replay the episode plan under every policy with :func:`activeclass.evaluate`.

    The plan draws a test instance and a start view per episode; the recorded outcomes of
    episode ``e`` are passed as replay instance ``e`` so that every policy faces the same
    episodes (common random numbers). Known pose: one problem per start view (the first view
    costs the rotation from there). Unknown pose: one problem; the start view is part of the
    true hypothesis (class, initial yaw bin).
    """
    lik = fit.model.likelihood
    m = len(view_deg)
    plan_rng = np.random.default_rng(np.random.SeedSequence(cfg.seed).spawn(1)[0])
    inst, start = _episode_plan(len(obs_known), m, cfg.episodes, plan_rng)
    if cfg.setting == "unknown":
        problem_u = mvm.unknown_pose_problem(lik, fit.classes, view_deg)
        obs_u, hyp_u, _ = mvm.unknown_pose_observations(obs_known, hyp_known)
    frames = []
    for name in cfg.policies:
        policy = _make_policy(name, cfg.sweep_step)
        if policy is None:
            notes.append(f"policy {name} is not available in this version of the library; skipped")
            continue
        n_ep = cfg.episodes
        cap = _episode_cap(cfg, name)
        if cap is not None and cap < n_ep:
            n_ep = cap
            notes.append(
                f"{name}: the first {n_ep} episodes of the plan, not {cfg.episodes}, "
                "to keep the run short"
            )
        t0 = time.perf_counter()
        groups = (
            [
                (
                    mvm.known_pose_problem(lik, fit.classes, view_deg, start_view=int(s)),
                    np.flatnonzero(start[:n_ep] == s),
                )
                for s in np.unique(start[:n_ep])
            ]
            if cfg.setting == "known"
            else [(problem_u, np.arange(n_ep))]
        )
        for problem, sel in groups:
            if cfg.setting == "known":
                obs, hyp = obs_known[inst[sel]], hyp_known[inst[sel]]
            else:
                rows = inst[sel] * m + start[sel]
                obs, hyp = obs_u[rows], hyp_u[rows]
            df = ac.evaluate(
                problem,
                [policy],
                n_views=n_views,
                n_episodes=len(sel),
                seed=cfg.seed,
                hypotheses=hyp,
                observations=obs,
                random_orderings=1,
            )
            e = df["episode"].to_numpy()
            df["episode"] = sel[e]
            df["instance"] = inst[sel][e]
            df["start_view"] = start[sel][e]
            frames.append(df)
        timings[name] = time.perf_counter() - t0
    out = pd.concat(frames, ignore_index=True)
    return _carry_forward(out[out["step"] >= 1], n_views)


def _episode_cap(cfg: BenchmarkConfig, name: str) -> int | None:
    """How many episodes of the plan an expensive policy runs (None: all)."""
    known = cfg.setting == "known"
    if name.startswith("lookahead"):
        return (
            cfg.lookahead_episodes if cfg.lookahead_episodes is not None else (300 if known else 24)
        )
    if name == "ec2":
        return cfg.ec2_episodes if cfg.ec2_episodes is not None else (None if known else 200)
    return None


def _carry_forward(df: pd.DataFrame, n_views: int) -> pd.DataFrame:
    """Give every episode a row for each step ``1..n_views``.

    A policy that stops early (``ec2`` once it sees no weight left to cut) keeps its last
    decision, loss and cost for the remaining steps (``view``/``outcome`` -1, ``stopped``
    True); without this the curves would average only the episodes still running.
    """
    order = list(dict.fromkeys(df["policy"]))  # keep the policies in the order they ran
    df = df.assign(policy=pd.Categorical(df["policy"], categories=order, ordered=True))
    df = df.sort_values(["policy", "episode", "step"])
    keys = df[["policy", "episode"]].drop_duplicates()
    full = keys.loc[keys.index.repeat(n_views)].reset_index(drop=True)
    full["step"] = np.tile(np.arange(1, n_views + 1), len(keys))
    merged = full.merge(df, on=["policy", "episode", "step"], how="left", indicator=True)
    merged["stopped"] = merged.pop("_merge").to_numpy() == "left_only"
    fill = [c for c in merged.columns if c not in ("policy", "episode", "step", "stopped")]
    merged[fill] = merged.groupby(["policy", "episode"], sort=False)[fill].ffill()
    merged.loc[merged["stopped"], ["view", "outcome"]] = -1
    for c in ("view", "outcome", "instance", "hypothesis", "decision", "start_view"):
        if c in merged.columns:
            merged[c] = merged[c].astype(np.intp)
    merged["correct"] = merged["correct"].astype(bool)
    merged["policy"] = merged["policy"].astype(str)
    return merged


def _curves(df: pd.DataFrame, experiment: str, test_object: str) -> list[dict[str, Any]]:
    """Mean and sd over episodes per (policy, metric, step).

    ``se`` is a cluster standard error with the test instance as the cluster (the sd over
    instances of their mean, over the square root of their number): deterministic policies
    replay the same few instances many times, so episodes are not independent draws.
    """
    curves = []
    for pol, g in df.groupby("policy", sort=False):
        by = g.groupby("step")
        per_inst = g.groupby(["step", "instance"])
        for metric, col in (
            ("accuracy", "correct"),
            ("expected_loss", "expected_loss"),
            ("rotation_cost_deg", "cost"),
        ):
            vals = by[col]
            mean = vals.mean().to_numpy(dtype=float)
            sd = vals.std(ddof=0).to_numpy(dtype=float)
            inst_mean = per_inst[col].mean().groupby(level="step")
            se = (inst_mean.std(ddof=1) / np.sqrt(inst_mean.count())).fillna(0.0).to_numpy()
            curves.append(
                {
                    "experiment": experiment,
                    "test_object": test_object,
                    "policy": str(pol),
                    "metric": metric,
                    "n_views": by.size().index.astype(int).tolist(),
                    "mean": [round(float(x), 6) for x in mean],
                    "sd": [round(float(x), 6) for x in sd],
                    "se": [round(float(x), 6) for x in se],
                    "n_episodes": vals.count().astype(int).tolist(),
                    "n_instances": int(g["instance"].nunique()),
                }
            )
    return curves


def _headline(curves: list[dict[str, Any]], single_view: float) -> dict[str, Any]:
    acc = {c["policy"]: c["mean"] for c in curves if c["metric"] == "accuracy"}
    cost = {c["policy"]: c["mean"] for c in curves if c["metric"] == "rotation_cost_deg"}
    return {
        "views_to_accuracy": {
            p: {str(t): views_to_accuracy(a, t) for t in _ACCURACY_TARGETS} for p, a in acc.items()
        },
        "accuracy_at": {
            p: {str(k): (a[k - 1] if len(a) >= k else None) for k in (1, 3, 5)}
            for p, a in acc.items()
        },
        "rotation_cost_deg_at": {
            p: {str(k): (c[k - 1] if len(c) >= k else None) for k in (1, 3, 5)}
            for p, c in cost.items()
        },
        "single_view_accuracy": single_view,
    }


def _per_class(
    df: pd.DataFrame, hyp_class: NDArray[np.intp], classes: Sequence[str], steps: Sequence[int]
) -> pd.DataFrame:
    g = df[df["step"].isin(steps)].copy()
    g["class"] = np.asarray(classes)[hyp_class[g["hypothesis"].to_numpy()]]
    return g.pivot_table(
        index="class", columns=["policy", "step"], values="correct", aggfunc="mean"
    )


def run_benchmark(cfg: BenchmarkConfig) -> dict[str, Any]:
    """Run the benchmark and write ``summary.json``, ``report.md``, ``episodes.csv.gz`` and
    figures to ``cfg.out``. Returns the summary dictionary."""
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    manifest = read_manifest(cfg.manifest)
    split = make_split(
        manifest, cfg.split, train_spacing=cfg.train_spacing, cross_train=cfg.cross_train
    )
    inst = group_instances(manifest, split)
    fit = _fit(manifest, split, cfg)
    c_n, m = len(fit.classes), split.n_views
    notes = [*split.notes, *inst.notes, *fit.notes]
    known = fit.test_label >= 0
    single_view = float(np.mean(fit.test_pred[known] == fit.test_label[known]))
    cidx = {c: i for i, c in enumerate(fit.classes)}
    keep = np.array([lab in cidx for lab in inst.label])
    obs_known = fit.test_pred[inst.rows[keep]]
    hyp_known = np.array([cidx[lab] for lab in inst.label[keep]], dtype=np.intp)
    n_views = m if cfg.max_views is None else min(cfg.max_views, m)
    timings: dict[str, float] = {}
    df = _run_policies(cfg, fit, split.view_deg, obs_known, hyp_known, n_views, timings, notes)
    hyp_class = np.arange(c_n) if cfg.setting == "known" else np.repeat(np.arange(c_n), m)
    experiment = f"multiview-{cfg.setting}-{cfg.split}"
    curves = _curves(df, experiment, "all")
    headline = _headline(curves, single_view)
    taken = df[~df["stopped"]].groupby(["policy", "episode"]).size().groupby(level="policy").mean()
    headline["mean_views_taken"] = {str(p): round(float(v), 3) for p, v in taken.items()}
    info = mvm.informativeness(fit.model.likelihood)  # (C, M)
    conf_mat = np.zeros((c_n, c_n), dtype=int)
    np.add.at(conf_mat, (fit.test_label[known], fit.test_pred[known]), 1)
    per_class_sv = conf_mat.diagonal() / np.maximum(conf_mat.sum(axis=1), 1)
    summary: dict[str, Any] = {
        "config": asdict(cfg),
        "dataset": {
            "n_images": len(manifest),
            "n_classes": c_n,
            "classes": list(fit.classes),
            "n_views": m,
            "view_deg": split.view_deg.tolist(),
            "spacing_deg": split.spacing,
            "n_train": len(split.train),
            "n_test": len(split.test),
            "n_test_instances": len(obs_known),
            "n_hypotheses": c_n * (m if cfg.setting == "unknown" else 1),
        },
        "split": {
            "kind": split.kind,
            "single_view_accuracy": single_view,
            "per_class_single_view_accuracy": dict(
                zip(fit.classes, per_class_sv.tolist(), strict=True)
            ),
        },
        "descriptor": {"chosen": fit.descriptor, "cv_accuracy": fit.descriptor_cv},
        "observation_model": {
            "chosen": fit.model.name,
            "models": {
                k: {
                    "params": f.params,
                    "cv_loglik": f.cv_loglik,
                    "cv_ece": f.cv_reliability.ece,
                    "cv_map_accuracy": f.cv_map_accuracy,
                    "test_loglik": fit.test_calibration[k]["loglik"],
                    "test_ece": fit.test_calibration[k]["ece"],
                    "test_map_accuracy": fit.test_calibration[k]["map_accuracy"],
                    "ig_from_prior_per_view": mvm.informativeness(f.likelihood)
                    .mean(axis=0)
                    .tolist(),
                }
                for k, f in fit.models.items()
            },
        },
        "informativeness": {c: info[i].tolist() for i, c in enumerate(fit.classes)},
        "confusion_matrix": conf_mat.tolist(),
        "diagnostics": _diagnostics(obs_known, hyp_known, fit, split.test_view),
        "comparisons": _comparisons(df, curves),
        "curves": curves,
        "headline": headline,
        "timings_s": {k: round(v, 2) for k, v in timings.items()},
        "notes": notes,
    }
    df.to_csv(out / "episodes.csv.gz", index=False)
    figures: list[str] = []
    if cfg.figures:
        try:
            from activeclass.experiments.multiview import figures as mvf

            figures = mvf.write_figures(out, summary, fit, split)
        except ImportError as exc:
            notes.append(f"figures skipped: {exc}")
    summary["figures"] = figures
    per_class = _per_class(df, hyp_class, fit.classes, (1, 3))
    summary["timings_s"]["total"] = round(time.perf_counter() - t_start, 2)
    # CPU seconds of this process (all threads): the wall time inflates on a shared machine.
    summary["timings_s"]["total_cpu"] = round(time.process_time() - cpu_start, 2)
    from activeclass.report import write_summary

    extra = {k: v for k, v in summary.items() if k not in ("curves", "headline")}
    # write_summary makes numpy scalars JSON types and NaN/inf null (report.to_jsonable)
    write_summary(
        out / "summary.json", summary["curves"], summary["headline"], seed=cfg.seed, **extra
    )
    (out / "report.md").write_text(_report(summary, per_class, conf_mat, fit))
    return summary


def _fmt(x: float | None, digits: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def _report(
    summary: dict[str, Any], per_class: pd.DataFrame, conf_mat: NDArray[np.int_], fit: _Fitted
) -> str:
    cfg, ds, hl = summary["config"], summary["dataset"], summary["headline"]
    om = summary["observation_model"]
    lines = [
        f"# Multi-view active classification: {cfg['setting']} pose, {cfg['split']} split",
        "",
        f"Manifest `{cfg['manifest']}`: {ds['n_images']} images, {ds['n_classes']} classes; "
        f"{ds['n_views']} views {ds['spacing_deg']:g} deg apart; {ds['n_train']} training and "
        f"{ds['n_test']} test images; {ds['n_test_instances']} test instances; "
        f"{ds['n_hypotheses']} hypotheses; {cfg['episodes']} episodes per policy (seed {cfg['seed']}).",
        "",
        f"**Single-view accuracy of the split** (1-NN on `{summary['descriptor']['chosen']}` "
        f"descriptors, test images): **{summary['split']['single_view_accuracy']:.3f}**.",
        "",
        "## Headline",
        "",
        "| policy | acc@1 | acc@3 | acc@5 | views to 90% | views to 95% | rotation@3 (deg) "
        "| views taken (mean) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p, a in hl["accuracy_at"].items():
        v = hl["views_to_accuracy"][p]
        c = hl["rotation_cost_deg_at"][p]
        lines.append(
            f"| {p} | {_fmt(a['1'])} | {_fmt(a['3'])} | {_fmt(a['5'])} | "
            f"{v['0.9'] if v['0.9'] is not None else 'never'} | "
            f"{v['0.95'] if v['0.95'] is not None else 'never'} | {_fmt(c['3'], 0)} | "
            f"{_fmt(hl['mean_views_taken'].get(p), 2)} |"
        )
    lines += [
        "",
        "Accuracy after k views is that of the Bayes decision after k views (mean over "
        "episodes; error bars in the figure are cluster standard errors over test instances). "
        "A policy that stops early (ec2, once its samples agree on the all-views decision) keeps "
        "its decision for the remaining steps; the last column counts the views it took.",
        "",
        _verdict(summary),
        "",
        _why(summary),
        "",
        "## Descriptor and observation model (training split only)",
        "",
        "Cross-validated 1-NN accuracy per descriptor (held-out training viewpoints predicted "
        "from their neighbours): "
        + ", ".join(f"{k} {v:.3f}" for k, v in summary["descriptor"]["cv_accuracy"].items())
        + f"; chosen: `{summary['descriptor']['chosen']}`.",
        "",
        "| model | params | CV log-lik | CV ECE | CV MAP acc | test log-lik | test ECE | test MAP acc |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, v in om["models"].items():
        mark = " (chosen)" if k == om["chosen"] else ""
        params = ", ".join(f"{a}={b:g}" for a, b in v["params"].items())
        lines.append(
            f"| {k}{mark} | {params} | {v['cv_loglik']:.3f} | {v['cv_ece']:.3f} | "
            f"{v['cv_map_accuracy']:.3f} | {v['test_loglik']:.3f} | {v['test_ece']:.3f} | "
            f"{v['test_map_accuracy']:.3f} |"
        )
    lines += [
        "",
        "Log-likelihoods are nats per observation; ECE is the expected calibration error "
        "of the single-view posterior (uniform prior). Test columns are reported, never used "
        "to choose. The cross-validation predicts a viewpoint from neighbours one full spacing "
        "away, twice the gap of a `sparse` test image, so its likelihoods are cautious: test "
        "ECE well above CV ECE with test accuracy above CV accuracy means under-confidence.",
        "",
    ]
    ig = np.asarray(om["models"][om["chosen"]]["ig_from_prior_per_view"])
    info = np.asarray([summary["informativeness"][c] for c in fit.classes])
    lines += [
        "## Informativeness of views",
        "",
        f"Information gain of each view from the uniform prior: min {ig.min():.3f}, max "
        f"{ig.max():.3f} nats (max possible {math.log(len(fit.classes)):.3f}). Per class "
        "(expected log-likelihood ratio of the truth, nats), the three least and the three most view-dependent (relative range over views):",
        "",
    ]
    spread = (info.max(axis=1) - info.min(axis=1)) / np.maximum(info.mean(axis=1), 1e-12)
    order = np.argsort(spread)
    lines += [
        "| class | min over views | max over views | weakest view (deg) |",
        "|---|---|---|---|",
    ]
    for i in [*order[:3], *order[-3:]]:
        lines.append(
            f"| {fit.classes[i]} | {info[i].min():.3f} | {info[i].max():.3f} | "
            f"{ds['view_deg'][int(np.argmin(info[i]))]:g} |"
        )
    lines += [
        "",
        "## Per-class accuracy",
        "",
        "Single-view 1-NN accuracy per class, and the policies' accuracy after 1 and 3 views:",
        "",
    ]
    cols = list(per_class.columns)
    lines.append("| class | 1-NN | " + " | ".join(f"{p}@{s}" for p, s in cols) + " |")
    lines.append("|---|---|" + "---|" * len(cols))
    sv = summary["split"]["per_class_single_view_accuracy"]
    for c in fit.classes:
        vals = [per_class.loc[c, col] if c in per_class.index else float("nan") for col in cols]
        lines.append(f"| {c} | {sv[c]:.2f} | " + " | ".join(f"{v:.2f}" for v in vals) + " |")
    lines += ["", "## Single-view confusion matrix (test images; rows true, columns predicted)", ""]
    short = [c[:10] for c in fit.classes]
    lines.append("| true \\ pred | " + " | ".join(short) + " |")
    lines.append("|---|" + "---|" * len(short))
    for i, c in enumerate(fit.classes):
        lines.append(f"| {c} | " + " | ".join(str(int(x)) for x in conf_mat[i]) + " |")
    if summary["notes"]:
        lines += ["", "## Notes", "", *[f"- {n}" for n in summary["notes"]]]
    lines += [
        "",
        "## Figures",
        "",
        *[f"![{f}]({f})" for f in summary.get("figures", [])],
        "",
        f"Timings (s): {summary['timings_s']}.",
        "",
        "Data: M. Valdenegro-Toro et al., Marine Debris Forward-Looking Sonar Datasets, "
        "arXiv:2503.22880 (when the turntable set is used).",
        "",
    ]
    return "\n".join(lines)


def _comparisons(df: pd.DataFrame, curves: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Best active vs best passive policy at 2, 3 and 4 views, paired by episode.

    Both policies replay the same planned episodes; the difference is taken on the episodes
    both ran, and its standard error clusters episodes by test instance.
    """
    acc = {c["policy"]: c["mean"] for c in curves if c["metric"] == "accuracy"}
    passive = [p for p in ("random", "sweep") if p in acc]
    active = [p for p in acc if p not in passive]
    out: list[dict[str, Any]] = []
    if not passive or not active:
        return out
    for k in (2, 3, 4):
        if k > min(len(a) for a in acc.values()):
            break
        best_p = max(passive, key=lambda p: acc[p][k - 1])
        best_a = max(active, key=lambda p: acc[p][k - 1])
        at_k = df[df["step"] == k]
        pa = at_k[at_k["policy"] == best_a].set_index("episode")
        pp = at_k[at_k["policy"] == best_p].set_index("episode")
        common = pa.index.intersection(pp.index)
        d = pa.loc[common, "correct"].astype(float) - pp.loc[common, "correct"].astype(float)
        per_inst = d.groupby(pa.loc[common, "instance"]).mean()
        se = float(per_inst.std(ddof=1) / np.sqrt(len(per_inst))) if len(per_inst) > 1 else 0.0
        out.append(
            {
                "n_views": k,
                "active": best_a,
                "passive": best_p,
                "accuracy_active": float(acc[best_a][k - 1]),
                "accuracy_passive": float(acc[best_p][k - 1]),
                "paired_difference": float(d.mean()),
                "paired_se": se,
                "n_episodes": len(common),
                "n_instances": len(per_inst),
            }
        )
    return out


def _verdict(summary: dict[str, Any]) -> str:
    """A plain sentence on whether the active policies beat the passive ones."""
    parts = []
    for c in summary.get("comparisons", []):
        diff, noise = c["paired_difference"], 2 * c["paired_se"]
        word = "better than" if diff > noise else ("worse than" if diff < -noise else "level with")
        parts.append(
            f"at {c['n_views']} views the best active policy ({c['active']}, "
            f"{c['accuracy_active']:.3f}) is {word} the best passive one ({c['passive']}, "
            f"{c['accuracy_passive']:.3f}; paired difference {diff:+.3f} on "
            f"{c['n_episodes']} common episodes, 2 s.e. {noise:.3f} over "
            f"{c['n_instances']} test instances)"
        )
    if not parts:
        return ""
    return "**Does choosing views help?** " + "; ".join(parts) + "."


def _diagnostics(
    obs: NDArray[np.intp], hyp: NDArray[np.intp], fit: _Fitted, test_view: NDArray[np.intp]
) -> dict[str, Any]:
    """Numbers that explain whether view choice can help (computed after all choices)."""
    right = obs == hyp[:, None]  # (instances, views): the classifier right at that view?
    frac = right.mean(axis=1)
    ig = mvm.informativeness(fit.model.likelihood).mean(axis=0)
    per_view_acc = right.mean(axis=0)
    return {
        "ig_from_prior_min": float(ig.min()),
        "ig_from_prior_max": float(ig.max()),
        "test_accuracy_per_view": per_view_acc.tolist(),
        "corr_ig_vs_test_accuracy_per_view": (
            float(np.corrcoef(ig, per_view_acc)[0, 1])
            if ig.std() > 0 and per_view_acc.std() > 0
            else None
        ),
        "instances": len(obs),
        "instances_right_at_every_view": int((frac == 1.0).sum()),
        "instances_wrong_at_most_views": int((frac < 0.5).sum()),
    }


def _why(summary: dict[str, Any]) -> str:
    d = summary["diagnostics"]
    om = summary["observation_model"]["models"][summary["observation_model"]["chosen"]]
    corr = d["corr_ig_vs_test_accuracy_per_view"]
    return (
        "**Why.** Planning can only help where views differ and the model knows which ones do: "
        f"the information gain of a view from the prior ranges over {d['ig_from_prior_min']:.3f}"
        f"-{d['ig_from_prior_max']:.3f} nats across views; the correlation between a view's "
        "predicted information and the classifier's measured test accuracy there is "
        f"{'n/a' if corr is None else f'{corr:+.2f}'}. Of {d['instances']} test instances, "
        f"{d['instances_right_at_every_view']} are classified right from every view (nothing to "
        f"choose) and {d['instances_wrong_at_most_views']} wrong from most views (errors that "
        "repeat across views of one object, which no choice of views and no independent-"
        "observation fusion undoes). The model is "
        f"{'under' if om['test_ece'] > om['cv_ece'] and om['test_map_accuracy'] > om['cv_map_accuracy'] else 'not under'}"
        f"-confident on test images (ECE {om['test_ece']:.2f} vs {om['cv_ece']:.2f} in training "
        "cross-validation), so beliefs sharpen more slowly than the evidence warrants."
    )
