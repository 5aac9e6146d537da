"""``activeclass reproduce``: the runner over the registry, the page and its rendering in Chromium.

The experiments themselves are tested in their own packages; here the stages are small fake
:class:`~activeclass.experiments.protocol.Experiment` s (plus the real, fast theory stage), so
the page's properties are checked in seconds: valid HTML, every ``src``/``href`` an existing
file, data escaped, a failing stage reported while the others run, and every figure loaded in
headless Chromium.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
import struct
import subprocess
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlsplit

import pytest

from activeclass.cli import main as cli_main
from activeclass.errors import InvalidArgument
from activeclass.experiments import page, runner
from activeclass.experiments.protocol import (
    TIMING_CATEGORIES,
    Claim,
    ClaimRow,
    Experiment,
    ExperimentSkipped,
    RunContext,
)

EVIL = '<script>alert("x")</script> & <b>bold</b>'

# -- helpers ---------------------------------------------------------------------------------


def _png(path: Path, width: int = 40, height: int = 24, rgb: tuple[int, int, int] = (30, 90, 200)):
    """Write a valid RGB PNG (no matplotlib needed)."""

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    row = b"\x00" + bytes(rgb) * width
    raw = zlib.compress(row * height)
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", raw) + chunk(b"IEND", b"")
    )
    return path


@dataclass(frozen=True)
class FakeConfig:
    size: int = 2

    @classmethod
    def quick(cls) -> FakeConfig:
        return cls(size=1)


class Fake(Experiment):
    """An experiment whose ``run`` is a function of its context (and its claims another)."""

    config_type = FakeConfig

    def __init__(
        self,
        name: str,
        title: str,
        body: Callable[[RunContext], Any],
        claims: Callable[[Any], list[ClaimRow]] | None = None,
        checked: tuple[Claim, ...] = (),
    ) -> None:
        self.name, self.title, self.body, self._claims = name, title, body, claims  # type: ignore[misc]
        self.claims_checked = checked  # type: ignore[misc]

    def run(self, ctx: RunContext, config: Any) -> Any:
        return self.body(ctx) or {}

    def claims(self, summary: Any) -> list[ClaimRow]:
        return self._claims(summary) if self._claims else []


def _alpha(ctx: RunContext) -> None:
    out = ctx.out
    _png(out / "fig_a.png")
    _png(out / "sub dir" / "fig #2.png", rgb=(200, 60, 30))  # space and '#': URL quoting
    (out / "sub dir" / "summary.json").write_text(json.dumps({"headline": {"k": 1}}))
    (out / "report.md").write_text("# alpha\n")
    head = {
        "evil": EVIL,
        "nested": {"x": 0.123456, "list": [1, 2, 3]},
        "none": None,
        "nan": float("nan"),
    }
    (out / "summary.json").write_text(json.dumps({"headline": head, "figures": ["fig_a.png"]}))


def _boom(ctx: RunContext) -> None:
    raise RuntimeError(f"kaboom {EVIL}")


def _later(ctx: RunContext) -> None:
    _png(ctx.out / "fig.png", rgb=(20, 160, 60))
    (ctx.out / "summary.json").write_text(json.dumps({"headline": {"n": 3}}))


def _nodata(ctx: RunContext) -> None:
    raise ExperimentSkipped("no data here")


def _claims(summary: dict[str, Any]) -> list[ClaimRow]:
    if "evil" not in summary.get("headline", {}):
        return []
    return [ClaimRow("evil", "evil claim", EVIL, str(summary["headline"]["evil"]), "partly")]


def _fake() -> dict[str, Experiment | Exception]:
    return {
        "alpha": Fake("alpha", "Alpha <stage>", _alpha, _claims, (Claim("evil", f"paper {EVIL}"),)),
        "boom": Fake("boom", "Boom", _boom),
        "later": Fake("later", "Later", _later),
        "nodata": Fake("nodata", "No data", _nodata),
        "missing": ModuleNotFoundError("No module named 'activeclass.no_such_experiment'"),
    }


FAKE = _fake()


def _subset(*names: str) -> dict[str, Experiment | Exception]:
    return {n: FAKE[n] for n in names}


VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
        "track", "wbr"}  # fmt: skip


class _Strict(HTMLParser):
    """Tag balance, attributes and text of a page (html.parser is lenient; we are not)."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []
        self.doctype = ""

    def handle_decl(self, decl: str) -> None:
        self.doctype = decl

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))
        if tag not in VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))

    def handle_endtag(self, tag: str) -> None:
        if tag in VOID:
            self.errors.append(f"end tag of void element {tag}")
        elif not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1] if self.stack else 'nothing'}")
        else:
            self.stack.pop()

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def _parse(path: Path) -> _Strict:
    p = _Strict()
    p.feed(path.read_text(encoding="utf-8"))
    p.close()
    return p


