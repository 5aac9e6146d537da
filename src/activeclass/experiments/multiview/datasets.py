"""Labelled multi-view image sets: the manifest format, readers and image loading.

The manifest
------------
A manifest is a CSV file with one row per image and the columns

``path``
    The image file. Relative paths are relative to the manifest's own folder. A row of a
    MATLAB file of flattened images is written ``file.mat#ROW`` (0-based row of the ``X``
    array; used for the COIL-20 MAT file).
``label``
    The class name (a non-empty string).
``view_deg``
    The viewpoint in degrees (yaw of the object relative to the sensor); any finite number,
    read modulo 360.
``sequence`` (optional)
    The recording the image belongs to, e.g. one full turn of one object; unique across the
    whole set (the turntable reader writes ``<class>/<sequence>``). Default: the label, i.e.
    one sequence per class.
``split`` (optional)
    ``train``, ``test`` or empty; only the ``manifest`` split uses it.

Nothing is ever copied: the manifest points at the images where they are.

The train/test splits are in :mod:`~activeclass.experiments.multiview.splits`.
"""

from __future__ import annotations

import csv
import math
import os
import re
import struct
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from activeclass.errors import InvalidProblem, LimitExceeded, echo

__all__ = [
    "COLOUR_MODES",
    "MANIFEST_COLUMNS",
    "MAX_IMAGE_PIXELS",
    "MAX_LOADED_PIXELS",
    "MAX_MAT_ELEMENTS",
    "MAX_MAT_ROWS",
    "Manifest",
    "check_files",
    "load_image",
    "load_images",
    "read_manifest",
    "scan_coil",
    "scan_turntable",
    "write_manifest",
]

#: Column order of a written manifest; ``sequence`` and ``split`` are optional on input.
MANIFEST_COLUMNS = ("path", "label", "view_deg", "sequence", "split")
#: Largest image (width x height) :func:`load_images` decodes: 4096 x 4096.
MAX_IMAGE_PIXELS = 1 << 24
#: Most pixels one :func:`load_images` call holds over all its images, 2**28 (2 GiB as
#: float64; COIL-100 is 1.2e8): checked from each header before the image is decoded, so a
#: manifest naming one large file many times (hard links) cannot fill memory.
MAX_LOADED_PIXELS = 1 << 28
#: Most elements of one MAT-file variable read (``X``, ``Y``), 2**26 (512 MiB as float64):
#: checked from the variable's header (read from the file) before ``loadmat`` inflates it.
MAX_MAT_ELEMENTS = 1 << 26
#: Most labels (rows) of a MAT file's ``Y`` (a manifest row each), 2**20.
MAX_MAT_ROWS = 1 << 20

_TURNTABLE_RE = re.compile(r"^(?P<seq>.+)-frame-(?P<frame>\d+)\.png$", re.IGNORECASE)
_COIL_RE = re.compile(r"^obj(?P<obj>\d+)__(?P<num>\d+)\.png$", re.IGNORECASE)


@dataclass(frozen=True)
class Manifest:
    """A validated image manifest.

    Attributes
    ----------
    table : pandas.DataFrame
        Columns :data:`MANIFEST_COLUMNS`; ``path`` holds absolute paths (with an optional
        ``#ROW`` suffix), ``view_deg`` floats in ``[0, 360)``, ``split`` ``""``/``train``/``test``.
        Rows are in the order given.
    """

    table: pd.DataFrame

    def __post_init__(self) -> None:
        object.__setattr__(self, "table", _validate(self.table, root=None))

    def __len__(self) -> int:
        return len(self.table)

    @property
    def labels(self) -> tuple[str, ...]:
        """Sorted class names."""
        return tuple(sorted(self.table["label"].unique()))

    @property
    def sequences(self) -> tuple[str, ...]:
        """Sorted sequence names."""
        return tuple(sorted(self.table["sequence"].unique()))

    def equals(self, other: Manifest) -> bool:
        """Same rows in the same order (views compared to 1e-9 degrees)."""
        a, b = self.table, other.table
        if len(a) != len(b):
            return False
        same = all(
            (a[c].to_numpy() == b[c].to_numpy()).all()
            for c in ("path", "label", "sequence", "split")
        )
        return same and bool(np.allclose(a["view_deg"], b["view_deg"], atol=1e-9, rtol=0))


