"""The ``activeclass`` command line.

Commands
--------
``validate PROBLEM``
    Check a problem file (:mod:`activeclass.io`); exit 0, or 2 with a one-line error naming the
    key path in the file.
``plan PROBLEM --observed VIEW=OUTCOME ... [--policy NAME] [--json]``
    What a vehicle's mission software calls between looks: the belief after the observations,
    the Bayes decision and its expected loss, the information gain and expected loss after each
    view, and the policy's next view, as a table or JSON.
``evaluate PROBLEM --policies a,b,c --max-views K --episodes E --seed S --out DIR``
    Run :func:`activeclass.evaluate` and write the results table (Parquet when pyarrow is
    installed, else CSV), the performance figures (PNG and SVG) and ``summary.json``.
``examples``
    List the example problems shipped with the package (use them as ``example:NAME``).
``demo``
    A tiny worked example.
``plugins``
    List the plug-in commands below and whether each one loads.

``PROBLEM`` is a ``.yaml``/``.yml``/``.json`` file or ``example:NAME``.

Exit codes: 0 success, 2 bad input (a one-line message on stderr, never a traceback for a user
error: :class:`activeclass.Error` (bad values, limits), unreadable or undecodable files, bad
YAML, input nested too deeply, numbers out of range, memory exhausted), 130 interrupted. An
unexpected exception is a bug and keeps its traceback.

Plug-in commands
----------------
Subpackages add their own commands without editing this file's logic: :data:`PLUGINS` maps a
top-level command to ``"module:function"`` entries. Each ``function`` is
``register(subparsers) -> None``: it adds its parsers with ``subparsers.add_parser(...)`` and
``parser.set_defaults(func=run)``, where ``run(args: argparse.Namespace) -> int`` returns the exit
code (raise :class:`activeclass.Error` for a user error; the CLI prints it and exits 2).

* For a command *group* (a key of :data:`GROUPS`: ``reproduce``, ``benchmark``, ``dataset``)
  ``subparsers`` belongs to the group, so ``register`` adds e.g. ``polyhedra`` and the user
  types ``activeclass reproduce polyhedra``. ``reproduce`` has one plug-in,
  :func:`activeclass.experiments.runner.register`, which generates ``all`` and one parser per
  registered experiment (:mod:`activeclass.experiments.protocol`; a user's own experiment
  plugs in through the ``activeclass.experiments`` entry-point group, not here).
* For a plain command (``theory``, ``sweep``, ``bench``, ``models``) ``subparsers`` is the
  top level, and ``register`` adds the parser named like the key (``activeclass bench``), with
  its own sub-commands if it wants them (``activeclass sweep status``).

Plug-ins are imported lazily, only when their command is used (``activeclass --help`` imports
none), so start-up stays fast and never pulls in matplotlib, OpenCV or scikit-learn; a plug-in
module must itself import heavy packages only inside its ``run``. A plug-in that fails to import
(a missing optional dependency) is skipped; using its command then prints why and exits 2. An
entry naming a module that does not exist is a bug and raises.

Example, a shortened ``activeclass/theory/cli.py`` (``activeclass theory gap``)::

    def register(subparsers):
        top = subparsers.add_parser("theory", help="exact optimal policies")
        sub = top.add_subparsers(dest="theory_command")
        p = sub.add_parser("gap", help="adaptivity gap on the theorem's instance")
        p.add_argument("--n", type=int, default=16)
        p.set_defaults(func=_gap)

    def _gap(args):
        # heavy imports here, not at the top
        from activeclass.theory.instances import binary_search_instance
        from activeclass.theory.optimal import adaptivity_gap

        print(adaptivity_gap(binary_search_instance(args.n)))
        return 0
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import activeclass as ac
from activeclass._deprecation import add_old_flag

__all__ = ["GROUPS", "PLUGINS", "build_parser", "main", "plugin_status"]

#: Command groups whose sub-commands come from plug-ins, with their one-line help.
GROUPS: dict[str, str] = {
    "reproduce": "reproduce the paper's experiments (theory, polyhedra, sonar, multiview, all)",
    "benchmark": "benchmark active classification on multi-view image data",
    "dataset": "fetch, describe and index image data sets (fetch, sources, manifest)",
}

#: Plain plug-in commands and their one-line help (shown by ``--help`` without importing them).
COMMANDS: dict[str, str] = {
    "theory": "executable theory: exact optimal policies, the adaptivity gap",
    "sweep": "run, inspect and plot experiment sweeps (Dask, durable store)",
    "bench": "performance benchmarks of the core operations",
    "models": "feature-model utilities (Monte Carlo vs exact information gain)",
}

#: Top-level command -> ``"module:function"`` plug-in entries (see the module docstring).
PLUGINS: dict[str, tuple[str, ...]] = {
    "reproduce": ("activeclass.experiments.runner:register",),
    "benchmark": ("activeclass.experiments.multiview.cli:add_benchmark_parsers",),
    "dataset": (
        "activeclass.experiments.multiview.cli:add_dataset_parsers",
        "activeclass.datasets.cli:register",
    ),
    "theory": ("activeclass.theory.cli:register",),
    "sweep": ("activeclass.sweep.cli:register",),
    "bench": ("activeclass.bench.cli:register",),
    "models": ("activeclass.models.cli:register",),
}

_Func = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that suggests the closest choice for a mistyped command or option value.

    Sub-command parsers (the plug-ins' too) are of the same class, so ``activeclass evalute`` and
    ``activeclass reproduce polyhedr`` both get a "did you mean".
    """

    def _check_value(self, action: argparse.Action, value: Any) -> None:
        choices = action.choices
        if choices is not None and value not in choices:
            import difflib

            close = difflib.get_close_matches(str(value), [str(c) for c in choices], n=1)
            if close:
                shown = ", ".join(map(str, choices))
                raise argparse.ArgumentError(
                    action,
                    f"invalid choice: {value!r}; did you mean {close[0]!r}? (choose from {shown})",
                )
        super()._check_value(action, value)


