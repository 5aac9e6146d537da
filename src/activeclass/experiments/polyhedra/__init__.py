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

from typing import TYPE_CHECKING

from activeclass._lazy import lazy_names

if TYPE_CHECKING:  # what the names are, for type checkers; loaded on first use below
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

# Public name -> the module that defines it (nothing heavy loads before a name is used).
_LAZY: dict[str, str] = {
    "PolyhedraConfig": "activeclass.experiments.polyhedra.config",
    "PolyhedraExperiment": "activeclass.experiments.polyhedra.experiment",
    "Summary": "activeclass.experiments.polyhedra.experiment",
    "run": "activeclass.experiments.polyhedra.experiment",
    "SOLID_NAMES": "activeclass.experiments.polyhedra.geometry",
    "Camera": "activeclass.experiments.polyhedra.geometry",
    "Solid": "activeclass.experiments.polyhedra.geometry",
    "Viewpoints": "activeclass.experiments.polyhedra.geometry",
    "add_noise": "activeclass.experiments.polyhedra.geometry",
    "platonic_solid": "activeclass.experiments.polyhedra.geometry",
    "ray_depth": "activeclass.experiments.polyhedra.geometry",
    "render": "activeclass.experiments.polyhedra.geometry",
}

__getattr__, __dir__ = lazy_names(__name__, _LAZY)
