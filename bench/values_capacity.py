"""Can the value network represent the exact extended values? A diagnostic, never a way to train shipped models.

Fits a freshly initialised network by regression onto the exact values (value iteration) of many sampled scenes,
then reports its error against the exact values of held-out scenes and its greedy base-task success. If the fit
reaches the success target, the network's architecture is not what limits deep Q-learning; if it does not, it is.

    python bench/values_capacity.py [--world two|three] [--updates 6000] [--arch value-iteration] [--iterations 16]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
import torch.nn.functional as F

from robotask.core.spec import WorldSpec
from robotask.core.training import RewardConfig, base_task_success, select_goals, value_error, value_probe
from robotask.core.values import NetworkConfig, build_network, default_tiles
from robotask.core.world import agent_tile_code


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--world", default="two")
    ap.add_argument("--scenes", type=int, default=2000)
    ap.add_argument("--updates", type=int, default=6000)
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--arch", default="value-iteration", help="a registered network (robotask.core.values.nets)")
    ap.add_argument("--iterations", type=int, default=16, help="steps of the recurrence")
    ap.add_argument("--episodes", type=int, default=500, help="greedy episodes per base task at the end")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    spec = WorldSpec(args.world)
    voc = spec.voc
    rewards = RewardConfig()
    t0 = time.perf_counter()
    data = value_probe(spec, rewards, rng, scenes=args.scenes)
    held_out = value_probe(spec, rewards, np.random.default_rng(args.seed + 1), scenes=32)
    print(f"{len(data.pose)} states of {args.scenes} scenes with exact values in {time.perf_counter() - t0:.1f} s")
    exact = torch.as_tensor(np.clip(data.exact, rewards.r_min_bar, rewards.r_max), dtype=torch.float32)
    codes = data.codes
    layouts = np.where(
        codes >= agent_tile_code(args.world, 0), 0, codes
    )  # agent codes back to layout codes for goal selection
    goal_buffer = np.ones(len(voc.goals), dtype=bool)

    config = NetworkConfig(arch=args.arch, iterations=args.iterations)
    net = build_network(config, voc)
    tiles = default_tiles(args.world, config.tile_size)
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, args.updates, eta_min=1e-5)
    t0 = time.perf_counter()
    for u in range(1, args.updates + 1):
        idx = rng.integers(len(codes), size=args.batch)
        goals = torch.as_tensor(select_goals(layouts[idx], goal_buffer, 6, rng))
        cells = net.cell_features_of_tiles(tiles)[torch.as_tensor(codes[idx])]
        q = net.forward_cells(cells, torch.as_tensor(data.pose[idx]), goals)  # (B, T, K, A)
        y = exact[idx][torch.arange(len(idx))[:, None], :, goals].permute(0, 2, 1, 3)
        loss = F.smooth_l1_loss(q, y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        if u % 1000 == 0 or u == args.updates:
            print(
                f"update {u}: loss {float(loss):.5f}, |Q - exact| held out {value_error(net, held_out, tiles):.4f}, "
                f"{u / (time.perf_counter() - t0):.1f} updates/s",
                flush=True,
            )
    net.eval()
    success = base_task_success(net, spec, args.episodes, np.random.default_rng(args.seed + 2), tiles)
    print(
        f"greedy base-task success ({args.episodes} episodes each): min {min(success.values()):.2%}, "
        f"mean {np.mean(list(success.values())):.2%}"
    )
    for token, value in success.items():
        print(f"  {token:16s} {value:.2%}")


if __name__ == "__main__":
    main()
