"""What the model predicts beside what the test data measured, per policy and number of views.

A planner plans on a learned problem, and that problem also *predicts* how well each policy
will do: the accuracy (or any per-view metric) after ``k`` views when the world behaves as the
model says. Where the measured curve of the test instances departs from that prediction, an
assumption of the model breaks (conditional independence of the views, calibrated likelihoods,
no shift between training and test data); this module puts the two side by side with the
difference and its standard error, so an experiment can say where.

Prediction (:func:`predict_curves`)
    Exact where the problem is tabular and the policy deterministic: the policy's tree is
    expanded over every outcome (:func:`activeclass.theory.tree.evaluate_by_step`) through the
    deepest number of views whose tree fits in ``max_nodes``. Beyond that depth, for stochastic
    policies (``random``) and under a stop rule, the planner runs in :func:`activeclass.evaluate`
    on worlds sampled from the model itself, ``n_episodes`` per true class, mean +- s.e.
    ``world=`` replaces the model's outcome law by another table, e.g. the outcome frequencies
    of the test data: the accuracy the policy would reach if the test views were conditionally
    independent with those frequencies (a diagnostic, not a prediction).

Measurement (:func:`measured_curves`)
    The experiment's own table of replayed test instances, with standard errors clustered by
    instance (the random policy replays every instance many times; its orderings are not
    independent draws of the test data).

Records (JSON-ready dicts, written into ``summary.json``)
    predicted curve: ``{experiment, test_object, policy, metric: "predicted_<name>", source:
    "model", n_views, mean, se, method, n_episodes}`` (``method[i]`` is ``"exact"`` or
    ``"simulated"``; ``n_episodes[i]`` 0 where exact); measured curve: the same keys with
    ``metric: "<name>"``, ``source: "measured"`` and ``n_instances``; :func:`compare` rows:
    ``{experiment, test_object, policy, metric, n_views, predicted, predicted_se, measured,
    measured_se, method, difference, difference_se, z}`` with ``difference = measured -
    predicted`` (an experiment's ``summary.json`` keeps these rows: they hold both curves).

The experiments call it the same way: ``predict_curves`` on the problem their planners use,
``measured_curves`` on their replay table, ``compare``, then :func:`plot_predicted_vs_measured`
(predicted dashed, measured solid, one colour per policy from
:func:`activeclass.plot.policy_style`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from activeclass._validation import root_seed
from activeclass.errors import InvalidArgument, InvalidProblem
from activeclass.policies import Policy, make
from activeclass.problem import Problem
from activeclass.stopping import StopRule

__all__ = [
    "QUANTITIES",
    "compare",
    "markdown_table",
    "measured_curves",
    "plot_predicted_vs_measured",
    "predict_curves",
    "tie_split_accuracy",
]

#: Per-episode quantities a prediction can report besides the ``metrics`` given to it:
#: the decision's accuracy, its realized loss, the views taken and the travel cost so far.
QUANTITIES = ("accuracy", "loss", "views", "cost")
#: The harness's column of each quantity (accuracy with ``ties="first"``).
_COLUMN = {"accuracy": "correct", "loss": "loss", "views": "step", "cost": "cost"}
#: The field of :class:`activeclass.theory.tree.StepValues` of each quantity.
_EXACT_FIELD = {"accuracy": "correct", "loss": "loss", "views": "views", "cost": "cost"}


def tie_split_accuracy(problem: Problem, df: Any) -> NDArray[np.float64]:
    """Accuracy of the Bayes decision with ties split evenly, ``[h in T] / |T|`` per row.

    ``T`` is the set of hypotheses whose log posterior is within 1e-9 of the largest,
    recomputed from the recorded (view, outcome) pairs of each episode (and the prior, unless
    it is uniform); ``h`` is the row's true hypothesis. The harness's ``correct`` gives a tie
    to the lowest index instead, which favours whichever class is listed first whenever the
    views so far carried no information.

    Parameters
    ----------
    problem : Problem
        A tabular problem with the 0/1 loss.
    df : pandas.DataFrame
        A table of :func:`activeclass.evaluate`, rows sorted by (policy, episode, step), as it
        returns them (episodes may stop early).

    Returns
    -------
    ndarray of shape (len(df),)
    """
    if not problem.is_tabular or problem.has_classes or not problem.has_default_loss:
        raise InvalidProblem(
            "problem: tie-split accuracy needs a tabular likelihood, ungrouped hypotheses and "
            "the 0/1 loss"
        )
    # clipped, so an impossible outcome is a finite -690 and sums stay finite within episodes
    log_lik = np.log(np.clip(problem.likelihood, 1e-300, None))
    step = df["step"].to_numpy()
    views = df["view"].to_numpy().astype(np.intp)
    outs = df["outcome"].to_numpy().astype(np.intp)
    contrib = np.where((step > 0)[:, None], log_lik[np.maximum(views, 0), np.maximum(outs, 0)], 0.0)
    prior = problem.prior
    if not np.all(prior == prior[0]):
        log_prior = np.log(np.clip(prior, 1e-300, None))
        contrib = contrib + np.where((step == 0)[:, None], log_prior[None, :], 0.0)
    # rows are grouped by episode (each starting at step 0): cumulative sums within groups
    total = np.cumsum(contrib, axis=0)
    start = np.flatnonzero(step == 0)
    group = np.cumsum(step == 0) - 1
    before = np.vstack([np.zeros((1, log_lik.shape[2])), total[start[1:] - 1]])
    log_post = total - before[group]  # (R, N), up to a constant
    tied = log_post >= log_post.max(axis=1, keepdims=True) - 1e-9
    truth = df["hypothesis"].to_numpy().astype(np.intp)
    return tied[np.arange(len(truth)), truth] / tied.sum(axis=1)


def _weights(problem: Problem, name: str, value: Any) -> NDArray[np.float64]:
    """A test object's weights over the true hypotheses, shape (N,), summing to 1."""
    n = problem.n_hypotheses
    if isinstance(value, str):
        if value not in problem.hypotheses:
            raise InvalidArgument(f"test_objects[{name!r}] = {value!r} is not a hypothesis")
        value = list(problem.hypotheses).index(value)
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        if not 0 <= int(value) < n:
            raise InvalidArgument(f"test_objects[{name!r}] = {value}: not in [0, {n})")
        w = np.zeros(n)
        w[int(value)] = 1.0
        return w
    w = np.asarray(value, dtype=np.float64)
    if w.shape != (n,) or not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise InvalidArgument(
            f"test_objects[{name!r}]: expected a hypothesis or {n} non-negative weights, "
            f"got {value!r}"
        )
    return w / w.sum()


