"""The SQLite results store: round trips, row semantics, and refusing foreign/corrupt files."""

from __future__ import annotations

import hashlib
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import activeclass as ac
from activeclass.sweep import Store, StoreError, parse_sweep, run_trial
from activeclass.sweep.store import APPLICATION_ID
from activeclass.sweep.trial import decode_table, encode_table

SWEEP = {
    "problems": [{"generator": "random", "params": {"n_views": 4, "n_hypotheses": 3}}],
    "policies": ["ig-adaptive", "random"],
    "stop": {"max_views": 2},
    "episodes": 5,
    "random_orderings": 5,
    "seeds": [0, 1],
}


def digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def filled_store(path: Path) -> Store:
    sw = parse_sweep(SWEEP)
    st = Store(path)
    st.plan(sw.trials, "t")
    for t in sw.trials:
        st.record(t.config, run_trial(t.payload()))
    return st


def test_table_encoding_round_trips_exactly():
    p = ac.Problem(np.array([[[0.7, 0.2, 0.1], [0.3, 0.8, 0.9]]] * 3))
    df = ac.evaluate(p, ["ig-adaptive", "random"], n_views=2, n_episodes=4, seed=3)
    back = decode_table(encode_table(df))
    pd.testing.assert_frame_equal(back, df, check_exact=True, check_dtype=False)
    assert back["expected_loss"].to_numpy().tobytes() == df["expected_loss"].to_numpy().tobytes()
    assert back["correct"].dtype == bool and back["step"].dtype == np.int64


def test_tuple_outcomes_round_trip():
    df = pd.DataFrame({"policy": ["a", "a"], "outcome": [(1, 2), (3, 4)], "x": [0.1, 0.2]})
    back = decode_table(encode_table(df))
    assert back["outcome"].tolist() == [(1, 2), (3, 4)]


def test_rows_status_and_results(tmp_path):
    with filled_store(tmp_path / "s.sqlite") as st:
        assert st.status() == ac.sweep.StoreStatus(total=4, done=4, failed=0, pending=0)
        df = st.results_frame()
        assert df.groupby("trial").ngroups == 4
        assert set(df["policy_label"]) == {"ig-adaptive", "random"}
        assert df["problem.n_views"].eq(4).all()
        assert (st.trials_frame()["summary_n_episodes"] == 5).all()
    # header: our application id, WAL mode
    head = (tmp_path / "s.sqlite").read_bytes()[:100]
    assert int.from_bytes(head[68:72], "big") == APPLICATION_ID
    con = sqlite3.connect(tmp_path / "s.sqlite")
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    con.close()


def test_failed_row_is_replaced_by_done_but_done_is_never_replaced(tmp_path):
    sw = parse_sweep(SWEEP)
    t = sw.trials[0]
    good = run_trial(t.payload())
    bad = {**good, "status": "failed", "error": "RuntimeError: flaky", "result": None,
           "summary": None}  # fmt: skip
    with Store(tmp_path / "s.sqlite") as st:
        assert st.record(t.config, bad)
        assert st.finished() == {t.key: "failed"}
        assert st.failures()[0][2] == "RuntimeError: flaky"
        assert st.record(t.config, good)
        assert st.finished() == {t.key: "done"}
        assert not st.record(t.config, bad)
        assert not st.record(t.config, {**good, "worker": "other"})
        assert st.finished() == {t.key: "done"}
        n = st._con.execute("SELECT count(*), max(worker) FROM trials").fetchone()
        assert n == (1, good["worker"])


def _foreign_sqlite(p: Path) -> None:
    con = sqlite3.connect(p)
    con.execute("CREATE TABLE trials (key TEXT PRIMARY KEY, x)")
    con.execute("INSERT INTO trials VALUES ('a', 1)")
    con.commit()
    con.close()


def _corrupt_page(p: Path) -> None:
    filled_store(p).close()
    con = sqlite3.connect(p)
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    con.execute("PRAGMA journal_mode = DELETE")  # fold the log into the file, then corrupt it
    con.close()
    data = bytearray(p.read_bytes())
    page = int.from_bytes(data[16:18], "big")
    for i in range(page, len(data), page):  # scribble over the start of every b-tree page
        data[i : i + 12] = b"\xff" * 12
    p.write_bytes(bytes(data))


def _corrupt_wal_page(p: Path) -> None:
    """Corrupt a store still in WAL mode: reading it makes SQLite create -wal/-shm files."""
    filled_store(p).close()
    data = bytearray(p.read_bytes())
    assert data[18] == data[19] == 2  # the header says WAL
    page = int.from_bytes(data[16:18], "big")
    for i in range(page, len(data), page):
        data[i : i + 12] = b"\xff" * 12
    p.write_bytes(bytes(data))


