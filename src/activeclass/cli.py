"""The ``activeclass`` command line.

Exit codes: 0 success, 2 bad input (a one-line message on stderr, never a traceback for a user
error), 1 an unexpected internal error.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

import activeclass as ac

__all__ = ["main"]


def _demo(args: argparse.Namespace) -> int:
    """A tiny worked example: three hypotheses, three views, greedy information gain by hand."""
    import numpy as np

    likelihood = np.array(
        [
            [[0.9, 0.5, 0.5], [0.1, 0.5, 0.5]],  # view 0 tells h0 from the rest
            [[0.9, 0.9, 0.1], [0.1, 0.1, 0.9]],  # view 1 tells h2 from the rest
            [[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]],  # view 2 is uninformative
        ]
    )
    problem = ac.Problem(likelihood, hypotheses=["cube", "tetrahedron", "sphere"])
    rng = np.random.default_rng(args.seed)
    truth = int(rng.integers(problem.n_hypotheses))
    belief = problem.initial_belief()
    print(f"true hypothesis: {problem.hypotheses[truth]} (seed {args.seed})")
    taken: list[int] = []
    for step in range(args.views):
        ig = ac.information_gain(problem, belief)
        ig[taken] = -np.inf
        view = int(np.argmax(ig))
        outcome = int(problem.model.sample(np.array([view]), np.array([truth]), rng=rng)[0])
        belief = ac.update(problem, belief, view, outcome)
        taken.append(view)
        probs = ", ".join(
            f"{n}={p:.3f}" for n, p in zip(problem.hypotheses, belief.probs, strict=True)
        )
        print(
            f"step {step + 1}: view {view} (IG {ig[view]:.4f} nats) -> outcome {outcome}; "
            f"belief {probs}; expected loss {ac.expected_loss(problem, belief):.3f}"
        )
    print(f"decision: {problem.decisions[ac.decide(problem, belief)]}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="activeclass",
        description="Active classification: choose the views that classify an object best.",
    )
    parser.add_argument("--version", action="version", version=f"activeclass {ac.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser("demo", help="run a tiny worked example")
    demo.add_argument("--views", type=int, default=2, help="number of views to take")
    demo.add_argument("--seed", type=int, default=0)
    demo.set_defaults(func=_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return func(args)
    except ac.Error as exc:
        print(f"activeclass: error: {exc}", file=sys.stderr)
        return 2
