"""Figures of the shipped value functions in a room of any size: base-task and composed success (greedy, and as the
interaction loop acts: no action repeated from a pose it comes back to), steps against the planner's optimum,
satisfiable goals against the reachable matching objects, decision latency.

    python bench/values.py [--world two|three] [--room 5] [--distractors K] [--episodes 1000] [--models DIR]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from robotask.core.artifacts import shipped_artifact
from robotask.core.expr import And, Token
from robotask.core.spec import WorldSpec
from robotask.core.training import base_task_outcomes, rollout, success_rates
from robotask.core.values import ValueFunctions, compose, default_tiles, expression_tasks, policy, untried_best
from robotask.core.world import PickupEnv, sample_scene


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--world", default="two")
    ap.add_argument("--room", type=int, default=5)
    ap.add_argument("--distractors", type=int, default=-1, help="-1: the room's default")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--models", type=Path, help="a folder holding values-<world> to measure instead of the shipped one")
    ap.add_argument("--skip-base", action="store_true", help="leave out the base tasks (the slowest part in big rooms)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    spec = WorldSpec(args.world, args.room, args.distractors)
    vf = ValueFunctions.load(shipped_artifact("values", args.world, args.models), spec=spec)
    voc, net = vf.voc, vf.net
    tiles = default_tiles(args.world, vf.tile_size)
    rng = np.random.default_rng(args.seed)
    print(
        f"{args.world}-attribute world, {spec.label()}; the network was trained in a "
        f"{vf.trained.room}x{vf.trained.room} "
        f"room; the recurrence runs {vf.iterations} steps"
    )

    if not args.skip_base:
        outcomes = base_task_outcomes(net, spec, args.episodes, rng, tiles, iterations=vf.iterations)
        success = success_rates(voc, outcomes)
        print(
            f"base tasks ({args.episodes} fresh episodes each): min {min(success.values()):.2%}, "
            f"mean {np.mean(list(success.values())):.2%}"
        )
        for token, value in success.items():
            print(f"  {token:16s} {value:.2%}")
        timeouts = sum(int((picked < 0).sum()) for picked in outcomes.values())
        wrong = sum(p >= 0 and not voc.satisfies(voc.goals[p], t) for t, picked in outcomes.items() for p in picked)
        print(f"failed base-task episodes: {timeouts} time-outs, {wrong} wrong pickups")

    # composed full commands, setting random: success and steps against the planner's optimum
    scenes = [sample_scene(spec, rng) for _ in range(args.episodes)]
    select = np.zeros((len(scenes), len(voc.tokens)), dtype=bool)
    for i, s in enumerate(scenes):
        for t in voc.full_expression_tokens(s.goal_object.desc):
            select[i, voc.tokens.index(t)] = True
    picked = rollout(net, spec, scenes, select, tiles, iterations=vf.iterations)
    hits = [p >= 0 and voc.goals[p] == s.goal_object.desc for p, s in zip(picked, scenes)]
    again = rollout(net, spec, scenes, select, tiles, untried=True, iterations=vf.iterations)
    hits_again = [p >= 0 and voc.goals[p] == s.goal_object.desc for p, s in zip(again, scenes)]
    steps, optimal = _steps(vf, spec, scenes)
    print(
        f"composed full commands ({len(scenes)} episodes, setting random): {np.mean(hits):.2%} success; "
        f"no repeated action from a pose: {np.mean(hits_again):.2%}; mean steps {np.mean(steps):.2f} vs the "
        f"planner's optimum {np.mean(optimal):.2f} ({np.mean(steps) / np.mean(optimal) - 1:+.2%}, {len(steps)} "
        "successful episodes)"
    )

    # satisfiable goals against ground truth: the objects that match the expression and that the planner reaches
    # within the step budget (single tokens and conjunctions; 20 % name a goal that may be absent)
    exact = extra = left_out = 0
    for _ in range(args.episodes):
        s = sample_scene(spec, rng)
        n = int(rng.integers(1, len(voc.classes) + 1))
        goal = (
            s.objects[int(rng.integers(len(s.objects)))].desc
            if rng.random() < 0.8
            else voc.goals[int(rng.integers(len(voc.goals)))]
        )
        classes = list(rng.choice(voc.class_names, size=n, replace=False))
        tokens = [Token(voc.token_of(goal.get(c))) for c in classes]
        expr = tokens[0] if len(tokens) == 1 else And(tuple(tokens))
        mask = vf.satisfiable_goals(expr, s.codes(), np.array([*s.agent_pos, s.agent_dir]), spec.budget)
        got = {voc.goals[g] for g in np.flatnonzero(mask)}
        truth = {
            o.desc
            for o in s.objects
            if all(o.desc.get(c) == goal.get(c) for c in classes)
            and (n_steps := s.steps_to_nearest(o.desc)) is not None
            and n_steps <= spec.budget
        }
        exact += got == truth
        extra += len(got - truth)
        left_out += len(truth - got)
    print(
        f"satisfiable goals = the reachable matching objects in {exact / args.episodes:.2%} of {args.episodes} "
        f"scenes and expressions ({left_out} reachable matching objects left out, {extra} goals in that are not)"
    )

    # a decision as the interaction loop asks for it, by layout and pose: the values of the base tasks the
    # expression reads, composed, the satisfiable goals and the action. A value-iteration network keeps each
    # layout's recurrence: the first decision in a room costs the recurrence, the next ones in the unchanged room
    # read from it
    expr = And((Token(voc.tokens[0]), Token(voc.tokens[3])))
    tasks = expression_tasks(expr, voc)
    n = 200
    rooms = [sample_scene(spec, rng) for _ in range(n)]

    def decide(codes, pose):
        q = compose(
            expr,
            vf.evaluate_layouts(codes[None], pose[None, :2], pose[None, 2], tasks=np.array([tasks]))[0],
            voc,
            tasks,
        )
        vf.satisfiable_goals(expr, codes, pose, spec.budget)
        return policy(q)

    first = _per_call(
        n, lambda i: decide(rooms[i].codes(), np.array([*rooms[i].agent_pos, rooms[i].agent_dir])), warm=0
    )
    codes = rooms[0].codes()
    same = _per_call(n, lambda i: decide(codes, np.array([*rooms[0].agent_pos, i % 4])))
    print(
        f"a decision (values, composition, satisfiable goals, action): in a new room {first * 1000:.2f} ms, "
        f"in the same room again {same * 1000:.2f} ms"
    )


def _per_call(n: int, call, warm: int = 20) -> float:
    """Seconds per call of ``call(i)`` over ``n`` calls, after ``warm`` calls that are not timed."""
    for i in range(warm):
        call(i)
    t0 = time.perf_counter()
    for i in range(n):
        call(i)
    return (time.perf_counter() - t0) / n


def _steps(vf: ValueFunctions, spec: WorldSpec, scenes) -> tuple[list[int], list[int]]:
    """Steps of the episodes (up to 300) that pick the goal acting as the interaction loop acts (the full
    description's values, no action repeated from a pose), with the planner's optimum for the same scenes."""
    voc = vf.voc
    steps, optimal = [], []
    env = PickupEnv(spec, observe=False)
    for s in scenes[:300]:
        env.reset(options={"scene": s})
        expr = And(tuple(Token(t) for t in voc.full_expression_tokens(s.goal_object.desc)))
        tasks = expression_tasks(expr, voc)
        tried: dict[tuple, set[int]] = {}
        done = False
        for t in range(1, spec.budget + 1):  # noqa: B007 (the steps taken: read after the loop)
            pose = (*env.agent_pos, env.agent_dir)
            q = compose(
                expr,
                vf.evaluate_layouts(
                    env.codes()[None], np.array([pose[:2]]), np.array([pose[2]]), tasks=np.array([tasks])
                )[0],
                voc,
                tasks,
            )
            action = untried_best(q[voc.goal_index[s.goal_object.desc]], tried.setdefault(pose, set()))
            tried[pose].add(action)
            _, _, done, _, info = env.step(action)
            if "picked" in info:
                break
        if done:
            steps.append(t)
            optimal.append(s.steps_to_nearest(s.goal_object.desc))
    return steps, optimal


if __name__ == "__main__":
    main()
