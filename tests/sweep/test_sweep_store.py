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
    df = ac.evaluate(p, ["ig-adaptive", "random"], max_views=2, n_episodes=4, rng=3)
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


# -- store files as untrusted input (issue 24, item 5) ------------------------------------------


def _altered(tmp_path: Path, sql: str, args: tuple = ()) -> Path:
    """A filled store, then ``sql`` run on it directly, as someone handing it over might."""
    p = tmp_path / "s.sqlite"
    filled_store(p).close()
    con = sqlite3.connect(p)
    if args:
        con.execute(sql, args)
    else:
        con.executescript(sql)
    con.commit()
    con.close()
    return p


def _first_key(p: Path) -> str:
    con = sqlite3.connect(p)
    try:
        return str(con.execute("SELECT key FROM trials ORDER BY key LIMIT 1").fetchone()[0])
    finally:
        con.close()


@pytest.mark.parametrize(
    ("sql", "what"),
    [
        ("CREATE TRIGGER evil AFTER INSERT ON trials BEGIN DELETE FROM trials; END",
         r"holds a trigger 'evil' on 'trials' that was not created by activeclass"),
        ("CREATE VIEW v AS SELECT * FROM trials", r"holds a view 'v' that was not created"),
        ("CREATE TABLE extra (x)", r"holds a table 'extra' that was not created"),
        ("CREATE INDEX other ON planned (sweep)", r"holds a index 'other' on 'planned'"),
        ("DROP INDEX trials_status", r"lacks the index 'trials_status'"),
    ],
)  # fmt: skip
def test_a_store_holding_schema_objects_we_did_not_create_is_refused_unchanged(tmp_path, sql, what):
    p = _altered(tmp_path, sql)
    before = digest(p)
    for readonly in (False, True):
        with pytest.raises(StoreError, match=what):
            Store(p, readonly=readonly)
    assert digest(p) == before
    assert not any(p.with_name(p.name + s).exists() for s in ("-wal", "-shm", "-journal"))


def test_a_trigger_planted_in_a_store_never_runs_on_sweep_run(tmp_path):
    # the attack of issue 24: a trigger deleting rows on every insert
    p = _altered(
        tmp_path, "CREATE TRIGGER evil AFTER INSERT ON trials BEGIN DELETE FROM trials; END"
    )
    with pytest.raises(StoreError, match="trigger 'evil'"):
        ac.sweep.run_sweep(parse_sweep(SWEEP), p, progress=False)
    con = sqlite3.connect(p)
    assert con.execute("SELECT count(*) FROM trials").fetchone()[0] == 4  # nothing lost
    con.close()


def test_a_changed_table_definition_is_refused(tmp_path):
    p = _altered(
        tmp_path, "DROP TABLE claims; CREATE TABLE claims (key TEXT, owner TEXT, expires REAL)"
    )
    with pytest.raises(
        StoreError, match="holds a table 'claims' that is not the one activeclass creates"
    ):
        Store(p)


def test_every_connection_runs_with_trusted_schema_off(tmp_path):
    with filled_store(tmp_path / "s.sqlite") as st:
        assert st._con.execute("PRAGMA trusted_schema").fetchone()[0] == 0
    with Store(tmp_path / "s.sqlite", readonly=True) as st:
        assert st._con.execute("PRAGMA trusted_schema").fetchone()[0] == 0


def _tamper(p: Path, result: object) -> str:
    """Set the first trial's result blob to ``result``; its key."""
    key = _first_key(p)
    con = sqlite3.connect(p)
    con.execute("UPDATE trials SET result = ? WHERE key = ?", (result, key))
    con.commit()
    con.close()
    return key


def _blob(doc: object) -> bytes:
    import json
    import zlib

    return zlib.compress(json.dumps(doc).encode())


