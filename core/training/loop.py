"""The training loop of the base tasks' extended value functions (deep Q-learning from the RGB frame).

One transition trains every base task and every goal in the goal buffer (DQN is off-policy and the extended
rewards of all (task, goal) pairs are known from the transition). The replay buffer stores compact layouts and
agent poses; the network sees the RGB frame, computed through its per-cell encoder (a frame's cell features are
exactly its tiles' features, so the encoder runs once per distinct tile instead of once per frame).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file

from robotask.core.artifacts import is_occupied, manifest_header, may_replace, read_manifest, versions
from robotask.core.dynamics import N_ACTIONS, step_layouts
from robotask.core.errors import InvalidInput
from robotask.core.ranges import Range, check_ranges
from robotask.core.training.config import LIMITS, TrainConfig
from robotask.core.training.diagnostics import base_task_success, value_error, value_probe
from robotask.core.training.losses import PlanningBatch, planning_loss, sample_tasks, select_goals, twin_goals
from robotask.core.training.replay import Replay
from robotask.core.training.vecworld import VecWorld, agent_codes
from robotask.core.values import SCHEMA_VERSION, WEIGHTS, build_network, default_tiles, save_artifact
from robotask.core.values.nets import NETWORK_RANGES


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
        raise InvalidInput(
            f"{out} already exists: choose a new --out, or pass --overwrite to replace it with "
            "a checkpoint at least as good"
        )
    # a continued training may take no steps: it measures and seals the network it starts from again
    steps = Range(0 if config.init_from else LIMITS["env_steps"].lo, LIMITS["env_steps"].hi)
    check_ranges(config, {**LIMITS, "env_steps": steps}, "training")
    check_ranges(config.network, NETWORK_RANGES, "network")
    if config.network.gamma != config.rewards.gamma:
        raise InvalidInput(f"the network's discount {config.network.gamma} is not the rewards' {config.rewards.gamma}")
    run = _Run(config)
    interrupted = False
    try:
        while run.steps < config.env_steps:
            if should_stop and should_stop():
                interrupted = True
                break
            run.collect()
            if run.steps < config.warmup_steps:
                continue
            run.update()
            success = error = None
            if run.updates % config.eval_every == 0:
                success, error = run.evaluate(config.eval_episodes), value_error(run.net, run.probe, run.tiles)
                run.keep(success)
            if on_progress and (success is not None or run.updates % 50 == 0):
                on_progress(
                    Progress(
                        run.steps, run.updates, run.epsilon(), run.loss, success, time.perf_counter() - run.start, error
                    )
                )
            if success is not None and min(success.values()) >= config.stop_success:
                break
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - run.start
    if interrupted and run.updates == 0 and run.previous is None:
        return TrainOutcome(None, None, True, "interrupted before the first update: nothing was saved")
    manifest = run.seal(interrupted, wall, on_status)
    return _place(run.net, manifest, out, overwrite, fallback, interrupted)


class _Run:
    """One training run's state, advanced by named steps: :meth:`collect` (one step of every world into the
    replay), :meth:`update` (one gradient step), :meth:`evaluate`, :meth:`keep` (the best checkpoint so far) and
    :meth:`seal` (the better of the best and the last network, measured afresh, with its manifest)."""

    def __init__(self, config: TrainConfig) -> None:
        self.config = config
        if config.threads:
            torch.set_num_threads(config.threads)
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        self.eval_rng = np.random.default_rng(config.seed + 1_000_003)
        self.spec = spec = config.spec
        self.voc = voc = spec.voc
        self.net = build_network(config.network, voc)
        self.previous = self._init_from() if config.init_from else None
        self.target = copy.deepcopy(self.net)
        for p in self.target.parameters():
            p.requires_grad_(False)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=config.lr)
        self.tiles = default_tiles(config.world, config.network.tile_size)
        self.member = torch.tensor(voc.membership())  # (T, G)
        self.twins = twin_goals(voc)
        self.probe = value_probe(spec, config.rewards, np.random.default_rng(config.seed + 2_000_003))
        self.envs = VecWorld(spec, config.n_envs, self.rng)
        self.replay = Replay(config.buffer_size, spec.grid * spec.grid)
        self.visited: list[set[tuple[int, ...]]] = [set() for _ in range(config.n_envs)]  # poses of each episode
        self.greedy = np.arange(config.n_envs) < config.greedy_envs
        self.goal_buffer = np.zeros(len(voc.goals), dtype=bool)
        # The behaviour policy pursues each episode's mission (its goal object) under a random base task containing it.
        self.behaviour_goal = np.zeros(config.n_envs, dtype=np.int64)
        self.behaviour_task = np.zeros(config.n_envs, dtype=np.int64)
        for i in range(config.n_envs):  # the first episodes, so that each world's mission is known
            self._set_mission(i, self.envs.reset(i))
        self.total_updates = max(1, (config.env_steps - config.warmup_steps) // config.n_envs)
        self.start = time.perf_counter()
        self.steps = self.updates = 0
        self.loss = float("nan")
        self.best: tuple[float, dict, dict] | None = None  # (min success, state dict, success)
        if self.previous is not None:
            self.keep(self.evaluate(config.eval_episodes))

    def _init_from(self) -> dict:
        """Load the weights of the artifact training continues from; returns its manifest."""
        folder = Path(self.config.init_from)  # type: ignore[arg-type]
        previous = read_manifest(folder, [WEIGHTS], "value-function")
        if previous.get("network") != asdict(self.config.network):
            raise InvalidInput(f"{folder}: its network {previous.get('network')} is not the one configured")
        self.net.load_state_dict(load_file(str(folder / WEIGHTS)))
        return previous

    def _set_mission(self, i: int, scene: Any) -> None:
        g = self.voc.goal_index[scene.goal_object.desc]
        tasks = np.flatnonzero(self.member[:, g].numpy())
        self.behaviour_goal[i], self.behaviour_task[i] = g, int(tasks[self.rng.integers(len(tasks))])

    def epsilon(self) -> float:
        c = self.config
        frac = min(1.0, self.steps / max(1, c.eps_fraction * c.env_steps))
        return c.eps_start + frac * (c.eps_end - c.eps_start)

    def _actions(self, pose: np.ndarray, codes: np.ndarray) -> np.ndarray:
        """The behaviour policy: random in the warm-up, else epsilon-greedy towards each world's mission (the
        greedy worlds stop exploring once epsilon has annealed)."""
        c, rng = self.config, self.rng
        if self.steps < c.warmup_steps:
            return rng.integers(N_ACTIONS, size=c.n_envs)
        with torch.no_grad():
            table = self.net.cell_features_of_tiles(self.tiles)
            cells = table[torch.as_tensor(agent_codes(self.spec.world, codes, pose))]
            q = self.net.forward_cells(cells, torch.as_tensor(pose), torch.as_tensor(self.behaviour_goal))
            q = q[torch.arange(c.n_envs), torch.as_tensor(self.behaviour_task), torch.arange(c.n_envs)]
            actions = q.argmax(-1).numpy()
        explore = rng.random(c.n_envs) < self.epsilon()
        if self.steps >= c.eps_fraction * c.env_steps:
            explore &= ~self.greedy
        return np.where(explore, rng.integers(N_ACTIONS, size=c.n_envs), actions)

    def collect(self) -> None:
        """One step of every world: its transitions into the replay; worlds whose episode ended start another."""
        envs = self.envs
        pose, codes = envs.pose(), envs.codes.copy()
        actions = self._actions(pose, codes)
        picked, timeout = envs.step(actions)
        next_pose = envs.pose()
        for i in range(self.config.n_envs):
            key = tuple(pose[i])
            self.replay.add(codes[i], pose[i], int(actions[i]), next_pose[i], int(picked[i]), key in self.visited[i])
            self.visited[i].add(key)
        self.steps += self.config.n_envs
        for ended in np.flatnonzero((picked >= 0) | timeout):
            if picked[ended] >= 0:
                self.goal_buffer[picked[ended]] = True
            self._set_mission(int(ended), envs.reset(int(ended)))
            self.visited[ended].clear()

    def update(self) -> None:
        """One gradient step on a replayed batch (every action of each state), then the target network follows."""
        c, rng, net = self.config, self.rng, self.net
        frac = min(1.0, self.updates / self.total_updates)
        for group in self.opt.param_groups:
            group["lr"] = c.lr_final + 0.5 * (c.lr - c.lr_final) * (1 + math.cos(math.pi * frac))
        idx = self.replay.sample(c.batch_size, c.pickup_fraction, rng, c.noop_fraction, c.revisit_fraction)
        b_codes, b_pose = self.replay.codes[idx], self.replay.pose[idx]
        goals_np = select_goals(b_codes, self.goal_buffer, c.goals_per_state, rng, self.twins if c.twin_goals else None)
        # every action from each replayed state: the world is stepped once per action from it
        t_next, t_picked = step_layouts(
            np.repeat(b_codes, N_ACTIONS, axis=0),
            np.repeat(b_pose, N_ACTIONS, axis=0),
            np.tile(np.arange(N_ACTIONS), len(idx)),
        )
        tasks = sample_tasks(self.member.numpy(), goals_np, c.other_tasks, rng) if c.other_tasks is not None else None
        batch = PlanningBatch(
            layout=torch.as_tensor(b_codes.astype(np.int64)),  # no agent: its cell is read as floor
            pose=b_pose,
            next_pose=t_next,
            picked=t_picked,
            goals=torch.as_tensor(goals_np),
            tasks=tasks,
        )
        loss = planning_loss(net, self.target, self.tiles, batch, self.member, c.rewards, c.model_loss)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        self.opt.step()
        with torch.no_grad():
            for p, tp in zip(net.parameters(), self.target.parameters()):
                tp.lerp_(p, c.tau)
        self.updates += 1
        self.loss = float(loss.detach())

    def evaluate(self, episodes: int) -> dict[str, float]:
        """Greedy success per base task on ``episodes`` fresh episodes each."""
        self.net.eval()
        result = base_task_success(
            self.net, self.spec, episodes, self.eval_rng, self.tiles, self.config.network.iterations
        )
        self.net.train()
        return result

    def keep(self, success: dict[str, float]) -> None:
        """Keep the network as the best checkpoint when its lowest task is at least the best's."""
        worst = min(success.values())
        if self.best is None or worst >= self.best[0]:
            self.best = (worst, copy.deepcopy(self.net.state_dict()), success)

    def seal(self, interrupted: bool, wall: float, on_status: Callable[[str], None] | None) -> dict:
        """Keep the better of the best periodic checkpoint and the final network, measure it on fresh episodes
        (the short evaluation when interrupted) and return its manifest."""
        c = self.config
        if on_status:
            on_status(f"evaluating the network ({c.eval_episodes} episodes per task)")
        final_periodic = self.evaluate(c.eval_episodes) if self.updates else None
        if self.best is not None and (final_periodic is None or min(final_periodic.values()) < self.best[0]):
            self.net.load_state_dict(self.best[1])
        final_episodes = c.eval_episodes if interrupted else c.final_eval_episodes
        if on_status and self.updates:
            on_status(f"final evaluation ({final_episodes} episodes per task)")
        final = self.evaluate(final_episodes) if self.updates else None
        spec, voc, previous = self.spec, self.voc, self.previous
        return {
            **manifest_header("values", SCHEMA_VERSION, c.world, c),
            "tokens": list(voc.tokens),
            "goals": [g.as_dict() for g in voc.goals],
            "spec": spec.as_dict(),
            "observation": {
                "type": "rgb",
                "tile_size": c.network.tile_size,
                "frame": [spec.grid * c.network.tile_size] * 2 + [3],
            },
            "network": asdict(c.network),
            "seed": c.seed,
            "env_steps": self.steps,
            "updates": self.updates,
            "wall_time_s": round(wall, 1),
            "interrupted": interrupted,
            # a continued training records where it started from, and the totals of the whole chain
            "previous": _summary(previous) if previous else None,
            "total_env_steps": self.steps + _chain_total(previous, "env_steps"),
            "total_updates": self.updates + _chain_total(previous, "updates"),
            "total_wall_time_s": round(wall + _chain_total(previous, "wall_time_s"), 1),
            "metrics": {
                "base_task_success": final,
                "episodes_per_task": final_episodes,
                "min_base_task_success": min(final.values()) if final else None,
                "value_error_exact": round(value_error(self.net, self.probe, self.tiles), 5),
            },
            "versions": versions(),
        }


