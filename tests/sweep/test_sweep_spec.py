"""Sweep files: schema validation naming the key, grid expansion, stable trial keys."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from activeclass.sweep import SweepFileError, load_sweep, parse_sweep
from activeclass.sweep.cli import main
from activeclass.sweep.spec import canonical_json, trial_key

BASE = {
    "problems": [{"generator": "random", "params": {"n_views": 4}}],
    "policies": ["ig-adaptive"],
    "stop": {"max_views": 2},
}


def write(tmp_path: Path, text: str, name: str = "sweep.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_grid_is_the_product_of_every_axis():
    sw = parse_sweep({
        "problems": [
            {"generator": "random", "params": {"n_views": 4},
             "grid": {"n_hypotheses": [2, 3, 4], "noise": [0.1, 0.2]}},
            {"generator": "binary-search", "params": {"n_hypotheses": 4}},
        ],
        "policies": ["ig-adaptive", {"name": "cost-aware", "grid": {"epsilon": [0.01, 0.1]}}],
        "stop": [{"max_views": 2}, {"max_views": 3, "expected_loss_below": 0.1}],
        "episodes": [5, 10],
        "seeds": {"start": 3, "count": 4},
    })  # fmt: skip
    # (6 + 1) problems x 3 policies x 2 stops x 2 episode counts x 4 seeds
    assert len(sw) == 7 * 3 * 2 * 2 * 4
    assert len(set(sw.keys())) == len(sw)
    seeds = sorted({t.config["seed"] for t in sw.trials})
    assert seeds == [3, 4, 5, 6]
    eps = {t.config["policy"]["params"].get("epsilon") for t in sw.trials}
    assert eps == {None, 0.01, 0.1}


def test_explicit_trials_add_to_the_grid_and_duplicates_run_once():
    dup = {"problem": BASE["problems"][0], "policy": "ig-adaptive", "stop": {"max_views": 2},
           "seed": 0, "episodes": 100}  # fmt: skip
    other = {**dup, "seed": 9}
    sw = parse_sweep({**BASE, "trials": [dup, other]})
    assert len(sw) == 2  # the grid's one trial (seed 0, 100 episodes) == dup
    assert [t.config["seed"] for t in sw.trials] == [0, 9]


def test_key_depends_on_every_field_and_not_on_key_order():
    a = parse_sweep(BASE).trials[0]
    reordered = {"stop": {"max_views": 2}, "policies": ["ig-adaptive"],
                 "problems": [{"params": {"n_views": 4}, "generator": "random"}]}  # fmt: skip
    assert parse_sweep(reordered).trials[0].key == a.key
    for change in (
        {"seeds": [1]},
        {"episodes": 7},
        {"stop": {"max_views": 3}},
        {"policies": ["random"]},
        {"problems": [{"generator": "random", "params": {"n_views": 5}}]},
        {"random_orderings": 10},
    ):
        assert parse_sweep({**BASE, **change}).trials[0].key != a.key, change


@given(st.dictionaries(st.text(min_size=1, max_size=5), st.integers(), max_size=6))
def test_canonical_json_ignores_insertion_order(d):
    rev = dict(reversed(list(d.items())))
    assert canonical_json(d) == canonical_json(rev)
    assert trial_key(d) == trial_key(rev)


def test_problem_file_enters_by_fingerprint(tmp_path):
    prob = write(tmp_path, """\
        likelihood:
          - [[0.9, 0.2], [0.1, 0.8]]
        """, "p.yaml")  # fmt: skip
    sw_file = write(tmp_path, """\
        problems: [{file: p.yaml}]
        policies: [ig-adaptive]
        stop: {max_views: 1}
        """)  # fmt: skip
    k1 = load_sweep(sw_file).trials[0].key
    prob.write_text(prob.read_text() + "# a comment changes nothing\n")
    assert load_sweep(sw_file).trials[0].key == k1
    prob.write_text("likelihood:\n  - [[0.8, 0.2], [0.2, 0.8]]\n")
    assert load_sweep(sw_file).trials[0].key != k1


BAD = [
    ("polcies: [random]\n", r"polcies"),
    ("stop: {max_view: 3}\n", r"stop.*max_view"),
    ("episodes: 0\n", r"episodes: 0 is less than the minimum of 1"),
    ("seeds: [1, 1]\n", r"seeds"),
    ("problems: [{generator: nope}]\n", r"problems\[0\]\.generator: unknown generator 'nope'"),
    ("problems: [{generator: random, params: {n_hypothesis: 3}}]\n",
     r"problems\[0\]\.generator: .*n_hypothesis"),
    ("problems: [{generator: random, params: {noise: 0.1}, grid: {noise: [0.2]}}]\n",
     r"problems\[0\]\.grid\.noise"),
    ("problems: [{file: missing.yaml}]\n", r"problems\[0\]\.file: .*missing\.yaml"),
    ("problems: [{generator: random, file: x.yaml}]\n", r"problems\[0\]: give exactly one"),
    ("policies: [ig-adaptive, no-such-policy]\n", r"policies\[1\]: unknown policy"),
    ("policies: [{name: cost-aware, params: {epsilon: 1, bogus: 2}}]\n", r"policies\[0\]"),
    ("stop: {max_views: 2}\nstop: {max_views: 3}\n", r"duplicate key 'stop'"),
]  # fmt: skip


@pytest.mark.parametrize(("override", "match"), BAD)
def test_malformed_sweep_file_names_the_key(tmp_path, override, match):
    # BASE as YAML, with the override's top-level keys replacing BASE's
    lines = {
        "problems": "problems: [{generator: random, params: {n_views: 4}}]\n",
        "policies": "policies: [ig-adaptive]\n",
        "stop": "stop: {max_views: 2}\n",
    }
    keys = {ln.split(":")[0] for ln in override.splitlines()}
    text = "".join(v for k, v in lines.items() if k not in keys) + override
    path = write(tmp_path, text)
    with pytest.raises(SweepFileError, match=match):
        load_sweep(path)


def test_yaml_syntax_error_gives_the_line(tmp_path):
    path = write(tmp_path, "problems: [\npolicies: {\n")
    with pytest.raises(SweepFileError, match=r"not valid YAML at line \d+"):
        load_sweep(path)


def test_sweep_needs_problems_or_trials():
    with pytest.raises(SweepFileError, match="needs 'problems'"):
        parse_sweep({"name": "x"})
    with pytest.raises(SweepFileError, match="policies: required"):
        parse_sweep({"problems": BASE["problems"], "stop": {"max_views": 1}})


def test_yaml_values_without_json_form_are_refused():
    with pytest.raises(SweepFileError, match="no JSON form"):
        parse_sweep({**BASE, "problems": [{"generator": "random",
                                           "params": {"noise": float("nan")}}]})  # fmt: skip


def test_malformed_sweep_starts_no_trial_and_leaves_no_store(tmp_path, capsys):
    path = write(tmp_path, "problems: [{generator: random}]\npolicies: [random]\nstop: {}\n")
    store = tmp_path / "results.sqlite"
    code = main(["sweep", str(path), "--store", str(store)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("activeclass: error: ") and err.count("\n") == 1
    assert "stop" in err
    assert not store.exists()


def test_shipped_example_sweep_expands():
    from importlib import resources

    p = Path(str(resources.files("activeclass") / "examples" / "sweep-example.yaml"))
    sw = load_sweep(p)
    assert sw.name == "example"
    assert len(sw) == 4 * 4 * 5  # 4 problems x 4 policies x 5 seeds


# -- untrusted sweep files (issue 16) ---------------------------------------------------------

SWEEP_TAIL = "policies: [random]\nstop: {max_views: 1}\n"


def test_module_function_generators_need_an_explicit_opt_in(tmp_path):
    marker = tmp_path / "pwned"
    path = write(
        tmp_path,
        f'problems: [{{generator: "os:system", params: {{command: "touch {marker}"}}}}]\n'
        + SWEEP_TAIL,
    )
    with pytest.raises(SweepFileError, match=r"problems\[0\]\.generator: 'os:system' would import "
                       r"module 'os'; .*--allow-import os"):  # fmt: skip
        load_sweep(path)
    assert not marker.exists()
    # allowed, it is imported to check its parameters and listed; still nothing runs here
    sw = load_sweep(write(tmp_path, "problems: [{generator: 'math:hypot'}]\n" + SWEEP_TAIL,
                          "ok.yaml"), allow_imports=["math"])  # fmt: skip
    assert sw.imports == ("math:hypot",)
    with pytest.raises(SweepFileError, match="would import module 'math'"):
        load_sweep(tmp_path / "ok.yaml", allow_imports=["mat"])  # a prefix is not a module


def test_status_imports_nothing_a_sweep_file_names(tmp_path, monkeypatch, capsys):
    # a module with a payload at import time, importable from the current directory
    (tmp_path / "evilmod.py").write_text(
        "from pathlib import Path\nPath(__file__).with_name('ran').touch()\n"
        "def gen(*, rng):\n    raise SystemExit('never')\n"
    )
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    path = write(tmp_path, "problems: [{generator: 'evilmod:gen'}]\n" + SWEEP_TAIL)
    store = tmp_path / "r.sqlite"
    from activeclass.sweep import Store

    Store(store).close()
    assert main(["sweep", "status", "--store", str(store), str(path)]) == 0
    assert "total 1  done 0  failed 0  pending 1" in capsys.readouterr().out
    assert not (tmp_path / "ran").exists()
    import sys

    assert "evilmod" not in sys.modules
    assert main(["sweep", str(path), "--store", str(store), "--no-progress"]) == 2
    assert "--allow-import evilmod" in capsys.readouterr().err
    assert not (tmp_path / "ran").exists()


def test_the_yaml_rules_are_the_same_for_problem_and_sweep_files(tmp_path):
    from activeclass.io import load_problem

    # 1e-3 is a number and `no` a string in both
    prob = write(tmp_path, "likelihood: [[[1e-3, 0.5], [0.999, 0.5]]]\nhypotheses: [no, yes]\n",
                 "p.yaml")  # fmt: skip
    p = load_problem(prob)
    assert p.likelihood[0, 0, 0] == 1e-3 and p.hypotheses == ("no", "yes")
    sw = load_sweep(write(tmp_path, "problems: [{generator: random, params: {noise: 1e-3}}]\n"
                          "policies: [random]\nstop: {expected_loss_below: 1e-3}\n"))  # fmt: skip
    cfg = sw.trials[0].config
    assert cfg["problem"]["params"]["noise"] == 1e-3 and cfg["stop"]["expected_loss_below"] == 1e-3
    with pytest.raises(SweepFileError, match=r"stop\.max_views: 'no' is not of type 'integer'"):
        load_sweep(
            write(
                tmp_path,
                "problems: [{generator: random}]\npolicies: [random]\nstop: {max_views: no}\n",
                "no.yaml",
            )
        )  # `no` stays a string
    # and the same loader refuses the same things, with the same words
    for text, match in [("a: 1\na: 2\n", "found duplicate key 'a'"),
                        ("? [1, 2]\n: 3\n", "found an unhashable key"),
                        ("a: !!python/object/apply:os.system [id]\n", "could not determine")]:  # fmt: skip
        with pytest.raises(SweepFileError, match=match):
            load_sweep(write(tmp_path, text, "bad.yaml"))
        with pytest.raises(Exception, match=match):
            load_problem(write(tmp_path, text, "bad-problem.yaml"))


def test_hostile_sweep_files_are_one_error(tmp_path):
    from activeclass.bench.fuzz import alias_bomb

    cases = [
        (alias_bomb(8, 10) + SWEEP_TAIL, r"MAX_NODES"),
        ("problems: " + "[" * 100 + "]" * 100 + "\n" + SWEEP_TAIL, r"MAX_DEPTH = 64"),
        ("problems: [{generator: random}]\nseeds: {count: 100000000}\n" + SWEEP_TAIL,
         r"seeds\.count: expands to 100000000 trials, beyond the limit MAX_TRIALS = 100000"),
        ("problems: [{generator: random, grid: {"
         + ", ".join(f"p{k}: [0,1,2,3,4,5,6,7,8,9]" for k in range(10)) + "}}]\n" + SWEEP_TAIL,
         r"problems\[0\]\.grid: expands to 10000000000 trials"),
        ("problems: [{file: ../outside.yaml}]\n" + SWEEP_TAIL, r"problems\[0\]\.file: .*lies outside"),
        ("problems: [{file: /etc/passwd}]\n" + SWEEP_TAIL, r"problems\[0\]\.file: .*lies outside"),
    ]  # fmt: skip
    for text, match in cases:
        with pytest.raises(SweepFileError, match=match):
            load_sweep(write(tmp_path, text))
    p = tmp_path / "latin1.yaml"
    p.write_bytes("name: caf\xe9\n".encode("latin-1") + SWEEP_TAIL.encode())
    with pytest.raises(SweepFileError, match="not a UTF-8 text file"):
        load_sweep(p)


def test_max_trials_is_overridable(monkeypatch):
    from activeclass.sweep import spec

    monkeypatch.setattr(spec, "MAX_TRIALS", 3)
    with pytest.raises(SweepFileError, match="MAX_TRIALS = 3"):
        parse_sweep({**BASE, "seeds": {"count": 4}})
    assert len(parse_sweep({**BASE, "seeds": {"count": 3}})) == 3
