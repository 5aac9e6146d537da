"""Image descriptors: fixed-length feature vectors from images of any size.

Images are float arrays in ``[0, 1]``: ``(height, width)`` grayscale or ``(height, width, 3)``
colour (RGB). Descriptors by name with :func:`make_descriptor`; grayscale ones read the
luminance of a colour image:

``pixels``
    Area-resample to ``size x size`` (16 by default), standardize each image to zero mean and
    unit variance (sonar gain changes between frames), then project on the leading principal
    components of the *training* images (PCA by SVD, numpy only).
``wpixels``
    The same at 32 x 32, whitened (each component divided by its training standard deviation).
``hog``
    Histogram of oriented gradients (:func:`skimage.feature.hog`, an optional dependency) of
    the image area-resampled to ``size x size`` (32 by default).
``lbp``
    Uniform local binary patterns (:func:`skimage.feature.local_binary_pattern`): their
    histogram in each cell of a ``grid x grid`` partition of the resampled image (texture).
``hog-rgb`` (colour)
    HOG of each colour channel, concatenated (a red edge on green is an edge).
``colour`` (colour)
    Colour histogram: hue x saturation jointly and value alone, in HSV, square-rooted
    (Hellinger), so a linear classifier compares colour distributions.

Names joined by ``+`` concatenate descriptors (``hog+colour``, ``hog-rgb+colour+lbp``); each
block is scaled to unit root-mean-square norm on the training images, so blocks weigh alike.
A colour descriptor needs colour images (``needs_colour``): on a grayscale image set
(:func:`has_colour` false) a combination drops its colour blocks at ``fit`` (no colour feature
is computed, and ``hog+colour`` gives exactly ``hog``'s features), and a colour descriptor
alone raises :class:`~activeclass.InvalidProblem`; :func:`descriptors_for` filters a list of
names for an image set. All follow the fit-on-training / transform-anything pattern; ``fit``
never sees test images.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from activeclass.errors import InvalidProblem

__all__ = [
    "DESCRIPTORS",
    "ColourHistogram",
    "ConcatDescriptor",
    "Descriptor",
    "HOGDescriptor",
    "LBPDescriptor",
    "PixelPCA",
    "area_resize",
    "descriptors_for",
    "has_colour",
    "luminance",
    "make_descriptor",
]

# ITU-R BT.601 luma weights (what Pillow's convert("L") uses)
_LUMA = np.array([0.299, 0.587, 0.114])


def _is_colour(image: NDArray[np.float64]) -> bool:
    """A 3-channel image whose channels are not all equal (a gray image stored as RGB is gray)."""
    if image.ndim != 3 or image.shape[2] < 3:
        return False
    rgb = image[..., :3]
    return bool(np.ptp(rgb, axis=2).max() > 1e-9)


def has_colour(images: Sequence[NDArray[np.float64]]) -> bool:
    """Whether any image of the set has colour (three channels that are not all equal)."""
    return any(_is_colour(np.asarray(im)) for im in images)


def luminance(image: NDArray[np.float64]) -> NDArray[np.float64]:
    """The image itself if 2-D, else the luma of its RGB channels, ``(height, width)``."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 2:
        return img
    if img.ndim == 3 and img.shape[2] >= 3:
        return np.asarray(img[..., :3] @ _LUMA)
    if img.ndim == 3 and img.shape[2] == 1:
        return img[..., 0]
    raise InvalidProblem(
        f"image: expected (height, width) or (height, width, 3), got shape {img.shape}"
    )


@functools.lru_cache(maxsize=256)
def _area_weights(n_in: int, n_out: int) -> NDArray[np.float64]:
    """Row-stochastic (n_out, n_in) matrix averaging each output cell's input footprint
    (read-only; memoized: a set's images share a few sizes, and building it was most of a
    resize)."""
    edges = np.linspace(0.0, n_in, n_out + 1)
    lo, hi = edges[:-1, None], edges[1:, None]
    pix = np.arange(n_in)[None, :]
    overlap = np.clip(np.minimum(hi, pix + 1) - np.maximum(lo, pix), 0.0, None)
    w = overlap / overlap.sum(axis=1, keepdims=True)
    w.setflags(write=False)
    return w