def _place(
    net: Any, manifest: dict, out: Path, overwrite: bool, fallback: str | Path | None, interrupted: bool
) -> TrainOutcome:
    """Save where the rules allow: ``out`` if it is new, or holds a no better artifact and ``overwrite`` is set."""
    new = manifest["metrics"]["min_base_task_success"]
    better, old = may_replace(out, "min_base_task_success", new)
    how = "interrupted; " if interrupted else ""
    if better:
        sealed = save_artifact(net, manifest, out)
        verb = "replaced" if old is not None else "saved"
        return TrainOutcome(
            sealed, out, interrupted, f"{how}{verb} {out}" + (f" (lowest task {new:.1%})" if new is not None else "")
        )
    worse = (
        f"its lowest task {new:.1%} is below the {old:.1%} of {out}" if new is not None else "it was never evaluated"
    )
    if fallback is None:
        return TrainOutcome(None, None, interrupted, f"{how}kept {out}: {worse}; nothing was saved")
    sealed = save_artifact(net, manifest, fallback)
    return TrainOutcome(
        sealed, Path(fallback), interrupted, f"{how}kept {out}: {worse}; saved the new network to {fallback}"
    )


def _chain_total(previous: dict | None, key: str) -> float:
    """``key`` summed over the trainings a continued training started from (0 for a fresh one)."""
    if previous is None:
        return 0
    return previous.get(f"total_{key}", previous[key])


def _summary(manifest: dict) -> dict:
    keys = ("config", "env_steps", "updates", "wall_time_s", "interrupted", "metrics", "previous")
    return {k: manifest.get(k) for k in keys}
