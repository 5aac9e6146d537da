"""Tests of the soft-score observation model (activeclass.models.softscore)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import log_softmax

import activeclass as ac
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.experiments.multiview import model as mvm
from activeclass.models.softscore import (
    PosteriorRatio,
    SoftScoreModel,
    classifier_scores,
    cluster_se,
    fit_tau,
    fit_temperature,
)

M, C, K = 3, 3, 4


class OneHot:
    """A discretized case: outcomes are one-hot vectors of K symbols, likelihood a table."""

    def __init__(self, table: np.ndarray) -> None:
        self.table = table  # (M, C, K)
        self.n_views, self.n_classes, self.n_dims = table.shape

    def log_likelihood_all(self, o: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return np.log(self.table[:, :, o.argmax(axis=1)]).transpose(2, 0, 1)


def _discrete(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A table with probabilities in tenths and samples listing each outcome in proportion."""
    rng = np.random.default_rng(seed)
    counts = np.stack([rng.multinomial(10, np.ones(K) / K, size=C) for _ in range(M)])
    table = counts / 10.0
    samples = np.zeros((M, C, 10, K))
    for m in range(M):
        for c in range(C):
            samples[m, c, np.arange(10), np.repeat(np.arange(K), counts[m, c])] = 1.0
    return table, samples


def test_ig_matches_exact_enumeration_on_a_discretized_case() -> None:
    table, samples = _discrete()
    model = SoftScoreModel(OneHot(table), samples)
    exact = ac.TabularModel(table.transpose(0, 2, 1))
    b = np.random.default_rng(1).dirichlet(np.ones(C), size=5)
    np.testing.assert_allclose(model.information_gain(b), exact.information_gain(b), atol=1e-12)
    loss = 1.0 - np.eye(C)
    np.testing.assert_allclose(
        model.expected_loss_after(b, loss), exact.expected_loss_after(b, loss), atol=1e-12
    )


def test_unknown_pose_matches_the_tabular_unknown_pose_problem() -> None:
    table, samples = _discrete(2)
    model = SoftScoreModel(OneHot(table), samples, pose="unknown")
    problem = mvm.unknown_pose_problem(
        table.transpose(0, 2, 1), ["a", "b", "c"], np.arange(M) * 120.0
    )
    assert model.n_hypotheses == C * M == problem.n_hypotheses
    b = np.random.default_rng(3).dirichlet(np.ones(C * M), size=4)
    np.testing.assert_allclose(
        model.information_gain(b), problem.model.information_gain(b), atol=1e-12
    )
    # the likelihood of an outcome seen after rotation r under (class, start)
    o = np.eye(K)[[1, 3]]
    views = np.array([0, 2])
    np.testing.assert_allclose(
        np.exp(model.log_likelihood(views, o)),
        problem.model.likelihood[views, [1, 3], :],
        atol=1e-12,
    )
    # relative views: hypothesis (c=1, s=2) at rotation 2 shows absolute view (2+2)%3 = 1
    rng = np.random.default_rng(0)
    drawn = model.sample(np.array([2] * 50), np.array([1 * M + 2] * 50), rng=rng)
    assert set(map(tuple, drawn)) <= set(map(tuple, samples[1, 1]))
    assert model.class_of([0, 3, 8]).tolist() == [0, 1, 2]
    assert model.loss().shape == (C, C * M)


def test_mc_standard_errors_cover_the_full_sample_value_at_the_stated_rate() -> None:
    rng = np.random.default_rng(5)
    table = rng.dirichlet(np.ones(K), size=(M, C))
    samples = np.eye(K)[
        np.stack([[rng.choice(K, size=400, p=table[m, c]) for c in range(C)] for m in range(M)])
    ]
    model = SoftScoreModel(OneHot(table), samples)
    b = np.array([0.5, 0.3, 0.2])
    full = model.information_gain(b)
    hits = []
    for seed in range(300):
        est = model.information_gain_with_se(b, n_samples=60, rng=np.random.default_rng(seed))
        hits.append(np.abs(est.value - full) <= 1.96 * est.standard_error)
    rate = np.mean(hits)
    assert 0.88 <= rate <= 0.99, rate
    # without n_samples the estimate is the deterministic one
    np.testing.assert_allclose(model.information_gain_with_se(b).value, full)


