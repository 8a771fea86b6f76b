"""Deep Q-learning of the base tasks' extended value functions from the RGB frame.

One transition trains every base task and every goal in the goal buffer (DQN is off-policy and the extended
rewards of all (task, goal) pairs are known from the transition). The replay buffer stores compact layouts and
agent poses; the network sees the RGB frame, computed through its per-cell encoder (a frame's cell features are
exactly its tiles' features, so the encoder runs once per distinct tile instead of once per frame).
"""

from __future__ import annotations

import copy
import json
import math
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from robotask.core.artifacts import is_occupied, recorded_metric
from robotask.core.attributes import Vocabulary, vocabulary
from robotask.core.errors import InvalidInput
from robotask.core.planner import DIR_VEC, extended_values
from robotask.core.values import (
    N_ACTIONS, SCHEMA_VERSION, NetworkConfig, ValueIterationNet, build_network, default_tiles, save_artifact,
    untried_best,
)
from robotask.core.world import EMPTY, FIRST_OBJECT, GRID_SIZE, MAX_STEPS, agent_tile_code, sample_scene

FORWARD, PICKUP = 2, 3


@dataclass
class RewardConfig:
    """The extended rewards."""

    r_max: float = 2.0
    """Terminal reward for picking up goal g when g belongs to the task."""
    r_min: float = -0.1
    """Terminal reward for picking up goal g when g does not belong to the task."""
    r_min_bar: float = -2.0
    """Extended penalty for ending at any object other than goal g."""
    step: float = -0.1
    """Reward of every other step."""
    gamma: float = 0.97
    """Discount factor."""


@dataclass
class TrainConfig:
    """Every knob of value-function training (the manifest of each shipped model records the values it used)."""

    world: str = "two"
    """'two' or 'three'."""
    seed: int = 0
    """Seed of scenes, exploration, network initialisation and replay sampling."""
    env_steps: int = 1_000_000
    """Environment steps in total (all base tasks together)."""
    n_envs: int = 16
    """Parallel environments; one network update per step of all of them."""
    warmup_steps: int = 1000
    """Random-action steps that fill the replay buffer and goal buffer before learning starts."""
    n_step: int = 1
    """Steps of each return before bootstrapping (shorter where the episode ends first). One transition trains
    every goal, but its actions pursue only the behaviour goal: for any other goal a multi-step return follows a
    policy that is not greedy for it and drags its values down (they fell below -1 where the truth is +1.4), so
    the default is one step."""
    all_actions: bool = True
    """Train every action of each replayed state, not only the one taken: the world is stepped once per action
    from the stored layout and pose (one-step targets). The behaviour policy takes the greedy action most of the
    time, so without this the values of the other actions are learned only through generalisation, their gaps
    shrink, and a greedy agent far from its goal turns in circles."""
    buffer_size: int = 300_000
    """Replay buffer capacity (transitions)."""
    batch_size: int = 64
    """Replayed states per update; each trains all base tasks for goals_per_state goals, every action of it with
    all_actions."""
    goals_per_state: int = 8
    """Goals trained per transition: the objects in its layout, then (with twin_goals) absent goals much like
    them, filled up with other goals of the goal buffer."""
    twin_goals: bool = True
    """Fill the goals of a transition with absent goals that differ from a present object in one attribute: without
    them a metal ball in view lends its value to the absent plastic one, and satisfiable goals name objects that
    are not there."""
    pickup_fraction: float = 0.4
    """Share of each batch drawn from pickup (terminal) transitions."""
    noop_fraction: float = 0.1
    """Share of each batch drawn from transitions that left the agent where it was (a pickup facing no object, a
    step into a wall): actions the near-greedy behaviour rarely takes; a greedy agent that values one of them too
    highly stands still until its steps run out."""
    revisit_fraction: float = 0.0
    """Share of each batch drawn from transitions out of a pose the episode had been at before: the states where
    the acting policy turns in circles, whose values are inconsistent (a greedy loop is impossible under exact
    values) and which uniform replay seldom draws."""
    greedy_envs: int = 0
    """Parallel environments that act greedily (no exploration) once exploration has annealed, so that the
    replay holds the states where the greedy policy loops."""
    lr: float = 2e-3
    """Adam learning rate at the start; cosine-annealed to lr_final."""
    lr_final: float = 1e-5
    """Learning rate at the end."""
    tau: float = 0.01
    """Polyak rate of the target network."""
    eps_start: float = 1.0
    """Exploration rate at the start."""
    eps_end: float = 0.1
    """Exploration rate after annealing."""
    eps_fraction: float = 0.1
    """Fraction of env_steps over which the exploration rate anneals."""
    eval_every: int = 2000
    """Updates between greedy evaluations."""
    eval_episodes: int = 200
    """Episodes per base task in each periodic evaluation."""
    final_eval_episodes: int = 1000
    """Episodes per base task in the final evaluation recorded in the manifest."""
    stop_success: float = 0.995
    """Stop early once every base task reaches this greedy success in a periodic evaluation."""
    threads: int = 0
    """torch threads (0: torch's default)."""
    model_loss: float = 1.0
    """'value-iteration' network: weight of the loss on what transitions show about its map."""
    other_tasks: int | None = 1
    """'value-iteration' network: train each goal's member tasks and this many others per replayed state (None:
    every task); each (task, goal) pair is a recurrence of its own, so fewer are cheaper."""
    init_from: str | None = None
    """Start from the weights of this artifact folder (continued training; its network config must match)."""
    rewards: RewardConfig = field(default_factory=RewardConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)