def _validate(table: pd.DataFrame, root: Path | None) -> pd.DataFrame:
    """Check columns and values; resolve relative paths against ``root``."""
    if not isinstance(table, pd.DataFrame):
        raise InvalidProblem(f"manifest: expected a pandas DataFrame, got {type(table).__name__}")
    missing = [c for c in ("path", "label", "view_deg") if c not in table.columns]
    if missing:
        raise InvalidProblem(
            f"manifest: missing required column(s) {missing}; got columns {list(table.columns)}"
        )
    unknown = [c for c in table.columns if c not in MANIFEST_COLUMNS]
    if unknown:
        raise InvalidProblem(
            f"manifest: unknown column(s) {unknown}; allowed {list(MANIFEST_COLUMNS)}"
        )
    if len(table) == 0:
        raise InvalidProblem("manifest: no rows")
    out = pd.DataFrame(index=pd.RangeIndex(len(table)))
    paths = []
    for i, p in enumerate(table["path"].tolist()):
        if not isinstance(p, str) or not p.strip():
            raise InvalidProblem(f"manifest row {i}: path must be a non-empty string, got {p!r}")
        file_part, frag = _split_fragment(p)
        if root is not None and not os.path.isabs(file_part):
            file_part = os.path.normpath(os.path.join(root, file_part))
        paths.append(file_part + (f"#{frag}" if frag is not None else ""))
    out["path"] = paths
    labels = []
    for i, lab in enumerate(table["label"].tolist()):
        if isinstance(lab, (int, np.integer)):
            lab = str(lab)
        if not isinstance(lab, str) or not lab.strip():
            raise InvalidProblem(f"manifest row {i}: label must be a non-empty string, got {lab!r}")
        labels.append(lab)
    out["label"] = labels
    views = pd.to_numeric(table["view_deg"], errors="coerce").to_numpy(dtype=np.float64)
    bad = ~np.isfinite(views)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InvalidProblem(
            f"manifest row {i}: view_deg must be a finite number, got {table['view_deg'].iloc[i]!r}"
        )
    out["view_deg"] = np.mod(views, 360.0)
    if "sequence" in table.columns:
        seqs = table["sequence"].fillna("").astype(str).tolist()
        out["sequence"] = [s if s.strip() else lab for s, lab in zip(seqs, labels, strict=True)]
    else:
        out["sequence"] = labels
    if "split" in table.columns:
        splits = table["split"].fillna("").astype(str).str.strip().str.lower().tolist()
        for i, s in enumerate(splits):
            if s not in ("", "train", "test"):
                raise InvalidProblem(
                    f"manifest row {i}: split must be 'train', 'test' or empty, got {s!r}"
                )
        out["split"] = splits
    else:
        out["split"] = [""] * len(out)
    dup = out["path"].duplicated()
    if dup.any():
        i = int(np.flatnonzero(dup.to_numpy())[0])
        raise InvalidProblem(f"manifest row {i}: duplicate path {out['path'].iloc[i]!r}")
    # One sequence belongs to one class; a sequence spanning labels is a manifest error.
    per_seq = out.groupby("sequence")["label"].nunique()
    if (per_seq > 1).any():
        s = per_seq.index[per_seq.to_numpy() > 1][0]
        raise InvalidProblem(f"manifest: sequence {s!r} has more than one label")
    return out


def _split_fragment(p: str) -> tuple[str, int | None]:
    """``'a/b.mat#12'`` -> ``('a/b.mat', 12)``; other paths -> ``(p, None)``."""
    if "#" in p:
        head, _, tail = p.rpartition("#")
        if head.lower().endswith(".mat"):
            if not tail.isdigit():
                raise InvalidProblem(f"manifest: path {p!r}: row after '#' must be an integer")
            return head, int(tail)
    return p, None


