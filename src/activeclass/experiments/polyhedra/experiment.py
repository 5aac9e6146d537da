"""End-to-end reproduction of Section 5.1: platonic solids seen in noisy depth maps.

Pipeline (every stage seeded from one ``seed`` through ``SeedSequence.spawn``):

1. render the five solids from every viewpoint (noise-free depth maps);
2. extract template features from the noise-free maps;
3. training set: ``n_train`` noisy renders per (class, view), matched against every class's
   template at that view -> expected correct/false correspondences and the observation model;
4. test set: ``n_test`` further noisy renders per (class, view); noisy render ``r`` of a test
   object at all views is *instance* ``r``, replayed through :func:`activeclass.evaluate`;
5. experiment 4a (cube vs tetrahedron) and 4b (all five solids), figures, ``summary.json`` and
   ``report.md``.

Stages 1-4 are cached on disk (``.npz``), keyed by a SHA-256 of every parameter they depend on
(including the OpenCV version and the detector that ran).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from activeclass.errors import InvalidProblem
from activeclass.experiments.polyhedra.correspondence import (
    CorrespondenceTable,
    ObservationFit,
    extract_templates,
    fit_observation_model,
    matched_keypoints,
    measure_correspondences,
    outcomes,
)
from activeclass.experiments.polyhedra.features import (
    Features,
    depth_to_intensity,
    resolve_detector,
)
from activeclass.experiments.polyhedra.geometry import (
    SOLID_NAMES,
    Camera,
    Viewpoints,
    add_noise,
    platonic_solid,
    render,
)

__all__ = ["PAPER", "PolyhedraConfig", "Summary", "run"]

#: Bumped whenever a cached stage's computation changes.
CACHE_VERSION = 1

#: The paper's claims for Section 5.1, set beside ours in the report.
PAPER = {
    "ig_gain_over_random": 0.35,
    "ig_gain_note": "as much as a 35% increase in correct feature correspondences with limited "
    "views (cube vs tetrahedron, 24 views)",
    "adaptivity_two_classes": "adaptive view selection does not provide much benefit over the "
    "non-adaptive technique",
    "adaptivity_five_classes": "the adaptive policy outperforms both random view selection and "
    "the non-adaptive policy the majority of the time; particularly significant for the "
    "tetrahedron; not true at all data points",
    "detector": "SURF (OpenCV)",
}

TWO_CLASSES: tuple[str, ...] = ("tetrahedron", "cube")


@dataclass(frozen=True)
class PolyhedraConfig:
    """Every setting of the polyhedra experiment.

    Attributes
    ----------
    resolution, fov_deg, distance : camera (pixels, degrees, metres), see
        :class:`~activeclass.experiments.polyhedra.geometry.Camera`.
    n_azimuths, elevations_deg : viewpoints, see :class:`~activeclass.experiments.polyhedra.geometry.Viewpoints`.
    sigma : float
        Depth noise of training and test renders, metres.
    detector : {"auto", "surf", "sift", "orb"}
    ratio : float
        Lowe ratio-test threshold.
    max_offset_px : float or None
        Optional spatial gate on correspondences (off by default).
    n_train, n_test : int
        Noisy renders per (class, view) for learning and for testing.
    n_random : int
        Random orderings per test instance.
    alpha : float
        Additive smoothing of the learned confusion model.
    test_objects : tuple of str
        True classes of the test instances.
    extras : bool
        Also run ``ec2`` (when the policy registry has it) and ``lookahead-2``.
    """

    resolution: int = 128
    fov_deg: float = 45.0
    distance: float = 3.0
    n_azimuths: int = 8
    elevations_deg: tuple[float, ...] = (-30.0, 0.0, 30.0)
    sigma: float = 0.25
    detector: str = "auto"
    ratio: float = 0.8
    max_offset_px: float | None = None
    n_train: int = 30
    n_test: int = 50
    n_random: int = 100
    alpha: float = 1.0
    test_objects: tuple[str, ...] = ("cube", "tetrahedron")
    extras: bool = True

    @classmethod
    def quick(cls, **overrides: Any) -> PolyhedraConfig:
        """Reduced repetitions (same geometry and views) for a run of about a minute."""
        base: dict[str, Any] = {"n_train": 12, "n_test": 12, "n_random": 25}
        base.update(overrides)
        return cls(**base)

    def __post_init__(self) -> None:
        for name in ("n_train", "n_test", "n_random"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InvalidProblem(f"{name} must be a positive integer, got {value!r}")
        for i, obj in enumerate(self.test_objects):
            if obj not in SOLID_NAMES:
                raise InvalidProblem(f"test_objects[{i}] = {obj!r} is not one of {SOLID_NAMES}")
        if self.depth_range[0] <= 0:
            raise InvalidProblem(
                f"distance must exceed 1 m (the circumradius), got {self.distance}"
            )

    @property
    def camera(self) -> Camera:
        """The :class:`Camera` of these settings."""
        return Camera(resolution=self.resolution, fov_deg=self.fov_deg, distance=self.distance)

    @property
    def views(self) -> Viewpoints:
        """The :class:`Viewpoints` of these settings."""
        return Viewpoints(n_azimuths=self.n_azimuths, elevations_deg=tuple(self.elevations_deg))

    @property
    def depth_range(self) -> tuple[float, float]:
        """(near, far) of the depth-to-intensity mapping: the unit bounding sphere's extent."""
        return self.distance - 1.0, self.distance + 1.0


