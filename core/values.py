"""Extended value functions: the network, composition on tensors, policy, satisfiable goals, artifacts.

Value tensors are shaped ``[..., task, goal, action]`` for the base tasks and ``[..., goal, action]`` once
composed. Composition never retrains: AND = min, OR = max, NOT = Q_upper + Q_lower - Q, where the bounding
tasks are derived from the base tasks (every object has exactly one type, so the OR of the type tasks is the
task of all goals and their AND the task of none).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from robotask.core.artifacts import check_fields, check_header, read_manifest, write_artifact
from robotask.core.attributes import Vocabulary, vocabulary
from robotask.core.errors import ArtifactError
from robotask.core.expr import And, Expr, Not, Or, Token
from robotask.core.planner import DIR_VEC
from robotask.core.world import GRID_SIZE, agent_tile_code, render_frames, tile_table

SCHEMA_VERSION = 1
N_ACTIONS = 4  # left, right, forward, pickup: drop is used only by the scripted correction step


# --- composition -----------------------------------------------------------------------------------------------


def q_and(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return torch.minimum(a, b)


def q_or(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return torch.maximum(a, b)


def q_not(q: torch.Tensor, upper: torch.Tensor, lower: torch.Tensor) -> torch.Tensor:
    return upper + lower - q


def bounds(q_tasks: torch.Tensor, voc: Vocabulary, tasks: tuple[int, ...] | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """(Q_upper, Q_lower) derived from the type tasks of ``q_tasks`` ``[..., task, goal, action]`` (``tasks``: the
    base tasks its task axis holds, as :func:`compose` takes them)."""
    types = [_task_slot(voc.tokens.index(t), tasks) for t, c in voc.token_class.items() if c == "type"]
    q_types = q_tasks[..., types, :, :]
    return q_types.max(dim=-3).values, q_types.min(dim=-3).values


def expression_tasks(expr: Expr, voc: Vocabulary) -> tuple[int, ...]:
    """The base tasks (token indices, ascending) whose values composing ``expr`` reads: its tokens, and the type
    tasks that bound NOT. Evaluating only these gives the same composed values for less work."""
    names: set[str] = set()
    negated = False

    def walk(e: Expr) -> None:
        nonlocal negated
        if isinstance(e, Token):
            names.add(e.name)
        elif isinstance(e, Not):
            negated = True
            walk(e.operand)
        else:
            for o in e.operands:
                walk(o)

    walk(expr)
    if negated:
        names.update(t for t, c in voc.token_class.items() if c == "type")
    return tuple(sorted(voc.tokens.index(n) for n in names))


def _task_slot(task: int, tasks: tuple[int, ...] | None) -> int:
    if tasks is None:
        return task
    try:
        return tasks.index(task)
    except ValueError:
        raise ValueError(f"the values hold tasks {tasks}, not task {task} that the expression needs") from None


def compose(expr: Expr, q_tasks: torch.Tensor, voc: Vocabulary, tasks: tuple[int, ...] | None = None) -> torch.Tensor:
    """The extended values ``[..., goal, action]`` of ``expr`` composed from base-task values. ``tasks``: the base
    tasks (token indices) that the task axis of ``q_tasks`` holds, in order (default: all of them); it must hold
    :func:`expression_tasks` of ``expr``."""
    upper_lower: list[tuple[torch.Tensor, torch.Tensor]] = []

    def ev(e: Expr) -> torch.Tensor:
        if isinstance(e, Token):
            return q_tasks[..., _task_slot(voc.tokens.index(e.name), tasks), :, :]
        if isinstance(e, Not):
            if not upper_lower:
                upper_lower.append(bounds(q_tasks, voc, tasks))
            return q_not(ev(e.operand), *upper_lower[0])
        parts = [ev(o) for o in e.operands]
        op = q_and if isinstance(e, And) else q_or
        out = parts[0]
        for p in parts[1:]:
            out = op(out, p)
        return out

    if not isinstance(e := expr, (Token, Not, And, Or)):
        raise TypeError(f"not an expression: {e!r}")
    return ev(expr)


def policy(q: torch.Tensor) -> torch.Tensor:
    """The greedy action ``argmax_a max_g Q[g, a]`` of composed values ``[..., goal, action]``."""
    return q.max(dim=-2).values.argmax(dim=-1)


def untried_best(values: torch.Tensor, tried: set[int]) -> int:
    """The greedy action of action values (action,), unless it was already taken from this state: the world is
    deterministic, so repeating it would repeat the same loop until the steps run out. Then the best action not yet
    taken from here (ties: the lower action)."""
    best = int(values.argmax())
    if best not in tried:
        return best
    order = sorted(range(len(values)), key=lambda a: -float(values[a]))
    return next((a for a in order if a not in tried), best)


def satisfiable(q: torch.Tensor) -> torch.Tensor:
    """The Boolean mask of satisfiable goals ``max_a Q[g, a] > 0`` of composed values ``[..., goal, action]``."""
    return q.max(dim=-1).values > 0


# --- the network -----------------------------------------------------------------------------------------------


@dataclass
class NetworkConfig:
    """Architecture of the value network."""

    arch: str = "egocentric"
    """'egocentric' (per-cell encoder, agent-centred canvas, goal-conditioned MLP), 'value-iteration' (per-cell
    encoder, a learned map and a Bellman recurrence over it) or 'appendix-a' (the thesis' CNN)."""
    tile_size: int = 8
    """Pixels per grid cell of the RGB frame the network sees (12 gives the thesis' 84x84x3)."""
    cell_channels: int = 32
    """Channels of the per-cell convolution (kernel = stride = tile size)."""
    cell_features: int = 16
    """Features per cell after the 1x1 layer."""
    context_channels: int = 8
    """Goal-independent channels per canvas cell."""
    goal_channels: int = 4
    """Goal-specific channels per canvas cell (a learned linear map per goal: multiplicative conditioning)."""
    hidden: int = 128
    """Width of the two hidden layers."""
    conv_layers: int = 0
    """3x3 conv layers over each (state, goal) canvas of context and goal channels before the hidden layers
    (0: the canvas goes straight into the hidden layer)."""
    conv_channels: int = 16
    """Channels of those conv layers."""
    iterations: int = 16
    """'value-iteration': steps of the recurrence (the longest path it plans, in actions)."""
    gamma: float = 0.97
    """'value-iteration': the discount of the recurrence (training requires the rewards' discount)."""


CANVAS = 2 * (GRID_SIZE - 3) + 1  # offsets -4..4 cover every cell of the room from any agent cell


def _egocentric_index() -> torch.Tensor:
    """For each agent pose (x, y, dir), the grid cell (x * GRID_SIZE + y, or the padding row) at each canvas cell,
    the canvas centred on the agent and rotated so that the agent faces up."""
    pad = GRID_SIZE * GRID_SIZE
    index = torch.full((GRID_SIZE, GRID_SIZE, 4, CANVAS * CANVAS), pad, dtype=torch.long)
    c = CANVAS // 2
    for x in range(GRID_SIZE):
        for y in range(GRID_SIZE):
            for d in range(4):
                fx, fy = DIR_VEC[d]
                rx, ry = DIR_VEC[(d + 1) % 4]
                for i in range(CANVAS):
                    for j in range(CANVAS):
                        ahead, right = c - i, j - c
                        wx, wy = x + ahead * fx + right * rx, y + ahead * fy + right * ry
                        if 0 <= wx < GRID_SIZE and 0 <= wy < GRID_SIZE:
                            index[x, y, d, i * CANVAS + j] = wx * GRID_SIZE + wy
    return index


class EgocentricValueNet(nn.Module):
    """Q[task, goal, action] from the RGB frame: a per-cell encoder (conv with kernel = stride = tile), the cells
    arranged on a canvas centred on the agent and rotated to its heading, goal-conditioned per-cell features, and
    an MLP with one output per base task and action."""

    def __init__(self, config: NetworkConfig, n_tasks: int, n_goals: int) -> None:
        super().__init__()
        self.config, self.n_tasks, self.n_goals = config, n_tasks, n_goals
        t, f = config.tile_size, config.cell_features
        self.cell = nn.Sequential(
            nn.Conv2d(3, config.cell_channels, t, stride=t), nn.ReLU(), nn.Conv2d(config.cell_channels, f, 1), nn.ReLU()
        )
        self.context = nn.Linear(f, config.context_channels)
        self.goal_maps = nn.Parameter(torch.randn(n_goals, config.goal_channels, f) / f**0.5)
        self.goal_bias = nn.Parameter(torch.zeros(n_goals, config.goal_channels))
        cells = CANVAS * CANVAS
        self.fc_context = nn.Linear(cells * config.context_channels, config.hidden)
        self.fc_goal = nn.Linear(cells * config.goal_channels, config.hidden, bias=False)
        layers: list[nn.Module] = []
        channels = config.context_channels + config.goal_channels
        for _ in range(config.conv_layers):
            layers += [nn.Conv2d(channels, config.conv_channels, 3, padding=1), nn.ReLU()]
            channels = config.conv_channels
        self.conv = nn.Sequential(*layers) if layers else None
        if self.conv is not None:
            self.fc_conv = nn.Linear(cells * channels, config.hidden, bias=False)
        # which goal: without it the hidden layer knows where the goal is but not what it is, and the task heads
        # cannot tell a goal of their task from another
        self.goal_embedding = nn.Embedding(n_goals, config.hidden)
        self.fc2 = nn.Linear(config.hidden, config.hidden)
        self.out = nn.Linear(config.hidden, n_tasks * N_ACTIONS)
        self.register_buffer("ego_index", _egocentric_index(), persistent=False)

    def cell_features_of_frames(self, frames: torch.Tensor) -> torch.Tensor:
        """(B, H, W, 3) uint8 frames -> (B, GRID_SIZE * GRID_SIZE, F), cells ordered x * GRID_SIZE + y."""
        # kernel = stride = tile: the first conv is one matrix product over each cell's pixels (the same function
        # as the conv, several times faster on small batches)
        t, b = self.config.tile_size, len(frames)
        patches = frames.reshape(b, GRID_SIZE, t, GRID_SIZE, t, 3).permute(0, 3, 1, 5, 2, 4)  # (B, x, y, 3, t, t)
        conv, pointwise = self.cell[0], self.cell[2]
        x = patches.reshape(b * GRID_SIZE * GRID_SIZE, -1).float() / 255.0
        h = torch.relu(F.linear(x, conv.weight.flatten(1), conv.bias))
        feats = torch.relu(F.linear(h, pointwise.weight.flatten(1), pointwise.bias))
        return feats.view(b, GRID_SIZE * GRID_SIZE, -1)

    def cell_features_of_tiles(self, tiles: torch.Tensor) -> torch.Tensor:
        """The same encoder on single tiles (N, t, t, 3) -> (N, F): a frame's cell features are its tiles'."""
        return self.cell(tiles.permute(0, 3, 1, 2).float() / 255.0).flatten(1)

    def forward_cells(self, cells: torch.Tensor, pose: torch.Tensor, goals: torch.Tensor | None = None) -> torch.Tensor:
        """Values from cell features (B, 49, F) and agent poses (B, 3) -> (B, task, goal, action).

        ``goals`` selects goal indices: None (all), (K,) for every sample, or (B, K) per sample."""
        b = len(cells)
        padded = torch.cat([cells, cells.new_zeros(b, 1, cells.shape[-1])], dim=1)
        idx = self.ego_index[pose[:, 0], pose[:, 1], pose[:, 2]]  # (B, cells)
        canvas = torch.gather(padded, 1, idx.unsqueeze(-1).expand(-1, -1, cells.shape[-1]))  # (B, P, F)
        ctx = torch.relu(self.context(canvas)).flatten(1)  # (B, P*k)
        if goals is None:
            goals = torch.arange(self.n_goals, device=cells.device)
        if goals.dim() == 1:
            maps, bias = self.goal_maps[goals], self.goal_bias[goals]
            z = torch.relu(torch.einsum("bpf,gkf->bgpk", canvas, maps) + bias[None, :, None, :])  # (B, G, P, k)
            ident = self.goal_embedding(goals)[None]
        else:  # per-sample goals (B, K)
            z = torch.relu(torch.einsum("bpf,bgkf->bgpk", canvas, self.goal_maps[goals]) + self.goal_bias[goals][:, :, None, :])
            ident = self.goal_embedding(goals)
        pre = self.fc_context(ctx)[:, None, :] + self.fc_goal(z.flatten(2)) + ident
        if self.conv is not None:
            g = z.shape[1]
            planes = torch.cat([ctx.view(b, 1, CANVAS * CANVAS, -1).expand(-1, g, -1, -1), z], dim=-1)  # (B, G, P, c)
            planes = planes.reshape(b * g, CANVAS, CANVAS, -1).permute(0, 3, 1, 2)
            pre = pre + self.fc_conv(self.conv(planes).flatten(1)).view(b, g, -1)
        h = torch.relu(pre)
        h = torch.relu(self.fc2(h))
        q = self.out(h).view(b, -1, self.n_tasks, N_ACTIONS)
        return q.permute(0, 2, 1, 3)

    def forward(self, frames: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        return self.forward_cells(self.cell_features_of_frames(frames), pose)


INTERIOR = [x * GRID_SIZE + y for x in range(1, GRID_SIZE - 1) for y in range(1, GRID_SIZE - 1)]
"""The cells the agent can stand on (the room's walls surround them)."""


def _front_index() -> tuple[torch.Tensor, torch.Tensor]:
    """For each heading and interior cell (4, interior): the grid cell in front, and the interior slot in front
    (``interior`` where it is a wall)."""
    n = len(INTERIOR)
    cell = torch.zeros(4, n, dtype=torch.long)
    slot = torch.zeros(4, n, dtype=torch.long)
    for d, (dx, dy) in enumerate(DIR_VEC):
        for i, c in enumerate(INTERIOR):
            ahead = (c // GRID_SIZE + dx) * GRID_SIZE + c % GRID_SIZE + dy
            cell[d, i] = ahead
            slot[d, i] = INTERIOR.index(ahead) if ahead in INTERIOR else n
    return cell, slot


class ValueIterationNet(nn.Module):
    """Q[task, goal, action] from the RGB frame by a value-iteration network: the per-cell encoder reads a map from
    the frame (how passable each cell is, whether it holds an object, and the terminal reward of picking that object
    up for each task and goal), and ``iterations`` steps of a Bellman recurrence over every pose of the room turn it
    into values. The map and the step reward are learned; the recurrence only knows what the four actions do to a
    pose (turn, move to the cell in front, pick up what is in front).

    The agent stands on floor, so its own cell is read as the floor tile: the map of a layout is then exactly the
    same from every pose, and one recurrence gives the values of all of them (training reads the next states'
    values from it; acting in an unchanged room needs no second recurrence)."""

    def __init__(self, config: NetworkConfig, n_tasks: int, n_goals: int) -> None:
        super().__init__()
        self.config, self.n_tasks, self.n_goals, self.gamma = config, n_tasks, n_goals, config.gamma
        t, f = config.tile_size, config.cell_features
        self.cell = nn.Sequential(
            nn.Conv2d(3, config.cell_channels, t, stride=t), nn.ReLU(), nn.Conv2d(config.cell_channels, f, 1), nn.ReLU()
        )
        self.passable = nn.Linear(f, 1)
        self.holds_object = nn.Linear(f, 1)
        # the terminal reward of picking up each cell's object, per goal and task: a linear read-out of the cell
        self.reward_maps = nn.Parameter(torch.randn(n_goals, n_tasks, f) * 0.01)
        self.reward_bias = nn.Parameter(torch.zeros(n_goals, n_tasks))
        self.step_reward = nn.Parameter(torch.zeros(()))
        front_cell, front_slot = _front_index()
        self.register_buffer("front_cell", front_cell, persistent=False)
        self.register_buffer("floor_tile", torch.as_tensor(tile_table("two", t)[0]), persistent=False)
        # the poses after left, right and forward over the flattened (heading, interior) values (forward into a wall
        # points anywhere valid; ahead_open masks it out)
        n = len(INTERIOR)
        d, i = torch.arange(4).repeat_interleave(n), torch.arange(n).repeat(4)
        open_ = front_slot.flatten() < n
        ahead = torch.where(open_, d * n + front_slot.flatten().clamp(max=n - 1), d * n + i)
        self.register_buffer("neighbours", torch.cat([(d - 1) % 4 * n + i, (d + 1) % 4 * n + i, ahead]), persistent=False)
        self.register_buffer("ahead_open", open_.float().view(4, n), persistent=False)

    cell_features_of_frames = EgocentricValueNet.cell_features_of_frames
    cell_features_of_tiles = EgocentricValueNet.cell_features_of_tiles

    def without_agent(self, cells: torch.Tensor, pose: torch.Tensor, floor: torch.Tensor | None = None) -> torch.Tensor:
        """Cell features (B, 49, F) of frames with the agent's cell read as the floor it stands on (``floor``: the
        floor tile's features, where the caller has them)."""
        if floor is None:
            floor = self.cell_features_of_tiles(self.floor_tile[None])[0]
        at = torch.zeros(cells.shape[:2], dtype=torch.bool, device=cells.device)
        at[torch.arange(len(cells)), pose[:, 0] * GRID_SIZE + pose[:, 1]] = True
        return torch.where(at[..., None], floor, cells)

    def value_map(self, cells: torch.Tensor, goals: torch.Tensor | None = None, tasks: torch.Tensor | None = None):
        """The recurrence over every pose of layouts whose cell features (B, 49, F) show no agent (see
        :meth:`without_agent`): (values (B, G, T, 4, interior) after ``iterations - 1`` backups, the map the last
        backup needs). ``tasks`` (B, G, T'): only these tasks per goal (the task axis then has T' entries); every
        (task, goal) pair has a recurrence of its own, so training may sample a few."""
        m = self._map(cells, goals, tasks)
        shape, backups = m["pick_terminal"].shape, self.config.iterations - 1
        if not torch.is_grad_enabled():
            return torch.from_numpy(self._iterate_fast(self._fast_arrays(m), backups)).T.reshape(shape), m
        # start from the value of never picking anything up, so that the recurrence need not run that long
        v = (self.step_reward / (1 - self.gamma)).expand(shape)
        for _ in range(backups):
            v = self._backup(v, m)
        return v, m

    @torch.no_grad()
    def plan(self, cells: torch.Tensor, goals: torch.Tensor | None = None, tasks: torch.Tensor | None = None) -> torch.Tensor:
        """The values at every pose of layouts (cell features as :meth:`value_map` takes them), without
        gradients: (B, poses, task, goal, action), a pose's row given by :meth:`pose_rows`."""
        m = self._map(cells, goals, tasks)
        fast = self._fast_arrays(m)
        q = self._actions_fast(fast, self._iterate_fast(fast, self.config.iterations - 1))  # (poses, B*G*T, A)
        b, g, t = m["pick_terminal"].shape[:3]
        return torch.from_numpy(q).view(len(q), b, g, t, N_ACTIONS).permute(1, 0, 3, 2, 4)

    def _map(self, cells: torch.Tensor, goals: torch.Tensor | None, tasks: torch.Tensor | None) -> dict:
        """The map of layouts read from their cell features; see :meth:`value_map`."""
        b = len(cells)
        if goals is None:
            goals = torch.arange(self.n_goals, device=cells.device)
        if goals.dim() == 1:
            goals = goals[None].expand(b, -1)
        passable_logit, holds_logit = self.passable(cells).squeeze(-1), self.holds_object(cells).squeeze(-1)
        passable, holds = torch.sigmoid(passable_logit), torch.sigmoid(holds_logit)
        maps, bias = self.reward_maps[goals], self.reward_bias[goals]  # (B, G, T, F), (B, G, T)
        if tasks is not None:
            maps = torch.gather(maps, 2, tasks[..., None].expand(-1, -1, -1, maps.shape[-1]))
            bias = torch.gather(bias, 2, tasks)
        reward = torch.einsum("bcf,bgtf->bgtc", cells, maps) + bias[..., None]
        return {
            "passable_f": passable[:, self.front_cell][:, None, None],  # (B, 1, 1, 4, interior)
            "stay_unless_object": 1 - holds[:, self.front_cell][:, None, None],
            "pick_terminal": holds[:, self.front_cell][:, None, None] * reward[..., self.front_cell],
            # the map itself, for training on what transitions show of it
            "passable_logit": passable_logit, "holds_logit": holds_logit, "reward": reward,
        }

    def _moves(self, v: torch.Tensor, m: dict) -> tuple[torch.Tensor, ...]:
        """Action values of one backup of values (..., 4, interior): left, right, forward, pickup."""
        g, s = self.gamma, self.step_reward
        ahead = v.flatten(-2)[..., self.neighbours[2 * v.shape[-2] * v.shape[-1]:]].view(v.shape) * self.ahead_open
        stay = s + g * v
        forward = stay + g * m["passable_f"] * (ahead - v)
        pick = m["pick_terminal"] + m["stay_unless_object"] * stay
        return s + g * v.roll(1, dims=-2), s + g * v.roll(-1, dims=-2), forward, pick

    # The no-gradient recurrence: the arrays are small (poses x goals x tasks), so its cost is per operation, and
    # numpy's, into buffers allocated once, is a fraction of torch's. The poses are laid out along the first axis,
    # so that the gather of neighbouring poses copies rows; every array has the full shape, as broadcasting costs
    # more than the copy.

    def _fast_arrays(self, m: dict) -> dict[str, np.ndarray]:
        """What :meth:`_iterate_fast` and :meth:`_actions_fast` need of a map, as (poses, B * G * T) arrays."""
        shape = m["pick_terminal"].shape  # (B, G, T, 4, interior)
        states = shape[-2] * shape[-1]

        def rows(x: torch.Tensor) -> np.ndarray:
            return np.ascontiguousarray(x.expand(shape).reshape(-1, states).T.numpy())

        s, g = np.float32(self.step_reward), np.float32(self.gamma)
        p, stay_unless_object = rows(m["passable_f"]), rows(m["stay_unless_object"])
        return {
            "keep": 1 - p,
            "p_open": p * self.ahead_open.reshape(-1, 1).numpy(),  # walking into a wall reaches the padding value 0
            # pickup = terminal + stay_unless_object * (s + g v), as one multiply and one add
            "pick_base": rows(m["pick_terminal"]) + s * stay_unless_object,
            "pick_scale": g * stay_unless_object,
        }

    def _iterate_fast(self, fast: dict[str, np.ndarray], backups: int) -> np.ndarray:
        """``backups`` backups from the value of never picking anything up, without gradients: the values
        (poses, B * G * T) of :meth:`_backup` (up to float rounding) as max(s + gamma * max(left, right,
        (1 - p) v + p ahead), pickup) with one gather of the three neighbouring poses, stopping early once the values
        no longer change (every further backup would then give them again)."""
        s, g = np.float32(self.step_reward), np.float32(self.gamma)
        keep, p_open, pick_base, pick_scale = fast["keep"], fast["p_open"], fast["pick_base"], fast["pick_scale"]
        states = len(keep)
        v = np.full_like(keep, s / (1 - g))
        near = np.empty((3 * states, keep.shape[1]), np.float32)
        left, right, ahead = near[:states], near[states : 2 * states], near[2 * states :]
        neighbours = self.neighbours.numpy()
        forward, scratch, new = np.empty_like(v), np.empty_like(v), np.empty_like(v)
        for _ in range(backups):
            v.take(neighbours, axis=0, out=near)
            np.multiply(keep, v, out=forward)
            forward += np.multiply(p_open, ahead, out=scratch)
            np.maximum(left, right, out=new)
            np.maximum(new, forward, out=new)
            new *= g
            new += s
            np.multiply(pick_scale, v, out=scratch)
            scratch += pick_base
            np.maximum(new, scratch, out=new)
            if new.tobytes() == v.tobytes():  # bit-equal (the fastest test of these small arrays)
                break
            v, new = new, v
        return v

    def _actions_fast(self, fast: dict[str, np.ndarray], v: np.ndarray) -> np.ndarray:
        """The last backup's action values (poses, B * G * T, action) of values from :meth:`_iterate_fast` (the
        same values as :meth:`_moves`)."""
        s, g = np.float32(self.step_reward), np.float32(self.gamma)
        states = len(v)
        near = v.take(self.neighbours.numpy(), axis=0)
        q = np.empty((*v.shape, N_ACTIONS), np.float32)
        q[..., 0] = s + g * near[:states]
        q[..., 1] = s + g * near[states : 2 * states]
        q[..., 2] = s + g * (fast["keep"] * v + fast["p_open"] * near[2 * states :])
        q[..., 3] = fast["pick_base"] + fast["pick_scale"] * v
        return q

    def _backup(self, v: torch.Tensor, m: dict) -> torch.Tensor:
        left, right, forward, pick = self._moves(v, m)
        return torch.maximum(torch.maximum(left, right), torch.maximum(forward, pick))

    def values_at(self, v: torch.Tensor, m: dict, poses: torch.Tensor) -> torch.Tensor:
        """The last backup at poses (B, P, 3) of each layout -> (B, P, task, goal, action) (the same values as
        :meth:`_moves`, computed at those poses only)."""
        n = len(INTERIOR)
        here = self.pose_rows(poses)  # (B, P)
        left, right, ahead = (self.neighbours[k * 4 * n + here] for k in range(3))
        flat = v.flatten(-2)  # (B, G, T, 4 * interior)

        def at(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:  # x (B, g, t, N) -> (B, g, t, P)
            return torch.gather(x, -1, idx[:, None, None, :].expand(*x.shape[:-1], -1))

        g, s = self.gamma, self.step_reward
        v_here = at(flat, here)
        stay = s + g * v_here
        move = g * at(m["passable_f"].flatten(-2), here)
        # walking into a wall reaches the padding value 0
        forward = stay + move * (at(flat, ahead) * self.ahead_open.flatten()[here][:, None, None, :] - v_here)
        pick = at(m["pick_terminal"].flatten(-2), here) + at(m["stay_unless_object"].flatten(-2), here) * stay
        q = torch.stack([s + g * at(flat, left), s + g * at(flat, right), forward, pick], dim=-1)  # (B, G, T, P, A)
        return q.permute(0, 3, 2, 1, 4)

    @staticmethod
    def pose_rows(pose):
        """The index of poses (..., 3) (x, y, heading on interior cells, a numpy array or a tensor) among the
        flattened (heading, interior cell) poses: the rows of :meth:`plan`, the entries of ``neighbours`` and of a
        flattened ``front_cell``."""
        slot = (pose[..., 0] - 1) * (GRID_SIZE - 2) + pose[..., 1] - 1
        return pose[..., 2] * len(INTERIOR) + slot

    def forward_cells(
        self, cells: torch.Tensor, pose: torch.Tensor, goals: torch.Tensor | None = None,
        tasks: torch.Tensor | None = None, floor: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Values from cell features (B, 49, F) and agent poses (B, 3) -> (B, task, goal, action); ``goals`` as
        :meth:`EgocentricValueNet.forward_cells` takes them; ``tasks`` (B, T') only these base tasks per sample
        (the task axis then has T' entries); ``floor`` as :meth:`without_agent` takes it."""
        if tasks is not None:
            k = self.n_goals if goals is None else goals.shape[-1]
            tasks = tasks[:, None, :].expand(-1, k, -1)
        cells = self.without_agent(cells, pose, floor)
        if not torch.is_grad_enabled():
            q = self.plan(cells, goals, tasks)
            return q[torch.arange(len(q)), self.pose_rows(pose)]
        v, m = self.value_map(cells, goals, tasks)
        return self.values_at(v, m, pose[:, None])[:, 0]

    def forward(self, frames: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        return self.forward_cells(self.cell_features_of_frames(frames), pose)


class AppendixANet(nn.Module):
    """The thesis' Appendix-A DQN (84x84x3 -> three conv layers -> 3136 -> 512), goal one-hot at the FC layer."""

    def __init__(self, config: NetworkConfig, n_tasks: int, n_goals: int) -> None:
        super().__init__()
        self.config, self.n_tasks, self.n_goals = config, n_tasks, n_goals
        self.conv = nn.Sequential(
            nn.Conv2d(3, 32, 8, stride=4), nn.ReLU(), nn.Conv2d(32, 64, 4, stride=2), nn.ReLU(),
            nn.Conv2d(64, 64, 3, stride=1), nn.ReLU(), nn.Flatten(),
        )
        self.fc = nn.Linear(3136 + n_goals, 512)
        self.out = nn.Linear(512, n_tasks * N_ACTIONS)

    def forward(self, frames: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        x = self.conv(frames.permute(0, 3, 1, 2).float() / 255.0)
        b, g = len(x), self.n_goals
        onehot = torch.eye(g, device=x.device).expand(b, g, g)
        h = torch.relu(self.fc(torch.cat([x[:, None, :].expand(b, g, -1), onehot], dim=-1)))
        return self.out(h).view(b, g, self.n_tasks, N_ACTIONS).permute(0, 2, 1, 3)


ARCHS = ("value-iteration", "egocentric", "appendix-a")


def build_network(config: NetworkConfig, voc: Vocabulary) -> nn.Module:
    if config.arch == "egocentric":
        return EgocentricValueNet(config, len(voc.tokens), len(voc.goals))
    if config.arch == "value-iteration":
        return ValueIterationNet(config, len(voc.tokens), len(voc.goals))
    if config.arch == "appendix-a":
        return AppendixANet(config, len(voc.tokens), len(voc.goals))
    raise ValueError(f"unknown network architecture {config.arch!r}")


# --- artifacts -------------------------------------------------------------------------------------------------


WEIGHTS, MANIFEST = "values.safetensors", "manifest.json"

NETWORK_RANGES = {
    "arch": lambda v: v in ARCHS,
    "tile_size": lambda v: 1 <= v <= 64,
    "cell_channels": lambda v: v >= 1, "cell_features": lambda v: v >= 1, "context_channels": lambda v: v >= 1,
    "goal_channels": lambda v: v >= 1, "hidden": lambda v: v >= 1, "conv_layers": lambda v: v >= 0,
    "conv_channels": lambda v: v >= 1, "iterations": lambda v: 2 <= v <= 1024, "gamma": lambda v: 0 < v <= 1,
}
"""What a manifest's ``network`` may hold (its types come from :class:`NetworkConfig`)."""


def check_values_manifest(manifest: dict, path: Path, world: str | None) -> str:
    """Validate a value-function manifest (kind, schema, world, network, vocabulary); returns its world."""
    found = check_header(manifest, path, "values", SCHEMA_VERSION, world)
    check_fields(manifest.get("network"), NetworkConfig, f"{path}: field 'network'", NETWORK_RANGES)
    voc = vocabulary(found)
    if manifest.get("tokens") != list(voc.tokens):
        raise ArtifactError(f"{path}: field 'tokens' does not match the {found}-attribute world's base tasks")
    if manifest.get("goals") != [g.as_dict() for g in voc.goals]:
        raise ArtifactError(f"{path}: field 'goals' does not match the {found}-attribute world's goals")
    if not isinstance(manifest.get("metrics", {}), dict):
        raise ArtifactError(f"{path}: field 'metrics' is not an object")
    return found


class ValueFunctions:
    """Loaded base-task value functions of one world: evaluate an observation once, then compose and act."""

    def __init__(self, net: nn.Module, voc: Vocabulary, manifest: dict) -> None:
        self.net, self.voc, self.manifest = net.eval(), voc, manifest
        self.tile_size = net.config.tile_size
        self._tile_features: torch.Tensor | None = None  # the encoder's features of every tile, once
        self._maps: OrderedDict[tuple[bytes, bytes, bytes], torch.Tensor] = OrderedDict()  # value-iteration values by layout

    @classmethod
    def load(cls, path: str | Path, world: str | None = None) -> ValueFunctions:
        """Load the artifact folder ``path``; refuse one made for another ``world`` or schema."""
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        path = Path(path)
        manifest = read_manifest(path, [WEIGHTS], "value-function")
        voc = vocabulary(check_values_manifest(manifest, path / MANIFEST, world))
        net = build_network(NetworkConfig(**manifest["network"]), voc)
        try:
            net.load_state_dict(load_file(str(path / WEIGHTS)))
        except (SafetensorError, RuntimeError, OSError, ValueError) as exc:  # wrong shapes or keys, or unreadable
            raise ArtifactError(f"corrupt weights {path / WEIGHTS}: {exc}") from None
        return cls(net, voc, manifest)

    def save(self, path: str | Path) -> None:
        save_artifact(self.net, self.manifest, path)

    @torch.inference_mode()
    def evaluate(
        self, frames: np.ndarray, pose: np.ndarray, goals: np.ndarray | None = None, tasks: np.ndarray | None = None
    ) -> torch.Tensor:
        """Base-task values ``[batch, task, goal, action]`` of RGB frames (B, H, W, 3) and agent poses (B, 3);
        ``goals`` (B, K) evaluates only those goal indices per frame (the goal axis then has K entries), ``tasks``
        (B, T') only those base tasks (the task axis then has T' entries, in that order)."""
        frames_t, pose_t = torch.as_tensor(frames), torch.as_tensor(pose, dtype=torch.long)
        goals_t = None if goals is None else torch.as_tensor(goals, dtype=torch.long)
        tasks_t = None if tasks is None else torch.as_tensor(tasks, dtype=torch.long)
        if isinstance(self.net, ValueIterationNet):  # it plans only the tasks asked for
            return self.net.forward_cells(self.net.cell_features_of_frames(frames_t), pose_t, goals_t, tasks_t, self._tiles()[0])
        if goals_t is None:
            return _select_tasks(self.net(frames_t, pose_t), tasks_t)
        return _select_tasks(self.net.forward_cells(self.net.cell_features_of_frames(frames_t), pose_t, goals_t), tasks_t)

    def composed(self, expr: Expr, frames: np.ndarray, pose: np.ndarray) -> torch.Tensor:
        """The values ``[batch, goal, action]`` of ``expr`` composed from frames and poses, evaluating only the base
        tasks it reads (:func:`expression_tasks`)."""
        tasks = expression_tasks(expr, self.voc)
        q = self.evaluate(frames, pose, tasks=np.tile(tasks, (len(frames), 1)))
        return compose(expr, q, self.voc, tasks)

    @torch.inference_mode()
    def evaluate_layouts(
        self, codes: np.ndarray, pos: np.ndarray, direction: np.ndarray, goals: np.ndarray | None = None,
        tasks: np.ndarray | None = None,
    ) -> torch.Tensor:
        """The values of the RGB frames of layouts (B, GRID_SIZE, GRID_SIZE) with the agent at ``pos`` facing
        ``direction`` (see :meth:`evaluate`).

        A frame is made of tiles and the encoder reads each tile on its own (kernel = stride = tile), so the
        network's cell features of a frame are looked up from those of the tiles: the same values as
        drawing the frame and encoding it (up to float rounding), without drawing it."""
        pose = np.concatenate([pos, direction[:, None]], axis=1)
        if isinstance(self.net, ValueIterationNet):
            return self._planned(codes, pose, goals, tasks)
        tasks_t = None if tasks is None else torch.as_tensor(tasks, dtype=torch.long)
        if not hasattr(self.net, "cell_features_of_tiles"):
            return self.evaluate(render_frames(self.voc.world, codes, pos, direction, self.tile_size), pose, goals, tasks)
        cells = codes.reshape(len(codes), GRID_SIZE, GRID_SIZE).astype(np.int64)  # a copy: the agent goes in next
        cells[np.arange(len(cells)), pos[:, 0], pos[:, 1]] = agent_tile_code(self.voc.world, 0) + direction
        features = self._tiles()[torch.from_numpy(cells.reshape(len(cells), -1))]
        pose_t = torch.as_tensor(pose, dtype=torch.long)
        q = self.net.forward_cells(features, pose_t, None if goals is None else torch.as_tensor(goals))
        return _select_tasks(q, tasks_t)

    def _planned(self, codes: np.ndarray, pose: np.ndarray, goals: np.ndarray | None, tasks: np.ndarray | None) -> torch.Tensor:
        """:meth:`evaluate_layouts` of the value-iteration network: one recurrence per distinct layout and (goals,
        tasks) asked for, whose values at every pose are kept for later requests about the same layout (a layout's
        map is the same from every pose, so an agent acting in an unchanged room reads its values from the
        recurrence it already has)."""
        net = self.net
        assert isinstance(net, ValueIterationNet)
        b = len(codes)
        codes = codes.reshape(b, -1)
        goals = np.broadcast_to(np.arange(net.n_goals), (b, net.n_goals)) if goals is None else np.asarray(goals, dtype=np.int64)
        tasks = np.broadcast_to(np.arange(net.n_tasks), (b, net.n_tasks)) if tasks is None else np.asarray(tasks, dtype=np.int64)
        keys = [(codes[i].tobytes(), goals[i].tobytes(), tasks[i].tobytes()) for i in range(b)]
        found = {k: self._maps[k] for k in keys if k in self._maps}
        new = list(dict.fromkeys(k for k in keys if k not in found))
        if new:
            first = {k: i for i, k in reversed(list(enumerate(keys)))}
            rows = [first[k] for k in new]
            g = torch.as_tensor(goals[rows])
            t = torch.as_tensor(tasks[rows])[:, None, :].expand(-1, g.shape[1], -1)
            everywhere = net.plan(self._tiles()[torch.as_tensor(codes[rows].astype(np.int64))], g, t)  # (new, poses, T', K, A)
            # a copy each, so that a kept layout does not hold on to the whole batch it came in
            found.update({k: everywhere[j].contiguous() for j, k in enumerate(new)})
        for k in keys:
            self._maps[k] = found[k]
            self._maps.move_to_end(k)
        while len(self._maps) > MAPS_KEPT:
            self._maps.popitem(last=False)
        rows = net.pose_rows(pose)
        return torch.stack([found[k][r] for k, r in zip(keys, rows.tolist())])

    def _tiles(self) -> torch.Tensor:
        if self._tile_features is None:
            self._tile_features = self.net.cell_features_of_tiles(torch.as_tensor(tile_table(self.voc.world, self.tile_size)))
        return self._tile_features


MAPS_KEPT = 1024
"""Recurrences (layout, goals, tasks) whose values a ValueFunctions object keeps (the least recently used go first)."""


def _select_tasks(q: torch.Tensor, tasks: torch.Tensor | None) -> torch.Tensor:
    """Values (B, task, goal, action) of the base tasks ``tasks`` (B, T') only, in that order."""
    if tasks is None:
        return q
    return torch.gather(q, 1, tasks[:, :, None, None].expand(-1, -1, *q.shape[2:]))


def save_artifact(net: nn.Module, manifest: dict, path: str | Path) -> dict:
    """Write weights and the sealed manifest (with checksums) as a new folder that replaces ``path`` at once;
    returns the sealed manifest."""
    from safetensors.torch import save_file

    state = {k: v.contiguous() for k, v in net.state_dict().items()}
    return write_artifact(Path(path), manifest, {WEIGHTS: lambda p: save_file(state, str(p))})


def default_tiles(world: str, tile_size: int) -> torch.Tensor:
    return torch.as_tensor(tile_table(world, tile_size))

