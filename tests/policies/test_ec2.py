"""Equivalence-class edge cutting."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.policies.ec2 import EC2, edge_weight
from activeclass.theory import class_pose_instance, evaluate_exactly, random_noisy_instance
from problems import pose_problem


def test_registry_name() -> None:
    assert isinstance(ac.policies.make("ec2"), EC2)


def test_edge_weight() -> None:
    # masses 0.5, 0.3, 0.2: edges 0.5*0.3 + 0.5*0.2 + 0.3*0.2 = 0.31
    assert float(edge_weight(np.array([0.5, 0.3, 0.2]))) == pytest.approx(0.31)


def test_ec2_ignores_pose_views_that_ig_takes() -> None:
    # hypotheses (class, pose) share a decision through the loss; pose views never change it
    p = class_pose_instance(n_classes=2, n_poses=9, class_accuracy=0.95)
    pose_views = {0, 1}
    ig = evaluate_exactly(p, "ig-adaptive", tau=None)
    ec = evaluate_exactly(p, EC2(), tau=None)
    assert ig.tree.view in pose_views  # IG's first view is a pose view

    def views_on_paths(node, acc=()):  # type: ignore[no-untyped-def]
        if not node.children:
            yield acc
        for _, c in node.children:
            yield from views_on_paths(c, (*acc, node.view))

    assert all(not (set(path) & pose_views) for path in views_on_paths(ec.tree))
    # same final risk, fewer views
    assert ec.expected_loss == pytest.approx(ig.expected_loss)
    assert ec.expected_cost < ig.expected_cost - 1.0


def test_sampled_mode_agrees_on_a_clear_choice() -> None:
    p = class_pose_instance(n_classes=2, n_poses=9, class_accuracy=0.95)
    ctx = ac.policies.history_context(p, [])
    exact, sampled = EC2(mode="exact"), EC2(mode="sampled", n_samples=4000)
    rng = np.random.default_rng(0)
    exact.reset(p, rng=rng)
    sampled.reset(p, rng=rng)
    b = ac.Belief.from_normalized(p.log_prior[None])
    g_exact, _ = exact.gains(p, b, ctx)
    g_samp, _ = sampled.gains(p, b, ctx)
    assert np.allclose(g_samp, g_exact, atol=0.02)
    # views 2, 3 and 4 are symmetric (exactly tied); the estimate picks one of them, which one
    # depends on the draws (the lowest index only happened to win with the draws of u = 0)
    best = np.flatnonzero(g_exact[0] >= g_exact[0].max() - 1e-12)
    assert best.tolist() == [2, 3, 4]
    assert int(sampled.select_batch(p, b, ctx)[0]) in best
    assert int(exact.select_batch(p, b, ctx)[0]) == 2


def test_sampled_draws_follow_the_seed_and_the_history_not_u() -> None:
    p = random_noisy_instance(3, 5, concentration=0.4, rng=np.random.default_rng(2))
    b = ac.Belief.from_normalized(p.log_prior[None])

    def gains(seed: int, history: list, u: float) -> np.ndarray:
        pol = EC2(mode="sampled", n_samples=32, seed=seed)
        pol.reset(p, rng=np.random.default_rng(0))
        return pol.gains(p, b, ac.policies.history_context(p, history, u=u))[0]

    first = gains(0, [(1, 0)], 0.0)
    assert np.array_equal(first, gains(0, [(1, 0)], 0.7))  # u is not read
    assert not np.array_equal(first, gains(1, [(1, 0)], 0.0))  # the seed is
    assert not np.array_equal(first, gains(0, [(1, 1)], 0.0))  # and so is the history


def test_batched_equals_single_and_stops() -> None:
    p = random_noisy_instance(3, 5, concentration=0.4, rng=np.random.default_rng(2))
    a = ac.evaluate(p, [EC2()], max_views=5, n_episodes=30, rng=4, batched=True)
    b = ac.evaluate(p, [EC2()], max_views=5, n_episodes=30, rng=4, batched=False)
    assert a.view.tolist() == b.view.tolist()
    s = ac.evaluate(p, [EC2(mode="sampled", n_samples=64)], max_views=5, n_episodes=10, rng=4)
    t = ac.evaluate(
        p, [EC2(mode="sampled", n_samples=64)], max_views=5, n_episodes=10, rng=4, batched=False
    )
    assert s.view.tolist() == t.view.tolist()


def test_bad_arguments() -> None:
    with pytest.raises(ac.InvalidArgument, match="mode"):
        EC2(mode="fast")
    with pytest.raises(ac.InvalidArgument, match="seed = -1"):
        EC2(seed=-1)
    p = random_noisy_instance(2, 6, rng=np.random.default_rng(0))
    with pytest.raises(ac.InvalidProblem, match="max_realizations"):
        EC2(mode="exact", max_realizations=8).reset(p, rng=np.random.default_rng(0))


# -- the class partition ----------------------------------------------------------------------


def _gkr_delta(p: ac.Problem, b: np.ndarray) -> np.ndarray:
    """GKR's expected edge weight cut with hypotheses as elements, by explicit pairs: a
    noiseless view removes the hypotheses inconsistent with its outcome."""
    n = p.n_hypotheses
    pairs = [(h, g) for h in range(n) for g in range(h + 1, n)]
    w_now = sum(b[h] * b[g] for h, g in pairs)
    out = []
    for m in range(p.n_views):
        after = 0.0
        for o in range(p.n_outcomes):
            keep = p.likelihood[m, o] > 0
            after += b[keep].sum() * sum(b[h] * b[g] for h, g in pairs if keep[h] and keep[g])
        out.append(w_now - after)
    return np.array(out)


def _class_delta(p: ac.Problem, b: np.ndarray) -> np.ndarray:
    """The class-partition Delta from its definition, class by class and outcome by outcome."""
    cls = p.classes
    bc = [b[cls == c].sum() for c in range(p.n_classes)]
    w_now = sum(bc[c] * bc[d] for c in range(p.n_classes) for d in range(c + 1, p.n_classes))
    out = []
    for m in range(p.n_views):
        after = 0.0
        for o in range(p.n_outcomes):
            lik_c = [
                (b[cls == c] * p.likelihood[m, o, cls == c]).sum() / bc[c]
                for c in range(p.n_classes)
            ]
            p_o = sum(bc[c] * lik_c[c] for c in range(p.n_classes))
            if p_o == 0:
                continue
            lam = [x / max(lik_c) for x in lik_c]
            a = [bc[c] * lam[c] for c in range(p.n_classes)]
            after += p_o * sum(
                a[c] * a[d] for c in range(p.n_classes) for d in range(c + 1, p.n_classes)
            )
        out.append(w_now - after)
    return np.array(out)


@pytest.mark.parametrize("seed", range(4))
def test_class_partition_is_gkr_with_one_noiseless_hypothesis_per_class(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, m = 6, 5
    bits = rng.integers(0, 3, size=(m, n))
    lik = (bits[:, None, :] == np.arange(3)[None, :, None]).astype(float)
    p = ac.Problem(lik, classes=rng.permutation(n), prior=rng.dirichlet(np.ones(n)))
    pol = EC2()
    pol.reset(p, rng=rng)
    assert pol.by_class and pol.exact
    for belief in (p.prior, rng.dirichlet(np.ones(n))):
        ctx = ac.policies.history_context(p, [])
        gain, _ = pol.gains(p, ac.Belief.from_probs(belief[None]), ctx)
        np.testing.assert_allclose(gain[0], _gkr_delta(p, belief), atol=1e-14)


@pytest.mark.parametrize("seed", range(4))
def test_class_partition_equals_its_definition_on_grouped_noisy_views(seed: int) -> None:
    rng = np.random.default_rng(seed)
    lik = rng.dirichlet(np.full(3, 0.5), size=(4, 7)).transpose(0, 2, 1)
    p = ac.Problem(lik, classes=rng.permutation([0, 0, 0, 1, 1, 2, 2]))
    pol = EC2()
    pol.reset(p, rng=rng)
    for belief in (p.prior, rng.dirichlet(np.ones(7)), np.r_[0.0, rng.dirichlet(np.ones(6))]):
        gain, _ = pol.gains(
            p, ac.Belief.from_probs(belief[None]), ac.policies.history_context(p, [])
        )
        np.testing.assert_allclose(gain[0], _class_delta(p, belief), atol=1e-14)


def test_class_partition_cuts_nothing_with_an_uninformative_view() -> None:
    rng = np.random.default_rng(1)
    lik = rng.dirichlet(np.ones(3), size=(3, 6)).transpose(0, 2, 1)
    lik[1] = rng.dirichlet(np.ones(3))[:, None]  # the same outcome law under every hypothesis
    p = ac.Problem(lik, classes=[0, 1, 0, 1, 2, 2])
    for mode in ("exact", "sampled"):
        pol = EC2(mode=mode, n_samples=16)
        pol.reset(p, rng=rng)
        for _ in range(2):
            b = ac.Belief.from_probs(rng.dirichlet(np.ones(6))[None])
            gain, w_now = pol.gains(p, b, ac.policies.history_context(p, []))
            assert abs(gain[0, 1]) < 1e-12 and (gain[0, [0, 2]] > 1e-4).all()
            assert w_now[0] > 0


def test_class_partition_skips_the_pose_view_and_samples_agree() -> None:
    p = pose_problem(n_classes=2, n_poses=4, accuracy=0.9)
    b = ac.Belief.from_normalized(p.log_prior[None])
    ctx = ac.policies.history_context(p, [])
    exact, sampled = EC2(), EC2(mode="sampled", n_samples=4000)
    exact.reset(p, rng=np.random.default_rng(0))
    sampled.reset(p, rng=np.random.default_rng(0))
    g_exact, _ = exact.gains(p, b, ctx)
    g_samp, _ = sampled.gains(p, b, ctx)
    np.testing.assert_allclose(g_samp, g_exact, atol=0.01)
    assert g_exact[0, 0] == 0.0  # the pose view cuts nothing between classes
    assert int(exact.select_batch(p, b, ctx)[0]) == 1
    # the decision partition (realizations) is still there by name
    assert not EC2(partition="decision").by_class
    dec = EC2(partition="decision")
    dec.reset(p, rng=np.random.default_rng(0))
    assert not dec.by_class


def test_class_partition_runs_on_a_score_model_and_batched_equals_single() -> None:
    from activeclass.models.empirical import EmpiricalScoreModel
    from activeclass.models.scorelik import ScoreKDE

    rng = np.random.default_rng(0)
    m, c, per = 4, 3, 3
    lab = np.repeat(np.arange(c), m * per)
    view = np.tile(np.repeat(np.arange(m), per), c)
    s = rng.normal(size=(len(lab), c)) + 2.0 * np.eye(c)[lab] * (1 + view[:, None] % 2)
    kde = ScoreKDE(s, lab, view, c, m, temperature=0.7, bandwidth=0.4, floor=0.2)
    model = EmpiricalScoreModel.from_kde(kde, pose="unknown")
    p = ac.Problem(model, classes=model.classes)
    # auto and sampled: the model is not enumerable, so both draw through the model
    for pol in (EC2(), EC2(mode="sampled", n_samples=8)):
        a = ac.evaluate(p, [pol], max_views=3, n_episodes=12, rng=2, batched=True)
        b = ac.evaluate(p, [pol], max_views=3, n_episodes=12, rng=2, batched=False)
        assert a.view.tolist() == b.view.tolist()


@pytest.mark.parametrize("pose", ["known", "unknown"])
@pytest.mark.parametrize("kind", ["soft", "empirical"])
def test_sampled_class_gains_read_only_the_support_to_the_same_bits(
    pose: str, kind: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    import activeclass.policies.ec2 as ec2
    from activeclass.models.empirical import EmpiricalScoreModel
    from activeclass.models.scorelik import PosteriorRatio, ScoreKDE
    from activeclass.models.softscore import SoftScoreModel

    rng = np.random.default_rng(1)
    m, c, per = 4, 5, 3
    if kind == "soft":
        lik = PosteriorRatio(1.0, np.log(np.full(c, 1.0 / c)), m)
        model = SoftScoreModel(lik, rng.normal(scale=2.0, size=(m, c, 6, c)), tau=0.8, pose=pose)
    else:
        lab = np.repeat(np.arange(c), m * per)
        view = np.tile(np.repeat(np.arange(m), per), c)
        s = rng.normal(size=(len(lab), c)) + 2.0 * np.eye(c)[lab] * (1 + view[:, None] % 2)
        kde = ScoreKDE(s, lab, view, c, m, temperature=0.7, bandwidth=0.4, floor=0.2)
        model = EmpiricalScoreModel.from_kde(kde, pose=pose)
    p = ac.Problem(model, classes=model.classes)
    n = p.n_hypotheses
    probs = rng.dirichlet(np.full(n, 0.3), size=6)
    probs[:4, 1:-1] = 0.0  # sharp beliefs (two classes held): the support path
    probs /= probs.sum(axis=1, keepdims=True)
    ctx = ac.policies.history_context(p, [])
    pol = EC2(mode="sampled", n_samples=16, seed=3)
    pol.reset(p, rng=np.random.default_rng(0))
    with np.errstate(divide="ignore"):
        beliefs = [ac.Belief.from_normalized(np.log(q[None])) for q in probs]
    fast = np.concatenate([pol.gains(p, b, ctx)[0] for b in beliefs])
    monkeypatch.setattr(ec2, "_takes_columns", lambda fn: False)
    slow = np.concatenate([pol.gains(p, b, ctx)[0] for b in beliefs])
    np.testing.assert_array_equal(fast, slow)
    assert (fast[:4] > 0).any()


def test_class_partition_bad_arguments() -> None:
    with pytest.raises(ac.InvalidArgument, match="partition = 'pose'"):
        EC2(partition="pose")
    from activeclass.models import FeatureModel, Gaussian

    g = ac.Problem(FeatureModel([Gaussian([0.0, 1.0], [1.0, 1.0])], views=[[0]]), classes=[0, 1])
    with pytest.raises(ac.InvalidProblem, match=r"mode='exact'.*sampled"):
        EC2(mode="exact").reset(g, rng=np.random.default_rng(0))
    pol = EC2()
    pol.reset(g, rng=np.random.default_rng(0))
    assert pol.by_class and not pol.exact
