"""Sphinx extension: the API reference generated from the package's ``__all__`` lists.

At ``builder-inited`` it walks every public module of ``activeclass`` (no path component
starting with ``_``), places it in one of the reader-facing groups below by the first pattern
that matches its name, and writes ``api/<group>.rst`` plus one page per module under
``api/generated/``. A module page documents the names of its ``__all__`` that it defines itself
(``automodule`` with an explicit ``:members:`` list) and lists the names it re-exports from
elsewhere with a link to where they are documented, so every object has exactly one entry and
nothing is listed by hand. An object defined in a private module (``activeclass.utils._checks``,
``activeclass._ties``) is documented under the public module that re-exports it
(:func:`apinames.canonical_name`), so ``activeclass.utils.check_policy`` has its entry on the
``activeclass.utils`` page and references to either name resolve to it. A public module that no group claims is a build warning (with
``-W``, an error): add a pattern to :data:`GROUPS`.

It also resolves references to re-exported names (``activeclass.Problem``,
``activeclass.models.FeatureModel``) and short names used in a module's docstrings
(``:func:`evaluate``` from ``activeclass.simulation``) to the one documented object, renders
the JSON Schemas shipped in ``activeclass/schemas`` (``.. activeclass-schemas::``) or held in a
Python constant (``.. activeclass-json:: module.NAME``), and copies Markdown tables out of
README.md (``.. readme-table:: heading``) so reproduced numbers live in one place.
"""

from __future__ import annotations

import importlib
import inspect
import json
import re
import warnings
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

from apinames import (
    GROUPS,
    PACKAGE,
    ModuleInfo,
    canonical_name,
    defining_module,
    group_of,
    lookup,
    module_info,
    public_modules,
)
from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.pycode import ModuleAnalyzer
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

LOG = logging.getLogger(__name__)

# -- writing the pages --------------------------------------------------------------------


def _title(text: str, char: str) -> list[str]:
    return [text, char * len(text), ""]


def _summary_table(modname: str, names: list[str]) -> list[str]:
    # Relative entries under the module that defines them, so short references in their
    # summary lines resolve as they do on the object's own entry.
    return [
        f".. currentmodule:: {modname}",
        "",
        ".. autosummary::",
        "   :nosignatures:",
        "",
        *(f"   {n}" for n in names),
        "",
    ]


def module_page(info: ModuleInfo) -> str:
    """The reST of one module's page."""
    lines = [*_title(info.name, "="), f".. automodule:: {info.name}", ""]
    if info.local:
        lines += [".. rubric:: Defined here", "", *_summary_table(info.name, info.local)]
    if info.reexported:
        lines += [
            ".. rubric:: Re-exported here",
            "",
            f"Importable from ``{info.name}``; documented where they are defined.",
            "",
        ]
        by_home: dict[str, list[str]] = {}
        for canon in info.reexported.values():
            home, _, short = canon.rpartition(".")
            by_home.setdefault(home, []).append(short)
        for home, shorts in by_home.items():
            lines += _summary_table(home, shorts)
    if info.local:
        lines += [".. rubric:: Reference", "", f".. currentmodule:: {info.name}", ""]
    for n in info.local:
        kind = _kind(info.name, n)
        lines.append(f".. auto{kind}:: {n}")
        if kind in ("class", "exception"):
            lines += ["   :members:", "   :show-inheritance:"]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _kind(modname: str, attr: str) -> str:
    obj = getattr(importlib.import_module(modname), attr)
    if inspect.isclass(obj):
        return "exception" if issubclass(obj, BaseException) else "class"
    if inspect.isroutine(obj):
        return "function"
    return "data"


def group_page(slug: str, title: str, intro: str, modules: list[str]) -> str:
    lines = [*_title(title, "="), intro, ""]
    lines += [".. toctree::", "   :maxdepth: 1", ""]
    lines += [f"   generated/{m}" for m in modules]
    return "\n".join(lines) + "\n"


def _write_if_changed(path: Path, text: str) -> None:
    # Unchanged files keep their mtime so Sphinx does not re-read them on the next build.
    if not path.exists() or path.read_text("utf-8") != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, "utf-8")


def generate(app: Sphinx) -> None:
    """Write ``api/index.rst``, the group pages and one page per public module."""
    if not app.config.apipages_generate:
        return
    out = Path(app.srcdir) / "api"
    by_group: dict[str, list[str]] = {slug: [] for slug, *_ in GROUPS}
    infos: dict[str, ModuleInfo] = {}
    for name in public_modules():
        slug = group_of(name)
        if slug is None:
            LOG.warning(
                "public module %s is in no API group: add a pattern to GROUPS in %s",
                name,
                __file__,
                type="apipages",
            )
            continue
        infos[name] = module_info(name)
        by_group[slug].append(name)
    app.env.apipages_reexports = {  # type: ignore[attr-defined]
        f"{m}.{n}": canon for m, info in infos.items() for n, canon in info.reexported.items()
    }
    keep = set()
    for name, info in infos.items():
        path = out / "generated" / f"{name}.rst"
        _write_if_changed(path, module_page(info))
        keep.add(path.name)
    for stale in (out / "generated").glob("*.rst"):
        if stale.name not in keep:
            stale.unlink()
    toc = []
    for slug, title, intro, _patterns in GROUPS:
        if by_group[slug]:
            _write_if_changed(out / f"{slug}.rst", group_page(slug, title, intro, by_group[slug]))
            toc.append(slug)
        elif (out / f"{slug}.rst").exists():
            (out / f"{slug}.rst").unlink()
    index = [
        *_title("API reference", "="),
        "Generated from the docstrings of every public module: each module's ``__all__`` "
        "decides what is listed, and each object is documented once, in the module that "
        "defines it. Grouped as a reader looks for things:",
        "",
        ".. toctree::",
        "   :maxdepth: 2",
        "",
    ]
    index += [f"   {slug}" for slug in toc]
    _write_if_changed(out / "index.rst", "\n".join(index) + "\n")


