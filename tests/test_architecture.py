"""The package's shape: no import cycle among its modules, and no file over the length limit
without a stated reason.

Both checks read the source (``ast``), import nothing, and take well under a second.
"""

from __future__ import annotations

import ast
import textwrap
from collections.abc import Iterator, Mapping
from pathlib import Path

import activeclass

PACKAGE_DIR = Path(activeclass.__file__).resolve().parent

# -- import cycles ------------------------------------------------------------------------------


def module_files(package_dir: Path) -> dict[str, Path]:
    """Dotted module name -> source file, for every ``.py`` file under ``package_dir``."""
    out: dict[str, Path] = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = list(path.relative_to(package_dir.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _named(node: ast.Import | ast.ImportFrom, module: str, is_package: bool) -> Iterator[str]:
    """The dotted names an import statement loads: ``import a.b`` gives ``a.b``; ``from a
    import b`` gives ``a.b`` (a submodule or a name of ``a``); relative imports made absolute."""
    if isinstance(node, ast.Import):
        yield from (alias.name for alias in node.names)
        return
    base = node.module or ""
    if node.level:
        parts = module.split(".")
        if not is_package:
            parts.pop()
        parts = parts[: len(parts) - (node.level - 1)]
        base = ".".join([*parts, base] if base else parts)
    for alias in node.names:
        yield f"{base}.{alias.name}"


def import_graph(package_dir: Path) -> dict[str, set[str]]:
    """Module -> the package's modules it imports.

    Every import statement counts, wherever it is: at module level, inside a function (a
    deferred import still makes the two modules depend on each other) and under
    ``TYPE_CHECKING``. A name resolves to the longest module prefix (``from a import f``:
    ``a``; ``from a import b`` with a module ``a.b``: ``a.b``). The implicit import of a
    module's parent packages does not count: a package ``__init__`` importing its own
    submodules is not a cycle.
    """
    files = module_files(package_dir)
    graph: dict[str, set[str]] = {name: set() for name in files}
    for name, path in files.items():
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text("utf-8"), str(path))):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for target in _named(node, name, is_package):
                while target not in files and "." in target:
                    target = target.rpartition(".")[0]
                if target in files and target != name:
                    graph[name].add(target)
    return graph


def import_cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted,
    plus modules importing themselves."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph[v]:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(cycles)


def test_no_import_cycle_among_the_package_modules() -> None:
    cycles = import_cycles(import_graph(PACKAGE_DIR))
    assert not cycles, "import cycles (move the shared piece below both modules):\n" + "\n".join(
        " <-> ".join(c) for c in cycles
    )


def _write(root: Path, files: Mapping[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))


def test_the_cycle_check_finds_deferred_type_only_and_relative_cycles(tmp_path: Path) -> None:
    pkg = tmp_path / "cyc"
    _write(
        pkg,
        {
            "__init__.py": "from cyc import a, sub\n",  # a package importing its own parts
            "a.py": "def f():\n    from cyc.b import g\n",  # deferred
            "b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import cyc.a\n",
            "c.py": "from cyc import a\n",  # imports a, nothing imports c: no cycle
            "sub/__init__.py": "",
            "sub/x.py": "from . import y\n",  # relative
            "sub/y.py": "from .x import thing\n",
            "sub/z.py": "from cyc.sub import x\nfrom cyc import c\n",
        },
    )
    graph = import_graph(pkg)
    assert graph["cyc.c"] == {"cyc.a"}
    assert graph["cyc.sub.z"] == {"cyc.sub.x", "cyc.c"}
    assert graph["cyc"] == {"cyc.a", "cyc.sub"}
    assert import_cycles(graph) == [["cyc.a", "cyc.b"], ["cyc.sub.x", "cyc.sub.y"]]


# -- file length ---------------------------------------------------------------------------------

#: Lines above which a source file needs a stated reason to stay whole.
MAX_FILE_LINES = 700

#: Files over :data:`MAX_FILE_LINES`, each with why it stays one file. An entry for a file that
#: is no longer over the limit fails the test too, so the list cannot go stale.
LONG_FILES: dict[str, str] = {
    "io.py": "one file format (version 1 of the problem file): reader, writer, schema and "
    "the `example:NAME` lookup change together",
    "models/feature.py": "FeatureModel and MonteCarloGain, its Monte Carlo information gain: "
    "the exact and sampled paths share the joint-outcome cache and are tested against each "
    "other",
    "bench/fuzz.py": "one generator per input category, all feeding one classifier of "
    "outcomes; a script, not imported by the library",
    "experiments/sonar/simulator.py": "the forward-looking sonar's physics (rays, hits, "
    "shading, beam pattern, speckle): one rendering pipeline vectorized end to end",
    "cli/app.py": "the core commands' parsers and handlers, kept in one module that imports "
    "nothing heavy at start-up (plan and validate start in under 0.3 s: the startup_plan bench "
    "row); each handler is split into pure pieces",
}


def long_files(package_dir: Path, limit: int) -> dict[str, int]:
    """``{path relative to the package: line count}`` for source files over ``limit`` lines."""
    out = {}
    for path in sorted(package_dir.rglob("*.py")):
        n = len(path.read_text("utf-8").splitlines())
        if n > limit:
            out[path.relative_to(package_dir).as_posix()] = n
    return out


def test_no_file_over_the_limit_without_a_stated_reason() -> None:
    found = long_files(PACKAGE_DIR, MAX_FILE_LINES)
    unlisted = {f: n for f, n in found.items() if f not in LONG_FILES}
    stale = sorted(set(LONG_FILES) - set(found))
    assert not unlisted, (
        f"files over {MAX_FILE_LINES} lines: {unlisted}; split them by concern or add them to "
        "LONG_FILES with the reason they stay whole"
    )
    assert not stale, f"LONG_FILES entries no longer over {MAX_FILE_LINES} lines: {stale}"


def test_the_length_check_counts_lines(tmp_path: Path) -> None:
    _write(tmp_path / "p", {"short.py": "x = 1\n" * 3, "sub/long.py": "x = 1\n" * 4})
    assert long_files(tmp_path / "p", 3) == {"sub/long.py": 4}