def area_resize(image: NDArray[np.float64], size: int) -> NDArray[np.float64]:
    """Resample a 2-D image to ``(size, size)`` by exact area averaging (box filter).

    Examples
    --------
    >>> import numpy as np
    >>> area_resize(np.arange(16.0).reshape(4, 4), 2)
    array([[ 2.5,  4.5],
           [10.5, 12.5]])
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 2 or min(img.shape) < 1:
        raise InvalidProblem(f"image: expected a non-empty 2-D array, got shape {img.shape}")
    return _area_weights(img.shape[0], size) @ img @ _area_weights(img.shape[1], size).T


class Descriptor(Protocol):
    """What the observation model needs from a descriptor."""

    name: str
    #: Whether the descriptor reads colour (and so needs colour images).
    needs_colour: bool

    def fit(self, images: Sequence[NDArray[np.float64]]) -> Descriptor:
        """Learn the descriptor from training images; returns ``self``."""

    def transform(self, images: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Features of shape (n_images, n_features)."""
        ...


class PixelPCA:
    """Resized, standardized intensities projected on training principal components.

    Parameters
    ----------
    size : int, default 16
        Side of the resampled image.
    n_components : int, default 40
        Principal components kept (at most ``min(n_train - 1, size**2)``); 0 keeps the raw
        standardized pixels.
    whiten : bool, default False
        Divide each component by its training standard deviation (``wpixels``: the descriptor
        of the pose-aware templates, where an isotropic distance suits whitened components).
    """

    def __init__(
        self, *, size: int = 16, n_components: int = 40, whiten: bool = False, name: str = "pixels"
    ) -> None:
        self.size = size
        self.n_components = n_components
        self.whiten = whiten
        self.name = name
        self.needs_colour = False
        self._mean: NDArray[np.float64] | None = None
        self._basis: NDArray[np.float64] | None = None

    def _raw(self, images: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        if self.size < 2:
            raise InvalidProblem(f"size: must be at least 2, got {self.size}")
        x = np.stack([area_resize(luminance(im), self.size).ravel() for im in images])
        x -= x.mean(axis=1, keepdims=True)
        sd = x.std(axis=1, keepdims=True)
        return x / np.where(sd > 1e-12, sd, 1.0)

    def fit(self, images: Sequence[NDArray[np.float64]]) -> PixelPCA:
        """Learn the PCA basis from training images."""
        x = self._raw(images)
        self._mean = x.mean(axis=0)
        k = min(self.n_components, len(x) - 1, x.shape[1])
        if k <= 0:
            self._basis = np.eye(x.shape[1])
        else:
            _, sv, vt = np.linalg.svd(x - self._mean, full_matrices=False)
            self._basis = vt[:k].T
            if self.whiten:
                sd = sv[:k] / np.sqrt(max(len(x) - 1, 1))
                self._basis = self._basis / np.where(sd > 1e-12, sd, 1.0)
        return self

    def transform(self, images: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Features of shape (n_images, n_components)."""
        if self._mean is None or self._basis is None:
            raise InvalidProblem("PixelPCA: call fit() on training images before transform()")
        return (self._raw(images) - self._mean) @ self._basis


class HOGDescriptor:
    """Histogram of oriented gradients of the resampled image (needs scikit-image).

    Parameters
    ----------
    size : int, default 32
    pixels_per_cell : int, default 8
    orientations : int, default 9
    per_channel : bool, default False
        ``True`` (``hog-rgb``): one HOG per colour channel, concatenated; needs colour images.
        ``False``: the HOG of the luminance.
    """

    def __init__(
        self,
        *,
        size: int = 32,
        pixels_per_cell: int = 8,
        orientations: int = 9,
        per_channel: bool = False,
    ) -> None:
        self.size = size
        self.pixels_per_cell = pixels_per_cell
        self.orientations = orientations
        self.per_channel = per_channel
        self.needs_colour = per_channel
        self.name = "hog-rgb" if per_channel else "hog"

    def fit(self, images: Sequence[NDArray[np.float64]]) -> HOGDescriptor:
        """Nothing to learn; returns ``self``."""
        return self

    def _hog(self, plane: NDArray[np.float64]) -> NDArray[np.float64]:
        from skimage.feature import hog

        ppc = (self.pixels_per_cell, self.pixels_per_cell)
        out: NDArray[np.float64] = hog(
            area_resize(plane, self.size),
            orientations=self.orientations,
            pixels_per_cell=ppc,
            cells_per_block=(2, 2),
            feature_vector=True,
        )
        return out

    def transform(self, images: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Features of shape (n_images, n_hog_features) (three times that per channel)."""
        if not self.per_channel:
            return np.stack([self._hog(luminance(im)) for im in images])
        _require_colour(self.name, images)
        return np.stack(
            [np.concatenate([self._hog(np.asarray(im)[..., k]) for k in range(3)]) for im in images]
        )


def _require_colour(name: str, images: Sequence[NDArray[np.float64]]) -> None:
    for i, im in enumerate(images):
        if not _is_colour(np.asarray(im)):
            raise InvalidProblem(
                f"descriptor {name}: image {i} is grayscale (shape {np.shape(im)}); a colour "
                "descriptor needs colour images (see descriptors_for)"
            )


class LBPDescriptor:
    """Uniform local binary patterns: a histogram per cell of a grid (needs scikit-image).

    Parameters
    ----------
    size : int, default 64
        Side of the resampled luminance image.
    points, radius : int, default 8, 1
        The LBP neighbourhood (``points`` samples on a circle of ``radius`` pixels).
    grid : int, default 4
        Cells per side; each has a ``points + 2``-bin histogram of uniform patterns.
    """

    def __init__(self, *, size: int = 64, points: int = 8, radius: int = 1, grid: int = 4) -> None:
        self.size = size
        self.points = points
        self.radius = radius
        self.grid = grid
        self.name = "lbp"
        self.needs_colour = False

    def fit(self, images: Sequence[NDArray[np.float64]]) -> LBPDescriptor:
        """Nothing to learn; returns ``self``."""
        return self

    def transform(self, images: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Features of shape (n_images, grid * grid * (points + 2)), each cell's sum 1."""
        from skimage.feature import local_binary_pattern

        if self.size < self.grid or self.grid < 1:
            raise InvalidProblem(
                f"lbp: size {self.size} must be at least grid {self.grid} >= 1 cells per side"
            )
        n_bins = self.points + 2
        edges = np.linspace(0, self.size, self.grid + 1).astype(int)
        out = []
        for im in images:
            # integer gray levels: LBP compares neighbours, and a float image's rounding noise
            # would flip the comparisons of flat regions
            g = np.round(area_resize(luminance(im), self.size) * 255).astype(np.uint8)
            code = local_binary_pattern(g, self.points, self.radius, method="uniform")
            feats = []
            for i in range(self.grid):
                for j in range(self.grid):
                    cell = code[edges[i] : edges[i + 1], edges[j] : edges[j + 1]]
                    h = np.bincount(cell.astype(np.intp).ravel(), minlength=n_bins)[:n_bins]
                    feats.append(h / max(h.sum(), 1))
            out.append(np.concatenate(feats))
        return np.stack(out)


class ColourHistogram:
    """A colour histogram in HSV: hue x saturation jointly, and value alone (needs colour).

    Parameters
    ----------
    hue_bins, saturation_bins, value_bins : int, default 12, 4, 8
    size : int, default 32
        Side of the resampled image (area averaging per channel).

    Notes
    -----
    Pixels are weighted by their saturation in the hue x saturation histogram's mass, so the
    hue of gray pixels (undefined) does not count; the histograms are normalized to sum 1 and
    square-rooted (a linear model on them compares Hellinger distances).
    """

    def __init__(
        self, *, hue_bins: int = 12, saturation_bins: int = 4, value_bins: int = 8, size: int = 32
    ) -> None:
        self.hue_bins = hue_bins
        self.saturation_bins = saturation_bins
        self.value_bins = value_bins
        self.size = size
        self.name = "colour"
        self.needs_colour = True

    def fit(self, images: Sequence[NDArray[np.float64]]) -> ColourHistogram:
        """Nothing to learn; returns ``self``."""
        return self

    def transform(self, images: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Features of shape (n_images, hue_bins * saturation_bins + value_bins)."""
        from skimage.color import rgb2hsv

        _require_colour(self.name, images)
        hb, sb, vb = self.hue_bins, self.saturation_bins, self.value_bins
        out = []
        for im in images:
            rgb = np.stack(
                [area_resize(np.asarray(im)[..., k], self.size) for k in range(3)], axis=-1
            )
            hsv = rgb2hsv(np.clip(rgb, 0.0, 1.0)).reshape(-1, 3)
            h = np.minimum((hsv[:, 0] * hb).astype(np.intp), hb - 1)
            s_ = np.minimum((hsv[:, 1] * sb).astype(np.intp), sb - 1)
            v = np.minimum((hsv[:, 2] * vb).astype(np.intp), vb - 1)
            hs = np.bincount(h * sb + s_, weights=hsv[:, 1], minlength=hb * sb)
            vh = np.bincount(v, minlength=vb).astype(np.float64)
            hs = hs / hs.sum() if hs.sum() > 0 else hs
            out.append(np.sqrt(np.concatenate([hs, vh / vh.sum()])))
        return np.stack(out)


class ConcatDescriptor:
    """Several descriptors side by side, each block at unit RMS norm on the training images.

    Colour parts are dropped at :meth:`fit` when the training images have no colour (then no
    colour feature is computed; with one part left its features are that part's, unscaled).

    Parameters
    ----------
    parts : sequence of Descriptor
    """

    def __init__(self, parts: Sequence[Descriptor]) -> None:
        if not parts:
            raise InvalidProblem("descriptor: a combination needs at least one part")
        self.parts = list(parts)
        self.name = "+".join(p.name for p in self.parts)
        self.needs_colour = all(p.needs_colour for p in self.parts)
        self.used: list[Descriptor] = []
        self.dropped: list[str] = []
        self._scale: list[float] = []

    def fit(self, images: Sequence[NDArray[np.float64]]) -> ConcatDescriptor:
        """Fit every part that the images support; learn each block's scale."""
        colour = has_colour(images)
        self.used = [p for p in self.parts if colour or not p.needs_colour]
        self.dropped = [p.name for p in self.parts if not (colour or not p.needs_colour)]
        if not self.used:
            raise InvalidProblem(
                f"descriptor {self.name}: every part needs colour and the images are grayscale"
            )
        self._scale = []
        for part in self.used:
            part.fit(images)
            if len(self.used) == 1:  # nothing to balance: the part's own features
                self._scale.append(1.0)
                continue
            x = part.transform(images)
            rms = float(np.sqrt(np.mean(np.sum(x * x, axis=1))))
            self._scale.append(1.0 / rms if rms > 0 else 1.0)
        return self

    def transform(self, images: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Features of shape (n_images, sum of the used parts' sizes)."""
        if not self.used:
            raise InvalidProblem(f"descriptor {self.name}: call fit() before transform()")
        return np.concatenate(
            [p.transform(images) * k for p, k in zip(self.used, self._scale, strict=True)], axis=1
        )


#: Registry of descriptor names (join names with ``+`` to combine them).
DESCRIPTORS = ("pixels", "wpixels", "hog", "lbp", "hog-rgb", "colour")


def _one(name: str) -> Descriptor:
    if name == "pixels":
        return PixelPCA()
    if name == "wpixels":
        return PixelPCA(size=32, whiten=True, name="wpixels")
    if name == "hog":
        return HOGDescriptor()
    if name == "lbp":
        return LBPDescriptor()
    if name == "hog-rgb":
        return HOGDescriptor(per_channel=True)
    if name == "colour":
        return ColourHistogram()
    raise InvalidProblem(
        f"descriptor: expected one of {list(DESCRIPTORS)} or names joined by '+', got {name!r}"
    )


def make_descriptor(name: str) -> Descriptor:
    """A fresh descriptor by name: one of :data:`DESCRIPTORS`, or several joined by ``+``."""
    if not isinstance(name, str):
        raise InvalidProblem(f"descriptor: expected a name, got {name!r:.60}")
    parts = name.split("+")
    if len(parts) == 1:
        return _one(name)
    if len(set(parts)) != len(parts):
        raise InvalidProblem(f"descriptor {name!r}: a part is named twice")
    return ConcatDescriptor([_one(p) for p in parts])


def descriptors_for(names: Sequence[str], images: Sequence[NDArray[np.float64]]) -> list[str]:
    """The names of ``names`` that apply to ``images``: on a grayscale set, those that need
    colour are left out and combinations keep only their grayscale parts (duplicates of a name
    already listed are dropped), so nothing is computed twice or from absent colour."""
    colour = has_colour(images)
    out: list[str] = []
    for name in names:
        parts = [p for p in name.split("+") if colour or not _one(p).needs_colour]
        kept = "+".join(parts)
        if kept and kept not in out:
            out.append(kept)
    return out
