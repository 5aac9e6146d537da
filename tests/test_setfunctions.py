"""Set information gain (exact over joint outcomes, Monte Carlo) and greedy orders (plain, lazy)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.special import entr

import activeclass as ac
from activeclass.setfunctions import greedy_order, set_information_gain
from problems import noiseless_binary_problem, random_problem


def _set_ig_brute(p: ac.Problem, views: tuple[int, ...]) -> float:
    """I(H; O_A) by enumerating every joint outcome of the set."""
    prior = p.prior
    h_o = 0.0
    for outs in itertools.product(range(p.n_outcomes), repeat=len(views)):
        joint = prior.copy()
        for v, o in zip(views, outs, strict=True):
            joint = joint * p.likelihood[v, o]
        h_o += entr(joint.sum())
    cond = sum(prior @ p.model.conditional_entropy[v] for v in views)
    return h_o - cond


@given(st.integers(0, 10_000))
def test_set_information_gain_exact_equals_enumeration(seed):
    p = random_problem(seed, m=4, o=3, n=4)
    for k in range(1, 4):
        views = tuple(range(k))
        assert set_information_gain(p, views) == pytest.approx(_set_ig_brute(p, views), abs=1e-10)


def test_set_information_gain_monte_carlo_is_close_to_exact():
    p = random_problem(11, m=8, o=3, n=4)
    exact = _set_ig_brute(p, tuple(range(8)))
    mc = set_information_gain(
        p, range(8), max_tuples=50, n_samples=20000, rng=np.random.default_rng(0)
    )
    assert mc == pytest.approx(exact, abs=0.03)
    with pytest.raises(ac.InvalidProblem, match="rng"):
        set_information_gain(p, range(8), max_tuples=50)


@given(st.integers(0, 10_000), st.booleans())
def test_lazy_greedy_gives_the_same_order_as_plain_greedy(seed, noiseless):
    p = (
        noiseless_binary_problem(seed, m=10, n=6)
        if noiseless
        else random_problem(seed, m=9, o=2, n=5)
    )
    lazy = greedy_order(p, 6, lazy=True)
    plain = greedy_order(p, 6, lazy=False)
    assert lazy.order == plain.order
    assert lazy.gains == pytest.approx(plain.gains, abs=0)
    assert lazy.n_evaluations <= plain.n_evaluations


def test_lazy_greedy_saves_evaluations_on_many_views():
    rng = np.random.default_rng(0)
    lik = rng.dirichlet(np.ones(2), size=(200, 20)).transpose(0, 2, 1)
    p = ac.Problem(lik)
    lazy = greedy_order(p, 6, lazy=True)
    plain = greedy_order(p, 6, lazy=False)
    assert lazy.order == plain.order
    assert plain.n_evaluations >= 3 * lazy.n_evaluations


@pytest.mark.parametrize("seed", range(6))
def test_greedy_set_is_within_one_minus_one_over_e_of_the_best_set(seed):
    p = random_problem(seed, m=6, o=2, n=4)
    for k in (2, 3):
        g = greedy_order(p, k).value
        best = max(_set_ig_brute(p, c) for c in itertools.combinations(range(6), k))
        assert g >= (1 - 1 / np.e) * best - 1e-12
        assert g <= best + 1e-12


def test_offline_greedy_samples_a_continuous_feature_model():
    from activeclass.models import Categorical, FeatureModel, Gaussian

    model = FeatureModel(
        [Categorical([[0.2, 0.8], [0.6, 0.4]]), Gaussian(mean=[1.0, 1.6], std=[0.3, 0.5])],
        visibility=[[[1, 1], [0, 0]], [[0, 0], [1, 0.4]], [[1, 1], [1, 1]]],
    )
    p = ac.Problem(model)
    with pytest.raises(ac.InvalidProblem, match="rng"):
        greedy_order(p, 2)
    lazy = greedy_order(p, 3, lazy=True, n_samples=400, rng=np.random.default_rng(0))
    plain = greedy_order(p, 3, lazy=False, n_samples=400, rng=np.random.default_rng(0))
    assert not lazy.exact and lazy.order == plain.order
    # the first gain is the model's own one-step IG at the prior, up to Monte Carlo error
    ig0 = ac.information_gain(p, p.prior)
    assert lazy.order[0] == int(np.argmax(ig0))
    assert lazy.gains[0] == pytest.approx(ig0.max(), abs=0.05)
    df = ac.evaluate(p, ["ig-nonadaptive", "random"], max_views=2, n_episodes=30, rng=0)
    assert set(df.policy) == {"ig-nonadaptive", "random"}


def test_lazy_equals_plain_greedy_in_the_monte_carlo_regime():
    r = np.random.default_rng(40)
    p = ac.Problem(r.dirichlet(np.full(2, 0.6), size=(4, 3)).transpose(0, 2, 1))
    kw = {"max_tuples": 2, "n_samples": 50}
    a = greedy_order(p, 4, lazy=True, rng=np.random.default_rng(0), **kw)
    b = greedy_order(p, 4, lazy=False, rng=np.random.default_rng(0), **kw)
    assert not a.exact
    assert a.order == b.order and a.gains == b.gains


def test_set_information_gain_validates_views():
    p = ac.Problem(np.array([[[0.5, 0.5], [0.5, 0.5]], [[0.9, 0.1], [0.1, 0.9]]]))
    for bad in ([-1], [0.7], [1.7], [2]):
        with pytest.raises(ac.InvalidProblem, match="views"):
            set_information_gain(p, bad)
    with pytest.raises(ac.InvalidProblem, match="revisits"):
        set_information_gain(p, [1, 1])
    with pytest.raises(ac.InvalidProblem, match=r"k = 1\.5"):
        greedy_order(p, 1.5)


# -- information about the class of grouped hypotheses ---------------------------------------


def _grouped(p: ac.Problem, classes: np.ndarray) -> ac.Problem:
    return ac.Problem(p.likelihood, prior=p.prior, classes=classes, allow_revisit=p.allow_revisit)


def _class_set_ig_brute(p: ac.Problem, views: tuple[int, ...]) -> float:
    """I(C; O_A) = H(O_A) - H(O_A | C) by enumerating every joint outcome of the set."""
    cls = p.classes
    assert cls is not None
    h_oc, h_o = 0.0, 0.0
    for outs in itertools.product(range(p.n_outcomes), repeat=len(views)):
        joint = p.prior.copy()
        for v, o in zip(views, outs, strict=True):
            joint = joint * p.likelihood[v, o]
        h_o += entr(joint.sum())
        h_oc += sum(entr(joint[cls == c].sum()) for c in range(p.n_classes))
    b_c = [p.prior[cls == c].sum() for c in range(p.n_classes)]
    return h_o - h_oc + float(entr(np.array(b_c)).sum())


@given(st.integers(0, 10_000))
def test_class_set_information_gain_equals_enumeration(seed):
    rng = np.random.default_rng(seed)
    p = _grouped(random_problem(seed, m=4, o=3, n=6), rng.permutation([0, 0, 1, 1, 2, 2]))
    for k in range(1, 4):
        views = tuple(range(k))
        got = set_information_gain(p, views)
        assert got == pytest.approx(_class_set_ig_brute(p, views), abs=1e-10)
        assert got <= set_information_gain(p, views, target="hypothesis") + 1e-12
    # one hypothesis per class: the joint objective
    q = _grouped(random_problem(seed, m=4, o=3, n=4), rng.permutation(4))
    assert set_information_gain(q, (0, 1, 2)) == pytest.approx(
        _set_ig_brute(random_problem(seed, m=4, o=3, n=4), (0, 1, 2)), abs=1e-10
    )


@given(st.integers(0, 10_000))
def test_lazy_greedy_equals_plain_greedy_on_the_class_objective(seed):
    rng = np.random.default_rng(seed)
    p = _grouped(random_problem(seed, m=7, o=2, n=6), rng.permutation([0, 0, 0, 1, 1, 2]))
    lazy = greedy_order(p, 4, lazy=True)
    plain = greedy_order(p, 4, lazy=False)
    assert lazy.order == plain.order
    assert lazy.gains == pytest.approx(plain.gains, abs=0)


def test_offline_class_order_skips_a_pose_only_view():
    # 2 classes x 3 poses; view 0 tells the pose exactly, views 1-2 the class noisily
    n = 6
    pose = np.tile(np.arange(3), 2)
    cls = np.repeat([0, 1], 3)
    lik = np.zeros((3, 3, n))
    lik[0] = np.eye(3)[pose].T
    for v, acc in ((1, 0.8), (2, 0.7)):
        lik[v, 0] = np.where(cls == 0, acc, 1 - acc)
        lik[v, 1] = 1 - lik[v, 0]
    p = ac.Problem(lik, classes=cls)
    assert greedy_order(p, 2).order == (1, 2)
    assert greedy_order(p, 1, target="hypothesis").order == (0,)


class _OneHot:
    """Outcomes one-hot over ``K`` symbols with a table likelihood ``(M, C, K)``."""

    def __init__(self, table: np.ndarray) -> None:
        self.table = table
        self.n_views, self.n_classes, self.n_dims = table.shape

    def log_likelihood_all(self, o: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return np.log(self.table[:, :, o.argmax(axis=1)]).transpose(2, 0, 1)


@pytest.mark.parametrize("classes", [None, [0, 0, 1]])
def test_a_score_models_set_gain_from_each_historys_stratum_converges_to_the_exact_one(classes):
    """A score model whose samples list each outcome as often as its likelihood says (one
    model): the set objective, asked only for the stratum each history was drawn from, comes
    within Monte Carlo error of the exact set gain of the same table."""
    from activeclass.models.softscore import SoftScoreModel

    m, c, k = 3, 3, 4
    counts = np.ones((m, c, k), dtype=int)  # 7 of 10 on symbol (c + v) % K, 1 on each other
    for v, cc in itertools.product(range(m), range(c)):
        counts[v, cc, (cc + v * (v + 1) // 2) % k] = 7
    samples = np.zeros((m, c, 10, k))
    for v, cc in itertools.product(range(m), range(c)):
        samples[v, cc, np.arange(10), np.repeat(np.arange(k), counts[v, cc])] = 1.0
    table = counts / 10.0  # (M, C, K)
    soft = ac.Problem(SoftScoreModel(_OneHot(table), samples), classes=classes)
    exact = ac.Problem(table.transpose(0, 2, 1), classes=classes)
    for views in ([0], [1, 2], [0, 1, 2]):
        want = set_information_gain(exact, views)
        got = [
            set_information_gain(soft, views, n_samples=4096, rng=np.random.default_rng(s))
            for s in range(3)
        ]
        assert want > 0.05
        np.testing.assert_allclose(np.mean(got), want, rtol=0, atol=0.01)
