"""Conformance checks of the :class:`~activeclass.ObservationModel` protocol.

The checks evaluate the model on a fixed set of beliefs (uniform, certain, sparse and random
Dirichlet rows, drawn from ``seed``) and compare it with what its own ``log_likelihood`` and
``sample`` imply. A view is *enumerable* when its outcomes can be listed: the model has an
``enumerate_outcomes(view)`` method returning them (as :class:`activeclass.models.FeatureModel`
does; it raises :class:`~activeclass.LimitExceeded` for a view that cannot be listed), or it is
enumerable (:func:`activeclass.observation.is_enumerable`) and outcomes are the integers
``0 .. n_outcomes - 1`` (as in :class:`~activeclass.TabularModel`). On enumerable views the
objectives are compared with the sums over outcomes; on the others only what sampling can check
is checked. :func:`check_model_outcome_space` checks the declared outcome space itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from activeclass._deprecation import UNSET
from activeclass._deprecation import renamed_seed as _seed
from activeclass._validation import check_int
from activeclass.errors import Error, InvalidArgument, LimitExceeded
from activeclass.observation import (
    LIKELIHOOD_TOL,
    ObservationModel,
    is_enumerable,
    neg_xlogx,
)
from activeclass.utils._checks import CheckReport, fail, fmt_array, rows_equal, run_checks
from activeclass.utils._model_inputs import (
    BATCH_RTOL,
    OBJECTIVE_TOL,
    _beliefs,
    _check_model,
    _losses,
    _model_name,
    _standard_errors,
)
from activeclass.utils._outcome_checks import check_model_outcome_space

__all__ = [
    "MODEL_CHECKS",
    "check_model_batched_equals_single",
    "check_model_exact_objectives",
    "check_model_information_gain_bounds",
    "check_model_likelihood_normalized",
    "check_model_outcome_space",
    "check_model_sampling",
    "check_model_shapes",
    "check_observation_model",
]


def _enumerate(model: Any, view: int) -> Any | None:
    """The outcomes of ``view`` (first axis over outcomes), or ``None`` if not enumerable."""
    if hasattr(model, "enumerate_outcomes"):
        try:
            return model.enumerate_outcomes(view)
        except LimitExceeded:
            return None
    n_out = int(model.n_outcomes)
    if not is_enumerable(model) or n_out <= 0:
        return None
    try:
        return model.check_outcomes("outcomes", np.arange(n_out), n_out)
    except Error:
        return None


def _outcome_table(model: Any, view: int) -> tuple[Any, NDArray[np.float64]] | None:
    """``(outcomes, lik)`` with ``lik[o, h] = P(outcome o | view, h)``, or ``None``."""
    out = _enumerate(model, view)
    if out is None:
        return None
    k = len(out)
    ll = np.asarray(model.log_likelihood(np.full(k, view, dtype=np.intp), out), dtype=float)
    return out, np.exp(ll)


def _tables(model: Any) -> dict[int, tuple[Any, NDArray[np.float64]]]:
    tabs = {}
    for m in range(int(model.n_views)):
        t = _outcome_table(model, m)
        if t is not None:
            tabs[m] = t
    return tabs


def _skipped_views(name: str, model: Any, tabs: dict[int, Any], what: str) -> tuple[Any, ...]:
    rest = [m for m in range(int(model.n_views)) if m not in tabs]
    if not rest:
        return ()
    return ((name, f"{what} on views {rest}: their outcomes cannot be enumerated"),)


def check_model_shapes(
    model: ObservationModel, *, rng: np.random.Generator | int = 0, seed: Any = UNSET
) -> tuple[tuple[str, str], ...]:
    """Sizes are positive integers; ``log_likelihood`` returns ``(B, N)``, ``sample`` one
    outcome per (view, hypothesis) pair that ``check_outcomes`` accepts, ``information_gain``
    and ``expected_loss_after`` ``(M,)`` for one belief and ``(B, M)`` for a batch, all
    finite (``log_likelihood`` may be ``-inf``).

    Parameters
    ----------
    model : ObservationModel
    rng : int >= 0 or numpy.random.Generator, default 0
        Seeds the check's draws (``seed``: its deprecated spelling).
        Seeds the test beliefs and the samples.

    Returns
    -------
    tuple of (str, str)
        Parts skipped and why (empty when everything ran).

    Raises
    ------
    ConformanceError
        Naming the method, the view and the shape or value.
    """
    seed = _seed("check_model_shapes", rng, seed)
    name = "check_model_shapes"
    _check_model(model)
    for attr in ("n_hypotheses", "n_views", "n_outcomes"):
        val = getattr(model, attr)
        lo = 0 if attr == "n_outcomes" else 1
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
            raise fail(name, f"{attr} = {val!r}: expected an integer >= {lo}", attr=attr)
    n, m = int(model.n_hypotheses), int(model.n_views)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 3]))
    views = np.repeat(np.arange(m, dtype=np.intp), n)
    hyps = np.tile(np.arange(n, dtype=np.intp), m)
    out = model.sample(views, hyps, rng=rng)
    if len(out) != views.size:
        raise fail(name, f"sample returned {len(out)} outcomes for {views.size} pairs")
    checked = model.check_outcomes("outcomes", out, views.size)
    ll = np.asarray(model.log_likelihood(views, checked))
    if ll.shape != (views.size, n):
        raise fail(
            name,
            f"log_likelihood returned shape {ll.shape} for {views.size} pairs, expected "
            f"({views.size}, {n})",
        )
    if np.isnan(ll).any() or np.isposinf(ll).any():
        j = int(np.argmax(np.isnan(ll).any(axis=1) | np.isposinf(ll).any(axis=1)))
        raise fail(
            name,
            f"log_likelihood of sampled outcome {fmt_array(checked[j])} at view {int(views[j])} "
            f"is {fmt_array(ll[j])} (NaN or +inf)",
            view=int(views[j]),
        )
    probs = _beliefs(n, seed)
    for method, call in (
        ("information_gain", lambda p: model.information_gain(p)),
        ("expected_loss_after", lambda p: model.expected_loss_after(p, 1.0 - np.eye(n))),
    ):
        for arg, want in ((probs[0], (m,)), (probs, (probs.shape[0], m))):
            val = np.asarray(call(arg))
            if val.shape != want:
                raise fail(
                    name,
                    f"{method} returned shape {val.shape} for beliefs of shape {arg.shape}, "
                    f"expected {want}",
                    method=method,
                )
            if not np.isfinite(val).all():
                raise fail(name, f"{method} returned a non-finite value: {fmt_array(val)}")
    return ()


def check_model_information_gain_bounds(
    model: ObservationModel,
    *,
    rng: np.random.Generator | int = 0,
    seed: Any = UNSET,
    atol: float = OBJECTIVE_TOL,
    alpha: float = 1e-3,
) -> tuple[tuple[str, str], ...]:
    """``0 <= I(H; O_m | b) <= H(b)`` for every view and test belief, and
    ``min(0, min loss) <= expected_loss_after <=`` the Bayes risk of deciding now (information
    cannot hurt), within ``atol``.

    A Monte Carlo estimate may stray outside by its sampling error: where the model reports
    standard errors (``information_gain_with_se`` and ``expected_loss_after_with_se``, as
    :class:`~activeclass.models.FeatureModel` does) the tolerance grows by ``z`` standard
    errors, ``z`` the normal quantile of ``alpha`` Bonferroni-corrected over every (belief,
    view, bound) tested. The expected-loss bounds are skipped on views that neither enumerate
    nor report errors.

    Parameters
    ----------
    model : ObservationModel
    rng : int >= 0 or numpy.random.Generator, default 0
        Seeds the check's draws (``seed``: its deprecated spelling).
    atol : float, default 1e-9
        Tolerance, in nats and in loss units.
    alpha : float, default 1e-3
        Family-wise level of the Monte Carlo allowance.

    Errors and return value as :func:`check_model_shapes`.
    """
    seed = _seed("check_model_information_gain_bounds", rng, seed)
    name = "check_model_information_gain_bounds"
    _check_model(model)
    if not 0 < alpha < 1:
        raise InvalidArgument(f"alpha = {alpha!r}: expected a level in (0, 1)")
    n, m = int(model.n_hypotheses), int(model.n_views)
    probs = _beliefs(n, seed)
    z = float(stats.norm.isf(alpha / (2 * probs.shape[0] * m * 3)))
    ig = np.asarray(model.information_gain(probs))
    h = neg_xlogx(probs).sum(axis=1)
    se = _standard_errors(model, probs, None)
    tol = atol + (0.0 if se is None else z * se)
    bad = (ig < -tol) | (ig > h[:, None] + tol)
    if bad.any():
        r, v = (int(i) for i in np.argwhere(bad)[0])
        allowance = "" if se is None else f" (allowing {z:.1f} standard errors)"
        raise fail(
            name,
            f"information gain {float(ig[r, v])!r} at view {v} for belief {fmt_array(probs[r])} "
            f"is outside [0, H(b) = {float(h[r])!r}]{allowance}",
            view=v,
            belief=probs[r],
            value=float(ig[r, v]),
            entropy=float(h[r]),
        )
    tabs = _tables(model)
    skipped: tuple[tuple[str, str], ...] = ()
    for loss in _losses(n, seed):
        ela = np.asarray(model.expected_loss_after(probs, loss))
        se_l = _standard_errors(model, probs, loss)
        tol_l = np.full(ela.shape, atol) + (0.0 if se_l is None else z * se_l)
        cols = np.arange(m) if se_l is not None else np.array(sorted(tabs), dtype=np.intp)
        now = (probs[:, None, :] * loss[None]).sum(axis=-1).min(axis=1)  # (B,)
        lo = min(float(loss.min()), 0.0)
        e, t = ela[:, cols], tol_l[:, cols]
        bad = (e < lo - t) | (e > now[:, None] + t)
        if bad.any():
            r, j = (int(i) for i in np.argwhere(bad)[0])
            v = int(cols[j])
            raise fail(
                name,
                f"expected loss after view {v} is {float(ela[r, v])!r} for belief "
                f"{fmt_array(probs[r])} and loss {fmt_array(loss, 3)}, outside "
                f"[{lo!r}, {float(now[r])!r}] (the risk of deciding now: information cannot hurt)",
                view=v,
                belief=probs[r],
                value=float(ela[r, v]),
                risk_now=float(now[r]),
            )
        if se_l is None:
            skipped = _skipped_views(name, model, tabs, "expected loss bounds")
    return skipped


def check_model_exact_objectives(
    model: ObservationModel,
    *,
    rng: np.random.Generator | int = 0,
    seed: Any = UNSET,
    atol: float = OBJECTIVE_TOL,
) -> tuple[tuple[str, str], ...]:
    """On every enumerable view, ``information_gain`` and ``expected_loss_after`` (0/1 and a
    random loss) equal their sums over the outcomes,

    .. math:: I(H; O_m \\mid b) = \\sum_{o, h} b(h) P(o \\mid h) \\log \\frac{P(o \\mid h)}
              {\\sum_{h'} b(h') P(o \\mid h')}, \\quad
              \\mathbb{E}[R] = \\sum_o \\min_d \\sum_h \\ell(d, h)\\, b(h) P(o \\mid h),

    with ``P(o | h) = exp(log_likelihood)``, within ``atol``.

    Errors and return value as :func:`check_model_information_gain_bounds`.
    """
    seed = _seed("check_model_exact_objectives", rng, seed)
    name = "check_model_exact_objectives"
    _check_model(model)
    n = int(model.n_hypotheses)
    probs = _beliefs(n, seed)
    tabs = _tables(model)
    ig = np.asarray(model.information_gain(probs))
    losses = _losses(n, seed)
    elas = [np.asarray(model.expected_loss_after(probs, lo)) for lo in losses]
    for v, (_, lik) in tabs.items():
        joint = probs[:, None, :] * lik[None]  # (B, O, N)
        pred = joint.sum(axis=2)  # (B, O)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(joint > 0, lik[None] / pred[:, :, None], 1.0)
            ref = (joint * np.log(ratio)).sum(axis=(1, 2))
        bad = np.abs(ig[:, v] - ref) > atol
        if bad.any():
            r = int(np.argmax(bad))
            raise fail(
                name,
                f"information gain at view {v} is {float(ig[r, v])!r} for belief "
                f"{fmt_array(probs[r])}, but the sum over its {lik.shape[0]} outcomes is "
                f"{float(ref[r])!r}",
                view=v,
                belief=probs[r],
                value=float(ig[r, v]),
                reference=float(ref[r]),
            )
        for lo, ela in zip(losses, elas, strict=True):
            ref_l = np.einsum("dh,boh->bod", lo, joint).min(axis=2).sum(axis=1)
            bad = np.abs(ela[:, v] - ref_l) > atol
            if bad.any():
                r = int(np.argmax(bad))
                raise fail(
                    name,
                    f"expected loss after view {v} is {float(ela[r, v])!r} for belief "
                    f"{fmt_array(probs[r])} and loss {fmt_array(lo)}, but the sum over its "
                    f"outcomes is {float(ref_l[r])!r}",
                    view=v,
                    belief=probs[r],
                    value=float(ela[r, v]),
                    reference=float(ref_l[r]),
                )
    return _skipped_views(name, model, tabs, "exact objectives")


def check_model_likelihood_normalized(
    model: ObservationModel,
    *,
    rng: np.random.Generator | int = 0,
    seed: Any = UNSET,
    atol: float = LIKELIHOOD_TOL,
) -> tuple[tuple[str, str], ...]:
    """On every enumerable view, ``sum_o exp(log_likelihood(view, o))[h] = 1`` for every
    hypothesis ``h`` (within ``atol``).

    Errors and return value as :func:`check_model_shapes`.
    """
    seed = _seed("check_model_likelihood_normalized", rng, seed)
    name = "check_model_likelihood_normalized"
    _check_model(model)
    tabs = _tables(model)
    for v, (_, lik) in tabs.items():
        sums = lik.sum(axis=0)
        bad = np.abs(sums - 1.0) > atol
        if bad.any():
            h = int(np.argmax(bad))
            raise fail(
                name,
                f"at view {v} the likelihoods of hypothesis {h} sum to {float(sums[h])!r} over the "
                f"{lik.shape[0]} outcomes (must be 1 within {atol:g})",
                view=v,
                hypothesis=h,
                value=float(sums[h]),
            )
    return _skipped_views(name, model, tabs, "normalization")


def check_model_sampling(
    model: ObservationModel,
    *,
    rng: np.random.Generator | int = 0,
    seed: Any = UNSET,
    n_samples: int = 2000,
    alpha: float = 1e-3,
    max_outcomes: int = 64,
) -> tuple[tuple[str, str], ...]:
    """``sample`` draws from the likelihood ``log_likelihood`` states.

    * The same generator seed gives the same outcomes.
    * A sampled outcome has positive likelihood under the hypothesis it was drawn from.
    * On enumerable views with at most ``max_outcomes`` outcomes: the frequencies of
      ``n_samples`` draws per (view, hypothesis) pass Pearson's chi-square test against the
      likelihood (cells with expected count below 5 pooled) at level ``alpha``, Bonferroni-
      corrected over all pairs (so a correct model fails with probability at most ``alpha``;
      the seeds are fixed, so a run is reproducible).
    * On the other views: for every pair of hypotheses ``h != h'`` with draws from ``h``,
      the mean of ``log P(o | h) - log P(o | h')`` (a Kullback-Leibler divergence, never
      negative) is not significantly negative (``z`` below the same corrected level).

    Parameters
    ----------
    model : ObservationModel
    rng : int >= 0 or numpy.random.Generator, default 0
        Seeds the check's draws (``seed``: its deprecated spelling).
    n_samples : int, default 2000
        Draws per (view, hypothesis); the check holds ``M * N * n_samples`` outcomes and their
        ``(M * N * n_samples, N)`` log-likelihoods at once, so lower it for large models.
    alpha : float, default 1e-3
        Family-wise level of the frequency tests.
    max_outcomes : int, default 64
        Largest outcome set tested by frequencies (beyond it the counts are too thin).

    Errors and return value as :func:`check_model_shapes`.
    """
    seed = _seed("check_model_sampling", rng, seed)
    name = "check_model_sampling"
    _check_model(model)
    check_int("n_samples", n_samples, minimum=10)
    if not 0 < alpha < 1:
        raise InvalidArgument(f"alpha = {alpha!r}: expected a level in (0, 1)")
    n, m = int(model.n_hypotheses), int(model.n_views)
    views = np.repeat(np.arange(m, dtype=np.intp), n * n_samples)
    hyps = np.tile(np.repeat(np.arange(n, dtype=np.intp), n_samples), m)

    out, ll = _sampling_repeats_and_is_possible(name, model, views, hyps, seed)
    skipped: list[tuple[str, str]] = []
    tabs = _tables(model)
    freq_views = [v for v, (_, lik) in tabs.items() if lik.shape[0] <= max_outcomes]
    kl_views = [v for v in range(m) if v not in freq_views]
    big = [v for v in tabs if v not in freq_views]
    if big:
        skipped.append((name, f"frequencies on views {big}: more than {max_outcomes} outcomes"))
    n_tests = len(freq_views) * n + len(kl_views) * n * (n - 1)
    level = alpha / max(n_tests, 1)
    _sampling_frequencies(name, tabs, freq_views, out, n, n_samples, level, alpha, n_tests)
    _sampling_divergences(name, kl_views, ll, n, n_samples, level)
    return tuple(skipped)


def _sampling_repeats_and_is_possible(
    name: str, model: Any, views: NDArray[np.intp], hyps: NDArray[np.intp], seed: int
) -> tuple[Any, NDArray[np.float64]]:
    """Draw the outcomes twice from one seed: the same both times, and each possible under
    the hypothesis it was drawn from. Returns the outcomes and their log-likelihoods."""

    def draw() -> Any:
        rng = np.random.default_rng(np.random.SeedSequence([seed, 4]))
        return model.check_outcomes("outcomes", model.sample(views, hyps, rng=rng), views.size)

    out = draw()
    again = draw()
    same = rows_equal(out, again)
    if not same.all():
        j = int(np.argmin(same))
        raise fail(
            name,
            f"two draws with the same generator seed differ at view {int(views[j])}, "
            f"hypothesis {int(hyps[j])}: {fmt_array(out[j])} then {fmt_array(again[j])}",
            view=int(views[j]),
            hypothesis=int(hyps[j]),
        )
    ll = np.asarray(model.log_likelihood(views, out))
    own = ll[np.arange(views.size), hyps]
    if np.isneginf(own).any():
        j = int(np.argmax(np.isneginf(own)))
        raise fail(
            name,
            f"sample drew outcome {fmt_array(out[j])} at view {int(views[j])} from hypothesis "
            f"{int(hyps[j])}, which log_likelihood says is impossible under it",
            view=int(views[j]),
            hypothesis=int(hyps[j]),
            outcome=out[j],
        )
    return out, ll


def _sampling_frequencies(
    name: str,
    tabs: dict[int, Any],
    freq_views: list[int],
    out: Any,
    n: int,
    n_samples: int,
    level: float,
    alpha: float,
    n_tests: int,
) -> None:
    """Pearson's chi-square of each (view, hypothesis)'s draws against its likelihood."""
    for v in freq_views:
        outcomes, lik = tabs[v]
        for h in range(n):
            sel = slice((v * n + h) * n_samples, (v * n + h + 1) * n_samples)
            counts = _count(outcomes, out[sel])
            if counts is None:
                raise fail(
                    name,
                    f"sample drew an outcome at view {v} from hypothesis {h} that is not among "
                    "the view's enumerated outcomes",
                    view=v,
                    hypothesis=h,
                )
            p = lik[:, h]
            p_val, stat = _chi_square(counts, p, n_samples)
            if p_val < level:
                raise fail(
                    name,
                    f"at view {v}, hypothesis {h}: {n_samples} draws give frequencies "
                    f"{fmt_array(counts / n_samples, 3)} for likelihoods {fmt_array(p, 3)} "
                    f"(chi-square {stat:.1f}, p = {p_val:.2g} < {level:.2g} = {alpha:g} / "
                    f"{n_tests} tests)",
                    view=v,
                    hypothesis=h,
                    frequencies=counts / n_samples,
                    likelihood=p,
                    p_value=p_val,
                )


def _sampling_divergences(
    name: str, kl_views: list[int], ll: NDArray[np.float64], n: int, n_samples: int, level: float
) -> None:
    """On views without a small table: every Kullback-Leibler divergence estimate from the
    draws is not significantly negative."""
    z_crit = float(stats.norm.isf(level))
    for v in kl_views:
        for h in range(n):
            sel = slice((v * n + h) * n_samples, (v * n + h + 1) * n_samples)
            diff = ll[sel, h][:, None] - ll[sel]  # (S, N): log P(o | h) - log P(o | h')
            diff = np.where(np.isneginf(ll[sel]), np.inf, diff)
            for h2 in range(n):
                if h2 == h or np.isinf(diff[:, h2]).any():
                    continue  # an outcome impossible under h2 makes KL(h || h2) infinite
                d = diff[:, h2]
                se = d.std(ddof=1) / np.sqrt(d.size)
                if se > 0 and d.mean() / se < -z_crit:
                    raise fail(
                        name,
                        f"at view {v}: draws from hypothesis {h} are more likely under "
                        f"hypothesis {h2} on average (mean log-likelihood ratio {d.mean():.4g} "
                        f"+- {se:.2g}, z = {d.mean() / se:.1f}); sample and log_likelihood "
                        "disagree",
                        view=v,
                        hypothesis=h,
                        other=h2,
                        mean=float(d.mean()),
                        se=float(se),
                    )


def _count(outcomes: Any, draws: Any) -> NDArray[np.float64] | None:
    """How often each enumerated outcome was drawn (``None`` if a draw is not among them)."""
    enum = np.asarray(outcomes)
    got = np.asarray(draws)
    if enum.dtype.kind in "iu" and got.dtype.kind in "iu" and enum.ndim == 1:
        lookup = {int(o): i for i, o in enumerate(enum)}
        idx = [lookup.get(int(o), -1) for o in got]
    else:
        e = enum.reshape(len(enum), -1).astype(float)
        g = got.reshape(len(got), -1).astype(float)
        finite = np.concatenate([e[np.isfinite(e)], g[np.isfinite(g)], [0.0]])
        sentinel = float(np.abs(finite).max()) * 2.0 + 1.0  # stands for NaN (hidden feature)
        keys = {np.nan_to_num(row, nan=sentinel).tobytes(): i for i, row in enumerate(e)}
        idx = [keys.get(np.nan_to_num(row, nan=sentinel).tobytes(), -1) for row in g]
    arr = np.asarray(idx)
    if (arr < 0).any():
        return None
    return np.bincount(arr, minlength=len(enum)).astype(float)


def _chi_square(counts: NDArray[np.float64], p: NDArray[np.float64], s: int) -> tuple[float, float]:
    """Pearson's test of ``counts`` against ``s * p``; cells with expected count < 5 pooled.

    A draw in a zero-probability cell gives p-value 0.
    """
    if (counts[p <= 0] > 0).any():
        return 0.0, float("inf")
    keep = p > 0
    c, e = counts[keep], s * p[keep]
    small = e < 5
    if small.any():
        c = np.append(c[~small], c[small].sum())
        e = np.append(e[~small], e[small].sum())
    if c.size < 2:
        return 1.0, 0.0
    e = e * (c.sum() / e.sum())  # rounding of sum(p) away from 1 is not a sampling error
    res = stats.chisquare(c, e)
    return float(res.pvalue), float(res.statistic)


def check_model_batched_equals_single(
    model: ObservationModel,
    *,
    rng: np.random.Generator | int = 0,
    seed: Any = UNSET,
    rtol: float = BATCH_RTOL,
) -> tuple[tuple[str, str], ...]:
    """``log_likelihood`` of a batch of (view, outcome) pairs, ``information_gain`` and
    ``expected_loss_after`` of a batch of beliefs equal, row by row, the same calls on one
    row (within ``rtol`` relative to ``1 + |value|``: a matrix product may round a batch
    differently from a vector).

    Errors and return value as :func:`check_model_shapes`.
    """
    seed = _seed("check_model_batched_equals_single", rng, seed)
    name = "check_model_batched_equals_single"
    _check_model(model)
    n, m = int(model.n_hypotheses), int(model.n_views)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 5]))
    views = rng.integers(m, size=16).astype(np.intp)
    hyps = rng.integers(n, size=16).astype(np.intp)
    out = model.check_outcomes("outcomes", model.sample(views, hyps, rng=rng), views.size)
    batch = np.asarray(model.log_likelihood(views, out))
    for j in range(views.size):
        one = np.asarray(model.log_likelihood(views[j : j + 1], out[j : j + 1]))[0]
        if not _close(batch[j], one, rtol):
            raise fail(
                name,
                f"log_likelihood of outcome {fmt_array(out[j])} at view {int(views[j])} is "
                f"{fmt_array(batch[j])} in a batch of {views.size} but {fmt_array(one)} alone",
                view=int(views[j]),
            )
    probs = _beliefs(n, seed)
    calls = [("information_gain", lambda p: model.information_gain(p))]
    for lo in _losses(n, seed):
        calls.append(
            ("expected_loss_after", lambda p, lo=lo: model.expected_loss_after(p, lo))  # type: ignore[misc]
        )
    for method, call in calls:
        many = np.asarray(call(probs))
        for r in range(probs.shape[0]):
            one = np.asarray(call(probs[r]))
            if not _close(many[r], one, rtol):
                v = int(np.argmax(~np.isclose(many[r], one, rtol=rtol, atol=rtol)))
                raise fail(
                    name,
                    f"{method} at view {v} is {float(many[r, v])!r} for belief "
                    f"{fmt_array(probs[r])} in a batch of {probs.shape[0]} but {float(one[v])!r} "
                    "alone",
                    method=method,
                    view=v,
                    belief=probs[r],
                    batched=float(many[r, v]),
                    single=float(one[v]),
                )
    return ()


def _close(a: NDArray[Any], b: NDArray[Any], rtol: float) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    both_inf = np.isneginf(a) & np.isneginf(b)
    fin = ~both_inf
    if (np.isneginf(a) != np.isneginf(b)).any():
        return False
    return bool((np.abs(a[fin] - b[fin]) <= rtol * (1.0 + np.abs(b[fin]))).all())


#: Every model check, in the order :func:`check_observation_model` runs them.
MODEL_CHECKS = (
    check_model_shapes,
    check_model_outcome_space,
    check_model_likelihood_normalized,
    check_model_sampling,
    check_model_information_gain_bounds,
    check_model_exact_objectives,
    check_model_batched_equals_single,
)


def check_observation_model(
    model: ObservationModel, *, rng: np.random.Generator | int = 0, seed: Any = UNSET
) -> CheckReport:
    """Check that an observation model honours the :class:`~activeclass.ObservationModel`
    protocol.

    Run it on your own model before building problems on it (like scikit-learn's
    ``check_estimator``). The checks, each also callable alone (:data:`MODEL_CHECKS`):

    * :func:`check_model_shapes`: sizes, shapes and finiteness of every method's result;
    * :func:`check_model_outcome_space`: the declared outcome space (``enumerable``,
      ``outcome_shape``, the table of an enumerable model) is what the model does;
    * :func:`check_model_likelihood_normalized`: likelihoods sum to 1 over a view's outcomes;
    * :func:`check_model_sampling`: seeded samples repeat, have positive likelihood, and their
      frequencies match the likelihood (chi-square, level ``1e-3`` over all tests);
    * :func:`check_model_information_gain_bounds`: ``0 <= IG <= H(b)``, expected loss after a
      view between 0 and the risk now;
    * :func:`check_model_exact_objectives`: information gain and expected loss after equal the
      sums over outcomes where outcomes can be listed;
    * :func:`check_model_batched_equals_single`: a batch equals its rows one at a time.

    Parameters
    ----------
    model : ObservationModel
    rng : int >= 0 or numpy.random.Generator, default 0
        Seeds the check's draws (``seed``: its deprecated spelling).
        Seeds the test beliefs and every draw; the result is reproducible.

    Returns
    -------
    CheckReport
        The checks that passed and the parts skipped (e.g. views with continuous outcomes).

    Raises
    ------
    ConformanceError
        At the first broken rule, naming the check, the view, the belief row and the values.

    Examples
    --------
    >>> import activeclass as ac
    >>> from activeclass.utils import check_observation_model
    >>> model = ac.TabularModel([[[0.9, 0.2], [0.1, 0.8]]])
    >>> print(check_observation_model(model))  # doctest: +ELLIPSIS
    TabularModel: 7 checks passed
    ...
    """
    seed = _seed("check_observation_model", rng, seed)
    _check_model(model)
    return run_checks(_model_name(model), MODEL_CHECKS, model, rng=seed)