def read_manifest(path: str | os.PathLike[str]) -> Manifest:
    """Read and validate a manifest CSV; relative image paths resolve against its folder.

    Raises
    ------
    InvalidProblem
        On a missing file, missing columns or a bad value (the message names the row).
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidProblem(f"manifest: no such file {str(path)!r}")
    try:
        table = pd.read_csv(
            path,
            dtype={"path": str, "label": str, "sequence": str, "split": str},
            keep_default_na=False,
        )
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InvalidProblem(f"manifest {str(path)!r}: not a readable CSV ({exc})") from exc
    return Manifest(_validate(table, root=path.resolve().parent))


def write_manifest(manifest: Manifest, path: str | os.PathLike[str]) -> Path:
    """Write ``manifest`` as CSV; paths under the file's folder are written relative to it."""
    path = Path(path)
    base = path.resolve().parent
    rows = []
    for p in manifest.table["path"]:
        file_part, frag = _split_fragment(p)
        try:
            rel = Path(file_part).resolve().relative_to(base)
            file_part = rel.as_posix()
        except ValueError:
            pass
        rows.append(file_part + (f"#{frag}" if frag is not None else ""))
    out = manifest.table.copy()
    out["path"] = rows
    out["view_deg"] = out["view_deg"].map(repr)  # repr round-trips a float exactly
    path.parent.mkdir(parents=True, exist_ok=True)
    out.to_csv(path, index=False, columns=list(MANIFEST_COLUMNS), quoting=csv.QUOTE_MINIMAL)
    return path


def scan_turntable(root: str | os.PathLike[str]) -> Manifest:
    """Manifest of a turntable tree ``<root>/<class>/<sequence>-frame-NNN.png``.

    The yaw of frame ``NNN`` is ``NNN * 360 / n`` with ``n`` the number of frames of that
    sequence (one full turn per sequence); the sequence name is ``<class>/<sequence>``.
    """
    root = Path(root)
    if not root.is_dir():
        raise InvalidProblem(f"turntable: no such directory {str(root)!r}")
    rows: list[tuple[str, str, str, int]] = []
    for cdir in sorted(p for p in root.iterdir() if p.is_dir()):
        for f in sorted(cdir.iterdir()):
            m = _TURNTABLE_RE.match(f.name)
            if m:
                rows.append(
                    (str(f.resolve()), cdir.name, f"{cdir.name}/{m['seq']}", int(m["frame"]))
                )
    if not rows:
        raise InvalidProblem(
            f"turntable: no '<class>/<sequence>-frame-NNN.png' images under {str(root)!r}"
        )
    table = pd.DataFrame(rows, columns=["path", "label", "sequence", "frame"])
    n = table.groupby("sequence")["frame"].transform("count").to_numpy()
    table["view_deg"] = table["frame"].to_numpy() * 360.0 / n
    return Manifest(table[["path", "label", "view_deg", "sequence"]])


def scan_coil(path: str | os.PathLike[str], *, units: str = "auto") -> Manifest:
    """Manifest of a COIL-style set: a folder of ``obj<K>__<N>.png`` or a COIL-20 MAT file.

    Parameters
    ----------
    path : path
        A directory (searched recursively for ``obj<K>__<N>.png``) or a ``.mat`` file with
        ``X`` (n_images, n_pixels) and ``Y`` (n_images,) labels, rows in view order per object.
    units : {"auto", "deg", "index"}
        Meaning of ``N`` in file names: degrees (COIL-100 style ``0, 5, ..., 355``) or a frame
        index over one turn (COIL-20 style ``0 .. 71``, yaw ``N * 360 / n``). ``auto`` takes
        indices when an object's numbers are exactly ``0 .. n-1``, degrees otherwise.
    """
    if units not in ("auto", "deg", "index"):
        raise InvalidProblem(f"units: expected 'auto', 'deg' or 'index', got {units!r}")
    p = Path(path)
    if p.is_file() and p.suffix.lower() == ".mat":
        return _scan_coil_mat(p)
    if not p.is_dir():
        raise InvalidProblem(f"coil: {str(p)!r} is neither a directory nor a .mat file")
    rows = []
    for f in sorted(p.rglob("*.png")):
        m = _COIL_RE.match(f.name)
        if m:
            rows.append((str(f.resolve()), f"obj{int(m['obj'])}", int(m["num"])))
    if not rows:
        raise InvalidProblem(f"coil: no 'obj<K>__<N>.png' images under {str(p)!r}")
    table = pd.DataFrame(rows, columns=["path", "label", "num"])
    view = np.empty(len(table))
    for _, idx in table.groupby("label").indices.items():
        nums = table["num"].to_numpy()[idx]
        as_index = units == "index" or (
            units == "auto" and np.array_equal(np.sort(nums), np.arange(len(nums)))
        )
        view[idx] = nums * 360.0 / len(nums) if as_index else nums.astype(float)
    table["view_deg"] = view
    table["sequence"] = table["label"]
    return Manifest(table[["path", "label", "view_deg", "sequence"]])