# -- resolving references to re-exported and short names ----------------------------------


def _candidates(target: str, modname: str | None, clsname: str | None) -> list[str]:
    target = target.lstrip(".~")
    out = [target]
    if modname:
        parts = modname.split(".")
        for i in range(len(parts), 0, -1):
            prefix = ".".join(parts[:i])
            if clsname:
                out.append(f"{prefix}.{clsname}.{target}")
            out.append(f"{prefix}.{target}")
    return out


def _documented_owner(domain: Any, canon: str) -> str | None:
    """The documented class of ``pkg.mod.Class.attr`` when ``attr`` is one of its fields."""
    owner, _, attr = canon.rpartition(".")
    entry = domain.objects.get(owner)
    if entry is None or entry.objtype not in ("class", "exception"):
        return None
    found = lookup(owner)
    cls = found[1] if found else None
    fields = set(getattr(cls, "__dataclass_fields__", {})) | set(
        getattr(cls, "__annotations__", {})
    )
    return owner if attr in fields or hasattr(cls, attr) else None


def resolve_missing(app: Sphinx, env: Any, node: Any, contnode: Any) -> Any:
    """Resolve a Python reference that names a re-export, a name of an enclosing package,
    a member of a class in the same module, or a class field (linked to its class)."""
    if node.get("refdomain") != "py":
        return None
    domain = env.get_domain("py")
    reexports = getattr(env, "apipages_reexports", {})
    target = node["reftarget"].lstrip(".~")
    modname, clsname = node.get("py:module"), node.get("py:class")
    hit = None
    for cand in _candidates(target, modname, clsname):
        canon = reexports.get(cand) or canonical_name(cand)
        if canon in domain.objects:
            hit = canon
            break
        hit = _documented_owner(domain, canon)
        if hit:
            break
    if hit is None and modname and target.isidentifier():
        # ``:meth:`reset``` in a module docstring: the one member of that name in the module
        ends = [
            k for k in domain.objects if k.startswith(modname + ".") and k.endswith("." + target)
        ]
        hit = ends[0] if len(ends) == 1 else None
    if hit is None:
        return None
    return domain.resolve_xref(env, node["refdoc"], app.builder, "obj", hit, node, contnode)


