"""The tools that check the code pass on the tree: ruff (lint and format) and mypy (strict on core/), as
pyproject.toml configures them."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600)


@pytest.mark.skipif(
    shutil.which("ruff") is None and not (Path(sys.executable).parent / "ruff").exists(),
    reason="ruff is installed by the test extra",
)
@pytest.mark.parametrize("args", [("check", "."), ("format", "--check", ".")])
def test_ruff_passes(args):
    ruff = shutil.which("ruff") or str(Path(sys.executable).parent / "ruff")
    out = _run(ruff, *args)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.skipif(
    shutil.which("mypy") is None and not (Path(sys.executable).parent / "mypy").exists(),
    reason="mypy is installed by the test extra",
)
def test_mypy_passes_on_core(tmp_path):
    """The framework type-checks under mypy's strict mode as pyproject.toml configures it (the package is read as
    ``robotask`` through a link)."""
    mypy = shutil.which("mypy") or str(Path(sys.executable).parent / "mypy")
    (tmp_path / "robotask").symlink_to(ROOT, target_is_directory=True)
    out = subprocess.run(
        [
            mypy,
            "-p",
            "robotask.core",
            "--config-file",
            str(ROOT / "pyproject.toml"),
            "--cache-dir",
            str(tmp_path / ".mypy_cache"),
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert out.returncode == 0, out.stdout + out.stderr