def _mat_variable(path: Path | str, name: str, limit: int) -> NDArray[Any]:
    """The numeric variable ``name`` of a MAT file, its size checked from its header first.

    Raises
    ------
    InvalidProblem
        Not a readable MAT file (v7.3 HDF5 included), no such variable, not numeric, or more
        than ``limit`` elements (:data:`MAX_MAT_ELEMENTS`).
    """
    from scipy.io import loadmat

    try:
        info = {n: (shape, cls) for n, shape, cls in _mat_headers(path)}
    except (OSError, ValueError, TypeError, NotImplementedError, EOFError, struct.error,
            zlib.error) as exc:  # fmt: skip
        raise InvalidProblem(f"MAT file {str(path)!r}: not readable ({echo(str(exc))})") from exc
    if name not in info:
        raise InvalidProblem(f"MAT file {str(path)!r} has no {name!r} array")
    shape, cls = info[name]
    if cls not in _MAT_NUMERIC:
        raise InvalidProblem(f"MAT file {str(path)!r}: {name!r} is a {cls} array, not numbers")
    n = math.prod(int(d) for d in shape)
    if n > limit:
        raise LimitExceeded(
            f"MAT file {str(path)!r}: {name!r} of shape {tuple(shape)} has {n} elements, beyond "
            f"the limit {limit} (MAX_MAT_ELEMENTS / MAX_MAT_ROWS of "
            "activeclass.experiments.multiview.datasets); refused before it is read"
        )
    try:
        return np.asarray(loadmat(str(path), variable_names=[name])[name])
    except (OSError, KeyError, ValueError, TypeError, NotImplementedError) as exc:
        raise InvalidProblem(
            f"MAT file {str(path)!r}: cannot read {name!r} ({echo(str(exc))})"
        ) from exc


_MAT_NUMERIC = {"double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32",
                "int64", "uint64", "logical"}  # fmt: skip
_MAT_CLASSES = {1: "cell", 2: "struct", 3: "object", 4: "char", 5: "sparse", 6: "double",
                7: "single", 8: "int8", 9: "uint8", 10: "int16", 11: "uint16", 12: "int32",
                13: "uint32", 14: "int64", 15: "uint64", 16: "function", 17: "opaque"}  # fmt: skip


def _mat_tag(buf: bytes, pos: int, order: str) -> tuple[int, int, int]:
    """``(type, size, data offset)`` of the MAT v5 data element at ``pos`` (both forms)."""
    first, second = struct.unpack_from(order + "II", buf, pos)
    if first >> 16:  # small data element: size and type in one word, data in the next
        return first & 0xFFFF, first >> 16, pos + 4
    return first, second, pos + 8


def _mat_next(off: int, size: int, data: int) -> int:
    """The element after one whose tag is at ``off`` (data at ``data``, ``size`` bytes),
    elements padded to 8 bytes; a small element takes 8 bytes in all."""
    return data + size + (-size % 8) if data == off + 8 else off + 8