@pytest.fixture
def fake_run(tmp_path: Path) -> runner.Reproduction:
    return runner.run_all(
        tmp_path / "out", experiments=FAKE, seed=7, command=["activeclass", EVIL], data_dir=tmp_path
    )


# -- the page --------------------------------------------------------------------------------


def test_page_is_valid_html_with_data_escaped(fake_run: runner.Reproduction) -> None:
    p = _parse(fake_run.index_html)
    assert p.doctype.lower() == "doctype html"
    assert p.errors == [] and p.stack == []
    names = [t for t, _ in p.tags]
    assert names[:2] == ["html", "head"] and names.count("body") == 1
    assert "script" not in names and "b" not in names  # EVIL's tags stayed text
    text = "".join(p.text)
    assert EVIL in text  # ... and reads back verbatim
    assert "kaboom " + EVIL in text
    # no resources from outside the page's folder, no scripts, no external styles
    assert not [t for t, a in p.tags if t in ("link", "iframe", "object", "embed")]


def test_every_src_and_href_exists(fake_run: runner.Reproduction) -> None:
    out = fake_run.out_dir
    p = _parse(fake_run.index_html)
    refs = [(t, a.get("src") or a.get("href")) for t, a in p.tags if t in ("img", "a")]
    assert refs
    ids = {a["id"] for _, a in p.tags if a.get("id")}
    n_files = 0
    for tag, ref in refs:
        assert ref, tag
        if ref.startswith("#"):
            assert ref[1:] in ids, ref
            continue
        parts = urlsplit(ref)
        assert not parts.scheme and not parts.netloc and not ref.startswith("/"), ref
        target = (out / unquote(parts.path)).resolve()
        assert target.is_file(), ref
        assert out.resolve() in target.parents
        n_files += 1
    imgs = sorted(unquote(a["src"]) for t, a in p.tags if t == "img")
    assert imgs == ["alpha/fig_a.png", "alpha/sub dir/fig #2.png", "later/fig.png"]
    assert n_files > len(imgs)  # summary.json / report.md links too
    # every figure is full width and a link to its own full-size PNG
    text = fake_run.index_html.read_text(encoding="utf-8")
    linked = re.findall(r'<figure><a href="([^"]+)" title="full size"><img src="([^"]+)"', text)
    assert sorted(unquote(a) for a, b in linked if a == b) == imgs
    assert "figure img { width: 100%;" in text


def test_failing_stage_is_reported_and_the_others_run(fake_run: runner.Reproduction) -> None:
    status = {r.name: r.status for r in fake_run.records}
    assert status == {
        "alpha": "ok",
        "boom": "failed",
        "later": "ok",
        "nodata": "skipped",
        "missing": "unavailable",
    }
    assert not fake_run.ok
    doc = json.loads(fake_run.index_json.read_text())
    boom = next(s for s in doc["stages"] if s["name"] == "boom")["record"]
    assert boom["reason"] == f"RuntimeError: kaboom {EVIL}"
    assert "Traceback" in boom["traceback"] and "_boom" in boom["traceback"]
    missing = next(s for s in doc["stages"] if s["name"] == "missing")["record"]
    assert "No module named 'activeclass.no_such_experiment'" in missing["reason"]
    text = "".join(_parse(fake_run.index_html).text)
    assert "failed" in text and "RuntimeError: kaboom" in text and "no data here" in text
    later = next(s for s in doc["stages"] if s["name"] == "later")
    assert later["parts"][0]["figures"][0]["src"] == "later/fig.png"


