"""The model checks behind the polyhedra predicted-vs-measured curves (issue 23 item 7)."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass as ac
from activeclass.experiments.polyhedra.checks import (
    adaptivity_gap,
    calibration,
    dependence,
    shift,
)
from activeclass.experiments.polyhedra.correspondence import (
    CorrespondenceTable,
    choose_alpha,
    fit_observation_model,
    loo_log_likelihood,
    outcomes,
)

CLASSES = ("cube", "tetrahedron", "octahedron")


def _table(obs: np.ndarray) -> CorrespondenceTable:
    """A table whose outcomes are ``obs`` (N, M, R): one correspondence with the outcome's
    template, none for outcome N."""
    n = obs.shape[0]
    counts = (obs[..., None] == np.arange(n)).astype(np.int64)
    return CorrespondenceTable(CLASSES[:n], counts, np.zeros(counts.shape), np.ones(obs.shape, int))


def _sample(p_correct: float, shape: tuple[int, int, int], seed: int) -> np.ndarray:
    """Outcomes naming the true class with ``p_correct``, else uniform over the others."""
    rng = np.random.default_rng(seed)
    n = shape[0]
    truth = np.arange(n)[:, None, None]
    other = (truth + rng.integers(1, n + 1, size=shape)) % (n + 1)
    return np.where(rng.random(shape) < p_correct, truth, other)


def test_the_table_helper_gives_the_outcomes_back() -> None:
    obs = _sample(0.6, (3, 4, 5), 0)
    np.testing.assert_array_equal(outcomes(_table(obs).counts, _table(obs).margin), obs)


def test_leave_one_out_likelihood_by_hand_and_its_choice() -> None:
    obs = _sample(0.7, (3, 4, 6), 1)
    table = _table(obs)
    conf = fit_observation_model(table).confusion_counts
    alphas = [0.01, 0.5, 3.0]
    got = loo_log_likelihood(conf, alphas)
    n_out = conf.shape[1]
    for a, g in zip(alphas, got, strict=True):  # one render left out at a time
        ll = []
        for h in range(3):
            for m in range(4):
                for r in range(6):
                    rest = np.delete(obs[h, m], r)
                    c = (rest == obs[h, m, r]).sum()
                    ll.append(np.log((c + a) / (rest.size + a * n_out)))
        assert g == pytest.approx(np.mean(ll))
    best = choose_alpha(table, grid=alphas)
    assert best == alphas[int(np.argmax(got))]
    assert fit_observation_model(table, alpha="cv").alpha > 0
    with pytest.raises(ac.InvalidProblem, match="alpha"):
        fit_observation_model(table, alpha="loo")
    with pytest.raises(ac.InvalidProblem, match="2 renders"):
        loo_log_likelihood(fit_observation_model(_table(obs[:, :, :1])).confusion_counts, [1.0])


def test_dependence_finds_copied_views_and_not_independent_ones() -> None:
    rng = np.random.default_rng(2)
    indep = dependence(_table(_sample(0.5, (3, 4, 40), 3)), n_permutations=9, rng=rng)
    copies = _sample(0.5, (3, 1, 40), 4).repeat(4, axis=1)  # every view the same outcome
    dep = dependence(_table(copies), n_permutations=9, rng=rng)
    assert dep["p_value"] == pytest.approx(0.1) and dep["z"] > 10
    assert dep["mean_pair_cmi_nats"] > 0.5
    # independent views: the statistic is its null's (the estimator's small-sample bias)
    assert abs(indep["mean_pair_cmi_nats"] - indep["null_mean"]) < 3 * indep["null_sd"]
    assert indep["p_value"] > 0.1 and indep["n_instances"] == 120


def test_calibration_and_shift_see_a_changed_cell() -> None:
    train = _table(_sample(0.7, (3, 4, 60), 5))
    same = _table(_sample(0.7, (3, 4, 60), 6))
    fit = fit_observation_model(train, alpha=0.5)
    good, bad = calibration(fit, same), calibration(fit, _table(_sample(0.3, (3, 4, 60), 6)))
    assert good["expected_calibration_error"] < 0.03 < bad["expected_calibration_error"]
    assert good["modal_frequency"] == pytest.approx(good["modal_forecast"], abs=0.05)
    assert bad["test_log_loss_nats"] > good["test_log_loss_nats"]
    moved = _sample(0.7, (3, 4, 60), 6)
    moved[1, 2] = 3  # class 1 at view 2 now always shows "none"
    rng = np.random.default_rng(0)
    sh = shift(train, _table(moved), rng=rng, n_permutations=99)
    assert sh["cells"][0]["view"] == 2 and sh["cells"][0]["class"] == CLASSES[1]
    assert shift(train, same, rng=rng, n_permutations=99)["n_below_level"] <= 2


def test_adaptivity_gap_is_the_models_own_when_the_test_world_is_the_model() -> None:
    from activeclass.theory.tree import evaluate_by_step

    test = _table(_sample(0.6, (3, 3, 30), 7))
    conf = fit_observation_model(test).confusion_counts
    problem = ac.Problem(conf / conf.sum(axis=1, keepdims=True), hypotheses=list(CLASSES))
    gap = adaptivity_gap(problem, test, ["cube"], n_views=2)
    a = evaluate_by_step(problem, "ig-adaptive", max_views=2, ties="split").correct
    b = evaluate_by_step(problem, "ig-nonadaptive", max_views=2, ties="split").correct
    np.testing.assert_allclose(gap["cube"]["predicted"], (a - b)[1:, 0], atol=1e-12)
    np.testing.assert_allclose(gap["all classes"]["test_world"], gap["all classes"]["predicted"])
    assert gap["all classes"]["n_instances"] == 90 and gap["n_views"] == [1, 2]
    assert len(gap["cube"]["measured"]) == len(gap["cube"]["measured_se"]) == 2
