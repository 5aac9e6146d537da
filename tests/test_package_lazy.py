"""``import activeclass`` is lazy: names load on first use and behave as eager imports did."""

from __future__ import annotations

import subprocess
import sys

import pytest

import activeclass as ac


def test_every_public_name_resolves_to_its_module_object():
    from activeclass.objectives import information_gain
    from activeclass.problem import Problem

    for name in ac.__all__:
        assert getattr(ac, name) is not None, name
    assert ac.Problem is Problem and ac.information_gain is information_gain
    assert set(ac.__all__) <= set(dir(ac))
    namespace: dict = {}
    exec("from activeclass import *", namespace)
    assert namespace["Problem"] is Problem


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        ac.nope  # noqa: B018


def test_import_loads_no_numerical_library_until_a_name_is_used():
    code = (
        "import sys, activeclass\n"
        "print('numpy' in sys.modules)\n"
        "activeclass.Problem\n"
        "print('numpy' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]