def _mat_headers(path: Path | str) -> list[tuple[str, tuple[int, ...], str]]:
    """``(name, shape, class)`` of every variable of a MAT file, from the variables' headers.

    MAT v5 files are read here: a compressed variable's header is the first bytes of its zlib
    stream, so nothing is inflated beyond them (``scipy.io.whosmat`` inflates every compressed
    variable: seconds for a large one). Other versions go to ``whosmat`` (v4 is never
    compressed; v7.3 is refused by it).
    """
    from scipy.io import whosmat

    with open(path, "rb") as f:
        head = f.read(128)
        if len(head) < 128 or head[126:128] not in (b"IM", b"MI"):
            return [(n, tuple(int(d) for d in sh), c) for n, sh, c in whosmat(str(path))]
        order = "<" if head[126:128] == b"IM" else ">"
        out = []
        size = os.fstat(f.fileno()).st_size
        pos = 128
        while pos + 8 <= size:
            f.seek(pos)
            kind, nbytes = struct.unpack(order + "II", f.read(8))
            if kind == 15:  # miCOMPRESSED: a zlib stream of one miMATRIX element
                body = zlib.decompressobj().decompress(f.read(min(nbytes, 1 << 16)), 4096)
                nxt = pos + 8 + nbytes
            elif kind == 14:  # miMATRIX
                body = f.read(8 + 4096)
                body = struct.pack(order + "II", kind, nbytes) + body[:4096]
                nxt = pos + 8 + nbytes + (-nbytes % 8)
            else:
                raise ValueError(f"unexpected data element type {kind} at byte {pos}")
            kind, _, off = _mat_tag(body, 0, order)
            if kind != 14:
                raise ValueError(f"a compressed element that is not an array at byte {pos}")
            _, n, d = _mat_tag(body, off, order)  # array flags
            flags = struct.unpack_from(order + "I", body, d)[0]
            off = _mat_next(off, n, d)
            _, n, d = _mat_tag(body, off, order)  # dimensions
            dims = struct.unpack_from(order + f"{n // 4}i", body, d)
            off = _mat_next(off, n, d)
            _, n, d = _mat_tag(body, off, order)  # name
            name = body[d : d + n].decode("latin1")
            cls = _MAT_CLASSES.get(flags & 0xFF, "unknown")
            out.append((name, tuple(int(x) for x in dims), "logical" if flags & 0x200 else cls))
            pos = nxt
        return out


def _mat_labels(path: Path) -> NDArray[np.int64]:
    """``Y`` of a COIL-style MAT file: finite integer labels, at most :data:`MAX_MAT_ROWS`."""
    y = _mat_variable(path, "Y", MAX_MAT_ROWS).ravel()
    if y.dtype.kind not in "biuf" or y.dtype.kind == "b":
        raise InvalidProblem(f"coil: {str(path)!r}: 'Y' labels are {y.dtype}, not integers")
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(y) | (y != np.round(y)) | (np.abs(y) >= 2**31)
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidProblem(
            f"coil: {str(path)!r}: Y[{i}] = {y[i].item()!r}: labels must be integers below 2**31"
        )
    return y.astype(np.int64)


def _scan_coil_mat(path: Path) -> Manifest:
    y = _mat_labels(path)
    x_rows = _mat_rows(path)
    if x_rows is not None and x_rows != len(y):
        raise InvalidProblem(f"coil: {str(path)!r}: 'X' has {x_rows} rows, 'Y' {len(y)} labels")
    # within each label, rows in file order are one turn: view k of n at k * 360 / n degrees
    order = np.argsort(y, kind="stable")
    ys = y[order]
    starts = np.flatnonzero(np.r_[True, ys[1:] != ys[:-1]])
    counts = np.diff(np.r_[starts, len(ys)])
    rank = np.arange(len(ys)) - np.repeat(starts, counts)
    views = np.empty(len(y))
    views[order] = rank * 360.0 / np.repeat(counts, counts)
    root = path.resolve()
    table = pd.DataFrame(
        {
            "path": [f"{root}#{i}" for i in range(len(y))],
            "label": [f"obj{v}" for v in y.tolist()],
            "view_deg": views,
        }
    )
    table["sequence"] = table["label"]
    return Manifest(table)


def _mat_rows(path: Path) -> int | None:
    """Rows of the MAT file's ``X``, from its header (None when there is no ``X``)."""
    try:
        for n, shape, _ in _mat_headers(path):
            if n == "X":
                return int(shape[0])
    except (OSError, ValueError, TypeError, NotImplementedError, EOFError, struct.error,
            zlib.error):  # fmt: skip
        return None
    return None


# -- images ---------------------------------------------------------------------------------


def check_files(manifest: Manifest) -> None:
    """Every image file of the manifest exists (no decoding); else the first missing row.

    Raises
    ------
    InvalidProblem
        ``manifest row R: image '...': no such file``.
    """
    seen: set[str] = set()
    for i, p in enumerate(manifest.table["path"].tolist()):
        file_part, _ = _split_fragment(p)
        if file_part in seen:
            continue
        if not os.path.isfile(file_part):
            raise InvalidProblem(f"manifest row {i}: image {file_part!r}: no such file")
        seen.add(file_part)


