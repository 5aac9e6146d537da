"""Trajectories, DVL poses, the simulated data set and the real-log directory format."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from activeclass.errors import InvalidProblem
from activeclass.experiments.sonar.data import (
    TEST_TRAJECTORY,
    TRAIN_TRAJECTORY,
    SonarDataset,
    SonarExperimentData,
    dvl_poses,
    estimate_target_position,
    make_experiment_data,
    read_log_dir,
    trajectory,
    write_log_dir,
)
from activeclass.experiments.sonar.simulator import SonarConfig

TINY = SonarConfig(n_beams=24, n_range_bins=96, n_elevation_rays=192, n_azimuth_rays=1)


def test_trajectories_have_the_paper_sizes_and_frame_rate() -> None:
    train = trajectory(TRAIN_TRAJECTORY, 100, fps=2.0)
    test = trajectory(TEST_TRAJECTORY, 75, fps=2.0)
    assert train.shape == (100, 4) and test.shape == (75, 4)
    assert np.all(np.abs(train[:, 3]) <= np.pi) and np.all(train[:, 2] > 0.5)
    # Slow survey speed: about 0.1-0.5 m between frames at 2 fps (within a leg).
    step = np.linalg.norm(np.diff(test[:, :2], axis=0), axis=1)
    assert 0.05 < np.median(step) < 0.5
    # The two passes differ.
    assert not np.allclose(train[:75, :2], test[:, :2])


def test_dvl_noise_drifts_and_is_seeded() -> None:
    true = trajectory(TEST_TRAJECTORY, 75)
    a = dvl_poses(true, rng=np.random.default_rng(0))
    b = dvl_poses(true, rng=np.random.default_rng(0))
    c = dvl_poses(true, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    err = np.linalg.norm(a[:, :2] - true[:, :2], axis=1)
    assert 0.005 < err.mean() < 0.5
    big = dvl_poses(true, rng=np.random.default_rng(0), drift_per_m=0.2, position_sd=0.0)
    # Random-walk drift grows with distance travelled.
    e = np.linalg.norm(big[:, :2] - true[:, :2], axis=1)
    assert e[-20:].mean() > e[:10].mean()


def _tiny_data(**kw: int) -> SonarExperimentData:
    return make_experiment_data(
        rng=np.random.default_rng(3), config=TINY, n_train=24, n_test=16, **kw
    )


def test_make_experiment_data_shapes_and_clean_passes() -> None:
    d = _tiny_data(n_test_repeats=1, n_clean_test=1, clean_train=True)
    assert d.train.images.shape == (24, 96, 24) and d.test.masks is not None
    assert d.train.masks is not None and d.train.masks.any()
    assert d.clean_train is not None and d.clean_train.masks is not None
    assert not d.clean_train.masks.any()  # no target on the clean section
    assert len(d.test_repeats) == 1 and len(d.clean_test) == 1
    np.testing.assert_array_equal(d.test_repeats[0].poses, d.test.poses)
    assert d.target_position is not None and d.target_position.shape == (3,)


def test_estimate_target_position_from_masks() -> None:
    d = make_experiment_data(
        rng=np.random.default_rng(4),
        config=SonarConfig(n_beams=48, n_range_bins=192, n_elevation_rays=384, n_azimuth_rays=1),
        n_train=60,
        n_test=10,
    )
    est = estimate_target_position(d.train, d.config)  # type: ignore[arg-type]
    assert d.target_position is not None
    # Elevation is unknown to a sonar; horizontally the estimate is close.
    assert np.linalg.norm(est[:2] - d.target_position[:2]) < 0.4


@pytest.mark.parametrize("fmt", ["npy", "png"])
def test_log_dir_round_trip(tmp_path: Path, fmt: str) -> None:
    pytest.importorskip("cv2") if fmt == "png" else None
    d = _tiny_data(n_clean_test=1, clean_train=True)
    root = write_log_dir(d, tmp_path / "logs", image_format=fmt)
    assert (root / "train" / "poses.csv").exists()
    table = pd.read_csv(root / "test" / "poses.csv")
    assert list(table.columns[:5]) == ["frame", "x", "y", "z", "heading"]
    back = read_log_dir(root)
    assert back.train.masks is not None and d.train.masks is not None
    np.testing.assert_array_equal(back.train.masks, d.train.masks)
    np.testing.assert_allclose(back.test.poses, d.test.poses)
    tol = 0.0 if fmt == "npy" else 1 / 65535
    clipped = np.clip(d.test.images, 0, 1) if fmt == "png" else d.test.images
    np.testing.assert_allclose(back.test.images, clipped, atol=tol)
    assert back.clean_train is not None and len(back.clean_test) == 1
    assert back.target_position is not None
    np.testing.assert_allclose(back.target_position, d.target_position)  # type: ignore[arg-type]
    assert back.config == d.config


def test_read_log_dir_degrees_and_errors(tmp_path: Path) -> None:
    d = _tiny_data()
    root = write_log_dir(d, tmp_path / "logs")
    meta = json.loads((root / "meta.json").read_text())
    meta["heading_units"] = "deg"
    (root / "meta.json").write_text(json.dumps(meta))
    for split in ("train", "test"):
        t = pd.read_csv(root / split / "poses.csv")
        t["heading"] = np.rad2deg(t["heading"])
        t.to_csv(root / split / "poses.csv", index=False)
    back = read_log_dir(root)
    np.testing.assert_allclose(back.train.poses[:, 3], d.train.poses[:, 3], atol=1e-9)
    (root / "test" / "frames" / "000003.npy").unlink()
    with pytest.raises(InvalidProblem, match="000003"):
        read_log_dir(root)
    with pytest.raises(InvalidProblem, match="does not exist"):
        read_log_dir(tmp_path / "nowhere")
    t = pd.read_csv(root / "train" / "poses.csv").drop(columns=["heading"])
    t.to_csv(root / "train" / "poses.csv", index=False)
    with pytest.raises(InvalidProblem, match="heading"):
        read_log_dir(root)


def test_dataset_validates_shapes() -> None:
    with pytest.raises(InvalidProblem, match="poses"):
        SonarDataset(images=np.zeros((3, 4, 5), np.float32), poses=np.zeros((2, 4)))
    with pytest.raises(InvalidProblem, match="masks"):
        SonarDataset(
            images=np.zeros((3, 4, 5), np.float32),
            poses=np.zeros((3, 4)),
            masks=np.zeros((3, 4, 4), bool),
        )
