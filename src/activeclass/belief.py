"""Beliefs over hypotheses, held in log space, and the recursive Bayes update.

.. math:: b'(h) = \\eta\\, b(h)\\, P(o \\mid m, h)

is computed as ``log b' = log b + log P(o | m, .) - logsumexp(...)``, so thousands of updates
never underflow. A belief has shape ``(N,)`` or, for ``B`` simultaneous episodes, ``(B, N)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._validation import as_float_array, as_index_array, check_finite, check_nonnegative
from activeclass.errors import ImpossibleObservation, InvalidProblem

if TYPE_CHECKING:
    from activeclass.observation import ObservationModel

__all__ = ["BELIEF_TOL", "Belief", "as_probs", "logsumexp", "update"]

#: Tolerance on ``sum_h b(h) == 1`` for beliefs given as probability arrays.
BELIEF_TOL = 1e-6


class _ProblemLike(Protocol):
    """What :func:`update` and the belief checks read of a :class:`~activeclass.Problem`.

    A protocol rather than the class: ``problem.py`` imports this module
    (``Problem.initial_belief``), so naming ``Problem`` here would close an import cycle.
    """

    @property
    def n_hypotheses(self) -> int: ...

    @property
    def n_views(self) -> int: ...

    @property
    def model(self) -> ObservationModel: ...


def logsumexp(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``log(sum(exp(x), axis=-1))``, stable, ``-inf`` for an all ``-inf`` row."""
    top = x.max(axis=-1)
    shift = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        return np.log(np.exp(x - shift[..., None]).sum(axis=-1)) + shift


