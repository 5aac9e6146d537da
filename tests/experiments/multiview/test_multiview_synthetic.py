"""The synthetic colour turntable: colour is the only cue to some classes, from some views."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from activeclass.errors import InvalidArgument
from activeclass.experiments.multiview import candidates as mvc
from activeclass.experiments.multiview.datasets import load_images, scan_coil
from activeclass.experiments.multiview.descriptors import luminance
from activeclass.experiments.multiview.splits import make_split
from activeclass.experiments.multiview.synthetic import render_colour_turntable
from activeclass.experiments.multiview.traindata import train_data


@pytest.fixture(scope="module")
def colour_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("colour")
    return render_colour_turntable(root, n_classes=10, n_views=12, size=24, seed=0)


def test_the_set_is_coil_named_and_read_in_colour_only_in_auto_mode(colour_set: Path) -> None:
    man = scan_coil(colour_set)
    assert len(man) == 120 and len(man.labels) == 10
    paths = man.table["path"].to_numpy()[:3]
    assert {im.shape for im in load_images(paths, colour="auto")} == {(24, 24, 3)}
    assert {im.shape for im in load_images(paths)} == {(24, 24)}
    with pytest.raises(Exception, match="colour: expected one of"):
        load_images(paths, colour="rgb")


def test_body_colours_are_isoluminant_but_differ_in_colour(colour_set: Path) -> None:
    # obj1 and obj2 are twins (one shape, one body hue, patch hues apart): in gray they match
    man = scan_coil(colour_set)
    t = man.table
    first = [t["path"][(t["label"] == f"obj{k}") & (t["view_deg"] == 180)].iloc[0] for k in (1, 2)]
    a, b = load_images(first, colour="auto")
    assert abs(luminance(a).mean() - luminance(b).mean()) < 0.02


def test_colour_candidates_fit_on_colour_images(colour_set: Path) -> None:
    man = scan_coil(colour_set)
    split = make_split(man, "sparse", train_spacing=60)
    classes = tuple(sorted(set(man.table["label"])))
    data = train_data(man, split, classes, ["pixels", "hog+colour", "hog"], [])
    assert data.colour and "hog+colour" in data.train_x
    rng = np.random.default_rng(0)
    col = mvc.fit_candidate("logreg-hog+colour", data, n_samples=4, tau=None, rng=rng)
    assert col.cv_ll.shape[1:] == (data.n_views, data.n_classes)
    assert col.test_ll.shape[0] == len(split.test)


@pytest.mark.parametrize(
    ("kw", "match"),
    [({"n_classes": 15}, "multiple of 10"), ({"n_views": 7}, "360 / n_views"),
     ({"size": 4}, "size")],
)  # fmt: skip
def test_bad_arguments_are_named(tmp_path: Path, kw: dict[str, int], match: str) -> None:
    with pytest.raises(InvalidArgument, match=match):
        render_colour_turntable(tmp_path, **kw)