def test_tau_one_reproduces_the_untempered_model_and_tau_scales_log_likelihood() -> None:
    table, samples = _discrete(4)
    lik = OneHot(table)
    base = SoftScoreModel(lik, samples)
    one = base.with_tau(1.0)
    b = np.full(C, 1 / C)
    np.testing.assert_array_equal(one.information_gain(b), base.information_gain(b))
    half = base.with_tau(0.5)
    o = np.eye(K)[[0, 2]]
    np.testing.assert_allclose(
        half.log_likelihood(np.array([0, 1]), o), 0.5 * base.log_likelihood(np.array([0, 1]), o)
    )
    assert np.all(half.information_gain(b) <= base.information_gain(b) + 1e-12)


def test_temperature_fit_recovers_a_known_temperature() -> None:
    rng = np.random.default_rng(0)
    n, c, t_true = 4000, 5, 2.5
    logits = rng.normal(0, 3.0, size=(n, c))
    p = np.exp(log_softmax(logits / t_true, axis=1))
    y = np.array([rng.choice(c, p=row) for row in p])
    assert fit_temperature(logits, y) == pytest.approx(t_true, rel=0.1)


def test_tau_fit_discounts_repeated_evidence() -> None:
    rng = np.random.default_rng(1)
    # three "views" of an object are the same noisy score: fusing three over-counts by 3
    n_obj, c = 600, 4
    y = rng.integers(c, size=n_obj)
    logits = rng.normal(0, 1.0, size=(n_obj, c))
    logits[np.arange(n_obj), y] += 1.0
    ll = log_softmax(logits, axis=1)
    tau = fit_tau(
        np.repeat(ll, 3, axis=0),
        np.repeat(y, 3),
        np.repeat(np.arange(n_obj), 3),
        k=3,
        rng=np.random.default_rng(0),
    )
    assert tau < 0.6


def test_posterior_ratio_and_classifier_scores() -> None:
    pytest.importorskip("sklearn")
    from sklearn.linear_model import LogisticRegression
    from sklearn.svm import LinearSVC

    rng = np.random.default_rng(0)
    x = rng.normal(size=(60, 3))
    y = (x[:, 0] > 0).astype(int)
    clf = LogisticRegression().fit(x, y)
    s = classifier_scores(clf, x)
    np.testing.assert_allclose(np.exp(s), clf.predict_proba(x), atol=1e-12)
    margins = classifier_scores(LinearSVC().fit(x, y), x)
    assert margins.shape == (60, 2)
    pr = PosteriorRatio(1.0, np.log([0.25, 0.75]), n_views=2)
    ll = pr.log_likelihood_all(s)
    assert ll.shape == (60, 2, 2)
    np.testing.assert_allclose(ll[:, 0], s - np.log([0.25, 0.75]))

    class NoScores:
        def predict(self, x: np.ndarray) -> np.ndarray:
            return x

    with pytest.raises(InvalidArgument, match="neither predict_proba nor decision_function"):
        classifier_scores(NoScores(), x)

    class NaNScores:
        def predict_proba(self, x: np.ndarray) -> np.ndarray:
            out = np.full((len(x), 2), 0.5)
            out[3, 1] = np.nan
            return out

    with pytest.raises(InvalidProblem, match=r"scores\[3, 1\]: scores must be finite"):
        classifier_scores(NaNScores(), x)


def test_bad_arguments() -> None:
    table, samples = _discrete()
    lik = OneHot(table)
    with pytest.raises(InvalidProblem, match="samples: expected shape"):
        SoftScoreModel(lik, samples[:, :2])
    with pytest.raises(InvalidArgument, match="tau: must be > 0"):
        SoftScoreModel(lik, samples, tau=0.0)
    with pytest.raises(InvalidArgument, match="pose: expected"):
        SoftScoreModel(lik, samples, pose="sideways")
    model = SoftScoreModel(lik, samples)
    bad = np.zeros((2, K))
    bad[1, 0] = np.nan
    with pytest.raises(InvalidProblem, match=r"obs\[1\]: scores must be finite"):
        model.check_outcomes("obs", bad, 2)
    with pytest.raises(InvalidArgument, match="rng: required"):
        model.information_gain_with_se(np.full(C, 1 / C), n_samples=10)
    with pytest.raises(InvalidArgument, match="temperature"):
        PosteriorRatio(0.0, np.zeros(2), 1)


