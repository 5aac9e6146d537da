"""The command line: "did you mean" for mistyped command names, and a --help that loads nothing."""

from __future__ import annotations

import subprocess
import sys

import pytest

from activeclass.cli import main


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["evalute"], "invalid choice: 'evalute'; did you mean 'evaluate'?"),
        (["valdate", "x"], "invalid choice: 'valdate'; did you mean 'validate'?"),
        (["reproduce", "polyhedr"], "invalid choice: 'polyhedr'; did you mean 'polyhedra'?"),
        (["evaluate", "p", "--out", "o", "--error", "sdd"], "did you mean 'sd'?"),
    ],
)
def test_a_mistyped_command_gets_the_closest_one(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_a_command_like_nothing_gets_the_list(capsys):
    assert main(["zzzzzz"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'zzzzzz'" in err and "did you mean" not in err


def test_a_mistyped_policy_on_the_command_line(capsys, tmp_path):
    argv = ["evaluate", "example:mine-or-rock", "--policies", "ig-adaptve", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "(did you mean 'ig-adaptive'?)" in capsys.readouterr().err


def test_help_imports_no_numerical_library():
    # what keeps `activeclass --help` fast (timed by the bench row `startup`, not here)
    code = (
        "import sys\n"
        "from activeclass.cli import main\n"
        "try:\n"
        "    main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = {'numpy', 'scipy', 'pandas', 'yaml', 'jsonschema', 'matplotlib'}\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & heavy))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip().splitlines()[-1] == "[]"
