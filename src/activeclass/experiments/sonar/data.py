"""Sonar data sets: the simulated hull passes of the paper's experiment, and real logs.

Simulated data (:func:`make_experiment_data`) mirrors Section 5.2 of the paper: one hull,
one target, two different vehicle trajectories past it at about 2 frames a second, 100
training frames from one and 75 test frames from the other (in recorded order), poses as a
DVL would report them (drifting dead reckoning plus white noise), and passes over a clean
hull section for the detection problem.

Real logs use this directory layout (read with :func:`read_log_dir`, written with
:func:`write_log_dir`)::

    DIR/
      meta.json            optional: {"fps": 2.0, "target_position": [x, y, z],
                                      "heading_units": "rad" | "deg",
                                      "sonar": {SonarConfig fields}}
      train/               labelled frames: the threshold and the predictor are fit here
        poses.csv          header: frame,x,y,z,heading[,any other columns]
        frames/<frame>.png | <frame>.npy
        masks/<frame>.png | <frame>.npy     (required in train/ and test/, optional elsewhere)
      test/                the frames to order (recorded order = poses.csv row order)
        ...
      test-repeat-<k>/     optional: more passes with the target over the test poses
      clean-train/         optional: a pass with no target (detector's target-absent model)
      clean-test-<k>/      optional: passes with no target over the test poses

``frame`` is an integer id; ``frames/<frame>`` is found as ``%06d`` or plain ``%d`` with
either extension. NPY frames are float intensities used as they are; PNG frames (8 or 16
bit grayscale) are divided by their dtype's maximum. A mask pixel is target when nonzero.
Positions are metres in any fixed world frame shared by all splits; ``heading`` is the
vehicle's heading (radians unless ``meta.json`` says ``"heading_units": "deg"``). Without
``target_position`` the orderings that need it (``min-distance``, ``max-angle``) use an
estimate from the training masks (see :func:`estimate_target_position`), which needs the
``sonar`` geometry (frames as ``[range_bin, beam]`` polar images); without either they are
left out. ``sonar`` also lets the figures draw frames as fans.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from activeclass.errors import InvalidProblem
from activeclass.experiments.sonar.simulator import (
    HullConfig,
    SonarConfig,
    SonarScene,
    TargetConfig,
    expected_frames,
    render_many,
)

__all__ = [
    "SonarDataset",
    "SonarExperimentData",
    "TrajectoryConfig",
    "dvl_poses",
    "estimate_target_position",
    "make_experiment_data",
    "read_log_dir",
    "trajectory",
    "write_log_dir",
]


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity
class SonarDataset:
    """A sequence of sonar frames with poses.

    Attributes
    ----------
    images : ndarray of shape (n_frames, n_rows, n_cols), float32
        Intensities (simulated: rows are range bins, columns beams).
    poses : ndarray of shape (n_frames, 4)
        Reported (noisy) poses ``[x, y, z, heading]``, heading in radians.
    masks : ndarray of shape (n_frames, n_rows, n_cols), bool, or None
        Ground-truth target pixels.
    true_poses : ndarray of shape (n_frames, 4) or None
        The poses the frames were rendered from (simulation only).
    frame_ids : ndarray of shape (n_frames,), int
        Frame identifiers, in recorded order.
    name : str
    """

    images: np.ndarray
    poses: np.ndarray
    masks: np.ndarray | None = None
    true_poses: np.ndarray | None = None
    frame_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    name: str = ""

    def __post_init__(self) -> None:
        n = self.images.shape[0]
        if self.images.ndim != 3:
            raise InvalidProblem(
                f"SonarDataset.images must have shape (n_frames, rows, cols), got {self.images.shape}"
            )
        if self.poses.shape != (n, 4):
            raise InvalidProblem(
                f"SonarDataset.poses must have shape ({n}, 4), got {self.poses.shape}"
            )
        if self.masks is not None and self.masks.shape != self.images.shape:
            raise InvalidProblem(
                f"SonarDataset.masks must have shape {self.images.shape}, got {self.masks.shape}"
            )
        if self.frame_ids.size == 0 and n > 0:
            object.__setattr__(self, "frame_ids", np.arange(n))
        if self.frame_ids.shape != (n,):
            raise InvalidProblem(
                f"SonarDataset.frame_ids must have shape ({n},), got {self.frame_ids.shape}"
            )

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.images.shape[0])


@dataclass(frozen=True, eq=False)  # holds arrays: compare by identity
class SonarExperimentData:
    """Training, test and clean-hull frames of one experiment.

    Attributes
    ----------
    train, test : SonarDataset
        Labelled training frames (one trajectory); test frames (another trajectory) in
        recorded order.
    test_repeats : tuple of SonarDataset
        Further passes with the target along the test poses (new speckle), for the
        detection problem; may be empty.
    clean_train : SonarDataset or None
        A pass over a hull section without the target along the training trajectory (the
        detector's target-absent model is learned here).
    clean_test : tuple of SonarDataset
        Passes over a clean section along the test poses (target-absent test instances).
    target_position : ndarray of shape (3,) or None
        The target's position in the pose frame (centre of its top face when simulated).
    config : SonarConfig or None
        The sonar that took the frames, when known.
    source : str
        ``"simulated"`` or the directory the frames were read from.
    """

    train: SonarDataset
    test: SonarDataset
    test_repeats: tuple[SonarDataset, ...] = ()
    clean_train: SonarDataset | None = None
    clean_test: tuple[SonarDataset, ...] = ()
    target_position: np.ndarray | None = None
    config: SonarConfig | None = None
    source: str = "simulated"


# -- trajectories ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TrajectoryConfig:
    """A vehicle pass along the hull: piecewise-linear legs with heading and standoff wobble.

    Parameters
    ----------
    legs : tuple of ((x0, y0), (x1, y1))
        Straight legs, driven in order; frames are spread over legs by their length.
    standoff : tuple of float
        ``(mean, amplitude)`` of the sonar's height above the hull (m); the amplitude
        oscillates with ``standoff_period`` seconds.
    heading_wobble_deg : float
        Amplitude of the sinusoidal heading oscillation about the leg direction.
    wobble_period : float
        Period (s) of the heading oscillation.
    standoff_period : float
        Period (s) of the standoff oscillation.
    phase : float
        Phase (rad) of both oscillations.
    """

    legs: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    standoff: tuple[float, float] = (1.3, 0.25)
    heading_wobble_deg: float = 25.0
    wobble_period: float = 11.0
    standoff_period: float = 17.0
    phase: float = 0.0


TRAIN_TRAJECTORY = TrajectoryConfig(
    legs=(((-7.0, -0.55), (-0.6, -0.75)), ((-6.8, 0.65), (-0.4, 0.45))),
    standoff=(1.3, 0.3),
    heading_wobble_deg=28.0,
    wobble_period=9.0,
    phase=0.3,
)
"""Training pass: two parallel legs either side of the target (100 frames)."""

TEST_TRAJECTORY = TrajectoryConfig(
    legs=(((-10.0, 1.6), (-0.7, -0.35)),),
    standoff=(1.25, 0.25),
    heading_wobble_deg=22.0,
    wobble_period=13.0,
    standoff_period=23.0,
    phase=1.7,
)
"""Test pass: one diagonal leg, starting far from the target (75 frames)."""


def trajectory(config: TrajectoryConfig, n_frames: int, *, fps: float = 2.0) -> np.ndarray:
    """True vehicle poses of a pass, shape (n_frames, 4): ``[x, y, z, heading]``.

    Frames are evenly spaced in time along the concatenated legs.
    """
    if n_frames < 1:
        raise InvalidProblem(f"n_frames must be >= 1, got {n_frames!r}")
    legs = np.asarray(config.legs, dtype=float)  # (L, 2, 2)
    lengths = np.linalg.norm(legs[:, 1] - legs[:, 0], axis=1)
    # Frames per leg proportional to length, at least one each.
    share = np.maximum(1, np.round(n_frames * lengths / lengths.sum()).astype(int))
    share[-1] = n_frames - share[:-1].sum()
    if share[-1] < 1:
        raise InvalidProblem(f"n_frames={n_frames} is too few for {len(legs)} legs")
    leg_idx = np.repeat(np.arange(len(legs)), share)
    frac = np.concatenate([(np.arange(k) + 0.5) / k for k in share])
    start = legs[leg_idx, 0]
    delta = legs[leg_idx, 1] - legs[leg_idx, 0]
    xy = start + frac[:, None] * delta
    time = np.arange(n_frames) / fps
    base_heading = np.arctan2(delta[:, 1], delta[:, 0])
    heading = base_heading + np.deg2rad(config.heading_wobble_deg) * np.sin(
        2 * np.pi * time / config.wobble_period + config.phase
    )
    z = config.standoff[0] + config.standoff[1] * np.sin(
        2 * np.pi * time / config.standoff_period + config.phase
    )
    return np.column_stack([xy, z, _wrap(heading)])


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def dvl_poses(
    true_poses: np.ndarray,
    *,
    rng: np.random.Generator,
    drift_per_m: float = 0.01,
    position_sd: float = 0.02,
    heading_sd_deg: float = 1.0,
    heading_bias_deg: float = 1.5,
) -> np.ndarray:
    """Poses as dead reckoning from a DVL and compass would report them.

    Position error is a random walk whose step standard deviation is ``drift_per_m`` times
    the distance travelled, plus white noise ``position_sd``; heading has a constant bias
    drawn with standard deviation ``heading_bias_deg`` plus white noise ``heading_sd_deg``.
    Depth (``z``) gets white noise only (a pressure sensor).

    Parameters
    ----------
    true_poses : ndarray of shape (n_frames, 4)
    rng : numpy.random.Generator

    Returns
    -------
    ndarray of shape (n_frames, 4)
    """
    p = np.asarray(true_poses, dtype=float)
    step = np.r_[0.0, np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)]
    walk = np.cumsum(rng.standard_normal((len(p), 2)) * (drift_per_m * step)[:, None], axis=0)
    xy = p[:, :2] + walk + rng.normal(0.0, position_sd, size=(len(p), 2))
    z = p[:, 2] + rng.normal(0.0, position_sd, size=len(p))
    bias = rng.normal(0.0, np.deg2rad(heading_bias_deg))
    heading = p[:, 3] + bias + rng.normal(0.0, np.deg2rad(heading_sd_deg), size=len(p))
    return np.column_stack([xy, z, _wrap(heading)])


def _render(
    scene: SonarScene,
    true: np.ndarray,
    config: SonarConfig,
    name: str,
    *,
    rng: np.random.Generator,
    reported: np.ndarray | None = None,
    expected: tuple[np.ndarray, np.ndarray] | None = None,
) -> SonarDataset:
    images, masks = render_many(scene, true, config, rng=rng, expected=expected)
    return SonarDataset(
        images=images,
        poses=dvl_poses(true, rng=rng) if reported is None else reported,
        masks=masks,
        true_poses=true,
        name=name,
    )


def make_experiment_data(
    *,
    rng: np.random.Generator,
    config: SonarConfig | None = None,
    hull: HullConfig | None = None,
    target: TargetConfig | None = None,
    n_train: int = 100,
    n_test: int = 75,
    n_test_repeats: int = 0,
    n_clean_test: int = 0,
    clean_train: bool = False,
    train_trajectory: TrajectoryConfig = TRAIN_TRAJECTORY,
    test_trajectory: TrajectoryConfig = TEST_TRAJECTORY,
    fps: float = 2.0,
    progress: bool = False,
) -> SonarExperimentData:
    """Simulate the paper's data: training pass, test pass and clean-hull passes.

    Clean passes fly over a different hull section of the same kind (a new texture, no
    target) with the same poses as the passes they mirror; repeated and clean test passes
    reuse the test pass's reported poses, so all test instances share their views.

    Parameters
    ----------
    rng : numpy.random.Generator
        Hull texture, speckle and DVL noise (keyword-only).
    n_train, n_test : int
        Frames in the training and test passes (paper: 100 and 75).
    n_test_repeats : int
        Extra passes with the target along the test poses.
    n_clean_test : int
        Passes over the clean section along the test poses.
    clean_train : bool
        Also fly the training trajectory over the clean section.
    progress : bool, default False
        A tqdm bar (stderr) over the passes.

    Returns
    -------
    SonarExperimentData
    """
    from tqdm.auto import tqdm

    config = SonarConfig() if config is None else config
    n_passes = 2 + n_test_repeats + int(clean_train) + n_clean_test
    bar = tqdm(total=n_passes, desc="sonar passes", unit="pass", disable=not progress, leave=False)

    def render(*args: Any, **kwargs: Any) -> SonarDataset:
        out = _render(*args, **kwargs)
        bar.update()
        return out

    scene = SonarScene.make(hull, target, rng=rng)
    train_true = trajectory(train_trajectory, n_train, fps=fps)
    test_true = trajectory(test_trajectory, n_test, fps=fps)
    train = render(scene, train_true, config, "train", rng=rng)
    # Passes along the same poses over the same scene differ only in their noise: their
    # geometry is rendered once (the noise draws are those of rendering each pass in full).
    seen = expected_frames(scene, test_true, config)
    test = render(scene, test_true, config, "test", rng=rng, expected=seen)
    repeats = tuple(
        render(
            scene, test_true, config, f"test-{k + 1}", rng=rng, reported=test.poses, expected=seen
        )
        for k in range(n_test_repeats)
    )
    del seen
    clean_tr: SonarDataset | None = None
    clean_te: tuple[SonarDataset, ...] = ()
    if clean_train or n_clean_test:
        clean_scene = SonarScene.make(hull, None, rng=rng, with_target=False)
        if clean_train:
            clean_tr = render(clean_scene, train_true, config, "clean-train", rng=rng)
        clean = expected_frames(clean_scene, test_true, config) if n_clean_test else None
        clean_te = tuple(
            render(
                clean_scene,
                test_true,
                config,
                f"clean-test-{k}",
                rng=rng,
                reported=test.poses,
                expected=clean,
            )
            for k in range(n_clean_test)
        )
    bar.close()
    tg = scene.target
    if tg is None:
        raise InvalidProblem("the experiment scene needs a target")
    top = float(scene.hull_height(np.float64(tg.position[0]), np.float64(tg.position[1])))
    position = np.array([tg.position[0], tg.position[1], top + tg.size[2]])
    return SonarExperimentData(
        train=train,
        test=test,
        test_repeats=repeats,
        clean_train=clean_tr,
        clean_test=clean_te,
        target_position=position,
        config=config,
    )


def estimate_target_position(
    data: SonarDataset, config: SonarConfig, *, tilt_deg: float | None = None
) -> np.ndarray:
    """Estimate the target's world position from labelled frames and their poses.

    Each frame's mask centroid gives a range and bearing; the point at that range and
    bearing on the boresight's elevation is mapped to the world with the frame's pose; the
    estimate is the median over frames with a non-empty mask.

    Returns
    -------
    ndarray of shape (3,)
    """
    if data.masks is None:
        raise InvalidProblem(
            f"estimate_target_position needs masks; dataset {data.name!r} has none"
        )
    tilt = np.deg2rad(config.tilt_deg if tilt_deg is None else tilt_deg)
    rows = np.arange(data.masks.shape[1])
    cols = np.arange(data.masks.shape[2])
    counts = data.masks.sum(axis=(1, 2))
    have = counts > 0
    if not have.any():
        raise InvalidProblem(f"no frame of dataset {data.name!r} has a non-empty mask")
    m = data.masks[have].astype(float)
    row_c = (m.sum(axis=2) @ rows) / counts[have]
    col_c = (m.sum(axis=1) @ cols) / counts[have]
    rng_m = config.min_range + (row_c + 0.5) * (config.max_range - config.min_range) / m.shape[1]
    az = ((col_c + 0.5) / m.shape[2] - 0.5) * np.deg2rad(config.horizontal_fov_deg)
    pose = data.poses[have]
    horiz = rng_m * np.cos(tilt)
    # Forward (cos h, sin h) and starboard (sin h, -cos h); positive azimuth is starboard.
    c, s = np.cos(pose[:, 3]), np.sin(pose[:, 3])
    fwd = horiz * np.cos(az)
    stb = horiz * np.sin(az)
    pts = np.column_stack(
        [
            pose[:, 0] + fwd * c + stb * s,
            pose[:, 1] + fwd * s - stb * c,
            pose[:, 2] - rng_m * np.sin(tilt),
        ]
    )
    return np.median(pts, axis=0)


# -- real-log directories -------------------------------------------------------------------


def _read_image(path: Path) -> np.ndarray:
    if path.suffix == ".npy":
        return np.load(path)
    try:
        import cv2
    except ImportError:  # pragma: no cover - depends on the environment
        import matplotlib.image as mpimg

        arr = np.asarray(mpimg.imread(path))
        return arr if arr.ndim == 2 else arr[..., 0]
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InvalidProblem(f"cannot read image file {str(path)!r}")
    if img.ndim == 3:
        img = img[..., 0]
    return img


def _find(folder: Path, frame: int) -> Path | None:
    for stem in (f"{frame:06d}", f"{frame}"):
        for ext in (".npy", ".png"):
            p = folder / f"{stem}{ext}"
            if p.exists():
                return p
    return None


def _read_split(folder: Path, name: str, heading_scale: float, need_masks: bool) -> SonarDataset:
    poses_path = folder / "poses.csv"
    if not poses_path.exists():
        raise InvalidProblem(f"missing {str(poses_path)!r}")
    table = pd.read_csv(poses_path)
    missing = [c for c in ("frame", "x", "y", "z", "heading") if c not in table.columns]
    if missing:
        raise InvalidProblem(
            f"{str(poses_path)!r} lacks columns {missing}; has {list(table.columns)}"
        )
    frames = table["frame"].to_numpy(dtype=int)
    images = []
    masks = []
    for k, frame in enumerate(frames):
        p = _find(folder / "frames", int(frame))
        if p is None:
            raise InvalidProblem(
                f"{name}: no frames/{frame:06d}.npy or .png (row {k} of poses.csv)"
            )
        img = _read_image(p)
        if img.dtype.kind in "ui":
            img = img.astype(np.float32) / np.iinfo(img.dtype).max
        images.append(np.asarray(img, dtype=np.float32))
        mp = _find(folder / "masks", int(frame))
        if mp is None and need_masks:
            raise InvalidProblem(f"{name}: no masks/{frame:06d}.npy or .png (row {k} of poses.csv)")
        masks.append(None if mp is None else np.asarray(_read_image(mp)) != 0)
    shapes = {im.shape for im in images}
    if len(shapes) > 1:
        raise InvalidProblem(f"{name}: frames differ in shape: {sorted(shapes)}")
    have_masks = all(m is not None for m in masks) and len(masks) > 0
    poses = table[["x", "y", "z", "heading"]].to_numpy(dtype=float)
    poses[:, 3] *= heading_scale
    return SonarDataset(
        images=np.stack(images) if images else np.zeros((0, 1, 1), np.float32),
        poses=poses,
        masks=np.stack(masks) if have_masks else None,  # type: ignore[arg-type]
        frame_ids=frames,
        name=name,
    )


def read_log_dir(path: str | Path) -> SonarExperimentData:
    """Read a real-log directory in the layout described in this module's docstring."""
    root = Path(path)
    if not root.is_dir():
        raise InvalidProblem(f"data directory {str(root)!r} does not exist")
    meta: dict = {}
    if (root / "meta.json").exists():
        meta = json.loads((root / "meta.json").read_text())
    units = meta.get("heading_units", "rad")
    if units not in ("rad", "deg"):
        raise InvalidProblem(f"meta.json heading_units must be 'rad' or 'deg', got {units!r}")
    scale = np.pi / 180 if units == "deg" else 1.0
    train = _read_split(root / "train", "train", scale, need_masks=True)
    test = _read_split(root / "test", "test", scale, need_masks=True)
    repeats = tuple(
        _read_split(d, d.name, scale, need_masks=False)
        for d in sorted(root.glob("test-repeat-*"))
        if d.is_dir()
    )
    clean_train = None
    if (root / "clean-train").is_dir():
        clean_train = _read_split(root / "clean-train", "clean-train", scale, need_masks=False)
    clean_test = tuple(
        _read_split(d, d.name, scale, need_masks=False)
        for d in sorted(root.glob("clean-test-*"))
        if d.is_dir()
    )
    for ds in repeats + clean_test:
        if ds.n_frames != test.n_frames:
            raise InvalidProblem(
                f"{ds.name}: has {ds.n_frames} frames, the test pass has {test.n_frames}; "
                "repeated and clean test passes must share the test poses"
            )
    tp = meta.get("target_position")
    config = None
    if "sonar" in meta:
        config = SonarConfig(**meta["sonar"])
    return SonarExperimentData(
        train=train,
        test=test,
        test_repeats=repeats,
        clean_train=clean_train,
        clean_test=clean_test,
        target_position=None if tp is None else np.asarray(tp, dtype=float),
        config=config,
        source=str(root),
    )


def write_log_dir(
    data: SonarExperimentData, path: str | Path, *, image_format: str = "npy"
) -> Path:
    """Write ``data`` in the real-log layout (NPY float frames, or 16-bit PNG).

    Returns the directory written.
    """
    if image_format not in ("npy", "png"):
        raise InvalidProblem(f"image_format must be 'npy' or 'png', got {image_format!r}")
    root = Path(path)
    root.mkdir(parents=True, exist_ok=True)
    meta: dict = {"fps": 2.0, "heading_units": "rad"}
    if data.target_position is not None:
        meta["target_position"] = [float(v) for v in data.target_position]
    if data.config is not None:
        from dataclasses import asdict

        meta["sonar"] = asdict(data.config)
    (root / "meta.json").write_text(json.dumps(meta, indent=2))
    splits = [("train", data.train), ("test", data.test)]
    splits += [(f"test-repeat-{k}", d) for k, d in enumerate(data.test_repeats)]
    if data.clean_train is not None:
        splits.append(("clean-train", data.clean_train))
    splits += [(f"clean-test-{k}", d) for k, d in enumerate(data.clean_test)]
    for split, ds in splits:
        folder = root / split
        (folder / "frames").mkdir(parents=True, exist_ok=True)
        if ds.masks is not None:
            (folder / "masks").mkdir(parents=True, exist_ok=True)
        pd.DataFrame(
            {
                "frame": ds.frame_ids,
                "x": ds.poses[:, 0],
                "y": ds.poses[:, 1],
                "z": ds.poses[:, 2],
                "heading": ds.poses[:, 3],
            }
        ).to_csv(folder / "poses.csv", index=False)
        for k, frame in enumerate(ds.frame_ids):
            stem = f"{int(frame):06d}"
            if image_format == "npy":
                np.save(folder / "frames" / f"{stem}.npy", ds.images[k])
                if ds.masks is not None:
                    np.save(folder / "masks" / f"{stem}.npy", ds.masks[k])
            else:
                import cv2

                img = np.clip(ds.images[k], 0.0, 1.0)
                cv2.imwrite(
                    str(folder / "frames" / f"{stem}.png"), np.round(img * 65535).astype(np.uint16)
                )
                if ds.masks is not None:
                    cv2.imwrite(
                        str(folder / "masks" / f"{stem}.png"), ds.masks[k].astype(np.uint8) * 255
                    )
    return root