def test_evaluate_and_policies_run_unchanged_on_the_soft_model() -> None:
    table, samples = _discrete()
    problem = ac.Problem(SoftScoreModel(OneHot(table), samples))
    df = ac.evaluate(problem, ["random", "ig-adaptive"], max_views=2, n_episodes=8, rng=0)
    assert set(df["policy"]) == {"random", "ig-adaptive"}


def test_cluster_se_against_a_hand_computation() -> None:
    x = np.array([1.0, 0.0, 1.0, 1.0, 0.0, -1.0])
    g = np.array([0, 0, 1, 1, 2, 2])
    # mean 1/3; cluster sums of deviations: 1/3, 4/3, -5/3; sum of squares 42/9
    expected = np.sqrt(3 / 2 * 42 / 9) / 6
    assert cluster_se(x, g) == pytest.approx(expected)
    assert cluster_se(x, np.zeros(6)) == 0.0
    with pytest.raises(InvalidArgument, match="clusters: expected shape"):
        cluster_se(x, g[:3])


def test_pruning_a_sharp_belief_changes_the_gain_by_at_most_its_mass() -> None:
    rng = np.random.default_rng(7)
    n = 12
    table = rng.dirichlet(np.ones(K), size=(M, n))
    counts = np.stack([rng.multinomial(20, table[m, c]) for m in range(M) for c in range(n)])
    table = (counts / 20.0).reshape(M, n, K)
    samples = np.zeros((M, n, 20, K))
    for m in range(M):
        for c in range(n):
            samples[m, c, np.arange(20), np.repeat(np.arange(K), counts[m * n + c])] = 1.0
    model = SoftScoreModel(OneHot(table), samples)
    exact = ac.TabularModel(table.transpose(0, 2, 1))
    b = np.full(n, 1e-7)
    b[:3] = [0.5, 0.3, 0.2]
    b /= b.sum()  # 9 hypotheses of 1e-7: pruned
    got, ref = model.information_gain(b), exact.information_gain(b)
    assert np.all(np.abs(got - ref) <= 1e-5)


def test_sample_log_lik_replaces_the_likelihood_of_the_samples() -> None:
    table, samples = _discrete(6)
    lik = OneHot(table)
    base = SoftScoreModel(lik, samples)
    flat = samples.reshape(-1, K)
    given = lik.log_likelihood_all(flat).reshape(M, C, 10, M, C)
    same = SoftScoreModel(lik, samples, sample_log_lik=given)
    b = np.array([0.2, 0.5, 0.3])
    np.testing.assert_array_equal(same.information_gain(b), base.information_gain(b))
    # held-out rows that are uninformative make every view worthless
    flat_rows = SoftScoreModel(lik, samples, sample_log_lik=np.zeros_like(given))
    np.testing.assert_allclose(flat_rows.information_gain(b), 0.0, atol=1e-12)
    assert flat_rows.with_pose("unknown").n_hypotheses == C * M
    with pytest.raises(InvalidProblem, match="sample_log_lik: expected shape"):
        SoftScoreModel(lik, samples, sample_log_lik=given[:, :, :5])


def test_class_gain_matches_the_tabular_class_gain_on_a_discretized_case() -> None:
    # one-hot samples listed in proportion to the table: the Monte Carlo average is exact
    table, samples = _discrete(4)
    model = SoftScoreModel(OneHot(table), samples, pose="unknown")
    problem = mvm.unknown_pose_problem(
        table.transpose(0, 2, 1), ["a", "b", "c"], np.arange(M) * 120.0
    )
    assert problem.classes.tolist() == model.classes.tolist()
    b = np.random.default_rng(5).dirichlet(np.ones(C * M), size=3)
    want = ac.information_gain(problem, b)  # exact, about the class
    np.testing.assert_allclose(model.class_information_gain(b, model.classes), want, atol=1e-12)
    est = model.information_gain_with_se(b[0], classes=model.classes)
    np.testing.assert_allclose(est.value, want[0], atol=1e-12)
    # in the soft problem, information_gain is about the class by default
    soft = ac.Problem(model, classes=model.classes)
    np.testing.assert_allclose(ac.information_gain(soft, b), want, atol=1e-12)
    np.testing.assert_allclose(
        ac.information_gain(soft, b, target="hypothesis"), model.information_gain(b), atol=1e-12
    )
    # every hypothesis its own class: the joint gain
    n = C * M
    np.testing.assert_allclose(
        model.class_information_gain(b, np.arange(n)), model.information_gain(b), atol=1e-12
    )
    with pytest.raises(InvalidArgument, match="classes: expected shape"):
        model.information_gain_with_se(b[0], classes=[0, 1])


