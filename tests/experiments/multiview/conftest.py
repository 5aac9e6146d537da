"""Fixtures of the multi-view tests: tiny synthetic image trees built in ``tmp_path``.

Class ``k`` shows a bright bar whose width grows with ``k``, turning with the yaw; a second,
fainter bar distinguishes the classes at some yaws only, so views differ in informativeness.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from activeclass.experiments.multiview.datasets import Manifest

CLASSES = ("alpha", "beta", "gamma")
SEQUENCES = ("object-sideways", "platform-sideways")
N_FRAMES = 24


def synthetic_image(
    k: int, yaw_deg: float, *, size: int = 16, rng: np.random.Generator
) -> np.ndarray:
    """A (size, size) uint8 image of class ``k`` at ``yaw_deg``."""
    y, x = np.mgrid[:size, :size] - (size - 1) / 2
    t = np.deg2rad(yaw_deg)
    dist = np.abs(-np.sin(t) * x + np.cos(t) * y)
    img = 200.0 * (dist < 1.0 + k)
    img += 80.0 * (np.abs(x - 3 * np.cos(t * (k + 1))) < 1.5)
    img += rng.normal(0, 10, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def write_turntable(root: Path, *, n_frames: int = N_FRAMES, seed: int = 0) -> Path:
    """``root/<class>/<sequence>-frame-NNN.png`` for :data:`CLASSES` x :data:`SEQUENCES`."""
    from PIL import Image

    rng = np.random.default_rng(seed)
    for k, c in enumerate(CLASSES):
        (root / c).mkdir(parents=True, exist_ok=True)
        for j, s in enumerate(SEQUENCES):
            for f in range(n_frames):
                img = synthetic_image(k, f * 360.0 / n_frames + 7 * j, rng=rng)
                Image.fromarray(img).save(root / c / f"{s}-frame-{f:03d}.png")
    return root


def synthetic_manifest(
    n_seq: int = 2, n_frames: int = 24, labels: tuple[str, ...] = ("a", "b")
) -> Manifest:
    """A manifest (no image files) of ``n_seq`` full turns of ``n_frames`` frames per label."""
    rows = []
    for lab in labels:
        for s in range(n_seq):
            for f in range(n_frames):
                rows.append((f"/img/{lab}/{s}-{f}.png", lab, f * 360.0 / n_frames, f"{lab}/s{s}"))
    return Manifest(pd.DataFrame(rows, columns=["path", "label", "view_deg", "sequence"]))


@pytest.fixture
def turntable_tree(tmp_path: Path) -> Path:
    pytest.importorskip("PIL")
    return write_turntable(tmp_path / "turntable")


@pytest.fixture
def tiny_candidate(turntable_tree: Path):  # type: ignore[no-untyped-def]
    """A ``logreg-pixels`` candidate fitted on the tree at 60 degrees: (candidate, classes,
    view_deg)."""
    from activeclass.experiments.multiview import candidates as mvc
    from activeclass.experiments.multiview.datasets import scan_turntable
    from activeclass.experiments.multiview.splits import make_split
    from activeclass.experiments.multiview.traindata import train_data

    man = scan_turntable(turntable_tree)
    split = make_split(man, "sparse", train_spacing=60)
    classes = tuple(sorted(set(man.table["label"])))
    data = train_data(man, split, classes, ["pixels"], [])
    cand = mvc.fit_candidate(
        "logreg-pixels", data, n_samples=4, tau=None, rng=np.random.default_rng(0)
    )
    return cand, classes, split.view_deg
