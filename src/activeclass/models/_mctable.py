"""The Monte Carlo table of a score model, and its objectives without building it whole.

A score model's planning objectives average over stored outcome samples ``o_{m,h,s}`` (``S``
per view and hypothesis) the entropy of the posterior each would give, so they read the table
``T[m, h', h, s] = log p(o_{m,h,s} | h', m)`` of shape ``(M, N, N, S)``. With unknown pose the
hypotheses are ``h = c * M + s0`` (class ``c`` first seen at view ``s0``) and action ``r`` shows
view ``(s0 + r) mod M``, so ``T`` is the per-(view, class) table
``ll[a, c, j, v, c'] = log p(sample j of (a, c) | c', v)`` of shape ``(M, C, S, M, C)`` read
``M`` times, once per rotation:

.. math:: T[r, (c', s'), (c, s), j] = ll[(r + s) \\bmod M,\\ c,\\ j,\\ (r + s') \\bmod M,\\ c'].

:class:`PoseTable` keeps ``ll`` (``N^2 S`` numbers, ``1/M`` of ``T``) and gives what the
objectives need: a sub-table over a belief's support (:meth:`PoseTable.sub`, the same numbers
as ``T[:, sup][:, :, sup]``), rows of ``T`` (:meth:`PoseTable.rows`), ``T`` itself for a
reference (:meth:`PoseTable.full`) and, for a belief spread over many hypotheses, the
posterior entropies of every (rotation, outcome) from matrix products
(:meth:`PoseTable.dense_terms`). Writing ``x_{h'} = \\Lambda_o[v, c'] b(h')`` for the
unnormalized posterior of outcome ``o`` (``\\Lambda`` the likelihoods, shifted per outcome so
that their largest is 1), rotation ``r`` pairs column ``(v, c')`` of ``\\Lambda_o`` with the
belief of ``(c', (v - r) mod M)``; with ``R_r[(v, c')] = b(c', (v - r) \\bmod M)``,

.. math:: z = \\Lambda R_r, \\qquad \\sum_{h'} x \\log x = (\\Lambda \\circ \\log \\Lambda) R_r
          + \\Lambda (R_r \\circ \\log R_r), \\qquad
          \\mathbb{H}(\\text{post}) = \\log z - \\frac{1}{z} \\sum_{h'} x \\log x,

three products of the ``(M C S, M C)`` likelihood block with the ``(M C, M)`` rotated beliefs
(all rotations, and a batch of beliefs, in one product each). About the class,
``e_{c'} = \\sum_v \\Lambda_o[v, c'] R_r[v, c']`` is one batched product over the classes and
``\\mathbb{H}(\\text{post}_C) = \\log z + \\sum_{c'} -e_{c'} \\log e_{c'} / z``. The exact
log-space computation (:func:`stratified_terms`) is the reference; an outcome so unlikely
under the belief that ``z`` nears the smallest double is recomputed that way.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import entr

from activeclass._classes import class_groups
from activeclass.observation import check_table_size

__all__ = [
    "PoseTable",
    "TableProducts",
    "log_mass_entropy",
    "reduce_terms",
    "shifted_exp",
    "shifted_likelihoods",
    "stratified",
    "stratified_terms",
]

#: ``z`` below this (the likelihoods of the belief's hypotheses under an outcome, relative to
#: the outcome's most likely hypothesis) is recomputed in log space: products near the
#: smallest normal double lose digits.
_TINY = 1e-250
#: Bound the temporaries of one product to about this many floats.
_CHUNK = 1 << 22
#: Floats of each per-class temporary of the class path of :meth:`PoseTable.dense_terms`
#: (256 KiB: a block of rows stays in the core's cache while the classes are summed).
_CACHE = 1 << 15
#: ``x log x`` is read as ``x log max(x, _LOG_FLOOR)``: exactly 0 at ``x = 0``, and off by
#: under ``1e-297`` for the subnormal ``x`` below it.
_LOG_FLOOR = 1e-300


def shifted_exp(
    joint: NDArray[np.float64], axis: int | tuple[int, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(ex, z)`` of log masses ``joint`` over the hypotheses along ``axis``: ``joint`` is
    shifted in place so its largest is 0 (a row that is all ``-inf`` stays as it is) and
    clamped at ``-745`` (``exp(-745)`` is the smallest double: it keeps ``0 * -inf`` out of the
    sums), ``ex = exp(joint)`` and ``z`` its sum along ``axis``."""
    top = joint.max(axis=axis, keepdims=True)
    joint -= np.where(np.isfinite(top), top, 0.0)
    np.maximum(joint, -745.0, out=joint)
    ex = np.exp(joint)
    return ex, ex.sum(axis=axis)