# -- degenerate inputs (issue 24, item 4) -------------------------------------------------------


def test_fit_temperature_on_no_data_or_fractional_labels_is_an_error():
    from activeclass.models.softscore import fit_temperature

    with pytest.raises(InvalidArgument, match="scores: no rows"):
        fit_temperature(np.zeros((0, 3)), [])
    with pytest.raises(
        InvalidArgument, match=r"labels: class indices must be integers, got \[0, 1.5\]"
    ):
        fit_temperature(np.zeros((2, 3)), [0, 1.5])
    with pytest.raises(InvalidArgument, match=r"labels: class indices must be in \[0, 3\)"):
        fit_temperature(np.zeros((2, 3)), [0, 3])


def test_cluster_se_of_non_finite_values_is_an_error():
    from activeclass.models.softscore import cluster_se

    with pytest.raises(
        InvalidProblem, match=r"values\[0\]: scores must be finite, got np.float64\(nan\)"
    ):
        cluster_se([np.nan, 1.0], [0, 1])
    with pytest.raises(InvalidProblem, match=r"values\[1\]: scores must be finite"):
        cluster_se([0.0, np.inf], [0, 1])
    assert cluster_se([0.0, 1.0, 2.0, 3.0], [0, 0, 1, 1]) > 0


def test_posterior_ratio_refuses_a_nan_outcome():
    from activeclass.models.softscore import PosteriorRatio

    pr = PosteriorRatio(1.0, np.log([0.5, 0.5]), 2)
    with pytest.raises(InvalidProblem, match=r"outcomes\[0, 0\]: scores must be finite"):
        pr.log_likelihood_all(np.array([[np.nan, 0.0]]))
    with pytest.raises(InvalidProblem, match=r"outcomes: expected score vectors of length 2"):
        pr.log_likelihood_all(np.zeros((1, 3)))


def test_an_unknown_pose_model_too_large_to_build_is_refused_first():
    from activeclass.errors import LimitExceeded
    from activeclass.models.softscore import PosteriorRatio

    # the samples' (M, C, S, M, C) log-likelihoods (the unknown-pose table's generator) are
    # checked before any is computed
    lik = PosteriorRatio(1.0, np.log([0.5, 0.5]), 20000)  # M = 20,000 views, C = 2
    with pytest.raises(LimitExceeded, match=r"samples: the samples' log-likelihoods of shape "
                                            r"\(20000, 2, 1, 20000, 2\) has 1600000000 elements"):  # fmt: skip
        SoftScoreModel(lik, np.zeros((20000, 2, 1, 2)), pose="unknown")


@pytest.mark.parametrize("pose", ["known", "unknown"])
def test_the_strata_gains_weighted_by_the_belief_sum_to_the_gain(pose: str) -> None:
    from activeclass.models._mctable import stratified

    rng = np.random.default_rng(11)
    m, c, s = 4, 3, 5
    lik = PosteriorRatio(1.2, np.log(np.full(c, 1.0 / c)), m)
    model = SoftScoreModel(lik, rng.normal(scale=2.0, size=(m, c, s, c)), tau=0.7, pose=pose)
    n = model.n_hypotheses
    table = model.mc_table
    b = np.vstack([rng.dirichlet(np.ones(n), size=3), rng.dirichlet(np.full(n, 0.1), size=2)])
    b[4, :2] = 0.0  # a belief that rules hypotheses out
    b[4] /= b[4].sum()
    every = np.arange(n)
    # the model's own classes (with unknown pose the rotated-slab path), none, another partition
    for cls in (None, model.classes, every % 2):
        per = np.stack([model.stratum_information_gain(b, np.full(len(b), h), cls) for h in every])
        for i, bi in enumerate(b):
            want = stratified(table, bi, None, cls)[0]  # the whole table, no pruning
            np.testing.assert_allclose(bi @ per[:, i], want, rtol=0, atol=1e-12)
        one = model.stratum_information_gain(b[0], 1, cls)  # one belief, one hypothesis
        np.testing.assert_allclose(one, per[1, 0], rtol=0, atol=1e-14)
    with pytest.raises(InvalidArgument, match="hypotheses: expected one per belief"):
        model.stratum_information_gain(b, [0, 1])
    with pytest.raises(InvalidArgument, match=r"hypotheses: hypothesis indices must be in \[0, "):
        model.stratum_information_gain(b[0], n)
    with pytest.raises(InvalidArgument, match="classes: expected shape"):
        model.stratum_information_gain(b[0], 0, np.zeros(2, dtype=int))