def _wide(episode: NDArray[Any], step: NDArray[Any], value: NDArray[Any], width: int) -> Any:
    """``(episodes, width)`` table of ``value`` by (episode, step), carried forward past an
    episode's last step (a stopped episode keeps its last value), and the episodes' order."""
    eps, row = np.unique(episode, return_inverse=True)
    col = np.asarray(step, dtype=np.intp)
    out = np.full((eps.size, width), np.nan)
    keep = col < width
    out[row[keep], col[keep]] = np.asarray(value, dtype=np.float64)[keep]
    filled = np.where(np.isnan(out), 0, np.arange(width)[None, :])
    np.maximum.accumulate(filled, axis=1, out=filled)
    return out[np.arange(eps.size)[:, None], filled], eps


def _clustered_se(x: NDArray[np.float64], cluster: NDArray[np.intp]) -> NDArray[np.float64]:
    """Standard error of the column means of ``x`` (E, K), clustered by ``cluster`` (E,)
    (the sandwich estimator with the ``C / (C - 1)`` correction; 0 with one cluster)."""
    ids, inv = np.unique(cluster, return_inverse=True)
    n_c, n = ids.size, x.shape[0]
    if n_c < 2:
        return np.zeros(x.shape[1])
    resid = x - x.mean(axis=0, keepdims=True)
    sums = np.zeros((n_c, x.shape[1]))
    np.add.at(sums, inv, resid)
    return np.asarray(np.sqrt(n_c / (n_c - 1) * (sums**2).sum(axis=0)) / n)