def test_index_json_matches_the_page(fake_run: runner.Reproduction) -> None:
    doc = json.loads(fake_run.index_json.read_text())
    assert page.render_html(doc) == fake_run.index_html.read_text(encoding="utf-8")
    assert doc["run"]["seed"] == 7 and doc["run"]["quick"] is False
    assert doc["run"]["command"] == shlex.join(["activeclass", EVIL])
    assert {"python", "numpy", "scipy", "pandas", "activeclass"} <= set(doc["versions"])
    for s in doc["stages"]:
        r = s["record"]
        assert r["started_utc"] and r["finished_utc"] and r["wall_s"] >= 0
        assert "--stages " + s["name"] in s["rerun"] and "--seed 7" in s["rerun"]
    alpha = next(s for s in doc["stages"] if s["name"] == "alpha")
    dirs = [p["dir"] for p in alpha["parts"]]
    assert dirs == ["alpha", "alpha/sub dir"]
    assert alpha["parts"][0]["claims"] == [
        {"claim": "evil", "what": "evil claim", "paper": EVIL, "ours": EVIL, "verdict": "partly"}
    ]
    assert alpha["claims_checked"] == [{"key": "evil", "paper": f"paper {EVIL}"}]
    assert f"paper {EVIL}" in "".join(_parse(fake_run.index_html).text)
    assert alpha["parts"][0]["headline"]["nested"]["x"] == 0.123456


def test_rerunning_one_stage_keeps_the_others(fake_run: runner.Reproduction) -> None:
    again = runner.run_all(fake_run.out_dir, experiments=FAKE, only=["boom"], seed=7, command="x")
    by = {r.name: r for r in again.records}
    assert by["boom"].status == "failed" and not by["boom"].carried_over
    assert by["alpha"].status == "ok" and by["alpha"].carried_over
    assert by["later"].carried_over
    p = _parse(again.index_html)
    assert p.errors == []
    assert "from an earlier run" in "".join(p.text)
    with pytest.raises(InvalidArgument, match="stages\\[0\\] = 'nope'"):
        runner.run_all(fake_run.out_dir, experiments=FAKE, only=["nope"])


def test_interrupt_writes_the_page_then_propagates(tmp_path: Path) -> None:
    def stop(ctx: RunContext) -> None:
        raise KeyboardInterrupt

    exps = {"later": FAKE["later"], "stop": Fake("stop", "Stop", stop), "alpha": FAKE["alpha"]}
    with pytest.raises(KeyboardInterrupt):
        runner.run_all(tmp_path, experiments=exps, command="x", progress=False)
    doc = json.loads((tmp_path / "index.json").read_text())
    assert [s["record"]["status"] for s in doc["stages"]] == ["ok", "interrupted", "interrupted"]
    assert _parse(tmp_path / "index.html").errors == []


def test_progress_lines(tmp_path: Path) -> None:
    import io

    log = io.StringIO()
    runner.run_all(tmp_path, experiments=_subset("boom", "later"), command="x", log=log)
    lines = log.getvalue().splitlines()
    assert lines[0] == "[1/2] boom: Boom ..."
    assert re.fullmatch(r"\[1/2\] boom: failed in [\d.]+ s: RuntimeError: kaboom .*", lines[1])
    assert re.fullmatch(r"\[2/2\] later: ok in [\d.]+ s", lines[3])
    assert lines[-1].startswith("wrote ")


def _timed(ctx: RunContext) -> None:
    import time

    with ctx.timed("planning", "search"):
        time.sleep(0.2)  # a total well above the 1 ms rounding of the split
        with ctx.timed("figures"):
            _png(ctx.out / "fig.png")
    ctx.timer.add("rendering_and_features", 0.0)
    (ctx.out / "summary.json").write_text(json.dumps({"timings": ctx.timer.summary()}))


def test_timing_split_per_stage_and_the_table(tmp_path: Path) -> None:
    import io

    log = io.StringIO()
    exps = {"timed": Fake("timed", "Timed", _timed), **_subset("later", "boom")}
    res = runner.run_all(tmp_path, experiments=exps, command="x", log=log)
    timed, later, boom = res.records
    assert later.timings is None and boom.timings is None  # they time nothing
    t = timed.timings
    assert t is not None and abs(t["total_s"] - timed.wall_s) <= 0.0051  # wall_s: 2 digits
    assert set(t) == {"total_s", "parts", *(f"{k}_s" for k in TIMING_CATEGORIES)}
    assert t["parts"]["search_s"] >= t["figures_s"] >= 0
    lines = log.getvalue().splitlines()
    assert re.fullmatch(
        r"\[1/3\] timed: ok in [\d.]+ s \(planning \d+%, rendering/features 0%, "
        r"figures \d+%, other \d+%\)",
        lines[1],
    )
    table = lines[lines.index(next(x for x in lines if x.startswith("stage "))) :]
    assert table[0].split() == ["stage", "wall", "s", "planning", "rendering/features", "figures",
                                "other"]  # fmt: skip
    assert [r.split()[0] for r in table[1:5]] == ["timed", "later", "boom", "all"]
    assert "not recorded" in table[2] and "not recorded" in table[3]
    shares = [int(c.rstrip("%")) for c in table[1].split()[2:]]
    assert len(shares) == 4 and 98 <= sum(shares) <= 102  # rounded shares of one wall time
    assert table[5] == "(no timings recorded by later, boom: counted as other in the all row)"
    doc = json.loads(res.index_json.read_text())
    assert doc["stages"][0]["record"]["timings"] == t
    assert doc["stages"][1]["record"]["timings"] is None
    html = res.index_html.read_text()
    assert html.count(">not recorded</td>") == 2 and "<th>rendering/features</th>" in html
    assert _parse(res.index_html).errors == []
    # carried over: the earlier record keeps its split, marked, and out of the all row
    log2 = io.StringIO()
    res2 = runner.run_all(tmp_path, experiments=exps, only=["later"], command="x", log=log2)
    assert res2.records[0].carried_over and res2.records[0].timings == t
    assert "timed (earlier run)" in log2.getvalue()