def _known_with_a_lookalike(
    rng: np.random.Generator,
    shape: tuple[int, int, int],
    sample: tuple[int, int, int],
    looks_like: int,
    *,
    tau: float,
) -> SoftScoreModel:
    """A known-pose model ``(M, C, S)`` whose stored ``sample`` (view, class, index) is
    impossible (log-likelihood -1e4) under every class at its view but ``looks_like``."""
    m, c, s = shape
    v, cl, j = sample
    lik = PosteriorRatio(1.0, np.log(np.full(c, 1.0 / c)), m)
    held = rng.normal(scale=3.5, size=(m, c, s, m, c))
    held[v, cl, j, v, :] = -1e4
    held[v, cl, j, v, looks_like] = 0.0
    return SoftScoreModel(lik, rng.normal(size=(m, c, s, c)), tau=tau, sample_log_lik=held)


def test_known_pose_products_equal_the_table_path(monkeypatch: pytest.MonkeyPatch) -> None:
    """A wide known-pose belief's gains come from the table's products (TableProducts): the
    table path's numbers to 1e-12, an outcome impossible under the belief recomputed in log
    space, and only the hypotheses' own partition takes them."""
    import activeclass.models.softscore as softscore

    rng = np.random.default_rng(5)
    c = 6
    # sample 1 of class 2 at view 0 looks like class 3 alone
    model = _known_with_a_lookalike(rng, (4, c, 5), (0, 2, 1), 3, tau=0.9)
    b = rng.dirichlet(np.ones(c), size=4)
    b[1, 3] = 0.0  # class 3 not held: that outcome's z underflows (recomputed in log space)
    b[1] /= b[1].sum()
    b[2] = 1.0 / c
    cls, other = model.classes, np.array([0, 0, 1, 1, 2, 2])
    got = (
        model.information_gain(b),
        model.class_information_gain(b, cls),
        model.information_gain_with_se(b).standard_error,
    )
    assert model._products is not None  # the products were used
    monkeypatch.setattr(softscore, "_KNOWN_PRODUCTS_MAX", -1)  # every belief: the table
    model._products = None
    want = (
        model.information_gain(b),
        model.class_information_gain(b, cls),
        model.information_gain_with_se(b).standard_error,
    )
    assert model._products is None
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, w, rtol=0, atol=1e-12)
    assert np.isfinite(got[0]).all() and (got[0] > 0).all()
    # another partition keeps the table path: the same bits either way
    monkeypatch.undo()
    a = model.class_information_gain(b, other)
    monkeypatch.setattr(softscore, "_KNOWN_PRODUCTS_MAX", -1)
    np.testing.assert_array_equal(a, model.class_information_gain(b, other))


def test_known_pose_strata_by_products_equal_the_log_space_path(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import activeclass.models.softscore as softscore

    rng = np.random.default_rng(6)
    c = 5
    # sample 0 of class 2 at view 1 looks like class 4 alone
    model = _known_with_a_lookalike(rng, (4, c, 3), (1, 2, 0), 4, tau=0.8)
    b = rng.dirichlet(np.ones(c), size=5)
    b[3:, 4] = 0.0  # class 4 not held: that outcome's z underflows (the log-space path)
    b /= b.sum(axis=1, keepdims=True)
    h = np.array([0, 2, 4, 2, 2])
    got = model.stratum_information_gain(b, h), model.stratum_information_gain(b, h, model.classes)
    assert model._products is not None
    monkeypatch.setattr(softscore, "_KNOWN_PRODUCTS_MAX", -1)
    model._products = None
    want = model.stratum_information_gain(b, h)
    for g in got:
        np.testing.assert_allclose(g, want, rtol=0, atol=1e-12)
    assert np.isfinite(got[0]).all()
