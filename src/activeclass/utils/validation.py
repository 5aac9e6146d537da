"""Argument checks for code that extends activeclass: the checks behind the library's messages.

An observation model, a policy or a problem generator of your own validates its arguments
with the same functions the library uses, so its errors read like the library's: the array
checks raise :class:`activeclass.InvalidProblem` (data the model cannot take) and
``check_int``/``root_seed`` :class:`activeclass.InvalidArgument` (an option; the parent of
``InvalidProblem``), naming the argument, the first offending index and its value, and refusing
what a silent cast would corrupt (complex, masked and object arrays, strings, bools as
indices)::

    from activeclass.utils.validation import as_float_array, check_finite, check_nonnegative

    def __init__(self, quality):
        q = as_float_array("quality", quality, ndim=1)
        check_finite("quality", q)      # quality[3] = nan: entries must be finite
        check_nonnegative("quality", q)

The gallery example :ref:`sphx_glr_auto_examples_plot_14_validated_model.py` builds a model
with them and runs the conformance checker on it.
"""

from __future__ import annotations

from activeclass._validation import (
    as_float_array,
    as_index_array,
    check_finite,
    check_int,
    check_names,
    check_nonnegative,
    format_index,
    root_seed,
)

__all__ = [
    "as_float_array",
    "as_index_array",
    "check_finite",
    "check_int",
    "check_names",
    "check_nonnegative",
    "format_index",
    "root_seed",
]