def measured_curves(
    df: Any,
    column: str,
    *,
    experiment: str,
    test_object: str | None = None,
    label: str | None = None,
    steps: Sequence[int] | None = None,
) -> list[dict[str, Any]]:
    """Mean and clustered standard error of ``column`` per policy and number of views.

    Parameters
    ----------
    df : pandas.DataFrame
        A table of :func:`activeclass.evaluate` (columns ``policy``, ``episode``, ``step``,
        ``instance`` and ``column``); a stopped episode keeps its last value.
    column : str
    experiment, test_object : str
        Written into every record.
    label : str, optional
        The metric's name in the records (default ``column``).
    steps : sequence of int, optional
        Numbers of views reported (default every step in the table).

    Returns
    -------
    list of dict
        ``{experiment, test_object, policy, metric, source: "measured", n_views, mean, se,
        n_episodes, n_instances}``; the standard error is clustered by replayed instance
        (by episode when outcomes were sampled).
    """
    for col in ("policy", "episode", "step", column):
        if col not in df.columns:
            raise InvalidProblem(f"df: no column {col!r}")
    width = int(df["step"].max()) + 1
    if steps is not None:
        width = max(width, max(int(s) for s in steps) + 1)
    want = np.arange(width) if steps is None else np.asarray([int(s) for s in steps])
    out = []
    for name, g in df.groupby("policy", sort=False):
        x, eps = _wide(g["episode"].to_numpy(), g["step"].to_numpy(), g[column].to_numpy(), width)
        inst = np.full(eps.size, -1)
        if "instance" in g.columns:
            first = g.drop_duplicates("episode").set_index("episode")["instance"]
            inst = first.reindex(eps).to_numpy()
        cluster = np.where(inst >= 0, inst, -1 - np.arange(eps.size))
        x = x[:, want]
        out.append(
            {
                "experiment": experiment,
                "test_object": test_object,
                "policy": str(name),
                "metric": label or column,
                "source": "measured",
                "n_views": [int(s) for s in want],
                "mean": [float(v) for v in x.mean(axis=0)],
                "se": [float(v) for v in _clustered_se(x, cluster)],
                "n_episodes": [int(eps.size)] * want.size,
                "n_instances": int(np.unique(cluster).size),
            }
        )
    return out


def _exact(
    problem: Problem,
    policy: Policy,
    *,
    max_views: int,
    world: NDArray[np.float64] | None,
    metrics: Mapping[str, NDArray[np.float64]],
    ties: str,
    max_nodes: int,
    seed: int,
) -> dict[str, NDArray[np.float64]] | None:
    """Per quantity and metric, ``(d + 1, N)`` exact values through depth ``d``, or None."""
    from activeclass.evaluation import reset_rng
    from activeclass.theory.tree import evaluate_by_step

    if policy.stochastic or not problem.is_tabular or problem.allow_revisit:
        return None
    sv = evaluate_by_step(
        problem,
        policy,
        max_views=max_views,
        world=world,
        metrics=metrics,
        ties=ties,
        max_nodes=max_nodes,
        truncate=True,
        rng=reset_rng(seed, policy.name),  # as evaluate resets it: a policy's plan is reused
    )
    vals = {q: getattr(sv, f) for q, f in _EXACT_FIELD.items()}
    vals.update(sv.metrics)
    return vals


