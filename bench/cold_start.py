"""Cold starts against their floors, measured in turns (one pair after another, so that both see the same machine):

- ``say --json`` (the README's scene) against ``python -c "import minigrid, typer, rich"``;
- ``translate "the red ball" --json`` against ``python -c "import numpy, typer, rich"``;

each with the default numpy backend, with torch made unimportable, and with ``--backend torch``. Prints medians.
robotask's modules are compiled first, as an installed wheel has them.

    python bench/cold_start.py [--pairs 7]
"""

from __future__ import annotations

import argparse
import compileall
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

NO_TORCH = "import sys; sys.modules['torch'] = None; "
"""Prepended to a run: ``import torch`` then fails, as where torch is not installed."""


def robotask(args: list[str], without_torch: bool = False) -> list[str]:
    prelude = NO_TORCH if without_torch else ""
    code = f"{prelude}import sys; sys.argv = ['robotask', *{args!r}]; from robotask.cli.entry import main; main()"
    return [sys.executable, "-c", code]


def seconds(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, stdin=subprocess.DEVNULL, check=False)
    took = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{cmd} failed ({done.returncode}): {done.stderr.decode()[-500:]}")
    return took


def in_turns(commands: dict[str, list[str]], pairs: int) -> dict[str, float]:
    """The median seconds of each command, run in turns ``pairs`` times (after one warm-up round)."""
    times: dict[str, list[float]] = {name: [] for name in commands}
    for round_ in range(pairs + 1):
        for name, cmd in commands.items():
            took = seconds(cmd)
            if round_:  # the first round fills the file cache
                times[name].append(took)
    return {name: statistics.median(t) for name, t in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pairs", type=int, default=7)
    args = ap.parse_args()
    # robotask's modules compiled once, as an installed wheel has them (an editable install where
    # PYTHONDONTWRITEBYTECODE is set would otherwise compile every module on every start)
    root = Path(__file__).resolve().parents[1]
    for part in ("cli", "core", "profiles", "models"):
        compileall.compile_dir(root / part, quiet=1)
    profiles = tempfile.mkdtemp()
    say = ["say", "pick up the ball", "--user", "alice", "--seed", "25", "--answer", "red", "--json"]
    say += ["--profiles-dir", profiles]
    translate = ["translate", "the red ball", "--json"]
    commands = {
        "say floor": [sys.executable, "-c", "import minigrid, typer, rich"],
        "say": robotask(say),
        "say without torch": robotask(say, without_torch=True),
        "say --backend torch": robotask([*say, "--backend", "torch"]),
        "translate floor": [sys.executable, "-c", "import numpy, typer, rich"],
        "translate": robotask(translate),
        "translate without torch": robotask(translate, without_torch=True),
        "translate --backend torch": robotask([*translate, "--backend", "torch"]),
    }
    med = in_turns(commands, args.pairs)
    for kind in ("say", "translate"):
        floor = med[f"{kind} floor"]
        print(f"{kind}: floor {floor:.3f} s (median of {args.pairs}, in turns)")
        for name in (kind, f"{kind} without torch", f"{kind} --backend torch"):
            print(f"  {name:27s} {med[name]:.3f} s  {med[name] / floor:.2f}x the floor")


if __name__ == "__main__":
    main()
