"""The untrusted-input kit: one loader, named limits, confined paths, .npz headers."""

from __future__ import annotations

import io
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

import activeclass as ac
from activeclass import untrusted
from activeclass.bench.fuzz import alias_bomb
from activeclass.untrusted import FileRejected, confined_file, load_document, parse_yaml, read_npz


def test_yaml_rules_are_yaml_1_2_scalars_with_unique_keys() -> None:
    assert parse_yaml("a: 1e-3\nb: no\nc: true\nd: on\ne: 0.5") == {
        "a": 0.001,
        "b": "no",
        "c": True,
        "d": "on",
        "e": 0.5,
    }
    with pytest.raises(FileRejected, match="found duplicate key 'a'"):
        parse_yaml("a: 1\na: 2\n")
    with pytest.raises(FileRejected, match="found an unhashable key"):
        parse_yaml("? [1, 2]\n: 3\n")
    with pytest.raises(FileRejected, match="could not determine a constructor"):
        parse_yaml("a: !!python/object/apply:os.system ['echo pwned']\n")


def test_alias_bomb_is_refused_from_the_event_stream() -> None:
    text = alias_bomb()
    assert len(text) < 450
    with pytest.raises(FileRejected, match=r"after alias expansion: beyond the limit MAX_NODES"):
        parse_yaml(text)
    # a few aliases are fine: the limit counts the expanded values
    assert parse_yaml("a: &x [1, 2]\nb: *x\n") == {"a": [1, 2], "b": [1, 2]}


def test_recursive_alias_and_depth_are_refused() -> None:
    with pytest.raises(FileRejected, match="recursive structures are not allowed"):
        parse_yaml("a: &a [*a]\n")
    with pytest.raises(FileRejected, match=r"nesting 65 levels deep: beyond the limit MAX_DEPTH"):
        parse_yaml("[" * 65 + "]" * 65)
    with pytest.raises(FileRejected, match="not valid YAML"):
        parse_yaml("[" * 5000 + "]" * 5000)  # libyaml's own bound, still one error


def test_limits_are_overridable_and_reported_with_their_value(monkeypatch) -> None:
    monkeypatch.setattr(untrusted, "MAX_NODES", 5)
    with pytest.raises(FileRejected, match=r"MAX_NODES = 5 \(raise activeclass\.untrusted\."):
        parse_yaml("[1, 2, 3, 4, 5, 6]")
    monkeypatch.setattr(untrusted, "MAX_NODES", 1000)
    assert parse_yaml("[1, 2, 3, 4, 5, 6]") == [1, 2, 3, 4, 5, 6]


def test_huge_integers_are_one_error() -> None:
    with pytest.raises(FileRejected, match="holds a value Python cannot read"):
        parse_yaml("a: " + "1" * 5000)


def test_json_is_bounded_too(tmp_path: Path) -> None:
    f = tmp_path / "d.json"
    f.write_text("[" * 100 + "]" * 100)
    with pytest.raises(FileRejected, match="nesting 100 levels deep"):
        load_document(f)
    f.write_text('{"a": 1, "a": 2}')
    with pytest.raises(FileRejected, match="duplicate key 'a'"):
        load_document(f)
    f.write_text('{"a": "[[[[", "b": [1e-3]}')  # brackets inside strings do not nest
    assert load_document(f) == {"a": "[[[[", "b": [0.001]}
    f.write_text('{"a": ' + "1" * 5000 + "}")
    with pytest.raises(FileRejected, match="holds a value Python cannot read"):
        load_document(f)


