"""Tests of the unknown-pose Monte Carlo table kept as its generator (activeclass.models._mctable).

The reference is the ``(M, N, N, S)`` table built element by element from its definition, and
the objectives computed over it by the stratified Monte Carlo the model always used (the model's
explicit-table path): the generator's results must be the same numbers.
"""

from __future__ import annotations

import numpy as np
import pytest

from activeclass.errors import LimitExceeded
from activeclass.models._mctable import PoseTable, stratified_terms
from activeclass.models.softscore import PosteriorRatio, SoftScoreModel


def _model(m: int = 4, c: int = 3, s: int = 3, d: int = 3, seed: int = 0) -> SoftScoreModel:
    rng = np.random.default_rng(seed)
    lik = PosteriorRatio(1.3, np.log(np.full(c, 1.0 / c)), m)
    samples = rng.normal(scale=2.0, size=(m, c, s, d if d == c else c))
    held = rng.normal(scale=3.0, size=(m, c, s, m, c))
    return SoftScoreModel(lik, samples, tau=0.7, pose="unknown", sample_log_lik=held)


def _reference_table(ll: np.ndarray) -> np.ndarray:
    """``T[r, (c', s'), (c, s), j] = ll[(r + s) % M, c, j, (r + s') % M, c']``, by loops."""
    m, c, s = ll.shape[:3]
    n = m * c
    out = np.empty((m, n, n, s))
    for r in range(m):
        for cp in range(c):
            for sp in range(m):
                for cc in range(c):
                    for s0 in range(m):
                        out[r, cp * m + sp, cc * m + s0] = ll[(r + s0) % m, cc, :, (r + sp) % m, cp]
    return out


