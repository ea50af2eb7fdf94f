# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The habits of an ament_python package, as tests (ament's test_flake8 / test_pep257 /
test_copyright, with the maintained tools): ruff (pycodestyle, pyflakes, pydocstyle, isort,
bugbear, pyupgrade; configured in ``ruff.toml``), mypy on the ROS-free wings (``mypy.ini``),
and a licence header on every Python file."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
HEADER = ("# Copyright 2026 escvs_ros developers", "# SPDX-License-Identifier: Apache-2.0")
PY_DIRS = ("escvs_ros", "plant_sims", "test", "bench", "scripts", "launch")


def _tool(name: str) -> str:
    exe = Path(sys.executable).with_name(name)
    found = str(exe) if exe.exists() else shutil.which(name)
    if not found:
        pytest.fail(f"{name} is not installed: make setup installs requirements-dev.txt")
    return found


def python_files() -> list[Path]:
    out = [REPO / "setup.py"]
    for d in PY_DIRS:
        out += sorted((REPO / d).rglob("*.py"))
    return out


def test_ruff():
    r = subprocess.run([_tool("ruff"), "check", "--no-cache", "--output-format", "concise", "."],
                       cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_ros_free_wings():
    r = subprocess.run([sys.executable, "-m", "mypy", "--config-file", "mypy.ini"],
                       cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_copyright_header():
    missing = []
    for f in python_files():
        lines = f.read_text().splitlines()
        start = 1 if lines and lines[0].startswith("#!") else 0
        if tuple(lines[start:start + 2]) != HEADER:
            missing.append(str(f.relative_to(REPO)))
    assert not missing, "files without the licence header:\n" + "\n".join(missing)
