"""Figures of the shipped value functions: base-task and composed success (greedy, and as the interaction loop
acts: no action repeated from a pose it comes back to), satisfiable goals, decision latency.

    python bench/values.py [--world two|three] [--episodes 1000] [--models DIR]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from robotask.cli.models import load_values
from robotask.core.expr import And, Token
from robotask.core.planner import extended_values
from robotask.core.training import RewardConfig, base_task_outcomes, rollout, success_rates
from robotask.core.values import compose, default_tiles, expression_tasks, policy, satisfiable
from robotask.core.world import FIRST_OBJECT, PickupEnv, sample_scene


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--world", default="two")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--models", type=Path, help="a folder holding values-<world> to measure instead of the shipped one")
    args = ap.parse_args()
    vf = load_values(args.world, args.models)
    voc, net = vf.voc, vf.net
    tiles = default_tiles(args.world, vf.tile_size)
    rng = np.random.default_rng(args.seed)

    outcomes = base_task_outcomes(net, voc, args.episodes, rng, tiles)
    success = success_rates(voc, outcomes)
    print(f"base tasks ({args.episodes} fresh episodes each): min {min(success.values()):.2%}, mean {np.mean(list(success.values())):.2%}")
    for token, value in success.items():
        print(f"  {token:16s} {value:.2%}")
    # how the failed episodes end: no pickup within the step limit, or a wrong object
    timeouts = sum(int((picked < 0).sum()) for picked in outcomes.values())
    wrong = sum(p >= 0 and not voc.satisfies(voc.goals[p], t) for t, picked in outcomes.items() for p in picked)
    print(f"failed base-task episodes: {timeouts} time-outs, {wrong} wrong pickups")
    # the same episodes acted as the interaction loop acts: a pose met again gets the best action not yet taken there
    again = success_rates(voc, base_task_outcomes(net, voc, args.episodes, np.random.default_rng(args.seed), tiles, untried=True))
    print(f"base tasks, same episodes, no repeated action from a pose: min {min(again.values()):.2%}, "
          f"mean {np.mean(list(again.values())):.2%}")

    # composed full commands, setting random: success and steps against the planner's optimum
    scenes = [sample_scene(args.world, rng) for _ in range(args.episodes)]
    select = np.zeros((len(scenes), len(voc.tokens)), dtype=bool)
    for i, s in enumerate(scenes):
        for t in voc.full_expression_tokens(s.goal_object.desc):
            select[i, voc.tokens.index(t)] = True
    picked = rollout(net, args.world, scenes, select, tiles)
    hits = [p >= 0 and voc.goals[p] == s.goal_object.desc for p, s in zip(picked, scenes)]
    again = rollout(net, args.world, scenes, select, tiles, untried=True)
    hits_again = [p >= 0 and voc.goals[p] == s.goal_object.desc for p, s in zip(again, scenes)]
    steps, optimal = _steps(vf, scenes)
    print(f"composed full commands ({len(scenes)} episodes, setting random): {np.mean(hits):.2%} success; "
          f"mean steps {np.mean(steps):.2f} vs optimal {np.mean(optimal):.2f} ({np.mean(steps) / np.mean(optimal) - 1:+.1%}); "
          f"no repeated action from a pose: {np.mean(hits_again):.2%}")

    # satisfiable goals against ground truth: single tokens and conjunctions. Two references: the objects that match
    # the expression, and the satisfiable goals of the exact values (value iteration), which leave out a matching
    # object the agent cannot reach (walled in by other objects, or too far for a positive value)
    exact = exact_values = extra = 0
    missed = [0, 0]  # matching objects left out that no path reaches, and that a path reaches
    rewards, member = RewardConfig(), np.asarray(voc.membership(), dtype=bool)
    for i in range(args.episodes):
        s = sample_scene(args.world, rng)
        n = int(rng.integers(1, len(voc.classes) + 1))
        goal = s.objects[int(rng.integers(len(s.objects)))].desc if rng.random() < 0.8 else voc.goals[int(rng.integers(18))]
        classes = list(rng.choice(voc.class_names, size=n, replace=False))
        tokens = [Token(voc.token_of(goal.get(c))) for c in classes]
        expr = tokens[0] if len(tokens) == 1 else And(tuple(tokens))
        q = vf.evaluate_layouts(s.codes()[None], np.array([s.agent_pos]), np.array([s.agent_dir]))[0]
        got = {voc.goals[g] for g in torch.nonzero(satisfiable(compose(expr, q, voc))).flatten().tolist()}
        truth = {o.desc for o in s.objects if all(o.desc.get(c) == goal.get(c) for c in classes)}
        exact += got == truth
        for desc in truth - got:  # a matching object the values call unsatisfiable: can any path reach it?
            missed[s.steps_to_nearest(desc) is not None] += 1
        extra += len(got - truth)
        ev = extended_values(s.codes(), len(voc.goals), member, rewards.r_max, rewards.r_min, rewards.r_min_bar,
                             rewards.step, rewards.gamma, FIRST_OBJECT)[s.agent_pos[0], s.agent_pos[1], s.agent_dir]
        reachable = {voc.goals[g] for g in torch.nonzero(satisfiable(compose(expr, torch.as_tensor(ev), voc))).flatten().tolist()}
        exact_values += got == reachable
    print(f"satisfiable goals exact in {exact / args.episodes:.2%} of {args.episodes} scenes and expressions; "
          f"equal to those of the exact values in {exact_values / args.episodes:.2%}")
    print(f"  where they differ: {missed[0]} matching objects left out that no path reaches, {missed[1]} left out that "
          f"a path reaches, {extra} goals in that do not match")

    # one decision: forward pass + composition + action, from the RGB frame; the forward pass evaluates the base tasks
    # the expression reads (in brackets: every base task)
    env = PickupEnv(args.world)
    env.reset(seed=1)
    frame = env.frame(vf.tile_size)[None]
    pose = np.array([[*env.agent_pos, env.agent_dir]])
    expr = And((Token(voc.tokens[0]), Token(voc.tokens[3])))
    tasks = expression_tasks(expr, voc)
    n = 200
    all_tasks = _per_call(n, lambda i: policy(compose(expr, vf.evaluate(frame, pose)[0], voc)))
    named = _per_call(n, lambda i: policy(vf.composed(expr, frame, pose)[0]))
    print(f"one decision (forward + composition + action) of {expr}: {named * 1000:.2f} ms "
          f"(evaluating all base tasks: {all_tasks * 1000:.2f} ms)")
    # as the interaction loop asks: by layout and pose; a value-iteration network keeps each layout's recurrence, so
    # the first decision in a room costs the recurrence and the next ones in the unchanged room read from it
    codes, pos, direction = env.codes()[None], pose[:, :2], pose[:, 2]
    scenes = [sample_scene(args.world, rng) for _ in range(n)]

    def by_layout(codes, pos, direction):
        return policy(compose(expr, vf.evaluate_layouts(codes, pos, direction, tasks=np.array([tasks]))[0], voc, tasks))

    first = _per_call(n, lambda i: by_layout(scenes[i].codes()[None], np.array([scenes[i].agent_pos]), np.array([scenes[i].agent_dir])), warm=0)
    again = _per_call(n, lambda i: by_layout(codes, pos, (direction + i) % 4))
    print(f"a decision by layout: in a new room {first * 1000:.2f} ms, in the same room again {again * 1000:.2f} ms")


def _per_call(n: int, call, warm: int = 20) -> float:
    """Seconds per call of ``call(i)`` over ``n`` calls, after ``warm`` calls that are not timed."""
    for i in range(warm):
        call(i)
    t0 = time.perf_counter()
    for i in range(n):
        call(i)
    return (time.perf_counter() - t0) / n


def _steps(vf, scenes):
    """Steps of greedy episodes that succeed, with the planner's optimum for the same scenes."""
    voc = vf.voc
    steps, optimal = [], []
    env = PickupEnv(voc.world)
    for s in scenes[:300]:
        env.reset(options={"scene": s})
        expr = And(tuple(Token(t) for t in voc.full_expression_tokens(s.goal_object.desc)))
        for t in range(1, 21):
            q = compose(expr, vf.evaluate(env.frame(vf.tile_size)[None], np.array([[*env.agent_pos, env.agent_dir]]))[0], voc)
            _, _, done, _, info = env.step(int(policy(q)))
            if "picked" in info:
                break
        if done:
            steps.append(t)
            optimal.append(s.steps_to_nearest(s.goal_object.desc))
    return steps, optimal


if __name__ == "__main__":
    torch.set_num_threads(max(1, torch.get_num_threads()))
    main()
