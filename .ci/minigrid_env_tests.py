"""Run minigrid's own environment tests (tests/test_envs.py of the installed minigrid's source release) on every
gymnasium id robotask registers.

minigrid's release ships test_envs.py without the helper module it imports (tests/utils.py: the environments to
test and an equality check), so this writes that helper, listing robotask's ids, beside the downloaded test file
in a temporary folder, and runs pytest there. Needs the package registry (pip download) and exits with pytest's
code.

    python .ci/minigrid_env_tests.py
"""

from __future__ import annotations

import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import minigrid

HELPER = '''"""The environments minigrid's tests/test_envs.py runs on: robotask's ids (written by robotask's CI)."""
import gymnasium as gym
import numpy as np

import robotask  # noqa: F401 (registers the ids)

all_testing_env_specs = [spec for spec in gym.envs.registry.values() if spec.id.startswith("robotask/")]
assert all_testing_env_specs, "robotask registered no gymnasium id"


def assert_equals(a, b, prefix=None):
    """a and b hold the same data: dicts key by key, sequences item by item, arrays element by element."""
    assert type(a) is type(b), f"{prefix}types differ: {type(a)} and {type(b)}"
    if isinstance(a, dict):
        assert a.keys() == b.keys(), f"{prefix}keys differ: {a.keys()} and {b.keys()}"
        for k in a:
            assert_equals(a[k], b[k], prefix)
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), f"{prefix}lengths differ"
        for x, y in zip(a, b):
            assert_equals(x, y, prefix)
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b, f"{prefix}{a} != {b}"
'''


def main() -> int:
    version = minigrid.__version__
    with tempfile.TemporaryDirectory() as tmp:
        where = Path(tmp)
        subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "download",
                "-q",
                f"minigrid=={version}",
                "--no-deps",
                "--no-binary",
                ":all:",
                "-d",
                str(where),
            ],
            check=True,
        )
        (archive,) = where.glob("minigrid-*.tar.gz")
        with tarfile.open(archive) as tar:
            member = tar.getmember(f"minigrid-{version}/tests/test_envs.py")
            source = tar.extractfile(member)
            assert source is not None
            (where / "tests").mkdir()
            (where / "tests" / "test_envs.py").write_bytes(source.read())
        (where / "tests" / "__init__.py").write_text("")
        (where / "tests" / "utils.py").write_text(HELPER)
        print(f"minigrid {version}'s tests/test_envs.py on robotask's ids", flush=True)
        return subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-c", "/dev/null", "tests/test_envs.py"],
            cwd=where,
            check=False,
        ).returncode


if __name__ == "__main__":
    raise SystemExit(main())
