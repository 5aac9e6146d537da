"""The shared report helpers: curves from an evaluation table and summary.json."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import activeclass as ac
from activeclass.report import (
    curves_from_frame,
    find_curve,
    to_jsonable,
    views_to_reach,
    write_summary,
)


def _table() -> pd.DataFrame:
    # policy a: 3 episodes x steps 0..2; policy b: 2 episodes, episode 1 stops after 1 view
    rows = []
    a = {0: [0, 1, 1], 1: [0, 0, 1], 2: [1, 1, 1]}
    for ep, vals in a.items():
        rows += [("a", ep, t, bool(v), 0.1 * t + ep) for t, v in enumerate(vals)]
    rows += [("b", 0, 0, False, 5.0), ("b", 0, 1, True, 3.0), ("b", 0, 2, True, 1.0)]
    rows += [("b", 1, 0, False, 4.0), ("b", 1, 1, True, 2.0)]
    return pd.DataFrame(rows, columns=["policy", "episode", "step", "correct", "expected_loss"])


def test_curves_match_hand_computed_mean_and_sd() -> None:
    curves = curves_from_frame(_table(), "correct", experiment="toy", label="accuracy")
    a = find_curve(curves, policy="a")
    assert a["experiment"] == "toy" and a["metric"] == "accuracy" and a["test_object"] is None
    assert a["n_views"] == [0, 1, 2]
    # step 0: values (0, 0, 1): mean 1/3, sample sd sqrt(((1/3)^2*2 + (2/3)^2) / 2) = sqrt(1/3)
    # step 1: (1, 0, 1): mean 2/3, sd sqrt(1/3); step 2: (1, 1, 1): mean 1, sd 0
    np.testing.assert_allclose(a["mean"], [1 / 3, 2 / 3, 1.0])
    np.testing.assert_allclose(a["sd"], [math.sqrt(1 / 3), math.sqrt(1 / 3), 0.0])
    assert a["n_episodes"] == [3, 3, 3]
    assert [c["policy"] for c in curves] == ["a", "b"]


def test_carry_forward_keeps_the_last_value_of_stopped_episodes() -> None:
    df = _table()
    b = find_curve(curves_from_frame(df, "expected_loss", experiment="x"), policy="b")
    # step 2: episode 0 has 1.0, episode 1 stopped at 2.0 -> mean 1.5, sd sqrt(0.5)
    np.testing.assert_allclose(b["mean"], [4.5, 2.5, 1.5])
    np.testing.assert_allclose(b["sd"][2], math.sqrt(0.5))
    assert b["n_episodes"] == [2, 2, 2]
    nb = find_curve(
        curves_from_frame(df, "expected_loss", experiment="x", carry_forward=False), policy="b"
    )
    np.testing.assert_allclose(nb["mean"], [4.5, 2.5, 1.0])
    assert nb["n_episodes"] == [2, 2, 1]
    assert nb["sd"][2] == 0.0  # a single episode


def test_steps_filter_and_population_sd() -> None:
    a = find_curve(
        curves_from_frame(_table(), "correct", experiment="x", steps=[1, 2], ddof=0), policy="a"
    )
    assert a["n_views"] == [1, 2]
    np.testing.assert_allclose(a["sd"], [math.sqrt(2 / 9), 0.0])


def test_curves_of_a_real_evaluation_agree_with_the_table() -> None:
    p = ac.Problem([[[0.9, 0.2], [0.1, 0.8]], [[0.6, 0.5], [0.4, 0.5]]])
    df = ac.evaluate(p, ["ig-adaptive", "random"], max_views=2, n_episodes=30, rng=3)
    curves = curves_from_frame(df, "correct", experiment="e", test_object="obj")
    for c in curves:
        g = df[df.policy == c["policy"]]
        for k, n in enumerate(c["n_views"]):
            vals = g[g.step == n]["correct"].astype(float)
            assert c["mean"][k] == pytest.approx(vals.mean())
            assert c["sd"][k] == pytest.approx(vals.std(ddof=1))
        assert c["test_object"] == "obj"
    assert find_curve(curves, policy="random")["n_episodes"][0] == 100  # 100 random orderings


def test_missing_column_and_ambiguous_curve() -> None:
    with pytest.raises(ac.InvalidProblem, match="df: no column 'nope'"):
        curves_from_frame(_table(), "nope", experiment="x")
    curves = curves_from_frame(_table(), "correct", experiment="x")
    with pytest.raises(ac.InvalidProblem, match="2 curves match"):
        find_curve(curves, experiment="x")


def test_views_to_reach() -> None:
    c = {"n_views": [0, 1, 2, 3], "mean": [0.3, 0.6, 0.9, 0.95]}
    assert views_to_reach(c, 0.6) == 1
    assert views_to_reach(c, 0.91) == 3
    assert views_to_reach(c, 0.99) is None
    loss = {"n_views": [1, 2, 3], "mean": [0.5, 0.2, 0.1]}
    assert views_to_reach(loss, 0.2, decreasing=True) == 2
    assert views_to_reach(loss, 0.05, decreasing=True) is None
    with pytest.raises(ac.InvalidProblem, match="n_views has 2 points but mean has 3"):
        views_to_reach({"n_views": [0, 1], "mean": [0.1, 0.2, 0.3]}, 0.1)


def test_write_summary_is_strict_json_with_provenance(tmp_path: Path) -> None:
    curves = curves_from_frame(_table(), "correct", experiment="x")
    path = write_summary(
        tmp_path / "sub" / "summary.json",
        curves,
        {"best": np.float64(0.5), "bad": float("nan"), "n": np.int64(3)},
        seed=7,
        command=["activeclass", "evaluate", "p.yaml"],
        config={"views": (1, 2), "where": tmp_path},
    )
    doc = json.loads(path.read_text())  # strict: NaN became null
    assert doc["curves"] == json.loads(json.dumps(curves))
    assert doc["headline"] == {"best": 0.5, "bad": None, "n": 3}
    assert doc["seed"] == 7
    assert doc["command"] == "activeclass evaluate p.yaml"
    assert doc["versions"]["activeclass"] == ac.__version__
    assert {"python", "numpy", "pandas"} <= set(doc["versions"])
    assert doc["config"] == {"views": [1, 2], "where": str(tmp_path)}
    assert not list(tmp_path.glob("sub/.*tmp"))  # written atomically, no leftovers
    with pytest.raises(ac.InvalidProblem, match="extra key 'versions' clashes"):
        write_summary(tmp_path / "s.json", curves, {}, versions={})


def test_to_jsonable_rejects_unknown_objects() -> None:
    assert to_jsonable({"a": np.array([1.0, np.inf])}) == {"a": [1.0, None]}
    with pytest.raises(ac.InvalidProblem, match="cannot write object"):
        to_jsonable({"a": object()})


def test_fmt_is_the_one_number_formatter() -> None:
    from activeclass.report import fmt

    assert [fmt(None), fmt(True), fmt(False), fmt(float("nan")), fmt("x")] == [
        "n/a", "yes", "no", "nan", "x"
    ]  # fmt: skip
    assert [fmt(3), fmt(3.0), fmt(np.int64(3)), fmt(0.123456), fmt(-2, signed=True)] == [
        "3", "3", "3", "0.1235", "-2"
    ]  # fmt: skip
    assert fmt(0.3512, pct=True, signed=True) == "+35%"
    assert fmt(-0.0456, pct=True, signed=True, digits=1) == "-4.6%"
    assert fmt(0.5, digits=3) == "0.500" and fmt(0.0123, signed=True, digits=3) == "+0.012"
    assert fmt(np.float64(1.23456e-5)) == "1.235e-05"


def test_write_evaluation_writes_table_figures_and_summary(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from activeclass.report import write_evaluation

    p = ac.Problem([[[0.9, 0.2], [0.1, 0.8]], [[0.6, 0.5], [0.4, 0.5]]])
    df = ac.evaluate(p, ["random", "ig-adaptive"], max_views=2, n_episodes=2, rng=1)
    rep = write_evaluation(df, tmp_path / "o", experiment="toy", metrics=["correct"], seed=3,
                           n_episodes=2)  # fmt: skip
    assert [f.name for f in rep.files] == ["results.csv", "accuracy.png", "accuracy.svg",
                                           "summary.json"]  # fmt: skip
    doc = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert doc["headline"] == rep.headline and doc["seed"] == 3 and doc["n_episodes"] == 2
    assert doc["files"] == ["results.csv", "accuracy.png", "accuracy.svg"]
    for pol, h in rep.headline.items():
        c = find_curve(doc["curves"], policy=pol, metric="accuracy")
        assert h["final_accuracy"] == c["mean"][-1]
        assert h["views_to_accuracy_0.9"] == views_to_reach(c, 0.9)
    with pytest.raises(ac.InvalidProblem, match="metrics: no column 'nope'"):
        write_evaluation(df, tmp_path / "p", experiment="toy", metrics=["nope"])


def test_wide_table_is_the_pivot_to_the_bit() -> None:
    from activeclass._curves import _wide

    rng = np.random.default_rng(0)
    rows = [(ep, t, rng.random()) for ep in (3, 0, 7) for t in range(int(rng.integers(2, 5)))]
    g = pd.DataFrame(rows, columns=["episode", "step", "_v"])
    pivot = g.pivot_table(index="episode", columns="step", values="_v", aggfunc="last")
    pd.testing.assert_frame_equal(_wide(g), pivot)
    dup = pd.concat([g, g.assign(_v=g["_v"] + 1)])  # repeated pairs: the pivot itself ("last")
    pd.testing.assert_frame_equal(
        _wide(dup), dup.pivot_table(index="episode", columns="step", values="_v", aggfunc="last")
    )