def _simulated(
    problem: Problem,
    policy: Policy,
    classes: NDArray[np.intp],
    *,
    max_views: int,
    stop: StopRule | None,
    world: NDArray[np.float64] | None,
    metrics: Mapping[str, NDArray[np.float64]],
    ties: str,
    n_episodes: int,
    seed: int,
) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Per quantity and metric, ``(mean, se)`` each ``(max_views + 1, N)`` (NaN for classes
    not simulated), from ``n_episodes`` episodes per class of ``classes``."""
    from activeclass.evaluation import evaluate

    total = n_episodes * classes.size
    truth = np.tile(classes, n_episodes)
    kw: dict[str, Any] = {
        "max_views": None if stop is not None else max_views,
        "stop": stop,
        "rng": seed,
        "n_episodes": total,
        "random_orderings": total,
    }
    if world is None:
        df = evaluate(problem, [policy], hypotheses=classes, metrics=dict(metrics), **kw)
    else:  # sampled from the other table, replayed through the planner's problem
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 1]))
        cdf = np.cumsum(world[:, :, truth], axis=1)  # (M, O, E)
        u = rng.random((world.shape[0], total))
        obs = (u[:, None, :] > cdf).sum(axis=1).T  # (E, M)
        obs = np.minimum(obs, world.shape[1] - 1)
        met = {k: v[truth] for k, v in metrics.items()}
        df = evaluate(problem, [policy], hypotheses=truth, observations=obs, metrics=met, **kw)
    if ties == "split":
        df["correct"] = tie_split_accuracy(problem, df)
    width = max_views + 1
    truth_of = df.groupby("episode", sort=True)["hypothesis"].first().to_numpy()
    res = {}
    n = problem.n_hypotheses
    for q in (*QUANTITIES, *metrics):
        col = _COLUMN.get(q, q)
        x, _ = _wide(df["episode"].to_numpy(), df["step"].to_numpy(), df[col].to_numpy(), width)
        mean = np.full((width, n), np.nan)
        se = np.full((width, n), np.nan)
        for h in classes:
            xs = x[truth_of == h]
            mean[:, h] = xs.mean(axis=0)
            se[:, h] = xs.std(axis=0, ddof=1) / np.sqrt(xs.shape[0]) if xs.shape[0] > 1 else 0.0
        res[q] = (mean, se)
    return res


def predict_curves(
    problem: Problem,
    policies: Sequence[str | Policy],
    *,
    experiment: str,
    max_views: int,
    test_objects: Mapping[str, int | str | ArrayLike] | None = None,
    metrics: Mapping[str, ArrayLike] | None = None,
    quantities: Sequence[str] = ("accuracy",),
    ties: str = "first",
    stop: StopRule | None = None,
    world: ArrayLike | None = None,
    max_nodes: int = 2_000,
    n_episodes: int = 200,
    rng: np.random.Generator | int = 0,
) -> list[dict[str, Any]]:
    """The model's predicted curve of every policy, per test object, after ``0..max_views`` views.

    Parameters
    ----------
    problem : Problem
        The problem the planners use (the learned model).
    policies : sequence of names or Policy
        Each is evaluated as given (a policy instance is reset, as :func:`activeclass.evaluate`
        does).
    experiment : str
        Written into every record.
    max_views : int
        Deepest number of views (with ``stop``: the most views an episode may take).
    test_objects : mapping of name -> hypothesis (index or name) or weights of shape (N,)
        Whose accuracy to predict: one class, or a mixture (e.g. the test set's class mix).
        Default ``{None: prior}``: the model's own prior.
    metrics : mapping of name -> array-like of shape (N, M), optional
        The model's expected per-view value of a metric for each true hypothesis (e.g. the
        expected correct correspondences); predicted as its cumulative sum over the views taken.
    quantities : sequence of str, default ("accuracy",)
        Which of :data:`QUANTITIES` to report besides ``metrics``.
    ties : {"first", "split"}
        Accuracy as the harness's ``correct``, or with ties split evenly
        (:func:`tie_split_accuracy`).
    stop : StopRule, optional
        Episodes stop by this rule (then every point is simulated).
    world : array-like of shape (M, O, N), optional
        Outcome probabilities to draw the outcomes from instead of the model's (see the module
        docstring).
    max_nodes : int, default 2000
        Largest policy tree expanded for the exact values.
    n_episodes : int, default 200
        Simulated episodes per true class beyond the exact depth.
    rng : int >= 0 or numpy.random.Generator, default 0
        The simulation's randomness (a root seed, as :func:`activeclass.evaluate`'s).

    Returns
    -------
    list of dict
        One record per test object x policy x quantity (see the module docstring), in that
        order.

    Examples
    --------
    >>> import activeclass as ac
    >>> p = ac.Problem([[[0.9, 0.1], [0.1, 0.9]], [[0.6, 0.4], [0.4, 0.6]]])
    >>> rec = predict_curves(p, ["ig-adaptive"], experiment="toy", max_views=2)[0]
    >>> rec["metric"], rec["method"], [round(m, 3) for m in rec["mean"]]
    ('predicted_accuracy', ['exact', 'exact', 'exact'], [0.5, 0.9, 0.9])
    """
    seed = root_seed("rng", rng)
    for q in quantities:
        if q not in QUANTITIES:
            raise InvalidArgument(f"quantities: {q!r} is not one of {QUANTITIES}")
    if isinstance(max_views, bool) or not isinstance(max_views, (int, np.integer)) or max_views < 0:
        raise InvalidArgument(f"max_views = {max_views!r}: expected an integer >= 0")
    for name, value in (("max_nodes", max_nodes), ("n_episodes", n_episodes)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise InvalidArgument(f"{name} = {value!r}: expected an integer >= 1")
    max_views = (
        int(min(max_views, problem.n_views)) if not problem.allow_revisit else int(max_views)
    )
    objects = {None: problem.prior} if test_objects is None else dict(test_objects)
    weights = {k: _weights(problem, str(k), v) for k, v in objects.items()}
    classes = np.flatnonzero(np.any([w > 0 for w in weights.values()], axis=0)).astype(np.intp)
    met = _checked_metrics(problem, metrics)
    w_arr = None if world is None else np.asarray(world, dtype=np.float64)
    names = [*quantities, *met]
    width = max_views + 1
    records: dict[tuple[Any, str], list[dict[str, Any]]] = {}
    for pol in [make(p) for p in policies]:
        exact = None
        if stop is None:
            exact = _exact(
                problem,
                pol,
                max_views=max_views,
                world=w_arr,
                metrics=met,
                ties=ties,
                max_nodes=max_nodes,
                seed=seed,
            )
        depth = -1 if exact is None else exact["accuracy"].shape[0] - 1
        sim = None
        if depth < max_views:
            sim = _simulated(
                problem,
                pol,
                classes,
                max_views=max_views,
                stop=stop,
                world=w_arr,
                metrics=met,
                ties=ties,
                n_episodes=n_episodes,
                seed=seed,
            )
        for obj, w in weights.items():
            records[(obj, pol.name)] = [
                _record(experiment, obj, pol.name, q, w, exact, sim, depth, width, n_episodes)
                for q in names
            ]
    pol_names = list(dict.fromkeys(name for _, name in records))
    return [rec for obj in weights for name in pol_names for rec in records[(obj, name)]]


def _checked_metrics(
    problem: Problem, metrics: Mapping[str, ArrayLike] | None
) -> dict[str, NDArray[np.float64]]:
    """Each metric as an ``(N, M)`` float array (a value per true hypothesis and view)."""
    met: dict[str, NDArray[np.float64]] = {}
    for k, v in (metrics or {}).items():
        arr = np.asarray(v, dtype=np.float64)
        if arr.shape != (problem.n_hypotheses, problem.n_views):
            raise InvalidArgument(
                f"metrics[{k!r}]: expected shape ({problem.n_hypotheses}, {problem.n_views}), "
                f"got {arr.shape}"
            )
        met[k] = arr
    return met


def _record(
    experiment: str,
    obj: Any,
    policy: str,
    q: str,
    w: NDArray[np.float64],
    exact: Mapping[str, NDArray[np.float64]] | None,
    sim: Mapping[str, tuple[NDArray[np.float64], NDArray[np.float64]]] | None,
    depth: int,
    width: int,
    n_episodes: int,
) -> dict[str, Any]:
    """One predicted curve: quantity ``q`` of ``policy`` for a test object whose true classes
    have weights ``w``, exact through ``depth`` and simulated beyond."""
    used = w > 0
    mean = np.zeros(width)
    se = np.zeros(width)
    if exact is not None:
        mean[: depth + 1] = exact[q][:, used] @ w[used]
    if sim is not None:
        m_sim, s_sim = sim[q]
        mean[depth + 1 :] = m_sim[depth + 1 :, used] @ w[used]
        se[depth + 1 :] = np.sqrt((s_sim[depth + 1 :, used] ** 2) @ w[used] ** 2)
    exact_pts = np.arange(width) <= depth
    return {
        "experiment": experiment,
        "test_object": obj,
        "policy": policy,
        "metric": f"predicted_{q}",
        "source": "model",
        "n_views": list(range(width)),
        "mean": [float(x) for x in mean],
        "se": [float(x) for x in se],
        "method": ["exact" if e else "simulated" for e in exact_pts],
        "n_episodes": [0 if e else int(n_episodes) for e in exact_pts],
    }


def compare(
    predicted: Sequence[Mapping[str, Any]], measured: Sequence[Mapping[str, Any]]
) -> list[dict[str, Any]]:
    """Measured minus predicted, per (experiment, test object, policy, metric), at the numbers
    of views both have.

    A predicted record ``predicted_<name>`` is matched with the measured record ``<name>`` of
    the same experiment, test object and policy (unmatched records are left out).

    Returns
    -------
    list of dict
        ``{experiment, test_object, policy, metric, n_views, predicted, predicted_se, measured,
        measured_se, method, difference, difference_se, z}`` (lists over ``n_views``;
        ``method`` the prediction's, ``"exact"`` or ``"simulated"`` per point; ``z`` is None
        where the difference's s.e. is 0).
    """
    by_key = {(m["experiment"], m["test_object"], m["policy"], m["metric"]): m for m in measured}
    rows = []
    for p in predicted:
        metric = str(p["metric"]).removeprefix("predicted_")
        m = by_key.get((p["experiment"], p["test_object"], p["policy"], metric))
        if m is None:
            continue
        at_m = {int(k): i for i, k in enumerate(m["n_views"])}
        idx = [(i, at_m[int(k)]) for i, k in enumerate(p["n_views"]) if int(k) in at_m]
        pm = np.array([p["mean"][i] for i, _ in idx], dtype=float)
        ps = np.array([p["se"][i] for i, _ in idx], dtype=float)
        mm = np.array([m["mean"][j] for _, j in idx], dtype=float)
        ms = np.array([m["se"][j] for _, j in idx], dtype=float)
        diff, dse = mm - pm, np.sqrt(ps**2 + ms**2)
        rows.append(
            {
                "experiment": p["experiment"],
                "test_object": p["test_object"],
                "policy": p["policy"],
                "metric": metric,
                "n_views": [int(p["n_views"][i]) for i, _ in idx],
                "predicted": pm.tolist(),
                "predicted_se": ps.tolist(),
                "measured": mm.tolist(),
                "measured_se": ms.tolist(),
                "method": [p["method"][i] for i, _ in idx] if "method" in p else None,
                "difference": diff.tolist(),
                "difference_se": dse.tolist(),
                "z": [None if s == 0 else float(d / s) for d, s in zip(diff, dse, strict=True)],
            }
        )
    return rows


def markdown_table(
    rows: Sequence[Mapping[str, Any]], *, steps: Sequence[int], digits: int = 3
) -> list[str]:
    """Lines of a Markdown table of :func:`compare` rows: one line per (experiment, test
    object, policy, metric), one cell ``predicted / measured (difference, s.e.)`` per number of
    views in ``steps``."""
    head = "| experiment | test object | policy | metric | " + " | ".join(
        f"{k} views: predicted / measured (measured - predicted, s.e.)" for k in steps
    )
    lines = [head + " |", "|---|---|---|---|" + "---|" * len(steps)]
    for r in rows:
        at = {int(k): i for i, k in enumerate(r["n_views"])}
        cells = []
        for k in steps:
            if k not in at:
                cells.append("n/a")
                continue
            i = at[k]
            cells.append(
                f"{r['predicted'][i]:.{digits}f} / {r['measured'][i]:.{digits}f} "
                f"({r['difference'][i]:+.{digits}f}, {r['difference_se'][i]:.{digits}f})"
            )
        lines.append(
            f"| {r['experiment']} | {r['test_object']} | {r['policy']} | {r['metric']} | "
            + " | ".join(cells)
            + " |"
        )
    return lines


def plot_predicted_vs_measured(
    predicted: Sequence[Mapping[str, Any]],
    measured: Sequence[Mapping[str, Any]],
    path: str | Path,
    *,
    metric: str = "accuracy",
    title: str | None = None,
    ylabel: str | None = None,
    policies: Sequence[str] | None = None,
    max_views: int | None = None,
    bounds: tuple[float, float] | None = None,
) -> Path:
    """One panel per (experiment, test object): ``metric`` against views, measured solid with
    +-1 s.e. bars, predicted dashed with a +-1 s.e. band where simulated; one colour and marker
    per policy (:func:`activeclass.plot.policy_style`), one legend outside the panels.

    Parameters
    ----------
    predicted, measured : sequence of dict
        Records of :func:`predict_curves` and :func:`measured_curves`.
    path : path
        The PNG written.
    metric : str
        The measured metric (the predicted one is ``predicted_<metric>``).
    policies : sequence of str, optional
        Which policies, in legend order (default every policy predicted).
    max_views : int, optional
        Last number of views drawn.
    bounds : (float, float), optional
        y-axis limits.

    Returns
    -------
    Path
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MaxNLocator

    from activeclass.plot import policy_style

    pred = [p for p in predicted if p["metric"] == f"predicted_{metric}"]
    if not pred:
        raise InvalidArgument(f"predicted: no record of metric 'predicted_{metric}'")
    meas = {
        (m["experiment"], m["test_object"], m["policy"]): m
        for m in measured
        if m["metric"] == metric
    }
    panels = list(dict.fromkeys((p["experiment"], p["test_object"]) for p in pred))
    names = (
        list(policies) if policies is not None else list(dict.fromkeys(p["policy"] for p in pred))
    )
    fig = Figure(figsize=(4.6 * len(panels) + 2.0, 3.8), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (exp, obj) in zip(axes, panels, strict=True):
        for i, name in enumerate(names):
            style = policy_style(name, i)
            p = next((c for c in pred if (c["experiment"], c["test_object"], c["policy"]) ==
                      (exp, obj, name)), None)  # fmt: skip
            if p is None:
                continue
            x = np.asarray(p["n_views"], dtype=float)
            keep = x <= (max_views if max_views is not None else np.inf)
            mean, se = np.asarray(p["mean"])[keep], np.asarray(p["se"])[keep]
            ax.plot(x[keep], mean, color=style["color"], linestyle="--", linewidth=1.3)
            if (se > 0).any():
                ax.fill_between(x[keep], mean - se, mean + se, color=style["color"], alpha=0.12)
            m = meas.get((exp, obj, name))
            if m is not None:
                xm = np.asarray(m["n_views"], dtype=float)
                km = xm <= (max_views if max_views is not None else np.inf)
                mm, ms = np.asarray(m["mean"])[km], np.asarray(m["se"])[km]
                ax.plot(
                    xm[km],
                    mm,
                    color=style["color"],
                    marker=style["marker"],
                    linestyle="-",
                    linewidth=1.5,
                    markersize=4,
                    label=name,
                )
                ax.vlines(xm[km], mm - ms, mm + ms, color=style["color"], linewidth=0.8)
        ax.set_title(f"{exp}: {obj}" if obj is not None else str(exp), fontsize=10)
        ax.set_xlabel("number of views")
        ax.set_ylabel(ylabel or metric)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        if bounds is not None:
            ax.set_ylim(*bounds)
        ax.grid(True, alpha=0.3)
    handles, _ = axes[0].get_legend_handles_labels()
    handles += [
        Line2D([], [], color="0.3", linestyle="-", label="measured (test data, +-1 s.e.)"),
        Line2D([], [], color="0.3", linestyle="--", label="predicted by the model"),
    ]
    fig.legend(handles=handles, loc="outside right upper", frameon=False, fontsize=8)
    if title:
        fig.suptitle(title)
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out
