"""``activeclass models mc-check``: Monte Carlo vs exact information gain, with timings.

Builds seeded random all-categorical feature models (so the exact gain is known by
enumeration), estimates the gain of every view by Monte Carlo with both estimators, and prints
the standardized errors ``(MC - exact) / SE`` and the time per call. Wire it as
``add_subparser(subparsers)`` + ``run(args)``, or call ``main(argv)``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # numpy and the models load in the functions: ``models --help`` stays light
    import numpy as np

    from activeclass.models.feature import FeatureModel

__all__ = ["add_subparser", "main", "mc_check", "register", "run"]


def _random_model(rng: np.random.Generator, **kwargs: Any) -> FeatureModel:
    import numpy as np

    from activeclass.models.feature import Categorical, FeatureModel

    n = int(rng.integers(2, 6))
    k = int(rng.integers(2, 6))
    m = int(rng.integers(2, 6))
    feats = [
        Categorical(rng.dirichlet(np.full(int(rng.integers(2, 4)), 0.7), size=n)) for _ in range(k)
    ]
    vis = rng.random((m, k, n)) * (rng.random((m, k, 1)) < 0.8)
    return FeatureModel(feats, visibility=vis, **kwargs)


def mc_check(
    *, n_models: int = 50, n_samples: int = 512, seed: int = 0, batch: int = 256
) -> dict[str, Any]:
    """Agreement of both Monte Carlo estimators with the exact gain on seeded random models.

    Returns a JSON-able summary: per estimator the number of (model, view, belief) comparisons,
    the largest and mean ``|z|``, the fraction within 3 SE, the mean SE, and the time of one
    ``information_gain`` call on ``batch`` beliefs (cache built beforehand).
    """
    import numpy as np

    out: dict[str, Any] = {"n_models": n_models, "n_samples": n_samples, "seed": seed}
    for est in ("posterior", "pointwise"):
        zs, ses, t_mc, t_ex = [], [], 0.0, 0.0
        for i in range(n_models):
            rng = np.random.default_rng([seed, i])
            state = rng.bit_generator.state
            exact = _random_model(rng)
            rng.bit_generator.state = state
            mc = _random_model(
                rng, exact_limit=1, n_mc_samples=n_samples, seed=seed + i, estimator=est
            )
            probs = rng.dirichlet(np.ones(exact.n_hypotheses), size=batch)
            probs[0] = 1.0 / exact.n_hypotheses
            truth = exact.information_gain(probs)
            e = mc.information_gain_with_se(probs)
            t0 = time.perf_counter()
            mc.information_gain(probs)
            t_mc += time.perf_counter() - t0
            t0 = time.perf_counter()
            exact.information_gain(probs)
            t_ex += time.perf_counter() - t0
            live = e.standard_error > 1e-9
            zs.append((e.value - truth)[live] / e.standard_error[live])
            ses.append(e.standard_error[live])
        z = np.concatenate(zs)
        out[est] = {
            "comparisons": int(z.size),
            "max_abs_z": float(np.abs(z).max()),
            "mean_abs_z": float(np.abs(z).mean()),
            "within_3se": float((np.abs(z) < 3).mean()),
            "mean_se_nats": float(np.concatenate(ses).mean()),
            "ms_per_call_mc": 1e3 * t_mc / n_models,
            "ms_per_call_exact": 1e3 * t_ex / n_models,
        }
    return out


def add_subparser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``models`` command to ``subparsers``; returns its parser."""
    p = subparsers.add_parser("models", help="feature-model utilities")
    sub = p.add_subparsers(dest="models_command", required=True)
    c = sub.add_parser("mc-check", help="Monte Carlo vs exact information gain on random models")
    c.add_argument("--n-models", type=int, default=50)
    c.add_argument("--n-samples", type=int, default=512, help="samples per hypothesis")
    c.add_argument("--batch", type=int, default=256, help="beliefs per call")
    c.add_argument("--seed", type=int, default=0)
    return p


def register(subparsers: Any) -> None:
    """The ``activeclass models`` plug-in (see :mod:`activeclass.cli`)."""
    add_subparser(subparsers).set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the parsed ``models mc-check`` command; returns the exit code."""
    res = mc_check(
        n_models=args.n_models, n_samples=args.n_samples, seed=args.seed, batch=args.batch
    )
    print(json.dumps(res, indent=2))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``activeclass models ...`` on ``argv``; returns the exit code."""
    parser = argparse.ArgumentParser(prog="activeclass")
    sub = parser.add_subparsers(dest="command", required=True)
    add_subparser(sub)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