def test_reproduce_one_stage_prints_its_split(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import argparse

    parser = argparse.ArgumentParser()
    exps = {"timed": Fake("timed", "Timed", _timed), "later": FAKE["later"]}
    runner.register(parser.add_subparsers(dest="sub", required=True), experiments=exps)
    for name in exps:
        args = parser.parse_args([name, "--out", str(tmp_path), "--no-progress"])
        assert args.func(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert re.fullmatch(
        r"timed: [\d.]+ s \(planning \d+%, rendering/features 0%, figures \d+%, other \d+%\)",
        out[0],
    )
    assert re.fullmatch(r"later: [\d.]+ s \(split not recorded\)", out[2])
    summary = json.loads((tmp_path / "timed" / "summary.json").read_text())
    assert summary["timings"]["parts"]["search_s"] >= 0.2  # the stage's own copy of its split


def test_page_timing_helpers_accept_anything() -> None:
    for bad in (None, {}, {"total_s": -1}, {"total_s": "1"}, {"total_s": True}, [1, 2]):
        assert page.timing_shares(bad) is None
        assert page.timing_split(bad) == "not recorded"
    assert page.timing_table([]) == []
    zero = {"total_s": 0.0, "planning_s": 0.0}
    assert page.timing_split(zero) == "planning 0%, rendering/features 0%, figures 0%, other 0%"
    assert page.timing_split({"total_s": 2.0, "planning_s": 1.0, "other_s": 1.0}) == (
        "planning 50%, rendering/features 0%, figures 0%, other 50%"
    )


# -- the real stages that are fast, and the CLI ----------------------------------------------


def test_theory_stage_matches_the_theorem(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("matplotlib")
    from activeclass.theory.experiment import TheoryConfig, TheoryExperiment

    monkeypatch.setattr(TheoryConfig, "quick", classmethod(lambda cls: cls((2, 4, 8), 2)))
    exps = {"theory": TheoryExperiment()}
    res = runner.run_all(tmp_path, quick=True, experiments=exps, command="x", progress=False)
    rec = res.records[0]
    assert rec.status == "ok", rec.traceback
    summary = json.loads((tmp_path / "theory" / "summary.json").read_text())
    inst = summary["headline"]["instances"]
    # Theorem 1: log2 N adaptive, N - 1 non-adaptive, computed exactly
    assert [(r["adaptive_cost"], r["fixed_set_cost"]) for r in inst] == [(1, 1), (2, 3), (3, 7)]
    assert summary["headline"]["matches_theorem"] is True
    assert summary["versions"]["activeclass"] and summary["quick"] is True
    for name in summary["figures"]:
        assert (tmp_path / "theory" / name).stat().st_size > 1000
    assert len(summary["figures"]) == 3
    doc = json.loads(res.index_json.read_text())
    claims = doc["stages"][0]["parts"][0]["claims"]
    assert len(claims) == 3 and all(c["verdict"] == "reproduced" for c in claims)
    assert claims[2]["what"] == "expected views to zero loss, N = 8"
    imgs = [f["src"] for f in doc["stages"][0]["parts"][0]["figures"]]
    assert imgs == [f"theory/{n}" for n in summary["figures"]]  # in the summary's order


def test_multiview_skipped_without_data(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from activeclass.experiments.multiview.experiment import MultiviewExperiment

    monkeypatch.setenv("ACTIVECLASS_SHARED_DATA", str(tmp_path / "nothing"))
    assert runner.shared_data_root() is None
    exps = {"multiview": MultiviewExperiment()}
    res = runner.run_all(tmp_path / "o", experiments=exps, command="x", progress=False)
    rec = res.records[0]
    assert rec.status == "skipped" and "real multi-view data not found" in rec.reason
    assert res.ok
    with pytest.raises(InvalidArgument, match=r"data_dir = .*not a directory"):
        runner.run_all(tmp_path / "o", data_dir=tmp_path / "nope", experiments=exps)


def test_turntable_is_found_below_the_data_root(tmp_path: Path) -> None:
    from activeclass.experiments.multiview.experiment import find_turntable

    _png(tmp_path / "marine-debris-fls" / "turntable-cropped" / "can" / "obj-frame-000.png")
    found = tmp_path / "marine-debris-fls" / "turntable-cropped"
    assert find_turntable(tmp_path) == found
    assert find_turntable(tmp_path / "marine-debris-fls") == found
    assert find_turntable(found) == found
    assert find_turntable(tmp_path / "marine-debris-fls" / "turntable-cropped" / "can") is None


def test_cli(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]):
    monkeypatch.setattr(runner, "registry", lambda: _subset("later", "nodata"))
    code = cli_main(["reproduce", "all", "--quick", "--out", str(tmp_path), "--seed", "3"])
    assert code == 0
    captured = capsys.readouterr()
    assert captured.out.strip() == str(tmp_path / "index.html")
    assert "nodata: skipped: no data here" in captured.err
    doc = json.loads((tmp_path / "index.json").read_text())
    assert doc["run"]["seed"] == 3 and doc["run"]["quick"] is True
    monkeypatch.setattr(runner, "registry", lambda: _subset("alpha", "boom"))
    assert cli_main(["reproduce", "all", "--out", str(tmp_path), "--no-progress"]) == 1
    nope = str(tmp_path / "nope")
    assert cli_main(["reproduce", "all", "--out", str(tmp_path), "--data", nope]) == 2
    assert "--data" in capsys.readouterr().err
    assert cli_main(["reproduce", "all", "--out", str(tmp_path), "--stages", "zzz"]) == 2


# -- rendering in headless Chromium ----------------------------------------------------------

_PROBE = (
    "<script>function count(){var im=Array.from(document.images);"
    "document.body.dataset.imagesTotal=im.length;"
    "document.body.dataset.imagesLoaded="
    "im.filter(function(i){return i.complete&&i.naturalWidth>0;}).length;}"
    "window.addEventListener('load',count);count();</script>"
)


def _chromium(*args: str, user_dir: Path) -> subprocess.CompletedProcess[str]:
    exe = shutil.which("chromium")
    assert exe is not None
    cmd = [
        exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--disable-dev-shm-usage", f"--user-data-dir={user_dir}", *args,
    ]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)


def _loaded(page: Path, user_dir: Path) -> tuple[int, int]:
    """(images loaded, images) of ``page`` after load, from Chromium's DOM dump."""
    probe = page.with_name("_probe_" + page.name)
    probe.write_text(
        page.read_text(encoding="utf-8").replace("</body>", _PROBE + "</body>"), encoding="utf-8"
    )
    proc = _chromium("--virtual-time-budget=5000", "--dump-dom", probe.as_uri(), user_dir=user_dir)
    probe.unlink()
    m_loaded = re.search(r'data-images-loaded="(\d+)"', proc.stdout)
    m_total = re.search(r'data-images-total="(\d+)"', proc.stdout)
    assert m_loaded and m_total, (proc.returncode, proc.stderr[-2000:])
    return int(m_loaded.group(1)), int(m_total.group(1))


@pytest.mark.skipif(
    shutil.which("chromium") is None,
    reason="headless Chromium not installed (Debian: apt-get install -y chromium)",
)
def test_renders_in_chromium_with_every_figure_loaded(
    fake_run: runner.Reproduction, tmp_path: Path
) -> None:
    shot = tmp_path / "shot.png"
    proc = _chromium(
        f"--screenshot={shot}", "--window-size=1200,3000", fake_run.index_html.as_uri(),
        user_dir=tmp_path / "chrome",
    )  # fmt: skip
    assert shot.is_file() and shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", proc.stderr[-2000:]
    assert shot.stat().st_size > 10_000  # a rendered page, not a blank one
    assert _loaded(fake_run.index_html, tmp_path / "chrome") == (3, 3)
    # the probe can fail: a corrupt figure is counted as not loaded
    (fake_run.out_dir / "later" / "fig.png").write_bytes(b"not a png")
    assert _loaded(fake_run.index_html, tmp_path / "chrome") == (2, 3)
