"""The cached stages of the polyhedra experiment: renders, templates, correspondence tables.

Each stage is cached on disk (``.npz``), keyed by a SHA-256 of every parameter it depends on
(including the OpenCV version and the detector that ran).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from activeclass.experiments.polyhedra.config import PolyhedraConfig
from activeclass.experiments.polyhedra.correspondence import (
    CorrespondenceTable,
    extract_templates,
    measure_correspondences,
)
from activeclass.experiments.polyhedra.features import Features
from activeclass.experiments.polyhedra.geometry import SOLID_NAMES, platonic_solid, render

__all__ = ["CACHE_VERSION", "Cache", "clean_depths", "correspondence_table", "templates"]

#: Bumped whenever a cached stage's computation changes.
CACHE_VERSION = 1


class Cache:
    """``.npz`` files named by a SHA-256 of their parameters; ``root=None`` disables caching."""

    def __init__(self, root: Path | None) -> None:
        self.root = root
        self.hits: list[str] = []
        if root is not None:
            root.mkdir(parents=True, exist_ok=True)

    @staticmethod
    def key(params: dict[str, Any]) -> str:
        """A short hash of a stage's parameters (the cache file name)."""
        text = json.dumps(params, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:24]

    def load(self, stage: str, params: dict[str, Any]) -> dict[str, np.ndarray] | None:
        """The cached arrays of ``stage`` for ``params``, or ``None`` when absent or unreadable."""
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
        """Cache ``arrays`` as the result of ``stage`` for ``params`` (no-op without a cache)."""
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


def clean_depths(cfg: PolyhedraConfig, cache: Cache) -> np.ndarray:
    """Noise-free depth renders of every solid from every view (cached)."""
    params = _render_params(cfg)
    hit = cache.load("render", params)
    if hit is not None:
        return hit["depth"]
    from activeclass.experiments._threads import thread_map

    # one solid per thread: the same arrays as one after another
    depth = np.stack(
        thread_map(lambda n: render(platonic_solid(n), cfg.camera, cfg.views), SOLID_NAMES)
    )
    stored = depth.astype(np.float32)  # the cached precision: a later hit gives the same values
    cache.save("render", params, {"depth": stored})
    return stored.astype(np.float64)


def templates(
    cfg: PolyhedraConfig, clean: np.ndarray, detector: str, cache: Cache
) -> list[list[Features]]:
    """Features of every (solid, view) template render (cached)."""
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


def correspondence_table(
    cfg: PolyhedraConfig,
    role: str,
    clean: np.ndarray,
    templates: list[list[Features]],
    detector: str,
    n_renders: int,
    seed_seq: np.random.SeedSequence,
    cache: Cache,
    progress: bool,
) -> CorrespondenceTable:
    """Ratio-test correspondences of ``n_renders`` noisy renders per (solid, view) against the
    templates (cached), for the ``role`` ``"train"`` or ``"test"``.
    """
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
