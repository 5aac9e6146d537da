"""The command line end to end: validate, plan, evaluate, examples and the plug-in convention.

Most tests call ``main(argv)`` in-process (fast); a few run ``python -m activeclass`` to check
real exit codes, stderr and start-up imports.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import activeclass as ac
from activeclass.cli import app as cli
from activeclass.io import load_problem


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "activeclass", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def _one_line_error(err: str) -> str:
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("activeclass: error: ")
    return lines[0]


@pytest.fixture
def bad_file(tmp_path: Path) -> Path:
    f = tmp_path / "bad.yaml"
    f.write_text("layout: view-hypothesis-outcome\nlikelihood:\n  - [[0.5, 0.5], [0.5, 0.2]]\n")
    return f


# -- validate ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["mine-or-rock", "polyhedra-toy", "ship-hull"])
def test_validate_shipped_examples(capsys: pytest.CaptureFixture[str], name: str) -> None:
    assert cli.main(["validate", f"example:{name}"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("ok: ") and f"{name}.yaml" in out


def test_validate_bad_and_missing_files(
    capsys: pytest.CaptureFixture[str], bad_file: Path, tmp_path: Path
) -> None:
    assert cli.main(["validate", str(bad_file)]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert (
        f"{bad_file}: likelihood[0][1]: probabilities for view 0, hypothesis 1 sum to 0.7" in line
    )
    assert cli.main(["validate", str(tmp_path / "none.yaml")]) == 2
    assert "none.yaml: no such file" in _one_line_error(capsys.readouterr().err)
    assert cli.main(["validate", "example:nope"]) == 2
    assert "no such shipped example" in _one_line_error(capsys.readouterr().err)
    (tmp_path / "junk.yaml").write_bytes(b"\xff\xfe\x00garbage")
    assert cli.main(["validate", str(tmp_path / "junk.yaml")]) == 2
    assert "not a UTF-8 text file" in _one_line_error(capsys.readouterr().err)


def test_validate_through_python_m(bad_file: Path) -> None:
    ok = _run("validate", "example:ship-hull")
    assert ok.returncode == 0 and "12 views" in ok.stdout and "travel-cost matrix" in ok.stdout
    bad = _run("validate", str(bad_file))
    assert bad.returncode == 2
    assert "likelihood[0][1]" in _one_line_error(bad.stderr)


# -- plan -------------------------------------------------------------------------------------


def test_plan_json_matches_the_library(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["plan", "example:mine-or-rock", "--observed", "az060=mine-like", "az000=2", "--json"]
    assert cli.main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    p = load_problem("example:mine-or-rock")
    b = ac.update(p, ac.update(p, p.initial_belief(), 1, 0), 0, 2)
    np.testing.assert_allclose([doc["belief"]["mine"], doc["belief"]["rock"]], b.probs)
    assert doc["expected_loss"] == pytest.approx(ac.expected_loss(p, b))
    assert doc["decision"] == p.decisions[ac.decide(p, b)]
    ig = ac.information_gain(p, b)
    np.testing.assert_allclose([v["information_gain"] for v in doc["views"]], ig)
    np.testing.assert_allclose(
        [v["expected_loss_after"] for v in doc["views"]], ac.expected_loss_after(p, b)
    )
    # ig-adaptive: the available view of largest information gain
    ig[[0, 1]] = -np.inf
    assert doc["next_view_index"] == int(np.argmax(ig))
    assert doc["next_view"] == p.views[doc["next_view_index"]]
    assert [o["outcome"] for o in doc["observed"]] == ["mine-like", "unclear"]
    assert [v["available"] for v in doc["views"]][:2] == [False, False]


def test_plan_names_and_indices_agree(capsys: pytest.CaptureFixture[str]) -> None:
    cli.main(["plan", "example:ship-hull", "--observed", "az090=weak", "--json"])
    by_name = json.loads(capsys.readouterr().out)
    cli.main(["plan", "example:ship-hull", "--observed", "3=3", "--json"])
    by_index = json.loads(capsys.readouterr().out)
    assert by_name["belief"] == by_index["belief"]
    assert by_name["next_view"] == by_index["next_view"]


def test_plan_cost_aware_uses_the_travel_costs(capsys: pytest.CaptureFixture[str]) -> None:
    cli.main(["plan", "example:ship-hull", "--observed", "az000=weak", "--json"])
    greedy = json.loads(capsys.readouterr().out)
    cli.main(
        [
            "plan",
            "example:ship-hull",
            "--observed",
            "az000=weak",
            "--policy",
            "cost-aware",
            "--json",
        ]
    )
    cheap = json.loads(capsys.readouterr().out)
    cost = {v["view"]: v["cost"] for v in cheap["views"]}
    assert cost[cheap["next_view"]] < cost[greedy["next_view"]]


def test_plan_table_and_stop(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["plan", "example:mine-or-rock"]) == 0
    out = capsys.readouterr().out
    assert "observed: none" in out and "next view (ig-adaptive): az060" in out
    assert (
        cli.main(
            [
                "plan",
                "example:mine-or-rock",
                "--observed",
                "az060=mine-like",
                "--tau",
                "0.5",
                "--json",
            ]
        )
        == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["stop"] is True and doc["next_view"] is None  # 1/3 <= 0.5


@pytest.mark.parametrize(
    ("observed", "fragment"),
    [
        ("az060", "expected VIEW=OUTCOME"),
        ("az999=mine-like", "unknown view 'az999'"),
        ("6=0", "unknown view '6'"),
        ("az060=gold", "unknown outcome of view az060 'gold'"),
    ],
)
def test_plan_bad_observations(
    capsys: pytest.CaptureFixture[str], observed: str, fragment: str
) -> None:
    assert cli.main(["plan", "example:mine-or-rock", "--observed", observed]) == 2
    assert fragment in _one_line_error(capsys.readouterr().err)


def test_plan_repeat_impossible_and_unknown_policy(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = ["plan", "example:mine-or-rock", "--observed", "az060=0", "--observed", "az060=1"]
    assert cli.main(argv) == 2
    assert "given twice" in _one_line_error(capsys.readouterr().err)
    f = tmp_path / "noiseless.yaml"
    f.write_text("likelihood: [[[1.0, 0.0], [0.0, 1.0]], [[1.0, 0.0], [0.0, 1.0]]]\n")
    assert cli.main(["plan", str(f), "--observed", "0=0", "1=1"]) == 2
    assert "probability 0" in _one_line_error(capsys.readouterr().err)
    assert cli.main(["plan", "example:mine-or-rock", "--policy", "psychic"]) == 2
    assert "unknown policy 'psychic'" in _one_line_error(capsys.readouterr().err)


def test_plan_json_through_python_m() -> None:
    proc = _run("plan", "example:polyhedra-toy", "--observed", "v3=reports-cube", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert max(doc["belief"], key=doc["belief"].get) == "cube"


def test_plan_says_when_no_single_view_can_change_the_decision(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # after az060=mine-like every view's E[loss] after is 1/3, the loss now
    argv = ["plan", "example:mine-or-rock", "--observed", "az060=mine-like"]
    assert cli.main([*argv, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    after = [v["expected_loss_after"] for v in doc["views"] if v["available"]]
    assert after == pytest.approx([doc["expected_loss"]] * 5)
    assert doc["one_view_can_change_decision"] is False
    assert "no single view can change the decision" in doc["note"]
    assert cli.main(argv) == 0
    assert "note: no single view can change the decision" in capsys.readouterr().out
    # with no observation, az060 lowers the expected loss: no note
    assert cli.main(["plan", "example:mine-or-rock", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["one_view_can_change_decision"] is True and doc["note"] is None


def test_plan_help_lists_every_policy(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["plan", "--help"]) == 0
    out = capsys.readouterr().out
    listed = out.split("policies:", 1)[1]
    for name in ac.policies.available():
        assert re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", listed), name


def test_plan_and_validate_import_neither_scipy_nor_jsonschema() -> None:
    # start-up: reading a valid file, one update and one decision need neither (bench row
    # startup_plan times it); an invalid file still gets jsonschema's message (test_io)
    code = (
        "import sys, activeclass.cli as c\n"
        "for argv in (['validate', 'example:mine-or-rock'],\n"
        "             ['plan', 'example:mine-or-rock', '--observed', 'az060=mine-like']):\n"
        "    assert c.main(argv) == 0\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'jsonschema', 'pandas'}"
        " | ({'numpy.ma'} & set(sys.modules))))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip().splitlines()[-1] == "[]"


# -- evaluate ---------------------------------------------------------------------------------


def test_evaluate_writes_results_figures_and_summary(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "run"
    argv = [
        "evaluate",
        "example:polyhedra-toy",
        "--policies",
        "random,ig-adaptive",
        "--max-views",
        "4",
        "--episodes",
        "30",
        "--seed",
        "1",
        "--out",
        str(out),
        "--format",
        "csv",
        "--random-orderings",
        "40",
    ]
    assert cli.main(argv) == 0
    stdout = capsys.readouterr().out
    assert "wrote 6 files" in stdout
    for name in [
        "results.csv",
        "accuracy.png",
        "accuracy.svg",
        "expected_loss.png",
        "expected_loss.svg",
        "summary.json",
    ]:
        assert (out / name).stat().st_size > 0, name
    df = pd.read_csv(out / "results.csv")
    assert set(df.policy) == {"random", "ig-adaptive"}
    assert df.groupby("policy").episode.nunique().to_dict() == {"random": 40, "ig-adaptive": 30}
    assert df.step.max() == 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 1 and summary["n_views"] == 4
    acc = [c for c in summary["curves"] if c["metric"] == "accuracy"]
    assert {c["policy"] for c in acc} == {"random", "ig-adaptive"}
    for c in acc:
        g = df[df.policy == c["policy"]]
        expected = g.groupby("step").correct.mean().to_numpy()
        np.testing.assert_allclose(c["mean"], expected)
        assert summary["headline"][c["policy"]]["final_accuracy"] == pytest.approx(expected[-1])
    # same seed, same table
    assert (
        cli.main(
            [
                *argv[:-6],
                "--out",
                str(tmp_path / "again"),
                "--format",
                "csv",
                "--random-orderings",
                "40",
                "--no-plot",
            ]
        )
        == 0
    )
    pd.testing.assert_frame_equal(df, pd.read_csv(tmp_path / "again" / "results.csv"))


def test_evaluate_with_budget_and_threshold(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = [
        "evaluate",
        "example:ship-hull",
        "--policies",
        "cost-aware,ig-adaptive",
        "--episodes",
        "20",
        "--budget",
        "3",
        "--tau",
        "0.05",
        "--out",
        str(tmp_path),
        "--no-plot",
        "--format",
        "csv",
    ]
    assert cli.main(argv) == 0
    df = pd.read_csv(tmp_path / "results.csv")
    assert df.cost.max() <= 3 + 1e-9
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["budget"] == 3 and summary["tau"] == 0.05
    assert summary["files"] == ["results.csv"]


def test_evaluate_bad_input(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, bad_file: Path, monkeypatch
) -> None:
    base = ["--out", str(tmp_path / "o"), "--episodes", "2", "--no-plot"]
    assert cli.main(["evaluate", "example:mine-or-rock", "--policies", "nope", *base]) == 2
    assert "unknown policy 'nope'" in _one_line_error(capsys.readouterr().err)
    assert cli.main(["evaluate", str(bad_file), *base]) == 2
    assert "likelihood[0][1]" in _one_line_error(capsys.readouterr().err)
    assert cli.main(["evaluate", "example:mine-or-rock", "--metrics", "wow", *base]) == 2
    assert "no column 'wow'" in _one_line_error(capsys.readouterr().err)
    assert cli.main(["evaluate", "example:mine-or-rock", "--episodes", "0", "--out", "x"]) == 2
    _one_line_error(capsys.readouterr().err)
    monkeypatch.setattr(cli.importlib.util, "find_spec", lambda name: None)
    assert cli.main(["evaluate", "example:mine-or-rock", "--format", "parquet", *base]) == 2
    assert "needs pyarrow" in _one_line_error(capsys.readouterr().err)


def test_evaluate_end_to_end_through_python_m(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    proc = _run(
        "evaluate",
        "example:mine-or-rock",
        "--policies",
        "random,ig-adaptive,expected-loss",
        "--max-views",
        "3",
        "--episodes",
        "20",
        "--random-orderings",
        "20",
        "--seed",
        "0",
        "--out",
        str(tmp_path),
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert (tmp_path / "accuracy.png").exists() and (tmp_path / "summary.json").exists()
    table = next(tmp_path.glob("results.*"))
    assert table.suffix in {".csv", ".parquet"}
    bad = _run("evaluate", str(tmp_path / "missing.yaml"), "--out", str(tmp_path))
    assert bad.returncode == 2
    assert "missing.yaml: no such file" in _one_line_error(bad.stderr)


# -- other commands ---------------------------------------------------------------------------


def test_examples_and_demo(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["examples"]) == 0
    out = capsys.readouterr().out
    assert "example:mine-or-rock" in out and "example:ship-hull" in out
    assert cli.main(["demo", "--max-views", "1"]) == 0
    assert "decision:" in capsys.readouterr().out


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([]) == 2
    assert cli.main(["plan"]) == 2  # missing PROBLEM: argparse's usage error
    assert "Traceback" not in capsys.readouterr().err
    assert cli.main(["--version"]) == 0


# -- plug-ins ---------------------------------------------------------------------------------


@pytest.fixture
def fake_plugins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pkg = tmp_path / "fakeplug"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "cli.py").write_text(
        textwrap.dedent(
            """
            import activeclass as ac

            def register(subparsers):
                p = subparsers.add_parser("hello", help="say hello")
                p.add_argument("--fail", action="store_true")
                p.set_defaults(func=run)

            def run(args):
                if args.fail:
                    raise ac.InvalidProblem("hello: asked to fail")
                print("hello from a plug-in")
                return 0
            """
        )
    )
    (pkg / "legacy.py").write_text(
        textwrap.dedent(
            """
            HELP = "old style"
            def add_arguments(parser):
                parser.add_argument("--n", type=int, default=1)
            def run_from_args(args):
                print("legacy", args.n)
                return 0
            """
        )
    )
    (pkg / "broken.py").write_text("import a_module_that_does_not_exist_anywhere\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(
        cli,
        "PLUGINS",
        {
            "reproduce": ("fakeplug.cli:register",),
            "benchmark": ("fakeplug.legacy:register",),
            "dataset": ("fakeplug.broken:register",),
            "bench": ("fakeplug.broken:register",),
        },
    )


def test_plugins_register_into_groups(capsys: pytest.CaptureFixture[str], fake_plugins) -> None:
    assert cli.main(["reproduce", "hello"]) == 0
    assert capsys.readouterr().out.strip() == "hello from a plug-in"
    assert cli.main(["reproduce", "hello", "--fail"]) == 2
    assert "hello: asked to fail" in _one_line_error(capsys.readouterr().err)
    # one plug-in form: a module with HELP/add_arguments/run_from_args but no register is refused
    assert cli.main(["benchmark", "legacy", "--n", "3"]) == 2
    assert "fakeplug.legacy has no function 'register'" in capsys.readouterr().err
    assert cli.main(["reproduce"]) == 2  # a group without a sub-command prints its help


def test_plugins_missing_a_dependency_are_skipped_with_a_reason(
    capsys: pytest.CaptureFixture[str], fake_plugins
) -> None:
    assert cli.main(["bench", "--quick"]) == 2
    line = _one_line_error(capsys.readouterr().err)
    assert "the 'bench' command is not available: fakeplug.broken needs" in line
    assert cli.main(["dataset", "manifest", "x"]) == 2
    assert "needs 'a_module_that_does_not_exist_anywhere'" in _one_line_error(
        capsys.readouterr().err
    )
    assert cli.main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "fakeplug.cli:register" in out and "which is not installed" in out


def test_a_plugin_entry_naming_no_module_is_a_bug_not_a_skip(
    monkeypatch: pytest.MonkeyPatch, fake_plugins
) -> None:
    # the package's own entries must exist; a typo there raises instead of hiding the command
    monkeypatch.setattr(cli, "PLUGINS", {"bench": ("fakeplug.nothere:register",)})
    with pytest.raises(ModuleNotFoundError, match=r"fakeplug\.nothere"):
        cli.main(["bench", "--quick"])


def test_startup_imports_no_heavy_packages() -> None:
    code = (
        "import sys; from activeclass import cli; cli.build_parser(['--help']); "
        "cli.build_parser(['validate', 'x']); "
        "print(sorted(m for m in ('matplotlib', 'cv2', 'sklearn', 'skimage', 'dask') "
        "if m in sys.modules))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "[]"
    help_ = _run("--help")
    assert help_.returncode == 0
    for name in ("validate", "plan", "evaluate", "reproduce", "benchmark", "theory", "sweep"):
        assert name in help_.stdout


# -- hostile input on the command line (issue 16): exit 2, one line, never a traceback -----


def _hostile_files(tmp: Path) -> list[tuple[Path, str]]:
    from activeclass.bench.fuzz import alias_bomb

    out = []

    def add(name: str, data: str | bytes, match: str) -> None:
        p = tmp / name
        p.write_bytes(data if isinstance(data, bytes) else data.encode())
        out.append((p, match))

    add("bomb.yaml", alias_bomb() + "likelihood: [[[1.0], [0.0]]]\n", "MAX_NODES")
    add("deep.yaml", "likelihood: " + "[" * 5000 + "]" * 5000, "not valid YAML")
    add("deep.json", '{"likelihood": ' + "[" * 5000 + "]" * 5000 + "}", "MAX_DEPTH")
    add("bigint.yaml", "likelihood: [[[1.0], [0.0]]]\nprior: [" + "9" * 5000 + "]", "cannot read")
    add("overflow.yaml", "likelihood: [[[1.0, 0], [0, 1.0]]]\nprior: [1e400, 0]", "finite")
    add("latin1.yaml", "likelihood: [[[1.0], [0.0]]]\n# caf\xe9\n".encode("latin-1"), "UTF-8")
    np.save(tmp / "a.npy", np.ones((1, 1, 1)))
    add("npy.yaml", "arrays: a.npy\nlikelihood: {npz: like}\n", "is not an .npz archive")
    add("escape.yaml", "arrays: /etc/passwd\nlikelihood: {npz: like}\n", "lies outside")
    add("typo.yaml", "likelihod: [[[1.0], [0.0]]]\n", "did you mean 'likelihood'?")
    return out


def test_hostile_problem_files_exit_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for path, match in _hostile_files(tmp_path):
        assert cli.main(["validate", str(path)]) == 2, path
        line = _one_line_error(capsys.readouterr().err)
        assert match in line, (path, line)


def test_views_beyond_the_problem_and_negative_tau_are_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "out")
    assert cli.main(["evaluate", "example:mine-or-rock", "--max-views", "99", "--out", out]) == 2
    assert "--max-views 99: the problem has" in _one_line_error(capsys.readouterr().err)
    for cmd in (
        ["evaluate", "example:mine-or-rock", "--out", out],
        ["plan", "example:mine-or-rock"],
    ):
        for tau in ("-1", "nan"):
            assert cli.main([*cmd, "--tau", tau]) == 2
            assert f"--tau {tau}: must be >= 0" in _one_line_error(capsys.readouterr().err)
    assert not Path(out).exists()


def test_resource_errors_are_mapped_to_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    for exc, match in [(RecursionError(), "nested too deeply"),
                       (OverflowError("x"), "out of range"),
                       (MemoryError(), "out of memory"),
                       (UnicodeDecodeError("utf-8", b"\xff", 0, 1, "bad"), "cannot decode")]:  # fmt: skip

        def boom(args: object, exc: BaseException = exc) -> int:
            raise exc

        monkeypatch.setattr(cli, "_examples", boom)
        assert cli.main(["examples"]) == 2
        assert match in _one_line_error(capsys.readouterr().err)
