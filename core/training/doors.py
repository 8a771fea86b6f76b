"""`robotask train doors`: the door reader (:mod:`robotask.core.values.doors`) learned from minigrid transitions.

Every cell a layout can hold (floor, wall, each object of the world, a door of each colour in each state) is put in
front of the agent in a minigrid room, with each thing the agent can hold (or nothing), and the agent tries what
minigrid's actions do there: a step forward, a toggle and then a step forward, a pickup. What happened (did the
agent move? did its hands fill?) are the labels: a cell a toggle opens or closes for something held and that a
pickup does not take is a door; a step forward enters it now; a toggle lets the next step enter it, with that
thing held. The reader never sees the cell's symbolic kind, only its tile and the held object's tile.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from minigrid.core.grid import Grid
from minigrid.core.mission import MissionSpace
from minigrid.core.world_object import Wall, WorldObj
from minigrid.minigrid_env import MiniGridEnv
from safetensors.torch import save_file
from torch import nn

from robotask.core.artifacts import manifest_header, versions, write_artifact
from robotask.core.attributes import vocabulary
from robotask.core.dynamics import Action
from robotask.core.values.doors import DOOR_WEIGHTS, DOORS_KIND, DOORS_SCHEMA, DoorConfig, DoorReader, door_table
from robotask.core.world import DOOR_COLOURS, make_door, make_object


@dataclass(frozen=True)
class DoorTraining:
    """A door reader's training run."""

    world: str = "two"
    seed: int = 0
    updates: int = 3000
    """Full-batch Adam updates over every (cell, thing held) probe."""
    lr: float = 0.003
    network: DoorConfig = DoorConfig()


