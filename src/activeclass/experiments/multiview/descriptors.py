"""Image descriptors: fixed-length feature vectors from grayscale images of any size.

Three descriptors, chosen by name with :func:`make_descriptor`:

``pixels``
    Area-resample to ``size x size`` (16 by default), standardize each image to zero mean and
    unit variance (sonar gain changes between frames), then project on the leading principal
    components of the *training* images (PCA by SVD, numpy only).
``wpixels``
    The same at 32 x 32, whitened (each component divided by its training standard deviation).
``hog``
    Histogram of oriented gradients (:func:`skimage.feature.hog`, an optional dependency) of
    the image area-resampled to ``size x size`` (32 by default).

Both follow the fit-on-training / transform-anything pattern; ``fit`` never sees test images.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from activeclass.errors import InvalidProblem

__all__ = [
    "DESCRIPTORS",
    "Descriptor",
    "HOGDescriptor",
    "PixelPCA",
    "area_resize",
    "make_descriptor",
]


def _area_weights(n_in: int, n_out: int) -> NDArray[np.float64]:
    """Row-stochastic (n_out, n_in) matrix averaging each output cell's input footprint."""
    edges = np.linspace(0.0, n_in, n_out + 1)
    lo, hi = edges[:-1, None], edges[1:, None]
    pix = np.arange(n_in)[None, :]
    overlap = np.clip(np.minimum(hi, pix + 1) - np.maximum(lo, pix), 0.0, None)
    return overlap / overlap.sum(axis=1, keepdims=True)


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
        self._mean: NDArray[np.float64] | None = None
        self._basis: NDArray[np.float64] | None = None

    def _raw(self, images: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        if self.size < 2:
            raise InvalidProblem(f"size: must be at least 2, got {self.size}")
        x = np.stack([area_resize(im, self.size).ravel() for im in images])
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
    """

    def __init__(self, *, size: int = 32, pixels_per_cell: int = 8, orientations: int = 9) -> None:
        self.size = size
        self.pixels_per_cell = pixels_per_cell
        self.orientations = orientations
        self.name = "hog"

    def fit(self, images: Sequence[NDArray[np.float64]]) -> HOGDescriptor:
        """Nothing to learn; returns ``self``."""
        return self

    def transform(self, images: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
        """Features of shape (n_images, n_hog_features)."""
        from skimage.feature import hog

        ppc = (self.pixels_per_cell, self.pixels_per_cell)
        return np.stack(
            [
                hog(
                    area_resize(im, self.size),
                    orientations=self.orientations,
                    pixels_per_cell=ppc,
                    cells_per_block=(2, 2),
                    feature_vector=True,
                )
                for im in images
            ]
        )


#: Registry of descriptor names.
DESCRIPTORS = ("pixels", "wpixels", "hog")


def make_descriptor(name: str) -> Descriptor:
    """A fresh descriptor by name (one of :data:`DESCRIPTORS`)."""
    if name == "pixels":
        return PixelPCA()
    if name == "wpixels":
        return PixelPCA(size=32, whiten=True, name="wpixels")
    if name == "hog":
        return HOGDescriptor()
    raise InvalidProblem(f"descriptor: expected one of {list(DESCRIPTORS)}, got {name!r}")
