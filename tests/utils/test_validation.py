"""The argument checkers: public as ``activeclass.utils.validation``, implemented (with the
size limits) in ``activeclass._validation``."""

from __future__ import annotations

import numpy as np
import pytest

import activeclass._validation
import activeclass.utils.validation
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.utils.validation import (
    as_float_array,
    as_index_array,
    check_finite,
    check_names,
    check_nonnegative,
    format_index,
)


def test_the_public_checks_are_the_implementation() -> None:
    public = activeclass.utils.validation
    assert public.__all__
    for name in public.__all__:
        assert getattr(public, name) is getattr(activeclass._validation, name), name


def test_format_index() -> None:
    assert format_index((3, 1)) == "[3, 1]"
    assert format_index(3) == "[3]"
    assert format_index((np.int64(2),)) == "[2]"


def test_as_float_array() -> None:
    out = as_float_array("x", [1, 2, 3], ndim=1)
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, [1.0, 2.0, 3.0])
    assert as_float_array("x", [[1.0]], ndim=(1, 2)).shape == (1, 1)
    assert as_float_array("x", 5.0).shape == ()
    with pytest.raises(InvalidProblem, match=r"x: expected a 1-D array, got shape \(1, 1\)"):
        as_float_array("x", [[1.0]], ndim=1)
    with pytest.raises(InvalidProblem, match=r"x: expected a 1-D or 2-D array, got shape \(\)"):
        as_float_array("x", 1.0, ndim=(1, 2))
    with pytest.raises(InvalidProblem, match="x: expected an array of numbers, got 'abc'"):
        as_float_array("x", "abc")
    with pytest.raises(InvalidProblem, match="x: expected an array of numbers"):
        as_float_array("x", [[1.0, 2.0], [3.0]])  # ragged


def test_check_finite_names_the_first_bad_entry() -> None:
    check_finite("x", np.zeros((2, 2)))
    arr = np.zeros((2, 3))
    arr[1, 2] = np.inf
    arr[1, 0] = -np.inf
    with pytest.raises(InvalidProblem, match=r"x\[1, 0\] = -inf: entries must be finite"):
        check_finite("x", arr)


def test_check_nonnegative() -> None:
    check_nonnegative("x", np.array([0.0, 1.0]))
    with pytest.raises(InvalidProblem, match=r"y\[2\] = -1e-300: entries must be >= 0"):
        check_nonnegative("y", np.array([0.0, 1.0, -1e-300]))


def test_as_index_array_accepts_integers_and_integral_floats() -> None:
    assert as_index_array("v", 2, 3, what="view") == 2
    assert as_index_array("v", 2.0, 3, what="view").dtype == np.intp
    np.testing.assert_array_equal(as_index_array("v", [0, 2, 1], 3, what="view"), [0, 2, 1])
    np.testing.assert_array_equal(as_index_array("v", np.array([1.0, 0.0]), 3, what="view"), [1, 0])
    assert as_index_array("v", [], 3, what="view").size == 0


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (3, r"v = 3: view index out of range \(there are 3 views, valid indices 0..2\)"),
        (-1, r"v = -1: view index out of range"),
        ([0, 5, 9], r"v\[1\] = 5: view index out of range"),
        ([[0, 1], [2, -2]], r"v\[1, 1\] = -2: view index out of range"),
        (1.5, "v: expected integer view indices, got 1.5"),
        (np.nan, "v: expected integer view indices, got nan"),
        ([0.0, np.inf], r"v: expected integer view indices, got \[0.0, inf\]"),
        (True, "v: expected integer view indices, got True"),
        (np.array([True, False]), "v: expected integer view indices"),
        ("1", "v: expected integer view indices, got '1'"),
        (None, "v: expected integer view indices, got None"),
    ],
)
def test_as_index_array_rejects(value: object, message: str) -> None:
    with pytest.raises(InvalidProblem, match=message):
        as_index_array("v", value, 3, what="view")


def test_check_names() -> None:
    assert check_names("h", None, 3, "h") == ("h0", "h1", "h2")
    assert check_names("h", ["a", "b"], 2, "h") == ("a", "b")
    assert check_names("h", ("a",), 1, "h") == ("a",)
    with pytest.raises(InvalidProblem, match="h: expected 2 names, got 3"):
        check_names("h", ["a", "b", "c"], 2, "h")
    with pytest.raises(InvalidProblem, match="h: duplicate name 'b'"):
        check_names("h", ["b", "a", "b"], 3, "h")
    with pytest.raises(InvalidProblem, match=r"h\[0\] = None: names must be non-empty strings"):
        check_names("h", [None, "a"], 2, "h")
    with pytest.raises(InvalidProblem, match="h: expected a sequence of 2 names, got the string"):
        check_names("h", "ab", 2, "h")


def test_check_int_accepts_integers_at_or_above_the_minimum_only():
    from activeclass._validation import check_int

    assert check_int("k", np.int64(3), minimum=1) == 3
    for bad in (0, -1, 1.5, "2", True, None):
        with pytest.raises(InvalidArgument, match=r"k = .*: expected an integer >= 1"):
            check_int("k", bad, minimum=1)