# --- a batch of worlds in numpy ----------------------------------------------------------------------------------


class VecWorld:
    """``n`` pickup worlds stepped together; an episode ends at any pickup or after MAX_STEPS steps."""

    def __init__(self, world: str, n: int, rng: np.random.Generator, scenes: list | None = None) -> None:
        """``scenes``: the first episodes (default: sampled from ``rng``)."""
        self.world, self.n, self.rng = world, n, rng
        self.codes = np.zeros((n, GRID_SIZE, GRID_SIZE), dtype=np.uint8)
        self.pos = np.zeros((n, 2), dtype=np.int64)
        self.dir = np.zeros(n, dtype=np.int64)
        self.t = np.zeros(n, dtype=np.int64)
        for i in range(n):
            self.reset(i, scenes[i] if scenes is not None else None)

    def reset(self, i: int, scene=None):
        """Start a new episode in world ``i``; returns its scene."""
        scene = scene or sample_scene(self.world, self.rng)
        self.codes[i] = scene.codes()
        self.pos[i] = scene.agent_pos
        self.dir[i] = scene.agent_dir
        self.t[i] = 0
        return scene

    def pose(self) -> np.ndarray:
        return np.concatenate([self.pos, self.dir[:, None]], axis=1)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply actions (0 left, 1 right, 2 forward, 3 pickup). Returns (picked goal index or -1, timed out)."""
        next_pose, picked = step_layouts(self.codes, self.pose(), actions)
        self.pos, self.dir = next_pose[:, :2], next_pose[:, 2]
        self.t += 1
        timeout = (self.t >= MAX_STEPS) & (picked < 0)
        return picked, timeout


def step_layouts(codes: np.ndarray, pose: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The world's dynamics on a batch: layouts (B, 7, 7), poses (B, 3) and actions (B,) -> (next poses (B, 3),
    goal index picked up or -1). A pickup ends the episode; the layout itself never changes."""
    codes = codes.reshape(len(codes), GRID_SIZE, GRID_SIZE)
    pos, direction = pose[:, :2], pose[:, 2]
    front = pos + np.array(DIR_VEC)[direction]
    cell = codes[np.arange(len(codes)), front[:, 0], front[:, 1]]
    new_dir = np.where(actions == 0, (direction - 1) % 4, np.where(actions == 1, (direction + 1) % 4, direction))
    move = (actions == FORWARD) & (cell == EMPTY)
    new_pos = np.where(move[:, None], front, pos)
    picked = np.where((actions == PICKUP) & (cell >= FIRST_OBJECT), cell.astype(np.int64) - FIRST_OBJECT, -1)
    return np.concatenate([new_pos, new_dir[:, None]], axis=1), picked


