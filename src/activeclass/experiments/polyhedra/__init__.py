"""Section 5.1 of the paper: recognising platonic solids from noisy depth maps.

Modules
-------
geometry
    The five solids as half-space sets, viewpoints and exact ray-cast depth maps.
features
    Depth-to-intensity mapping and salient-feature detection (SURF / SIFT / ORB via OpenCV).
correspondence
    Matching test features to per-view class templates, and the learned observation model.
policies
    The paper's view-selection score as policies for the harness.
config, stages, evaluation, headline, figures
    The experiment's seams: settings, the cached stages (renders, templates, correspondence
    tables), the replay through ``ac.evaluate``, the headline / notes / ``report.md``, figures.
experiment
    ``activeclass reproduce polyhedra`` (:class:`PolyhedraExperiment`): :func:`run` writes
    figures, ``summary.json`` and ``report.md``.

OpenCV and matplotlib are optional: they are imported only inside the functions that use them.
"""

from __future__ import annotations

from activeclass.experiments.polyhedra.config import PolyhedraConfig
from activeclass.experiments.polyhedra.experiment import PolyhedraExperiment, Summary, run
from activeclass.experiments.polyhedra.geometry import (
    SOLID_NAMES,
    Camera,
    Solid,
    Viewpoints,
    add_noise,
    platonic_solid,
    ray_depth,
    render,
)

__all__ = [
    "SOLID_NAMES",
    "Camera",
    "PolyhedraConfig",
    "PolyhedraExperiment",
    "Solid",
    "Summary",
    "Viewpoints",
    "add_noise",
    "platonic_solid",
    "ray_depth",
    "render",
    "run",
]
