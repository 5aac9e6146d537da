"""report.md cells."""

from __future__ import annotations

from activeclass.experiments.multiview import report


def _paired(diff: float, se: float) -> dict:
    return {
        "paired_differences": [
            {"policy": "ig-adaptive", "n_views": 2, "accuracy": 0.9, "accuracy_baseline": 0.9 - diff,
             "difference": diff, "se": se, "z": diff / se if se else None}
        ],
        "multiple_comparisons": {"n_comparisons": 1, "bonferroni_z": 1.96, "surviving": []},
        "dataset": {"n_test_sequences": 3},
    }  # fmt: skip


def test_a_paired_cell_of_identical_decisions_says_so() -> None:
    same = "\n".join(report._paired_table(_paired(0.0, 0.0)))
    assert "| identical | 0 | n/a |" in same and "+0.000" not in same
    differ = "\n".join(report._paired_table(_paired(0.05, 0.02)))
    assert "| +0.050 | 0.020 | 2.50 |" in differ
    assert report._diff_cell(0.0, 0.0) == "identical"
    assert report._diff_cell(-0.25, 0.1) == "-0.250 (s.e. 0.100)"


def test_a_failed_planner_check_is_said_at_the_top() -> None:
    assert report._trust_sentence({"planner_trusted": [True, True]}) == ""
    assert report._trust_sentence({"planner_trusted": [None]}) == ""  # --model given
    assert report._trust_sentence({}) == ""  # a summary from before the flag
    every = report._trust_sentence({"planner_trusted": [False]})
    assert "planner check failed in every replicate" in every and "at random" in every
    assert "replicate(s) [1]" in report._trust_sentence({"planner_trusted": [True, False]})
