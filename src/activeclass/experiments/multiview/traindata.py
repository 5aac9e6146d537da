"""A split's images described for the candidates: :class:`~.candidates.TrainData`, cached.

Every descriptor the run's candidates name (:attr:`~.candidates.CandidateSpec.descriptor`) is
fitted on the training images and applied to both sets; a descriptor whose optional
dependency is missing is left out with a note, and one that reads colour is left out when the
training images have none (their candidates are then skipped with the reason). Images are
read in the run's colour mode (:data:`~.datasets.COLOUR_MODES`: ``auto`` keeps the colour of
colour images; a grayscale set reads as it always did). The known-
and unknown-pose runs of one manifest (``reproduce multiview`` runs both) share the last few
splits' descriptors, and through them the classifier scores memoized on the data
(:mod:`.candidates`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from activeclass.experiments.multiview import candidates as mvc
from activeclass.experiments.multiview.datasets import Manifest, load_images
from activeclass.experiments.multiview.descriptors import has_colour, make_descriptor
from activeclass.experiments.multiview.splits import Split

__all__ = ["descriptors_of", "train_data"]

#: The last splits' descriptors: (manifest, key, data, notes), most recent last.
_CACHE: list[tuple[Manifest, tuple[Any, ...], mvc.TrainData, list[str]]] = []
_CACHE_SIZE = 4


def descriptors_of(candidates: Sequence[mvc.CandidateSpec]) -> list[str]:
    """The descriptors to compute: the candidates' and ``pixels`` (the descriptor of record
    of the hard tables), sorted."""
    return sorted({"pixels", *(c.descriptor for c in candidates)})


def _describe(
    manifest: Manifest,
    split: Split,
    classes: tuple[str, ...],
    names: Sequence[str],
    notes: list[str],
    colour: str,
) -> mvc.TrainData:
    t = manifest.table
    cidx = {c: i for i, c in enumerate(classes)}
    paths = t["path"].to_numpy()
    train_imgs = load_images(paths[split.train], rows=split.train, colour=colour)
    test_imgs = load_images(paths[split.test], rows=split.test, colour=colour)
    in_colour = has_colour(train_imgs)
    train_x, test_x = {}, {}
    for name in names:
        if not in_colour and any(make_descriptor(p).needs_colour for p in name.split("+")):
            continue  # its candidates say why they were skipped
        try:
            d = make_descriptor(name).fit(train_imgs)
            train_x[name] = d.transform(train_imgs)
            test_x[name] = d.transform(test_imgs)
        except ImportError as exc:
            notes.append(f"descriptor {name} skipped: {exc}")
    return mvc.TrainData(
        train_x=train_x,
        test_x=test_x,
        label=np.array([cidx[c] for c in t["label"].to_numpy()[split.train]], dtype=np.intp),
        view=split.train_view,
        sequence=t["sequence"].to_numpy()[split.train].astype(str),
        yaw=t["view_deg"].to_numpy()[split.train],
        test_view=split.test_view,
        n_classes=len(classes),
        n_views=split.n_views,
        offset=0.5 if split.kind == "sparse" else 0.0,
        colour=in_colour,
    )


def train_data(
    manifest: Manifest,
    split: Split,
    classes: tuple[str, ...],
    names: Sequence[str],
    notes: list[str],
    colour: str = "auto",
) -> mvc.TrainData:
    """The descriptors ``names`` of ``split``'s images read in ``colour`` mode (cached per
    manifest object and split); notes of skipped descriptors are appended to ``notes`` every
    time."""
    key = (
        split.kind,
        split.n_views,
        np.asarray(split.train).tobytes(),
        np.asarray(split.test).tobytes(),
        np.asarray(split.train_view).tobytes(),
        np.asarray(split.test_view).tobytes(),
        classes,
        tuple(names),
        colour,
    )
    for i, (man, k, cached, cached_notes) in enumerate(_CACHE):
        if man is manifest and k == key:
            _CACHE.append(_CACHE.pop(i))
            notes += cached_notes
            return cached
    extra: list[str] = []
    data = _describe(manifest, split, classes, names, extra, colour)
    notes += extra
    _CACHE.append((manifest, key, data, extra))
    del _CACHE[:-_CACHE_SIZE]
    return data
