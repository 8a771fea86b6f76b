"""Warm speed of the two backends, in one process: a translation, the values of a layout not seen before (one
recurrence), and a decision of the observation-driven policy in a BabyAI level; each the median of its runs.

    python bench/backends.py [--n 200]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

from robotask.core.artifacts import shipped_artifact
from robotask.core.expr import parse
from robotask.core.language.corpus import build_corpus
from robotask.core.language.model import Translator
from robotask.core.loop.agent import Agent
from robotask.core.spec import WorldSpec
from robotask.core.values import ValueFunctions
from robotask.core.world import sample_scene


def per_call_ms(calls: list, repeat: int = 3) -> float:
    """The median milliseconds of each call (each a zero-argument function), over ``repeat`` passes."""
    times = []
    for _ in range(repeat):
        for call in calls:
            t0 = time.perf_counter()
            call()
            times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1000


def measure(backend: str, n: int, rng: np.random.Generator) -> str:
    """One line of figures for ``backend``."""
    tr = Translator.load(shipped_artifact("translator", "two"), "two", backend=backend)
    _, held = build_corpus(tr.voc, tr.manifest["corpus_seed"] + 1, n_train=0, n_held_out=n)
    for e in held[:10]:
        tr.translate(e.text)
    translation = per_call_ms([lambda t=e.text: tr.translate(t) for e in held], repeat=1)
    vf = ValueFunctions.load(shipped_artifact("values", "two"), "two", backend=backend)
    expr = parse("pickup_red AND pickup_ball")
    scenes = [sample_scene(WorldSpec("two"), rng) for _ in range(n)]

    def fresh(scene) -> None:
        vf._maps.clear()  # a layout not seen before: one recurrence
        vf.candidates(scene.codes()[None], np.array([[*scene.agent_pos, scene.agent_dir]]), [expr], [20])

    fresh(scenes[0])
    layout = per_call_ms([lambda s=s: fresh(s) for s in scenes], repeat=1)
    policy = Agent.for_world("two", backend=backend).policy()
    decisions = []
    for seed in range(20):
        env = gym.make("BabyAI-GoToLocal-v0")
        obs, _ = env.reset(seed=seed)
        policy.reset(obs)
        for _ in range(64):
            t0 = time.perf_counter()
            action = policy.act(obs)
            decisions.append(time.perf_counter() - t0)
            obs, _, term, trunc, _ = env.step(int(action))
            if term or trunc:
                break
    decision = statistics.median(decisions) * 1000
    return (
        f"{backend:5s}  translation {translation:.2f} ms   values of a new layout {layout:.2f} ms   "
        f"BabyAI decision {decision:.2f} ms (GoToLocal, {len(decisions)} decisions)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200)
    args = ap.parse_args()
    for backend in ("numpy", "torch"):
        print(measure(backend, args.n, np.random.default_rng(0)))


if __name__ == "__main__":
    main()