class DoorNet(nn.Module):
    """The door reader in torch (the state dict :class:`~robotask.core.values.doors.DoorReader` reads)."""

    def __init__(self, c: DoorConfig) -> None:
        super().__init__()
        t = c.tile_size
        self.cell = nn.Sequential(nn.Conv2d(3, c.channels, t, stride=t), nn.ReLU(), nn.Linear(c.channels, c.features))
        self.gate = nn.Linear(c.features, 1)
        self.passable = nn.Linear(c.features, 1)
        self.opens = nn.Sequential(nn.Linear(2 * c.features, c.hidden), nn.ReLU(), nn.Linear(c.hidden, 1))

    def features(self, tiles: torch.Tensor) -> torch.Tensor:
        x = tiles.permute(0, 3, 1, 2).float() / 255.0
        return torch.relu(self.cell[2](self.cell[1](self.cell[0](x)).flatten(1)))

    def forward(self, cells: torch.Tensor, held: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Logits (N,) that each cell is a door, that a step enters it, that a toggle opens it with ``held``."""
        c, h = self.features(cells), self.features(held)
        return self.gate(c)[:, 0], self.passable(c)[:, 0], self.opens(torch.cat([c, h], dim=1))[:, 0]


class _Probe(MiniGridEnv):
    """A 5x5 room with the agent at (1, 2) facing east and one thing in front of it."""

    def __init__(self) -> None:
        self.thing: WorldObj | None = None  # what the next reset puts in front
        super().__init__(mission_space=MissionSpace(mission_func=lambda: "probe"), grid_size=5, max_steps=10)

    def _gen_grid(self, width: int, height: int) -> None:
        self.grid = Grid(width, height)
        self.grid.wall_rect(0, 0, width, height)
        self.grid.set(2, 2, self.thing)
        self.agent_pos, self.agent_dir = (1, 2), 0

    def outcome(self, thing: WorldObj | None, held: WorldObj | None, actions: list[Action]) -> tuple[bool, bool]:
        """After ``actions`` from a fresh room: (did the agent move, did its hands change)."""
        self.thing = thing
        self.reset()
        self.carrying = held  # type: ignore[assignment]  # minigrid annotates it as always None
        for a in actions:
            self.step(int(a))
        return tuple(self.agent_pos) != (1, 2), self.carrying is not held


@dataclass(frozen=True)
class Probes:
    """Every (cell, thing held) pair and what minigrid did: tiles and labels as arrays."""

    cells: np.ndarray  # (N, t, t, 3) the cell's tile
    held: np.ndarray  # (N, t, t, 3) the held thing's tile (the floor tile: nothing)
    door: np.ndarray  # (N,) float labels
    passable: np.ndarray
    opens: np.ndarray
    names: list[str]  # (N,) "cell / held", for the report


def _things(world: str) -> list[tuple[str, Any]]:
    """Every kind of cell a layout holds, named, as a factory of fresh minigrid objects."""
    voc = vocabulary(world)
    out: list[tuple[str, Any]] = [("floor", lambda: None), ("wall", Wall)]
    out += [(g.words(), lambda g=g: make_object(g)) for g in voc.goals]
    states = ("open", "closed", "locked")
    out += [(f"{states[s]} {c} door", lambda c=c, s=s: make_door(c, s)) for c in DOOR_COLOURS for s in range(3)]
    return out


def probe_all(world: str, tile_size: int) -> Probes:
    """Run every probe in minigrid (see the module's docstring)."""
    env = _Probe()
    voc = vocabulary(world)
    holdable: list[tuple[str, Any]] = [("nothing", lambda: None)]
    holdable += [(g.words(), lambda g=g: make_object(g)) for g in voc.goals]

    def tile(obj: WorldObj | None) -> np.ndarray:  # as a layout's frame draws it (world.tile_table)
        return Grid.render_tile(obj, None, False, tile_size).astype(np.uint8)

    cells, held_tiles, door, passable, opens, names = [], [], [], [], [], []
    for name, make in _things(world):
        enters, _ = env.outcome(make(), None, [Action.FORWARD])
        _, takes = env.outcome(make(), None, [Action.PICKUP])
        after = {hname: env.outcome(make(), hold(), [Action.TOGGLE, Action.FORWARD])[0] for hname, hold in holdable}
        is_door = not takes and any(a != enters for a in after.values())
        for hname, hold in holdable:
            cells.append(tile(make()))
            held_tiles.append(tile(hold()))
            door.append(is_door)
            passable.append(enters)
            opens.append(after[hname])
            names.append(f"{name} / {hname}")
    f = np.float32
    return Probes(
        np.stack(cells),
        np.stack(held_tiles),
        np.array(door, f),
        np.array(passable, f),
        np.array(opens, f),
        names,
    )


@dataclass(frozen=True)
class TrainedDoors:
    """A trained door reader: its weights and its manifest (unsealed until saved)."""

    state: dict[str, torch.Tensor]
    manifest: dict

    def save(self, out: Path) -> dict:
        """Write the artifact folder ``out`` (atomically); returns the sealed manifest."""
        return write_artifact(out, self.manifest, {DOOR_WEIGHTS: lambda p: save_file(self.state, str(p))})


def train_doors(run: DoorTraining) -> TrainedDoors:
    """Train a door reader on every probe."""
    start = time.perf_counter()
    torch.manual_seed(run.seed)
    probes = probe_all(run.world, run.network.tile_size)
    net = DoorNet(run.network)
    opt = torch.optim.Adam(net.parameters(), lr=run.lr)
    cells, held = torch.as_tensor(probes.cells), torch.as_tensor(probes.held)
    labels = [torch.as_tensor(x) for x in (probes.door, probes.passable, probes.opens)]
    # what a step enters and what a toggle opens are learned on doors only: elsewhere the value network's map reads
    door_mask = labels[0]
    bce = nn.functional.binary_cross_entropy_with_logits
    for _ in range(run.updates):
        gate, passable, opens = net(cells, held)
        loss = bce(gate, labels[0])
        loss = loss + (bce(passable, labels[1], reduction="none") * door_mask).sum() / door_mask.sum()
        loss = loss + (bce(opens, labels[2], reduction="none") * door_mask).sum() / door_mask.sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
    state = {k: v.detach().contiguous() for k, v in net.state_dict().items()}
    metrics = _metrics(DoorReader(run.network, {k: v.numpy() for k, v in state.items()}), probes)
    metrics["lowest_accuracy"] = min(v for k, v in metrics.items() if k.endswith("accuracy") or "_accuracy_" in k)
    manifest = manifest_header(DOORS_KIND, DOORS_SCHEMA, run.world, run)
    manifest.update(
        network=asdict(run.network),
        probes=len(probes.names),
        metrics=metrics | {"final_loss": round(float(loss.detach()), 6)},
        wall_time_s=round(time.perf_counter() - start, 1),
        versions=versions("minigrid"),
    )
    return TrainedDoors(state, manifest)


def _metrics(reader: DoorReader, probes: Probes) -> dict[str, Any]:
    """How often the reader's decisions agree with what minigrid did, over every probe: doors; and on doors, what a
    step enters and what a toggle opens (as :func:`door_table` decides them)."""
    wrong: list[str] = []
    agree = {"door": 0, "passable": 0, "opens": 0}
    doors = 0
    for i, name in enumerate(probes.names):
        t = door_table(reader, probes.cells[i : i + 1], probes.held[i])
        agree["door"] += int(bool(t.door[0]) == bool(probes.door[i]))
        if probes.door[i]:
            doors += 1
            enters = bool(probes.passable[i])
            opens = bool(probes.opens[i]) and not enters
            agree["passable"] += int(bool(t.passable[0]) == enters)
            agree["opens"] += int(bool(t.opens[0]) == opens)
            if t.passable[0] != enters or t.opens[0] != opens:
                wrong.append(name)
        if bool(t.door[0]) != bool(probes.door[i]):
            wrong.append(name)
    return {
        "door_accuracy": round(agree["door"] / len(probes.names), 6),
        "passable_accuracy_on_doors": round(agree["passable"] / max(doors, 1), 6),
        "opens_accuracy_on_doors": round(agree["opens"] / max(doors, 1), 6),
        "probes_misread": wrong[:20],
    }


__all__ = ["DoorNet", "DoorTraining", "Probes", "TrainedDoors", "probe_all", "train_doors"]
