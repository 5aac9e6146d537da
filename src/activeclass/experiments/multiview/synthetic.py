"""A synthetic COIL-like turntable of coloured objects, where colour is the only cue to some
classes and is seen from some views only.

:func:`render_colour_turntable` writes ``obj<K>__<N>.png`` (COIL-100 names, ``N`` the yaw in
degrees) for ``n_classes`` objects at ``n_views`` yaws (read it with
:func:`~activeclass.experiments.multiview.datasets.scan_coil`, or ``activeclass dataset manifest``).
It tests the colour path: the sets in the shared data folder are grayscale. Nothing is
downloaded; the set is a function of its arguments and the seed.

The design (fixed before any result on it was seen):

* **Shapes.** Five silhouettes (a box whose width changes with yaw, a cylinder, a cone, an
  ellipsoid, a bottle), shaded across their width; the shape is what a grayscale image shows.
* **Body colour.** Each shape comes in ``n_classes / 10`` body hues, all of one luminance: a
  grayscale image cannot tell them apart, a colour histogram can from any view.
* **Patch colour.** Each (shape, body) pair is two classes that differ only in the hue of a
  patch on one face, again of the body's luminance; the patch faces yaw ``phi`` (the same for
  both classes of the pair, different between pairs) and is visible while the object is turned
  within 80 degrees of it. From the other views the two classes look the same.

So a grayscale model can at best find the shape (1 in ``n_classes / 5``), a colour model the
pair from any view, and only a view of the patch separates the pair: a planner that knows where
each pair's patch is finds it in one look, random views need several. Each frame has its own
light level (+-10%), a shift of up to one pixel and pixel noise (s.d. 0.03 per channel).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from activeclass.errors import InvalidArgument

__all__ = ["SHAPES", "render_colour_turntable", "render_object"]

#: Silhouette names, in class order.
SHAPES = ("box", "cylinder", "cone", "ellipsoid", "bottle")
_LUMA = np.array([0.299, 0.587, 0.114])
_VISIBLE_DEG = 80.0


def _isoluminant(hue: float, *, luma: float = 0.45, chroma: float = 0.22) -> NDArray[np.float64]:
    """An RGB colour of hue ``hue`` (radians) with luma ``luma``: a chroma vector orthogonal to
    the luma weights, added to gray."""
    u = np.array([1.0, -1.0, 0.0])
    u -= (u @ _LUMA) / (_LUMA @ _LUMA) * _LUMA
    u /= np.linalg.norm(u)
    v = np.cross(_LUMA / np.linalg.norm(_LUMA), u)
    rgb = luma + chroma * (np.cos(hue) * u + np.sin(hue) * v)
    return np.asarray(rgb)


def _half_width(shape: str, y: NDArray[np.float64], yaw: float) -> NDArray[np.float64]:
    """Half-width of the silhouette at height ``y`` in ``[-1, 1]`` (image units of 0.3)."""
    inside = np.abs(y) <= 0.8
    if shape == "box":  # a 1.3 x 0.6 prism: its width turns with the yaw
        w = 0.5 * (1.3 * abs(np.cos(yaw)) + 0.6 * abs(np.sin(yaw)))
        return np.where(inside, w, 0.0)
    if shape == "cylinder":
        return np.where(inside, 0.55, 0.0)
    if shape == "cone":
        return np.where(inside, 0.15 + 0.45 * (y + 0.8) / 1.6, 0.0)
    if shape == "ellipsoid":
        return 0.6 * np.sqrt(np.clip(1.0 - (y / 0.85) ** 2, 0.0, None))
    if shape == "bottle":  # a neck above a body
        return np.where(inside, np.where(y < -0.25, 0.18, 0.55), 0.0)
    raise InvalidArgument(f"shape: expected one of {list(SHAPES)}, got {shape!r}")


def render_object(
    shape: str,
    body: NDArray[np.float64],
    patch: NDArray[np.float64],
    patch_yaw_deg: float,
    yaw_deg: float,
    *,
    size: int = 64,
    rng: np.random.Generator,
) -> NDArray[np.uint8]:
    """One ``(size, size, 3)`` frame of an object turned to ``yaw_deg`` on a dark background.

    The silhouette of ``shape`` is filled with ``body`` (RGB in ``[0, 1]``), shaded across its
    width; a patch of colour ``patch`` on the face at ``patch_yaw_deg`` is drawn while that face
    is within 80 degrees of the viewer, at its projected position and foreshortened width.
    """
    yaw = np.deg2rad(yaw_deg)
    dx, dy = rng.uniform(-1.0, 1.0, size=2)
    yy, xx = np.mgrid[:size, :size].astype(np.float64)
    x = (xx - (size - 1) / 2 - dx) / (0.3 * size)
    y = (yy - (size - 1) / 2 - dy) / (0.3 * size)
    w = _half_width(shape, y, yaw)
    inside = np.abs(x) < w
    u = np.where(inside, x / np.maximum(w, 1e-9), 0.0)  # -1..1 across the silhouette
    shade = 0.65 + 0.35 * np.sqrt(np.clip(1.0 - u**2, 0.0, None))
    img = np.full((size, size, 3), 0.08)
    img[inside] = body[None, :] * shade[inside][:, None]
    rel = np.deg2rad(patch_yaw_deg) - yaw
    facing = np.cos(rel)
    if facing > np.cos(np.deg2rad(_VISIBLE_DEG)):
        centre = np.sin(rel)  # on the unit cross-section, -1..1
        half = 0.35 * facing
        on = inside & (np.abs(u - centre) < half) & (np.abs(y) < 0.35)
        img[on] = patch[None, :] * shade[on][:, None]
    img *= rng.uniform(0.9, 1.1)
    img += rng.normal(0.0, 0.03, img.shape)
    return np.asarray(np.clip(np.round(img * 255.0), 0, 255).astype(np.uint8))


def render_colour_turntable(
    out: str | os.PathLike[str],
    *,
    n_classes: int = 20,
    n_views: int = 72,
    size: int = 64,
    seed: int = 0,
) -> Path:
    """Write the set (see the module docstring) as ``out/obj<K>__<N>.png``; returns ``out``.

    Parameters
    ----------
    out : path
        Folder to write (created).
    n_classes : int, default 20
        A multiple of 10: five shapes x ``n_classes / 10`` body hues x two patch hues.
    n_views : int, default 72
        Yaws ``0, 360 / n_views, ...`` (COIL: 72, 5 degrees apart); ``N`` in the names is the
        yaw in whole degrees, so ``360 / n_views`` must be an integer.
    size : int, default 64
        Image side in pixels (8 to 512).
    seed : int, default 0

    Raises
    ------
    InvalidArgument
        An argument out of range (named).
    """
    from PIL import Image

    for name, v, lo, hi in (
        ("n_classes", n_classes, 10, 1000),
        ("n_views", n_views, 4, 360),
        ("size", size, 8, 512),
    ):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise InvalidArgument(f"{name}: expected an integer in [{lo}, {hi}], got {v!r}")
    if n_classes % 10:
        raise InvalidArgument(f"n_classes: expected a multiple of 10, got {n_classes}")
    if 360 % n_views:
        raise InvalidArgument(f"n_views: 360 / n_views must be an integer, got {n_views}")
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    n_body = n_classes // 10
    rng = np.random.default_rng(seed)
    step = 360 // n_views
    k = 0
    for s, shape in enumerate(SHAPES):
        for b in range(n_body):
            body_hue = 2 * np.pi * (b + 0.5 * (s % 2)) / n_body
            body = _isoluminant(body_hue)
            # the pair's patch faces a yaw of its own; the two patch hues sit opposite the body's
            patch_yaw = (137.5 * (s * n_body + b)) % 360.0
            for p in range(2):
                patch = _isoluminant(body_hue + np.pi * (0.5 + p), chroma=0.3)
                k += 1
                for j in range(n_views):
                    img = render_object(shape, body, patch, patch_yaw, j * step, size=size, rng=rng)
                    Image.fromarray(img, mode="RGB").save(root / f"obj{k}__{j * step}.png")
    return root