def test_text_files_must_be_regular_small_utf8(tmp_path: Path, monkeypatch) -> None:
    f = tmp_path / "a.yaml"
    f.write_bytes(b"a: \xff\xfe\n")
    with pytest.raises(FileRejected, match="not a UTF-8 text file"):
        load_document(f)
    f.write_text("a: 1\n" * 10)
    monkeypatch.setattr(untrusted, "MAX_FILE_BYTES", 20)
    with pytest.raises(FileRejected, match=r"50 bytes: beyond the limit MAX_FILE_BYTES = 20"):
        load_document(f)
    with pytest.raises(FileNotFoundError):
        load_document(tmp_path / "missing.yaml")
    with pytest.raises(FileRejected, match="not a regular file"):
        load_document(tmp_path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "p.yaml"
    os.mkfifo(fifo)
    with pytest.raises(FileRejected, match="not a regular file"):
        load_document(fifo)


def test_confined_file(tmp_path: Path) -> None:
    inner = tmp_path / "in"
    inner.mkdir()
    (inner / "a.npz").write_bytes(b"x")
    (tmp_path / "secret.npz").write_bytes(b"x")
    kw = {"file": "p.yaml", "key": "arrays"}
    assert confined_file(inner, "a.npz", **kw) == (inner / "a.npz").resolve()
    for ref in ("../secret.npz", str(tmp_path / "secret.npz"), "/etc/passwd"):
        with pytest.raises(FileRejected, match=r"lies outside .*must stay inside the folder"):
            confined_file(inner, ref, **kw)
    # a root lets the caller widen the folder
    assert confined_file(inner, "../secret.npz", root=tmp_path, **kw).name == "secret.npz"
    # missing, a folder or a device: one message, which does not say which
    (inner / "sub").mkdir()
    msgs = set()
    for ref in ("missing.npz", "sub"):
        with pytest.raises(FileRejected) as info:
            confined_file(inner, ref, **kw)
        msgs.add(str(info.value).replace(repr(ref), "REF"))
    assert msgs == {"p.yaml: arrays: REF: no readable regular file there"}
    if hasattr(os, "symlink"):
        (inner / "link.npz").symlink_to(tmp_path / "secret.npz")
        with pytest.raises(FileRejected, match="lies outside"):
            confined_file(inner, "link.npz", **kw)


def _npz_with_header(path: Path, shape: tuple[int, ...], dtype: str = "<f8") -> None:
    """An .npz whose one member's header claims ``shape`` but holds 16 bytes of data."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": dtype, "fortran_order": False, "shape": shape}
    )
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("big.npy", buf.getvalue() + b"\0" * 16)


def test_npz_headers_are_checked_before_reading(tmp_path: Path) -> None:
    p = tmp_path / "a.npz"
    kw = {"file": "p.yaml", "key": "arrays"}
    _npz_with_header(p, (10**6, 10**6))
    with pytest.raises(FileRejected, match=r"elements\): beyond the limit MAX_ARRAY_ELEMENTS"):
        read_npz(p, {"big": "likelihood.npz"}, **kw)
    _npz_with_header(p, (1000,))
    with pytest.raises(FileRejected, match=r"header claims shape \(1000,\) \(8000 bytes\)"):
        read_npz(p, {"big": "likelihood.npz"}, **kw)
    _npz_with_header(p, (2,), "|O")
    with pytest.raises(FileRejected, match="has dtype object, expected real numbers"):
        read_npz(p, {"big": "likelihood.npz"}, **kw)
    # only the named members are read: the lying one is never opened
    with zipfile.ZipFile(p, "a") as zf:
        buf = io.BytesIO()
        np.save(buf, np.arange(3.0))
        zf.writestr("good.npy", buf.getvalue())
    got = read_npz(p, {"good": "prior.npz"}, **kw)
    np.testing.assert_array_equal(got["good"], np.arange(3.0))
    assert got["__names__"] == ["big", "good"]


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"garbage, not a zip", "is not an .npz archive"),
        (b"\x93NUMPY\x01\x00v\x00{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }",
         "is not an .npz archive"),
    ],
)  # fmt: skip
def test_garbage_npz_is_one_error(tmp_path: Path, content: bytes, match: str) -> None:
    p = tmp_path / "a.npz"
    p.write_bytes(content)
    with pytest.raises(FileRejected, match=match):
        read_npz(p, {"x": "likelihood.npz"}, file="p.yaml", key="arrays")


def test_truncated_npz_is_one_error(tmp_path: Path) -> None:
    p = tmp_path / "a.npz"
    np.savez(p, x=np.arange(1000.0))
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(FileRejected) as info:
        read_npz(p, {"x": "likelihood.npz"}, file="p.yaml", key="arrays")
    assert isinstance(info.value, ac.Error)
