"""The compiled information gain (``activeclass._kernels``) against the numpy path.

The tests that call the kernel skip when it is not built (no C compiler at install, or
``ACTIVECLASS_NO_KERNEL`` set); the rest (errors, the environment switch, values of the public
call) run either way, so the suite passes with and without it.
"""

from __future__ import annotations

import importlib.util
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

import activeclass as ac
from activeclass import objectives, observation
from activeclass._ties import TIE_TOL
from activeclass.errors import InvalidProblem
from activeclass.objectives import _numpy_information_gain

KERNEL = observation._kernels
needs_kernel = pytest.mark.skipif(
    KERNEL is None,
    reason="activeclass._kernels is not built (no C compiler at install time) or "
    "ACTIVECLASS_NO_KERNEL is set: only the numpy path exists here",
)
# IG is a difference of O(1) entropies: a few ulps of them is the absolute floor of agreement
RTOL, ATOL = 1e-13, 1e-14


def _problem(rng: np.random.Generator, n: int, m: int, o: int, *, zeros: float = 0.0):
    """Random likelihood with a share ``zeros`` of exact zeros (every column still sums to 1)."""
    raw = rng.gamma(0.5, size=(m, o, n))
    raw[rng.random(raw.shape) < zeros] = 0.0
    empty = raw.sum(axis=1) == 0  # (M, N): put the mass back on one outcome
    v, h = np.nonzero(empty)
    raw[v, rng.integers(o, size=v.size), h] = 1.0
    return ac.Problem(raw / raw.sum(axis=1, keepdims=True))


