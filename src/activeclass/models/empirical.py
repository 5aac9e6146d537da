"""The self-consistent score model: :class:`EmpiricalScoreModel`, whose planning outcomes are
held-out score vectors weighted by the likelihood that updates the belief (one model, exact
objectives; the alternative to :class:`~activeclass.models.softscore.SoftScoreModel`'s Monte
Carlo pairing of samples and a separately fitted likelihood).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._validation import as_float_array
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.models._mctable import stratified
from activeclass.models.feature import MonteCarloEstimate
from activeclass.models.scorelik import ScoreKDE, ScoreLikelihood, _check_scores
from activeclass.models.softscore import (
    ScoreModel,
    _check_model_args,
    _check_vectors,
    _pose_rows,
)

__all__ = ["EmpiricalScoreModel"]


class EmpiricalScoreModel(ScoreModel):
    """A score model whose planning outcomes and belief updates are one model.

    The outcome space the planner averages over is the set of ``n`` stored *atoms*: held-out
    outcome vectors ``z_j`` (classifier scores of training images the classifier did not see,
    or descriptors) with their held-out log-likelihood rows ``l_j(c, m)``, what the likelihood
    says of ``z_j`` under class ``c`` at view ``m`` without having been fitted on it (the
    leave-one-out rows of :meth:`ScoreKDE.log_likelihood_points`). Under ``(c, m)`` atom ``j``
    has probability

    .. math:: P(j \\mid c, m) = \\frac{w_j\\, e^{\\tau l_j(c, m)}}{Z_{c,m}}, \\qquad
              w_j = 1 \\Big/ \\operatorname{mean}_{c', m'} e^{\\tau l_j(c', m')}, \\qquad
              Z_{c,m} = \\sum_j w_j\\, e^{\\tau l_j(c, m)},

    the likelihood's density at the atoms over the atoms' own density ``1 / w_j`` (the mixture
    of all cells; an importance weight that makes the atoms a quadrature of every cell's law,
    and cancels any factor of the outcome alone, so a likelihood known up to ``const(o)`` is
    enough). A real observation ``o`` updates the belief by the same law extended off the
    atoms, ``log p(o | c, m) = tau * likelihood(o | c, m) - log Z_{c,m} + const(o)``, and an
    outcome equal to a stored atom is that atom (its held-out row): :meth:`sample` draws atoms
    from the table and :meth:`log_likelihood` scores them by it, so sampling, planning and
    updating are one model. Every objective is then an exact expectation over the table (no
    Monte Carlo; :meth:`atom_table` is the table): the
    gain is a mutual information, ``>= 0``, and ``I(C; O) <= I(H; O)`` exactly. Views differ
    through the likelihood only: a view-independent likelihood (:class:`PosteriorRatio`)
    makes every view equally informative here, as it truly is under that likelihood.

    Parameters
    ----------
    likelihood : ScoreLikelihood
        Scores real observations (``log_likelihood_all``).
    atoms : array-like of shape (n, D)
        Held-out outcome vectors; exact duplicates are dropped (a vector names one atom).
    atom_log_lik : array-like of shape (n, M, C)
        Their held-out log-likelihood rows (untempered), finite or ``-inf``.
    tau : float, default 1
        Tempering exponent, applied to both the atoms' rows and real observations.
    pose : {"known", "unknown"}, default "known"
        As in :class:`SoftScoreModel` (``h = c * M + s`` with unknown pose; view ``r`` shows
        view ``(s + r) mod M``).
    max_atoms : int, optional
        Keep at most this many atoms, evenly spaced in the given order (list them cell by cell
        and every cell keeps its share); the planning cost is linear in the atoms.

    Notes
    -----
    Cost: the table has ``M * n * N`` entries (``N = C`` or ``C * M``); one information gain is
    one pass over it, as for any :class:`~activeclass.TabularModel`: at ``N = 1,200`` with
    ``n = 1,200`` atoms that is ``1.7e7`` entries per belief, so large unknown-pose problems
    want ``max_atoms``.
    """

    def __init__(
        self,
        likelihood: ScoreLikelihood,
        atoms: ArrayLike,
        atom_log_lik: ArrayLike,
        *,
        tau: float = 1.0,
        pose: str = "known",
        max_atoms: int | None = None,
    ) -> None:
        from activeclass.observation import TabularModel

        _check_model_args(likelihood, tau, pose)
        z = _check_scores("atoms", atoms)
        m, c = likelihood.n_views, likelihood.n_classes
        if z.shape[1] != likelihood.n_dims or len(z) < 1:
            raise InvalidProblem(
                f"atoms: expected shape (n >= 1, {likelihood.n_dims}), got {z.shape}"
            )
        ll = as_float_array("atom_log_lik", atom_log_lik, ndim=3)
        if ll.shape != (len(z), m, c):
            raise InvalidProblem(f"atom_log_lik: expected shape {(len(z), m, c)}, got {ll.shape}")
        if np.isnan(ll).any() or np.isposinf(ll).any():
            raise InvalidProblem("atom_log_lik: contains NaN or +inf")
        _, first = np.unique(z, axis=0, return_index=True)
        keep = np.sort(first)
        if max_atoms is not None:
            if isinstance(max_atoms, bool) or int(max_atoms) != max_atoms or max_atoms < 1:
                raise InvalidArgument(f"max_atoms: expected an integer >= 1, got {max_atoms!r}")
            if len(keep) > max_atoms:
                keep = keep[np.linspace(0, len(keep) - 1, int(max_atoms)).round().astype(np.intp)]
        z, ll = z[keep], ll[keep]
        r = tau * ll  # (n, M, C)
        top = r.max(axis=(1, 2), keepdims=True)
        if not np.isfinite(top).all():
            bad = int(np.flatnonzero(~np.isfinite(top.ravel()))[0])
            raise InvalidProblem(
                f"atom_log_lik[{bad}]: -inf under every (view, class); the atom is impossible"
            )
        # log w_j + tau l_j: the row over the atoms' own mixture density
        log_w = -(np.log(np.exp(r - top).mean(axis=(1, 2), keepdims=True)) + top)
        lr = r + log_w
        log_z = _logsumexp0(lr)  # (M, C): log Z_{c,m}
        if not np.isfinite(log_z).all():
            mm, cc = (int(i[0]) for i in np.nonzero(~np.isfinite(log_z)))
            raise InvalidProblem(f"atom_log_lik: no atom is possible under class {cc} at view {mm}")
        table = np.exp(lr - log_z[None]).transpose(1, 0, 2)  # (M, n, C): P(j | c, m)
        table /= table.sum(axis=1, keepdims=True)
        self._lik = likelihood
        self._tau = float(tau)
        self._pose = pose
        self._m, self._c = m, c
        self._n = c * m if pose == "unknown" else c
        self._atoms = z
        self._atoms.setflags(write=False)
        self._atom_ll = ll
        self._log_z = log_z
        self._index = {row.tobytes(): j for j, row in enumerate(z)}
        if pose == "unknown":
            rr = np.arange(m)
            shifted = table[(rr[None, :] + rr[:, None]) % m]  # [r, s, j, c]
            table = shifted.transpose(0, 2, 3, 1).reshape(m, len(z), c * m)
        self._table = TabularModel(np.ascontiguousarray(table))

    # -- shape (the rest in ScoreModel) ----------------------------------------------
    @property
    def n_atoms(self) -> int:
        """Number of atoms ``n`` (the planning outcomes of every view)."""
        return len(self._atoms)

    @property
    def atoms(self) -> NDArray[np.float64]:
        """Read-only ``(n, D)`` atom vectors."""
        return self._atoms

    def atom_table(self) -> Any:
        """The ``(M, n, N)`` :class:`~activeclass.TabularModel` over the atoms: ``P(j | h, m)``."""
        return self._table

    def with_tau(self, tau: float) -> EmpiricalScoreModel:
        """The same model with another tempering exponent."""
        return EmpiricalScoreModel(self._lik, self._atoms, self._atom_ll, tau=tau, pose=self._pose)

    def with_pose(self, pose: str) -> EmpiricalScoreModel:
        """The same model for the other pose setting."""
        return EmpiricalScoreModel(self._lik, self._atoms, self._atom_ll, tau=self._tau, pose=pose)

    def __repr__(self) -> str:
        return (
            f"EmpiricalScoreModel(n_views={self._m}, n_classes={self._c}, pose={self._pose!r}, "
            f"n_atoms={self.n_atoms}, tau={self._tau:g})"
        )

    # -- protocol ----------------------------------------------------------------------------
    def check_outcomes(self, name: str, outcomes: Any, n: int) -> NDArray[np.float64]:
        """Vectors of shape ``(D,)`` (one for all ``n``) or ``(n, D)``, finite."""
        return _check_vectors(name, outcomes, n, self._lik.n_dims)

    def _known_rows(self, o: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(B, M, C)`` log-likelihood of outcomes under every (view, class), up to const(o)."""
        idx = np.array([self._index.get(row.tobytes(), -1) for row in o], dtype=np.intp)
        out = np.empty((len(o), self._m, self._c))
        atom = idx >= 0
        if atom.any():  # a stored atom: its row of the table (log P(j | c, m) + log w_j)
            out[atom] = self._tau * self._atom_ll[idx[atom]] - self._log_z[None]
        if (~atom).any():
            out[~atom] = self._tau * self._lik.log_likelihood_all(o[~atom]) - self._log_z[None]
        return out

    def log_likelihood(self, views: NDArray[np.intp], outcomes: Any) -> NDArray[np.float64]:
        """``(B, N)`` ``log p(o_b | h, view_b)`` up to a term in ``o_b`` alone."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        o = np.ascontiguousarray(np.asarray(outcomes, dtype=np.float64).reshape(len(v), -1))
        return _pose_rows(self._known_rows(o), v, self._pose)

    def sample(
        self, views: NDArray[np.intp], hypotheses: NDArray[np.intp], *, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        """Atom vectors ``views.shape + (D,)``, atom ``j`` with probability ``P(j | h, view)``."""
        j = self._table.sample(views, hypotheses, rng=rng)
        return self._atoms[j]

    def sample_log_likelihood(
        self,
        views: NDArray[np.intp],
        hypotheses: NDArray[np.intp],
        *,
        rng: np.random.Generator,
        columns: NDArray[np.intp] | None = None,
    ) -> NDArray[np.float64]:
        """``(B, N)`` log-likelihood rows of one atom drawn per (view, hypothesis) pair; with
        ``columns`` (hypothesis indices ``(K,)``) only those, ``(B, K)``, from the same draws."""
        v = np.asarray(views, dtype=np.intp).reshape(-1)
        j = self._table.sample(v, np.asarray(hypotheses, dtype=np.intp).reshape(-1), rng=rng)
        table = self._table.log_likelihood_table
        if columns is not None:
            col = np.asarray(columns, dtype=np.intp)[None, :]
            return np.asarray(table[v[:, None], j[:, None], col])
        return np.asarray(table[v, j])

    def information_gain(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Exact ``I(H; O_m | b)`` over the atoms, ``(M,)`` or ``(B, M)``."""
        out: NDArray[np.float64] = self._table.information_gain(probs)
        return out

    def class_information_gain(
        self, probs: NDArray[np.float64], classes: ArrayLike
    ) -> NDArray[np.float64]:
        """Exact ``I(C; O_m | b)`` over the atoms for the partition ``classes`` ``(N,)``."""
        return self._table.class_information_gain(probs, np.asarray(classes, dtype=np.intp))

    def expected_loss_after(
        self, probs: NDArray[np.float64], loss: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Exact expected Bayes risk after each view under ``loss`` ``(D, N)``."""
        return self._table.expected_loss_after(probs, loss)

    def information_gain_with_se(
        self,
        probs: ArrayLike,
        *,
        n_samples: int,
        rng: np.random.Generator,
        classes: ArrayLike | None = None,
    ) -> MonteCarloEstimate:
        """A Monte Carlo estimate of the gain, with its standard error, from atoms drawn from
        the model (stratified by hypothesis): it converges to :meth:`information_gain` (or, with
        ``classes``, :meth:`class_information_gain`) as ``n_samples`` grows.

        Parameters
        ----------
        probs : array-like of shape (N,)
        n_samples : int
            Atoms drawn per (view, hypothesis), at least 2.
        rng : numpy.random.Generator
        classes : array-like of int, shape (N,), optional
            Estimate the information about this partition.
        """
        p = as_float_array("probs", probs, ndim=1)
        if p.shape != (self._n,):
            raise InvalidProblem(f"probs: expected shape ({self._n},), got {p.shape}")
        if int(n_samples) != n_samples or n_samples < 2:
            raise InvalidArgument(f"n_samples: expected an integer >= 2, got {n_samples!r}")
        s = int(n_samples)
        log_l = self._table.log_likelihood_table  # (M, n, N)
        m, n = self._m, self._n
        v = np.repeat(np.arange(m), n * s)
        h = np.tile(np.repeat(np.arange(n), s), m)
        j = self._table.sample(v, h, rng=rng)
        ll = log_l[v, j].reshape(m, n, s, n)  # log P(o_{m,h,s} | h', m)
        table = np.ascontiguousarray(ll.transpose(0, 3, 1, 2))  # (M, N', N, S)
        cls = None if classes is None else np.asarray(classes, dtype=np.intp)
        if cls is not None and cls.shape != (n,):
            raise InvalidArgument(f"classes: expected shape ({n},), got {cls.shape}")
        value, se = stratified(table, p / p.sum(), None, cls)
        return MonteCarloEstimate(value, se, np.zeros(m, dtype=bool), s)

    @classmethod
    def from_kde(
        cls,
        kde: ScoreKDE,
        *,
        tau: float = 1.0,
        pose: str = "known",
        max_atoms: int | None = None,
    ) -> EmpiricalScoreModel:
        """The model of a :class:`ScoreKDE`: its points as atoms, their leave-one-out rows
        (with ``max_atoms``, evenly spaced after ordering them by class and view)."""
        order = np.lexsort((kde.view, kde.label))
        return cls(
            kde,
            kde.points[order],
            kde.log_likelihood_points()[order],
            tau=tau,
            pose=pose,
            max_atoms=max_atoms,
        )


def _logsumexp0(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``log sum exp`` over axis 0 (``-inf`` where every entry is ``-inf``)."""
    top = x.max(axis=0)
    safe = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        out: NDArray[np.float64] = np.log(np.exp(x - safe[None]).sum(axis=0)) + safe
    return out