class _UserError(ac.Error):
    """Bad command-line input (exit 2)."""


# -- plug-ins --------------------------------------------------------------------------------


def _load_entry(entry: str) -> tuple[Callable[[Any], None] | None, str]:
    """The ``register`` function of a plug-in entry, or ``None`` and why it is unavailable."""
    mod_name, _, func_name = entry.partition(":")
    try:
        mod = importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        parts = mod_name.split(".")
        if exc.name in {".".join(parts[: i + 1]) for i in range(len(parts))}:
            raise  # the entry names a module that does not exist: a bug, not a user's setup
        return None, f"{mod_name} needs {exc.name!r}, which is not installed"
    except ImportError as exc:
        return None, f"{mod_name} failed to import: {exc}"
    func = getattr(mod, func_name or "register", None)
    if func is not None:
        return func, "ok"
    return None, f"{mod_name} has no function {func_name or 'register'!r}"


def _unavailable(command: str, reasons: list[str]) -> _Func:
    def run(args: argparse.Namespace) -> int:
        raise _UserError(
            f"the {command!r} command is not available: " + "; ".join(reasons or ["no plug-ins"])
        )

    run.accepts_extra_args = True  # type: ignore[attr-defined]
    return run


def _add_plugins(sub: Any, command: str) -> None:
    """Import the plug-ins of ``command`` and let them add their parsers."""
    reasons: list[str] = []
    loaded: list[Callable[[Any], None]] = []
    for entry in PLUGINS.get(command, ()):
        func, why = _load_entry(entry)
        if func is None:
            reasons.append(why)
        else:
            loaded.append(func)
    if command in GROUPS:
        group = sub.add_parser(command, help=GROUPS[command], description=GROUPS[command])
        if not loaded:
            group.set_defaults(func=_unavailable(command, reasons))
            return
        gsub = group.add_subparsers(dest="subcommand", metavar="SUBCOMMAND")
        for func in loaded:
            func(gsub)
        group.set_defaults(func=_group_help(group))
        return
    for func in loaded:
        func(sub)
    if command not in sub.choices:
        p = sub.add_parser(command, help=COMMANDS.get(command, ""))
        p.set_defaults(func=_unavailable(command, reasons))


def _group_help(parser: argparse.ArgumentParser) -> _Func:
    def run(args: argparse.Namespace) -> int:
        parser.print_help(sys.stderr)
        return 2

    return run


