"""Speed of the evaluation suite: one episode at a time against all runs of all rows batched together.

    python bench/eval_speed.py [--episodes 100] [--runs 2] [--translator]

Runs the experiments of ``robotask eval --suite thesis`` (without the translator row unless --translator) twice
with the shipped models, prints episodes per second of each way and the ratio, and the time each way spent outside
the value requests: the per-episode work that batching cannot remove, which bounds the ratio.
"""

from __future__ import annotations

import argparse
import time

import torch

from robotask.core.artifacts import shipped_artifact
from robotask.core.language.model import Translator
from robotask.core.loop.evaluation import episode_count, run_experiments, thesis_configs
from robotask.core.values import ValueFunctions


class TimedValues:
    """Value functions that add up the time of their calls."""

    def __init__(self, values) -> None:
        self.values, self.voc, self.spec, self.seconds = values, values.voc, values.spec, 0.0

    def evaluate_layouts(self, *args, **kwargs):
        return self._timed(self.values.evaluate_layouts, *args, **kwargs)

    def candidates(self, *args, **kwargs):
        return self._timed(self.values.candidates, *args, **kwargs)

    def matching_cells(self, *args, **kwargs):
        return self._timed(self.values.matching_cells, *args, **kwargs)

    def _timed(self, call, *args, **kwargs):
        t0 = time.perf_counter()
        out = call(*args, **kwargs)
        self.seconds += time.perf_counter() - t0
        return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--init-episodes", type=int, default=60)
    ap.add_argument("--translator", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(1)
    configs = [
        c
        for _, c in thesis_configs(args.episodes, args.runs, args.init_episodes, 0)
        if args.translator or not c.translator
    ]
    translators = (
        {w: Translator.load(shipped_artifact("translator", w), w) for w in ("two",)} if args.translator else {}
    )
    n = sum(episode_count(c) for c in configs)
    times = {}
    for batched in (False, True):
        values = {
            w: TimedValues(ValueFunctions.load(shipped_artifact("values", w), w)) for w in ("two", "three")
        }  # fresh: no layouts kept from before
        t0 = time.perf_counter()
        rows = run_experiments(
            configs, lambda env, values=values: values[env.voc.world], translators.get, batched=batched
        )
        times[batched] = time.perf_counter() - t0
        rest = times[batched] - sum(v.seconds for v in values.values())
        mean = sum(r.accuracy for r in rows) / len(rows)
        label = "batched" if batched else "one at a time"
        print(
            f"{label:14s}: {n} episodes in {times[batched]:.1f} s ({n / times[batched]:.0f} episodes/s), "
            f"{rest:.1f} s of it outside value requests; mean row accuracy {mean:.2%}"
        )
    print(
        f"speed-up {times[False] / times[True]:.1f}x (at most {times[False] / rest:.1f}x if batched values cost "
        f"nothing)"
    )


if __name__ == "__main__":
    main()
