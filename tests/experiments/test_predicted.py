"""The model's predicted curves beside the measured ones (activeclass.experiments.predicted)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import activeclass as ac
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.experiments.predicted import (
    compare,
    markdown_table,
    measured_curves,
    plot_predicted_vs_measured,
    predict_curves,
    tie_split_accuracy,
)
from activeclass.theory import random_noisy_instance


def _problem(seed: int = 1) -> ac.Problem:
    return random_noisy_instance(3, 5, n_outcomes=3, rng=np.random.default_rng(seed))


def test_exact_prediction_agrees_with_simulating_the_model() -> None:
    p = _problem()
    exact = predict_curves(p, ["ig-adaptive"], experiment="t", max_views=4, test_objects={"a": 0})
    sim = predict_curves(
        p, ["ig-adaptive"], experiment="t", max_views=4, test_objects={"a": 0}, max_nodes=1,
        n_episodes=3000, rng=2,
    )  # fmt: skip
    (e,), (s,) = exact, sim
    assert e["method"] == ["exact"] * 5 and s["method"] == ["exact"] + ["simulated"] * 4
    assert e["metric"] == "predicted_accuracy" and e["se"] == [0.0] * 5
    z = (np.array(s["mean"]) - e["mean"])[1:] / np.array(s["se"])[1:]
    assert np.abs(z).max() < 4, z  # the simulation is of the same law
    assert 0 < s["se"][2] < 0.02


def test_random_is_simulated_and_a_mixture_is_the_weighted_mean() -> None:
    p = _problem()
    one = predict_curves(p, ["random"], experiment="t", max_views=2, test_objects={0: 0, 1: 1},
                         n_episodes=50)  # fmt: skip
    mix = predict_curves(p, ["random"], experiment="t", max_views=2,
                         test_objects={"m": [1.0, 1.0, 0.0]}, n_episodes=50)  # fmt: skip
    assert one[0]["method"] == ["simulated"] * 3
    np.testing.assert_allclose(mix[0]["mean"], (np.array(one[0]["mean"]) + one[1]["mean"]) / 2)


def test_world_replaces_the_models_outcome_law() -> None:
    from activeclass.theory.tree import evaluate_by_step

    p = _problem()
    w = _problem(7).likelihood
    rec = predict_curves(p, ["ig-nonadaptive"], experiment="t", max_views=3, world=w,
                         test_objects={"x": 2})[0]  # fmt: skip
    ref = evaluate_by_step(p, "ig-nonadaptive", max_views=3, world=w).correct[:, 2]
    np.testing.assert_allclose(rec["mean"], ref)


def test_measured_curves_cluster_by_instance_and_compare() -> None:
    p = _problem()
    rng = np.random.default_rng(0)
    truth = np.repeat([0, 1], 4)
    obs = rng.integers(3, size=(8, 5))
    df = ac.evaluate(p, ["random", "ig-adaptive"], max_views=3, hypotheses=truth,
                     observations=obs, random_orderings=40, rng=0)  # fmt: skip
    df["accuracy"] = tie_split_accuracy(p, df)
    meas = measured_curves(df, "accuracy", experiment="t", test_object="o", steps=[1, 2, 3])
    rnd = next(m for m in meas if m["policy"] == "random")
    assert rnd["n_instances"] == 8 and rnd["n_views"] == [1, 2, 3]
    # the clustered s.e. with 8 instances: the s.e. of the 8 instance means (C / (C - 1) factor)
    g = df[(df.policy == "random") & (df.step == 2)]
    per = g.groupby("instance")["accuracy"].mean().to_numpy()
    n_per = g.groupby("instance").size().to_numpy()
    assert (n_per == n_per[0]).all()
    assert rnd["se"][1] == pytest.approx(per.std(ddof=1) / np.sqrt(8))
    assert rnd["mean"][1] == pytest.approx(g["accuracy"].mean())
    pred = predict_curves(p, ["random", "ig-adaptive"], experiment="t", max_views=3,
                          test_objects={"o": [1, 1, 0]}, n_episodes=20)  # fmt: skip
    rows = compare(pred, meas)
    assert [r["policy"] for r in rows] == ["random", "ig-adaptive"]
    r = rows[1]
    assert r["n_views"] == [1, 2, 3]
    np.testing.assert_allclose(r["difference"], np.subtract(r["measured"], r["predicted"]))
    table = markdown_table(rows, steps=(1, 3, 9))
    assert len(table) == 4 and table[-1].endswith("n/a |")


def test_tie_split_accuracy_counts_a_tie_as_a_fraction() -> None:
    lik = np.array([[[0.5, 0.5, 0.9], [0.5, 0.5, 0.1]]])  # the outcome never tells h0 from h1
    p = ac.Problem(lik)
    df = ac.evaluate(p, ["ig-adaptive"], max_views=1, hypotheses=[0, 1],
                     observations=[[0], [0]], rng=0)  # fmt: skip
    acc = tie_split_accuracy(p, df)
    # prior: a three-way tie; after outcome 0 (likelihoods 0.5, 0.5, 0.9): h2 alone
    np.testing.assert_allclose(acc, [1 / 3, 0.0, 1 / 3, 0.0])
    with pytest.raises(InvalidProblem, match="ungrouped"):
        tie_split_accuracy(ac.Problem(lik, classes=[0, 0, 1]), df)


def test_plot_and_bad_arguments(tmp_path: Path) -> None:
    p = _problem()
    pred = predict_curves(p, ["random", "ig-adaptive"], experiment="t", max_views=2,
                          test_objects={"o": 0}, n_episodes=10)  # fmt: skip
    out = plot_predicted_vs_measured(pred, [], tmp_path / "f.png", max_views=2)
    assert out.stat().st_size > 1000
    with pytest.raises(InvalidArgument, match="predicted_loss"):
        plot_predicted_vs_measured(pred, [], tmp_path / "g.png", metric="loss")
    with pytest.raises(InvalidArgument, match="quantities"):
        predict_curves(p, ["random"], experiment="t", max_views=2, quantities=["speed"])
    with pytest.raises(InvalidArgument, match="max_views"):
        predict_curves(p, ["random"], experiment="t", max_views=-1)
    with pytest.raises(InvalidArgument, match=r"test_objects\['x'\]"):
        predict_curves(p, ["random"], experiment="t", max_views=1, test_objects={"x": 5})
    with pytest.raises(InvalidArgument, match=r"metrics\['m'\]"):
        predict_curves(p, ["random"], experiment="t", max_views=1, metrics={"m": np.ones(3)})
