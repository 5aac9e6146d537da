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