#: Colour modes of :func:`load_images`: ``gray`` converts every image to grayscale; ``auto``
#: keeps an image's colour when it has any (an RGB file whose channels differ somewhere) and
#: reads every other image as grayscale, so a grayscale set loads exactly as under ``gray``.
COLOUR_MODES = ("gray", "auto")


def load_image(path: str, *, colour: str = "gray") -> NDArray[np.float64]:
    """One image as a float array in ``[0, 1]``: ``(height, width)`` grayscale, or
    ``(height, width, 3)`` RGB with ``colour="auto"`` when the image has colour.

    ``path`` is a PNG/JPEG file (read with Pillow, falling back to OpenCV) or ``file.mat#ROW``
    (row ``ROW`` of ``X``, a square image stored column-major as MATLAB writes it; always
    grayscale).
    """
    return load_images([path], colour=colour)[0]


def load_images(
    paths: Iterable[str], *, rows: Iterable[int] | None = None, colour: str = "gray"
) -> list[NDArray[np.float64]]:
    """Load many images (see :func:`load_image`); a MAT file is read once per call.

    ``rows`` (the manifest row of each path) makes an error name the row. Images of different
    sizes and modes are fine (descriptors resample). ``colour`` is one of
    :data:`COLOUR_MODES`: ``gray`` (default) converts colour to grayscale; ``auto`` keeps the
    RGB channels of an image that has colour (a colour pixel counts three towards
    :data:`MAX_LOADED_PIXELS`) and reads gray images, gray RGB files included, as grayscale,
    bit for bit as ``gray`` does.

    Raises
    ------
    InvalidProblem
        On a missing or unreadable file, or an image above :data:`MAX_IMAGE_PIXELS` pixels
        (checked from the header, before decoding: a decompression bomb is never expanded).
    LimitExceeded
        The images add up to more than :data:`MAX_LOADED_PIXELS` pixels, summed from their
        headers before any is decoded (a MAT file's ``X`` counts once).
    """
    if colour not in COLOUR_MODES:
        raise InvalidProblem(f"colour: expected one of {list(COLOUR_MODES)}, got {colour!r}")
    keep_colour = colour == "auto"
    paths = list(paths)
    row_of = list(range(len(paths))) if rows is None else list(rows)
    total = _header_pixels(paths, keep_colour)
    if total > MAX_LOADED_PIXELS:
        raise LimitExceeded(
            f"images: the {len(paths)} images of this call hold {total} pixels (from their "
            f"headers), beyond MAX_LOADED_PIXELS = {MAX_LOADED_PIXELS}; nothing was decoded "
            "(raise activeclass.experiments.multiview.datasets.MAX_LOADED_PIXELS to allow more)"
        )
    mats: dict[str, NDArray[np.float64]] = {}
    out = []
    budget = [MAX_LOADED_PIXELS]  # pixels left to this call, spent as images are decoded
    for p, row in zip(paths, row_of, strict=True):
        try:
            out.append(_load_one(p, mats, budget, keep_colour))
        except (InvalidProblem, LimitExceeded) as exc:
            if rows is None:
                raise
            raise type(exc)(f"manifest row {row}: {exc}") from exc
    return out


def _header_pixels(paths: list[str], keep_colour: bool = False) -> int:
    """Pixels the images hold, from their headers (nothing decoded; three per pixel of a
    multi-band image when colour is kept); an unreadable file counts 0 here (loading it names
    the error)."""
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow ships with matplotlib
        return 0
    total = 0
    mats: set[str] = set()
    for p in paths:
        file_part, frag = _split_fragment(p)
        try:
            if frag is None:
                with Image.open(file_part) as im:
                    bands = 3 if keep_colour and _may_have_colour(im) else 1
                    total += im.size[0] * im.size[1] * bands
            elif file_part not in mats:
                mats.add(file_part)
                total += sum(math.prod(sh) for n, sh, _ in _mat_headers(file_part) if n == "X")
        except (OSError, ValueError, TypeError, NotImplementedError, EOFError, struct.error,
                zlib.error):  # fmt: skip
            continue
        except Image.DecompressionBombError:
            continue
    return total


def _spend(budget: list[int], pixels: int, what: str) -> None:
    """Take ``pixels`` from the call's :data:`MAX_LOADED_PIXELS` before they are decoded."""
    if pixels > budget[0]:
        raise LimitExceeded(
            f"{what}: {pixels} more pixels take the images of this call beyond "
            f"MAX_LOADED_PIXELS = {MAX_LOADED_PIXELS} (raise "
            "activeclass.experiments.multiview.datasets.MAX_LOADED_PIXELS to allow more)"
        )
    budget[0] -= pixels


