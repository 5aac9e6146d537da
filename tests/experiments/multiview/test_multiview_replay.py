"""The replay: episodes of every policy on the same plan, stopped episodes carried forward,
the unknown-pose expansion."""

from __future__ import annotations

import numpy as np
import pandas as pd

import activeclass as ac
from activeclass.experiments.multiview.replay import _carry_forward, expand_unknown


class _StopAfterTwo(ac.policies.Policy):
    name = "stop-after-2"
    may_stop = True  # it stops after two views while views remain

    def select_batch(self, problem, belief, ctx):  # type: ignore[no-untyped-def]
        if ctx.step >= 2:
            return np.full(ctx.n_batch, -1, dtype=np.intp)
        return ac.policies.argmax_available(np.zeros(ctx.available.shape), ctx.available)


def test_stopped_episodes_keep_their_last_decision() -> None:
    tab = np.tile((np.eye(2) * 0.8 + 0.1)[None], (4, 1, 1))
    p = ac.Problem(tab)
    obs = np.array([[0, 1, 1, 1], [1, 1, 0, 0]])
    df = ac.evaluate(
        p,
        [_StopAfterTwo()],
        max_views=4,
        n_episodes=2,
        rng=0,
        hypotheses=[0, 1],
        observations=obs,
        random_orderings=1,
    )
    assert df["step"].max() == 2  # the harness records only the steps taken
    full = _carry_forward(df[df["step"] >= 1], 4)
    assert len(full) == 2 * 4
    last = full[full["step"] == 4].set_index("episode")
    two = full[full["step"] == 2].set_index("episode")
    assert (last["decision"] == two["decision"]).all() and (last["cost"] == two["cost"]).all()
    assert full["stopped"].tolist() == [False, False, True, True] * 2
    assert (full.loc[full["stopped"], "view"] == -1).all()


def test_unknown_pose_rows_start_at_every_view() -> None:
    obs = np.arange(2 * 3).reshape(2, 3)  # instance i sees obs[i, m] at absolute view m
    out = expand_unknown(obs)
    assert out.shape == (6, 3)
    # row i*M+s starts at view s and sees view (s + r) % M after rotation r
    assert out[1].tolist() == [1, 2, 0] and out[5].tolist() == [5, 3, 4]


def test_policies_replay_side_by_side_in_any_order_to_the_same_frames() -> None:
    """The policies run on the cores, the longest of an earlier replicate first: the frames,
    the log's timings and its skips come out in spec order, whatever order they ran in."""
    from activeclass.experiments.multiview.replay import RunLog, replay_policies
    from activeclass.policies.registry import spec

    rng = np.random.default_rng(0)
    lik = rng.dirichlet(np.ones(3), size=(4, 3)).transpose(0, 2, 1)  # (M, O, N)
    probs = [ac.Problem(lik) for _ in range(4)]
    obs = rng.integers(3, size=(5, 4))
    names = ["random", "ig-adaptive", "sweep", "lookahead-2"]
    specs = [spec(n) for n in names]

    def run(log: RunLog):  # type: ignore[no-untyped-def]
        return replay_policies(
            specs, probs, obs, np.arange(5) % 3, setting="known", n_episodes=12, n_views=3,
            seed=0, rng=np.random.default_rng(3), log=log,
        )  # fmt: skip

    first = RunLog()
    a = run(first)
    later = RunLog()  # an earlier replicate's seconds, longest last in spec order
    later.timings.update({n: [float(i)] for i, n in enumerate(names)})
    b = run(later)
    pd.testing.assert_frame_equal(a, b)
    assert list(dict.fromkeys(a["policy"])) == names
    assert list(later.timings)[: len(names)] == names
    assert [len(later.timings[n]) for n in names] == [2, 2, 2, 2]
