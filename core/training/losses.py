"""The losses of value-function training: the goals and tasks each replayed state trains, the extended-reward
targets, and the loss of a network that plans over its learned map."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch
import torch.nn.functional as F

from robotask.core.attributes import Vocabulary
from robotask.core.dynamics import FIRST_OBJECT, FORWARD, N_ACTIONS, PICKUP, side_of
from robotask.core.training.config import RewardConfig
from robotask.core.values.nets.protocol import ValueNet
from robotask.core.values.nets.value_iteration import PlanMap


def select_goals(
    codes: np.ndarray, goal_buffer: np.ndarray, k: int, rng: np.random.Generator, twins: np.ndarray | None = None
) -> np.ndarray:
    """(B, k) goal indices per transition: the goals present in its layout first, then absent goals that differ
    from a present one in a single attribute (``twins`` (goal, goal) Boolean; their values must stay low although
    something much like them is in view), then random goals of the buffer."""
    known = np.flatnonzero(goal_buffer)
    out = known[rng.integers(len(known), size=(len(codes), k))]
    for i, row in enumerate(codes):
        present = np.unique(row[row >= FIRST_OBJECT]).astype(np.int64) - FIRST_OBJECT
        present = present[goal_buffer[present]][:k]
        chosen = list(present)
        if twins is not None and len(chosen) < k:
            near = twins[present].any(axis=0) & goal_buffer
            near[present] = False
            candidates = np.flatnonzero(near)
            chosen += list(rng.permutation(candidates)[: k - len(chosen)])
        out[i, : len(chosen)] = chosen
    return out


def twin_goals(voc: Vocabulary) -> np.ndarray:
    """(goal, goal) Boolean: the pairs of goals that differ in exactly one attribute."""
    return np.array([[sum(a.get(c) != b.get(c) for c in voc.class_names) == 1 for b in voc.goals] for a in voc.goals])


def targets(
    rewards: RewardConfig,
    member: torch.Tensor,
    goals: torch.Tensor,
    picked: torch.Tensor,
    bootstrap: torch.Tensor,
    in_task: torch.Tensor | None = None,
) -> torch.Tensor:
    """One-step extended-reward targets (B, task, K) for goals (B, K): the terminal reward of a pickup, else the
    step reward plus ``gamma * bootstrap``; ``member`` (task, goal) says which goals belong to which task.
    ``in_task`` (B, T', K): that membership per row for other task rows than all of ``member``'s (a sample of
    tasks per goal)."""
    is_goal = picked[:, None] == goals  # (B, K)
    if in_task is None:
        in_task = member[:, goals].permute(1, 0, 2)  # (B, T, K)
    terminal = torch.where(
        is_goal[:, None, :],
        torch.where(in_task, torch.tensor(rewards.r_max), torch.tensor(rewards.r_min)),
        torch.tensor(rewards.r_min_bar),
    )
    y = torch.where((picked >= 0)[:, None, None], terminal, rewards.step + rewards.gamma * bootstrap)
    return y.clamp(rewards.r_min_bar, rewards.r_max)


def sample_tasks(member: np.ndarray, goals: np.ndarray, others: int, rng: np.random.Generator) -> torch.Tensor:
    """(B, G, T') task indices per (state, goal): every task the goal belongs to (the same number for every goal),
    then ``others`` tasks it does not belong to, at random."""
    m = member[:, goals].transpose(1, 2, 0)  # (B, G, T)
    # random keys below 1 for non-member tasks and above 1 for member tasks: sorting puts members first
    keys = rng.random(m.shape) + 2 * m
    order = np.argsort(-keys, axis=-1)
    return torch.as_tensor(order[..., : int(m[0, 0].sum()) + others])


@dataclass
class PlanningBatch:
    """Replayed states and what each action does from them (the world stepped once per action)."""

    layout: torch.Tensor
    """(B, cells) int64 layout codes, without the agent."""
    pose: np.ndarray
    """(B, 3) the agent's poses."""
    next_pose: np.ndarray
    """(B * A, 3) the pose after each action of each state, actions innermost."""
    picked: np.ndarray
    """(B * A,) the goal each action picks up (-1: none)."""
    goals: torch.Tensor
    """(B, K) the goals trained per state."""
    tasks: torch.Tensor | None
    """(B, K, T') the tasks trained per goal (None: every task)."""


class PlanningNet(ValueNet, Protocol):
    """A network that plans over a learned map (:class:`robotask.core.values.nets.value_iteration.PlanMap`)."""

    def value_map(
        self,
        cells: torch.Tensor,
        goals: torch.Tensor | None = None,
        tasks: torch.Tensor | None = None,
        iterations: int | None = None,
    ) -> tuple[torch.Tensor, PlanMap]: ...

    def values_at(self, v: torch.Tensor, m: PlanMap, poses: torch.Tensor) -> torch.Tensor: ...

    def front_cells(self, pose: torch.Tensor, size: int) -> torch.Tensor: ...


def planning_loss(
    net: PlanningNet,
    target: PlanningNet,
    tiles: torch.Tensor,
    batch: PlanningBatch,
    member: torch.Tensor,
    rewards: RewardConfig,
    model_loss: float,
) -> torch.Tensor:
    """The loss of a planning network on replayed states: double-DQN on every action, plus (weighted by
    ``model_loss``) what each state's transitions show about the map in front of the agent: whether a step forward
    moved it, whether a pickup picked something up, and the terminal rewards that brought.

    The values of a layout's every pose come from one recurrence, so each state's next states (one per action) are
    read from the map of its own layout instead of being evaluated as frames of their own."""
    layout, goals, tasks = batch.layout, batch.goals, batch.tasks
    b = len(layout)
    pose = torch.as_tensor(batch.pose)
    next_pose = torch.as_tensor(batch.next_pose).view(b, N_ACTIONS, 3)
    v, m = net.value_map(net.cell_features_of_tiles(tiles)[layout], goals, tasks)
    q = net.values_at(v, m, pose[:, None])[:, 0]  # (B, T', K, A)
    with torch.no_grad():
        q_next_online = net.values_at(v.detach(), m.detached(), next_pose)  # (B, A, T', K, A')
        vt, mt = target.value_map(target.cell_features_of_tiles(tiles)[layout], goals, tasks)
        q_next_target = target.values_at(vt, mt, next_pose)
        bootstrap = q_next_target.gather(-1, q_next_online.argmax(-1, keepdim=True)).squeeze(-1)  # (B, A, T', K)
        in_task = None if tasks is None else member[tasks, goals[:, :, None]].permute(0, 2, 1)  # (B, T', K)
        picked = torch.as_tensor(batch.picked)
        y = targets(
            rewards,
            member,
            goals.repeat_interleave(N_ACTIONS, dim=0),
            picked,
            bootstrap.flatten(0, 1),
            None if in_task is None else in_task.repeat_interleave(N_ACTIONS, dim=0),
        )
        y = y.view(b, N_ACTIONS, *y.shape[1:])  # (B, A, T', K)
        picked = picked.view(b, N_ACTIONS)
    # what the transitions show about the map (see above)
    ar = torch.arange(b)
    front = net.front_cells(pose, side_of(layout.shape[1]))
    moved = (next_pose[:, FORWARD, :2] != pose[:, :2]).any(-1).float()
    got = picked[:, PICKUP] >= 0
    aux = F.binary_cross_entropy_with_logits(m.passable_logit[ar, front], moved)
    aux = aux + F.binary_cross_entropy_with_logits(m.holds_logit[ar, front], got.float())
    if got.any():
        r = m.reward[ar, :, :, front]  # (B, K, T')
        aux = aux + F.smooth_l1_loss(
            r[got], y[:, PICKUP].permute(0, 2, 1)[got]
        )  # a pickup's target is its terminal reward
    return F.smooth_l1_loss(q, y.permute(0, 2, 3, 1)) + model_loss * aux