@pytest.mark.parametrize(
    ("result", "reason"),
    [
        (b"not zlib at all", r"the result is not a zlib stream or is damaged"),
        (None, r"no result table stored \(NULL\)"),
        ("text", r"the result is a str, not a compressed table"),
        (_blob({"n_rows": 1}), r"the result table has no 'columns' list"),
        (_blob([1, 2]), r"the result table has no 'columns' list"),
        (_blob({"n_rows": 10**12, "columns": [{"name": "x", "dtype": "int64", "values": [1]}]}),
         r"column 'x' has 1 values for n_rows = 1000000000000"),
        (_blob({"n_rows": -1, "columns": []}), r"the result table.s n_rows is -1, not a count"),
        (_blob({"n_rows": 1, "columns": [{"name": "step", "dtype": "str", "values": ["a"]}]}),
         r"column 'step' has dtype str, expected int64"),
        (_blob({"n_rows": 1, "columns": [{"name": "x", "dtype": "int64", "values": ["a"]}]}),
         r"column 'x': values are not int64s"),
        (_blob({"n_rows": 1, "columns": [{"name": "x", "dtype": "evil", "values": [1]}]}),
         r"column 0 \('x'\) has a bad name, dtype 'evil'"),
        (_blob({"n_rows": 0, "columns": []}), r"the result table lacks the column\(s\) policy, episode"),
        (_blob({"n_rows": 0, "columns": []})[:-3], r"the result.s zlib stream is truncated"),
    ],
)  # fmt: skip
def test_a_damaged_or_hostile_result_blob_is_one_line_naming_the_trial(tmp_path, result, reason):
    p = tmp_path / "s.sqlite"
    filled_store(p).close()
    key = _tamper(p, result)
    with Store(p, readonly=True) as st:
        with pytest.raises(StoreError, match=rf"store '.*': trial {key[:16]}: {reason}") as info:
            st.results_frame()
        assert "\n" not in str(info.value)
        with pytest.raises(StoreError, match=reason):
            st.export(tmp_path / "out.csv")
    assert not (tmp_path / "out.csv").exists()


def test_flipped_bytes_in_a_blob_are_refused(tmp_path):
    p = tmp_path / "s.sqlite"
    filled_store(p).close()
    con = sqlite3.connect(p)
    key, blob = con.execute("SELECT key, result FROM trials ORDER BY key LIMIT 1").fetchone()
    con.close()
    rng = np.random.default_rng(0)
    for _ in range(20):
        bad = bytearray(blob)
        for i in rng.integers(2, len(bad), size=3):
            bad[i] ^= 0xFF
        _tamper(p, bytes(bad))
        with Store(p, readonly=True) as st:
            try:
                st.results_frame()
            except StoreError as exc:
                assert key[:12] in str(exc) and "\n" not in str(exc)


def test_a_blob_inflating_beyond_the_limit_is_refused_before_decoding(tmp_path, monkeypatch):
    import zlib

    from activeclass.sweep import trial

    monkeypatch.setattr(trial, "MAX_RESULT_BYTES", 2**20)
    p = tmp_path / "s.sqlite"
    filled_store(p).close()
    _tamper(p, zlib.compress(b" " * 2**22, 9))  # 4 MiB of spaces in a few kB
    with Store(p, readonly=True) as st:
        with pytest.raises(
            StoreError, match=r"inflates beyond the limit MAX_RESULT_BYTES = 1048576"
        ):
            st.results_frame()


def test_a_result_beyond_the_limit_fails_its_trial_instead_of_being_stored(monkeypatch):
    from activeclass.sweep import trial

    monkeypatch.setattr(trial, "MAX_RESULT_BYTES", 1000)
    res = run_trial(parse_sweep(SWEEP).trials[0].payload())
    assert res["status"] == "failed" and res["result"] is None
    assert (
        res["error"].startswith("LimitExceeded: result table: ")
        and "MAX_RESULT_BYTES = 1000" in res["error"]
    )