def plugin_status() -> list[tuple[str, str, str]]:
    """``(command, entry, status)`` for every plug-in entry (imports them all)."""
    return [(cmd, e, _load_entry(e)[1]) for cmd, entries in PLUGINS.items() for e in entries]


# -- helpers ---------------------------------------------------------------------------------


def _read(spec: str) -> Any:
    from activeclass.io import read_problem_file

    return read_problem_file(spec)


def _describe_costs(problem: ac.Problem) -> str:
    from activeclass.io import _per_view_costs

    if problem.has_unit_costs:
        return "unit costs"
    return "per-view costs" if _per_view_costs(problem) is not None else "travel-cost matrix"


def _index(token: str, names: Sequence[str], what: str, arg: str) -> int:
    """A name (preferred) or an integer index into ``names``."""
    if token in names:
        return list(names).index(token)
    try:
        i = int(token)
    except ValueError:
        i = -1
    if 0 <= i < len(names):
        return i
    shown = ", ".join(names[:12]) + (", ..." if len(names) > 12 else "")
    raise _UserError(
        f"--observed {arg!r}: unknown {what} {token!r} (names: {shown}; or an index 0..{len(names) - 1})"
    )


def _observations(pf: Any, items: Sequence[str]) -> list[tuple[int, int]]:
    problem = pf.problem
    out = []
    for item in items:
        view_s, sep, out_s = item.partition("=")
        if not sep or not view_s or not out_s:
            raise _UserError(
                f"--observed {item!r}: expected VIEW=OUTCOME (a name or an index each)"
            )
        v = _index(view_s, problem.views, "view", item)
        if pf.outcomes is not None:
            o_names = list(pf.outcomes[v])
        else:
            o_names = [str(i) for i in range(problem.n_outcomes)]
        o = _index(out_s, o_names, f"outcome of view {problem.views[v]}", item)
        out.append((v, o))
    return out


def _fmt_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    for r in rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
    return "\n".join(lines)


def _policy_names(text: str) -> list[str]:
    names = [p.strip() for p in text.split(",") if p.strip()]
    if not names:
        raise _UserError(f"--policies {text!r}: give at least one policy name")
    return names


# -- commands --------------------------------------------------------------------------------


def _validate(args: argparse.Namespace) -> int:
    pf = _read(args.problem)
    p = pf.problem
    print(
        f"ok: {pf.path}: {p.n_hypotheses} hypotheses, {p.n_views} views, {p.n_outcomes} outcomes, "
        f"{p.n_decisions} decisions, {_describe_costs(p)}"
        + (", revisits allowed" if p.allow_revisit else "")
    )
    return 0


def _plan(args: argparse.Namespace) -> int:
    _check_tau(args.tau)
    pf = _read(args.problem)
    history = _observations(pf, args.observed or [])
    _check_revisits(pf.problem, history)
    plan = _Plan.after(pf.problem, history, policy=args.policy, tau=args.tau, seed=args.seed)
    if args.json:
        print(json.dumps(plan.as_json(pf, history), indent=1))
    else:
        plan.show(pf, history)
    return 0


def _check_revisits(problem: Any, history: list[tuple[int, int]]) -> None:
    """``--observed`` may name a view twice only when the problem allows revisits."""
    if problem.allow_revisit:
        return
    seen: set[int] = set()
    for v, _ in history:
        if v in seen:
            raise _UserError(
                f"--observed: view {problem.views[v]!r} is given twice, but the problem "
                "does not allow revisits (allow_revisit: false)"
            )
        seen.add(v)


