"""A generated multi-view image set of any size, for timing the multiview benchmark.

:func:`write_synthetic_manifest` renders ``n_classes`` objects seen at ``n_views`` yaws (a
COIL-100-like turn: 72 views 5 degrees apart by default) as small PNG images in a folder and
writes their manifest CSV there (``manifest.csv``), so ``activeclass benchmark multiview
--manifest FOLDER/manifest.csv`` runs on it with its defaults. It is a bench and test helper,
not a data set: the images have no meaning beyond being hard to tell apart in a way that
varies smoothly with yaw.

Each object is a few Gaussian blobs at 3-D points, turned about the vertical axis and
projected orthographically; a blob is brighter when it faces the sensor, so the image changes
smoothly with yaw and a view differs from its mirror. Objects come in families (one base
object perturbed per class), so classes of a family are confused at some views and told apart
at others, which is what a choice of views can exploit. Each image gets its own gain and pixel
noise. ``colour=True`` gives each blob a colour.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from activeclass.errors import InvalidArgument

__all__ = ["render_views", "write_synthetic_manifest"]

#: Blobs per object.
N_BLOBS = 6
#: Classes per family (classes of one family share a perturbed base object).
FAMILY_SIZE = 4


def _objects(
    n_classes: int, rng: np.random.Generator
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Blob points ``(C, K, 3)``, widths ``(C, K)``, brightness ``(C, K)``, colours ``(C, K, 3)``."""
    n_fam = -(-n_classes // FAMILY_SIZE)
    fam = np.arange(n_classes) // FAMILY_SIZE
    base = rng.uniform(-0.7, 0.7, size=(n_fam, N_BLOBS, 3))
    points = base[fam] + rng.normal(scale=0.18, size=(n_classes, N_BLOBS, 3))
    width = rng.uniform(0.08, 0.22, size=(n_fam, N_BLOBS))[fam] * rng.uniform(
        0.8, 1.25, size=(n_classes, N_BLOBS)
    )
    bright = rng.uniform(0.4, 1.0, size=(n_classes, N_BLOBS))
    colour = rng.dirichlet(np.ones(3), size=(n_classes, N_BLOBS)) * 1.5
    return points, width, bright, colour


def render_views(
    points: NDArray[np.float64],
    width: NDArray[np.float64],
    bright: NDArray[np.float64],
    yaw_deg: NDArray[np.float64],
    *,
    size: int,
    colour: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """One object's images at every yaw, noise-free.

    Parameters
    ----------
    points : ndarray of shape (K, 3)
        Blob centres ``(x, y, z)``, ``y`` up; the object turns about ``y``.
    width, bright : ndarray of shape (K,)
        Blob widths (fraction of the image) and brightness.
    yaw_deg : ndarray of shape (V,)
    size : int
        Image side in pixels.
    colour : ndarray of shape (K, 3), optional
        RGB weight of each blob; ``None``: grayscale.

    Returns
    -------
    ndarray of shape (V, size, size) or (V, size, size, 3)
        Intensities, not clipped.
    """
    t = np.deg2rad(np.asarray(yaw_deg, dtype=np.float64))[:, None]  # (V, 1)
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    u = x * np.cos(t) + z * np.sin(t)  # (V, K) image column
    depth = -x * np.sin(t) + z * np.cos(t)  # towards the sensor
    amp = bright * (1.0 + 0.6 * np.tanh(2.0 * depth))  # (V, K)
    grid = np.linspace(-1.0, 1.0, size)
    s2 = 2.0 * width**2
    gx = np.exp(-((grid[None, None, :] - u[:, :, None]) ** 2) / s2[None, :, None])  # (V, K, W)
    gy = np.exp(-((grid[None, :] + y[:, None]) ** 2) / s2[:, None])  # (K, H), y up
    if colour is None:
        return np.einsum("vk,kh,vkw->vhw", amp, gy, gx)
    return np.einsum("vk,kc,kh,vkw->vhwc", amp, colour, gy, gx)


def write_synthetic_manifest(
    folder: str | Path,
    *,
    n_classes: int = 100,
    n_views: int = 72,
    size: int = 32,
    colour: bool = False,
    noise: float = 0.06,
    seed: int = 0,
) -> Path:
    """Render the set into ``folder`` and write ``folder/manifest.csv``; returns its path.

    Parameters
    ----------
    folder : str or Path
        Created if absent; images go to ``folder/<class>/<view>.png``.
    n_classes : int, default 100
        At least 2.
    n_views : int, default 72
        Yaws ``0, 360 / n_views, ...`` of one turn per class (one sequence per class), at
        least 2.
    size : int, default 32
        Image side in pixels, 8 to 256.
    colour : bool, default False
        RGB images (each blob its own colour) instead of grayscale.
    noise : float, default 0.06
        Standard deviation of the pixel noise (intensities in ``[0, 1]``).
    seed : int, default 0
        The same seed writes the same images.

    Raises
    ------
    InvalidArgument
        A size or count out of range.
    """
    from PIL import Image

    for name, value, lo, hi in (
        ("n_classes", n_classes, 2, 10_000),
        ("n_views", n_views, 2, 3_600),
        ("size", size, 8, 256),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise InvalidArgument(f"{name}: expected an integer in [{lo}, {hi}], got {value!r}")
    if not (np.isfinite(noise) and noise >= 0):
        raise InvalidArgument(f"noise: expected a finite number >= 0, got {noise!r}")
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(np.random.SeedSequence([seed, n_classes, n_views]))
    points, width, bright, col = _objects(n_classes, rng)
    yaw = np.arange(n_views, dtype=np.float64) * (360.0 / n_views)
    rows = []
    for c in range(n_classes):
        img = render_views(
            points[c], width[c], bright[c], yaw, size=size, colour=col[c] if colour else None
        )
        gain = rng.uniform(0.75, 1.25, size=(n_views,) + (1,) * (img.ndim - 1))
        img = img * gain + rng.normal(scale=noise, size=img.shape)
        pix = np.round(np.clip(img, 0.0, 1.0) * 255.0).astype(np.uint8)
        label = f"obj{c:04d}"
        (root / label).mkdir(exist_ok=True)
        for v in range(n_views):
            rel = f"{label}/{v:03d}.png"
            Image.fromarray(pix[v], mode="RGB" if colour else "L").save(root / rel)
            rows.append((rel, label, f"{yaw[v]:g}", label, ""))
    path = root / "manifest.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("path", "label", "view_deg", "sequence", "split"))
        w.writerows(rows)
    return path
