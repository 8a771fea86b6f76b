"""Decisions of the observation policy: milliseconds per decision (mean, median, 95th and 99th percentile, the
longest) over whole episodes of a level, from the agent's own views (the observation dict alone), in numpy.

    python bench/policy.py --level OneRoomS20 --episodes 100 --seed 0
    python bench/policy.py --level GoToObjMaze --episodes 50 --seed 0   # a 22x22 maze of closed doors
"""

from __future__ import annotations

import argparse
import contextlib
import io
import statistics

from robotask.core.loop.agent import Agent, Refusal
from robotask.core.loop.babyai import make


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--level", default="OneRoomS20")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    agent = Agent.for_world("two")
    env = make(args.level)
    times: list[float] = []
    wins = 0
    for i in range(args.episodes):
        with contextlib.redirect_stdout(io.StringIO()):
            obs, _ = env.reset(seed=args.seed + i)
        policy = agent.policy()
        reward, steps = 0.0, 0
        try:
            policy.reset(obs)
            while True:
                obs, reward, terminated, truncated, _ = env.step(policy.act(obs))
                steps += 1
                if terminated or truncated:
                    break
        except Refusal:
            pass
        wins += reward > 0
        if policy.plan is not None:
            times += policy.plan.decision_ms[:steps]
    times.sort()
    p95, p99 = (times[int(q * (len(times) - 1))] for q in (0.95, 0.99))
    print(
        f"{args.level}, {args.episodes} episodes from seed {args.seed}, from the agent's own views: success "
        f"{wins / args.episodes:.1%}; {len(times)} decisions, ms each: mean {statistics.mean(times):.2f}, median "
        f"{statistics.median(times):.2f}, 95th percentile {p95:.2f}, 99th {p99:.2f}, longest {times[-1]:.1f}; "
        + ", ".join(
            f"within {ms} ms: {sum(t <= ms for t in times) / len(times):.1%} ({sum(t > ms for t in times)} longer)"
            for ms in (5, 20)
        )
    )


if __name__ == "__main__":
    main()