class _Plan(NamedTuple):
    """What ``plan`` reports after the observations: the belief, the decision and its expected
    loss, each view's information gain, expected loss after and cost (arrays of shape (M,)),
    and the policy's next view (None: stop or none available)."""

    problem: Any
    belief: Any
    el_now: float
    decision: int
    ig: Any
    ela: Any
    step_cost: Any
    available: Any
    tau: float | None
    stop: bool
    policy: Any
    next_view: int | None
    can_change: bool
    note: str | None

    @classmethod
    def after(
        cls,
        problem: Any,
        history: list[tuple[int, int]],
        *,
        policy: str,
        tau: float | None,
        seed: int,
    ) -> _Plan:
        import numpy as np

        belief = problem.initial_belief()
        for v, o in history:
            belief = ac.update(problem, belief, v, o)
        el_now = float(ac.expected_loss(problem, belief))
        current = history[-1][0] if history else -1
        step_cost = problem.step_cost(np.full(problem.n_views, current), np.arange(problem.n_views))
        taken = np.zeros(problem.n_views, dtype=bool)
        for v, _ in history:
            taken[v] = True
        available = np.ones_like(taken) if problem.allow_revisit else ~taken
        stop = tau is not None and el_now <= tau
        pol = ac.policies.make(policy)
        next_view: int | None = None
        if not stop and available.any():
            pol.reset(problem, rng=np.random.default_rng(seed))
            choice = int(pol.select(problem, belief, history, available=available))
            next_view = None if choice < 0 else choice
        ela = ac.expected_loss_after(problem, belief)
        decision = int(ac.decide(problem, belief))
        # When no single view can lower the expected loss, every "E[loss] after" equals the loss
        # now: say why rather than leave a column of equal numbers unexplained.
        can_change = bool((ela[available] < el_now - 1e-12).any()) if available.any() else False
        note = None
        if not can_change and not stop and available.any():
            note = (
                f"no single view can change the decision: after any one available view the Bayes "
                f"decision stays {problem.decisions[decision]} and the expected loss stays "
                f"{el_now:.4f}; information gain still ranks the views for the looks after"
            )
        return cls(
            problem=problem,
            belief=belief,
            el_now=el_now,
            decision=decision,
            ig=ac.information_gain(problem, belief),
            ela=ela,
            step_cost=step_cost,
            available=available,
            tau=tau,
            stop=stop,
            policy=pol,
            next_view=next_view,
            can_change=can_change,
            note=note,
        )

    def as_json(self, pf: Any, history: list[tuple[int, int]]) -> dict[str, Any]:
        """The ``--json`` document."""
        problem, next_view = self.problem, self.next_view
        return {
            "problem": str(pf.path),
            "policy": self.policy.name,
            "observed": [
                {
                    "view": problem.views[v],
                    "view_index": v,
                    "outcome": _outcome_name(pf, v, o),
                    "outcome_index": o,
                }
                for v, o in history
            ],
            "belief": dict(zip(problem.hypotheses, map(float, self.belief.probs), strict=True)),
            "entropy": float(ac.entropy(self.belief)),
            "expected_loss": self.el_now,
            "decision": problem.decisions[self.decision],
            "decision_index": self.decision,
            "tau": self.tau,
            "stop": bool(self.stop),
            "one_view_can_change_decision": self.can_change,
            "note": self.note,
            "next_view": None if next_view is None else problem.views[next_view],
            "next_view_index": next_view,
            "views": [
                {
                    "view": problem.views[j],
                    "index": j,
                    "available": bool(self.available[j]),
                    "information_gain": float(self.ig[j]),
                    "expected_loss_after": float(self.ela[j]),
                    "cost": float(self.step_cost[j]),
                }
                for j in range(problem.n_views)
            ],
        }

    def show(self, pf: Any, history: list[tuple[int, int]]) -> None:
        """The report as text: a few lines and one row per view."""
        problem, belief, next_view, el_now = self.problem, self.belief, self.next_view, self.el_now
        obs = ", ".join(f"{problem.views[v]}={_outcome_name(pf, v, o)}" for v, o in history)
        print(f"problem: {pf.path}")
        print(f"observed: {obs or 'none'}")
        print(
            "belief: "
            + ", ".join(
                f"{h} {p:.4f}" for h, p in zip(problem.hypotheses, belief.probs, strict=True)
            )
            + f"  (entropy {float(ac.entropy(belief)):.4f} nats)"
        )
        print(f"decision now: {problem.decisions[self.decision]} (expected loss {el_now:.4f})")
        if self.stop:
            print(f"next view: stop (expected loss {el_now:.4f} <= tau {self.tau:g})")
        elif next_view is None:
            print(f"next view ({self.policy.name}): none available")
        else:
            print(f"next view ({self.policy.name}): {problem.views[next_view]} (index {next_view})")
        rows = [
            [
                problem.views[j],
                ("*" if j == next_view else "") if self.available[j] else "taken",
                f"{self.ig[j]:.4f}",
                f"{self.ela[j]:.4f}",
                f"{self.step_cost[j]:.4g}",
            ]
            for j in range(problem.n_views)
        ]
        print(_fmt_table(["view", "", "IG (nats)", "E[loss] after", "cost"], rows))
        if self.note:
            print(f"note: {self.note}")


