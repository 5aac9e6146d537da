"""The candidate registry: every spec names a descriptor and a likelihood, and fits to a
candidate of its name on training data only."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from activeclass.errors import InvalidArgument
from activeclass.experiments.multiview import candidates as mvc
from activeclass.experiments.multiview import model as mvm
from activeclass.experiments.multiview.datasets import scan_turntable
from activeclass.experiments.multiview.descriptors import DESCRIPTORS
from activeclass.experiments.multiview.splits import group_instances, make_split
from activeclass.experiments.multiview.traindata import descriptors_of, train_data
from activeclass.models import EmpiricalScoreModel, SoftScoreModel
from activeclass.observation import TabularModel

SOFT = {"posterior-ratio", "score-kde", "empirical-score-kde", "pose-templates"}


def test_every_spec_declares_what_it_reads_and_what_it_is() -> None:
    assert list(mvc.CANDIDATES)[:2] == ["templates-wpixels", "kde-pixels"]  # the fit order
    for name, spec in mvc.CANDIDATES.items():
        assert spec.name == name and callable(spec.fit)
        assert set(spec.descriptor.split("+")) <= set(DESCRIPTORS)
        assert spec.likelihood in SOFT | set(mvm.MODELS)
    # the default list: everything but the opt-in (not self-consistent) densities, in order
    assert mvc.default_candidates() == tuple(
        n for n in mvc.CANDIDATES if mvc.CANDIDATES[n].likelihood != "score-kde"
    )
    assert "kde-pixels" not in mvc.default_candidates()
    assert [n for n, s in mvc.CANDIDATES.items() if s.needs_colour] == [
        "ekde-logreg-hog+colour",
        "logreg-hog+colour",
    ]
    assert descriptors_of([mvc.candidate("templates-wpixels")]) == ["pixels", "wpixels"]
    with pytest.raises(InvalidArgument, match="candidate: expected one of"):
        mvc.candidate("svm")
    with pytest.raises(InvalidArgument, match="already registered"):
        mvc.register_candidate(mvc.CANDIDATES["kernel"])


@pytest.fixture
def tiny(turntable_tree: Path) -> mvc.TrainData:
    man = scan_turntable(turntable_tree)
    split = make_split(man, "sparse", train_spacing=90)
    assert group_instances(man, split).rows.shape[1] == 4
    classes = tuple(sorted(set(man.table["label"])))
    names = descriptors_of([s for s in mvc.CANDIDATES.values() if s.descriptor != "hog"])
    return train_data(man, split, classes, names, [])


GRAY = [n for n, s in mvc.CANDIDATES.items() if s.descriptor != "hog" and not s.needs_colour]


def test_colour_descriptors_are_left_out_of_a_grayscale_set(tiny: mvc.TrainData) -> None:
    assert not tiny.colour
    assert "hog+colour" not in tiny.train_x and "pixels+hog+lbp" in tiny.train_x


@pytest.mark.parametrize("name", GRAY)
def test_every_candidate_fits_to_its_declared_kind(tiny: mvc.TrainData, name: str) -> None:
    spec = mvc.candidate(name)
    kw = {"n_samples": 4, "tau": None}
    cand = mvc.fit_candidate(spec, tiny, rng=np.random.default_rng(0), **kw)
    again = mvc.fit_candidate(name, tiny, rng=np.random.default_rng(0), **kw)  # by name
    assert cand.name == name == again.name
    np.testing.assert_array_equal(cand.cv_ll, again.cv_ll)
    _, m, c = cand.cv_ll.shape
    assert (m, c) == (tiny.n_views, tiny.n_classes) and cand.test_ll.shape[1:] == (m, c)
    if spec.likelihood in SOFT:
        model_type = (
            EmpiricalScoreModel if spec.likelihood == "empirical-score-kde" else SoftScoreModel
        )
        assert cand.table is None and isinstance(cand.model, model_type)
        assert not cand.model.enumerable
    else:
        assert isinstance(cand.model, TabularModel) and cand.table is not None
        assert cand.tau == 1.0