def _newer(p: Path) -> None:
    filled_store(p).close()
    con = sqlite3.connect(p)
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    con.execute("PRAGMA journal_mode = DELETE")
    con.execute("PRAGMA user_version = 99")
    con.close()


CASES = {
    "text": (lambda p: p.write_text("policy,episode\nrandom,0\n"), "not an SQLite database"),
    "random-bytes": (lambda p: p.write_bytes(np.random.default_rng(0).bytes(5000)),
                     "not an SQLite database"),
    "truncated-header": (lambda p: p.write_bytes(b"SQLite format 3\x00" + b"\0" * 20),
                         "not an SQLite database"),
    "foreign-sqlite": (_foreign_sqlite, "not an activeclass sweep store"),
    "corrupt-store": (_corrupt_page, "corrupt"),
    "corrupt-wal-store": (_corrupt_wal_page, "corrupt"),
    "newer-store": (_newer, "newer than this activeclass supports"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("readonly", [False, True])
def test_bad_store_file_is_refused_and_left_untouched(tmp_path, case, readonly):
    make, match = CASES[case]
    p = tmp_path / "results.sqlite"
    make(p)
    before = digest(p)
    others = sorted(x.name for x in tmp_path.iterdir())
    with pytest.raises(StoreError, match=match):
        Store(p, readonly=readonly)
    assert digest(p) == before
    assert sorted(x.name for x in tmp_path.iterdir()) == others  # no -wal/-shm/-journal left


def test_bad_store_refused_by_the_cli_before_any_trial(tmp_path, capsys):
    from activeclass.sweep.cli import main

    sweep = tmp_path / "s.yaml"
    sweep.write_text("problems: [{generator: random}]\npolicies: [random]\nstop: {max_views: 1}\n")
    p = tmp_path / "results.sqlite"
    _foreign_sqlite(p)
    before = digest(p)
    assert main(["sweep", str(sweep), "--store", str(p)]) == 2
    assert "not an activeclass sweep store" in capsys.readouterr().err
    assert digest(p) == before


def test_directory_and_missing_store(tmp_path):
    with pytest.raises(StoreError, match="is a directory"):
        Store(tmp_path)
    with pytest.raises(StoreError, match="does not exist"):
        Store(tmp_path / "nope.sqlite", readonly=True)
    assert not (tmp_path / "nope.sqlite").exists()


def test_empty_file_becomes_a_store(tmp_path):
    p = tmp_path / "s.sqlite"
    p.touch()
    with Store(p) as st:
        assert st.status().total == 0
    with Store(p, readonly=True) as st:  # and reopens
        assert st.finished() == {}


def test_readonly_store_refuses_writes(tmp_path):
    filled_store(tmp_path / "s.sqlite").close()
    with (
        Store(tmp_path / "s.sqlite", readonly=True) as st,
        pytest.raises(StoreError, match="read-only"),
    ):
        st.plan(parse_sweep(SWEEP).trials)


def test_export_csv_and_parquet(tmp_path):
    with filled_store(tmp_path / "s.sqlite") as st:
        out = st.export(tmp_path / "r.csv")
        ref = st.results_frame()
        with pytest.raises(StoreError, match=r"\.csv or \.parquet"):
            st.export(tmp_path / "r.xlsx")
    csv = pd.read_csv(out)
    assert len(csv) == len(ref)
    np.testing.assert_array_equal(csv["expected_loss"], ref["expected_loss"])
    trials = pd.read_csv(tmp_path / "r.trials.csv")
    assert sorted(trials["status"]) == ["done"] * 4
    pytest.importorskip("pyarrow")
    with Store(tmp_path / "s.sqlite", readonly=True) as st:
        st.export(tmp_path / "r.parquet")
    pq = pd.read_parquet(tmp_path / "r.parquet")
    assert len(pq) == len(ref)
    np.testing.assert_array_equal(pq["entropy"], ref["entropy"])


def test_reading_a_store_leaves_no_side_files(tmp_path):
    p = tmp_path / "s.sqlite"
    filled_store(p).close()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["s.sqlite"]
    with Store(p, readonly=True) as st:
        assert st.status().done > 0
        with pytest.raises(StoreError, match="read-only"):
            st.plan(parse_sweep(SWEEP).trials)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["s.sqlite"]


def test_a_key_that_does_not_decode_is_refused_at_open(tmp_path):
    p = tmp_path / "s.sqlite"
    filled_store(p).close()
    con = sqlite3.connect(p)
    con.execute("UPDATE planned SET key = CAST(X'ff00fe' AS TEXT) WHERE rowid = 1")
    con.commit()
    con.close()
    before = digest(p)
    with pytest.raises(StoreError, match="corrupt or not a sweep store"):
        Store(p, readonly=True)
    assert digest(p) == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["s.sqlite"]
