"""Start-up figures: `robotask --help` against `python -c "import typer, rich"` (paired, best of 5); `robotask say`'s
time to the first scene line. Cold answers against their floors, in turns: bench/cold_start.py.

    python bench/say.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time


def first_line_seconds(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL, text=True)
    proc.stdout.readline()
    first = time.perf_counter() - t0
    proc.communicate()
    return first


def timed(cmd: list[str], n: int = 3) -> float:
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=False, capture_output=True, stdin=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    profiles = tempfile.mkdtemp()
    say = [
        "robotask",
        "say",
        "pick up the ball",
        "--user",
        "bench",
        "--seed",
        "3",
        "--answer",
        "red",
        "--answer",
        "key",
        "--profiles-dir",
        profiles,
    ]
    help_s = timed(["robotask", "--help"], 5)
    bare = timed([sys.executable, "-c", "import typer, rich"], 5)
    print(f"robotask --help: {help_s:.3f} s; import typer, rich: {bare:.3f} s; ratio {help_s / bare:.2f}x (best of 5)")
    scene = min(first_line_seconds(say) for _ in range(3))
    print(f"say: first scene line after {scene:.2f} s (best of 3)")


if __name__ == "__main__":
    main()
