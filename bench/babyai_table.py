"""The markdown table of a `robotask babyai --json` file, as docs/babyai.md shows it: per level the success, the
bot's, the mean steps on the episodes both solved, the paired difference (robotask's steps minus the bot's on the
same episode, mean and 95 % interval), why episodes failed, and the mean time of a decision; then a summary.

    robotask babyai --all --episodes 50 --seed 20261218 --json runs/babyai-all.json
    python bench/babyai_table.py runs/babyai-all.json
"""

from __future__ import annotations

import argparse
import json
import statistics
from collections import Counter, defaultdict


def _difference(pairs: list[tuple[int, int]]) -> str:
    if len(pairs) < 2:
        return "-"
    diffs = [a - b for a, b in pairs]
    half = 1.96 * statistics.stdev(diffs) / len(diffs) ** 0.5
    return f"{statistics.mean(diffs):+.2f} ± {half:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json_file")
    args = ap.parse_args()
    data = json.load(open(args.json_file))
    episodes = defaultdict(list)
    for ep in data["episodes"]:
        episodes[ep["level"]].append(ep)
    print("| level | success | bot | steps / bot steps (both solved) | difference, 95 % interval | failed | ms |")
    print("|---|---|---|---|---|---|---|")
    full = above = bot_full = 0
    for row in data["levels"]:
        eps = [e for e in episodes[row["level"]] if e.get("generated", True)]
        pairs = [(e["steps"], e["bot_steps"]) for e in eps if e["success"] and e["bot_success"]]
        why = Counter(e["refused"] or ("step budget" if e["message"] else "no reward") for e in eps if not e["success"])
        steps = row["mean_steps_same_episodes"]
        bot_steps = row["bot_mean_steps_same_episodes"]
        shown = "-" if steps is None else f"{steps:.2f} / {bot_steps:.2f}"
        failed = ", ".join(f"{k} {v}" for k, v in sorted(why.items())) or "-"
        if row.get("not_generated"):  # seeds minigrid's generator did not build: in no rate
            failed += f" (not generated: {row['not_generated']})"
        ms = "-" if row["ms_per_decision"] is None else f"{row['ms_per_decision']:.2f}"
        name = row["level"].removeprefix("BabyAI-").rsplit("-v", 1)[0]
        print(
            f"| {name} | {row['success']:.1%} | {row['bot_success']:.1%} | {shown} | {_difference(pairs)} | "
            f"{failed} | {ms} |"
        )
        full += row["success"] >= 0.99
        bot_full += row["bot_success"] == 1.0
        above += steps is not None and bot_steps is not None and steps > bot_steps and row["bot_success"] == 1.0
    n = len(data["levels"])
    print(
        f"\n{n} levels, {len(data['episodes'])} episodes: at least 99 % success on {full}; the bot 100 % on "
        f"{bot_full}, where robotask's mean steps are above the bot's on {above}."
    )


if __name__ == "__main__":
    main()
