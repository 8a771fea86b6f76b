"""Speed of evaluation episodes through the interaction loop (one episode at a time).

    python bench/eval_speed.py [--world two] [--episodes 200]
"""

from __future__ import annotations

import argparse
import time

from robotask.cli.models import load_values
from robotask.core.evaluation import EvalConfig, run_row


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--world", default="two")
    ap.add_argument("--episodes", type=int, default=200)
    args = ap.parse_args()
    vf = load_values(args.world)
    for strategy in ("baseline", "q", "up+q"):
        config = EvalConfig(world=args.world, strategy=strategy, setting="2", ambiguity="colour", episodes=args.episodes,
                            runs=1, init_episodes=0)
        t0 = time.perf_counter()
        row = run_row(config, lambda env: vf)
        dt = time.perf_counter() - t0
        print(f"{strategy:8s}: {args.episodes / dt:.0f} episodes/s ({dt / args.episodes * 1000:.1f} ms per episode, "
              f"{row.env_steps:.1f} steps per episode)")


if __name__ == "__main__":
    main()