def _beliefs(n: int, rng: np.random.Generator) -> np.ndarray:
    wide = rng.dirichlet(np.ones(n), size=3)
    sharp = rng.dirichlet(np.full(n, 0.05), size=3)  # most mass on a few: the sub-table path
    zeros = wide[0].copy()
    zeros[: n // 2] = 0.0
    middle = wide[1].copy()  # a class in the middle not held (its strata and posterior terms)
    middle[n // 3 : 2 * n // 3] = 0.0
    return np.vstack([wide, sharp, zeros / zeros.sum(), middle / middle.sum(), np.full(n, 1.0 / n)])


def test_the_generator_stands_for_the_table_built_from_its_definition() -> None:
    model = _model()
    ll = 0.7 * model._sample_ll  # the tempered generator the model keeps
    ref = _reference_table(ll)
    gen = PoseTable(ll)
    assert gen.shape == ref.shape
    np.testing.assert_array_equal(gen.full(), ref)
    np.testing.assert_array_equal(model.mc_table, ref)
    sup = np.array([1, 4, 5, 11])
    np.testing.assert_array_equal(gen.sub(sup), ref[:, sup][:, :, sup])
    np.testing.assert_array_equal(gen.sub(sup, np.array([2])), ref[[2]][:, sup][:, :, sup])
    rng = np.random.default_rng(3)
    v, h, j = rng.integers(4, size=20), rng.integers(12, size=20), rng.integers(3, size=20)
    np.testing.assert_array_equal(gen.rows(v, h, j), ref[v, :, h, j])


def test_every_objective_equals_the_full_table_path_bit_for_bit(monkeypatch) -> None:
    import activeclass.models.softscore as softscore

    monkeypatch.setattr(softscore, "_DENSE_SHARE", float("inf"))  # no belief takes the products
    monkeypatch.setattr(softscore, "_CLASS_DENSE_FACTOR", 0.0)
    model = _model(seed=1)
    ref = _reference_table(0.7 * model._sample_ll)
    b = _beliefs(model.n_hypotheses, np.random.default_rng(2))
    cls = model.classes
    loss = np.random.default_rng(4).uniform(size=(5, model.n_hypotheses))
    for got, want in (
        (model.information_gain(b), model._objective(b, None, ref)[0]),
        (model.class_information_gain(b, cls), model._objective(b, None, ref, cls)[0]),
        (model.expected_loss_after(b, loss), model._objective(b, loss, ref)[0]),
        (model.information_gain(b[4]), model._objective(b[4], None, ref)[0]),
    ):
        np.testing.assert_array_equal(got, want)
    est = model.information_gain_with_se(b, classes=cls)
    v, se = model._objective(b, None, ref, cls)
    np.testing.assert_array_equal(est.value, v)
    np.testing.assert_array_equal(est.standard_error, se)
    # a resampled estimate draws the same samples from the same table
    a = model.information_gain_with_se(b, n_samples=5, rng=np.random.default_rng(7))
    idx = np.random.default_rng(7).integers(3, size=(4, 1, 12, 5))
    t = np.take_along_axis(ref, np.broadcast_to(idx, (*ref.shape[:3], 5)), 3)
    np.testing.assert_array_equal(a.value, model._objective(b, None, t)[0])
    # sampled outcomes' likelihood rows are rows of the table
    rng = np.random.default_rng(5)
    views, hyps = rng.integers(4, size=30), rng.integers(12, size=30)
    rows = model.sample_log_likelihood(views, hyps, rng=np.random.default_rng(6))
    j = np.random.default_rng(6).integers(3, size=30)
    np.testing.assert_array_equal(rows, ref[views, :, hyps, j])
    # and a subset of columns is those columns of the same draws
    cols = np.array([0, 3, 4, 11])
    sub = model.sample_log_likelihood(views, hyps, rng=np.random.default_rng(6), columns=cols)
    np.testing.assert_array_equal(sub, ref[views, :, hyps, j][:, cols])


def test_dense_terms_equal_the_log_space_reference() -> None:
    model = _model(m=5, c=3, s=4, seed=2)
    ll = 0.7 * model._sample_ll
    gen, ref = PoseTable(ll), _reference_table(ll)
    b = _beliefs(15, np.random.default_rng(8))
    for by_class in (False, True):
        got = gen.dense_terms(b, by_class)
        for i, bi in enumerate(b):
            want = stratified_terms(ref, bi, None, gen.classes if by_class else None)
            held = bi > 0
            np.testing.assert_allclose(got[i][:, held], want[:, held], rtol=0, atol=1e-12)
            np.testing.assert_array_equal(got[i][:, ~held], 0.0)


def test_a_model_keeps_its_generator_and_refuses_only_the_whole_table_when_too_large() -> None:
    lik = PosteriorRatio(1.0, np.log([0.5, 0.5]), 600)  # M = 600 views, C = 2: N = 1,200
    model = SoftScoreModel(lik, np.zeros((600, 2, 1, 2)), pose="unknown")
    b = np.zeros(1200)
    b[[0, 7, 900]] = 1.0 / 3.0  # a sharp belief reads a (600, 3, 3, 1) sub-table
    np.testing.assert_allclose(model.information_gain(b), 0.0, atol=1e-12)  # flat: no gain
    with pytest.raises(LimitExceeded, match=r"\(600, 1200, 1200, 1\) has 864000000 elements"):
        _ = model.mc_table


def test_large_beliefs_gains_from_the_products_equal_the_full_table_path(monkeypatch) -> None:
    import activeclass.models.softscore as softscore

    monkeypatch.setattr(softscore, "_DENSE_MIN", 0)  # every belief takes the products
    model = _model(m=5, c=4, s=3, seed=3)
    ref = _reference_table(0.7 * model._sample_ll)
    b = _beliefs(model.n_hypotheses, np.random.default_rng(9))
    b = np.vstack([b, b[:2]])  # repeated beliefs are computed once and given to each
    cls = model.classes
    for got, want in (
        (model.information_gain_with_se(b), model._objective(b, None, ref)),
        (model.information_gain_with_se(b, classes=cls), model._objective(b, None, ref, cls)),
    ):
        np.testing.assert_allclose(got.value, want[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(got.standard_error, want[1], rtol=0, atol=1e-12)
    # another partition, or a loss, is not what the products compute: the exact path
    other = np.arange(model.n_hypotheses) % 3
    np.testing.assert_array_equal(
        model.class_information_gain(b, other), model._objective(b, None, ref, other)[0]
    )
    loss = np.random.default_rng(4).uniform(size=(2, model.n_hypotheses))
    np.testing.assert_array_equal(
        model.expected_loss_after(b, loss), model._objective(b, loss, ref)[0]
    )


def test_wide_beliefs_take_the_products_and_sharp_ones_the_table(monkeypatch) -> None:
    """The default rules: the joint gain of a belief holding at least a quarter of the
    hypotheses (after pruning) takes the products, a sharper one its sub-table; the class
    gain takes the products when its classes are few for its hypotheses (``C'^2 M + N <
    3 K^2``); bit for bit each forced path."""
    import activeclass.models.softscore as softscore

    model = _model(m=5, c=4, s=3, seed=4)
    n, cls = model.n_hypotheses, model.classes
    rng = np.random.default_rng(10)
    wide = rng.dirichlet(np.ones(n), size=2)
    sharp = np.zeros((2, n))
    sharp[:, [0, 7, 13]] = rng.dirichlet(np.ones(3), size=2)  # 3 of 20 in 3 classes
    quarter = np.zeros(n)
    quarter[:5] = 0.2  # exactly a quarter, all in class 0
    one_class = np.zeros(n)
    one_class[[5, 6, 8, 9]] = 0.25  # 4 of 20 in class 1: the class products, the joint table
    b = np.vstack([wide, sharp, quarter, one_class])
    default = model.class_information_gain(b, cls), model.information_gain(b)
    monkeypatch.setattr(softscore, "_DENSE_MIN", 0)
    products = model.class_information_gain(b, cls), model.information_gain(b)
    monkeypatch.setattr(softscore, "_DENSE_MIN", 1 << 62)
    monkeypatch.setattr(softscore, "_DENSE_SHARE", float("inf"))
    monkeypatch.setattr(softscore, "_CLASS_DENSE_FACTOR", 0.0)
    table = model.class_information_gain(b, cls), model.information_gain(b)
    monkeypatch.undo()
    for i, (d, p, t) in enumerate(zip(default, products, table, strict=True)):
        by_products = [0, 1, 4, 5] if i == 0 else [0, 1, 4]
        by_table = [2, 3] if i == 0 else [2, 3, 5]
        np.testing.assert_array_equal(d[by_products], p[by_products])
        np.testing.assert_array_equal(d[by_table], t[by_table])
        np.testing.assert_allclose(p, t, rtol=0, atol=1e-12)


def test_strata_class_gains_by_products_equal_the_reference_and_fall_back_in_log_space() -> None:
    m, c, s = 4, 3, 3
    rng = np.random.default_rng(12)
    ll = rng.normal(scale=2.0, size=(m, c, s, m, c))
    ll[:, 1, 0] = -1e4  # sample 0 of class 1 looks like class 2 alone (at every view)
    ll[:, 1, 0, :, 2] = 0.0
    gen, ref = PoseTable(ll), _reference_table(ll)
    n = m * c
    b = rng.dirichlet(np.ones(n), size=6)
    b[3:, 2 * m :] = 0.0  # class 2 not held: that sample's z underflows under these beliefs
    b /= b.sum(axis=1, keepdims=True)
    h = np.array([0, 5, 11, 4, 5, 7])  # 5 and 7 are class 1 (its sample 0 in every stratum)
    got = gen.stratum_gains(b, h, True)
    for i in range(len(b)):
        want = stratified_terms(ref, b[i], None, gen.classes)[:, h[i]].mean(axis=-1)
        np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-12)
    assert np.isfinite(got).all()