def agent_codes(world: str, codes: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Layouts (B, 7, 7) with the agent's tile code written at its cell, flattened to (B, 49) as x * 7 + y."""
    out = codes.reshape(len(codes), GRID_SIZE, GRID_SIZE).astype(np.int64).copy()
    out[np.arange(len(out)), pose[:, 0], pose[:, 1]] = agent_tile_code(world, 0) + pose[:, 2]
    return out.reshape(len(out), -1)


# --- replay ------------------------------------------------------------------------------------------------------


class Replay:
    """Transitions as compact layouts; pickup transitions are indexed separately for oversampling."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.codes = np.zeros((capacity, GRID_SIZE * GRID_SIZE), dtype=np.uint8)
        self.pose = np.zeros((capacity, 3), dtype=np.int64)
        self.next_pose = np.zeros((capacity, 3), dtype=np.int64)
        self.action = np.zeros(capacity, dtype=np.int64)
        self.picked = np.zeros(capacity, dtype=np.int64)
        self.nsteps = np.ones(capacity, dtype=np.int64)
        self.size = self.head = 0
        self.revisit = np.zeros(capacity, dtype=bool)
        self.pickups: list[int] = []
        self.noops: list[int] = []
        self.revisits: list[int] = []

    def add(self, codes: np.ndarray, pose: np.ndarray, action: int, next_pose: np.ndarray, picked: int, nsteps: int,
            revisit: bool = False) -> None:
        """One n-step transition: ``nsteps`` actions from (codes, pose) starting with ``action``, ending with the
        pickup of goal ``picked`` (terminal) or, when ``picked`` is -1, at ``next_pose`` (bootstrap). ``revisit``:
        its episode had been at this pose before."""
        h = self.head
        self.codes[h], self.pose[h], self.next_pose[h] = codes.reshape(-1), pose, next_pose
        self.action[h], self.picked[h], self.nsteps[h], self.revisit[h] = action, picked, nsteps, revisit
        if revisit:
            self.revisits.append(h)
        if picked >= 0:
            self.pickups.append(h)
        elif self._is_noop(h):
            self.noops.append(h)
        self.head = (h + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        if len(self.pickups) > self.capacity // 4:
            # drop pickup indices that the ring has overwritten since
            self.pickups = [i for i in self.pickups if self.picked[i] >= 0][-self.capacity // 8:]
        if len(self.noops) > self.capacity // 4:
            self.noops = [i for i in self.noops if self._is_noop(i)][-self.capacity // 8:]
        if len(self.revisits) > self.capacity // 4:
            self.revisits = [i for i in self.revisits if self.revisit[i]][-self.capacity // 8:]

    def _is_noop(self, i: int) -> bool:
        """Transition ``i`` left the agent where it was (a pickup facing nothing, a step into a wall or object)."""
        return bool(self.picked[i] < 0 and self.nsteps[i] == 1 and (self.pose[i] == self.next_pose[i]).all()
                    and self.action[i] in (PICKUP, FORWARD))

    def sample(self, n: int, pickup_fraction: float, rng: np.random.Generator, noop_fraction: float = 0.0,
               revisit_fraction: float = 0.0) -> np.ndarray:
        """``n`` indices: shares drawn from the pickup, the no-op and the revisit transitions, the rest uniformly."""
        parts = []
        pools = ((self.pickups, pickup_fraction), (self.noops, noop_fraction), (self.revisits, revisit_fraction))
        for pool, fraction in pools:
            k = min(int(n * fraction), len(pool), n - sum(len(p) for p in parts))
            if k:
                parts.append(np.asarray(pool)[rng.integers(len(pool), size=k)])
        taken = sum(len(p) for p in parts)
        parts.append(rng.integers(self.size, size=n - taken))
        return np.concatenate(parts)


# --- evaluation --------------------------------------------------------------------------------------------------

ROLLOUT_CHUNK = 512
"""Episodes rolled out together with the value-iteration network."""


@torch.no_grad()
def rollout(net, world: str, scenes: list, select: np.ndarray, tiles: torch.Tensor, untried: bool = False) -> np.ndarray:
    """Greedy episodes of conjunctions of base tasks: ``select`` (B, tasks) marks the tasks ANDed per episode.
    ``untried``: where an episode comes back to a pose, it takes the best action not yet taken there (as the
    interaction loop acts).

    Returns the goal index picked up per episode (-1 when none within MAX_STEPS)."""
    n = len(scenes)
    planning = isinstance(net, ValueIterationNet)
    if planning and n > ROLLOUT_CHUNK:  # the values of every episode at once would take gigabytes
        parts = [rollout(net, world, scenes[i:i + ROLLOUT_CHUNK], select[i:i + ROLLOUT_CHUNK], tiles, untried)
                 for i in range(0, n, ROLLOUT_CHUNK)]
        return np.concatenate(parts)
    vec = VecWorld(world, n, np.random.default_rng(0), scenes)
    picked = np.full(n, -1)
    active = np.ones(n, dtype=bool)
    mask = torch.as_tensor(select)[:, :, None, None]
    table = net.cell_features_of_tiles(tiles)
    tried: list[dict[tuple, set[int]]] = [{} for _ in range(n)]
    if planning:  # a layout's map is the same from every pose: one recurrence per episode, its values at every pose
        everywhere = net.plan(table[torch.as_tensor(vec.codes.reshape(n, -1).astype(np.int64))])
    for _ in range(MAX_STEPS):
        pose = vec.pose()
        if planning:
            q = everywhere[torch.arange(n), net.pose_rows(torch.as_tensor(pose))]
        else:
            q = net.forward_cells(table[torch.as_tensor(agent_codes(world, vec.codes, pose))], torch.as_tensor(pose))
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
    net, voc: Vocabulary, episodes: int, rng: np.random.Generator, tiles: torch.Tensor, untried: bool = False
) -> dict[str, np.ndarray]:
    """Greedy episodes per base task over ``episodes`` scenes whose goal belongs to the task (random distractors):
    the goal index picked up in each (-1 when none within MAX_STEPS). ``untried``: see :func:`rollout`."""
    scenes, select, owners = [], [], []
    for t, token in enumerate(voc.tokens):
        members = [g for g in voc.goals if voc.satisfies(g, token)]
        for _ in range(episodes):
            scenes.append(sample_scene(voc.world, rng, goal=members[rng.integers(len(members))]))
            row = np.zeros(len(voc.tokens), dtype=bool)
            row[t] = True
            select.append(row)
            owners.append(t)
    picked = rollout(net, voc.world, scenes, np.stack(select), tiles, untried)
    owners_arr = np.asarray(owners)
    return {token: picked[owners_arr == t] for t, token in enumerate(voc.tokens)}


def success_rates(voc: Vocabulary, outcomes: dict[str, np.ndarray]) -> dict[str, float]:
    """The share of each task's episodes that picked up a member of the task."""
    return {token: float(np.mean([p >= 0 and voc.satisfies(voc.goals[p], token) for p in picked])) for token, picked in outcomes.items()}


def base_task_success(net, voc: Vocabulary, episodes: int, rng: np.random.Generator, tiles: torch.Tensor) -> dict[str, float]:
    """Greedy success per base task (see :func:`base_task_outcomes`)."""
    return success_rates(voc, base_task_outcomes(net, voc, episodes, rng, tiles))


@dataclass
class ValueProbe:
    """Every free pose of a few fixed scenes with their exact extended values: a diagnostic of how far the learned
    values are from the truth while training runs. It is never a training signal."""

    codes: np.ndarray  # (N, 49) agent codes, as the network's cell lookup takes them
    pose: np.ndarray  # (N, 3)
    exact: np.ndarray  # (N, task, goal, action)
    mask: np.ndarray  # (N, goal): goals present in the scene and reachable in time (exact in-task value > 0)


def value_probe(world: str, rewards: RewardConfig, rng: np.random.Generator, scenes: int = 16) -> ValueProbe:
    """The probe of ``scenes`` scenes sampled from ``rng``, their exact values by value iteration."""
    voc = vocabulary(world)
    member = np.asarray(voc.membership(), dtype=bool)
    codes_l, pose_l, exact_l, mask_l = [], [], [], []
    for _ in range(scenes):
        codes = sample_scene(world, rng).codes()
        exact = extended_values(codes, len(voc.goals), member, rewards.r_max, rewards.r_min, rewards.r_min_bar,
                                rewards.step, rewards.gamma, FIRST_OBJECT)
        poses = np.array([(x, y, d) for x in range(GRID_SIZE) for y in range(GRID_SIZE) for d in range(4) if codes[x, y] == EMPTY])
        e = exact[poses[:, 0], poses[:, 1], poses[:, 2]]
        in_task = np.where(member[None, :, :, None], e, -np.inf).max(axis=(1, 3))  # (P, goal)
        codes_l.append(agent_codes(world, np.repeat(codes[None], len(poses), 0), poses))
        pose_l.append(poses)
        exact_l.append(e)
        mask_l.append(in_task > 0)
    return ValueProbe(np.concatenate(codes_l), np.concatenate(pose_l), np.concatenate(exact_l), np.concatenate(mask_l))


@torch.no_grad()
def value_error(net, probe: ValueProbe, tiles: torch.Tensor) -> float:
    """Mean absolute error of the network's values against the exact ones, over the probe's reachable goals, every
    task and action."""
    cells = net.cell_features_of_tiles(tiles)[torch.as_tensor(probe.codes)]
    q = net.forward_cells(cells, torch.as_tensor(probe.pose)).numpy()
    err = np.abs(q - probe.exact).mean(axis=(1, 3))  # (N, goal)
    return float(err[probe.mask].mean())


# --- training ----------------------------------------------------------------------------------------------------


@dataclass
class Progress:
    env_steps: int
    updates: int
    epsilon: float
    loss: float
    success: dict[str, float] | None
    elapsed: float
    value_error: float | None = None
    """Mean absolute error against the exact values on a fixed probe (with each evaluation)."""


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


def _targets(
    rewards: RewardConfig,
    member: torch.Tensor,
    goals: torch.Tensor,
    picked: torch.Tensor,
    nsteps: torch.Tensor,
    bootstrap: torch.Tensor,
    in_task: torch.Tensor | None = None,
) -> torch.Tensor:
    """n-step extended-reward targets (B, task, K) for goals (B, K).

    ``nsteps - 1`` step rewards, then the terminal reward of a pickup or ``gamma * bootstrap``; ``member`` (task,
    goal) says which goals belong to which task. ``in_task`` (B, T', K): that membership per row for other task
    rows than all of ``member``'s (a sample of tasks per goal)."""
    is_goal = picked[:, None] == goals  # (B, K)
    if in_task is None:
        in_task = member[:, goals].permute(1, 0, 2)  # (B, T, K)
    terminal = torch.where(
        is_goal[:, None, :],
        torch.where(in_task, torch.tensor(rewards.r_max), torch.tensor(rewards.r_min)),
        torch.tensor(rewards.r_min_bar),
    )
    k = nsteps.float()[:, None, None]
    g = rewards.gamma
    path = rewards.step * (1 - g ** (k - 1)) / (1 - g)  # the step rewards before the last action
    last = torch.where((picked >= 0)[:, None, None], terminal, rewards.step + g * bootstrap)
    y = path + g ** (k - 1) * last
    return y.clamp(rewards.r_min_bar, rewards.r_max)


@dataclass
class TrainOutcome:
    """What a training run kept."""

    manifest: dict | None
    """The saved artifact's manifest; None when nothing was saved."""
    path: Path | None
    """Where it was saved."""
    interrupted: bool
    note: str
    """One sentence for the person: what was saved where, or why nothing was."""


def train_values(
    config: TrainConfig,
    out: str | Path,
    on_progress: Callable[[Progress], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    overwrite: bool = False,
    fallback: str | Path | None = None,
    on_status: Callable[[str], None] | None = None,
) -> TrainOutcome:
    """Train the base tasks of ``config.world`` and write the artifact to ``out``.

    ``out`` may hold an artifact only with ``overwrite``, and it is then replaced only by a network whose evaluated
    lowest base-task success is at least the one recorded there; otherwise the new artifact goes to ``fallback``
    (or is not saved). The folder is written beside ``out`` and renamed into place, so an interruption never leaves
    a half-written artifact.

    A KeyboardInterrupt (or ``should_stop``) stops training: with no update yet nothing is saved; otherwise the
    better of the best evaluated checkpoint and the current network is evaluated on ``config.eval_episodes``
    episodes per task (the short evaluation) and saved as above, and the manifest says training was interrupted."""
    out = Path(out)
    if is_occupied(out) and not overwrite:
        raise InvalidInput(f"{out} already exists: choose a new --out, or pass --overwrite to replace it with "
                           "a checkpoint at least as good")
    if config.all_actions and config.n_step != 1:
        raise ValueError("all_actions trains one-step targets: set n_step to 1")
    if config.threads:
        torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    eval_rng = np.random.default_rng(config.seed + 1_000_003)
    voc = vocabulary(config.world)
    net = build_network(config.network, voc)
    if config.network.arch == "appendix-a":
        raise ValueError("training runs the 'egocentric' or 'value-iteration' network; 'appendix-a' is provided for comparison only")
    planning = isinstance(net, ValueIterationNet)
    if planning and not config.all_actions:
        raise ValueError("the value-iteration network trains every action of a state: set all_actions")
    if planning and config.network.gamma != config.rewards.gamma:
        raise ValueError(f"the network's discount {config.network.gamma} is not the rewards' {config.rewards.gamma}")
    previous = None
    if config.init_from:
        from safetensors.torch import load_file

        net.load_state_dict(load_file(str(Path(config.init_from) / "values.safetensors")))
        previous = json.loads((Path(config.init_from) / "manifest.json").read_text())
    target = copy.deepcopy(net)
    for p in target.parameters():
        p.requires_grad_(False)
    opt = torch.optim.Adam(net.parameters(), lr=config.lr)
    tiles = default_tiles(config.world, config.network.tile_size)
    member = torch.tensor(voc.membership())  # (T, G)
    twins = twin_goals(voc)
    n_tasks, n_goals = len(voc.tokens), len(voc.goals)

    probe = value_probe(config.world, config.rewards, np.random.default_rng(config.seed + 2_000_003))
    envs = VecWorld(config.world, config.n_envs, rng)
    replay = Replay(config.buffer_size)
    pending: list[list[tuple[np.ndarray, int, bool]]] = [[] for _ in range(config.n_envs)]
    visited: list[set[tuple[int, ...]]] = [set() for _ in range(config.n_envs)]  # poses of each running episode
    greedy = np.arange(config.n_envs) < config.greedy_envs
    goal_buffer = np.zeros(n_goals, dtype=bool)
    # The behaviour policy pursues each episode's mission (its goal object) under a random base task containing it.
    behaviour_goal = np.zeros(config.n_envs, dtype=np.int64)
    behaviour_task = np.zeros(config.n_envs, dtype=np.int64)

    def _set_mission(i: int, scene) -> None:
        g = voc.goal_index[scene.goal_object.desc]
        tasks = np.flatnonzero(member[:, g].numpy())
        behaviour_goal[i], behaviour_task[i] = g, int(tasks[rng.integers(len(tasks))])

    for i in range(config.n_envs):  # the first episodes, so that each world's mission is known
        _set_mission(i, envs.reset(i))

    total_updates = max(1, (config.env_steps - config.warmup_steps) // config.n_envs)
    start = time.perf_counter()
    steps = updates = 0
    loss_value = float("nan")
    best: tuple[float, dict, dict] | None = None  # (min success, state dict, success)
    interrupted = False

    def epsilon() -> float:
        frac = min(1.0, steps / max(1, config.eps_fraction * config.env_steps))
        return config.eps_start + frac * (config.eps_end - config.eps_start)

    def evaluate(episodes: int) -> dict[str, float]:
        net.eval()
        result = base_task_success(net, voc, episodes, eval_rng, tiles)
        net.train()
        return result

    if previous is not None:
        start_success = evaluate(config.eval_episodes)
        best = (min(start_success.values()), copy.deepcopy(net.state_dict()), start_success)

    try:
        while steps < config.env_steps:
            if should_stop and should_stop():
                interrupted = True
                break
            pose = envs.pose()
            codes = envs.codes.copy()
            if steps < config.warmup_steps:
                actions = rng.integers(N_ACTIONS, size=config.n_envs)
            else:
                with torch.no_grad():
                    table = net.cell_features_of_tiles(tiles)
                    cells = table[torch.as_tensor(agent_codes(config.world, codes, pose))]
                    q = net.forward_cells(cells, torch.as_tensor(pose), torch.as_tensor(behaviour_goal))
                    q = q[torch.arange(config.n_envs), torch.as_tensor(behaviour_task), torch.arange(config.n_envs)]
                    actions = q.argmax(-1).numpy()
                explore = rng.random(config.n_envs) < epsilon()
                if steps >= config.eps_fraction * config.env_steps:
                    explore &= ~greedy
                actions = np.where(explore, rng.integers(N_ACTIONS, size=config.n_envs), actions)
            picked, timeout = envs.step(actions)
            next_pose = envs.pose()
            for i in range(config.n_envs):
                key = tuple(pose[i])
                pending[i].append((pose[i], int(actions[i]), key in visited[i]))
                visited[i].add(key)
                if picked[i] >= 0 or timeout[i] or len(pending[i]) == config.n_step:
                    flush = len(pending[i]) if (picked[i] >= 0 or timeout[i]) else 1
                    for j in range(flush):
                        p_pose, p_action, p_revisit = pending[i][j]
                        replay.add(codes[i], p_pose, p_action, next_pose[i], int(picked[i]), len(pending[i]) - j, p_revisit)
                    del pending[i][:flush]
            steps += config.n_envs
            for i in np.flatnonzero((picked >= 0) | timeout):
                if picked[i] >= 0:
                    goal_buffer[picked[i]] = True
                _set_mission(int(i), envs.reset(int(i)))
                visited[i].clear()
            if steps < config.warmup_steps:
                continue

            # one update
            frac = min(1.0, updates / total_updates)
            for group in opt.param_groups:
                group["lr"] = config.lr_final + 0.5 * (config.lr - config.lr_final) * (1 + math.cos(math.pi * frac))
            idx = replay.sample(config.batch_size, config.pickup_fraction, rng, config.noop_fraction, config.revisit_fraction)
            b_codes, b_pose = replay.codes[idx], replay.pose[idx]
            goals_np = select_goals(b_codes, goal_buffer, config.goals_per_state, rng, twins if config.twin_goals else None)
            if config.all_actions:
                # every action from each replayed state: the world is stepped once per action from it
                b = len(idx)
                t_codes = np.repeat(b_codes, N_ACTIONS, axis=0)
                t_pose = np.repeat(b_pose, N_ACTIONS, axis=0)
                t_action = np.tile(np.arange(N_ACTIONS), b)
                t_next, t_picked = step_layouts(t_codes, t_pose, t_action)
                t_goals, t_nsteps = np.repeat(goals_np, N_ACTIONS, axis=0), np.ones(len(t_codes), dtype=np.int64)
            else:
                t_codes, t_next = b_codes, replay.next_pose[idx]
                t_action, t_picked, t_goals, t_nsteps = replay.action[idx], replay.picked[idx], goals_np, replay.nsteps[idx]
            goals, t_goals = torch.as_tensor(goals_np), torch.as_tensor(t_goals)
            if planning:
                tasks = _sample_tasks(member.numpy(), goals_np, config.other_tasks, rng) if config.other_tasks is not None else None
                layout = torch.as_tensor(b_codes.astype(np.int64))  # no agent: its cell is read as floor
                loss = _planning_loss(net, target, tiles, layout, b_pose, t_next, t_picked, goals, member, config.rewards,
                                      tasks, config.model_loss)
            else:
                cur = torch.as_tensor(agent_codes(config.world, b_codes, b_pose))
                loss = _mlp_loss(net, target, tiles, config, member, cur, b_pose, t_codes, t_next, t_action, t_picked,
                                 goals, t_goals, t_nsteps, len(idx), n_tasks)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
            opt.step()
            with torch.no_grad():
                for p, tp in zip(net.parameters(), target.parameters()):
                    tp.lerp_(p, config.tau)
            updates += 1
            loss_value = float(loss.detach())

            success = error = None
            if updates % config.eval_every == 0:
                success = evaluate(config.eval_episodes)
                error = value_error(net, probe, tiles)
                worst = min(success.values())
                if best is None or worst >= best[0]:
                    best = (worst, copy.deepcopy(net.state_dict()), success)
            if on_progress and (success is not None or updates % 50 == 0):
                on_progress(Progress(steps, updates, epsilon(), loss_value, success, time.perf_counter() - start, error))
            if success is not None and min(success.values()) >= config.stop_success:
                break
    except KeyboardInterrupt:
        interrupted = True

    # Keep the better of the best periodic checkpoint and the final network, then measure it on fresh episodes.
    wall = time.perf_counter() - start
    if interrupted and updates == 0 and previous is None:
        return TrainOutcome(None, None, True, "interrupted before the first update: nothing was saved")
    if on_status:
        on_status(f"evaluating the network ({config.eval_episodes} episodes per task)")
    final_periodic = evaluate(config.eval_episodes) if updates else None
    if best is not None and (final_periodic is None or min(final_periodic.values()) < best[0]):
        net.load_state_dict(best[1])
    final_episodes = config.eval_episodes if interrupted else config.final_eval_episodes
    if on_status and updates:
        on_status(f"final evaluation ({final_episodes} episodes per task)")
    final = evaluate(final_episodes) if updates else None
    manifest = {
        "kind": "values",
        "schema_version": SCHEMA_VERSION,
        "world": config.world,
        "tokens": list(voc.tokens),
        "goals": [g.as_dict() for g in voc.goals],
        "observation": {"type": "rgb", "tile_size": config.network.tile_size, "frame": [GRID_SIZE * config.network.tile_size] * 2 + [3], "egocentric": config.network.arch == "egocentric"},
        "network": asdict(config.network),
        "config": asdict(config),
        "seed": config.seed,
        "env_steps": steps,
        "updates": updates,
        "wall_time_s": round(wall, 1),
        "interrupted": interrupted,
        # a continued training records where it started from, and the totals of the whole chain
        "previous": _summary(previous) if previous else None,
        "total_env_steps": steps + _chain_total(previous, "env_steps"),
        "total_updates": updates + _chain_total(previous, "updates"),
        "total_wall_time_s": round(wall + _chain_total(previous, "wall_time_s"), 1),
        "metrics": {
            "base_task_success": final,
            "episodes_per_task": final_episodes,
            "min_base_task_success": min(final.values()) if final else None,
            "value_error_exact": round(value_error(net, probe, tiles), 5),
        },
        "versions": {"robotask": _version(), "torch": torch.__version__, "python": platform.python_version()},
    }
    return _place(net, manifest, out, overwrite, fallback, interrupted)


def _place(net, manifest: dict, out: Path, overwrite: bool, fallback: str | Path | None, interrupted: bool) -> TrainOutcome:
    """Save where the rules allow: ``out`` if it is new, or holds a no better artifact and ``overwrite`` is set."""
    new = manifest["metrics"]["min_base_task_success"]
    old = recorded_metric(out, "min_base_task_success") if out.exists() else None
    how = "interrupted; " if interrupted else ""
    if old is None or (new is not None and new >= old):
        sealed = save_artifact(net, manifest, out)
        verb = "replaced" if old is not None else "saved"
        return TrainOutcome(sealed, out, interrupted, f"{how}{verb} {out}" + (f" (lowest task {new:.1%})" if new is not None else ""))
    worse = f"its lowest task {new:.1%} is below the {old:.1%} of {out}" if new is not None else "it was never evaluated"
    if fallback is None:
        return TrainOutcome(None, None, interrupted, f"{how}kept {out}: {worse}; nothing was saved")
    sealed = save_artifact(net, manifest, fallback)
    return TrainOutcome(sealed, Path(fallback), interrupted, f"{how}kept {out}: {worse}; saved the new network to {fallback}")


def _mlp_loss(net, target, tiles, config: TrainConfig, member, cur, b_pose, t_codes, t_next, t_action, t_picked,
              goals, t_goals, t_nsteps, b: int, n_tasks: int) -> torch.Tensor:
    """Double-DQN loss of the agent-centred network: the next states are evaluated as frames of their own."""
    nxt = torch.as_tensor(agent_codes(config.world, t_codes, t_next))
    with torch.no_grad():
        q_next_online = net.forward_cells(net.cell_features_of_tiles(tiles)[nxt], torch.as_tensor(t_next), t_goals)
        q_next_target = target.forward_cells(target.cell_features_of_tiles(tiles)[nxt], torch.as_tensor(t_next), t_goals)
        best_a = q_next_online.argmax(-1, keepdim=True)
        bootstrap = q_next_target.gather(-1, best_a).squeeze(-1)
        y = _targets(config.rewards, member, t_goals, torch.as_tensor(t_picked), torch.as_tensor(t_nsteps), bootstrap)
    q = net.forward_cells(net.cell_features_of_tiles(tiles)[cur], torch.as_tensor(b_pose), goals)
    if config.all_actions:
        q_sa, y = q, y.view(b, N_ACTIONS, n_tasks, -1).permute(0, 2, 3, 1)
    else:
        act = torch.as_tensor(t_action)[:, None, None, None].expand(-1, n_tasks, goals.shape[1], 1)
        q_sa = q.gather(-1, act).squeeze(-1)
    return F.smooth_l1_loss(q_sa, y)


def _sample_tasks(member: np.ndarray, goals: np.ndarray, others: int, rng: np.random.Generator) -> torch.Tensor:
    """(B, G, T') task indices per (state, goal): every task the goal belongs to (the same number for every goal),
    then ``others`` tasks it does not belong to, at random."""
    m = member[:, goals].transpose(1, 2, 0)  # (B, G, T)
    # random keys below 1 for non-member tasks and above 1 for member tasks: sorting puts members first
    keys = rng.random(m.shape) + 2 * m
    order = np.argsort(-keys, axis=-1)
    return torch.as_tensor(order[..., : int(m[0, 0].sum()) + others])


def _planning_loss(net, target, tiles, layout, b_pose, t_next, t_picked, goals, member, rewards: RewardConfig,
                   tasks: torch.Tensor | None, model_loss: float) -> torch.Tensor:
    """The loss of the value-iteration network on replayed states: double-DQN on every action, plus (weighted by
    ``model_loss``) what each state's transitions show about the map in front of the agent: whether a step forward
    moved it, whether a pickup picked something up, and the terminal rewards that brought.

    The values of a layout's every pose come from one recurrence, so each state's next states (one per action) are
    read from the map of its own layout instead of being evaluated as frames of their own. ``tasks`` (B, G, T'):
    train only these tasks of each goal."""
    b = len(layout)
    pose = torch.as_tensor(b_pose)
    next_pose = torch.as_tensor(t_next).view(b, N_ACTIONS, 3)
    v, m = net.value_map(net.cell_features_of_tiles(tiles)[layout], goals, tasks)
    q = net.values_at(v, m, pose[:, None])[:, 0]  # (B, T', K, A)
    with torch.no_grad():
        q_next_online = net.values_at(v.detach(), {k: t.detach() for k, t in m.items()}, next_pose)  # (B, A, T', K, A')
        vt, mt = target.value_map(target.cell_features_of_tiles(tiles)[layout], goals, tasks)
        q_next_target = target.values_at(vt, mt, next_pose)
        bootstrap = q_next_target.gather(-1, q_next_online.argmax(-1, keepdim=True)).squeeze(-1)  # (B, A, T', K)
        in_task = None if tasks is None else member[tasks, goals[:, :, None]].permute(0, 2, 1)  # (B, T', K)
        picked = torch.as_tensor(t_picked)
        y = _targets(rewards, member, goals.repeat_interleave(N_ACTIONS, dim=0), picked,
                     torch.ones(b * N_ACTIONS, dtype=torch.long), bootstrap.flatten(0, 1),
                     None if in_task is None else in_task.repeat_interleave(N_ACTIONS, dim=0))
        y = y.view(b, N_ACTIONS, *y.shape[1:])  # (B, A, T', K)
        picked = picked.view(b, N_ACTIONS)
    # what the transitions show about the map (see above)
    ar = torch.arange(b)
    front = net.front_cell.flatten()[net.pose_rows(pose)]
    moved = (next_pose[:, FORWARD, :2] != pose[:, :2]).any(-1).float()
    got = (picked[:, PICKUP] >= 0)
    aux = F.binary_cross_entropy_with_logits(m["passable_logit"][ar, front], moved)
    aux = aux + F.binary_cross_entropy_with_logits(m["holds_logit"][ar, front], got.float())
    if got.any():
        r = m["reward"][ar, :, :, front]  # (B, K, T')
        aux = aux + F.smooth_l1_loss(r[got], y[:, PICKUP].permute(0, 2, 1)[got])  # a pickup's target is its terminal reward
    return F.smooth_l1_loss(q, y.permute(0, 2, 3, 1)) + model_loss * aux


def _chain_total(previous: dict | None, key: str) -> float:
    """``key`` summed over the trainings a continued training started from (0 for a fresh one)."""
    if previous is None:
        return 0
    return previous.get(f"total_{key}", previous[key])


def _summary(manifest: dict) -> dict:
    keys = ("config", "env_steps", "updates", "wall_time_s", "interrupted", "metrics", "previous")
    return {k: manifest.get(k) for k in keys}


def _version() -> str:
    from robotask import __version__

    return __version__