@dataclass(frozen=True)
class Summary:
    """What :func:`run` produced.

    Attributes
    ----------
    out_dir : Path
        ``<out>/polyhedra``.
    curves : list of dict
        ``{experiment, test_object, policy, metric, n_views, mean, sd}`` per line.
    headline : dict
        The numbers set beside the paper's.
    files : tuple of Path
        Every file written.
    wall_time_s : float
    """

    out_dir: Path
    curves: list[dict[str, Any]] = field(repr=False)
    headline: dict[str, Any] = field(repr=False)
    files: tuple[Path, ...] = ()
    wall_time_s: float = 0.0


# --------------------------------------------------------------------------- cache


class _Cache:
    """``.npz`` files named by a SHA-256 of their parameters; ``root=None`` disables caching."""

    def __init__(self, root: Path | None) -> None:
        self.root = root
        self.hits: list[str] = []
        if root is not None:
            root.mkdir(parents=True, exist_ok=True)

    @staticmethod
    def key(params: dict[str, Any]) -> str:
        text = json.dumps(params, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:24]

    def load(self, stage: str, params: dict[str, Any]) -> dict[str, np.ndarray] | None:
        if self.root is None:
            return None
        path = self.root / f"{stage}-{self.key(params)}.npz"
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError):  # a truncated or foreign file: recompute
            return None
        self.hits.append(stage)
        return arrays

    def save(self, stage: str, params: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
        if self.root is None:
            return
        path = self.root / f"{stage}-{self.key(params)}.npz"
        tmp = path.with_name(path.name + ".tmp.npz")
        save: Any = np.savez_compressed  # numpy's stub mistypes **arrays
        save(tmp, **arrays)
        tmp.replace(path)


def _cv2_version() -> str:
    try:
        import cv2
    except ImportError:
        return "none"
    return str(cv2.__version__)


def _render_params(cfg: PolyhedraConfig) -> dict[str, Any]:
    return {
        "v": CACHE_VERSION,
        "solids": list(SOLID_NAMES),
        "camera": asdict(cfg.camera),
        "views": asdict(cfg.views),
    }


def _feature_params(cfg: PolyhedraConfig, detector: str) -> dict[str, Any]:
    return {
        **_render_params(cfg),
        "detector": detector,
        "cv2": _cv2_version(),
        "depth_range": cfg.depth_range,
    }


def _clean_depths(cfg: PolyhedraConfig, cache: _Cache) -> np.ndarray:
    params = _render_params(cfg)
    hit = cache.load("render", params)
    if hit is not None:
        return hit["depth"]
    depth = np.stack([render(platonic_solid(n), cfg.camera, cfg.views) for n in SOLID_NAMES])
    stored = depth.astype(np.float32)  # the cached precision: a later hit gives the same values
    cache.save("render", params, {"depth": stored})
    return stored.astype(np.float64)


def _templates(
    cfg: PolyhedraConfig, clean: np.ndarray, detector: str, cache: _Cache
) -> list[list[Features]]:
    params = _feature_params(cfg, detector)
    hit = cache.load("templates", params)
    n_c, n_v = clean.shape[:2]
    if hit is not None:
        bounds = hit["bounds"]
        out = []
        for i in range(n_c * n_v):
            s = slice(int(bounds[i]), int(bounds[i + 1]))
            out.append(Features(hit["points"][s], hit["sizes"][s], hit["desc"][s], detector))
        return [out[c * n_v : (c + 1) * n_v] for c in range(n_c)]
    near, far = cfg.depth_range
    templates = extract_templates(clean, detector=detector, near=near, far=far)
    flat = [f for per in templates for f in per]
    bounds = np.cumsum([0] + [len(f) for f in flat])
    cache.save(
        "templates",
        params,
        {
            "bounds": bounds,
            "points": np.concatenate([f.points for f in flat]),
            "sizes": np.concatenate([f.sizes for f in flat]),
            "desc": np.concatenate([f.descriptors for f in flat]),
        },
    )
    return templates


def _table(
    cfg: PolyhedraConfig,
    role: str,
    clean: np.ndarray,
    templates: list[list[Features]],
    detector: str,
    n_renders: int,
    seed_seq: np.random.SeedSequence,
    cache: _Cache,
    progress: bool,
) -> CorrespondenceTable:
    params = {
        **_feature_params(cfg, detector),
        "role": role,
        "sigma": cfg.sigma,
        "ratio": cfg.ratio,
        "max_offset_px": cfg.max_offset_px,
        "n_renders": n_renders,
        "seed": [seed_seq.entropy, list(seed_seq.spawn_key)],
    }
    hit = cache.load(f"correspondences-{role}", params)
    if hit is not None:
        return CorrespondenceTable(
            SOLID_NAMES, hit["counts"], hit["margin"], hit["n_keypoints"], detector
        )
    near, far = cfg.depth_range
    table = measure_correspondences(
        clean,
        templates,
        SOLID_NAMES,
        n_renders=n_renders,
        sigma=cfg.sigma,
        detector=detector,
        ratio=cfg.ratio,
        max_offset_px=cfg.max_offset_px,
        near=near,
        far=far,
        rng=np.random.default_rng(seed_seq),
        progress=progress,
        description=f"polyhedra {role} renders",
    )
    cache.save(
        f"correspondences-{role}",
        params,
        {"counts": table.counts, "margin": table.margin, "n_keypoints": table.n_keypoints},
    )
    return table


# --------------------------------------------------------------------------- evaluation


def _policies(fit: ObservationFit, true_class: int) -> list[Any]:
    """The core policies for one test object (the extras are added by the caller)."""
    import activeclass as ac
    from activeclass.experiments.polyhedra.policies import (
        CorrespondenceScore,
        OracleCorrespondenceScore,
    )

    return [
        ac.policies.make("random"),
        CorrespondenceScore(fit.expected_correct, fit.expected_false, adaptive=False),
        CorrespondenceScore(fit.expected_correct, fit.expected_false, adaptive=True),
        OracleCorrespondenceScore(fit.expected_correct, fit.expected_false, true_class),
        ac.policies.make("ig-nonadaptive"),
        ac.policies.make("ig-adaptive"),
    ]


#: Extra policies, each run in its own guarded evaluation (skipped, with the reason, when the
#: registry lacks them or they refuse the instance).
EXTRAS: tuple[str, ...] = ("ec2", "lookahead-2")


def _curves_from(df: Any, experiment: str, test_object: str, metric: str) -> list[dict[str, Any]]:
    """Mean and sd of ``metric`` per (policy, number of views) from an evaluation table.

    Step 0 (the prior) is left out; an episode that stopped early (EC2 once every edge is cut)
    keeps its last value at later view counts.
    """
    from activeclass.report import curves_from_frame

    steps = range(1, int(df["step"].max()) + 1)
    return curves_from_frame(
        df, metric, experiment=experiment, test_object=test_object, steps=steps
    )


def _evaluate_object(
    fit: ObservationFit,
    test: CorrespondenceTable,
    true_class: int,
    cfg: PolyhedraConfig,
    experiment: str,
    seed: int,
) -> tuple[list[dict[str, Any]], list[str], float]:
    import activeclass as ac

    problem = ac.Problem(fit.likelihood, hypotheses=list(fit.classes), views=cfg.views.names())
    h = true_class
    obs = outcomes(test.counts[h], test.margin[h]).T  # (R, M)
    correct = test.counts[h, :, :, h].T.astype(float)  # (R, M)
    kwargs: dict[str, Any] = {
        "n_views": problem.n_views,
        "n_episodes": obs.shape[0],
        "random_orderings": cfg.n_random * obs.shape[0],
        "seed": seed,
        "hypotheses": np.full(obs.shape[0], h),
        "observations": obs,
        "metrics": {"correct_correspondences": correct},
    }
    t0 = time.perf_counter()
    frames = [ac.evaluate(problem, _policies(fit, h), **kwargs)]
    skipped: list[str] = []
    for extra in EXTRAS if cfg.extras else ():
        # same seed: the extras face the same episodes (deterministic policies ignore u)
        try:
            frames.append(ac.evaluate(problem, [ac.policies.make(extra)], **kwargs))
        except ac.Error as exc:
            skipped.append(f"{extra}: {exc}")
    df = pd.concat(frames, ignore_index=True)
    elapsed = time.perf_counter() - t0
    name = fit.classes[h]
    rank = {p: i for i, p in enumerate(dict.fromkeys(df["policy"]))}  # keep the given order
    df = (
        df.assign(_rank=df["policy"].map(rank))
        .sort_values(["_rank", "episode", "step"], kind="stable")
        .drop(columns="_rank")
        .reset_index(drop=True)
    )
    df["accuracy_first_index"] = df["correct"].astype(float)
    df["accuracy"] = _tie_split_accuracy(df, np.log(fit.likelihood), h)
    # episodes whose outcomes so far carried no information: the posterior is still the prior
    # (so the decision is the prior's, ties going to the first hypothesis)
    prior_entropy = float(ac.entropy(problem.initial_belief()))
    df["belief_at_prior"] = (np.abs(df["entropy"] - prior_entropy) < 1e-9).astype(float)
    curves = []
    for metric in (
        "correct_correspondences",
        "accuracy",
        "accuracy_first_index",
        "belief_at_prior",
    ):
        curves += _curves_from(df, experiment, name, metric)
    return curves, skipped, elapsed


def _tie_split_accuracy(df: Any, log_lik: np.ndarray, true_class: int) -> np.ndarray:
    """Accuracy of the Bayes decision with ties split evenly: ``[h in T] / |T|`` per row.

    ``T`` is the set of hypotheses whose posterior is within 1e-9 (log) of the largest. The
    harness's decision breaks ties by the lowest index, which would favour whichever class is
    listed first whenever the views taken so far carried no information. The posterior is
    recomputed from the recorded (view, outcome) pairs under a uniform prior.

    Parameters
    ----------
    df : DataFrame
        Rows sorted by (policy, episode, step); episodes may stop early (e.g. EC2 once every
        edge is cut).
    log_lik : ndarray of shape (M, O, N)
    true_class : int
    """
    step = df["step"].to_numpy()
    views = df["view"].to_numpy().astype(np.intp)
    outs = df["outcome"].to_numpy().astype(np.intp)
    contrib = np.where((step > 0)[:, None], log_lik[np.maximum(views, 0), np.maximum(outs, 0)], 0.0)
    # rows are grouped by episode (each starting at step 0): cumulative sums within groups
    total = np.cumsum(contrib, axis=0)
    start = np.flatnonzero(step == 0)
    group = np.cumsum(step == 0) - 1
    before = np.vstack([np.zeros((1, log_lik.shape[2])), total[start[1:] - 1]])
    log_post = total - before[group]  # (R, N), up to a constant
    tied = log_post >= log_post.max(axis=1, keepdims=True) - 1e-9
    return tied[:, true_class] / tied.sum(axis=1)


# --------------------------------------------------------------------------- headline


def _curve(curves: list[dict[str, Any]], **match: str) -> dict[str, Any] | None:
    for c in curves:
        if all(c[k] == v for k, v in match.items()):
            return c
    return None


def _at_3_and_6_views(c: dict[str, Any]) -> dict[str, float]:
    """``{"3_views": mean, "6_views": mean}`` of a curve (the view counts it has)."""
    nv = c["n_views"]
    return {f"{k}_views": float(c["mean"][nv.index(k)]) for k in (3, 6) if k in nv}


def _headline(curves: list[dict[str, Any]], cfg: PolyhedraConfig, detector: str) -> dict[str, Any]:
    head: dict[str, Any] = {
        "detector": detector,
        "paper_detector": "surf",
        "surf_available": detector == "surf",
    }
    gains: dict[str, Any] = {}
    objects = list(cfg.test_objects)
    for pol in (
        "ig-nonadaptive",
        "ig-adaptive",
        "score-nonadaptive",
        "score-adaptive",
        "score-oracle",
    ):
        per_obj = {}
        means_p, means_r = [], []
        for obj in objects:
            p = _curve(
                curves,
                experiment="4a",
                test_object=obj,
                policy=pol,
                metric="correct_correspondences",
            )
            r = _curve(
                curves,
                experiment="4a",
                test_object=obj,
                policy="random",
                metric="correct_correspondences",
            )
            if p is None or r is None:
                continue
            mp, mr = np.asarray(p["mean"]), np.asarray(r["mean"])
            means_p.append(mp)
            means_r.append(mr)
            per_obj[obj] = _best_gain(mp, mr, p["n_views"])
        if means_p:
            pooled = _best_gain(
                np.mean(means_p, axis=0), np.mean(means_r, axis=0), curves[0]["n_views"]
            )
            gains[pol] = {"pooled": pooled, **per_obj}
    head["gain_over_random_correct_correspondences"] = gains
    for key, metric in (
        ("accuracy", "accuracy"),
        ("accuracy_ties_to_first_class", "accuracy_first_index"),
    ):
        acc: dict[str, Any] = {}
        for exp in ("4a", "4b"):
            acc[exp] = {}
            for obj in objects:
                acc[exp][obj] = {}
                for c in curves:
                    if (c["experiment"], c["test_object"], c["metric"]) != (exp, obj, metric):
                        continue
                    acc[exp][obj][c["policy"]] = _at_3_and_6_views(c)
        head[key] = acc
    at_prior: dict[str, Any] = {}
    for c in curves:
        if c["metric"] != "belief_at_prior":
            continue
        vals = _at_3_and_6_views(c)
        if any(v > 0 for v in vals.values()):
            at_prior.setdefault(c["experiment"], {}).setdefault(c["test_object"], {})[
                c["policy"]
            ] = vals
    head["fraction_belief_still_at_prior"] = at_prior
    # how often adaptive IG is ahead, over view counts 1..M-1 (every policy ties at M)
    for exp in ("4a", "4b"):
        ahead: dict[str, Any] = {}
        for obj in objects:
            a, n, r = (
                _curve(curves, experiment=exp, test_object=obj, policy=p, metric="accuracy")
                for p in ("ig-adaptive", "ig-nonadaptive", "random")
            )
            if a is None or n is None or r is None:
                continue
            ma, mn, mr = (np.asarray(x["mean"])[:-1] for x in (a, n, r))
            ahead[obj] = {
                "fraction_adaptive_ge_nonadaptive": float(np.mean(ma >= mn)),
                "fraction_adaptive_gt_nonadaptive": float(np.mean(ma > mn)),
                "fraction_adaptive_lt_nonadaptive": float(np.mean(ma < mn)),
                "fraction_adaptive_ge_random": float(np.mean(ma >= mr)),
                "mean_gap_adaptive_minus_nonadaptive": float(np.mean(ma - mn)),
                "mean_gap_adaptive_minus_random": float(np.mean(ma - mr)),
            }
        head[f"adaptive_ahead_{exp}"] = ahead
    return head


def _best_gain(mean_p: np.ndarray, mean_r: np.ndarray, n_views: Sequence[int]) -> dict[str, Any]:
    """Largest relative gain ``mean_p / mean_r - 1`` over view counts, and where it occurs."""
    rel = np.divide(mean_p - mean_r, mean_r, out=np.zeros_like(mean_p), where=mean_r > 0)
    k = int(np.argmax(rel))
    return {
        "best_relative_gain": float(rel[k]),
        "at_n_views": int(n_views[k]),
        "relative_gain_at_3": float(rel[list(n_views).index(3)]) if 3 in n_views else None,
        "relative_gain_at_6": float(rel[list(n_views).index(6)]) if 6 in n_views else None,
    }


# --------------------------------------------------------------------------- figures

_STYLE = {
    "random": ("tab:gray", "o"),
    "score-nonadaptive": ("tab:orange", "s"),
    "score-adaptive": ("gold", "D"),
    "score-oracle": ("tab:brown", "x"),
    "ig-nonadaptive": ("tab:blue", "^"),
    "ig-adaptive": ("tab:red", "v"),
    "ec2": ("tab:green", "d"),
    "lookahead-2": ("tab:purple", "P"),
}

_LABEL = {
    "correct_correspondences": "cumulative correct correspondences",
    "accuracy": "accuracy (ties split evenly)",
    "accuracy_first_index": "accuracy (ties to first class)",
}


def _plot_curves(
    curves: list[dict[str, Any]], experiment: str, metric: str, title: str, path: Path
) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objects = list(dict.fromkeys(c["test_object"] for c in curves if c["experiment"] == experiment))
    fig, axes = plt.subplots(1, len(objects), figsize=(5.2 * len(objects), 4), squeeze=False)
    for ax, obj in zip(axes[0], objects, strict=True):
        for c in curves:
            if (c["experiment"], c["test_object"], c["metric"]) != (experiment, obj, metric):
                continue
            color, marker = _STYLE.get(c["policy"], ("black", "."))
            x, mean, sd = np.asarray(c["n_views"]), np.asarray(c["mean"]), np.asarray(c["sd"])
            lo, hi = mean - sd, mean + sd
            if metric == "accuracy":  # sd of 0/1 outcomes: show the bars inside [0, 1]
                lo, hi = np.clip(lo, 0, 1), np.clip(hi, 0, 1)
            ax.errorbar(
                x,
                mean,
                yerr=np.stack([mean - lo, hi - mean]),
                label=c["policy"],
                color=color,
                marker=marker,
                markersize=4,
                capsize=2,
                linewidth=1.2,
                elinewidth=0.7,
                linestyle="--" if c["policy"] == "score-oracle" else "-",
            )
        ax.set_title(f"test object: {obj}")
        ax.set_xlabel("number of views")
        ax.set_ylabel(_LABEL[metric])
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _face_and_vertex_views(views: Viewpoints, name: str) -> tuple[int, int]:
    """The view looking most squarely at a face, and the one looking most at a vertex."""
    solid = platonic_solid(name)
    d = views.directions()
    face = int(np.argmax((d @ solid.normals.T).max(axis=1)))
    vert = solid.vertices / np.linalg.norm(solid.vertices, axis=1, keepdims=True)
    vertex = int(np.argmax((d @ vert.T).max(axis=1)))
    return face, vertex


def _plot_examples(
    cfg: PolyhedraConfig,
    clean: np.ndarray,
    templates: list[list[Features]],
    detector: str,
    rng: np.random.Generator,
    path: Path,
) -> tuple[Path, list[dict[str, Any]]]:
    """The paper's Fig. 2 layout: features on clean maps (top), correspondences on noisy maps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from activeclass.experiments.polyhedra.features import detect

    near, far = cfg.depth_range
    two = [SOLID_NAMES.index(n) for n in TWO_CLASSES]
    names = cfg.views.names()
    panels = []
    for name in TWO_CLASSES:
        face, vertex = _face_and_vertex_views(cfg.views, name)
        panels += [(name, "face", face), (name, "vertex", vertex)]
    fig, axes = plt.subplots(2, len(panels), figsize=(3.0 * len(panels), 6.2))
    info = []
    for col, (name, kind, m) in enumerate(panels):
        h = SOLID_NAMES.index(name)
        tmpl = templates[h][m]
        top = axes[0, col]
        top.imshow(depth_to_intensity(clean[h, m], near=near, far=far), cmap="gray")
        top.scatter(
            tmpl.points[:, 0],
            tmpl.points[:, 1],
            s=np.maximum(tmpl.sizes, 4) * 3,
            facecolors="none",
            edgecolors="yellow",
            linewidths=0.8,
        )
        top.set_title(
            f"{name}, {kind} view\n{names[m]}: {len(tmpl)} {detector.upper()} features", fontsize=8
        )
        noisy = depth_to_intensity(add_noise(clean[h, m], cfg.sigma, rng=rng), near=near, far=far)
        feats = detect(noisy, detector)
        mask = matched_keypoints(
            feats, [templates[j][m] for j in two], ratio=cfg.ratio, max_offset_px=cfg.max_offset_px
        )
        true_row = two.index(h)
        good, bad = mask[true_row], mask[1 - true_row] & ~mask[true_row]
        bottom = axes[1, col]
        bottom.imshow(noisy, cmap="gray")
        bottom.scatter(feats.points[:, 0], feats.points[:, 1], s=6, c="cyan", alpha=0.5)
        bottom.scatter(
            feats.points[good, 0],
            feats.points[good, 1],
            s=30,
            c="lime",
            marker="o",
            label="correct",
        )
        bottom.scatter(
            feats.points[bad, 0], feats.points[bad, 1], s=30, c="red", marker="x", label="false"
        )
        bottom.set_title(
            f"noisy (σ = {cfg.sigma} m): {int(good.sum())} correct, {int(bad.sum())} false",
            fontsize=8,
        )
        info.append(
            {
                "object": name,
                "view_kind": kind,
                "view": names[m],
                "template_features": len(tmpl),
                "noisy_features": len(feats),
                "correct": int(mask[true_row].sum()),
                "false": int(mask[1 - true_row].sum()),
            }
        )
        for ax in (top, bottom):
            ax.set_xticks([])
            ax.set_yticks([])
    axes[1, 0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path, info


# --------------------------------------------------------------------------- report


def _fmt(x: float | None, pct: bool = False) -> str:
    if x is None:
        return "n/a"
    return f"{100 * x:+.1f}%" if pct else f"{x:.3f}"


def _verdicts(head: dict[str, Any]) -> list[str]:
    """One bullet per claim of the paper, computed from the headline numbers."""
    out = []
    gains = head["gain_over_random_correct_correspondences"]
    if "score-nonadaptive" in gains and "ig-nonadaptive" in gains:
        sc, ig = gains["score-nonadaptive"]["pooled"], gains["ig-nonadaptive"]["pooled"]
        out.append(
            "- *Up to +35% correct correspondences over random* (the paper's view score, "
            "expected correct minus false correspondences): ours "
            f"{_fmt(sc['best_relative_gain'], True)} at {sc['at_n_views']} view(s) with "
            f"`score-nonadaptive`, so the direction reproduces and the size is "
            f"{'larger' if sc['best_relative_gain'] > 0.35 else 'smaller'}. Shannon "
            f"information gain (`ig-nonadaptive`) gains {_fmt(ig['best_relative_gain'], True)} "
            f"at best ({_fmt(ig['relative_gain_at_3'], True)} at 3 views): it picks "
            "discriminative views, not feature-rich ones."
        )
    two = head.get("adaptive_ahead_4a", {})
    if two:
        gap = max(abs(a["mean_gap_adaptive_minus_nonadaptive"]) for a in two.values())
        out.append(
            "- *Little benefit from adaptivity with two classes*: largest mean accuracy gap "
            f"between `ig-adaptive` and `ig-nonadaptive` over view counts {gap:.3f} "
            f"({'reproduced' if gap < 0.02 else 'not reproduced'})."
        )
    five = head.get("adaptive_ahead_4b", {})
    for obj, a in five.items():
        ahead = a["fraction_adaptive_gt_nonadaptive"]
        behind = a["fraction_adaptive_lt_nonadaptive"]
        out.append(
            f"- *Five classes, adaptive ahead most of the time* ({obj}): `ig-adaptive` is "
            f"strictly ahead of `ig-nonadaptive` at {ahead:.0%} of view counts, behind at "
            f"{behind:.0%}, tied otherwise; ahead of or level with random at "
            f"{a['fraction_adaptive_ge_random']:.0%} "
            f"({'reproduced' if ahead > 0.5 else 'not reproduced: mostly tied'})."
        )
    return out


def _report(summary: dict[str, Any]) -> str:
    head = summary["headline"]
    cfg = summary["config"]
    gains = head["gain_over_random_correct_correspondences"]
    lines = [
        "# Polyhedra in noisy depth maps (paper Section 5.1): our reproduction",
        "",
        f"Run: {'quick' if summary['quick'] else 'full'}, seed {summary['seed']}, "
        f"wall time {summary['wall_time_s']:.1f} s"
        + (
            f" (stages read from the cache: {', '.join(summary['cached_stages'])})"
            if summary["cached_stages"]
            else ""
        )
        + f". Detector that ran: **{head['detector']}** "
        f"(the paper used SURF; SURF available here: {head['surf_available']}). "
        f"{cfg['n_azimuths']} azimuths x elevations {cfg['elevations_deg']} = "
        f"{summary['n_views']} views, {cfg['resolution']}x{cfg['resolution']} px, noise "
        f"sigma {cfg['sigma']} m, {cfg['n_train']} training and {cfg['n_test']} test renders per "
        f"(class, view), random baseline over {cfg['n_random']} orderings per test instance.",
        "",
        "## Verdict",
        "",
        *_verdicts(head),
        "",
        "## 4a. Cube vs tetrahedron: correct correspondences",
        "",
        f"Paper: {PAPER['ig_gain_note']}; {PAPER['adaptivity_two_classes']}.",
        "",
        "| policy | best gain over random (pooled) | at views | gain at 3 | gain at 6 | "
        + " | ".join(f"best gain, {o}" for o in cfg["test_objects"])
        + " |",
        "|---|---|---|---|---|" + "---|" * len(cfg["test_objects"]),
    ]
    for pol, g in gains.items():
        p = g["pooled"]
        per = " | ".join(
            f"{_fmt(g[o]['best_relative_gain'], True)} @ {g[o]['at_n_views']}" if o in g else "n/a"
            for o in cfg["test_objects"]
        )
        lines.append(
            f"| {pol} | {_fmt(p['best_relative_gain'], True)} | {p['at_n_views']} | "
            f"{_fmt(p['relative_gain_at_3'], True)} | {_fmt(p['relative_gain_at_6'], True)} | "
            f"{per} |"
        )
    lines += [
        "",
        "## Accuracy at 3 and 6 views",
        "",
        "Bayes decision under 0/1 loss; `split` counts a tie among k classes as 1/k correct, "
        "`first` is the harness's decision, which gives ties to the first-listed class "
        "(the tetrahedron).",
        "",
        "| experiment | test object | policy | 3 views (split) | 6 views (split) | "
        "3 views (first) | 6 views (first) |",
        "|---|---|---|---|---|---|---|",
    ]
    first = head["accuracy_ties_to_first_class"]
    for exp, per_obj in head["accuracy"].items():
        for obj, per_pol in per_obj.items():
            for pol, a in per_pol.items():
                f = first[exp][obj].get(pol, {})
                lines.append(
                    f"| {exp} | {obj} | {pol} | {_fmt(a.get('3_views'))} | "
                    f"{_fmt(a.get('6_views'))} | {_fmt(f.get('3_views'))} | "
                    f"{_fmt(f.get('6_views'))} |"
                )
    lines += [
        "",
        "## Is adaptive IG ahead of non-adaptive IG? (accuracy, view counts 1 to M-1)",
        "",
        f"Paper, two classes: {PAPER['adaptivity_two_classes']}. "
        f"Paper, five classes: {PAPER['adaptivity_five_classes']}.",
        "",
        "| experiment | test object | adaptive >= non-adaptive | adaptive > non-adaptive | "
        "adaptive < non-adaptive | adaptive >= random | mean gap vs non-adaptive | "
        "mean gap vs random |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for exp in ("4a", "4b"):
        for obj, a in head[f"adaptive_ahead_{exp}"].items():
            lines.append(
                f"| {exp} | {obj} | {a['fraction_adaptive_ge_nonadaptive']:.2f} | "
                f"{a['fraction_adaptive_gt_nonadaptive']:.2f} | "
                f"{a['fraction_adaptive_lt_nonadaptive']:.2f} | "
                f"{a['fraction_adaptive_ge_random']:.2f} | "
                f"{a['mean_gap_adaptive_minus_nonadaptive']:+.3f} | "
                f"{a['mean_gap_adaptive_minus_random']:+.3f} |"
            )
    if summary["skipped_policies"]:
        lines += ["", "Not run: " + "; ".join(summary["skipped_policies"]) + "."]
    lines += ["", "## Where we differ from the paper, and why", ""]
    lines += [f"- {note}" for note in summary["notes"]]
    lines += ["", "Figures: " + ", ".join(f"`{Path(f).name}`" for f in summary["figures"]), ""]
    return "\n".join(lines)


def _notes(head: dict[str, Any], cfg: PolyhedraConfig, model: dict[str, Any]) -> list[str]:
    notes = []
    if head["detector"] != "surf":
        notes.append(
            f"Features are {head['detector'].upper()}, not SURF: SURF is patented and absent from "
            "the OpenCV builds on PyPI. Counts of features and correspondences therefore differ "
            "in scale from the paper's."
        )
    notes.append(
        "The paper gives no renderer, image size, field of view, matcher or template set. We "
        "use exact ray-cast depth at "
        f"{cfg.resolution}x{cfg.resolution} px, a fixed linear depth-to-intensity ramp, "
        "noise-free templates per (class, view) and Lowe's ratio test "
        f"({cfg.ratio}); correspondence counts are our definition, not the paper's."
    )
    notes.append(
        "Our planners plan on a learned observation model (outcome = best-matching class or "
        "'none', smoothed confusion over training renders), and `score-*` uses the paper's "
        "expected correct minus false correspondences taken over the belief; `score-oracle` "
        "uses the true class and is not a realizable planner."
    )
    gains = head["gain_over_random_correct_correspondences"]
    if "score-nonadaptive" in gains and "ig-nonadaptive" in gains:
        sc, ig = gains["score-nonadaptive"]["pooled"], gains["ig-nonadaptive"]["pooled"]
        notes.append(
            "In the paper's two-object experiment the 'information gain' of a view is computed "
            "from the expected correct minus expected false correspondences, which is our "
            f"`score-nonadaptive`: its best gain in correct correspondences over random is "
            f"{100 * sc['best_relative_gain']:+.1f}% at {sc['at_n_views']} views (pooled over "
            f"test objects), against the paper's +35%. Shannon information gain on the learned "
            f"observation model (`ig-nonadaptive`) does not target correspondence counts: its "
            f"best gain is {100 * ig['best_relative_gain']:+.1f}% at {ig['at_n_views']} views, "
            f"and {_fmt(ig['relative_gain_at_3'], True)} at 3 views, because the views that "
            "tell the classes apart are not the ones with the most correspondences."
        )
    acc = model["single_view_accuracy_5"]
    notes.append(
        "Fraction of single training renders whose outcome (best-matching template) names the "
        "true class, five classes, mean over views: "
        + ", ".join(f"{k} {v:.2f}" for k, v in acc.items())
        + ". The planners use the whole learned confusion, so a view can be informative even "
        "when its outcome rarely names the true class; once a few informative views are taken "
        "the accuracy curves saturate, and the policies differ only over the first views."
    )
    if head.get("fraction_belief_still_at_prior"):
        cases = [
            f"{exp} {obj} {pol} ({v.get('3_views', 0):.2f} at 3 views)"
            for exp, per_obj in head["fraction_belief_still_at_prior"].items()
            for obj, per_pol in per_obj.items()
            for pol, v in per_pol.items()
            if v.get("3_views", 0) > 0.5
        ]
        if cases:
            notes.append(
                "Some policies first take views whose outcome is the same for every class "
                "(e.g. both solids' renders match the cube template best), so the posterior "
                "stays at the prior (every class tied); "
                "fraction of episodes still at the prior: " + "; ".join(cases) + ". The "
                "harness's decision gives such ties to the first-listed class, so the reported "
                "accuracy splits ties evenly instead (both are in summary.json)."
            )
    notes.append(
        "Error bars are one standard deviation over episodes (test instances x random "
        "orderings); for accuracy they are of 0/1 outcomes, so they are wide, and the figures "
        "clip them to [0, 1]."
    )
    return notes


# --------------------------------------------------------------------------- run


def _single_view_accuracy(fit: ObservationFit) -> dict[str, float]:
    n = len(fit.classes)
    conf = fit.confusion_counts  # (M, N+1, N)
    diag = conf[:, np.arange(n), np.arange(n)] / conf.sum(axis=1)
    return {c: float(diag[:, i].mean()) for i, c in enumerate(fit.classes)}


def run(
    out_dir: str | Path,
    *,
    quick: bool = False,
    seed: int = 0,
    cache_dir: str | Path | None = None,
    use_cache: bool = True,
    progress: bool = True,
    config: PolyhedraConfig | None = None,
) -> Summary:
    """Run experiments 4a and 4b end to end and write ``<out_dir>/polyhedra/``.

    Parameters
    ----------
    out_dir : path
        Output root; files go to ``out_dir/polyhedra``.
    quick : bool, default False
        Reduced repetitions (:meth:`PolyhedraConfig.quick`); ignored when ``config`` is given.
    seed : int, default 0
        Root of every random stream (noise, random orderings, example figure).
    cache_dir : path, optional
        Cache of renders, templates and correspondence tables; default ``out_dir/.cache``.
    use_cache : bool, default True
    progress : bool, default True
        tqdm progress bars on the long stages.
    config : PolyhedraConfig, optional
        Full control over every setting.

    Returns
    -------
    Summary
        Also written as ``summary.json``; files: ``fig_4a_correspondences.png``,
        ``fig_4a_accuracy.png``, ``fig_4b_accuracy.png``, ``examples_features.png``,
        ``summary.json``, ``report.md``.
    """
    t_start = time.perf_counter()
    cfg = (
        config if config is not None else (PolyhedraConfig.quick() if quick else PolyhedraConfig())
    )
    root = Path(out_dir)
    out = root / "polyhedra"
    out.mkdir(parents=True, exist_ok=True)
    cache = _Cache(None if not use_cache else Path(cache_dir) if cache_dir else root / ".cache")
    detector = resolve_detector(cfg.detector)
    train_ss, test_ss, eval_ss, fig_ss = np.random.SeedSequence(seed).spawn(4)
    timings: dict[str, float] = {}

    t = time.perf_counter()
    clean = _clean_depths(cfg, cache)
    templates = _templates(cfg, clean, detector, cache)
    timings["render_and_templates_s"] = time.perf_counter() - t
    t = time.perf_counter()
    train = _table(cfg, "train", clean, templates, detector, cfg.n_train, train_ss, cache, progress)
    test = _table(cfg, "test", clean, templates, detector, cfg.n_test, test_ss, cache, progress)
    timings["noisy_renders_and_matching_s"] = time.perf_counter() - t

    fits = {
        "4a": fit_observation_model(train.subset(TWO_CLASSES), alpha=cfg.alpha),
        "4b": fit_observation_model(train, alpha=cfg.alpha),
    }
    tests = {"4a": test.subset(TWO_CLASSES), "4b": test}
    seeds = eval_ss.generate_state(2 * len(cfg.test_objects))
    curves: list[dict[str, Any]] = []
    skipped: list[str] = []  # "name: reason", once per name
    t = time.perf_counter()
    from tqdm.auto import tqdm

    jobs = [
        (exp, obj) for exp in ("4a", "4b") for obj in cfg.test_objects if obj in fits[exp].classes
    ]
    for i, (exp, obj) in enumerate(
        tqdm(jobs, desc="polyhedra planning", disable=not progress, leave=False)
    ):
        fit = fits[exp]
        c, sk, _ = _evaluate_object(
            fit, tests[exp], fit.classes.index(obj), cfg, exp, int(seeds[i])
        )
        curves += c
        skipped += [s for s in sk if s.split(":")[0] not in {x.split(":")[0] for x in skipped}]
    timings["planning_s"] = time.perf_counter() - t

    t = time.perf_counter()
    figures = [
        _plot_curves(
            curves,
            "4a",
            "correct_correspondences",
            "Cube vs tetrahedron: correct feature correspondences (mean ± 1 sd)",
            out / "fig_4a_correspondences.png",
        ),
        _plot_curves(
            curves,
            "4a",
            "accuracy",
            "Cube vs tetrahedron: accuracy (mean ± 1 sd)",
            out / "fig_4a_accuracy.png",
        ),
        _plot_curves(
            curves,
            "4b",
            "accuracy",
            "Five platonic solids: accuracy (mean ± 1 sd)",
            out / "fig_4b_accuracy.png",
        ),
    ]
    ex_path, examples = _plot_examples(
        cfg,
        clean,
        templates,
        detector,
        np.random.default_rng(fig_ss),
        out / "examples_features.png",
    )
    figures.append(ex_path)
    timings["figures_s"] = time.perf_counter() - t

    headline = _headline(curves, cfg, detector)
    model = {
        "views": cfg.views.names(),
        "expected_correct_5": fits["4b"].expected_correct.tolist(),
        "expected_false_5": fits["4b"].expected_false.tolist(),
        "expected_correct_2": fits["4a"].expected_correct.tolist(),
        "expected_false_2": fits["4a"].expected_false.tolist(),
        "single_view_accuracy_2": _single_view_accuracy(fits["4a"]),
        "single_view_accuracy_5": _single_view_accuracy(fits["4b"]),
        "mean_keypoints_noisy": float(test.n_keypoints.mean()),
        "mean_keypoints_template": float(np.mean([len(f) for per in templates for f in per])),
    }
    wall = time.perf_counter() - t_start
    summary: dict[str, Any] = {
        "experiment": "polyhedra",
        "quick": bool(quick),
        "seed": int(seed),
        "config": asdict(cfg),
        "detector": detector,
        "n_views": cfg.views.n_views,
        "curves": curves,
        "headline": headline,
        "paper": PAPER,
        "model": model,
        "examples": examples,
        "skipped_policies": skipped,
        "timings": timings,
        "cached_stages": cache.hits,
        "wall_time_s": wall,
        "figures": [str(f.name) for f in figures],
    }
    summary["notes"] = _notes(headline, cfg, model)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    (out / "report.md").write_text(_report(summary))
    files = (*figures, out / "summary.json", out / "report.md")
    return Summary(out_dir=out, curves=curves, headline=headline, files=files, wall_time_s=wall)


def _replace_config(cfg: PolyhedraConfig, **changes: Any) -> PolyhedraConfig:
    """``dataclasses.replace`` ignoring ``None`` values (CLI options left unset)."""
    return replace(cfg, **{k: v for k, v in changes.items() if v is not None})
