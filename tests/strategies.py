"""Hypothesis strategies for random active-classification problems and beliefs.

Import from any test file under ``tests/`` as ``from strategies import random_problem`` (pytest
puts ``tests/`` on ``sys.path`` because ``tests/conftest.py`` lives there and ``tests`` is not a
package).

The strategies draw the *shape* and the *structure* (how many exact zeros, noiseless views, a
general or 0/1 loss) from hypothesis and the numbers from a numpy Generator seeded by a drawn
integer: shrinking then works on sizes and structure, and every array is valid by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st

import activeclass as ac

__all__ = [
    "ProblemCase",
    "belief_for",
    "beliefs_for",
    "likelihood_array",
    "random_belief_probs",
    "random_likelihood",
    "random_problem",
    "random_problem_case",
    "seeds",
]

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def random_likelihood(
    rng: np.random.Generator,
    n_views: int,
    n_outcomes: int,
    n_hypotheses: int,
    *,
    zero_fraction: float = 0.0,
    noiseless_fraction: float = 0.0,
) -> np.ndarray:
    """A valid ``(M, O, N)`` likelihood: Dirichlet columns, some entries exactly zero.

    ``zero_fraction`` of the entries are set to 0 (each column keeps at least one positive
    entry); ``noiseless_fraction`` of the views become deterministic (one outcome per hypothesis).
    """
    raw = rng.gamma(0.7, size=(n_views, n_outcomes, n_hypotheses)) + 1e-3
    if zero_fraction > 0:
        raw[rng.random(raw.shape) < zero_fraction] = 0.0
        dead = raw.sum(axis=1) == 0  # (M, N) columns that lost every entry
        mm, hh = np.nonzero(dead)
        raw[mm, rng.integers(n_outcomes, size=mm.size), hh] = 1.0
    noiseless = rng.random(n_views) < noiseless_fraction
    for m in np.flatnonzero(noiseless):
        raw[m] = 0.0
        raw[m, rng.integers(n_outcomes, size=n_hypotheses), np.arange(n_hypotheses)] = 1.0
    return raw / raw.sum(axis=1, keepdims=True)


def random_belief_probs(
    rng: np.random.Generator, n_hypotheses: int, n_batch: int | None = None, *, zeros: bool = True
) -> np.ndarray:
    """Probabilities of shape ``(N,)`` or ``(B, N)``; with ``zeros``, some entries are exactly 0."""
    shape = (n_hypotheses,) if n_batch is None else (n_batch, n_hypotheses)
    raw = rng.gamma(0.5, size=shape) + 1e-6
    if zeros and n_hypotheses > 1:
        raw[rng.random(shape) < 0.25] = 0.0
        raw2 = raw.reshape(-1, n_hypotheses)
        dead = raw2.sum(axis=1) == 0
        raw2[np.flatnonzero(dead), rng.integers(n_hypotheses, size=int(dead.sum()))] = 1.0
    return raw / raw.sum(axis=-1, keepdims=True)


@st.composite
def likelihood_array(
    draw: st.DrawFn,
    *,
    max_hypotheses: int = 5,
    max_views: int = 4,
    max_outcomes: int = 4,
) -> np.ndarray:
    """A valid ``(M, O, N)`` likelihood array of random shape and structure."""
    n = draw(st.integers(1, max_hypotheses))
    m = draw(st.integers(1, max_views))
    o = draw(st.integers(1, max_outcomes))
    zero_fraction = draw(st.sampled_from([0.0, 0.0, 0.3, 0.6]))
    noiseless_fraction = draw(st.sampled_from([0.0, 0.0, 0.5]))
    rng = np.random.default_rng(draw(seeds))
    return random_likelihood(
        rng, m, o, n, zero_fraction=zero_fraction, noiseless_fraction=noiseless_fraction
    )


@dataclass(frozen=True)
class ProblemCase:
    """A drawn problem and the seed used for further random numbers (beliefs, outcomes)."""

    problem: ac.Problem
    seed: int

    @property
    def rng(self) -> np.random.Generator:
        """A fresh Generator from :attr:`seed` (the same stream on every access)."""
        return np.random.default_rng(self.seed)


@st.composite
def random_problem(
    draw: st.DrawFn,
    *,
    max_hypotheses: int = 5,
    max_views: int = 4,
    max_outcomes: int = 4,
    general_loss: bool | None = None,
) -> ac.Problem:
    """A random valid :class:`activeclass.Problem`.

    Parameters
    ----------
    general_loss : bool or None
        ``True``: a random non-negative ``(D, N)`` loss with ``D`` in 1..4; ``False``: the default
        0/1 loss; ``None``: either.
    """
    lik = draw(
        likelihood_array(
            max_hypotheses=max_hypotheses, max_views=max_views, max_outcomes=max_outcomes
        )
    )
    m, _, n = lik.shape
    rng = np.random.default_rng(draw(seeds))
    prior = random_belief_probs(rng, n, zeros=draw(st.booleans()))
    use_general = draw(st.booleans()) if general_loss is None else general_loss
    loss = None
    if use_general:
        d = draw(st.integers(1, 4))
        loss = rng.gamma(1.0, size=(d, n))
        if draw(st.booleans()):  # integer losses make exact ties between decisions likely
            loss = np.round(loss * 3)
    cost_kind = draw(st.sampled_from(["unit", "vector", "matrix"]))
    costs = None
    if cost_kind == "vector":
        costs = rng.gamma(1.0, size=m)
    elif cost_kind == "matrix":
        costs = rng.gamma(1.0, size=(m, m))
    return ac.Problem(lik, prior=prior, loss=loss, costs=costs)


@st.composite
def random_problem_case(draw: st.DrawFn, **kwargs: object) -> ProblemCase:
    """A :class:`ProblemCase`: a :func:`random_problem` plus a seed for the test's own draws."""
    return ProblemCase(draw(random_problem(**kwargs)), draw(seeds))  # type: ignore[arg-type]


def belief_for(problem: ac.Problem, rng: np.random.Generator, *, zeros: bool = True) -> np.ndarray:
    """A random ``(N,)`` probability vector for ``problem``."""
    return random_belief_probs(rng, problem.n_hypotheses, zeros=zeros)


def beliefs_for(
    problem: ac.Problem, rng: np.random.Generator, n_batch: int, *, zeros: bool = True
) -> np.ndarray:
    """A random ``(n_batch, N)`` batch of probability vectors for ``problem``."""
    return random_belief_probs(rng, problem.n_hypotheses, n_batch, zeros=zeros)
