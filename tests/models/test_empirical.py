"""The self-consistent score model (activeclass.models.empirical.EmpiricalScoreModel)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import log_softmax

import activeclass as ac
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.models.empirical import EmpiricalScoreModel
from activeclass.models.scorelik import PosteriorRatio, ScoreKDE
from activeclass.models.softscore import SoftScoreModel

M, C = 4, 3


def _kde(seed: int = 0, per: int = 3) -> ScoreKDE:
    """``per`` held-out score vectors per (class, view); class c's scores lean to c, more so at
    odd views (a view-specific signal)."""
    rng = np.random.default_rng(seed)
    lab = np.repeat(np.arange(C), M * per)
    view = np.tile(np.repeat(np.arange(M), per), C)
    s = rng.normal(size=(len(lab), C)) + 2.0 * np.eye(C)[lab] * (1 + view[:, None] % 2)
    return ScoreKDE(s, lab, view, C, M, temperature=0.7, bandwidth=0.4, floor=0.2)


def _ref_gain(lik: np.ndarray, b: np.ndarray, classes: np.ndarray) -> np.ndarray:
    """I(C; O_m) over the atoms by explicit loops (classes = hypotheses gives I(H; O_m))."""
    out = []
    n_c = classes.max() + 1
    mass = np.bincount(classes, weights=b, minlength=n_c)
    h0 = -sum(x * np.log(x) for x in mass if x > 0)
    for m in range(lik.shape[0]):
        after = 0.0
        for j in range(lik.shape[1]):
            joint = b * lik[m, j]
            po = joint.sum()
            if po > 0:
                post = np.bincount(classes, weights=joint / po, minlength=n_c)
                after += po * -sum(x * np.log(x) for x in post if x > 0)
        out.append(h0 - after)
    return np.array(out)


@pytest.mark.parametrize("pose", ["known", "unknown"])
def test_objectives_are_exact_expectations_over_the_atoms(pose: str) -> None:
    model = EmpiricalScoreModel.from_kde(_kde(), tau=0.8, pose=pose)
    table = model.atom_table().likelihood  # (M, n, N)
    np.testing.assert_allclose(table.sum(axis=1), 1.0, atol=1e-12)
    p = ac.Problem(model, classes=model.classes)
    rng = np.random.default_rng(1)
    for _ in range(3):
        b = rng.dirichlet(np.full(model.n_hypotheses, 0.5))
        joint = ac.information_gain(p, b, target="hypothesis")
        cls = ac.information_gain(p, b)
        np.testing.assert_allclose(joint, _ref_gain(table, b, np.arange(len(b))), atol=1e-12)
        np.testing.assert_allclose(cls, _ref_gain(table, b, model.classes), atol=1e-12)
        assert (cls <= joint + 1e-12).all() and (cls >= 0).all()


def test_monte_carlo_gain_is_nonnegative_below_the_joint_and_converges_to_the_exact_value() -> None:
    model = EmpiricalScoreModel.from_kde(_kde(1), pose="unknown")
    cls = model.classes
    rng = np.random.default_rng(2)
    for _ in range(4):
        b = rng.dirichlet(np.full(model.n_hypotheses, 0.3))
        exact_j = model.information_gain(b)
        exact_c = model.class_information_gain(b, cls)
        mc_j = model.information_gain_with_se(b, n_samples=200, rng=rng)
        mc_c = model.information_gain_with_se(b, n_samples=200, rng=rng, classes=cls)
        for est, exact in ((mc_j, exact_j), (mc_c, exact_c)):
            assert (est.value >= -3 * est.standard_error).all()  # >= 0 within its s.e.
            assert (np.abs(est.value - exact) <= 4 * est.standard_error + 1e-12).all()
        assert (exact_c <= exact_j + 1e-12).all()
    # the error shrinks like 1 / sqrt(S)
    b = rng.dirichlet(np.ones(model.n_hypotheses))
    small = model.information_gain_with_se(b, n_samples=25, rng=rng)
    big = model.information_gain_with_se(b, n_samples=1600, rng=rng)
    assert (big.standard_error < small.standard_error / 4).all()
    assert np.abs(big.value - model.information_gain(b)).max() < 0.02


def test_samples_and_the_belief_update_are_one_model() -> None:
    model = EmpiricalScoreModel.from_kde(_kde(), pose="unknown")
    rng = np.random.default_rng(3)
    views = rng.integers(M, size=20)
    hyps = rng.integers(model.n_hypotheses, size=20)
    o = model.sample(views, hyps, rng=rng)
    j = np.array([int(np.flatnonzero((model.atoms == row).all(axis=1))[0]) for row in o])
    ll = model.log_likelihood(views, o)
    table = model.atom_table().log_likelihood_table[views, j]  # (20, N)
    diff = ll - table
    np.testing.assert_allclose(diff, diff[:, :1] * np.ones_like(diff), atol=1e-10)
    # a real observation goes through the likelihood itself, minus the cell normalizers
    x = rng.normal(size=(2, C))
    kde = model._lik
    want = model.tau * kde.log_likelihood_all(x)[:, 1, :] - model._log_z[1]
    got = ac.Problem(model.with_pose("known")).model.log_likelihood(np.array([1, 1]), x)
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_the_old_pairing_is_not_a_mutual_information_and_the_new_model_is() -> None:
    # The classifier is calibrated and pooled over views (PosteriorRatio), but at view 0 the
    # held-out scores of class 0 lean to class 1: samples not drawn from that likelihood.
    n_s = 8
    lean = np.log([[0.2, 0.8]] * n_s)
    right0, right1 = np.log([[0.9, 0.1]] * n_s), np.log([[0.1, 0.9]] * n_s)
    samples = np.stack([np.stack([lean, right1]), np.stack([right0, right1])])  # (M=2, C=2, S, D)
    lik = PosteriorRatio(1.0, np.log([0.5, 0.5]), 2)
    old = SoftScoreModel(lik, samples)
    b = np.array([0.9, 0.1])
    assert old.information_gain(b)[0] < -0.1  # a negative "gain": not a mutual information
    atoms = samples.reshape(-1, 2)
    new = EmpiricalScoreModel(lik, atoms, lik.log_likelihood_all(atoms))
    g = new.information_gain(b)
    assert (g >= 0).all()
    assert g[0] == pytest.approx(g[1], abs=1e-12)  # a view-independent likelihood: equal views


def test_bad_input_is_named() -> None:
    kde = _kde()
    pts, ll = kde.points, kde.log_likelihood_points()
    with pytest.raises(InvalidProblem, match=r"atoms: expected shape \(n >= 1, 3\)"):
        EmpiricalScoreModel(kde, pts[:, :2], ll)
    with pytest.raises(InvalidProblem, match="atom_log_lik: expected shape"):
        EmpiricalScoreModel(kde, pts, ll[:, :2])
    bad = ll.copy()
    bad[3] = np.nan
    with pytest.raises(InvalidProblem, match="atom_log_lik: contains NaN"):
        EmpiricalScoreModel(kde, pts, bad)
    bad[3] = -np.inf
    with pytest.raises(InvalidProblem, match=r"atom_log_lik\[3\]: -inf under every"):
        EmpiricalScoreModel(kde, pts, bad)
    with pytest.raises(InvalidArgument, match="pose"):
        EmpiricalScoreModel(kde, pts, ll, pose="both")
    with pytest.raises(InvalidArgument, match="tau"):
        EmpiricalScoreModel(kde, pts, ll, tau=0.0)
    model = EmpiricalScoreModel(kde, pts, ll)
    with pytest.raises(InvalidArgument, match="n_samples"):
        model.information_gain_with_se(np.full(C, 1 / C), n_samples=1, rng=np.random.default_rng())
    with pytest.raises(InvalidProblem, match="probs: expected shape"):
        model.information_gain_with_se(np.ones(2) / 2, n_samples=4, rng=np.random.default_rng())


def test_duplicate_atoms_name_one_atom() -> None:
    kde = _kde()
    pts, ll = kde.points, kde.log_likelihood_points()
    model = EmpiricalScoreModel(kde, np.vstack([pts, pts[:2]]), np.concatenate([ll, ll[:2]]))
    assert model.n_atoms == len(pts)
    assert log_softmax(model.log_likelihood(np.array([0]), pts[:1]), axis=1).shape == (1, C)


def test_max_atoms_keeps_every_cell_its_share() -> None:
    kde = _kde(per=4)
    full = EmpiricalScoreModel.from_kde(kde)
    small = EmpiricalScoreModel.from_kde(kde, max_atoms=24)
    assert full.n_atoms == 48 and small.n_atoms == 24
    j = [int(np.flatnonzero((kde.points == a).all(axis=1))[0]) for a in small.atoms]
    counts = np.bincount(kde.label[j] * M + kde.view[j], minlength=C * M)
    assert counts.tolist() == [2] * (C * M)  # two of each (class, view) cell's four
    b = np.full(C, 1 / C)
    np.testing.assert_allclose(small.information_gain(b), full.information_gain(b), atol=0.1)
    with pytest.raises(InvalidArgument, match="max_atoms"):
        EmpiricalScoreModel.from_kde(kde, max_atoms=0)