def adopted_constant_doc(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """The ``#:`` comment of a constant documented under the public module that re-exports it
    from a private one (``activeclass.utils.MODEL_CHECKS``): autodoc reads comments from the
    module it documents, so take it from the module that defines the constant."""
    if what != "data":
        return
    modname, _, attr = name.rpartition(".")
    origin = defining_module(modname, attr)
    if origin == modname:
        return
    comment = ModuleAnalyzer.for_module(origin).find_attr_docs().get(("", attr))
    if comment:
        lines[:] = list(comment)


# -- directives ---------------------------------------------------------------------------


def _json_block(obj: Any) -> list[str]:
    text = json.dumps(obj, indent=2, ensure_ascii=False)
    return [".. code-block:: json", ""] + ["   " + line for line in text.splitlines()] + [""]


class SchemasDirective(SphinxDirective):
    """Render every JSON Schema shipped in ``activeclass/schemas`` (title, description, body)."""

    def run(self) -> list[nodes.Node]:
        lines: list[str] = []
        folder = resources.files(PACKAGE) / "schemas"
        for entry in sorted(folder.iterdir(), key=lambda p: p.name):
            if not entry.name.endswith(".json"):
                continue
            schema = json.loads(entry.read_text("utf-8"))
            lines += [f".. rubric:: ``{entry.name}``", ""]
            lines += _json_block(schema)
        return self._parse(lines)

    def _parse(self, lines: list[str]) -> list[nodes.Node]:
        container = nodes.container()
        self.state.nested_parse(StringList(lines, source="activeclass-schemas"), 0, container)
        return container.children


class JsonDirective(SchemasDirective):
    """Render the JSON value of a Python constant, ``.. activeclass-json:: module.NAME``."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        modname, _, attr = self.arguments[0].rpartition(".")
        value = getattr(importlib.import_module(modname), attr)
        return self._parse(_json_block(value))


_TABLE_ROW = re.compile(r"^\|(.*)\|\s*$")


def _md_inline(text: str) -> str:
    # Markdown code spans and bold to reST; outside code spans a "|" would open a reST
    # substitution reference (``|z|``), so it is escaped.
    text = text.replace("\\|", "|")
    parts = re.split(r"(`[^`]+`)", text)
    for i in range(0, len(parts), 2):
        parts[i] = parts[i].replace("|", "\\|")
    text = "".join(parts)
    text = re.sub(r"\*\*(.+?)\*\*", r"**\1**", text)
    return re.sub(r"`([^`]+)`", r"``\1``", text)


class _ReadmeDirective(SchemasDirective):
    """Base of the directives that copy from README.md: the text under one heading."""

    required_arguments = 1
    final_argument_whitespace = True

    def section(self) -> str:
        readme = Path(self.env.srcdir).parent / "README.md"
        self.env.note_dependency(str(readme))
        heading = self.arguments[0].strip()
        # fenced code blocks out first: their "# comments" are not headings
        text = re.sub(r"^```.*?^```$", "", readme.read_text("utf-8"), flags=re.M | re.S)
        parts = re.split(r"^#+ (.*)$", text, flags=re.M)
        for title, body in zip(parts[1::2], parts[2::2], strict=True):
            if title.strip() == heading:
                return body
        raise self.error(f"README.md has no heading {heading!r}")


class ReadmeTableDirective(_ReadmeDirective):
    """Copy the ``n``-th Markdown table under a README heading as a reST list-table.

    ``.. readme-table:: heading text`` with option ``:index: n`` (default 0).
    """

    option_spec: ClassVar[dict[str, Any]] = {"index": directives.nonnegative_int}

    def run(self) -> list[nodes.Node]:
        tables: list[list[list[str]]] = []
        current: list[list[str]] = []
        for ln in [*self.section().splitlines(), ""]:
            m = _TABLE_ROW.match(ln)
            if m:
                cells = [c.strip() for c in re.split(r"(?<!\\)\|", m.group(1))]
                if not all(set(c) <= set("-: ") for c in cells):
                    current.append(cells)
            elif current:
                tables.append(current)
                current = []
        index = self.options.get("index", 0)
        if index >= len(tables):
            raise self.error(f"README.md section {self.arguments[0]!r} has {len(tables)} table(s)")
        out = [".. list-table::", "   :header-rows: 1", ""]
        for row in tables[index]:
            for j, cell in enumerate(row):
                out.append(("   * - " if j == 0 else "     - ") + (_md_inline(cell) or " "))
        return self._parse([*out, ""])


class ReadmeParagraphDirective(_ReadmeDirective):
    """Copy the README paragraph under a heading that starts with ``:startswith:``."""

    option_spec: ClassVar[dict[str, Any]] = {"startswith": directives.unchanged_required}

    def run(self) -> list[nodes.Node]:
        prefix = self.options["startswith"]
        for para in re.split(r"\n\s*\n", self.section()):
            if para.strip().startswith(prefix):
                return self._parse([_md_inline(" ".join(para.split())), ""])
        raise self.error(f"README.md has no paragraph {prefix!r} under {self.arguments[0]!r}")


def _docstring_line(message: Any) -> str | None:
    """``file:line`` of the object named in numpydoc's "... the docstring of NAME in FILE."."""
    m = re.search(r"docstring of (\S+) in (\S+?)\.?$", str(message))
    if m is None:
        return None
    name, path = m.group(1).rpartition(".")[2], Path(m.group(2))
    try:
        lines = path.read_text("utf-8").splitlines()
    except OSError:
        return str(path)
    pattern = re.compile(rf"^\s*(async\s+def|def|class)\s+{re.escape(name)}\b")
    hits = [i for i, ln in enumerate(lines, 1) if pattern.match(ln)]
    return f"{path}:{hits[0]}" if hits else str(path)


def _numpydoc_warnings_as_sphinx_warnings() -> None:
    """numpydoc reports a docstring it cannot parse with ``warnings.warn``: make each one a
    Sphinx warning (so ``-W`` fails the build) instead of a line once per process."""
    previous = warnings.showwarning
    seen: set[str] = set()  # numpydoc parses a docstring more than once

    def show(message: Any, category: Any, filename: str, lineno: int, *args: Any) -> None:
        if "numpydoc" in filename:
            if str(message) in seen:
                return
            seen.add(str(message))
            LOG.warning("numpydoc: %s", message, type="numpydoc", location=_docstring_line(message))
        else:
            previous(message, category, filename, lineno, *args)

    warnings.filterwarnings("always", category=UserWarning, module=r"numpydoc(\..*)?")
    warnings.showwarning = show


def setup(app: Sphinx) -> dict[str, Any]:
    _numpydoc_warnings_as_sphinx_warnings()
    app.add_config_value("apipages_generate", True, "env", bool)
    app.connect("builder-inited", generate)
    app.connect("missing-reference", resolve_missing)
    app.connect("autodoc-process-docstring", adopted_constant_doc)
    app.add_directive("activeclass-schemas", SchemasDirective)
    app.add_directive("activeclass-json", JsonDirective)
    app.add_directive("readme-table", ReadmeTableDirective)
    app.add_directive("readme-paragraph", ReadmeParagraphDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
