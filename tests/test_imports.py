"""Imports are at the top of their modules, but for the few deferred ones that docs/imports.md lists with the time
each saves."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
MOST_DEFERRED = 30


def _bench() -> ModuleType:
    spec = importlib.util.spec_from_file_location("deferred_imports", ROOT / "bench" / "deferred_imports.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_every_deferred_import_is_in_the_table_and_no_more():
    bench = _bench()
    in_code = [(d.path, d.function, d.module) for d in bench.deferrals()]
    in_table = bench.rows_of_page(bench.PAGE.read_text())
    assert sorted(in_code) == sorted(in_table), "regenerate docs/imports.md: python bench/deferred_imports.py --write"
    assert len(in_code) <= MOST_DEFERRED


def test_every_deferral_says_why():
    bench = _bench()
    assert all(bench.WHY.get(d.module) for d in bench.deferrals())


def test_the_scan_finds_an_import_inside_a_function(tmp_path):
    (tmp_path / "cli").mkdir()
    (tmp_path / "cli" / "x.py").write_text("import os\n\n\ndef f():\n    import json\n    from os import path\n")
    found = _bench().deferrals(tmp_path)
    assert [(d.path, d.function, d.module) for d in found] == [("cli/x.py", "f", "json"), ("cli/x.py", "f", "os")]


def _loaded_by(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", f"{code}; import sys; print('\\n'.join(sys.modules))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(out.stdout.split())


def test_the_start_up_paths_stay_light():
    """What the deferrals are for: a command's module (what its --help reads) imports no minigrid, torch or numpy;
    translate's path no minigrid and no torch."""
    for command in ("say", "chat", "eval", "babyai", "scene", "train", "profile"):
        loaded = _loaded_by(f"import robotask.cli.{command}")
        assert not {"minigrid", "torch", "matplotlib"} & loaded, command
        assert command == "scene" or "numpy" not in loaded, command  # a scene's random numbers are numpy's
    loaded = _loaded_by("import robotask.cli.translate, robotask.cli.models")
    assert not {"minigrid", "torch"} & loaded
