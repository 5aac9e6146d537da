"""Tests of the multiview_scale bench row's parts (activeclass.bench.multiview_scale), tiny."""

from __future__ import annotations

from activeclass.bench.multiview_scale import format_rows, run_scale, table_vs_products


def test_a_tiny_both_pose_run_reports_every_stage_of_each_setting(tmp_path) -> None:
    scale = run_scale(
        tmp_path,
        n_classes=3,
        n_views=8,
        replicates=1,
        episodes=4,
        candidates=("confusion",),
        policies=("random", "ig-adaptive"),
        train_spacing=90,
    )
    assert set(scale["settings"]) == {"known", "unknown"}
    assert scale["settings"]["known"]["n_hypotheses"] == 3
    assert scale["settings"]["unknown"]["n_hypotheses"] == 3 * 4
    for st in scale["settings"].values():
        assert {"fit confusion", "replay random", "replay ig-adaptive"} <= set(st["stages_s"])
        assert 0 <= sum(st["stages_s"].values()) <= st["total_s"] + 0.1
    assert len(scale["load_avg_before"]) == 3
    res = {"multiview_scale": scale, **table_vs_products(2, n_views=3, rounds=1)}
    assert res["multiview_products_max_abs_diff"] <= 1e-12
    lines = format_rows(res)
    assert sum("fit confusion" in line for line in lines) == 2
    assert any("**total**" in line for line in lines)