def log_mass_entropy(joint: NDArray[np.float64], axis: int) -> NDArray[np.float64]:
    """The entropy of the distribution whose log masses (up to a constant) are ``joint`` along
    ``axis``: ``log z - sum ex * joint / z`` after :func:`shifted_exp` (``joint`` is shifted in
    place)."""
    ex, z = shifted_exp(joint, axis)
    out: NDArray[np.float64] = np.log(z) - (ex * joint).sum(axis=axis) / z
    return out


def shifted_likelihoods(a: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(lik, xlogx)`` of log-likelihood rows ``a`` ``(..., n)``: each row shifted so that its
    largest is 0 (a row all ``-inf`` as it is) and clamped at ``-745``, ``lik = exp`` of it and
    ``xlogx = lik * shifted`` (``x log x`` of ``lik``): the blocks of the products paths."""
    top = a.max(axis=-1, keepdims=True)
    d = np.maximum(a - np.where(np.isfinite(top), top, 0.0), -745.0)
    lik = np.exp(d)
    return lik, lik * d


def stratified_terms(
    table: NDArray[np.float64],
    b: NDArray[np.float64],
    loss: NDArray[np.float64] | None,
    classes: NDArray[np.intp] | None = None,
) -> NDArray[np.float64]:
    """The terms of the stratified Monte Carlo objective for one belief ``b`` (K,) over a
    ``(M, K, K, S)`` table, ``(M, K, S)``: ``H(b) - H(post)`` per (view, stratum, sample); with
    ``classes`` (K,), the same about the class; with ``loss`` ``(D, K)``, the Bayes risk of
    the posterior. The reference every fast path is tested against."""
    with np.errstate(divide="ignore"):
        joint = table + np.log(b)[None, :, None, None]  # (M, K', K, S)
    ex, z = shifted_exp(joint, 1)  # z: (M, K, S)
    if loss is None and classes is not None:
        order, starts = class_groups(classes)
        ec = np.add.reduceat(ex[:, order], starts, axis=1)  # (M, C', K, S) class masses
        # H(post_C) = log z - sum_c e_c log e_c / z  (e_c the class sums of ex, z their total)
        h_post = np.log(z) + entr(ec).sum(axis=1) / z
        bc = np.add.reduceat(b[order], starts)
        return np.asarray(entr(bc).sum() - h_post)
    if loss is None:
        # H(post) = log z - sum_k' ex * joint / z  (joint <= 0 after the shift)
        h_post = np.log(z) - np.einsum("jkhs,jkhs->jhs", ex, joint) / z
        return np.asarray(entr(b).sum() - h_post)
    return np.asarray(np.einsum("dk,jkhs->jhsd", loss, ex).min(axis=-1) / z)


def reduce_terms(
    term: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Value and standard error per view of terms ``(..., M, K, S)`` stratified by ``b``
    ``(..., K)``: ``sum_h b(h) mean_s term`` and ``sqrt(sum_h b(h)^2 var_s term / S)``."""
    s = term.shape[-1]
    mean = term.mean(axis=-1)  # (..., M, K)
    var = term.var(axis=-1, ddof=1) if s > 1 else np.zeros_like(mean)
    bb = b[..., None, :]
    return (bb * mean).sum(axis=-1), np.sqrt((bb * bb * var).sum(axis=-1) / s)


def stratified(
    table: NDArray[np.float64],
    b: NDArray[np.float64],
    loss: NDArray[np.float64] | None,
    classes: NDArray[np.intp] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Stratified Monte Carlo for one belief ``b`` (K,) over a ``(M, K, K, S)`` table: value
    and standard error per view (:func:`stratified_terms`, :func:`reduce_terms`)."""
    return reduce_terms(stratified_terms(table, b, loss, classes), b)


class TableProducts:
    """A known-pose ``(M, N', K, S)`` table's objectives by matrix products.

    Rows ``(h, s)`` of view ``m`` hold ``T[m, :, h, s]``, shifted so their largest is 0; with
    ``L`` their exponentials, the posterior entropies of every view, stratum and sample of a
    batch of beliefs ``R`` ``(N', B)`` are ``log z - (1/z) sum x log x`` with ``z = L R`` and
    ``sum x log x = (L o log L) R + L (R o log R)``: three products per view (the module
    docstring's identity without the rotations), where the table path takes an exponential per
    element and belief. An outcome nearly impossible under a belief (``z < _TINY``) is
    recomputed in log space.
    """

    def __init__(self, table: NDArray[np.float64]) -> None:
        m, n2, k, s = table.shape
        self._table = table
        a = table.transpose(0, 2, 3, 1).reshape(m, k * s, n2)  # [m, (h, s), h']
        self._lik, self._xlogx = shifted_likelihoods(a)

    def terms(self, probs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``H(b) - H(post)`` of every view, stratum and sample, ``(B, M, K, S)``, for beliefs
        ``probs`` ``(B, N')``; the terms of strata a belief does not hold are 0."""
        m, _, k, s = self._table.shape
        step = max(1, _CHUNK // (m * k * s))
        if len(probs) > step:  # bound the (M, K S, B) temporaries
            return np.concatenate(
                [self.terms(probs[i : i + step]) for i in range(0, len(probs), step)]
            )
        r = np.ascontiguousarray(probs.T)  # (N', B)
        with np.errstate(divide="ignore", invalid="ignore"):
            rlogr = np.where(r > 0, r * np.log(r), 0.0)
        zz = self._lik @ r  # (M, K S, B)
        g = self._xlogx @ r + self._lik @ rlogr
        with np.errstate(divide="ignore", invalid="ignore"):
            h_post = np.log(zz) - g / zz
        h_prior = entr(probs).sum(axis=1)
        terms = np.ascontiguousarray(
            (h_prior - h_post).reshape(m, k, s, -1).transpose(3, 0, 1, 2)
        )  # (B, M, K, S)
        held = probs[:, None, :, None] > 0
        bad = ~np.isfinite(terms) | (zz < _TINY).reshape(m, k, s, -1).transpose(3, 0, 1, 2)
        bad &= held
        terms[~np.broadcast_to(held, terms.shape)] = 0.0
        for bi, mi, hi, ji in zip(*np.nonzero(bad), strict=True):
            p = probs[bi]
            with np.errstate(divide="ignore"):
                joint = self._table[mi, :, hi, ji] + np.log(p)
            terms[bi, mi, hi, ji] = entr(p).sum() - log_mass_entropy(joint, 0)
        return terms

    def stratum_terms(
        self, probs: NDArray[np.float64], hypotheses: NDArray[np.intp]
    ) -> NDArray[np.float64]:
        """``(B, M)``: per belief ``probs[i]``, the mean over the samples of hypothesis
        ``hypotheses[i]`` of ``H(b) - H(post)`` at every view, by products (a multiply-add
        per element where the log-space path takes an exponential); a history with an
        outcome nearly impossible under its belief is recomputed in log space."""
        m, n2, k, s = self._table.shape
        out = np.empty((len(probs), m))
        step = max(1, _CHUNK // (m * s * n2))
        lik = self._lik.reshape(m, k, s, n2)
        xlogx = self._xlogx.reshape(m, k, s, n2)
        for i in range(0, len(probs), step):
            pb, hb = probs[i : i + step], hypotheses[i : i + step]
            with np.errstate(divide="ignore", invalid="ignore"):
                plogp = np.where(pb > 0, pb * np.log(pb), 0.0)
            rows = lik[:, hb]  # (M, k, S, N')
            z = np.einsum("mksn,kn->kms", rows, pb)
            g = np.einsum("mksn,kn->kms", xlogx[:, hb], pb) + np.einsum("mksn,kn->kms", rows, plogp)
            with np.errstate(divide="ignore", invalid="ignore"):
                h_post = np.log(z) - g / z
            t = entr(pb).sum(axis=1)[:, None, None] - h_post  # (k, M, S)
            for j in np.flatnonzero(~(np.isfinite(t) & (z >= _TINY)).all(axis=(1, 2))):
                with np.errstate(divide="ignore"):
                    joint = self._table[:, :, hb[j], :].transpose(0, 2, 1) + np.log(pb[j])
                t[j] = entr(pb[j]).sum() - log_mass_entropy(joint, -1)  # (M, S)
            out[i : i + step] = t.mean(axis=2)
        return out


class PoseTable:
    """The unknown-pose Monte Carlo table, kept as its ``(M, C, S, M, C)`` generator.

    Parameters
    ----------
    log_lik : ndarray of shape (M, C, S, M, C)
        ``log_lik[a, c, j, v, c']``: log-likelihood (tempered) of sample ``j`` of class ``c``
        at view ``a`` under class ``c'`` at view ``v``.
    """

    def __init__(self, log_lik: NDArray[np.float64]) -> None:
        m, c, s = log_lik.shape[:3]
        self._ll = np.ascontiguousarray(log_lik)
        self._ll.setflags(write=False)
        self._m, self._c, self._s = m, c, s
        self._blocks: dict[str, NDArray[np.float64]] = {}

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """``(M, N, N, S)`` of the table it stands for."""
        n = self._m * self._c
        return (self._m, n, n, self._s)

    @property
    def classes(self) -> NDArray[np.intp]:
        """``(N,)`` class of every hypothesis, ``h // M``."""
        return np.arange(self._m * self._c, dtype=np.intp) // self._m

    def sub(
        self, sup: NDArray[np.intp], views: NDArray[np.intp] | None = None
    ) -> NDArray[np.float64]:
        """``T[views][:, sup][:, :, sup]``, shape ``(V, K, K, S)`` (``views`` default all),
        laid out in memory as ``(K, K, V, S)``, as numpy lays out ``T[:, sup[:, None], sup]``:
        reductions over it then add in the same order, to the same bits."""
        m = self._m
        r = np.arange(m) if views is None else np.asarray(views, dtype=np.intp)
        c, s0 = sup // m, sup % m
        a = (r[None, None, :, None] + s0[None, :, None, None]) % m  # view of the stratum
        v = (r[None, None, :, None] + s0[:, None, None, None]) % m  # view under h'
        jj = np.arange(self._s)[None, None, None, :]
        out: NDArray[np.float64] = self._ll[
            a, c[None, :, None, None], jj, v, c[:, None, None, None]
        ]  # (K', K, V, S)
        return out.transpose(2, 0, 1, 3)

    def full(self) -> NDArray[np.float64]:
        """The whole ``(M, N, N, S)`` table (checked against
        :data:`~activeclass.observation.MAX_TABLE_ELEMENTS` first)."""
        check_table_size("pose='unknown'", self.shape, "the Monte Carlo table")
        return np.ascontiguousarray(self.sub(np.arange(self.shape[1], dtype=np.intp)))

    def rows(
        self,
        views: NDArray[np.intp],
        hypotheses: NDArray[np.intp],
        samples: NDArray[np.intp],
        columns: NDArray[np.intp] | None = None,
    ) -> NDArray[np.float64]:
        """``T[views, :, hypotheses, samples]``, shape ``(B, N)``; with ``columns`` (hypothesis
        indices ``(K,)``) only those, ``(B, K)``: the same numbers, read without the rest."""
        m = self._m
        v = np.asarray(views, dtype=np.intp)[:, None, None]
        h = np.asarray(hypotheses, dtype=np.intp)[:, None, None]
        j = np.asarray(samples, dtype=np.intp)[:, None, None]
        a = (v + h % m) % m
        if columns is not None:
            col = np.asarray(columns, dtype=np.intp)[None, None, :]
            out = self._ll[a, h // m, j, (v + col % m) % m, col // m]  # (B, 1, K)
            return np.ascontiguousarray(out[:, 0])
        vv = (v + np.arange(m)[None, None, :]) % m  # (B, 1, M): view of h' = (c', s')
        cc = np.arange(self._c)[None, :, None]
        out = self._ll[a, h // m, j, vv, cc]  # (B, C, M)
        return np.ascontiguousarray(out.reshape(len(out), -1))

    # -- the dense path --------------------------------------------------------------------
    def _block(self, name: str) -> NDArray[np.float64]:
        """``"lik"``, ``"xlogx"``: ``(M C S, M C)`` shifted likelihoods and ``x log x`` of them;
        ``"class"``: the likelihoods as ``(C, M C S, M)`` (class first), built on first use."""
        if name not in self._blocks:
            m, c, s = self._m, self._c, self._s
            if name == "class":
                lik = self._block("lik").reshape(m * c * s, m, c)
                self._blocks[name] = np.ascontiguousarray(lik.transpose(2, 0, 1))
            else:
                lik, xlogx = shifted_likelihoods(self._ll.reshape(m * c * s, m * c))
                self._blocks["lik"] = lik
                self._blocks["xlogx"] = xlogx
        return self._blocks[name]

    def dense_terms(self, probs: NDArray[np.float64], by_class: bool) -> NDArray[np.float64]:
        """``H(b) - H(post)`` (``by_class``: about the class ``h // M``) of every view, stratum
        and sample, ``(B, M, N, S)``, for beliefs ``probs`` ``(B, N)`` by matrix products (see
        the module docstring); the same numbers as :func:`stratified_terms` over :meth:`full`
        to rounding.

        About the class, each belief reads only the classes it holds (``C'`` of them), as
        outcomes (its strata) and as posterior terms: the others' terms are exact zeros, so a
        belief costs ``C'^2 M^2 S`` products and logarithms instead of ``C^2 M^2 S``."""
        if by_class:
            return np.stack([self._class_terms(b) for b in probs])
        m, c, s = self._m, self._c, self._s
        n_out, n = m * c * s, m * c
        step = max(1, _CHUNK // (n_out * m))
        if len(probs) > step:  # bound the (M C S, B M) temporaries
            return np.concatenate(
                [self.dense_terms(probs[i : i + step], False) for i in range(0, len(probs), step)]
            )
        b_n = len(probs)
        rot = (np.arange(m)[:, None] - np.arange(m)[None, :]) % m  # [v, r] -> s'
        rv = probs.reshape(b_n, c, m)[:, :, rot]  # (B, C, M_v, M_r): b(c', (v - r) % M)
        lik, xlogx = self._block("lik"), self._block("xlogx")
        r = np.ascontiguousarray(rv.transpose(2, 1, 0, 3).reshape(n, b_n * m))
        with np.errstate(divide="ignore", invalid="ignore"):
            rlogr = np.where(r > 0, r * np.log(r), 0.0)
        zz = lik @ r  # (n_out, B * M)
        g = xlogx @ r + lik @ rlogr
        with np.errstate(divide="ignore", invalid="ignore"):
            h_post = (np.log(zz) - g / zz).reshape(n_out, b_n, m)
        z = zz.reshape(n_out, b_n, m)
        h_prior = entr(probs).sum(axis=1)
        terms = self._strata(h_prior[None, :, None] - h_post)  # (B, M, N, S)
        self._fix_tiny(terms, probs, False, self._strata(z < _TINY))
        return terms

    def _class_terms(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`dense_terms` about the class of one belief ``p`` ``(N,)``, ``(M, N, S)``."""
        m, c, s = self._m, self._c, self._s
        held = np.flatnonzero(p.reshape(c, m).sum(axis=1) > 0)
        k = len(held)
        blocks = self._block("class")  # (C', n_out, M_v), rows (a, c, j)
        if k < c:  # the held classes' rows and columns
            b5 = blocks.reshape(c, m, c, s, m)  # one gather (two takes copy twice as much)
            sel = b5[held[:, None, None], np.arange(m)[None, :, None], held[None, None, :]]
            blocks = sel.reshape(k, m * k * s, m)
        rot = (np.arange(m)[:, None] - np.arange(m)[None, :]) % m  # [v, r] -> s'
        rc = np.ascontiguousarray(p.reshape(c, m)[held][:, rot])  # (C', M_v, M_r)
        n_out = m * k * s
        h_post = np.empty((n_out, 1, m))
        z = np.empty((n_out, 1, m))
        # one class at a time over a block of rows that stays in cache: e_c' (rows, M_r), its
        # sum z and sum e log e accumulate in place (the (C', rows, M_r) products are never
        # held; the class sums add in the order of a sum over that axis)
        step = max(1, _CACHE // m)
        e, lg = np.empty((2, min(step, n_out), m))
        for i in range(0, n_out, step):
            rows = min(step, n_out - i)
            ei, li = e[:rows], lg[:rows]
            zi = np.zeros((rows, m))
            acc = np.zeros((rows, m))
            for j in range(k):
                np.matmul(blocks[j, i : i + rows], rc[j], out=ei)
                zi += ei
                np.maximum(ei, _LOG_FLOOR, out=li)  # 0 log 0 = 0 (and e >= 0)
                np.log(li, out=li)
                li *= ei
                acc += li
            with np.errstate(divide="ignore", invalid="ignore"):
                h_post[i : i + rows, 0] = np.log(zi) - acc / zi
            z[i : i + rows, 0] = zi
        h_prior = entr(p.reshape(c, m).sum(axis=1)).sum()
        cols = (held[:, None] * m + np.arange(m)[None, :]).ravel()  # the held classes' strata
        terms = np.zeros((1, m, m * c, s))
        terms[:, :, cols] = self._strata(h_prior - h_post, k)
        tiny = np.zeros(terms.shape, dtype=bool)
        tiny[:, :, cols] = self._strata(z < _TINY, k)
        self._fix_tiny(terms, p[None], True, tiny)
        return terms[0]

    def stratum_gains(
        self, probs: NDArray[np.float64], hypotheses: NDArray[np.intp], by_class: bool
    ) -> NDArray[np.float64]:
        """``(B, M)``: per belief ``probs[i]``, the mean over the samples of hypothesis
        ``hypotheses[i]`` of ``H(b) - H(post)`` (``by_class``: about the class ``h // M``) at
        every action; :func:`stratified_terms` of that one stratum, to rounding.

        Hypothesis ``(c, s0)`` seen by action ``r`` shows view ``a = (r + s0) mod M``, and its
        sample ``j``'s log-likelihood under ``(c', s')`` is ``ll[a, c, j, (r + s') mod M, c']``:
        the slab ``ll[a, c, j]`` read at view ``u = (r + s') mod M``. So the belief is rotated
        instead of the slab (``b(c', (u - r) mod M)`` beside ``ll[a, c, j, u, c']``) and each
        history's rows are ``M`` contiguous slabs, not a gather over every hypothesis.
        """
        m, c, s = self._m, self._c, self._s
        out = np.empty((len(probs), m))
        r = np.arange(m)
        u_minus_r = (r[None, :] - r[:, None]) % m  # [r, u] -> (u - r) mod M
        step = max(1, _CHUNK // (m * s * m * c))
        for i in range(0, len(probs), step):
            pb, hb = probs[i : i + step], hypotheses[i : i + step]
            k = len(pb)
            a = (r[None, :] + (hb % m)[:, None]) % m  # (k, M_r) view of the stratum's samples
            if by_class:
                # the class masses by products of the shifted likelihoods with the rotated
                # belief: a multiply-add per element where the log-space path takes an
                # exponential, and a logarithm per class; an outcome nearly impossible under
                # the belief (z < _TINY) takes the log-space path below
                lik = self._block("lik").reshape(m, c, s, m, c)[a, (hb // m)[:, None]]
                rot_p = pb.reshape(k, c, m)[:, :, u_minus_r].transpose(0, 2, 3, 1)
                e = np.einsum("krjuc,kruc->krjc", lik, rot_p)  # (k, M_r, S, C)
                z = e.sum(axis=-1)
                ok = (z >= _TINY).all(axis=(1, 2))
                with np.errstate(divide="ignore", invalid="ignore"):
                    h_post = np.log(z) + entr(e).sum(axis=-1) / z
                h_prior = entr(pb.reshape(k, c, m).sum(axis=2)).sum(axis=1)
                out[i : i + step][ok] = (h_prior[:, None, None] - h_post).mean(axis=2)[ok]
                if ok.all():
                    continue
                bad = np.flatnonzero(~ok)
                pb, hb, a, k = pb[bad], hb[bad], a[bad], len(bad)
            else:
                bad = np.arange(k)
            slabs = self._ll[a, (hb // m)[:, None]]  # (k, M_r, S, M_u, C)
            with np.errstate(divide="ignore"):
                logb = np.log(pb).reshape(k, c, m)
            rot = logb[:, :, u_minus_r].transpose(0, 2, 3, 1)  # (k, M_r, M_u, C)
            joint = slabs + rot[:, :, None]
            ex, z = shifted_exp(joint, (-2, -1))  # z: (k, M_r, S)
            if by_class:
                h_post = np.log(z) + entr(ex.sum(axis=-2)).sum(axis=-1) / z
                h_prior = entr(pb.reshape(k, c, m).sum(axis=2)).sum(axis=1)
            else:
                h_post = np.log(z) - (ex * joint).sum(axis=(-2, -1)) / z
                h_prior = entr(pb).sum(axis=1)
            out[i + bad] = (h_prior[:, None, None] - h_post).mean(axis=2)
        return out

    def _strata(self, per_outcome: NDArray[Any], c: int | None = None) -> NDArray[Any]:
        """``(n_out, B, M_r)`` values per outcome ``(a, c, j)`` and rotation -> ``(B, M_r, N,
        S)`` per stratum ``(c, s)``: rotation ``r`` draws stratum ``(c, s)``'s samples at view
        ``a = (r + s) mod M`` (over ``c`` classes: all, or a belief's held ones)."""
        m, s = self._m, self._s
        c = self._c if c is None else c
        b_n = per_outcome.shape[1]
        t = per_outcome.reshape(m, c, s, b_n, m).transpose(3, 4, 0, 1, 2)  # (B, M_r, M_a, C, S)
        r = np.arange(m)
        a = (r[:, None] + r[None, :]) % m  # [r, s0] -> a
        out = t[:, r[:, None], a]  # (B, M_r, M_s0, C, S)
        return np.ascontiguousarray(out.transpose(0, 1, 3, 2, 4)).reshape(b_n, m, m * c, s)

    def _fix_tiny(
        self,
        terms: NDArray[np.float64],
        probs: NDArray[np.float64],
        by_class: bool,
        tiny: NDArray[np.bool_],
    ) -> None:
        """Recompute in log space the terms of a stratum the belief holds whose outcome is
        nearly impossible under the belief (``z < _TINY``, or not finite); zero the terms of
        strata the belief does not hold (their weight is 0)."""
        m, c = self._m, self._c
        held = probs[:, None, :, None] > 0  # (B, 1, N, 1)
        bad = (~np.isfinite(terms) | tiny) & held
        terms[~np.broadcast_to(held, terms.shape)] = 0.0
        if not bad.any():
            return
        bi, ri, hi, ji = np.nonzero(bad)
        for i in range(0, len(bi), max(1, _CHUNK // (m * c))):
            sl = slice(i, i + max(1, _CHUNK // (m * c)))
            b, r, h, j = bi[sl], ri[sl], hi[sl], ji[sl]
            p = probs[b]
            with np.errstate(divide="ignore"):
                joint = self.rows(r, h, j) + np.log(p)
            ex, zz = shifted_exp(joint, 1)
            if by_class:
                ec = ex.reshape(len(b), c, m).sum(axis=2)
                h_post = np.log(zz) + entr(ec).sum(axis=1) / zz
                h_prior = entr(p.reshape(len(b), c, m).sum(axis=2)).sum(axis=1)
            else:
                h_post = np.log(zz) - (ex * joint).sum(axis=1) / zz
                h_prior = entr(p).sum(axis=1)
            terms[b, r, h, j] = h_prior - h_post
