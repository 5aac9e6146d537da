"""The policy registry."""

from __future__ import annotations

import pytest

import activeclass as ac
from activeclass import policies


@pytest.mark.parametrize(
    ("name", "cls"),
    [
        ("random", policies.Random),
        ("fixed", policies.FixedOrder),
        ("ig-adaptive", policies.GreedyInformationGain),
        ("ig-nonadaptive", policies.GreedyInformationGain),
        ("expected-loss", policies.GreedyExpectedLoss),
        ("lookahead-3", policies.Lookahead),
        ("cost-aware", policies.CostAware),
        ("path-rh", policies.PathRecedingHorizon),
    ],
)
def test_make_by_name_keeps_the_name(name, cls):
    pol = policies.make(name)
    assert isinstance(pol, cls)
    assert pol.name == name


def test_make_passes_instances_through_and_kwargs_to_factories():
    pol = policies.Random()
    assert policies.make(pol) is pol
    assert policies.make("sorted", key=[1, 2]).name == "sorted"
    assert policies.make("path-rh", horizon_cost=7.0).horizon_cost == 7.0
    assert policies.make("ig-nonadaptive").adaptive is False


def test_unknown_names_and_bad_kwargs_are_clear_errors():
    with pytest.raises(ac.InvalidProblem, match=r"unknown policy 'nope'.*available"):
        policies.make("nope")
    with pytest.raises(ac.InvalidProblem, match="'random'"):
        policies.make("random", depth=3)
    with pytest.raises(ac.InvalidProblem, match="depth"):
        policies.make("lookahead-0")
    with pytest.raises(ac.InvalidProblem, match="already registered"):
        policies.register("random", policies.Random)


def test_register_a_new_policy():
    policies.register(
        "always-first", lambda: policies.FixedOrder(name="always-first"), overwrite=True
    )
    assert policies.make("always-first").name == "always-first"
    assert "always-first" in policies.available()
