"""The training loop of the base tasks' extended value functions (deep Q-learning from the RGB frame).

One transition trains every base task and every goal in the goal buffer (DQN is off-policy and the extended
rewards of all (task, goal) pairs are known from the transition). The replay buffer stores compact layouts and
agent poses; the network sees the RGB frame, computed through its per-cell encoder (a frame's cell features are
exactly its tiles' features, so the encoder runs once per distinct tile instead of once per frame).
"""

from __future__ import annotations

import copy
import math
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from robotask.core.artifacts import is_occupied, read_manifest, recorded_metric
from robotask.core.dynamics import N_ACTIONS, step_layouts
from robotask.core.errors import InvalidInput
from robotask.core.training.config import TrainConfig
from robotask.core.training.diagnostics import base_task_success, value_error, value_probe
from robotask.core.training.losses import planning_loss, sample_tasks, select_goals, twin_goals
from robotask.core.training.replay import Replay
from robotask.core.training.vecworld import VecWorld, agent_codes
from robotask.core.values import SCHEMA_VERSION, WEIGHTS, build_network, default_tiles, save_artifact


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
        raise InvalidInput(f"{out} already exists: choose a new --out, or pass --overwrite to replace it with "
                           "a checkpoint at least as good")
    if config.all_actions and config.n_step != 1:
        raise InvalidInput("all_actions trains one-step targets: set n_step to 1")
    if config.threads:
        torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    eval_rng = np.random.default_rng(config.seed + 1_000_003)
    spec = config.spec
    voc = spec.voc
    net = build_network(config.network, voc)
    if not config.all_actions:
        raise InvalidInput("the value-iteration network trains every action of a state: set all_actions")
    if config.network.gamma != config.rewards.gamma:
        raise InvalidInput(f"the network's discount {config.network.gamma} is not the rewards' {config.rewards.gamma}")
    previous = None
    if config.init_from:
        from safetensors.torch import load_file

        previous = read_manifest(Path(config.init_from), [WEIGHTS], "value-function")
        if previous.get("network") != asdict(config.network):
            raise InvalidInput(f"{config.init_from}: its network {previous.get('network')} is not the one configured")
        net.load_state_dict(load_file(str(Path(config.init_from) / WEIGHTS)))
    target = copy.deepcopy(net)
    for p in target.parameters():
        p.requires_grad_(False)
    opt = torch.optim.Adam(net.parameters(), lr=config.lr)
    tiles = default_tiles(config.world, config.network.tile_size)
    member = torch.tensor(voc.membership())  # (T, G)
    twins = twin_goals(voc)
    n_goals = len(voc.goals)

    probe = value_probe(spec, config.rewards, np.random.default_rng(config.seed + 2_000_003))
    envs = VecWorld(spec, config.n_envs, rng)
    replay = Replay(config.buffer_size, spec.grid * spec.grid)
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
        result = base_task_success(net, spec, episodes, eval_rng, tiles, config.network.iterations)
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
                    cells = table[torch.as_tensor(agent_codes(spec.world, codes, pose))]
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
            # every action from each replayed state: the world is stepped once per action from it
            t_codes = np.repeat(b_codes, N_ACTIONS, axis=0)
            t_pose = np.repeat(b_pose, N_ACTIONS, axis=0)
            t_next, t_picked = step_layouts(t_codes, t_pose, np.tile(np.arange(N_ACTIONS), len(idx)))
            goals = torch.as_tensor(goals_np)
            tasks = sample_tasks(member.numpy(), goals_np, config.other_tasks, rng) if config.other_tasks is not None else None
            layout = torch.as_tensor(b_codes.astype(np.int64))  # no agent: its cell is read as floor
            loss = planning_loss(net, target, tiles, layout, b_pose, t_next, t_picked, goals, member, config.rewards,
                                 tasks, config.model_loss)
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
        "spec": spec.as_dict(),
        "observation": {"type": "rgb", "tile_size": config.network.tile_size, "frame": [spec.grid * config.network.tile_size] * 2 + [3]},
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
