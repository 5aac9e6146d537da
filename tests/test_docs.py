"""The documentation site: every public name documented, the site builds with warnings as
errors (gallery included), bad input fails the build naming the file and line, and the built
pages render in headless Chromium with every image loaded and every internal link resolved.

The builds need the ``docs`` extra (Sphinx, numpydoc, furo, sphinx-copybutton, sphinx-gallery)
and skip without it; the page-rendering test also needs Chromium.
"""

from __future__ import annotations

import ast
import functools
import importlib
import importlib.util
import inspect
import os
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

import apinames  # noqa: E402

DOCS_DEPS = ("sphinx", "numpydoc", "furo", "sphinx_copybutton", "sphinx_gallery", "matplotlib")
MISSING = [m for m in DOCS_DEPS if importlib.util.find_spec(m) is None]
needs_sphinx = pytest.mark.skipif(
    bool(MISSING), reason=f"docs extra not installed (missing {', '.join(MISSING)}): "
    "pip install -e '.[docs]'"
)  # fmt: skip
needs_chromium = pytest.mark.skipif(
    shutil.which("chromium") is None,
    reason="headless Chromium not installed (Debian: apt-get install -y chromium)",
)


# -- every public name has a docstring --------------------------------------------------------


def _documented_constants(module: object) -> set[str]:
    """Module-level names assigned with a ``#:`` comment (above or on the line) or followed by
    a string literal: what autodoc shows as the constant's documentation."""
    source = inspect.getsource(module)  # type: ignore[arg-type]
    lines = source.splitlines()
    body = ast.parse(source).body
    out: set[str] = set()
    for i, node in enumerate(body):
        if isinstance(node, ast.Assign):
            names = [t.id for t in node.targets if isinstance(t, ast.Name)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names = [node.target.id]
        else:
            continue
        nxt = body[i + 1] if i + 1 < len(body) else None
        ok = isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
        ok = ok or "#:" in lines[node.lineno - 1]
        ok = ok or (node.lineno >= 2 and lines[node.lineno - 2].lstrip().startswith("#:"))
        if ok:
            out.update(names)
    return out


def _attributes_section(doc: str) -> set[str]:
    """Names listed in the numpydoc ``Attributes`` section of a class docstring."""
    m = re.search(r"^Attributes\n-+\n(.*?)(?=^\S[^\n]*\n-+\n|\Z)", doc, re.S | re.M)
    return set(re.findall(r"^(\w+)(?: :|,|$)", m.group(1), re.M)) if m else set()


def undocumented_public_names() -> list[str]:
    """Every public name without documentation: modules, the names each module defines in its
    ``__all__``, and the public methods and properties those classes define. A method that
    overrides a documented one (``Policy.select_batch``) inherits its documentation, and a
    field or property listed in the class's ``Attributes`` section is documented there."""
    missing = []
    for name in apinames.public_modules():
        module = importlib.import_module(name)
        if not (module.__doc__ or "").strip():
            missing.append(name)
        for attr in apinames.module_info(name).local:
            obj = getattr(module, attr)
            where = f"{name}.{attr}"
            if not (inspect.isclass(obj) or inspect.isroutine(obj)):
                # a constant adopted from a private module is documented in that module's source
                home = importlib.import_module(apinames.defining_module(name, attr))
                if attr not in _documented_constants(home):
                    missing.append(f"{where} (constant: add a '#:' comment)")
                continue
            if not (obj.__doc__ or "").strip():
                missing.append(where)
            if not inspect.isclass(obj):
                continue
            listed = _attributes_section(inspect.getdoc(obj) or "")
            for member, raw in vars(obj).items():
                if member.startswith("_") or member in listed:
                    continue
                func = raw.fget if isinstance(raw, property) else getattr(raw, "__func__", raw)
                if not (inspect.isroutine(func) or isinstance(raw, property)):
                    continue
                if not inspect.getdoc(getattr(obj, member)):
                    missing.append(f"{where}.{member}")
    return missing


def test_every_public_name_has_a_docstring() -> None:
    missing = undocumented_public_names()
    assert not missing, f"{len(missing)} public names without a docstring:\n" + "\n".join(missing)


def test_the_docstring_check_can_fail(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "undocpkg").mkdir()
    (tmp_path / "undocpkg" / "__init__.py").write_text(
        textwrap.dedent(
            '''
            """A package."""
            __all__ = ["LIMIT", "TOL", "Thing", "f"]
            #: Documented.
            LIMIT = 3
            TOL = 1e-9
            class Thing:
                """A thing.

                Attributes
                ----------
                size : int
                """
                @property
                def size(self): return 1
                @property
                def weight(self): return 2
            def f(): pass
            '''
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(apinames, "PACKAGE", "undocpkg")
    assert undocumented_public_names() == [
        "undocpkg.TOL (constant: add a '#:' comment)",
        "undocpkg.Thing.weight",
        "undocpkg.f",
    ]


def test_objects_of_private_modules_are_documented_where_re_exported(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pkg = tmp_path / "privpkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "_base.py").write_text('__all__ = ["TOL"]\n#: A tolerance.\nTOL = 0.5\n')
    (pkg / "sub" / "_impl.py").write_text(
        '__all__ = ["LIMIT", "Thing"]\n#: A limit.\nLIMIT = 3\n'
        'class Thing:\n    """A thing."""\n    def size(self):\n        """Its size."""\n'
    )
    (pkg / "sub" / "__init__.py").write_text(
        '"""Sub."""\nfrom privpkg.sub._impl import LIMIT, Thing\n__all__ = ["LIMIT", "Thing"]\n'
    )
    (pkg / "mod.py").write_text('"""Mod."""\nfrom privpkg._base import TOL\n__all__ = ["TOL"]\n')
    (pkg / "__init__.py").write_text(
        '"""Pkg."""\nfrom privpkg.mod import TOL\nfrom privpkg.sub import Thing\n'
        '__all__ = ["Thing"]\n'
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(apinames, "PACKAGE", "privpkg")
    assert apinames.public_modules() == ["privpkg", "privpkg.mod", "privpkg.sub"]
    # the nearest public ancestor exporting it (privpkg.sub); privpkg does not export TOL, so
    # its home is the public module importing it from the private one (privpkg.mod)
    assert apinames.canonical_name("privpkg.sub._impl.Thing.size") == "privpkg.sub.Thing.size"
    assert apinames.canonical_name("privpkg.Thing") == "privpkg.sub.Thing"
    assert apinames.canonical_name("privpkg._base.TOL") == "privpkg.mod.TOL"
    assert apinames.module_info("privpkg.sub").local == ["LIMIT", "Thing"]
    assert apinames.module_info("privpkg").reexported == {"Thing": "privpkg.sub.Thing"}
    assert apinames.module_info("privpkg.mod").local == ["TOL"]
    assert apinames.defining_module("privpkg.sub", "LIMIT") == "privpkg.sub._impl"
    assert undocumented_public_names() == []


def test_every_public_module_is_in_an_api_group() -> None:
    ungrouped = [m for m in apinames.public_modules() if apinames.group_of(m) is None]
    assert not ungrouped, f"add patterns for {ungrouped} to GROUPS in docs/_ext/apinames.py"


# -- the builds -------------------------------------------------------------------------------
#
# Three Sphinx builds serve this module: the site, and two small projects that must fail. Each
# runs once per test session in a subprocess. When other tests are selected too, the session's
# collection hook (``tests/conftest.py``) starts all three before the first test runs, so they
# build on the second core while the rest of the suite runs (one job each); run alone, the
# site builds with ``-j auto``. The gallery's executed examples are cached between runs in
# ``docs/auto_examples`` (sphinx-gallery reruns an example whose source changed; ``conf.py``
# reruns them all when the library changed).


@dataclass(frozen=True)
class Build:
    out: Path
    seconds: float
    returncode: int
    log: str


class _Pending:
    """A Sphinx build running in a subprocess (its log in a file, so no pipe can fill up)."""

    def __init__(self, src: Path, out: Path, *extra: str) -> None:
        env = {
            **os.environ,
            "MPLBACKEND": "Agg",
            "OMP_NUM_THREADS": "1",
            "OPENBLAS_NUM_THREADS": "1",
        }
        env.pop("ACTIVECLASS_DOCS_INTERSPHINX", None)  # offline, always
        cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-n", "-q", "-b", "html",
               "-d", str(out / ".doctrees"), *extra, str(src), str(out)]  # fmt: skip
        out.mkdir(parents=True, exist_ok=True)
        self.out = out
        self._log = (out.parent / f"{out.name}.log").open("w+", encoding="utf-8")
        self._start = time.perf_counter()
        self._proc = subprocess.Popen(
            cmd, stdout=self._log, stderr=subprocess.STDOUT, text=True, env=env, cwd=ROOT
        )
        self._build: Build | None = None

    def wait(self) -> Build:
        if self._build is None:
            code = self._proc.wait()
            seconds = time.perf_counter() - self._start
            self._log.seek(0)
            self._build = Build(self.out, seconds, code, self._log.read())
            self._log.close()
        return self._build

    def stop(self) -> None:
        if self._proc.poll() is None:
            self._proc.kill()
        self.wait()


def _sphinx(src: Path, out: Path, *extra: str) -> Build:
    return _Pending(src, out, *extra).wait()


_BUILDS: dict[str, _Pending] = {}
_ROOT: list[Path] = []  # the session's build folder, made on first use


def _root() -> Path:
    if not _ROOT:
        _ROOT.append(Path(tempfile.mkdtemp(prefix="activeclass-docs-")))
    return _ROOT[0]


def _start(name: str, jobs: str = "auto") -> _Pending:
    """Start build ``name`` (``site``, ``bad-page``, ``raising-example``) unless it runs."""
    if name not in _BUILDS:
        root = _root() / name
        if name == "site":
            _BUILDS[name] = _Pending(DOCS, root / "html", "-j", jobs)
        else:
            example = RAISING_EXAMPLE if name == "raising-example" else None
            _BUILDS[name] = _Pending(_small_project(root, gallery=example), root / "html")
    return _BUILDS[name]


def start_builds_in_background() -> None:
    """Start every build now, one job each (called by ``tests/conftest.py`` when other tests
    run alongside this module's, so the builds overlap them)."""
    if MISSING:
        return
    for name in ("site", "bad-page", "raising-example"):
        _start(name, jobs="1")


def stop_builds() -> None:
    """Stop the builds still running and remove their folder (idempotent)."""
    for pending in _BUILDS.values():
        pending.stop()
    _BUILDS.clear()
    if _ROOT:
        shutil.rmtree(_ROOT.pop(), ignore_errors=True)


@pytest.fixture(scope="module")
def builds() -> Iterator[Callable[[str], Build]]:
    """``builds(name)``: the finished build ``name`` (started now if it was not yet)."""
    if MISSING:
        pytest.skip(f"docs extra not installed (missing {', '.join(MISSING)})")
    yield lambda name: _start(name).wait()
    stop_builds()


@pytest.fixture(scope="module")
def site(builds: Callable[[str], Build]) -> Build:
    return builds("site")


@needs_sphinx
def test_site_builds_without_a_warning(site: Build, capsys: pytest.CaptureFixture[str]) -> None:
    with capsys.disabled():
        print(f"\n[docs] site with gallery built in {site.seconds:.1f} s")
    warnings = [ln for ln in site.log.splitlines() if "WARNING" in ln or "ERROR" in ln]
    assert site.returncode == 0 and not warnings, "\n".join(warnings) or site.log[-4000:]
    for page in ["index.html", "api/index.html", "auto_examples/index.html",
                 "guide/paper.html", "guide/formats.html"]:  # fmt: skip
        assert (site.out / page).is_file(), page


@needs_sphinx
def test_every_public_module_has_an_api_page(site: Build) -> None:
    for name in apinames.public_modules():
        page = site.out / "api" / "generated" / f"{name}.html"
        assert page.is_file(), name
        text = page.read_text("utf-8")
        for attr in apinames.module_info(name).local:
            assert f'id="{name}.{attr}"' in text, f"{name}.{attr} has no entry on its page"


@needs_sphinx
def test_gallery_ran_every_example_with_its_figure(site: Build) -> None:
    examples = sorted(p.stem for p in (DOCS / "gallery").glob("plot_*.py"))
    assert len(examples) >= 9
    for stem in examples:
        html = (site.out / "auto_examples" / f"{stem}.html").read_text("utf-8")
        assert re.search(rf'src="[^"]*sphx_glr_{stem}_\d+\.png"', html), f"{stem}: no figure"


@needs_sphinx
def test_readme_numbers_are_copied_into_the_paper_page(site: Build) -> None:
    html = (site.out / "guide" / "paper.html").read_text("utf-8")
    readme = (ROOT / "README.md").read_text("utf-8")
    # a number from each README table the page copies
    for needle in ["+113% at 1 view", "worst ratio 0.955", "+0.047 (0.029) / +0.006 (0.026)"]:
        assert needle in readme and needle in html, needle


BAD_MODULE = '''
"""A module whose docstrings are broken."""


def odd():
    """Summary.

    Frobnicate
    ----------
    not a numpydoc section
    """
'''

BAD_PAGE = """
Bad page
========

Fine text.

See :func:`activeclass.no_such_function`.

.. autofunction:: badmod.odd
"""


def _small_project(tmp_path: Path, *, gallery: str | None) -> Path:
    """A copy of the site's configuration over one page (and optionally one example)."""
    src = tmp_path / "src"
    src.mkdir(parents=True)
    (tmp_path / "badmod.py").write_text(BAD_MODULE)
    conf = f"""
import sys
sys.path.insert(0, {str(tmp_path)!r})
_path = {str(DOCS / "conf.py")!r}
_ns = {{"__file__": _path, "__name__": "site_conf"}}
exec(compile(open(_path).read(), _path, "exec"), _ns)
globals().update({{k: v for k, v in _ns.items() if not k.startswith("__")}})
apipages_generate = False
exclude_patterns = ["gallery"]
"""
    if gallery is None:
        conf += 'extensions = [e for e in extensions if e != "sphinx_gallery.gen_gallery"]\n'
        (src / "index.rst").write_text(BAD_PAGE)
    else:
        (src / "gallery").mkdir()
        (src / "gallery" / "GALLERY_HEADER.rst").write_text("Examples\n========\n")
        (src / "gallery" / "plot_raises.py").write_text(gallery)
        (src / "index.rst").write_text("Home\n====\n\n.. toctree::\n\n   auto_examples/index\n")
    (src / "conf.py").write_text(conf)
    return src


@needs_sphinx
def test_broken_reference_and_docstring_fail_naming_file_and_line(
    builds: Callable[[str], Build],
) -> None:
    build = builds("bad-page")
    assert build.returncode != 0
    root = build.out.parent
    page = root / "src" / "index.rst"
    assert re.search(
        rf"{re.escape(str(page))}:7: WARNING: .*activeclass.no_such_function", build.log
    )
    bad = root / "badmod.py"
    assert re.search(
        rf"{re.escape(str(bad))}:5: WARNING: numpydoc: Unknown section Frobnicate", build.log
    )


RAISING_EXAMPLE = '"""\nRaises\n======\n\nIt raises.\n"""\n\nx = 1\nraise ValueError("boom")\n'


@needs_sphinx
def test_example_that_raises_fails_the_build(builds: Callable[[str], Build]) -> None:
    build = builds("raising-example")
    assert build.returncode != 0
    assert "plot_raises.py" in build.log and "line 9" in build.log and "boom" in build.log


# -- links and images -------------------------------------------------------------------------


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.hrefs: list[str] = []
        self.srcs: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"] or "")
        if tag == "a" and a.get("href"):
            self.hrefs.append(a["href"] or "")
        if tag == "img" and a.get("src"):
            self.srcs.append(a["src"] or "")


def _parse(text: str) -> _Links:
    p = _Links()
    p.feed(text)
    return p


@functools.cache
def _ids(path: Path) -> frozenset[str]:
    return frozenset(_parse(path.read_text("utf-8")).ids)


def broken_internal_links(page: Path, html: str | None = None) -> list[str]:
    """Internal links and image sources of ``page`` whose file or ``#anchor`` is missing."""
    parsed = _parse(html if html is not None else page.read_text("utf-8"))
    bad = []
    for ref in parsed.hrefs + parsed.srcs:
        parts = urlsplit(ref)
        if parts.scheme or parts.netloc or ref.startswith(("mailto:", "javascript:", "data:")):
            continue
        target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
        if target.is_dir():
            target = target / "index.html"
        if not target.is_file():
            bad.append(f"{ref} (no file {target})")
        elif parts.fragment and target.suffix == ".html":
            if unquote(parts.fragment) not in _ids(target):
                bad.append(f"{ref} (no id {parts.fragment!r} in {target.name})")
    return bad


@needs_sphinx
def test_every_internal_link_of_every_page_resolves(site: Build) -> None:
    bad = {}
    for page in sorted(site.out.rglob("*.html")):
        if broken := broken_internal_links(page):
            bad[str(page.relative_to(site.out))] = broken
    assert not bad, bad


def test_the_link_check_can_fail(tmp_path: Path) -> None:
    (tmp_path / "a.html").write_text('<p id="x">x</p>')
    page = tmp_path / "index.html"
    page.write_text('<a href="a.html#x">ok</a><a href="a.html#y">no</a><a href="b.html">no</a>'
                    '<img src="c.png"><a href="https://example.org/">external</a>')  # fmt: skip
    assert [b.split(" ")[0] for b in broken_internal_links(page)] == ["a.html#y", "b.html", "c.png"]


_PROBE = (
    "<script>function count(){var im=Array.from(document.images);"
    "document.body.dataset.imagesTotal=im.length;"
    "document.body.dataset.imagesBroken=im.filter(function(i){"
    "return !(i.complete&&i.naturalWidth>0);}).map(function(i){return i.src;}).join(' ');}"
    "window.addEventListener('load',count);</script>"
)


def _render(page: Path, user_dir: Path) -> str:
    """The DOM of ``page`` after Chromium loaded it (with an image probe)."""
    probe = page.with_name("_probe_" + page.name)
    probe.write_text(page.read_text("utf-8").replace("</body>", _PROBE + "</body>"), "utf-8")
    exe = shutil.which("chromium")
    assert exe is not None
    cmd = [
        exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--disable-dev-shm-usage", f"--user-data-dir={user_dir}", "--virtual-time-budget=5000",
        # no network: every host name fails to resolve and every request misses a proxy
        "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=http://127.0.0.1:9",
        "--dump-dom", probe.as_uri(),
    ]  # fmt: skip
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    finally:
        probe.unlink()
    assert "data-images-total" in proc.stdout, (proc.returncode, proc.stderr[-2000:])
    return proc.stdout


@needs_sphinx
@needs_chromium
@pytest.mark.parametrize("page", ["index.html", "auto_examples/plot_03_compare_policies.html"])
def test_page_renders_in_chromium_with_images_and_links(
    site: Build, page: str, tmp_path: Path
) -> None:
    path = site.out / page
    dom = _render(path, tmp_path / "chrome")
    total = int(re.search(r'data-images-total="(\d+)"', dom).group(1))  # type: ignore[union-attr]
    broken = re.search(r'data-images-broken="([^"]*)"', dom).group(1)  # type: ignore[union-attr]
    assert broken == "", f"images that did not load on {page}: {broken}"
    assert total >= 1  # the index's figure, the example's plot
    # links as rendered (after the theme's scripts ran), resolved against the built files
    assert broken_internal_links(path, dom) == []
    assert len(_parse(dom).hrefs) > 10


class _Text(HTMLParser):
    """The visible text of a page (no script, style, code or pre) and its MathJax output."""

    def __init__(self) -> None:
        super().__init__()
        self.skip = 0
        self.text: list[str] = []
        self.rendered = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag in ("script", "style", "code", "pre", "textarea"):
            self.skip += 1
        if tag == "mjx-container":
            self.rendered += 1

    def handle_endtag(self, tag: str) -> None:
        if tag in ("script", "style", "code", "pre", "textarea"):
            self.skip = max(0, self.skip - 1)

    def handle_data(self, data: str) -> None:
        if not self.skip:
            self.text.append(data)


@needs_sphinx
@needs_chromium
def test_math_renders_offline(site: Build, tmp_path: Path) -> None:
    # MathJax ships inside the site (docs/_ext/offline_math.py): with the network off, every
    # \( ... \) and \[ ... \] of the model page is typeset, none left as raw TeX
    page = site.out / "guide" / "model.html"
    html = page.read_text("utf-8")
    assert "cdn." not in html and "_static/mathjax/tex-chtml.js" in html
    n_math = html.count('class="math notranslate')
    assert n_math >= 5
    parsed = _Text()
    parsed.feed(_render(page, tmp_path / "chrome"))
    visible = "".join(parsed.text)
    assert "\\(" not in visible and "\\[" not in visible, visible[:2000]
    assert parsed.rendered >= n_math