def _outcome_name(pf: Any, v: int, o: int) -> str:
    return pf.outcomes[v][o] if pf.outcomes is not None else str(o)


def _check_tau(tau: float | None) -> None:
    """``--tau``: an expected loss, so >= 0 (NaN is refused too)."""
    if tau is not None and not tau >= 0:
        raise _UserError(f"--tau {tau:g}: must be >= 0 (an expected loss)")


def _evaluate(args: argparse.Namespace) -> int:
    from activeclass import report

    pf = _read(args.problem)
    problem = pf.problem
    names = _policy_names(args.policies)
    fmt = _table_format(args.format)
    max_views, stop = _evaluate_stop(args, problem)
    metrics = [m.strip() for m in args.metrics.split(",") if m.strip()]
    # A bar only on a terminal and for runs that take a while; batches of 256 episodes let it move
    # (results do not depend on the batching).
    work = args.episodes * len(names) * max(max_views, 1)
    progress = not args.no_progress and sys.stderr.isatty() and work >= 20_000

    df = ac.evaluate(
        problem,
        names,
        max_views=max_views,
        stop=stop,
        n_episodes=args.episodes,
        rng=args.seed,
        random_orderings=args.random_orderings,
        progress=progress,
        batch_size=256 if progress else 4096,
    )
    for m in metrics:
        if m not in df.columns:
            raise _UserError(f"--metrics: no column {m!r} (have {', '.join(df.columns)})")

    experiment = pf.path.stem
    rep = report.write_evaluation(
        df,
        args.out,
        experiment=experiment,
        metrics=metrics,
        table_format=fmt,
        figures=not args.no_plot,
        error=args.error,
        seed=args.seed,
        problem=str(pf.path),
        policies=names,
        n_views=max_views,  # summary.json's key (a file format): the views each episode may take
        n_episodes=args.episodes,
        tau=args.tau,
        budget=args.budget,
        hypotheses=list(problem.hypotheses),
        views=list(problem.views),
        decisions=list(problem.decisions),
    )
    print(f"{experiment}: {args.episodes} episodes per policy, seed {args.seed}, {max_views} views")
    print(_headline_table(rep.headline))
    if rep.figures_note:
        print(f"activeclass: note: {rep.figures_note}", file=sys.stderr)
    print(
        f"wrote {len(rep.files)} files to {Path(args.out)}: " + ", ".join(f.name for f in rep.files)
    )
    return 0


def _table_format(fmt: str | None) -> str:
    """``--format``: parquet when pyarrow is installed, else csv; parquet needs pyarrow."""
    has_arrow = importlib.util.find_spec("pyarrow") is not None
    if fmt is None:
        return "parquet" if has_arrow else "csv"
    if fmt == "parquet" and not has_arrow:
        raise _UserError("--format parquet needs pyarrow: pip install 'activeclass[parquet]'")
    return fmt


def _evaluate_stop(args: argparse.Namespace, problem: Any) -> tuple[int, Any]:
    """``evaluate``'s views to take and stop rule from ``--max-views``, ``--episodes``,
    ``--tau`` and ``--budget``, each checked against the problem."""
    from activeclass.stopping import Budget, ExpectedLossBelow, StopRule

    if args.max_views is None and problem.allow_revisit:
        raise _UserError("--max-views: required when the problem allows revisits")
    max_views = problem.n_views if args.max_views is None else args.max_views
    if max_views < 0:
        raise _UserError(f"--max-views {max_views}: must be >= 0")
    if max_views > problem.n_views and not problem.allow_revisit:
        raise _UserError(
            f"--max-views {max_views}: the problem has {problem.n_views} views and does not "
            "allow revisits (allow_revisit: true in the problem file to look again)"
        )
    if args.episodes < 1:
        raise _UserError(f"--episodes {args.episodes}: must be >= 1")
    _check_tau(args.tau)
    if args.budget is not None and not args.budget >= 0:
        raise _UserError(f"--budget {args.budget:g}: must be >= 0")
    stop: StopRule | None = None
    if args.tau is not None:
        stop = ExpectedLossBelow(args.tau)
    if args.budget is not None:
        stop = Budget(args.budget) if stop is None else stop | Budget(args.budget)
    return max_views, stop