def _beliefs(rng: np.random.Generator, n: int, b: int) -> np.ndarray:
    probs = rng.dirichlet(np.full(n, 0.3), size=b)
    if n > 1:
        probs[rng.random(probs.shape) < 0.3] = 0.0  # ruled-out hypotheses
    probs[:, 0] += probs.sum(axis=1) == 0  # keep every row a distribution
    probs /= probs.sum(axis=1, keepdims=True)
    probs[0] = np.eye(n)[n // 2]  # a certain belief: every gain clipped to H(b) = 0
    return probs


SIZES = [
    (1, 1, 1),
    (1, 4, 3),
    (2, 1, 1),
    (3, 5, 1),
    (5, 24, 2),
    (7, 9, 3),
    (4, 6, 7),
    (17, 3, 2),
    (130, 5, 4),  # N >= 128: probabilities from numpy's exp
    (300, 12, 2),
]


@needs_kernel
@pytest.mark.parametrize(("n", "m", "o"), SIZES)
@pytest.mark.parametrize("zeros", [0.0, 0.4])
def test_kernel_equals_the_numpy_path(n: int, m: int, o: int, zeros: float) -> None:
    rng = np.random.default_rng([n, m, o, int(zeros * 10)])
    p = _problem(rng, n, m, o, zeros=zeros)
    probs = _beliefs(rng, n, 9)
    for b in (
        probs,
        probs[0],
        probs[3],
        ac.Belief.from_probs(probs),
        ac.Belief.from_probs(probs[4]),
    ):
        got = ac.information_gain(p, b)
        ref = _numpy_information_gain(p, b)
        assert got.shape == ref.shape
        np.testing.assert_allclose(got, ref, rtol=RTOL, atol=ATOL)
        assert (got >= 0).all()


@needs_kernel
def test_kernel_handles_padded_outcomes() -> None:
    """Views with fewer outcomes are padded with zero rows (and the left-out one is never one)."""
    rng = np.random.default_rng(3)
    views = [rng.dirichlet(np.ones(k), size=6).T for k in (1, 2, 5, 3)]  # (O_m, N=6) each
    p = ac.Problem(views)
    assert p.n_outcomes == 5
    probs = _beliefs(rng, 6, 11)
    for b in (probs, probs[2], ac.Belief.from_probs(probs)):
        np.testing.assert_allclose(
            ac.information_gain(p, b), _numpy_information_gain(p, b), rtol=RTOL, atol=ATOL
        )
    assert (ac.information_gain(p, probs)[:, 0] == 0).all()  # one outcome: nothing to learn


@needs_kernel
def test_the_public_call_takes_the_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    """A Belief, a float64 array and a small batch never reach the numpy path."""
    p = _problem(np.random.default_rng(0), 5, 24, 2)

    def forbidden(*args, **kwargs):
        raise AssertionError("the numpy path ran")

    monkeypatch.setattr(objectives, "_numpy_information_gain", forbidden)
    probs = _beliefs(np.random.default_rng(1), 5, 4)
    for b in (p.initial_belief(), probs[1], probs, ac.Belief.from_probs(probs)):
        ac.information_gain(p, b)


@needs_kernel
def test_batch_rows_equal_single_beliefs_bit_for_bit_below_the_batch_threshold() -> None:
    rng = np.random.default_rng(8)
    p = _problem(rng, 6, 10, 3, zeros=0.3)
    probs = _beliefs(rng, 6, 40)
    assert probs.size * (p.n_views * p.n_outcomes + 1) <= objectives._KERNEL_BATCH_WORK
    batch = ac.information_gain(p, probs)
    beliefs = ac.Belief.from_probs(probs)
    batch_b = ac.information_gain(p, beliefs)
    for i in range(len(probs)):
        np.testing.assert_array_equal(batch[i], ac.information_gain(p, probs[i]))
        np.testing.assert_array_equal(batch_b[i], ac.information_gain(p, beliefs[i]))


def test_large_batches_agree_with_single_beliefs_within_the_tie_tolerance() -> None:
    """Above the threshold a batch takes numpy's matrix product; rows stay within TIE_TOL."""
    rng = np.random.default_rng(9)
    p = _problem(rng, 200, 24, 2)
    probs = _beliefs(rng, 200, 64)
    assert probs.size * (p.n_views * p.n_outcomes + 1) > objectives._KERNEL_BATCH_WORK
    batch = ac.information_gain(p, probs)
    single = np.array([ac.information_gain(p, row) for row in probs])
    np.testing.assert_allclose(batch, single, rtol=TIE_TOL, atol=TIE_TOL)


@pytest.mark.parametrize("size", [(5, 8, 2), (600, 24, 2)])
def test_greedy_ig_is_the_same_batched_and_single(size: tuple[int, int, int]) -> None:
    """Both sides of the batch threshold: the kernel row by row, and numpy's GEMM for 12 rows."""
    from activeclass.utils import check_policy_batched_equals_single

    n, m, o = size
    p = _problem(np.random.default_rng(4), n, m, o)
    above = 12 * n * (m * o + 1) > objectives._KERNEL_BATCH_WORK
    assert above == (n == 600)
    check_policy_batched_equals_single(ac.policies.GreedyInformationGain(), p, n_episodes=12)


@needs_kernel
def test_other_inputs_give_the_numpy_paths_values() -> None:
    """Lists, integer, float32 and strided arrays go through the checked path."""
    p = _problem(np.random.default_rng(2), 4, 5, 2)
    strided = np.repeat([0.1, 0.2, 0.3, 0.4], 2)[::2]
    for b in (
        [0.25, 0.25, 0.5, 0.0],
        np.array([0, 1, 0, 0]),
        np.full(4, 0.25, np.float32),
        strided,
    ):
        np.testing.assert_array_equal(ac.information_gain(p, b), _numpy_information_gain(p, b))


BAD = [
    ([0.5, 0.5, 0.0], "expected the last axis to have 4 hypotheses"),
    (np.array([0.5, 0.5, 0.0]), "expected the last axis to have 4 hypotheses"),
    (np.array([0.5, np.nan, 0.5, 0.0]), "NaN|finite"),
    (np.array([0.5, np.inf, 0.5, 0.0]), "inf|finite"),
    (np.array([0.6, -0.1, 0.5, 0.0]), "negative|>= 0|non-negative"),
    (np.array([0.5, 0.5, 0.5, 0.0]), "sum to 1.5"),
    (np.zeros(4), "sum to 0"),
    (np.full((2, 3), 1 / 3), "expected the last axis to have 4 hypotheses"),
    (np.full((2, 2, 4), 0.25), "1-D or 2-D"),
    (np.float64(1.0), "1-D or 2-D"),
    (np.array([[0.25] * 4, [0.5] * 4]), r"belief\[1\]: probabilities sum to 2"),
    (ac.Belief.from_probs([0.5, 0.5]), "has 2 hypotheses, the problem has 4"),
    (ac.Belief.from_probs([[0.5, 0.5]]), "has 2 hypotheses, the problem has 4"),
]


@pytest.mark.parametrize(("belief", "match"), BAD)
def test_bad_input_errors_are_those_of_the_numpy_path(belief, match: str) -> None:
    p = _problem(np.random.default_rng(2), 4, 5, 2)
    with pytest.raises(InvalidProblem, match=match) as public:
        ac.information_gain(p, belief)
    with pytest.raises(InvalidProblem) as reference:
        _numpy_information_gain(p, belief)
    assert str(public.value) == str(reference.value)


def test_only_a_plain_tabular_model_gets_the_kernel() -> None:
    class Custom(ac.TabularModel):
        __slots__ = ()

        def information_gain(self, probs):
            return np.ones((*probs.shape[:-1], self.n_views))

    like = [[[0.9, 0.2], [0.1, 0.8]]]
    assert ac.Problem(Custom(like))._ig_kernel is None
    assert ac.information_gain(ac.Problem(Custom(like)), [0.5, 0.5])[0] == pytest.approx(np.log(2))
    assert (ac.Problem(like)._ig_kernel is None) == (KERNEL is None)


def test_a_pickled_problem_computes_the_same_gains_and_ships_no_kernel_cache() -> None:
    p = _problem(np.random.default_rng(5), 100, 24, 2)
    b = p.initial_belief()
    q = pickle.loads(pickle.dumps(p))
    np.testing.assert_array_equal(ac.information_gain(q, b), ac.information_gain(p, b))
    assert (q._ig_kernel is None) == (KERNEL is None)
    assert pickle.loads(pickle.dumps(p.model))._ig_block_t is None
    # beside its model a problem ships its prior, costs and names, not the transposed block
    own = len(pickle.dumps(p)) - len(pickle.dumps(p.model))
    assert own < p.tabular()._ig_block.nbytes / 2


class _TaggedModel(ac.TabularModel):
    __slots__ = ("tag",)


def test_a_pickled_tabular_subclass_keeps_its_state() -> None:
    model = _TaggedModel([[[0.9, 0.2], [0.1, 0.8]]])
    model.tag = "x"
    copy = pickle.loads(pickle.dumps(model))
    assert copy.tag == "x"
    np.testing.assert_array_equal(copy.likelihood, model.likelihood)


@needs_kernel
def test_malformed_block_or_out_raise_and_a_mismatched_belief_declines() -> None:
    p = _problem(np.random.default_rng(6), 5, 4, 3)
    block_t, o, m = p._ig_kernel
    lp = p.initial_belief().log_probs
    out = np.empty(m)
    assert KERNEL.information_gain(block_t, lp, out, o, 1, 1e-6) is True
    np.testing.assert_allclose(out, _numpy_information_gain(p, p.initial_belief()), rtol=RTOL)
    probs = np.full(5, 0.2)
    assert KERNEL.information_gain(block_t, probs, out, o, 0, 1e-6) is True  # trusted probs
    np.testing.assert_allclose(out, _numpy_information_gain(p, probs), rtol=RTOL, atol=ATOL)
    assert KERNEL.information_gain(block_t, np.full(6, 1 / 6), out, o, 2, 1e-6) is False
    assert KERNEL.information_gain(block_t, np.full(5, 0.3), out, o, 2, 1e-6) is False
    assert KERNEL.information_gain(block_t, np.full(5, 0.2, np.float32), out, o, 2, 1e-6) is False
    with pytest.raises(ValueError, match="blockt must have shape"):
        KERNEL.information_gain(block_t, lp, np.empty(m + 1), o, 1, 1e-6)
    with pytest.raises(ValueError, match="blockt must have shape"):
        KERNEL.information_gain(np.ascontiguousarray(block_t.T), lp, out, o, 1, 1e-6)
    with pytest.raises(TypeError, match="out: expected a writable"):
        KERNEL.information_gain(block_t, lp, block_t[0, :m].copy().astype(np.float32), o, 1, 1e-6)
    with pytest.raises(ValueError, match="read-only"):  # numpy's own refusal
        KERNEL.information_gain(block_t, lp, block_t[0, :m], o, 1, 1e-6)
    with pytest.raises(TypeError, match="probs: only in mode 1"):
        KERNEL.information_gain(block_t, probs, out, o, 2, 1e-6, probs)
    with pytest.raises(ValueError, match="mode 0, 1 or 2"):
        KERNEL.information_gain(block_t, lp, out, o, 3, 1e-6)
    with pytest.raises(TypeError, match="6 or 7"):
        KERNEL.information_gain(block_t, lp, out)


@pytest.mark.parametrize("value", ["1", "0"])
def test_the_environment_variable_switches_the_kernel_off(value: str) -> None:
    code = (
        "import numpy as np, activeclass as ac\n"
        "from activeclass import observation\n"
        "from activeclass.objectives import _numpy_information_gain as ref\n"
        "p = ac.Problem(np.full((3, 2, 4), 0.5) + [[[0.1], [-0.1]]])\n"
        "b = ac.Belief.from_probs([0.1, 0.2, 0.3, 0.4])\n"
        "same = bool((ac.information_gain(p, b) == ref(p, b)).all())\n"
        "print(observation._kernels is None, p._ig_kernel is None, same)\n"
    )
    env = {**os.environ, "ACTIVECLASS_NO_KERNEL": value}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    if value == "1":
        assert out == ["True", "True", "True"]  # numpy everywhere, bit for bit its values
    else:
        off = str(importlib.util.find_spec("activeclass._kernels") is None)  # is it built?
        assert out[:2] == [off, off]


def test_a_block_above_the_size_cap_stays_with_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    """No second copy of a large block: such a model takes the numpy path, same values."""
    like = _problem(np.random.default_rng(7), 6, 4, 3).likelihood
    monkeypatch.setattr(observation, "_KERNEL_MAX_BLOCK", (4 * 3 + 1) * 6 - 1)  # one below
    p = ac.Problem(like.copy())
    assert p._ig_kernel is None
    b = p.initial_belief()
    np.testing.assert_array_equal(ac.information_gain(p, b), _numpy_information_gain(p, b))
