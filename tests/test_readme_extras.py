"""The README's install extras cover what each code block needs.

Every ``##`` section with code blocks has a row in the README's extras table (linked by its
anchor); each block may need only the extras of that row, or extras it installs itself
(``pip install -e '.[x]'``), closed over the extras that include others (``experiments`` =
``plot,vision,learn,parquet``). What a block needs is read off it: the packages it imports and
the commands it runs.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()

#: (pattern in a code block, extra it needs); patterns on the code itself, not its comments.
NEEDS: list[tuple[str, str]] = [
    (r"\bimport gymnasium\b|\bactiveclass\.envs\b", "gym"),
    (r"\bsklearn\b|\bGaussianProcess\b", "learn"),
    (r"\bmatplotlib\b|\bsweep plot\b|\btheory figures\b|train_tabular_agent", "plot"),
    (r"\bcv2\b|\bskimage\b", "vision"),
    (r"\bimport (dask|distributed)\b|--dask\b|--scheduler\b|\bdask (scheduler|worker)\b", "dask"),
    (r"\bstable_baselines3\b|\bsb3_contrib\b|train_maskable_ppo", "rl"),
    (r"\.parquet\b|\bpyarrow\b", "parquet"),
    (r"\bactiveclass (reproduce|benchmark|dataset)\b", "experiments"),
    (r"\bpython -m pytest\b", "test"),
    (r"\bpomdp_py\b", "bench"),
]


def _extras() -> dict[str, set[str]]:
    """Each extra with every extra it includes (itself too)."""
    table = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]

    def close(name: str) -> set[str]:
        out = {name}
        for req in table[name]:
            m = re.fullmatch(r"activeclass\[([\w,-]+)\]", req.replace(" ", ""))
            if m:
                for sub in m.group(1).split(","):
                    out |= close(sub)
        return out

    return {name: close(name) for name in table}


def _slug(heading: str) -> str:
    # GitHub's anchors: lower case, punctuation dropped, spaces to hyphens
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _sections() -> list[tuple[str, str]]:
    parts = re.split(r"^## (.+)$", README, flags=re.M)
    return [("", parts[0]), *zip(parts[1::2], parts[2::2], strict=True)]


def _blocks(text: str) -> list[str]:
    return [
        code
        for lang, code in re.findall(r"```(\w*)\n(.*?)```", text, flags=re.S)
        if lang in ("python", "bash", "sh", "")
    ]


def _strip_comments(code: str) -> str:
    return "\n".join(line.split("#", 1)[0] for line in code.splitlines())


def _named_extras(text: str, known: set[str]) -> set[str]:
    found: set[str] = set()
    for group in re.findall(r"(?:\.|activeclass)\[([\w,-]+)\]", text):
        found |= set(group.split(","))
    return found & known


def _table() -> dict[str, set[str]]:
    extras = set(_extras())
    rows: dict[str, set[str]] = {}
    for line in README.splitlines():
        anchors = re.findall(r"\]\(#([\w-]+)\)", line)
        if line.startswith("|") and anchors:
            cells = line.split("|")
            named = set(re.findall(r"`([\w-]+)`", "|".join(cells[2:]))) & extras
            for a in anchors:
                rows[a] = named
    return rows


def _needs(code: str) -> set[str]:
    code = _strip_comments(code)
    return {extra for pat, extra in NEEDS if re.search(pat, code)}


def test_the_table_links_every_section_with_code():
    rows = _table()
    headings = {_slug(h) for h, _ in _sections() if h}
    assert set(rows) <= headings, f"rows link no section: {set(rows) - headings}"
    missing = [h for h, body in _sections() if h and _blocks(body) and _slug(h) not in rows]
    assert not missing, f"sections with code blocks but no row in the extras table: {missing}"


@pytest.mark.parametrize("heading", [h for h, body in _sections() if _blocks(body)])
def test_each_code_block_needs_only_the_extras_its_section_names(heading):
    closure = _extras()
    body = dict(_sections())[heading]
    allowed_names = _table().get(_slug(heading), set()) if heading else set()
    for code in _blocks(body):
        names = allowed_names | _named_extras(code, set(closure))
        allowed = set().union(*(closure[n] for n in names)) if names else set()
        missing = _needs(code) - allowed
        assert not missing, f"{heading or 'intro'}: block needs {missing}:\n{code}"


def test_the_detectors_see_what_they_should():
    # the checker itself: a block that imports gymnasium needs gym, a comment does not count
    assert _needs("import gymnasium as gym\n") == {"gym"}
    assert _needs("activeclass sweep plot --store s  # or .parquet\n") == {"plot"}
    assert _named_extras("pip install -e '.[gym,plot]'", {"gym", "plot", "rl"}) == {"gym", "plot"}
    assert _extras()["experiments"] >= {"plot", "vision", "learn", "parquet"}
