"""FeatureModel problems through the policies and the evaluation harness."""

from __future__ import annotations

import numpy as np

import activeclass as ac
from activeclass.models import Categorical, FeatureModel, Gaussian


def mixed_problem() -> ac.Problem:
    """3 classes, 3 categorical + 3 Gaussian features, 8 views with class-independent occlusion."""
    rng = np.random.default_rng(0)
    n, m = 3, 8
    feats = [Categorical(rng.dirichlet(np.full(3, 0.5), size=n)) for _ in range(3)]
    feats += [Gaussian(rng.normal(size=n), np.ones(n)) for _ in range(3)]
    vis = (rng.random((m, 6)) < 0.4) * rng.uniform(0.5, 1.0, (m, 6))
    return ac.Problem(FeatureModel(feats, visibility=vis, n_mc_samples=128))


def test_ig_adaptive_beats_random_on_a_feature_model() -> None:
    problem = mixed_problem()
    assert not problem.model.exact_views.all()  # Monte Carlo views take part
    df = ac.evaluate(problem, ["random", "ig-adaptive"], max_views=3, n_episodes=150, rng=1)
    assert {"policy", "step", "view", "outcome", "correct"} <= set(df.columns)
    acc = df.groupby(["policy", "step"])["correct"].mean().unstack()
    assert acc.loc["ig-adaptive", 0] == acc.loc["random", 0]  # same worlds, same prior decision
    # after 1 and 2 views the greedy choice is clearly better (0.673 vs 0.553, 0.847 vs 0.687)
    assert acc.loc["ig-adaptive", 1] > acc.loc["random", 1] + 0.05
    assert acc.loc["ig-adaptive", 2] > acc.loc["random", 2] + 0.05
    again = ac.evaluate(problem, ["ig-adaptive"], max_views=3, n_episodes=150, rng=1)
    np.testing.assert_array_equal(
        again["view"].to_numpy(), df[df.policy == "ig-adaptive"]["view"].to_numpy()
    )


def test_compiled_problem_runs_table_only_policies() -> None:
    rng = np.random.default_rng(4)
    feats = [Categorical(rng.dirichlet(np.ones(2), size=3)) for _ in range(4)]
    model = FeatureModel(feats, visibility=rng.uniform(0.3, 1.0, (5, 4, 3)))
    compiled = model.to_problem()
    df = ac.evaluate(compiled, ["ig-nonadaptive", "lookahead-1"], max_views=2, n_episodes=20)
    assert set(df.policy) == {"ig-nonadaptive", "lookahead-1"}
    # replaying the same recorded instances, the feature problem and its compiled table take
    # the same greedy views and reach the same beliefs
    h = rng.integers(3, size=30)
    views = np.tile(np.arange(5), (30, 1))
    obs = model.sample(views, h[:, None], rng=rng)  # (30, 5, 4)
    codes = model.encode(views.ravel(), obs.reshape(-1, 4)).reshape(30, 5)
    a = ac.evaluate(ac.Problem(model), ["ig-adaptive"], max_views=3, hypotheses=h, observations=obs)
    b = ac.evaluate(compiled, ["ig-adaptive"], max_views=3, hypotheses=h, observations=codes)
    np.testing.assert_array_equal(a["view"], b["view"])
    np.testing.assert_allclose(a["expected_loss"], b["expected_loss"], atol=1e-12)