def _headline_table(headline: dict[str, Any]) -> str:
    """The per-policy table ``evaluate`` prints."""
    rows = []
    for pol, h in headline.items():
        fa = h.get("final_accuracy")
        vt = h.get("views_to_accuracy_0.9")
        rows.append(
            [
                pol,
                "-" if fa is None else f"{fa:.3f}",
                "-" if "final_accuracy" not in h else ("never" if vt is None else str(vt)),
                f"{h['mean_views_taken']:.2f}",
                f"{h['mean_final_cost']:.3g}",
            ]
        )
    return _fmt_table(["policy", "accuracy", "views to 0.9", "views taken", "cost"], rows)


def _examples(args: argparse.Namespace) -> int:
    from activeclass.io import example_names, example_path, read_problem_file

    for name in example_names():
        pf = read_problem_file(example_path(name))
        print(f"example:{name}  {pf.description or ''}".rstrip())
        print(f"    {pf.path}")
    return 0


def _plugins(args: argparse.Namespace) -> int:
    rows = [[cmd, entry, status] for cmd, entry, status in plugin_status()]
    print(_fmt_table(["command", "entry", "status"], rows))
    return 0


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
    for step in range(args.max_views):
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


# -- parser ----------------------------------------------------------------------------------


def _command_of(argv: Sequence[str]) -> str | None:
    """The top-level command in ``argv`` (the first argument that is not an option)."""
    for a in argv:
        if not a.startswith("-"):
            return a
    return None


def _add_plan(sub: Any, command: str | None) -> None:
    """The ``plan`` command; its help lists the policies when it is the command asked for."""
    p = sub.add_parser(
        "plan",
        help="the next view given the observations so far",
        description="The belief after the observations, the decision, the information gain and "
        "expected loss of every view, and the policy's next view.",
    )
    p.add_argument("problem", metavar="PROBLEM")
    p.add_argument(
        "--observed",
        nargs="*",
        action="extend",
        default=[],
        metavar="VIEW=OUTCOME",
        help="observations so far, in order; names or indices (repeatable)",
    )
    p.add_argument(
        "--policy",
        default="ig-adaptive",
        help="policy name (default ig-adaptive; the names are listed below)",
    )
    p.add_argument("--tau", type=float, default=None, help="stop when the expected loss <= TAU")
    p.add_argument("--seed", type=int, default=0, help="seed of stochastic policies")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_plan)
    if command == "plan":  # the registry imports numpy: only when plan's own help may show
        import textwrap

        names = "policies: " + ", ".join(ac.policies.available())
        p.epilog = textwrap.fill(names, 78, break_on_hyphens=False, subsequent_indent="  ")
        p.description = textwrap.fill(p.description or "", 78)
        p.formatter_class = argparse.RawDescriptionHelpFormatter


