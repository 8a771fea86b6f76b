"""The installed package is the tree: a wheel built from it holds every module and every shipped artifact."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOT_INSTALLED = {"tests", "bench", ".venv", "build", "dist", ".git", ".ci"}


def _tree_files() -> set[str]:
    """Every file the installed package must hold, as its path inside the wheel."""
    wanted = set()
    for path in ROOT.rglob("*"):
        rel = path.relative_to(ROOT)
        if not path.is_file() or rel.parts[0] in NOT_INSTALLED or "__pycache__" in rel.parts:
            continue
        if rel.parts[0].endswith(".egg-info"):
            continue
        if path.suffix == ".py" or rel.parts[0] == "models":
            wanted.add("robotask/" + rel.as_posix())
    return wanted


def test_wheel_holds_every_module_and_artifact(tmp_path):
    # built from a copy, so that no earlier build folder of the checkout can lend the wheel a file
    source = tmp_path / "src"
    shutil.copytree(
        ROOT,
        source,
        ignore=shutil.ignore_patterns(".venv", ".git", "runs", "build", "dist", "*.egg-info", "__pycache__"),
    )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            str(source),
            "-w",
            str(tmp_path),
        ],
        check=True,
        capture_output=True,
        cwd=tmp_path,
    )
    (wheel,) = tmp_path.glob("robotask-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    wanted = _tree_files()
    assert any(n.startswith("robotask/core/values/nets/") for n in wanted)
    assert wanted - names == set()
    # no module outside the package and nothing from the tests or benchmarks
    assert {n.split("/")[0] for n in names} == {
        "robotask",
        wheel.name.split("-")[0] + "-" + wheel.name.split("-")[1] + ".dist-info",
    }


def _fresh(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT.parent, timeout=60)


def test_import_robotask_registers_ids_without_torch_in_either_order():
    for first, second in (("robotask", "gymnasium"), ("gymnasium", "robotask")):
        done = _fresh(
            f"import sys, {first}, {second}\n"
            "assert 'torch' not in sys.modules and 'minigrid' not in sys.modules\n"
            "assert 'robotask/Pickup2-v0' in gymnasium.registry and 'robotask/Pickup3-16x16-v0' in gymnasium.registry\n"
            "env = gymnasium.make('robotask/Pickup2-v0'); env.reset(seed=0)\n"
            "assert 'torch' not in sys.modules\n"
        )
        assert done.returncode == 0, done.stderr


def test_the_build_script_in_the_package_does_nothing_when_imported():
    done = _fresh("import sys, robotask.setup; assert 'setuptools' not in sys.modules")
    assert done.returncode == 0, done.stderr


def test_import_robotask_alone_imports_no_gymnasium():
    done = _fresh("import sys, robotask; assert 'gymnasium' not in sys.modules and 'torch' not in sys.modules")
    assert done.returncode == 0, done.stderr


def test_help_scene_and_profile_import_no_torch(tmp_path):
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from robotask.cli.app import app\n"
        f"for args in (['--help'], ['scene', '--seed', '3', '--plain'], ['profile', 'list', '--profiles-dir', "
        f"{str(tmp_path)!r}], ['profile', 'set', '--user', 'ann', '--risk', '0.02', '--create', '--profiles-dir', "
        f"{str(tmp_path)!r}],"
        f" ['profile', 'show', '--user', 'ann', '--profiles-dir', {str(tmp_path)!r}], ['train', 'values', '--help']):\n"
        "    result = CliRunner().invoke(app, args)\n"
        "    assert result.exit_code == 0, (args, result.output)\n"
        "    assert 'torch' not in sys.modules, args\n"
    )
    done = _fresh(code)
    assert done.returncode == 0, done.stderr
