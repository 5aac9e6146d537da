"""The performance figure: PNG + SVG, one line per policy, matplotlib imported only when used."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import activeclass as ac
from figure_checks import legends_clear_of_data


def test_importing_plot_does_not_import_matplotlib() -> None:
    code = (
        "import sys, activeclass.plot, activeclass.report, activeclass.io; "
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "False"


@pytest.fixture(scope="module")
def table():
    p = ac.Problem(
        [[[0.9, 0.2, 0.5], [0.1, 0.8, 0.5]], [[0.7, 0.7, 0.1], [0.3, 0.3, 0.9]], [[0.5] * 3] * 2]
    )
    return ac.evaluate(p, ["random", "ig-adaptive", "ig-nonadaptive"], max_views=3, n_episodes=20)


def test_performance_writes_png_and_svg(tmp_path: Path, table) -> None:
    pytest.importorskip("matplotlib")
    from activeclass import plot

    fig = plot.performance(table, "correct", title="toy", path=tmp_path / "fig" / "accuracy.png")
    png, svg = tmp_path / "fig" / "accuracy.png", tmp_path / "fig" / "accuracy.svg"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "random",
        "ig-adaptive",
        "ig-nonadaptive",
    ]
    assert ax.get_xlabel() == "number of views" and ax.get_ylabel() == "accuracy"
    assert ax.get_title() == "toy"


def test_lines_are_the_curves_means(table) -> None:
    pytest.importorskip("matplotlib")
    from activeclass import plot
    from activeclass.report import curves_from_frame

    fig = plot.performance(table, "expected_loss", policies=["ig-adaptive"], dodge=0.0)
    (container,) = fig.axes[0].containers
    line = container.lines[0]
    (curve,) = [
        c
        for c in curves_from_frame(table, "expected_loss", experiment="")
        if c["policy"] == "ig-adaptive"
    ]
    np.testing.assert_allclose(line.get_xdata(), curve["n_views"])
    np.testing.assert_allclose(np.asarray(line.get_ydata(), dtype=float), curve["mean"])


def test_draws_into_a_given_axes_and_sem_bars_are_shorter(table) -> None:
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from activeclass import plot

    fig = Figure()
    ax1, ax2 = fig.subplots(1, 2)
    assert plot.performance(table, "entropy", ax=ax1, error="sd") is fig
    plot.performance(table, "entropy", ax=ax2, error="sem")

    def bar_len(ax):  # vertical extent of the first error bar segment of the first policy
        segs = ax.collections[0].get_segments()
        return max(abs(s[1][1] - s[0][1]) for s in segs)

    assert bar_len(ax2) < bar_len(ax1)


def test_svg_output_is_reproducible(tmp_path: Path, table) -> None:
    pytest.importorskip("matplotlib")
    from activeclass import plot

    plot.performance(table, "correct", path=tmp_path / "a")
    plot.performance(table, "correct", path=tmp_path / "b")
    assert (tmp_path / "a.svg").read_bytes() == (tmp_path / "b.svg").read_bytes()


def test_bad_arguments(table) -> None:
    pytest.importorskip("matplotlib")
    from activeclass import plot

    with pytest.raises(ac.InvalidProblem, match="'gbs' is not in the results"):
        plot.performance(table, "correct", policies=["gbs"])
    with pytest.raises(ac.InvalidProblem, match="error = 'iqr'"):
        plot.performance(table, "correct", error="iqr")
    with pytest.raises(ac.InvalidProblem, match="nothing to plot"):
        plot.curves([])
    with pytest.raises(ac.InvalidProblem, match="no column 'nope'"):
        plot.performance(table, "nope")


def test_policy_styles_are_stable() -> None:
    from activeclass.plot import policy_style

    assert policy_style("random") == policy_style("random", 5)
    assert policy_style("ig-adaptive")["color"] != policy_style("random")["color"]
    assert policy_style("my-policy", 1)["color"] != policy_style("my-policy", 2)["color"]


def test_one_colour_and_marker_per_policy_in_every_figure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same policy name looks the same in the core plot and every experiment's figures."""
    from matplotlib.colors import to_rgba

    from activeclass import plot
    from activeclass.experiments.polyhedra.figures import plot_curves
    from activeclass.experiments.sonar.figures import performance_figure
    from activeclass.plot import policy_style

    def curve(policy: str, obj: str = "cube", metric: str = "accuracy") -> dict:
        return {"experiment": "4a", "test_object": obj, "policy": policy, "metric": metric,
                "n_views": [1, 2, 3], "mean": [0.2, 0.5, 0.9], "sd": [0.1, 0.1, 0.1]}  # fmt: skip

    def looks(fig: Any) -> dict[str, tuple[Any, ...]]:
        """Legend label -> (colour, marker) of its data line, over every panel."""
        out = {}
        for ax in fig.axes:
            for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
                line = handle.lines[0] if hasattr(handle, "lines") else handle  # errorbar
                out[label] = (to_rgba(line.get_color()), line.get_marker())
        return out

    names = ["random", "ig-adaptive", "ig-nonadaptive", "score-nonadaptive", "ec2"]
    core = looks(plot.curves([curve(n) for n in names]))
    poly_curves = [curve(n, obj) for n in names for obj in ("cube", "tetrahedron")]
    from matplotlib.figure import Figure

    drawn: list[Figure] = []  # every figure the experiments save
    real_savefig = Figure.savefig

    def keep(self: Figure, *a: Any, **k: Any) -> None:
        drawn.append(self)
        real_savefig(self, *a, **k)

    monkeypatch.setattr(Figure, "savefig", keep)
    assert plot_curves(poly_curves, "4a", "accuracy", "t", tmp_path / "p.png").is_file()
    performance_figure([curve("random"), curve("predicted-informativeness")], tmp_path / "s")
    poly = looks(drawn[0])
    sonar = {k.split(" ")[0]: v for k, v in looks(drawn[1]).items()}
    for name in names:
        want = (to_rgba(policy_style(name)["color"]), policy_style(name)["marker"])
        assert core[name] == want == poly[name], name
    assert core["ig-adaptive"][0] != core["random"][0]
    assert sonar["random"][0] == core["random"][0]  # no markers there (75 views), same colour
    assert sonar["predicted-informativeness"][0] == to_rgba(
        policy_style("predicted-informativeness")["color"]
    )