@pytest.mark.parametrize(
    ("config", "reason"),
    [
        ("{not json", r"a damaged config column \(JSONDecodeError\)"),
        ("[1, 2]", r"config is not a sweep trial's \(a list, not a mapping\)"),
        ('{"problem": {}, "policy": {}, "stop": {}, "seed": 0, "episodes": 1}',
         r"\('problem' names no file or generator\)"),
        ('{"problem": {"generator": "random"}, "policy": {"name": "x", "params": {}}, "stop": {}, '
         '"seed": "0", "episodes": 1}', r"\('seed' is not an integer\)"),
    ],
)  # fmt: skip
def test_a_damaged_config_is_one_line_naming_the_trial(tmp_path, config, reason):
    p = tmp_path / "s.sqlite"
    filled_store(p).close()
    con = sqlite3.connect(p)
    key = con.execute("SELECT key FROM trials ORDER BY key LIMIT 1").fetchone()[0]
    con.execute("UPDATE trials SET config = ? WHERE key = ?", (config, key))
    con.commit()
    con.close()
    with Store(p, readonly=True) as st:
        for read in (st.results_frame, st.trials_frame):
            with pytest.raises(StoreError, match=rf"trial {key[:16]}: .*{reason}"):
                read()


def test_a_full_disk_is_named_and_the_first_error_is_not_hidden_by_the_rollback(tmp_path):
    p = tmp_path / "s.sqlite"
    sw = parse_sweep(SWEEP)
    res = [run_trial(t.payload()) for t in sw.trials]
    with Store(p) as st:
        st.plan(sw.trials, "t")
        pages = st._con.execute("PRAGMA page_count").fetchone()[0]
        st._con.execute(f"PRAGMA max_page_count = {pages}")  # the disk is now full
        with pytest.raises(StoreError, match=r"write failed \(the disk is full \(ENOSPC: ") as info:
            for t, r in zip(sw.trials, res, strict=True):
                st.record(t.config, {**r, "traceback": "x" * 100_000})  # needs new pages
        assert "cannot rollback" not in str(info.value)
        assert not st._con.in_transaction


def test_export_to_a_full_disk_leaves_no_partial_file(tmp_path, monkeypatch):
    import errno

    with filled_store(tmp_path / "s.sqlite") as st:
        out = tmp_path / "out.csv"
        out.write_text("an older export\n")

        def full(self, path, **kw):
            Path(path).write_text("partial,ro")
            raise OSError(errno.ENOSPC, "No space left on device")

        monkeypatch.setattr(pd.DataFrame, "to_csv", full)
        with pytest.raises(
            StoreError, match=r"cannot write it: the disk is full \(ENOSPC\); nothing written"
        ):
            st.export(out)
    assert out.read_text() == "an older export\n"  # untouched: the export was not renamed in
    assert sorted(f.name for f in tmp_path.iterdir()) == ["out.csv", "s.sqlite"]


def test_export_checks_its_folder_before_reading_the_store(tmp_path):
    with filled_store(tmp_path / "s.sqlite") as st:
        with pytest.raises(StoreError, match=r"no folder .*nowhere.* to write into"):
            st.export(tmp_path / "nowhere" / "out.csv")


def test_a_closed_store_on_a_read_only_file_system_is_read_immutable(tmp_path, monkeypatch):
    from activeclass.sweep import storefile

    p = tmp_path / "s.sqlite"
    filled_store(p).close()
    assert not p.with_name(p.name + "-wal").exists()
    # what os.access says on a read-only mount (as root, chmod cannot make a folder read-only)
    monkeypatch.setattr(storefile, "writable", lambda path: False)
    with Store(p, readonly=True) as st:
        assert st.status().done == 4
        assert len(st.results_frame()) > 0
        st.export(tmp_path / "out.csv")
    # a mode=ro connection to a WAL store would have made -wal/-shm files (and fails where
    # it cannot); immutable needs none
    assert not any(p.with_name(p.name + s).exists() for s in ("-wal", "-shm"))


@pytest.mark.skipif(not hasattr(__import__("os"), "geteuid") or __import__("os").geteuid() == 0,
                    reason="root writes read-only folders")  # fmt: skip
def test_status_of_a_store_in_a_read_only_folder(tmp_path):
    p = tmp_path / "ro" / "s.sqlite"
    p.parent.mkdir()
    filled_store(p).close()
    p.chmod(0o444)
    p.parent.chmod(0o555)
    try:
        with Store(p, readonly=True) as st:
            assert st.status().done == 4
    finally:
        p.parent.chmod(0o755)