def _load_one(
    p: str, mats: dict[str, NDArray[np.float64]], budget: list[int], keep_colour: bool = False
) -> NDArray[np.float64]:
    file_part, frag = _split_fragment(p)
    if frag is not None:
        if file_part not in mats:
            mats[file_part] = _read_mat_images(file_part, budget)
        x = mats[file_part]
        if not 0 <= frag < len(x):
            raise InvalidProblem(f"image {p!r}: row {frag} outside 0..{len(x) - 1}")
        return x[frag]
    return _read_picture(file_part, budget, keep_colour)


def _may_have_colour(im: Any) -> bool:
    """Whether a Pillow image's mode can hold colour (RGB, RGBA, palette, CMYK, YCbCr, ...)."""
    return im.mode not in ("1", "L", "LA", "La", "I", "I;16", "I;16B", "I;16L", "I;16N", "F")


def _read_mat_images(path: str, budget: list[int] | None = None) -> NDArray[np.float64]:
    raw = _mat_variable(path, "X", MAX_MAT_ELEMENTS)
    if raw.ndim != 2 or raw.dtype.kind not in "biuf":
        raise InvalidProblem(
            f"image file {path!r}: 'X' must be a 2-D array of pixels, got {raw.dtype} {raw.shape}"
        )
    if budget is not None:
        _spend(budget, int(raw.size), f"image file {path!r}")
    x = raw.astype(np.float64)
    side = round(np.sqrt(x.shape[1]))
    if side * side != x.shape[1]:
        raise InvalidProblem(f"image file {path!r}: rows of {x.shape[1]} pixels are not square")
    scale = 255.0 if x.max() > 1.0 else 1.0
    return x.reshape(len(x), side, side).transpose(0, 2, 1) / scale  # MATLAB is column-major


def _read_picture(
    path: str, budget: list[int] | None = None, keep_colour: bool = False
) -> NDArray[np.float64]:
    if not os.path.isfile(path):
        raise InvalidProblem(f"image {path!r}: no such file")
    try:
        from PIL import Image

        with Image.open(path) as im:
            w, h = im.size  # from the header: nothing decoded yet
            if w * h > MAX_IMAGE_PIXELS:
                raise InvalidProblem(
                    f"image {path!r}: {w} x {h} pixels is above the limit of "
                    f"{MAX_IMAGE_PIXELS} (a decompression bomb or not an object image)"
                )
            rgb = None
            if keep_colour and _may_have_colour(im):
                rgb = np.asarray(im.convert("RGB"))
                if not (rgb == rgb[..., :1]).all():  # colour somewhere: keep the channels
                    if budget is not None:
                        _spend(budget, 3 * w * h, f"image {path!r}")
                    return rgb.astype(np.float64) / 255.0
            if budget is not None:
                _spend(budget, w * h, f"image {path!r}")
            if rgb is not None:  # a gray RGB file: its channel is what convert("L") gives
                arr = rgb[..., 0].astype(np.float64)
            else:
                arr = np.asarray(im.convert("L"), dtype=np.float64)
    except ImportError:  # pragma: no cover - Pillow ships with matplotlib
        import cv2

        raw = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        if raw is None:
            raise InvalidProblem(f"image {path!r}: not a readable image") from None
        arr = raw.astype(np.float64)
    except (InvalidProblem, LimitExceeded):
        raise  # a limit above, not a damaged file
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        raise InvalidProblem(f"image {path!r}: not a readable image ({exc})") from exc
    return arr / 255.0


# -- rows by yaw (the splits and the model's folds) -------------------------------------------


def _by_yaw(sequence: NDArray[np.str_], yaw: NDArray[np.float64]) -> dict[str, NDArray[np.intp]]:
    """Sequence -> its row indices sorted by yaw (stable), in the order of the sorted names."""
    groups = pd.Series(np.arange(len(yaw))).groupby(sequence).indices
    out = {}
    for s in sorted(groups):
        idx = np.asarray(groups[s])
        out[s] = idx[np.argsort(yaw[idx], kind="stable")]
    return out
