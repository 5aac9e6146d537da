"""Active classification on real multi-view image sets.

Any labelled set of images with view angles (a manifest CSV, or the turntable and COIL readers)
becomes an :class:`activeclass.Problem`: image descriptors, a nearest-neighbour classifier, and
an observation model ``P(predicted class | true class, view)`` estimated on the training split
only. :mod:`~activeclass.experiments.multiview.benchmark` replays real test images under the library's
policies; the marine-debris forward-looking-sonar turntable set is the reference benchmark.

Modules: :mod:`.datasets` (manifest, readers, splits), :mod:`.descriptors`, :mod:`.model`
(observation models, calibration, known/unknown-pose problems), :mod:`.policies` (``sweep``),
:mod:`.benchmark`, :mod:`.cli`.
"""

from __future__ import annotations

from activeclass.experiments.multiview.datasets import (
    Manifest,
    ReplayInstances,
    Split,
    group_instances,
    load_images,
    make_split,
    read_manifest,
    scan_coil,
    scan_turntable,
    write_manifest,
)

__all__ = [
    "Manifest",
    "ReplayInstances",
    "Split",
    "group_instances",
    "load_images",
    "make_split",
    "read_manifest",
    "scan_coil",
    "scan_turntable",
    "write_manifest",
]
