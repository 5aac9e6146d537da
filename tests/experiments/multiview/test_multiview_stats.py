"""The protocol's statistics against hand computations and their slow references."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest
from scipy.special import logsumexp

from activeclass.experiments.multiview.replay import expand_unknown
from activeclass.experiments.multiview.stats import (
    hindsight_oracle,
    oracle_log_lik,
    paired_differences,
)


def test_paired_differences_against_a_hand_computation() -> None:
    # two replicates x 3 episodes at step 2; sequences s0, s1, s0 / s1, s1, s2
    rows = []
    correct = {"random": [0, 1, 0, 1, 0, 1], "ig": [1, 1, 1, 0, 1, 1]}
    seqs = ["s0", "s1", "s0", "s1", "s1", "s2"]
    for pol, cs in correct.items():
        for j, c in enumerate(cs):
            rows.append(
                {
                    "policy": pol,
                    "replicate": j // 3,
                    "episode": j % 3,
                    "step": 2,
                    "correct": bool(c),
                    "sequence": seqs[j],
                }
            )
    out = paired_differences(pd.DataFrame(rows), steps=(2,))
    assert len(out) == 1
    r = out[0]
    d = np.array([1, 0, 1, -1, 1, 0], dtype=float)
    assert r["difference"] == pytest.approx(d.mean())
    # cluster sums of deviations from the mean (1/3): s0 {1, 1}, s1 {0, -1, 1}, s2 {0}
    dev = d - d.mean()
    sums = np.array([dev[[0, 2]].sum(), dev[[1, 3, 4]].sum(), dev[[5]].sum()])
    assert r["se"] == pytest.approx(np.sqrt(3 / 2 * (sums**2).sum()) / 6)
    assert r["n_clusters"] == 3 and r["n_episodes"] == 6


def test_hindsight_oracle_on_a_tiny_case() -> None:
    # 2 episodes, 3 views, 2 classes; episode 0 is right only at view 2, episode 1 never
    ll = np.log(
        np.array(
            [
                [[0.2, 0.8], [0.3, 0.7], [0.9, 0.1]],
                [[0.9, 0.1], [0.8, 0.2], [0.6, 0.4]],
            ]
        )
    )
    acc = hindsight_oracle(ll, np.array([0, 1]), np.array([0, 1]), k_max=3)
    # k=1: episode 0 right with view 2; k=2: {1,2}: 0.3*0.9 vs 0.7*0.1 -> right; k=3 wrong
    assert acc == [0.5, 0.5, 0.0]


def test_hindsight_oracle_grouped_fast_path_equals_the_general_one() -> None:
    rng = np.random.default_rng(3)
    ll = rng.normal(size=(40, 5, 6)) * 2
    truth = rng.integers(3, size=40)
    grouped = np.repeat(np.arange(3), 2)
    perm = rng.permutation(6)  # the same hypotheses out of class order: the general path
    a = hindsight_oracle(ll, grouped, truth, k_max=3)
    b = hindsight_oracle(ll[:, :, perm], grouped[perm], truth, k_max=3)
    assert a == b and len(a) == 3


def _oracle_every_subset(ll, hyp_class, truth, k_max):
    """Every episode under every k-subset: the reference the pruned oracle must equal."""
    out = []
    for k in range(1, k_max + 1):
        hit = np.zeros(len(ll), dtype=bool)
        for combo in itertools.combinations(range(ll.shape[1]), k):
            s = ll[:, list(combo), :].sum(axis=1)
            per = np.stack([logsumexp(s[:, hyp_class == c], axis=1) for c in range(3)], axis=1)
            hit |= np.argmax(per, axis=1) == truth
        out.append(float(hit.mean()))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hindsight_oracle_skipping_decided_episodes_equals_every_subset(seed: int) -> None:
    rng = np.random.default_rng(seed)
    ll = rng.normal(size=(200, 6, 6)) * rng.choice([0.3, 3.0])
    ll[:20, 2] = 0.0  # a view with no information: exact ties between the classes
    truth = rng.integers(3, size=200)
    grouped = np.repeat(np.arange(3), 2)
    want = _oracle_every_subset(ll, grouped, truth, 4)
    assert hindsight_oracle(ll, grouped, truth, k_max=4) == want
    perm = rng.permutation(6)
    assert hindsight_oracle(ll[:, :, perm], grouped[perm], truth, k_max=4) == want
    assert all(0.0 < w < 1.0 for w in want)  # every k has decided and open episodes


def test_oracle_log_lik_of_unknown_pose_reads_the_rotated_views() -> None:
    rng = np.random.default_rng(0)
    n_test, m, c = 6, 3, 2
    test_ll = rng.normal(size=(n_test, m, c))
    rows = np.array([[0, 1, 2], [3, 4, 5]])  # two instances, one test image per view
    hyp = np.array([0, 1])
    ll, hc, truth = oracle_log_lik(test_ll, rows, hyp, c, "unknown")
    assert ll.shape == (2 * m, m, c * m) and hc.tolist() == [0, 0, 0, 1, 1, 1]
    assert truth.tolist() == [0, 0, 0, 1, 1, 1]
    seen = expand_unknown(rows)  # (I*M, M): the image after rotation r from start s
    for e in range(2 * m):
        for r in range(m):
            for cls in range(c):
                for s2 in range(m):  # hypothesis (class, start s2) reads view (s2 + r) % M
                    want = test_ll[seen[e, r], (s2 + r) % m, cls]
                    assert ll[e, r, cls * m + s2] == want
    known, hk, tk = oracle_log_lik(test_ll, rows, hyp, c, "known")
    assert known.shape == (2, m, c) and known[1, 2, 0] == test_ll[5, 2, 0]
    assert hk.tolist() == [0, 1] and tk.tolist() == [0, 1]


def test_stopping_cuts_each_episode_at_its_first_confident_view() -> None:
    from activeclass.experiments.multiview.stats import stopping

    # two policies, two episodes, three steps; random gets confident at 3 and never, ig at 1
    rows = []
    loss = {"random": [[0.5, 0.2, 0.04], [0.5, 0.3, 0.2]], "ig-adaptive": [[0.03, 0.01, 0.0],
            [0.4, 0.05, 0.01]]}  # fmt: skip
    right = {"random": [[0, 0, 1], [0, 1, 1]], "ig-adaptive": [[1, 1, 1], [0, 0, 1]]}
    for pol in loss:
        for e in range(2):
            for k in range(1, 4):
                rows.append((pol, 0, e, k, loss[pol][e][k - 1], bool(right[pol][e][k - 1]),
                             10.0 * k, f"s{e}"))  # fmt: skip
    df = pd.DataFrame(rows, columns=["policy", "replicate", "episode", "step", "expected_loss",
                                     "correct", "cost", "sequence"])  # fmt: skip
    out = stopping(df, 0.05)
    assert out["cap"] == 3 and out["threshold"] == 0.05
    by = {p["policy"]: p for p in out["policies"]}
    assert by["random"]["views"] == 3.0 and by["random"]["accuracy"] == 1.0  # 3 and the cap
    assert by["random"]["reached"] == 0.5 and by["random"]["views_difference"] is None
    assert by["ig-adaptive"]["views"] == 1.5 and by["ig-adaptive"]["accuracy"] == 0.5
    assert by["ig-adaptive"]["views_difference"] == -1.5
    assert by["ig-adaptive"]["rotation_difference"] == -15.0
    assert by["ig-adaptive"]["accuracy_difference"] == -0.5
