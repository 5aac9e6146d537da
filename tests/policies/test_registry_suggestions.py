"""A "did you mean" for mistyped policy names (difflib over the registered names)."""

from __future__ import annotations

import pytest

import activeclass as ac


@pytest.mark.parametrize(
    ("typed", "meant"),
    [("ig-adaptve", "ig-adaptive"), ("ig_nonadaptive", "ig-nonadaptive"), ("randon", "random"),
     ("lookahed-2", "lookahead-2"), ("Expected-Loss", "expected-loss")],
)  # fmt: skip
def test_a_mistyped_policy_name_gets_the_closest_one(typed, meant):
    with pytest.raises(
        ac.InvalidArgument,
        match=rf"unknown policy '{typed}' \(did you mean '{meant}'\?\); available",
    ):
        ac.policies.make(typed)


def test_a_name_like_nothing_gets_only_the_list():
    with pytest.raises(ac.InvalidArgument, match=r"^unknown policy 'zzzzzz'; available: ") as e:
        ac.policies.make("zzzzzz")
    assert "did you mean" not in str(e.value)
