"""The compiled-IG bench rows: smoke runs on tiny grids (timings themselves are never asserted)."""

from __future__ import annotations

import pytest

from activeclass.bench import kernel, suite
from activeclass.bench.timing import paired_ratio


@pytest.fixture
def tiny_grids(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(kernel, "_QUICK_IG", [(5, 3, 2), (9, 2, 3)])
    monkeypatch.setattr(kernel, "_QUICK_BATCH", [(7, 3, 2)])
    monkeypatch.setattr(kernel, "_QUICK_DISPATCH", [(5, 3, 2)])
    monkeypatch.setattr(kernel, "_QUICK_BATCHES", (2, 32))
    monkeypatch.setattr(kernel, "_ROUND_SECONDS", 1e-4)  # a few calls per round


def test_paired_ratio_reports_the_median_and_spread_of_the_rounds() -> None:
    r = paired_ratio(lambda: sum(range(2000)), lambda: sum(range(1000)), repeats=5, rounds=3)
    assert r.rounds == 3 and r.low <= r.ratio <= r.high
    assert r.first_s > 0 and r.second_s > 0


def test_ig_vs_matvec_row_reports_every_size_and_the_worst(tiny_grids: None) -> None:
    res = kernel.row_ig_vs_matvec(quick=True)
    rows = res["ig_vs_matvec_rows"]
    assert [(r["N"], r["M"], r["O"]) for r in rows] == [(5, 3, 2), (9, 2, 3)]
    assert res["ig_vs_matvec"] == max(r["probs_vs_matvec"] for r in rows)
    assert res["ig_belief_vs_matvec"] == max(r["belief_vs_matvec"] for r in rows)
    assert res["ig_vs_log_matvec"] == max(r["probs_vs_log_matvec"] for r in rows)
    assert res["ig_belief_vs_exp_log_matvec"] == max(r["belief_vs_exp_log_matvec"] for r in rows)
    for r in rows:
        assert r["probs_vs_matvec_low"] <= r["probs_vs_matvec"] <= r["probs_vs_matvec_high"]
        assert r["met"] == (r["probs_vs_matvec"] <= kernel.IG_TARGET)


def test_batched_and_dispatch_rows_and_their_tables(tiny_grids: None) -> None:
    res = {**kernel.row_batched_vs_gemm(quick=True), **kernel.row_ig_dispatch(quick=True)}
    (row,) = res["batched_vs_gemm_rows"]
    assert row["B"] == 64 and res["batched_vs_gemm"] == row["belief_vs_gemm"]
    assert res["batched_vs_exp_gemm"] == row["belief_vs_exp_gemm"]
    assert res["batched_probs_vs_log_gemm"] == row["probs_vs_log_gemm"]
    if res.get("ig_dispatch_skipped") is None:
        batch = res["ig_dispatch_batch_rows"]
        assert [(r["B"], r["rule"]) for r in batch] == [(2, "kernel"), (32, "gemm")]
        assert all(r["regret"] >= 1.0 for r in batch)
        assert res["ig_dispatch_worst_regret"] == max(r["regret"] for r in batch)
    table = "\n".join(kernel.format_rows(res))
    assert "beliefs @ L.reshape(M*O, N).T" in table
    assert ("regret" in table) == (res.get("ig_dispatch_skipped") is None)


def test_the_suite_knows_the_rows_and_their_targets() -> None:
    for name in ("ig_vs_matvec", "batched_vs_gemm", "ig_dispatch"):
        assert name in suite.ROWS
    assert suite.TARGETS["ig_vs_matvec"] == ("<=", 1.1)
    assert suite.TARGETS["batched_vs_gemm"] == ("<=", 1.2)
    assert suite.TARGETS["ig_vs_log_matvec"] == ("<=", 1.1)
    assert suite.TARGETS["batched_vs_exp_gemm"] == ("<=", 1.2)
