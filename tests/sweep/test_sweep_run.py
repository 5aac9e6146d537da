"""Running sweeps locally: results equal a direct evaluate call, resume, failures, the CLI."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd
import pytest

import activeclass as ac
from activeclass.sweep import Store, SweepError, parse_sweep, run_sweep
from activeclass.sweep.cli import main
from activeclass.sweep.sources import problem_rng, random_problem

SWEEP = {
    "name": "t",
    "problems": [{"generator": "random", "params": {"n_views": 5},
                  "grid": {"n_hypotheses": [3, 5], "noise": [0.1]}}],
    "policies": ["ig-adaptive", "random", "expected-loss"],
    "stop": [{"max_views": 3}],
    "episodes": 6,
    "random_orderings": 6,
    "seeds": [0, 1],
}  # fmt: skip


def frame(path) -> pd.DataFrame:
    with Store(path, readonly=True) as st:
        return st.results_frame()


def test_trial_rows_equal_a_direct_evaluate_call(tmp_path):
    sw = parse_sweep(SWEEP)
    rep = run_sweep(sw, tmp_path / "s.sqlite", progress=False)
    assert (rep.total, rep.done, rep.failed, rep.skipped) == (12, 12, 0, 0)
    df = frame(tmp_path / "s.sqlite")
    t = next(t for t in sw.trials if t.config["policy"]["name"] == "random"
             and t.config["seed"] == 1 and t.config["problem"]["params"]["n_hypotheses"] == 5)  # fmt: skip
    # the trial = random_problem drawn from the trial seed's problem stream + evaluate
    problem = random_problem(5, 5, 2, 0.1, rng=problem_rng(1))
    ref = ac.evaluate(problem, ["random"], max_views=3, n_episodes=6, rng=1, random_orderings=6)
    got = df[df["trial"] == t.key][list(ref.columns)].reset_index(drop=True)
    pd.testing.assert_frame_equal(got, ref, check_exact=True, check_dtype=False)


def test_pool_gives_the_same_rows_as_in_process(tmp_path):
    sw = parse_sweep(SWEEP)
    run_sweep(sw, tmp_path / "a.sqlite", progress=False)
    rep = run_sweep(sw, tmp_path / "b.sqlite", workers=2, progress=False)
    assert rep.backend == "pool(2)" and rep.done == 12
    pd.testing.assert_frame_equal(frame(tmp_path / "a.sqlite"), frame(tmp_path / "b.sqlite"),
                                  check_exact=True)  # fmt: skip


def test_rerun_skips_finished_trials_and_a_grown_sweep_runs_only_the_new_ones(tmp_path):
    store = tmp_path / "s.sqlite"
    run_sweep(parse_sweep(SWEEP), store, progress=False)
    again = run_sweep(parse_sweep(SWEEP), store, progress=False)
    assert (again.done, again.skipped) == (0, 12)
    grown = run_sweep(parse_sweep({**SWEEP, "seeds": [0, 1, 2]}), store, progress=False)
    assert (grown.done, grown.skipped) == (6, 12)
    with Store(store, readonly=True) as st:
        assert st.status() == ac.sweep.StoreStatus(total=18, done=18, failed=0, pending=0)


def test_a_failing_trial_is_recorded_and_the_sweep_goes_on(tmp_path):
    sw = parse_sweep({
        **SWEEP,
        "problems": [*SWEEP["problems"],
                     {"generator": "sweep_testlib:fails", "params": {"message": "no luck"}}],
    }, allow_imports=["sweep_testlib"])  # fmt: skip
    store = tmp_path / "s.sqlite"
    seen = []
    rep = run_sweep(sw, store, progress=False, on_result=lambda r: seen.append(r["status"]))
    assert (rep.done, rep.failed) == (12, 6)
    assert seen.count("failed") == 6
    with Store(store, readonly=True) as st:
        fails = st.failures()
        assert {e for _, _, e in fails} == {"ValueError: no luck"}
        tb = st._con.execute("SELECT traceback FROM trials WHERE status = 'failed'").fetchone()[0]
        assert "sweep_testlib.py" in tb
    # failed trials are retried by default, not with retry_failed=False
    assert run_sweep(sw, store, progress=False, retry_failed=False).failed == 0
    assert run_sweep(sw, store, progress=False).failed == 6


def test_bad_backend_arguments(tmp_path):
    sw = parse_sweep(SWEEP)
    with pytest.raises(SweepError, match="not both"):
        run_sweep(sw, tmp_path / "s.sqlite", scheduler="tcp://x:1", dask="local")
    with pytest.raises(SweepError, match="workers = 0"):
        run_sweep(sw, tmp_path / "s.sqlite", workers=0)
    assert not (tmp_path / "s.sqlite").exists()


def test_cli_run_status_export_plot(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    sweep = tmp_path / "s.yaml"
    sweep.write_text(json.dumps({**SWEEP, "problems": [
        {"generator": "random", "params": {"n_views": 4}},
        {"generator": "sweep_testlib:fails"},
    ]}))  # fmt: skip
    store = str(tmp_path / "r.sqlite")
    assert main(["sweep", str(sweep), "--store", store, "--no-progress"]) == 2
    assert "--allow-import sweep_testlib" in capsys.readouterr().err
    assert not Path(store).exists()  # refused before the store is touched
    assert main(["sweep", str(sweep), "--store", store, "--no-progress",
                 "--allow-import", "sweep_testlib"]) == 0  # fmt: skip
    captured = capsys.readouterr()
    assert "imports sweep_testlib:fails (allowed by --allow-import)" in captured.err
    out = captured.out
    assert "6 done, 6 failed, 0 already done of 12 trials on in-process" in out
    assert main(["sweep", "status", "--store", store]) == 0
    out = capsys.readouterr().out
    assert "total 12  done 6  failed 6  pending 0" in out
    assert "ValueError: boom" in out
    # status against a grown sweep file counts the new trials as pending
    grown = tmp_path / "g.yaml"
    grown.write_text(json.dumps({**json.loads(sweep.read_text()), "seeds": [0, 1, 2]}))
    assert main(["sweep", "status", str(grown), "--store", store]) == 0
    assert "total 18  done 6  failed 6  pending 6" in capsys.readouterr().out
    # the documented form, options first, works too (both CLIs)
    from activeclass.cli import main as activeclass_main

    for run in (main, activeclass_main):
        assert run(["sweep", "status", "--store", store, str(grown)]) == 0
        assert "total 18  done 6  failed 6  pending 6" in capsys.readouterr().out
    assert main(["sweep", "export", "--store", store, "--out", str(tmp_path / "r.csv")]) == 0
    assert len(pd.read_csv(tmp_path / "r.csv")) == len(frame(store))
    figs = tmp_path / "figs"
    code = main(["sweep", "plot", "--store", store, "--out", str(figs), "--metrics", "correct"])
    assert code == 0
    assert sorted(p.suffix for p in figs.iterdir()) == [".json", ".png", ".svg"]
    summary = json.loads((figs / "summary.json").read_text())
    assert summary["headline"]["trials_done"] == 6
    acc = next(c for c in summary["curves"] if c["policy"] == "ig-adaptive")
    assert acc["n_views"] == [0, 1, 2, 3] and acc["n_episodes"][0] == 2 * 6


def test_cli_errors_are_one_line(tmp_path, capsys):
    store = str(tmp_path / "r.sqlite")
    assert main(["sweep", "export", "--store", store]) == 2
    assert "--out is required" in capsys.readouterr().err
    assert main(["sweep", "status", "--store", store]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["sweep", "a.yaml", "b.yaml", "--store", store]) == 2
    assert "unexpected argument 'b.yaml'" in capsys.readouterr().err
    assert main(["sweep", "status", "--store", store, "a.yaml", "b.yaml"]) == 2
    assert "unexpected argument 'b.yaml'" in capsys.readouterr().err
    assert main(["sweep", "status", "--store", store, "--bogus"]) == 2
    assert "unrecognized option '--bogus'" in capsys.readouterr().err


def test_top_level_cli_runs_the_sweep_command(tmp_path, capsys):
    from activeclass.cli import main as activeclass_main

    sweep = tmp_path / "s.yaml"
    sweep.write_text(json.dumps({**SWEEP, "seeds": [0]}))
    store = str(tmp_path / "r.sqlite")
    assert activeclass_main(["sweep", str(sweep), "--store", store, "--no-progress"]) == 0
    assert "6 done, 0 failed" in capsys.readouterr().out
    assert activeclass_main(["sweep", "status", "--store", str(sweep)]) == 2
    assert "not an SQLite database" in capsys.readouterr().err


@pytest.mark.skipif(sys.platform == "win32", reason="needs SIGKILL")
def test_a_pool_worker_killed_stops_the_sweep_cleanly_and_a_rerun_finishes(tmp_path):
    marker = tmp_path / "killed-pid"
    sw = parse_sweep({
        **SWEEP,
        "problems": [*SWEEP["problems"],
                     {"generator": "sweep_testlib:crash_once", "params": {"marker": str(marker)}}],
    }, allow_imports=["sweep_testlib"])  # fmt: skip
    store = tmp_path / "s.sqlite"
    with pytest.raises(SweepError, match="a worker process died"):
        run_sweep(sw, store, workers=2, progress=False)
    assert marker.exists()
    rep = run_sweep(sw, store, progress=False)  # the marker is there: no second kill
    assert rep.done + rep.skipped == 18 and rep.failed == 0
    with Store(store, readonly=True) as st:
        assert st.status().done == 18
