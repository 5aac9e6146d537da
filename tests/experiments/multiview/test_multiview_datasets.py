"""Manifest format, readers and image loading."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from activeclass.errors import InvalidProblem
from activeclass.experiments.multiview.datasets import (
    load_image,
    load_images,
    read_manifest,
    scan_coil,
    scan_turntable,
    write_manifest,
)

from .conftest import synthetic_manifest as _manifest


def test_manifest_round_trip(tmp_path: Path, turntable_tree: Path) -> None:
    m = scan_turntable(turntable_tree)
    out = write_manifest(m, tmp_path / "manifest.csv")
    back = read_manifest(out)
    assert back.equals(m)
    # Images under the manifest's folder are written relative to it.
    assert not pd.read_csv(out)["path"].iloc[0].startswith("/")


def test_manifest_round_trip_absolute_paths(tmp_path: Path) -> None:
    m = _manifest()
    back = read_manifest(write_manifest(m, tmp_path / "sub" / "m.csv"))
    assert back.equals(m)
    assert back.table["split"].tolist() == [""] * len(m)


def test_manifest_optional_columns_default(tmp_path: Path) -> None:
    p = tmp_path / "m.csv"
    p.write_text("path,label,view_deg\nx.png,cat,370\ny.png,dog,-10\n")
    m = read_manifest(p)
    assert m.table["sequence"].tolist() == ["cat", "dog"]
    np.testing.assert_allclose(m.table["view_deg"], [10.0, 350.0])
    assert m.table["path"].iloc[0] == str(tmp_path / "x.png")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("path,label\nx.png,cat\n", "missing required column"),
        ("path,label,view_deg,colour\nx.png,cat,0,red\n", "unknown column"),
        ("path,label,view_deg\nx.png,cat,north\n", r"row 0: view_deg must be a finite number"),
        ("path,label,view_deg\nx.png,,0\n", "row 0: label"),
        ("path,label,view_deg,split\nx.png,cat,0,validate\n", "row 0: split"),
        ("path,label,view_deg\nx.png,cat,0\nx.png,cat,5\n", "row 1: duplicate path"),
        ("path,label,view_deg,sequence\nx.png,cat,0,s\ny.png,dog,5,s\n", "more than one label"),
    ],
)
def test_manifest_rejects_bad_input(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "m.csv"
    p.write_text(text)
    with pytest.raises(InvalidProblem, match=match):
        read_manifest(p)


def test_read_manifest_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InvalidProblem, match="no such file"):
        read_manifest(tmp_path / "none.csv")


def test_turntable_reader_yaw_and_sequences(turntable_tree: Path) -> None:
    m = scan_turntable(turntable_tree)
    assert len(m) == 3 * 2 * 24
    assert m.labels == ("alpha", "beta", "gamma")
    assert "beta/platform-sideways" in m.sequences
    row = m.table[m.table["path"].str.endswith("beta/object-sideways-frame-006.png")].iloc[0]
    assert row["view_deg"] == pytest.approx(6 * 360 / 24)
    img = load_image(row["path"])
    assert img.shape == (16, 16) and img.dtype == np.float64
    assert 0.0 <= img.min() and img.max() <= 1.0


def test_turntable_reader_rejects_empty(tmp_path: Path) -> None:
    (tmp_path / "cls").mkdir()
    with pytest.raises(InvalidProblem, match="no '<class>/<sequence>-frame-NNN"):
        scan_turntable(tmp_path)


def test_coil_png_reader_index_and_degrees(tmp_path: Path) -> None:
    pil = pytest.importorskip("PIL.Image")
    img = pil.fromarray(np.zeros((4, 4), dtype=np.uint8))
    for i in range(4):  # COIL-20 style: frame indices 0..3
        img.save(tmp_path / f"obj1__{i}.png")
    for d in (0, 90, 180, 270):  # COIL-100 style: degrees
        img.save(tmp_path / f"obj2__{d}.png")
    m = scan_coil(tmp_path)
    t = m.table.sort_values(["label", "view_deg"])
    np.testing.assert_allclose(t["view_deg"], [0, 90, 180, 270] * 2)
    assert m.labels == ("obj1", "obj2")


def test_coil_mat_reader(tmp_path: Path) -> None:
    from scipy.io import savemat

    rng = np.random.default_rng(0)
    x = rng.integers(0, 256, size=(6, 16)).astype(np.uint8)  # 2 objects x 3 views, 4x4 pixels
    savemat(tmp_path / "tiny.mat", {"X": x, "Y": np.array([[1], [1], [1], [2], [2], [2]])})
    m = scan_coil(tmp_path / "tiny.mat")
    assert len(m) == 6
    np.testing.assert_allclose(m.table["view_deg"], [0, 120, 240] * 2)
    imgs = load_images(m.table["path"])
    # MATLAB stores images column-major: row 4 reshaped in Fortran order.
    np.testing.assert_allclose(imgs[4], x[4].reshape(4, 4, order="F") / 255.0)


# -- MAT files and image budgets (issue 24, items 4, 8 and 9) -----------------------------------


def _save_mat(path: Path, **arrays) -> Path:
    from scipy.io import savemat

    savemat(path, arrays, do_compression=True)
    return path


def _loop_scan(y: np.ndarray, path: str) -> tuple[list[str], list[str], list[float]]:
    """The per-label loop the reader used to run (O(rows x labels)): the reference."""
    rows, labels, views = [], [], []
    for lab in np.unique(y):
        idx = np.flatnonzero(y == lab)
        rows.extend(f"{path}#{i}" for i in idx)
        labels.extend([f"obj{lab}"] * len(idx))
        views.extend(np.arange(len(idx)) * 360.0 / len(idx))
    order = np.argsort([int(r.rpartition("#")[2]) for r in rows], kind="stable")
    return [rows[i] for i in order], [labels[i] for i in order], [views[i] for i in order]


def test_the_vectorized_mat_scan_equals_the_loop(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    y = rng.integers(-3, 40, size=500)
    f = _save_mat(tmp_path / "c.mat", X=np.zeros((500, 4), np.uint8), Y=y[:, None].astype(float))
    m = scan_coil(f)
    rows, labels, views = _loop_scan(y, str(f.resolve()))
    assert m.table["path"].tolist() == rows and m.table["label"].tolist() == labels
    np.testing.assert_array_equal(m.table["view_deg"].to_numpy(), np.mod(views, 360.0))


@pytest.mark.parametrize(
    ("y", "match"),
    [
        (np.array([1.0, np.nan]), r"Y\[1\] = nan: labels must be integers"),
        (np.array([1.0, 1e300]), r"Y\[1\] = 1e\+300: labels must be integers below 2\*\*31"),
        (np.array([1.0, 1.5]), r"Y\[1\] = 1.5: labels must be integers"),
    ],
)
def test_mat_labels_that_are_not_integers_are_refused(tmp_path: Path, y, match) -> None:
    f = _save_mat(tmp_path / "c.mat", X=np.zeros((2, 4), np.uint8), Y=y)
    with pytest.raises(InvalidProblem, match=match):
        scan_coil(f)


def test_mat_variables_are_sized_from_their_headers_before_they_are_read(tmp_path, monkeypatch):
    from activeclass.errors import LimitExceeded
    from activeclass.experiments.multiview import datasets

    # 5,000,000 labels in a few kB: the reader once spent over 300 s on such a file
    f = _save_mat(
        tmp_path / "big.mat", X=np.zeros((1, 4), np.uint8), Y=np.zeros(5_000_000, np.uint8)
    )
    assert f.stat().st_size < 200_000
    with pytest.raises(
        LimitExceeded, match=r"'Y' of shape \(1, 5000000\) has 5000000 elements, beyond"
    ):
        scan_coil(f)
    monkeypatch.setattr(datasets, "MAX_MAT_ELEMENTS", 1000)
    g = _save_mat(tmp_path / "x.mat", X=np.zeros((100, 16), np.uint8), Y=np.ones(100))
    with pytest.raises(LimitExceeded, match=r"'X' of shape \(100, 16\) has 1600 elements"):
        load_images([f"{g}#0"])
    h = _save_mat(tmp_path / "s.mat", X=np.array(["abcd"]), Y=np.ones(1))
    with pytest.raises(InvalidProblem, match=r"'X' is a char array, not numbers"):
        load_images([f"{h}#0"])
    with pytest.raises(InvalidProblem, match=r"'X' has 3 rows, 'Y' 2 labels"):
        scan_coil(_save_mat(tmp_path / "r.mat", X=np.zeros((3, 4), np.uint8), Y=np.ones(2)))


def test_one_call_decodes_at_most_max_loaded_pixels(tmp_path, monkeypatch):
    import os

    from PIL import Image

    from activeclass.errors import LimitExceeded
    from activeclass.experiments.multiview import datasets

    Image.fromarray(np.zeros((64, 64), np.uint8)).save(tmp_path / "a.png")
    for i in range(10):  # one file under many names, as hard links
        os.link(tmp_path / "a.png", tmp_path / f"l{i}.png")
    monkeypatch.setattr(datasets, "MAX_LOADED_PIXELS", 5 * 64 * 64)
    paths = [str(tmp_path / f"l{i}.png") for i in range(10)]
    assert len(load_images(paths[:5])) == 5
    with pytest.raises(LimitExceeded, match=r"the 10 images of this call hold 40960 pixels "
                       r"\(from their headers\), beyond MAX_LOADED_PIXELS = 20480; nothing was "
                       "decoded"):  # fmt: skip
        load_images(paths, rows=range(10))
    # and as they are decoded (a file that grew after its header was read)
    monkeypatch.setattr(datasets, "_header_pixels", lambda paths, keep_colour=False: 0)
    with pytest.raises(LimitExceeded, match=r"manifest row 5: image .*l5.png.: 4096 more "
                       r"pixels take the images of this call beyond MAX_LOADED_PIXELS"):  # fmt: skip
        load_images(paths, rows=range(10))


@pytest.mark.parametrize("compressed", [True, False])
def test_mat_headers_read_without_inflating_equal_whosmat(tmp_path: Path, compressed: bool) -> None:
    from scipy.io import savemat, whosmat

    from activeclass.experiments.multiview.datasets import _mat_headers

    arrays = {"X": np.zeros((300, 16), np.uint8), "Yabcdefgh": np.arange(7, dtype=np.int16)[None],
              "L": np.array([True, False]), "C": np.array([1, "a"], dtype=object),
              "D": np.ones((2, 3, 4))}  # fmt: skip
    savemat(tmp_path / "a.mat", arrays, do_compression=compressed)
    ref = [(n, tuple(sh), c) for n, sh, c in whosmat(tmp_path / "a.mat")]
    assert _mat_headers(tmp_path / "a.mat") == ref
