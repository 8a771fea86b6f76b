import compileall
import os
import signal
import tempfile
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
# the tiles minigrid draws are kept in a folder of the test session's own, not the user's cache
os.environ.setdefault("ROBOTASK_CACHE", tempfile.mkdtemp(prefix="robotask-cache-"))

import pytest  # noqa: E402

# A shell starts a background job with Ctrl-C ignored, and every process it starts inherits that: the commands
# the tests start and interrupt would then never see the interrupt. The tests' processes take it as usual.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

ROOT = Path(__file__).resolve().parents[1]


def pytest_sessionstart(session) -> None:
    """Compile robotask's modules once, as an installed wheel has them: each command a test starts in a process of
    its own then reads them, even where ``PYTHONDONTWRITEBYTECODE`` keeps Python from caching them itself."""
    for part in ("cli", "core", "profiles", "models"):
        compileall.compile_dir(ROOT / part, quiet=1)
    compileall.compile_file(ROOT / "__init__.py", quiet=1)


@pytest.fixture(params=["two", "three"])
def world(request) -> str:
    return request.param
