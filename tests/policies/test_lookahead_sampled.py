"""Sampled-outcome lookahead and outcome aggregation against exact lookahead."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import activeclass as ac
from activeclass.bench.core import random_problem
from activeclass.policies.base import StepContext
from activeclass.policies.lookahead import Lookahead, SampledLookahead, _merged_outcomes


def _ctx(avail: np.ndarray, step: int = 0) -> StepContext:
    b = avail.shape[0]
    return StepContext(
        available=avail,
        current=np.full(b, -1),
        step=step,
        taken=~avail,
        cost=np.zeros(b),
        u=np.zeros(b),
        views=np.zeros((b, 0), dtype=np.intp),
        outcomes=np.zeros((b, 0), dtype=np.intp),
    )


def _setting(seed: int, n: int = 5, m: int = 7, o: int = 3, batch: int = 120):
    rng = np.random.default_rng(seed)
    p = random_problem(n, m, o, rng=rng)
    probs = rng.dirichlet(np.full(n, 0.7), size=batch)
    avail = rng.random((batch, m)) < 0.8
    avail[:, 0] = True
    return p, ac.Belief.from_probs(probs), avail


@pytest.mark.parametrize("objective", ["loss", "ig"])
@pytest.mark.parametrize("depth", [1, 2, 3])
def test_enumerated_equals_exact_lookahead(objective: str, depth: int) -> None:
    p, bel, avail = _setting(depth, batch=40 if depth == 3 else 120)
    ctx = _ctx(avail)
    exact = Lookahead(depth, objective).select_batch(p, bel, ctx)
    for aggregate in (True, False):
        ours = SampledLookahead(depth, None, objective, aggregate=aggregate)
        np.testing.assert_array_equal(ours.select_batch(p, bel, ctx), exact)
    q_exact = Lookahead(depth, objective)._q(p, bel.probs, avail, depth)
    q_ours = SampledLookahead(depth, None, objective)._q(p, bel.probs, avail, depth, None)
    np.testing.assert_allclose(q_ours, q_exact, atol=1e-12)


def test_aggregated_draws_give_identical_decisions_and_values() -> None:
    p, bel, avail = _setting(7)
    a = SampledLookahead(2, 24, aggregate=True)
    b = SampledLookahead(2, 24, aggregate=False)
    np.testing.assert_allclose(
        a._q(p, bel.probs, avail, 2, None), b._q(p, bel.probs, avail, 2, None), atol=1e-12
    )
    np.testing.assert_array_equal(
        a.select_batch(p, bel, _ctx(avail)), b.select_batch(p, bel, _ctx(avail))
    )


def test_merged_outcomes_join_proportional_rows_only() -> None:
    lik = np.array([[[0.2, 0.1], [0.4, 0.2], [0.4, 0.7]]])  # outcomes 0 and 1 proportional
    merged, counts = _merged_outcomes(lik)
    assert counts.tolist() == [2]
    np.testing.assert_allclose(merged[0, :2], [[0.6, 0.3], [0.4, 0.7]])
    p = ac.Problem(np.concatenate([lik, lik[:, [2, 0, 1]]], axis=0))
    probs = np.array([[0.3, 0.7], [0.9, 0.1]])
    avail = np.ones((2, 2), dtype=bool)
    np.testing.assert_allclose(
        SampledLookahead(2, None)._q(p, probs, avail, 2, None),
        Lookahead(2)._q(p, probs, avail, 2),
        atol=1e-12,
    )


def test_sampled_q_values_converge_to_exact_as_samples_grow() -> None:
    p, bel, avail = _setting(3, o=4)
    exact = Lookahead(2)._q(p, bel.probs, avail, 2)
    fin = np.isfinite(exact)
    errs = []
    for c in (2, 8, 32, 128, 512):
        q = SampledLookahead(2, c)._q(p, bel.probs, avail, 2, None)
        np.testing.assert_array_equal(np.isfinite(q), fin)
        errs.append(float(np.abs(q[fin] - exact[fin]).max()))
    # stratified draws: the error bound shrinks like 1/C; it must fall by an order of
    # magnitude over the range and be small at the end
    assert errs[-1] < errs[0] / 10 and errs[-1] < 5e-3
    agree = (
        SampledLookahead(2, 512).select_batch(p, bel, _ctx(avail))
        == Lookahead(2).select_batch(p, bel, _ctx(avail))
    ).mean()
    assert agree >= 0.9


def test_batched_equals_row_by_row_and_runs_in_the_harness() -> None:
    p, bel, avail = _setting(5, batch=12)
    pol = SampledLookahead(2, 16)
    ctx = _ctx(avail)
    batch = pol.select_batch(p, bel, ctx)
    rows = [int(pol.select_batch(p, bel[i : i + 1], ctx.row(i))[0]) for i in range(12)]
    assert batch.tolist() == rows
    df = ac.evaluate(p, [pol], max_views=3, n_episodes=10, rng=0)
    assert set(df["policy"]) == {"lookahead-2-s16"}


def test_continuous_outcomes_are_sampled_through_the_model() -> None:
    from activeclass.models import FeatureModel, Gaussian

    model = FeatureModel(
        [Gaussian(mean=[0.0, 1.0, 2.0], std=[1.0, 1.0, 1.0]), Gaussian([0.0, 0.0, 3.0], [1.0] * 3)],
        visibility=[[1, 0], [0, 1], [1, 1]],
    )
    p = ac.Problem(model)
    pol = SampledLookahead(2, 8, "ig", seed=3)
    probs = np.array([[0.5, 0.3, 0.2], [0.1, 0.1, 0.8]])
    bel = ac.Belief.from_probs(probs)
    ctx = _ctx(np.ones((2, 3), dtype=bool))
    first = pol.select_batch(p, bel, ctx)
    assert first.shape == (2,) and np.all((first >= 0) & (first < 3))
    np.testing.assert_array_equal(pol.select_batch(p, bel, ctx), first)  # seeded: repeatable


def test_racing_converges_to_exact_when_its_cap_reaches_every_outcome() -> None:
    # o = 40 outcomes, 4 first draws, cap 64 >= o: what stays in the race ends enumerated
    p, bel, avail = _setting(11, n=6, m=8, o=40, batch=60)
    exact_q = Lookahead(2, "ig")._q(p, bel.probs, avail, 2)
    exact = Lookahead(2, "ig").select_batch(p, bel, _ctx(avail))
    # a race that eliminates nobody draws everyone up to the cap: exact values everywhere
    wide = SampledLookahead(2, 4, "ig", max_samples=64, z=1e6)
    np.testing.assert_allclose(wide._q_racing(p, bel.probs, avail), exact_q, atol=1e-12)
    np.testing.assert_array_equal(wide.select_batch(p, bel, _ctx(avail)), exact)
    # with the default intervals it agrees far more often than its first round alone
    plain = SampledLookahead(2, 4, "ig").select_batch(p, bel, _ctx(avail))
    racing = SampledLookahead(2, 4, "ig", max_samples=64).select_batch(p, bel, _ctx(avail))
    assert (racing == exact).mean() >= 0.95 > (plain == exact).mean()


def test_racing_samples_more_only_where_intervals_overlap() -> None:
    p, bel, avail = _setting(12, n=6, m=8, o=40, batch=60)
    pol = SampledLookahead(2, 4, "ig", max_samples=64)
    seen: list[tuple[int, int]] = []
    orig = pol._q

    def spy(*args, **kw):  # record each round's draws and racing pairs
        if kw.get("first") is not None:
            seen.append((kw["n_samples"], int(kw["first"].sum())))
        return orig(*args, **kw)

    pol._q = spy  # type: ignore[method-assign]
    pol._q_racing(p, bel.probs, avail)
    draws = [c for c, _ in seen]
    pairs = [k for _, k in seen]
    assert draws == [4, 8, 16, 32, 64][: len(draws)] and len(draws) >= 2
    assert pairs[0] == int(avail.sum()) and all(b <= a for a, b in itertools.pairwise(pairs))
    assert pairs[-1] < pairs[0]


def test_racing_batched_equals_row_by_row() -> None:
    p, bel, avail = _setting(13, n=6, m=8, o=40, batch=12)
    pol = ac.policies.make("lookahead-2-s4-max32", objective="ig")
    ctx = _ctx(avail)
    batch = pol.select_batch(p, bel, ctx)
    rows = [int(pol.select_batch(p, bel[i : i + 1], ctx.row(i))[0]) for i in range(12)]
    assert batch.tolist() == rows
    np.testing.assert_array_equal(pol.select_batch(p, bel, ctx), batch)  # deterministic


def test_registry_names_build_sampled_and_racing_policies() -> None:
    pol = ac.policies.make("lookahead-3-s8", objective="ig")
    assert isinstance(pol, SampledLookahead) and (pol.depth, pol.n_samples) == (3, 8)
    assert pol.max_samples is None and pol.name == "lookahead-3-s8"
    racing = ac.policies.make("lookahead-2-s16-max128")
    assert (racing.max_samples, racing.name) == (128, "lookahead-2-s16-max128")
    assert "lookahead-<depth>-s<samples>" in ac.policies.available()
    with pytest.raises(ac.InvalidArgument, match="did you mean 'lookahead-2-s16'"):
        ac.policies.make("lookahead-2-s16x")
    with pytest.raises(ac.InvalidArgument, match="lookahead-2-s16-max8"):
        ac.policies.make("lookahead-2-s16-max8", foo=1)


def test_bad_arguments() -> None:
    with pytest.raises(ac.InvalidArgument, match="max_samples"):
        SampledLookahead(2, 16, max_samples=8)
    with pytest.raises(ac.InvalidArgument, match="max_samples"):
        SampledLookahead(2, None, max_samples=8)
    with pytest.raises(ac.InvalidArgument, match="z = -1"):
        SampledLookahead(2, 4, z=-1.0)
    with pytest.raises(ac.InvalidArgument, match="n_samples"):
        SampledLookahead(2, 0)
    with pytest.raises(ac.InvalidArgument, match="objective"):
        SampledLookahead(2, 4, "nope")
    with pytest.raises(ac.InvalidArgument, match="depth"):
        SampledLookahead(0)
