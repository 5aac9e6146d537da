"""The bench suite's references and smoke runs (timings themselves are never asserted)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import activeclass as ac
from activeclass.bench import suite


def _problem(n=7, m=12, o=3, seed=0):
    return suite._random_problem(n, m, o, seed=seed)


def test_naive_and_pure_python_references_equal_ours():
    p = _problem()
    b = np.random.default_rng(1).dirichlet(np.ones(7))
    ours = ac.information_gain(p, b)
    np.testing.assert_allclose(suite.naive_information_gain(p.likelihood, b), ours, atol=1e-12)
    py = suite.pure_python_information_gain(p.likelihood.tolist(), b.tolist())
    np.testing.assert_allclose(py, ours, atol=1e-12)


def test_lazy_row_checks_identical_orders_and_counts_evaluations(monkeypatch):
    original = suite._random_problem
    monkeypatch.setattr(suite, "_random_problem", lambda n, m, o, seed=0: original(10, 60, 2, seed))
    res = suite.row_lazy(quick=True)
    assert res["plain_evaluations"] > res["lazy_evaluations"] > 0
    assert res["lazy_evaluations_ratio"] == res["plain_evaluations"] / res["lazy_evaluations"]


def test_run_suite_reports_targets_and_formats_a_table():
    res = suite.run_suite(quick=True, rows=["lazy"])
    assert res["targets"]["lazy_evaluations_ratio"]["target"] == ">= 5"
    assert isinstance(res["targets"]["lazy_evaluations_ratio"]["met"], bool)
    table = suite.format_table(res)
    assert "`lazy_evaluations_ratio`" in table and "Machine:" in table
    with pytest.raises(ac.InvalidProblem, match="unknown"):
        suite.run_suite(quick=True, rows=["nope"])


def test_pomdp_comparison_runs_on_a_tiny_setting():
    pytest.importorskip("pomdp_py")
    from activeclass.bench.pomdp_compare import compare, wilson_interval

    r = compare(_problem(3, 5, 2), 2, n_episodes=3, num_sims=50, seed=1)
    assert 0 <= r.pouct_correct <= 3 and 0 <= r.ours_correct <= 3
    assert r.pouct_s_per_decision > 0 and r.ours_s_per_decision > 0
    assert 0 <= r.p_ours_worse <= 1
    lo, hi = wilson_interval(8, 10)
    assert lo < 0.8 < hi  # Wilson interval of 8/10 is (0.490, 0.943)
    assert lo == pytest.approx(0.4902, abs=1e-3) and hi == pytest.approx(0.9433, abs=1e-3)


def test_cli_bench_writes_json(tmp_path):
    from activeclass.cli import main

    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--rows", "lazy", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["quick"] is True and "lazy_evaluations_ratio" in data


@pytest.mark.parametrize(
    ("target", "reason"),
    [
        (".", "is a directory, expected a file name"),
        ("nowhere/b.json", "no folder .* to write into"),
    ],
)
def test_cli_bench_checks_its_json_path_before_running(
    tmp_path, monkeypatch, capsys, target, reason
):
    from activeclass.cli import main

    ran = []
    monkeypatch.setattr(suite, "run_suite", lambda *a, **k: ran.append(1) or {})
    assert main(["bench", "--quick", "--rows", "lazy", "--json", str(tmp_path / target)]) == 2
    assert not ran  # refused before any row ran
    assert re.search(rf"activeclass: error: --json '.*': {reason}", capsys.readouterr().err)


def test_bench_help_lists_every_row():
    from activeclass.bench import cli as bench_cli
    from activeclass.bench.suite import ROWS

    assert tuple(ROWS) == bench_cli.ROW_NAMES  # --help lists each row, in the suite's order
