"""What training measures of a network: greedy rollouts per base task, and the distance to the exact values."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from robotask.core.attributes import Vocabulary
from robotask.core.dynamics import EMPTY, FIRST_OBJECT, room_geometry
from robotask.core.planner import extended_values
from robotask.core.spec import WorldSpec
from robotask.core.training.config import RewardConfig
from robotask.core.training.vecworld import VecWorld, agent_codes
from robotask.core.values import untried_best
from robotask.core.world import sample_scene

ROLLOUT_CHUNK = 512
"""Episodes rolled out together with the value-iteration network."""


@torch.no_grad()
def rollout(
    net: Any,
    spec: WorldSpec,
    scenes: list,
    select: np.ndarray,
    tiles: torch.Tensor,
    untried: bool = False,
    iterations: int | None = None,
) -> np.ndarray:
    """Greedy episodes of conjunctions of base tasks: ``select`` (B, tasks) marks the tasks ANDed per episode.
    ``untried``: where an episode comes back to a pose, it takes the best action not yet taken there (as the
    interaction loop acts). ``iterations``: of the recurrence (default: the network's, at least the budget).

    Returns the goal index picked up per episode (-1 when none within the step budget)."""
    n = len(scenes)
    if n > ROLLOUT_CHUNK:  # the values of every episode at once would take gigabytes
        parts = [
            rollout(net, spec, scenes[i : i + ROLLOUT_CHUNK], select[i : i + ROLLOUT_CHUNK], tiles, untried, iterations)
            for i in range(0, n, ROLLOUT_CHUNK)
        ]
        return np.concatenate(parts)
    vec = VecWorld(spec, n, np.random.default_rng(0), scenes)
    picked = np.full(n, -1)
    active = np.ones(n, dtype=bool)
    mask = torch.as_tensor(select)[:, :, None, None]
    table = net.cell_features_of_tiles(tiles)
    tried: list[dict[tuple, set[int]]] = [{} for _ in range(n)]
    # a layout's map is the same from every pose: one recurrence per episode, its values at every pose
    iterations = iterations or max(net.config.iterations, spec.budget)
    cells = table[torch.as_tensor(vec.codes.reshape(n, -1).astype(np.int64))]
    counts = select.sum(axis=1)
    if (counts == counts[0]).all() and counts[0] < select.shape[1]:
        # as many tasks ANDed in every episode: plan only those (each (task, goal) pair is a recurrence of its own)
        chosen = torch.as_tensor(np.stack([np.flatnonzero(row) for row in select]))  # (B, k)
        everywhere = net.plan(cells, None, chosen[:, None, :].expand(-1, net.n_goals, -1), iterations=iterations)
        mask = torch.ones(n, chosen.shape[1], 1, 1, dtype=torch.bool)
    else:
        everywhere = net.plan(cells, iterations=iterations)
    geo = room_geometry(spec.grid)
    for _ in range(spec.budget):
        pose = vec.pose()
        q = everywhere[torch.arange(n), geo.pose_rows(torch.as_tensor(pose))]
        composed = torch.where(mask, q, torch.full_like(q, math.inf)).min(dim=1).values
        action_values = composed.max(dim=1).values  # (B, action)
        actions = action_values.argmax(dim=-1).numpy()
        if untried:
            for i in np.flatnonzero(active):
                done = tried[i].setdefault(tuple(pose[i]), set())
                actions[i] = untried_best(action_values[i], done)
                done.add(int(actions[i]))
        got, _ = vec.step(actions)
        newly = active & (got >= 0)
        picked[newly] = got[newly]
        active &= got < 0
        if not active.any():
            break
    return picked


def base_task_outcomes(
    net: Any,
    spec: WorldSpec,
    episodes: int,
    rng: np.random.Generator,
    tiles: torch.Tensor,
    untried: bool = False,
    iterations: int | None = None,
) -> dict[str, np.ndarray]:
    """Greedy episodes per base task over ``episodes`` scenes whose goal belongs to the task (random distractors):
    the goal index picked up in each (-1 when none within the step budget). ``untried``: see :func:`rollout`."""
    voc = spec.voc
    scenes, select, owners = [], [], []
    for t, token in enumerate(voc.tokens):
        members = [g for g in voc.goals if voc.satisfies(g, token)]
        for _ in range(episodes):
            scenes.append(sample_scene(spec, rng, goal=members[rng.integers(len(members))]))
            row = np.zeros(len(voc.tokens), dtype=bool)
            row[t] = True
            select.append(row)
            owners.append(t)
    picked = rollout(net, spec, scenes, np.stack(select), tiles, untried, iterations)
    owners_arr = np.asarray(owners)
    return {token: picked[owners_arr == t] for t, token in enumerate(voc.tokens)}


def success_rates(voc: Vocabulary, outcomes: dict[str, np.ndarray]) -> dict[str, float]:
    """The share of each task's episodes that picked up a member of the task."""
    return {
        token: float(np.mean([p >= 0 and voc.satisfies(voc.goals[p], token) for p in picked]))
        for token, picked in outcomes.items()
    }


def base_task_success(
    net: Any,
    spec: WorldSpec,
    episodes: int,
    rng: np.random.Generator,
    tiles: torch.Tensor,
    iterations: int | None = None,
) -> dict[str, float]:
    """Greedy success per base task (see :func:`base_task_outcomes`)."""
    return success_rates(spec.voc, base_task_outcomes(net, spec, episodes, rng, tiles, iterations=iterations))


@dataclass
class ValueProbe:
    """Every free pose of a few fixed scenes with their exact extended values: a diagnostic of how far the learned
    values are from the truth while training runs. It is never a training signal."""

    codes: np.ndarray  # (N, cells) agent codes, as the network's cell lookup takes them
    pose: np.ndarray  # (N, 3)
    exact: np.ndarray  # (N, task, goal, action)
    mask: np.ndarray  # (N, goal): goals present in the scene and reachable in time (exact in-task value > 0)


def value_probe(
    spec: WorldSpec, rewards: RewardConfig, rng: np.random.Generator, scenes: int = 16, iterations: int | None = None
) -> ValueProbe:
    """The probe of ``scenes`` scenes sampled from ``rng``, their exact values by value iteration."""
    voc, world = spec.voc, spec.world
    iterations = iterations or max(40, 2 * spec.budget)
    member = np.asarray(voc.membership(), dtype=bool)
    codes_l, pose_l, exact_l, mask_l = [], [], [], []
    for _ in range(scenes):
        codes = sample_scene(spec, rng).codes()
        exact = extended_values(
            codes,
            len(voc.goals),
            member,
            rewards.r_max,
            rewards.r_min,
            rewards.r_min_bar,
            rewards.step,
            rewards.gamma,
            FIRST_OBJECT,
            iterations,
        )
        side = spec.grid
        poses = np.array(
            [(x, y, d) for x in range(side) for y in range(side) for d in range(4) if codes[x, y] == EMPTY]
        )
        e = exact[poses[:, 0], poses[:, 1], poses[:, 2]]
        in_task = np.where(member[None, :, :, None], e, -np.inf).max(axis=(1, 3))  # (P, goal)
        codes_l.append(agent_codes(world, np.repeat(codes[None], len(poses), 0), poses))
        pose_l.append(poses)
        exact_l.append(e)
        mask_l.append(in_task > 0)
    return ValueProbe(np.concatenate(codes_l), np.concatenate(pose_l), np.concatenate(exact_l), np.concatenate(mask_l))


@torch.no_grad()
def value_error(net: Any, probe: ValueProbe, tiles: torch.Tensor) -> float:
    """Mean absolute error of the network's values against the exact ones, over the probe's reachable goals, every
    task and action."""
    cells = net.cell_features_of_tiles(tiles)[torch.as_tensor(probe.codes)]
    q = net.forward_cells(cells, torch.as_tensor(probe.pose)).numpy()
    err = np.abs(q - probe.exact).mean(axis=(1, 3))  # (N, goal)
    return float(err[probe.mask].mean())