@dataclass(frozen=True, eq=False, repr=False)
class Belief:
    """A normalized belief over hypotheses, stored as log-probabilities.

    Parameters
    ----------
    log_probs : array-like of shape (n_hypotheses,) or (n_batch, n_hypotheses)
        Unnormalized log-probabilities; ``-inf`` marks a hypothesis ruled out. They are
        normalized on construction. Use :meth:`from_probs` for probabilities.

    Examples
    --------
    >>> b = Belief.from_probs([0.25, 0.75])
    >>> b.probs
    array([0.25, 0.75])
    >>> Belief([0.0, 0.0]).probs
    array([0.5, 0.5])
    """

    log_probs: NDArray[np.float64]

    def __post_init__(self) -> None:
        lp = as_float_array("log_probs", self.log_probs, ndim=(1, 2))
        if lp.shape[-1] == 0:
            raise InvalidProblem("log_probs: the hypothesis set is empty")
        if np.isnan(lp).any() or np.isposinf(lp).any():
            idx = tuple(int(i) for i in np.argwhere(np.isnan(lp) | np.isposinf(lp))[0])
            raise InvalidProblem(
                f"log_probs{list(idx)} = {float(lp[idx])!r}: must be finite or -inf"
            )
        norm = logsumexp(lp)
        if np.isneginf(norm).any():
            row = int(np.argwhere(np.isneginf(np.atleast_1d(norm)))[0][0])
            raise InvalidProblem(f"log_probs: row {row} rules out every hypothesis (all -inf)")
        out = lp - norm[..., None]
        out.setflags(write=False)
        object.__setattr__(self, "log_probs", out)

    @classmethod
    def from_normalized(cls, log_probs: NDArray[np.float64]) -> Belief:
        """Wrap log-probabilities that are already normalized, without copying them.

        For planners and harness code that produce normalized beliefs in a loop (a Bayes
        update, a row of a batch): only the type, dtype and number of axes are checked, in
        constant time. Each row must satisfy ``logsumexp(row) == 0`` with no NaN or
        ``+inf``; that is the caller's promise, and a wrong array gives wrong results, not an
        error. The array is made read-only. Use the constructor for anything else.

        Parameters
        ----------
        log_probs : ndarray of float64, shape (N,) or (B, N)

        Raises
        ------
        InvalidProblem
            Not a float64 array of one or two axes with at least one hypothesis.
        """
        if not isinstance(log_probs, np.ndarray) or log_probs.dtype != np.float64:
            raise InvalidProblem(
                f"log_probs: expected a float64 ndarray, got {type(log_probs).__name__}"
                f"{'' if not isinstance(log_probs, np.ndarray) else f' of {log_probs.dtype}'}"
            )
        if log_probs.ndim not in (1, 2) or log_probs.shape[-1] == 0:
            raise InvalidProblem(
                f"log_probs: expected shape (N,) or (B, N) with N >= 1, got {log_probs.shape}"
            )
        obj = object.__new__(cls)
        if log_probs.flags.writeable:
            log_probs.setflags(write=False)
        object.__setattr__(obj, "log_probs", log_probs)
        return obj

    @classmethod
    def from_probs(cls, probs: ArrayLike) -> Belief:
        """A belief from probabilities of shape ``(N,)`` or ``(B, N)`` that sum to 1."""
        p = _check_probs("probs", probs)
        with np.errstate(divide="ignore"):
            return cls.from_normalized(np.log(p))

    @classmethod
    def uniform(cls, n_hypotheses: int, n_batch: int | None = None) -> Belief:
        """The uniform belief over ``n_hypotheses``, shape ``(N,)`` or ``(n_batch, N)``."""
        shape = (n_hypotheses,) if n_batch is None else (n_batch, n_hypotheses)
        return cls.from_normalized(np.full(shape, -np.log(n_hypotheses)))

    @property
    def probs(self) -> NDArray[np.float64]:
        """Probabilities, same shape as :attr:`log_probs`."""
        return np.exp(self.log_probs)

    @property
    def n_hypotheses(self) -> int:
        """Number of hypotheses ``N``."""
        return int(self.log_probs.shape[-1])

    @property
    def is_batched(self) -> bool:
        """Whether this is a batch of beliefs, shape ``(B, N)``."""
        return self.log_probs.ndim == 2

    @property
    def n_batch(self) -> int | None:
        """``B`` for a batch, ``None`` for a single belief."""
        return int(self.log_probs.shape[0]) if self.is_batched else None

    @property
    def shape(self) -> tuple[int, ...]:
        """``(N,)`` or ``(B, N)``."""
        return tuple(self.log_probs.shape)

    @property
    def support(self) -> NDArray[np.bool_]:
        """Hypotheses with non-zero belief."""
        return np.isfinite(self.log_probs)

    def __len__(self) -> int:
        if not self.is_batched:
            raise TypeError("a single Belief has no len(); use n_hypotheses")
        return int(self.log_probs.shape[0])

    def __getitem__(self, index: Any) -> Belief:
        """Row(s) of a batch: ``b[3]`` is a single belief, ``b[mask]`` a smaller batch."""
        if not self.is_batched:
            raise TypeError("only a batched Belief can be indexed")
        return Belief.from_normalized(self.log_probs[index])

    def __repr__(self) -> str:
        with np.printoptions(precision=4, threshold=8, edgeitems=3):
            return f"Belief(probs={self.probs!r})"


def _check_probs(
    name: str, probs: ArrayLike, n_hypotheses: int | None = None
) -> NDArray[np.float64]:
    p = as_float_array(name, probs, ndim=(1, 2))
    if n_hypotheses is not None and p.shape[-1] != n_hypotheses:
        raise InvalidProblem(
            f"{name}: expected the last axis to have {n_hypotheses} hypotheses, got shape {p.shape}"
        )
    if p.shape[-1] == 0:
        raise InvalidProblem(f"{name}: the hypothesis set is empty")
    check_finite(name, p)
    check_nonnegative(name, p)
    sums = p.sum(axis=-1)
    err = np.abs(np.atleast_1d(sums) - 1.0)
    if (err > BELIEF_TOL).any():
        row = int(np.argmax(err))
        where = f"{name}[{row}]" if p.ndim == 2 else name
        raise InvalidProblem(
            f"{where}: probabilities sum to {np.atleast_1d(sums)[row]:.12g}, must sum to 1 "
            f"within {BELIEF_TOL:g}"
        )
    return p / sums[..., None]