# -- readable figures: legends outside the data, labels that do not collide, markers --------


def test_curves_put_the_legend_outside_the_data(table) -> None:
    pytest.importorskip("matplotlib")
    from activeclass import plot

    fig = plot.performance(table, "correct")
    assert fig.axes[0].get_legend() is not None
    assert legends_clear_of_data(fig) == []
    inside = plot.performance(table, "correct")
    inside.axes[0].legend(loc="center")  # the check can fail
    assert legends_clear_of_data(inside) != []
    with pytest.raises(ac.InvalidProblem, match="legend = 'top'"):
        plot.performance(table, "correct", legend="top")


def test_labels_of_points_never_overlap_and_coinciding_points_share_one() -> None:
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from activeclass.plot import _renderer, label_points

    fig = Figure(figsize=(4, 3))
    ax = fig.subplots()
    rng = np.random.default_rng(0)
    x = np.r_[rng.random(14), 0.5, 0.5004]  # the last two sit on one pixel
    y = np.r_[rng.random(14), 0.5, 0.5]
    x[3], y[3] = x[2] + 0.04, y[2] + 0.03  # near neighbours: labels would collide unmoved
    ax.scatter(x, y)
    texts = label_points(ax, x, y, [str(i) for i in range(len(x))])
    labels = [t.get_text() for t in texts]
    assert "14, 15" in labels and len(labels) == 15
    r = _renderer(fig)
    boxes = [t.get_window_extent(r) for t in texts]
    overlaps = [(a, b) for i, a in enumerate(labels) for j, b in enumerate(labels)
                if i < j and boxes[i].overlaps(boxes[j])]  # fmt: skip
    assert overlaps == []


def test_markers_differ_within_every_group_that_shares_a_figure() -> None:
    from activeclass.plot import STYLE_GROUPS, policy_style

    for group, names in STYLE_GROUPS.items():
        markers = [policy_style(n)["marker"] for n in names]
        dup = {m for m in markers if markers.count(m) > 1}
        assert not dup, (group, [n for n in names if policy_style(n)["marker"] in dup])
    # the theory figure's case: greedy IG is not drawn like any optimum
    ig = policy_style("ig-adaptive")["marker"]
    assert ig not in {policy_style(f"optimal {k}")["marker"] for k in ("adaptive", "fixed set",
                                                                       "fixed ordering")}  # fmt: skip


def test_theory_figures_name_the_metric_and_keep_legends_outside(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import pandas as pd
    from matplotlib.figure import Figure

    from activeclass.theory.figures import theorem_figure

    drawn: list[Figure] = []
    real = Figure.savefig
    monkeypatch.setattr(
        Figure, "savefig", lambda self, *a, **k: (drawn.append(self), real(self, *a, **k))
    )
    n = np.array([2, 4, 8, 16])
    table = pd.DataFrame({"N": n, "adaptive": np.log2(n), "fixed_set": n - 1.0,
                          "fixed_order": (n + 3) / 2.0, "ig_adaptive": np.log2(n)})  # fmt: skip
    theorem_figure(table, tmp_path / "t.png")
    (fig,) = drawn
    ax = fig.axes[0]
    assert "expected views to zero loss" in ax.get_title()
    assert legends_clear_of_data(fig) == []
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    # the bounds stay visible under the optima that meet them: wider than any series
    assert lines["bound N - 1 (non-adaptive)"].get_linewidth() > 3 * max(
        ln.get_linewidth() for k, ln in lines.items() if not k.startswith("bound")
    )
    markers = [ln.get_marker() for k, ln in lines.items() if not k.startswith("bound")]
    assert len(set(markers)) == len(markers)
