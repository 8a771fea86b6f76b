"""Start-up figures of `robotask say`: time to the first scene line, and a cold scripted `say --json` against the
floor of importing torch, minigrid and transformers' T5 in the same run.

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
    say = ["robotask", "say", "pick up the ball", "--user", "bench", "--seed", "3", "--answer", "red", "--answer", "key",
           "--profiles-dir", profiles]
    scene = min(first_line_seconds(say) for _ in range(3))
    cold = timed([*say, "--json"])
    floor = timed([sys.executable, "-c", "import torch, minigrid; from transformers import T5ForConditionalGeneration"])
    print(f"say: first scene line after {scene:.2f} s (best of 3)")
    print(f"cold scripted say --json: {cold:.2f} s; import floor {floor:.2f} s; ratio {cold / floor:.2f}x")


if __name__ == "__main__":
    main()