def _add_evaluate(sub: Any) -> None:
    """The ``evaluate`` command."""
    p = sub.add_parser(
        "evaluate",
        help="compare policies on simulated episodes; write results, figures, summary.json",
        description="Run policies on simulated episodes of a problem and write DIR/results.csv "
        "(or .parquet), DIR/<metric>.png/.svg and DIR/summary.json.",
    )
    p.add_argument("problem", metavar="PROBLEM")
    p.add_argument(
        "--policies",
        default="random,ig-adaptive,ig-nonadaptive",
        help="comma-separated policy names (default random,ig-adaptive,ig-nonadaptive)",
    )
    p.add_argument(
        "--max-views",
        type=int,
        default=None,
        metavar="K",
        help="views to take per episode (default all)",
    )
    add_old_flag(p, "--views", "--max-views", dest="max_views", type=int)
    p.add_argument("--episodes", type=int, default=100, help="episodes per policy (default 100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--format",
        choices=["csv", "parquet"],
        default=None,
        help="results table format (default parquet when pyarrow is installed, else csv)",
    )
    p.add_argument("--tau", type=float, default=None, help="also stop when expected loss <= TAU")
    p.add_argument("--budget", type=float, default=None, help="travel-cost budget per episode")
    p.add_argument(
        "--metrics",
        default="correct,expected_loss",
        help="columns to plot and summarize (default correct,expected_loss; correct = accuracy)",
    )
    p.add_argument(
        "--random-orderings",
        type=int,
        default=100,
        help="episodes of stochastic policies at least (default 100, as in the paper)",
    )
    p.add_argument(
        "--error",
        choices=["sd", "sem", "none"],
        default="sd",
        help="error bars: +-1 sd over episodes (default), standard error, or none",
    )
    p.add_argument("--no-plot", action="store_true", help="write no figures")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=_evaluate)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser; plug-ins are loaded only for the command named in ``argv``."""
    argv = sys.argv[1:] if argv is None else argv
    command = _command_of(argv)
    parser = _Parser(
        prog="activeclass",
        description="Active classification: choose the views that classify an object best.",
        epilog="PROBLEM is a .yaml/.json problem file or example:NAME (see 'activeclass examples').",
    )
    parser.add_argument("--version", action="version", version=f"activeclass {ac.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("validate", help="check a problem file", description="Check a problem file.")
    p.add_argument("problem", metavar="PROBLEM")
    p.set_defaults(func=_validate)

    _add_plan(sub, command)
    _add_evaluate(sub)

    p = sub.add_parser("examples", help="list the shipped example problems")
    p.set_defaults(func=_examples)

    demo = sub.add_parser("demo", help="run a tiny worked example")
    demo.add_argument("--max-views", type=int, default=2, metavar="K", help="views to take")
    add_old_flag(demo, "--views", "--max-views", dest="max_views", type=int)
    demo.add_argument("--seed", type=int, default=0)
    demo.set_defaults(func=_demo)

    p = sub.add_parser("plugins", help="list the plug-in commands and whether they load")
    p.set_defaults(func=_plugins)

    for name in PLUGINS:
        if name == command:
            _add_plugins(sub, name)
        else:  # listed in --help without importing anything
            p = sub.add_parser(name, help=GROUPS.get(name) or COMMANDS.get(name, ""))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
    try:
        args, extra = parser.parse_known_args(argv)
        func: _Func | None = getattr(args, "func", None)
        if extra and not getattr(func, "accepts_extra_args", False):
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        args.extra_args = extra
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code or 0) if isinstance(exc.code, int) else 2
    if func is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(func(args))
    except BrokenPipeError:  # e.g. `activeclass plan ... | head`: the reader went away
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except ac.Error as exc:
        _error(str(exc))
    except UnicodeDecodeError as exc:  # a file that is not text, read by a plug-in
        _error(f"cannot decode input as {exc.encoding} ({exc.reason})")
    except RecursionError:
        _error("input nested too deeply to process")
    except OverflowError as exc:
        _error(f"a number in the input is out of range ({exc})")
    except MemoryError:
        _error("out of memory: the input asks for more than this machine has")
    except FileNotFoundError as exc:
        _error(f"{exc.filename}: no such file" if exc.filename else str(exc))
    except OSError as exc:
        _error(f"{exc.filename}: {exc.strerror}" if exc.filename else str(exc))
    except KeyboardInterrupt:
        print("activeclass: interrupted", file=sys.stderr)
        return 130
    return 2


def _error(message: str) -> None:
    first = message.strip().splitlines()[0] if message.strip() else "error"
    print(f"activeclass: error: {one_line(first)}", file=sys.stderr)


#: Longest error line the command line prints (a value quoted in a message is already cut to
#: ``activeclass.errors.MAX_ECHO_CHARS``; this bounds the rest).
MAX_ERROR_LINE = 2000


def one_line(text: str) -> str:
    """``text`` cut to :data:`MAX_ERROR_LINE` characters, saying how long it was."""
    if len(text) <= MAX_ERROR_LINE:
        return text
    return f"{text[: MAX_ERROR_LINE - 40]}... ({len(text)} characters)"
