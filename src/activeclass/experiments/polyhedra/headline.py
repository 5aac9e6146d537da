"""The polyhedra headline (the numbers set beside the paper's), its notes and ``report.md``."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from activeclass.experiments.polyhedra.config import PolyhedraConfig
from activeclass.report import fmt

__all__ = ["find", "headline", "notes", "predicted_headline", "report_md"]

if TYPE_CHECKING:
    from activeclass.experiments.protocol import ClaimRow


def _pct(x: float | None) -> str:
    return fmt(x, pct=True, signed=True, digits=1)


def _dec(x: float | None) -> str:
    return fmt(x, digits=3)


def find(curves: list[dict[str, Any]], **match: str) -> dict[str, Any] | None:
    """The first curve whose fields equal ``match``, or ``None``."""
    for c in curves:
        if all(c[k] == v for k, v in match.items()):
            return c
    return None


def _at_3_and_6_views(c: dict[str, Any]) -> dict[str, float]:
    """``{"3_views": mean, "6_views": mean}`` of a curve (the view counts it has)."""
    nv = c["n_views"]
    return {f"{k}_views": float(c["mean"][nv.index(k)]) for k in (3, 6) if k in nv}


def headline(curves: list[dict[str, Any]], cfg: PolyhedraConfig, detector: str) -> dict[str, Any]:
    """The headline numbers of ``summary.json`` (gains over random, adaptivity, accuracies) from the curves."""
    head: dict[str, Any] = {
        "detector": detector,
        "paper_detector": "surf",
        "surf_available": detector == "surf",
    }
    objects = list(cfg.test_objects)
    head["gain_over_random_correct_correspondences"] = _correspondence_gains(curves, objects)
    for key, metric in (
        ("accuracy", "accuracy"),
        ("accuracy_ties_to_first_class", "accuracy_first_index"),
    ):
        acc: dict[str, Any] = {}
        for exp in ("4a", "4b"):
            acc[exp] = {}
            for obj in objects:
                acc[exp][obj] = {}
                for c in curves:
                    if (c["experiment"], c["test_object"], c["metric"]) != (exp, obj, metric):
                        continue
                    acc[exp][obj][c["policy"]] = _at_3_and_6_views(c)
        head[key] = acc
    at_prior: dict[str, Any] = {}
    for c in curves:
        if c["metric"] != "belief_at_prior":
            continue
        vals = _at_3_and_6_views(c)
        if any(v > 0 for v in vals.values()):
            at_prior.setdefault(c["experiment"], {}).setdefault(c["test_object"], {})[
                c["policy"]
            ] = vals
    head["fraction_belief_still_at_prior"] = at_prior
    # how often adaptive IG is ahead, over view counts 1..M-1 (every policy ties at M)
    for exp in ("4a", "4b"):
        head[f"adaptive_ahead_{exp}"] = _adaptive_ahead(curves, objects, exp)
    return head


def _correspondence_gains(curves: list[dict[str, Any]], objects: list[str]) -> dict[str, Any]:
    """Per score or IG policy: its best relative gain over random in correct correspondences
    (experiment 4a), pooled over the test objects and per object."""
    gains: dict[str, Any] = {}
    for pol in (
        "ig-nonadaptive",
        "ig-adaptive",
        "score-nonadaptive",
        "score-adaptive",
        "score-oracle",
    ):
        per_obj = {}
        means_p, means_r = [], []
        for obj in objects:
            p = find(
                curves,
                experiment="4a",
                test_object=obj,
                policy=pol,
                metric="correct_correspondences",
            )
            r = find(
                curves,
                experiment="4a",
                test_object=obj,
                policy="random",
                metric="correct_correspondences",
            )
            if p is None or r is None:
                continue
            mp, mr = np.asarray(p["mean"]), np.asarray(r["mean"])
            means_p.append(mp)
            means_r.append(mr)
            per_obj[obj] = _best_gain(mp, mr, p["n_views"])
        if means_p:
            pooled = _best_gain(
                np.mean(means_p, axis=0), np.mean(means_r, axis=0), curves[0]["n_views"]
            )
            gains[pol] = {"pooled": pooled, **per_obj}
    return gains


def _adaptive_ahead(curves: list[dict[str, Any]], objects: list[str], exp: str) -> dict[str, Any]:
    """How often adaptive IG's accuracy is at or above non-adaptive IG's and random's, per
    test object of experiment ``exp``."""
    ahead: dict[str, Any] = {}
    for obj in objects:
        a, n, r = (
            find(curves, experiment=exp, test_object=obj, policy=p, metric="accuracy")
            for p in ("ig-adaptive", "ig-nonadaptive", "random")
        )
        if a is None or n is None or r is None:
            continue
        ma, mn, mr = (np.asarray(x["mean"])[:-1] for x in (a, n, r))
        ahead[obj] = {
            "fraction_adaptive_ge_nonadaptive": float(np.mean(ma >= mn)),
            "fraction_adaptive_gt_nonadaptive": float(np.mean(ma > mn)),
            "fraction_adaptive_lt_nonadaptive": float(np.mean(ma < mn)),
            "fraction_adaptive_ge_random": float(np.mean(ma >= mr)),
            "mean_gap_adaptive_minus_nonadaptive": float(np.mean(ma - mn)),
            "mean_gap_adaptive_minus_random": float(np.mean(ma - mr)),
        }
    return ahead


def _best_gain(mean_p: np.ndarray, mean_r: np.ndarray, n_views: Sequence[int]) -> dict[str, Any]:
    """Largest relative gain ``mean_p / mean_r - 1`` over view counts, and where it occurs."""
    rel = np.divide(mean_p - mean_r, mean_r, out=np.zeros_like(mean_p), where=mean_r > 0)
    k = int(np.argmax(rel))
    return {
        "best_relative_gain": float(rel[k]),
        "at_n_views": int(n_views[k]),
        "relative_gain_at_3": float(rel[list(n_views).index(3)]) if 3 in n_views else None,
        "relative_gain_at_6": float(rel[list(n_views).index(6)]) if 6 in n_views else None,
    }


def report_md(summary: dict[str, Any], paper: dict[str, str], rows: Sequence[ClaimRow]) -> str:
    """``report.md``: the run, the claim rows (``Experiment.claims``), tables and notes.

    ``paper`` maps a claim key to the paper's words (``Experiment.claims_checked``).
    """
    head = summary["headline"]
    cfg = summary["config"]
    gains = head["gain_over_random_correct_correspondences"]
    lines = [
        "# Polyhedra in noisy depth maps (paper Section 5.1): our reproduction",
        "",
        f"Run: {'quick' if summary['quick'] else 'full'}, seed {summary['seed']}, "
        f"wall time {summary['wall_time_s']:.1f} s"
        + (
            f" (stages read from the cache: {', '.join(summary['cached_stages'])})"
            if summary["cached_stages"]
            else ""
        )
        + f". Detector that ran: **{head['detector']}** "
        f"(the paper used SURF; SURF available here: {head['surf_available']}). "
        f"{cfg['n_azimuths']} azimuths x elevations {cfg['elevations_deg']} = "
        f"{summary['n_views']} views, {cfg['resolution']}x{cfg['resolution']} px, noise "
        f"sigma {cfg['sigma']} m, {cfg['n_train']} training and {cfg['n_test']} test renders per "
        f"(class, view), random baseline over {cfg['n_random']} orderings per test instance.",
        "",
        "## Verdict",
        "",
        *(f"- *{r.what}*: paper {r.paper}; ours {r.ours} (**{r.verdict}**)." for r in rows),
        "",
        "## 4a. Cube vs tetrahedron: correct correspondences",
        "",
        f"Paper: {paper['correspondence-gain']} {paper['two-class-adaptivity']}",
        "",
        "| policy | best gain over random (pooled) | at views | gain at 3 | gain at 6 | "
        + " | ".join(f"best gain, {o}" for o in cfg["test_objects"])
        + " |",
        "|---|---|---|---|---|" + "---|" * len(cfg["test_objects"]),
    ]
    for pol, g in gains.items():
        p = g["pooled"]
        per = " | ".join(
            f"{_pct(g[o]['best_relative_gain'])} @ {g[o]['at_n_views']}" if o in g else "n/a"
            for o in cfg["test_objects"]
        )
        lines.append(
            f"| {pol} | {_pct(p['best_relative_gain'])} | {p['at_n_views']} | "
            f"{_pct(p['relative_gain_at_3'])} | {_pct(p['relative_gain_at_6'])} | "
            f"{per} |"
        )
    lines += _accuracy_md(head)
    lines += _adaptivity_md(head, paper)
    if summary["skipped_policies"]:
        lines += ["", "Not run: " + "; ".join(summary["skipped_policies"]) + "."]
    lines += _predicted_md(summary)
    lines += ["", "## Where we differ from the paper, and why", ""]
    lines += [f"- {note}" for note in summary["notes"]]
    lines += ["", "Figures: " + ", ".join(f"`{Path(f).name}`" for f in summary["figures"]), ""]
    return "\n".join(lines)


def _accuracy_md(head: dict[str, Any]) -> list[str]:
    """``report.md``'s accuracy table at 3 and 6 views (ties split and ties to the first)."""
    lines = [
        "",
        "## Accuracy at 3 and 6 views",
        "",
        "Bayes decision under 0/1 loss; `split` counts a tie among k classes as 1/k correct, "
        "`first` is the harness's decision, which gives ties to the first-listed class "
        "(the tetrahedron).",
        "",
        "| experiment | test object | policy | 3 views (split) | 6 views (split) | "
        "3 views (first) | 6 views (first) |",
        "|---|---|---|---|---|---|---|",
    ]
    first = head["accuracy_ties_to_first_class"]
    for exp, per_obj in head["accuracy"].items():
        for obj, per_pol in per_obj.items():
            for pol, a in per_pol.items():
                f = first[exp][obj].get(pol, {})
                lines.append(
                    f"| {exp} | {obj} | {pol} | {_dec(a.get('3_views'))} | "
                    f"{_dec(a.get('6_views'))} | {_dec(f.get('3_views'))} | "
                    f"{_dec(f.get('6_views'))} |"
                )
    return lines


