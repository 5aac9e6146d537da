"""End to end: the demo through ``python -m activeclass`` and through the console script."""

from __future__ import annotations

import importlib.metadata
import shutil
import subprocess
import sys
from pathlib import Path

import pytest


def _check_demo(proc: subprocess.CompletedProcess[str]) -> None:
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "true hypothesis:" in out
    assert "step 1: view" in out and "step 2: view" in out
    assert "decision:" in out
    assert "Traceback" not in proc.stderr


def test_python_m_activeclass_demo() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "activeclass", "demo"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    _check_demo(proc)


def test_console_script_demo() -> None:
    try:
        importlib.metadata.distribution("activeclass")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("activeclass is not installed (pip install -e .), so there is no script")
    script = shutil.which("activeclass", path=str(Path(sys.executable).parent)) or shutil.which(
        "activeclass"
    )
    assert script is not None, "activeclass is installed but its console script is not on PATH"
    proc = subprocess.run(
        [script, "demo", "--max-views", "3", "--seed", "1"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    _check_demo(proc)
    assert "step 3: view" in proc.stdout


def test_demo_is_deterministic_per_seed(capsys: pytest.CaptureFixture[str]) -> None:
    from activeclass.cli import main

    outs = []
    for seed in (3, 3):
        assert main(["demo", "--seed", str(seed)]) == 0
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1]
    assert "true hypothesis:" in outs[0]