def as_probs(problem: _ProblemLike, belief: Belief | ArrayLike) -> NDArray[np.float64]:
    """Probabilities of shape ``(N,)`` or ``(B, N)`` from a Belief or a probability array."""
    if isinstance(belief, Belief):
        if belief.n_hypotheses != problem.n_hypotheses:
            raise InvalidProblem(
                f"belief: has {belief.n_hypotheses} hypotheses, the problem has "
                f"{problem.n_hypotheses}"
            )
        return belief.probs
    return _check_probs("belief", belief, problem.n_hypotheses)


def as_belief(problem: _ProblemLike, belief: Belief | ArrayLike) -> Belief:
    """A :class:`Belief` from a Belief or a probability array, checked against ``problem``."""
    if isinstance(belief, Belief):
        as_probs(problem, belief)  # shape check only
        return belief
    p = _check_probs("belief", belief, problem.n_hypotheses)
    with np.errstate(divide="ignore"):
        return Belief.from_normalized(np.log(p))


def update(problem: _ProblemLike, belief: Belief | ArrayLike, view: Any, outcome: Any) -> Belief:
    """Recursive Bayes: condition ``belief`` on observing ``outcome`` at ``view``.

    Parameters
    ----------
    problem : Problem
    belief : Belief or array-like of shape (N,) or (B, N)
    view : int, or int array of shape (B,) for a batch (a scalar applies to every row)
    outcome : the outcome in the model's representation (an int for tabular models), or one per
        row of a batch

    Returns
    -------
    Belief
        Same shape as ``belief``.

    Raises
    ------
    ImpossibleObservation
        If the outcome has probability zero under every hypothesis the belief still allows.

    Examples
    --------
    >>> import activeclass as ac
    >>> p = ac.Problem([[[0.9, 0.1], [0.1, 0.9]]])
    >>> ac.update(p, p.initial_belief(), 0, 0).probs
    array([0.9, 0.1])
    """
    b = as_belief(problem, belief)
    lp = b.log_probs
    model = problem.model
    if lp.ndim == 1:
        v = as_index_array("view", view, problem.n_views, what="view")
        if v.ndim != 0:
            raise InvalidProblem(
                f"view: a single belief takes one view, got shape {v.shape}; batch the belief"
            )
        o = model.check_outcomes("outcome", outcome, 1)
        if np.ndim(o) == 0:
            o = np.reshape(o, (1,))
        ll = model.log_likelihood(v.reshape(1), o)[0]
        new = lp + ll
        norm = logsumexp(new)
        if not np.isfinite(norm):
            raise ImpossibleObservation(
                f"outcome {outcome!r} at view {int(v)} has probability 0 under every hypothesis "
                f"the belief allows ({int(np.isfinite(lp).sum())} of {lp.size})"
            )
        return Belief.from_normalized(new - norm)
    n_batch = lp.shape[0]
    v = as_index_array("view", view, problem.n_views, what="view")
    v = np.broadcast_to(v, (n_batch,)) if v.ndim == 0 else v
    if v.shape != (n_batch,):
        raise InvalidProblem(
            f"view: expected shape ({n_batch},) for a batch of {n_batch}, got {v.shape}"
        )
    o = model.check_outcomes("outcome", outcome, n_batch)
    if np.ndim(o) == 0:
        o = np.broadcast_to(o, (n_batch,))
    if len(o) != n_batch:
        raise InvalidProblem(f"outcome: expected {n_batch} outcomes for the batch, got {len(o)}")
    new = lp + model.log_likelihood(v, o)
    norm = logsumexp(new)
    bad = ~np.isfinite(norm)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        raise ImpossibleObservation(
            f"batch row {row}: outcome {o[row]} at view {int(v[row])} has probability 0 under "
            "every hypothesis the belief allows"
        )
    return Belief.from_normalized(new - norm[:, None])