def _adaptivity_md(head: dict[str, Any], paper: dict[str, str]) -> list[str]:
    """``report.md``'s table of adaptive against non-adaptive IG, per experiment and object."""
    lines = [
        "",
        "## Is adaptive IG ahead of non-adaptive IG? (accuracy, view counts 1 to M-1)",
        "",
        f"Paper, two classes: {paper['two-class-adaptivity']} "
        f"Paper, five classes: {paper['five-class-adaptivity']}",
        "",
        "| experiment | test object | adaptive >= non-adaptive | adaptive > non-adaptive | "
        "adaptive < non-adaptive | adaptive >= random | mean gap vs non-adaptive | "
        "mean gap vs random |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for exp in ("4a", "4b"):
        for obj, a in head[f"adaptive_ahead_{exp}"].items():
            lines.append(
                f"| {exp} | {obj} | {a['fraction_adaptive_ge_nonadaptive']:.2f} | "
                f"{a['fraction_adaptive_gt_nonadaptive']:.2f} | "
                f"{a['fraction_adaptive_lt_nonadaptive']:.2f} | "
                f"{a['fraction_adaptive_ge_random']:.2f} | "
                f"{a['mean_gap_adaptive_minus_nonadaptive']:+.3f} | "
                f"{a['mean_gap_adaptive_minus_random']:+.3f} |"
            )
    return lines


def predicted_headline(
    comparison: Sequence[dict[str, Any]], checks: dict[str, Any], n_views: Sequence[int] = (2, 3)
) -> dict[str, Any]:
    """The headline's ``predicted_vs_measured``: per experiment, test object and policy, the
    model's predicted accuracy (ties split) beside the measured one at ``n_views`` views
    (with ``z`` of measured - predicted); and ``five_class_tie``, the 4b adaptivity gap
    (ig-adaptive minus ig-nonadaptive) at 2 views predicted, in the test world and measured."""
    acc: dict[str, Any] = {}
    for r in comparison:
        if r["metric"] != "accuracy":
            continue
        at = {int(k): i for i, k in enumerate(r["n_views"])}
        acc.setdefault(r["experiment"], {}).setdefault(r["test_object"], {})[r["policy"]] = {
            f"{k}_views": {
                "predicted": r["predicted"][at[k]],
                "measured": r["measured"][at[k]],
                "z": r["z"][at[k]],
            }
            for k in n_views
            if k in at
        }
    gap = checks["adaptivity_gap"]["4b"]
    i = gap["n_views"].index(2) if 2 in gap["n_views"] else 0
    tie: dict[str, Any] = {"n_views": gap["n_views"][i]}
    for obj, v in gap.items():
        if isinstance(v, dict):
            tie[obj] = {
                key: v[key][i]
                for key in ("predicted", "predicted_alpha_cv", "test_world", "measured")
                if key in v
            }
            tie[obj]["measured_se"] = v["measured_se"][i]
    return {"accuracy": acc, "five_class_tie": tie}


def _predicted_md(summary: dict[str, Any]) -> list[str]:
    """``report.md``'s sections on the model's predicted curves and the model checks."""
    pvm = summary.get("predicted_vs_measured")
    checks = summary.get("model_checks")
    if not pvm or not checks:
        return []
    from activeclass.experiments.predicted import markdown_table

    rows = [r for r in pvm["comparison"] if r["metric"] == "accuracy"]
    lines = [
        "",
        "## Predicted by the learned model vs measured on the test renders",
        "",
        "The planners' own model predicts each policy's accuracy (ties split): exact over "
        f"every outcome through the depth whose policy tree fits in {pvm['settings']['max_nodes']} "
        "nodes, simulated on worlds drawn from the model beyond it "
        f"({pvm['settings']['n_episodes_simulated']} episodes per test object). Measured: the "
        "test renders, s.e. clustered by test instance. Figure: `fig_predicted_vs_measured.png`.",
        "",
        *markdown_table(rows, steps=(1, 2, 3, 4)),
        "",
        "## Which assumption breaks? (model checks)",
        "",
    ]
    dep, cal, sh = checks["dependence"], checks["calibration"], checks["shift"]
    for role in ("test", "train"):
        d = dep[role]
        lines.append(
            f"- Views of one {role} instance given its class: mean pairwise I(O_m; O_m' | H) "
            f"{d['mean_pair_cmi_nats']:.4f} nats against {_dec(d['null_mean'])} "
            f"(sd {fmt(d['null_sd'], digits=4)}) for independent views (permutation null, "
            f"{d['n_permutations']} shuffles; p = {d['p_value']:.2f})."
        )
    lines.append(
        f"- Calibration of the five-class model (alpha {cal['alpha']:.3g}) on the test renders: "
        f"expected calibration error {cal['expected_calibration_error']:.3f}; each cell's most "
        f"likely outcome is forecast at {cal['modal_forecast']:.3f} on average and seen in "
        f"{cal['modal_frequency']:.3f} of the test renders; test log loss "
        f"{cal['test_log_loss_nats']:.3f} nats per render."
    )
    cv = checks.get("calibration_cv_alpha")
    if cv is not None:
        lines.append(
            f"- The same model with the smoothing chosen by leave-one-render-out log-likelihood "
            f"on the training renders (alpha {cv['alpha']:.3g}; not used by the planners): "
            f"expected calibration error {cv['expected_calibration_error']:.3f}, modal forecast "
            f"{cv['modal_forecast']:.3f} against {cv['modal_frequency']:.3f} seen, test log loss "
            f"{cv['test_log_loss_nats']:.3f} nats per render."
        )
    cells = "; ".join(
        f"{c['class']} at view {c['view']}: train {c['train']}, test {c['test']} (p {c['p']:.3g})"
        for c in sh["cells"][:4]
    )
    lines.append(
        f"- Training vs test outcome counts per (view, class): {sh['n_below_level']} of "
        f"{sh['n_cells']} testable cells differ at p < {sh['level']} "
        f"({sh['expected_below_level']:.1f} expected by chance)"
        + (f": {cells} (outcomes {', '.join(sh['outcomes'])})." if cells else ".")
    )
    lines += _gap_md(checks["adaptivity_gap"])
    return lines


def _gap_md(gap: dict[str, Any]) -> list[str]:
    """``report.md``'s adaptivity-gap table: predicted, other worlds and measured."""
    lines = [
        "",
        "Adaptivity gap (ig-adaptive minus ig-nonadaptive accuracy, ties split), each cell "
        "A / B / C / D (s.e.): A predicted by the planners' model; B the same planners with "
        "outcomes from the model re-fitted with the smoothing chosen on the training renders "
        "(alpha cv); C with the test renders' outcome frequencies, views independent (test "
        "world); D measured on the test renders (paired s.e.):",
        "",
        "| experiment | test objects | "
        + " | ".join(f"{k} views" for k in gap["4b"]["n_views"])
        + " |",
        "|---|---|" + "---|" * len(gap["4b"]["n_views"]),
    ]
    for exp, g in gap.items():
        for obj, v in g.items():
            if not isinstance(v, dict):
                continue
            cv = v.get("predicted_alpha_cv", [float("nan")] * len(v["predicted"]))
            row = [
                f"{p:+.3f} / {c:+.3f} / {t:+.3f} / {m:+.3f} ({s:.3f})"
                for p, c, t, m, s in zip(
                    v["predicted"],
                    cv,
                    v["test_world"],
                    v["measured"],
                    v["measured_se"],
                    strict=True,
                )
            ]
            lines.append(f"| {exp} | {obj} ({v['n_instances']}) | " + " | ".join(row) + " |")
    return lines


def notes(
    head: dict[str, Any],
    cfg: PolyhedraConfig,
    model: dict[str, Any],
    checks: dict[str, Any] | None = None,
) -> list[str]:
    """Plain-language notes for ``report.md`` on how this run differs from the paper's setting
    (and, given the model checks, where the learned model's prediction departs from the test
    renders)."""
    notes = []
    if head["detector"] != "surf":
        notes.append(
            f"Features are {head['detector'].upper()}, not SURF: SURF is patented and absent from "
            "the OpenCV builds on PyPI. Counts of features and correspondences therefore differ "
            "in scale from the paper's."
        )
    notes.append(
        "The paper gives no renderer, image size, field of view, matcher or template set. We "
        "use exact ray-cast depth at "
        f"{cfg.resolution}x{cfg.resolution} px, a fixed linear depth-to-intensity ramp, "
        "noise-free templates per (class, view) and Lowe's ratio test "
        f"({cfg.ratio}); correspondence counts are our definition, not the paper's."
    )
    notes.append(
        "Our planners plan on a learned observation model (outcome = best-matching class or "
        "'none', smoothed confusion over training renders), and `score-*` uses the paper's "
        "expected correct minus false correspondences taken over the belief; `score-oracle` "
        "uses the true class and is not a realizable planner."
    )
    gains = head["gain_over_random_correct_correspondences"]
    if "score-nonadaptive" in gains and "ig-nonadaptive" in gains:
        sc, ig = gains["score-nonadaptive"]["pooled"], gains["ig-nonadaptive"]["pooled"]
        notes.append(
            "In the paper's two-object experiment the 'information gain' of a view is computed "
            "from the expected correct minus expected false correspondences, which is our "
            f"`score-nonadaptive`: its best gain in correct correspondences over random is "
            f"{100 * sc['best_relative_gain']:+.1f}% at {sc['at_n_views']} views (pooled over "
            f"test objects), against the paper's +35%. Shannon information gain on the learned "
            f"observation model (`ig-nonadaptive`) does not target correspondence counts: its "
            f"best gain is {100 * ig['best_relative_gain']:+.1f}% at {ig['at_n_views']} views, "
            f"and {_pct(ig['relative_gain_at_3'])} at 3 views, because the views that "
            "tell the classes apart are not the ones with the most correspondences."
        )
    acc = model["single_view_accuracy_5"]
    notes.append(
        "Fraction of single training renders whose outcome (best-matching template) names the "
        "true class, five classes, mean over views: "
        + ", ".join(f"{k} {v:.2f}" for k, v in acc.items())
        + ". The planners use the whole learned confusion, so a view can be informative even "
        "when its outcome rarely names the true class; once a few informative views are taken "
        "the accuracy curves saturate, and the policies differ only over the first views."
    )
    if head.get("fraction_belief_still_at_prior"):
        cases = [
            f"{exp} {obj} {pol} ({v.get('3_views', 0):.2f} at 3 views)"
            for exp, per_obj in head["fraction_belief_still_at_prior"].items()
            for obj, per_pol in per_obj.items()
            for pol, v in per_pol.items()
            if v.get("3_views", 0) > 0.5
        ]
        if cases:
            notes.append(
                "Some policies first take views whose outcome is the same for every class "
                "(e.g. both solids' renders match the cube template best), so the posterior "
                "stays at the prior (every class tied); "
                "fraction of episodes still at the prior: " + "; ".join(cases) + ". The "
                "harness's decision gives such ties to the first-listed class, so the reported "
                "accuracy splits ties evenly instead (both are in summary.json)."
            )
    notes.append(
        "Error bars are one standard deviation over episodes (test instances x random "
        "orderings); for accuracy they are of 0/1 outcomes, so they are wide, and the figures "
        "clip them to [0, 1]."
    )
    if checks:
        notes.append(_gap_note(checks))
    return notes


def _gap_note(checks: dict[str, Any]) -> str:
    """The five-class tie in numbers, and which assumption the model checks point at (each
    clause follows from the numbers it quotes, so it holds for any run)."""
    g = checks["adaptivity_gap"]["4b"]
    ks = g["n_views"]
    i = ks.index(2) if 2 in ks else 0
    v = g["all classes"]
    pred, tw, meas, se = (v[k][i] for k in ("predicted", "test_world", "measured", "measured_se"))
    cv = v.get("predicted_alpha_cv", [None] * len(ks))[i]
    dep = checks["dependence"]["test"]
    cal, cal_cv = checks["calibration"], checks.get("calibration_cv_alpha")
    text = (
        f"Five classes, ig-adaptive minus ig-nonadaptive accuracy at {ks[i]} views over every "
        f"class's test renders: the planners' model predicts {pred:+.3f}, the test renders "
        f"measure {meas:+.3f} (s.e. {se:.3f}). "
    )
    if se > 0 and abs(tw - meas) <= 2 * se:
        text += (
            f"The same planners with outcomes drawn independently per view from the test "
            f"renders' frequencies reach {tw:+.3f}, within 2 s.e. of the measurement, so "
            "treating the views as independent given the class is not what breaks"
        )
    else:
        text += (
            f"With outcomes drawn independently per view from the test renders' frequencies "
            f"the gap is {tw:+.3f}, not the measured one, so the views' dependence matters"
        )
    text += (
        f" (pairwise I(O_m; O_m' | H) {dep['mean_pair_cmi_nats']:.4f} nats against "
        f"{_dec(dep['null_mean'])} for independent views, p = {dep['p_value']:.2f}). "
    )
    under = cal["modal_forecast"] < cal["modal_frequency"]
    text += (
        f"The learned likelihoods (alpha {cal['alpha']:.3g}) forecast each cell's most likely "
        f"outcome at {cal['modal_forecast']:.3f} where the test renders show it "
        f"{cal['modal_frequency']:.3f} of the time ("
        + ("under-confident" if under else "over-confident")
        + f", expected calibration error {cal['expected_calibration_error']:.3f})"
    )
    if cal_cv is not None and cv is not None:
        text += (
            f"; with the smoothing chosen on the training renders (alpha {cal_cv['alpha']:.3g},"
            f" calibration error {cal_cv['expected_calibration_error']:.3f}) the same planners "
            f"are predicted at {cv:+.3f}"
        )
        if se > 0 and abs(cv - meas) > abs(pred - meas) and abs(tw - meas) <= 2 * se:
            sh = checks["shift"]
            text += (
                ", further from the measurement: the calibration as a whole is not what breaks "
                "either. What the test world has and the model lacks is the test frequencies of "
                "the few cells the planners' second view hinges on; training and test counts "
                f"differ in {sh['n_below_level']} of {sh['n_cells']} cells at p < {sh['level']} "
                f"({sh['expected_below_level']:.1f} expected by chance): no sign of a shift, so "
                "what differs is consistent with the sampling noise of the learned cells (not "
                "tested further here)"
            )
    return text + ". Details: the model-check sections of report.md."
