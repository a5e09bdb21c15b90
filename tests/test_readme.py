"""The README's promises: a two-command Quick start that CI runs, and a CLI reference that matches the app."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_quick_start_is_two_commands_and_ci_runs_the_second():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Quick start\s+```bash\n(.*?)```", text, re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip()]
    assert len(commands) == 2
    assert "minefinder demo" in commands[0]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert commands[1] in ci.splitlines()


def test_cli_reference_is_current():
    res = subprocess.run([sys.executable, str(ROOT / "docs" / "update_cli_reference.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_module_tree_is_current():
    res = subprocess.run([sys.executable, str(ROOT / "docs" / "update_architecture.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_warning_code_table_is_current():
    res = subprocess.run([sys.executable, str(ROOT / "docs" / "update_warning_codes.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
