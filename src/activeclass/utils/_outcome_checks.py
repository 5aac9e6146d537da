"""The check of a model's declared outcome space (``enumerable``, ``outcome_shape``, its table)."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import stats

from activeclass._deprecation import UNSET, renamed_seed
from activeclass.errors import Error, LimitExceeded
from activeclass.observation import ObservationModel, is_enumerable, outcome_shape, tabulate
from activeclass.utils._checks import fail, fmt_array
from activeclass.utils._model_inputs import (
    OBJECTIVE_TOL,
    _beliefs,
    _check_model,
    _standard_errors,
)

__all__ = ["check_model_outcome_space"]


def check_model_outcome_space(
    model: ObservationModel,
    *,
    rng: np.random.Generator | int = 0,
    atol: float = OBJECTIVE_TOL,
    alpha: float = 1e-3,
    seed: Any = UNSET,
) -> tuple[tuple[str, str], ...]:
    """The declared outcome space (see :class:`~activeclass.ObservationModel`) is what the
    model does: ``enumerable`` is a bool; ``outcome_shape`` a tuple of non-negative integers,
    the shape of every sampled outcome; ``n_outcomes`` at least 1 for an enumerable model and
    0 otherwise; and an enumerable model's table (:func:`activeclass.observation.tabulate`,
    what exact planners use) has the model's views and hypotheses and the same information
    gain and expected loss after as the model, within ``atol`` (plus ``z`` of the model's own
    standard errors where it reports them, as :func:`check_model_information_gain_bounds`).

    A hook the model does not declare is checked at its default and reported as skipped;
    a table the model refuses as too big (:class:`~activeclass.LimitExceeded`) is skipped.

    Errors and return value as :func:`check_model_information_gain_bounds`.
    """
    seed = renamed_seed("check_model_outcome_space", rng, seed)
    name = "check_model_outcome_space"
    _check_model(model)
    skipped: list[tuple[str, str]] = []
    declared = getattr(model, "enumerable", None)
    if declared is None:
        skipped.append(
            (name, f"enumerable not declared: taken as n_outcomes > 0 ({is_enumerable(model)})")
        )
    elif not isinstance(declared, (bool, np.bool_)):
        raise fail(name, f"enumerable = {declared!r}: expected True or False")
    enumerable = is_enumerable(model)
    n_out = int(model.n_outcomes)
    if enumerable and n_out < 1:
        raise fail(name, f"the model says it is enumerable but n_outcomes = {n_out}")
    if not enumerable and n_out != 0:
        raise fail(
            name, f"the model says it is not enumerable but n_outcomes = {n_out} (0 expected)"
        )
    shape = _declared_shape(name, model, skipped)
    if shape is not None:
        n, m = int(model.n_hypotheses), int(model.n_views)
        views = np.repeat(np.arange(m, dtype=np.intp), n)
        rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
        out = model.sample(views, np.tile(np.arange(n, dtype=np.intp), m), rng=rng)
        got = np.shape(model.check_outcomes("outcomes", out, views.size))[1:]
        if tuple(got) != shape:
            raise fail(
                name, f"outcome_shape = {shape} but sampled outcomes have shape {tuple(got)}"
            )
    if enumerable:
        skipped += _check_table(name, model, seed=seed, atol=atol, alpha=alpha)
    return tuple(skipped)


def _declared_shape(
    name: str, model: Any, skipped: list[tuple[str, str]]
) -> tuple[int, ...] | None:
    declared = getattr(model, "outcome_shape", None)
    if declared is None:
        skipped.append((name, f"outcome_shape not declared: taken as {outcome_shape(model)}"))
        return None
    if not isinstance(declared, tuple) or not all(
        isinstance(d, (int, np.integer)) and not isinstance(d, bool) and d >= 0 for d in declared
    ):
        raise fail(name, f"outcome_shape = {declared!r}: expected a tuple of integers >= 0")
    return tuple(int(d) for d in declared)


def _check_table(
    name: str, model: Any, *, seed: int, atol: float, alpha: float
) -> list[tuple[str, str]]:
    try:
        table = tabulate(model)
    except LimitExceeded as exc:
        return [(name, f"the table: {exc}")]
    except Error as exc:
        raise fail(name, f"the model is enumerable but its table cannot be built: {exc}") from exc
    n, m = int(model.n_hypotheses), int(model.n_views)
    if (table.n_views, table.n_hypotheses) != (m, n):
        raise fail(
            name,
            f"the table has {table.n_views} views and {table.n_hypotheses} hypotheses, the "
            f"model {m} and {n}",
        )
    probs = _beliefs(n, seed)
    z = float(stats.norm.isf(alpha / (2 * probs.shape[0] * m * 2)))
    loss = 1.0 - np.eye(n)
    for method, mine, theirs, se in (
        (
            "information_gain",
            table.information_gain(probs),
            model.information_gain(probs),
            _standard_errors(model, probs, None),
        ),
        (
            "expected_loss_after",
            table.expected_loss_after(probs, loss),
            model.expected_loss_after(probs, loss),
            _standard_errors(model, probs, loss),
        ),
    ):
        tol = atol + (0.0 if se is None else z * se)
        bad = np.abs(np.asarray(mine) - np.asarray(theirs)) > tol
        if bad.any():
            r, v = (int(i) for i in np.argwhere(bad)[0])
            raise fail(
                name,
                f"{method} at view {v} is {float(theirs[r, v])!r} from the model but "
                f"{float(mine[r, v])!r} from its table, for belief {fmt_array(probs[r])}",
                method=method,
                view=v,
                belief=probs[r],
            )
    return []
