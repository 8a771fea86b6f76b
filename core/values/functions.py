"""Loaded value functions: evaluate layouts (with a cache of recurrences), satisfiable goals, artifacts."""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from safetensors import SafetensorError

from robotask.core.artifacts import check_fields, check_header, read_manifest, read_weights, write_artifact
from robotask.core.attributes import ObjectDesc, Vocabulary, vocabulary
from robotask.core.backends import Backend, torch_backend
from robotask.core.dynamics import FIRST_OBJECT, PICKUP, reachable_rows, room_geometry, side_of
from robotask.core.errors import ArtifactError
from robotask.core.expr import Expr
from robotask.core.ranges import range_checks
from robotask.core.spec import WorldSpec
from robotask.core.values.algebra import compose, expression_tasks, named_goals, satisfiable
from robotask.core.values.doors import DoorReader, DoorTable, door_table, load_door_reader
from robotask.core.values.nets import ARCHS, NETWORK_RANGES, NetworkConfig
from robotask.core.values.nets.value_iteration_arrays import ValueIterationArrays, door_map, weights_mismatch
from robotask.core.world import DOOR_LOCKED, agent_tile_code, door_code, tile_table

if TYPE_CHECKING:
    from robotask.core.values.nets.protocol import ValueNet

SCHEMA_VERSION = 2
"""2: the manifest records the world specification the network was trained in (``spec``)."""
WEIGHTS, MANIFEST = "values.safetensors", "manifest.json"
_LOWEST = np.float32(-3.0e38)
"""The composed value of a goal left out of a recurrence (below every value a goal can have)."""
MAPS_KEPT = 1024
"""Recurrences (layout, goals, tasks) whose values a ValueFunctions object keeps (the least recently used go first)."""


def trained_spec(manifest: dict, path: Path) -> WorldSpec:
    """The world a value-function manifest says its network was trained in."""
    raw = manifest.get("spec")
    if not isinstance(raw, dict) or set(raw) != {"world", "room", "distractors", "budget"}:
        raise ArtifactError(f"{path}: field 'spec' must hold world, room, distractors and budget")
    if not all(type(raw[k]) is int for k in ("room", "distractors", "budget")):
        raise ArtifactError(f"{path}: field 'spec' has the wrong types ({raw!r})")
    try:
        spec = WorldSpec.from_dict(raw)
    except ValueError as exc:
        raise ArtifactError(f"{path}: field 'spec': {exc}") from None
    if spec.world != manifest.get("world"):
        raise ArtifactError(f"{path}: field 'spec' names the {spec.world}-attribute world, not {manifest.get('world')}")
    return spec


def check_values_manifest(manifest: dict, path: Path, world: str | None) -> str:
    """Validate a value-function manifest (kind, schema, world, spec, network, vocabulary); returns its world."""
    found = check_header(manifest, path, "values", SCHEMA_VERSION, world)
    trained_spec(manifest, path)
    network = manifest.get("network")
    if isinstance(network, dict) and network.get("arch") not in ARCHS:
        raise ArtifactError(
            f"{path}: field 'network': field 'arch' is {network.get('arch')!r}, not one of {', '.join(ARCHS)}"
        )
    check_fields(network, NetworkConfig, f"{path}: field 'network'", range_checks(NETWORK_RANGES))
    voc = vocabulary(found)
    if manifest.get("tokens") != list(voc.tokens):
        raise ArtifactError(f"{path}: field 'tokens' does not match the {found}-attribute world's base tasks")
    if manifest.get("goals") != [g.as_dict() for g in voc.goals]:
        raise ArtifactError(f"{path}: field 'goals' does not match the {found}-attribute world's goals")
    if not isinstance(manifest.get("metrics", {}), dict):
        raise ArtifactError(f"{path}: field 'metrics' is not an object")
    return found


def match_threshold(manifest: dict) -> float:
    """Halfway between the terminal rewards of picking up a goal in the task and one outside it: a composed pickup
    value above it says the object in front matches the expression."""
    rewards = (manifest.get("config") or {}).get("rewards") or {}
    r_max, r_min = rewards.get("r_max", 2.0), rewards.get("r_min", -0.1)
    return (float(r_max) + float(r_min)) / 2


class ValueFunctions:
    """Loaded base-task value functions serving one world: evaluate an observation once, then compose and act.

    ``net``: the network's inference, numpy arrays in and out (:class:`ValueIterationArrays`, or a torch network,
    which is wrapped so that it takes and gives arrays too). ``spec``: the world it serves (default: the one it was
    trained in); the recurrence plans at least as many steps as its step budget. ``doors``: the door reader whose
    reading of door cells replaces the network's map there (:mod:`.doors`; None: cells are read by the network
    alone)."""

    def __init__(
        self, net: Any, voc: Vocabulary, manifest: dict, spec: WorldSpec | None = None, doors: DoorReader | None = None
    ) -> None:
        self.net = (
            net if isinstance(net, ValueIterationArrays) or hasattr(net, "module") else _torch().TorchInference(net)
        )
        self.voc, self.manifest = voc, manifest
        self.trained = trained_spec(manifest, Path(MANIFEST)) if "spec" in manifest else WorldSpec(voc.world)
        self.spec = spec or self.trained
        if self.spec.world != voc.world:
            raise ArtifactError(
                f"values of the {voc.world}-attribute world cannot serve the {self.spec.world}-attribute world"
            )
        reason = self.net.refusal(self.trained, self.spec)
        if reason:
            raise ArtifactError(f"the {self.net.config.arch} network cannot serve a {self.spec.label()}: {reason}")
        self.iterations = max(self.net.config.iterations, self.spec.budget)
        self.threshold = match_threshold(manifest)
        self.tile_size = self.net.config.tile_size
        self._tile_features: np.ndarray | None = None  # the encoder's features of every tile, once
        self._tile_map: tuple[np.ndarray, np.ndarray] | None = None  # per tile: passable, holds an object
        self.doors = doors
        self._door_tables: dict[int | None, DoorTable | None] = {}  # per goal held (None: nothing)
        self._glimpses: dict[tuple, np.ndarray] = {}  # per expression: which tiles it fits, by the map alone
        self._maps: OrderedDict[tuple[bytes, ...], np.ndarray] = OrderedDict()  # values by layout

    @classmethod
    def load(
        cls,
        path: str | Path,
        world: str | None = None,
        spec: WorldSpec | None = None,
        backend: Backend | str = Backend.NUMPY,
    ) -> ValueFunctions:
        """Load the artifact folder ``path`` to serve ``spec`` (default: the world it was trained in); refuse one
        made for another world or schema, or a network that cannot serve that room. ``backend``: numpy (no torch
        import) or torch; both give the same values (up to float rounding) and the same decisions."""
        path = Path(path)
        if spec is not None:
            world = spec.world
        manifest = read_manifest(path, [WEIGHTS], "value-function")
        voc = vocabulary(check_values_manifest(manifest, path / MANIFEST, world))
        config = NetworkConfig(**manifest["network"])
        torch_wanted = Backend(backend) is Backend.TORCH
        if torch_wanted:
            torch_backend()
        try:
            weights = read_weights(path / WEIGHTS, torch_wanted)
        except (SafetensorError, OSError, ValueError) as exc:  # unreadable, or not a safetensors file
            raise ArtifactError(f"corrupt weights {path / WEIGHTS}: {exc}") from None
        wrong = weights_mismatch(weights, config, len(voc.tokens), len(voc.goals))
        if wrong is not None:
            raise ArtifactError(
                f"value functions {path}: their weights do not match their manifest (the {voc.world}-attribute "
                f"world's {config.arch} network): {wrong}"
            )
        beside = path.parent / f"doors-{voc.world}"  # a models folder's own door reader, else the shipped one
        doors = load_door_reader(voc.world, beside if (beside / MANIFEST).is_file() else None)
        if torch_wanted:
            net = _torch().network(config, voc, weights)
            return cls(net, voc, manifest, spec, doors)
        return cls(ValueIterationArrays(config, weights, len(voc.tokens), len(voc.goals)), voc, manifest, spec, doors)

    def serving(self, spec: WorldSpec) -> ValueFunctions:
        """The same network serving the world ``spec`` (refused as :meth:`load` refuses)."""
        return self if spec == self.spec else ValueFunctions(self.net, self.voc, self.manifest, spec, self.doors)

    def evaluate(
        self, frames: np.ndarray, pose: np.ndarray, goals: np.ndarray | None = None, tasks: np.ndarray | None = None
    ) -> np.ndarray:
        """Base-task values ``[batch, task, goal, action]`` of RGB frames (B, H, W, 3) and agent poses (B, 3);
        ``goals`` (B, K) evaluates only those goal indices per frame (the goal axis then has K entries), ``tasks``
        (B, T') only those base tasks (the task axis then has T' entries, in that order)."""
        pose = np.asarray(pose, dtype=np.int64)
        goals = None if goals is None else np.asarray(goals, dtype=np.int64)
        cells = self.net.cell_features_of_frames(np.asarray(frames)).copy()
        side = side_of(cells.shape[1])
        # the agent stands on floor: its cell is read as the floor tile, so one recurrence serves every pose
        cells[np.arange(len(cells)), pose[:, 0] * side + pose[:, 1]] = self._tiles()[0]
        if tasks is not None:
            tasks = _per_goal(np.asarray(tasks, dtype=np.int64), self.net.n_goals if goals is None else goals.shape[-1])
        q = self.net.plan(cells, goals, tasks, self.iterations)
        return q[np.arange(len(q)), room_geometry(side).pose_rows(pose)]

    def composed(self, expr: Expr, frames: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """The values ``[batch, goal, action]`` of ``expr`` composed from frames and poses, evaluating only the base
        tasks it reads (:func:`expression_tasks`)."""
        tasks = expression_tasks(expr, self.voc)
        q = self.evaluate(frames, pose, tasks=np.tile(tasks, (len(frames), 1)))
        return compose(expr, q, self.voc, tasks)

    def evaluate_layouts(
        self,
        codes: np.ndarray,
        pos: np.ndarray,
        direction: np.ndarray,
        goals: np.ndarray | None = None,
        tasks: np.ndarray | None = None,
        held: list[int | None] | None = None,
    ) -> np.ndarray:
        """The values of the RGB frames of layouts (B, side, side) with the agent at ``pos`` facing ``direction``
        (see :meth:`evaluate`); ``held``: per layout, the goal the agent holds (None: nothing), which the door
        reader reads doors with.

        A frame is made of tiles and the encoder reads each tile on its own (kernel = stride = tile), so the
        network's cell features of a frame are looked up from those of the tiles: the same values as drawing the
        frame and encoding it (up to float rounding), without drawing it. One recurrence per distinct layout and
        (goals, tasks) asked for, whose values at every pose are kept for later requests about the same layout (a
        layout's map is the same from every pose, so an agent acting in an unchanged room reads its values from the
        recurrence it already has)."""
        pose = np.concatenate([pos, direction[:, None]], axis=1)
        everywhere = self._everywhere(codes, goals, tasks, self._doors_of(codes, held))
        rows = room_geometry(codes.shape[-1]).pose_rows(pose)
        return np.stack([e[r] for e, r in zip(everywhere, rows.tolist())])

    def _everywhere(
        self,
        codes: np.ndarray,
        goals: np.ndarray | None,
        tasks: np.ndarray | None,
        doors: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> list[np.ndarray]:
        """Per layout (B, side, side): its values at every pose (poses, T', K, A), from the cache or one batched
        recurrence over the layouts not in it (with ``doors``, the door reader's reading of them: :meth:`_doors_of`)."""
        net = self.net
        b = len(codes)
        flat = codes.reshape(b, -1)
        goals = (
            np.broadcast_to(np.arange(net.n_goals), (b, net.n_goals))
            if goals is None
            else np.asarray(goals, dtype=np.int64)
        )
        tasks = (
            np.broadcast_to(np.arange(net.n_tasks), (b, net.n_tasks))
            if tasks is None
            else np.asarray(tasks, dtype=np.int64)
        )
        keys = [
            (flat[i].tobytes(), goals[i].tobytes(), tasks[i].tobytes(), b"" if doors is None else doors[2][i].tobytes())
            for i in range(b)
        ]
        found = {k: self._maps[k] for k in keys if k in self._maps}
        new = list(dict.fromkeys(k for k in keys if k not in found))
        if new:
            first = {k: i for i, k in reversed(list(enumerate(keys)))}
            rows = [first[k] for k in new]
            g = goals[rows]
            t = _per_goal(tasks[rows], g.shape[1])
            cells = self._tiles()[flat[rows].astype(np.int64)]
            read = None if doors is None else tuple(x[rows] for x in doors)
            everywhere = net.plan(cells, g, t, self.iterations, doors=read)  # (new, poses, T', K, A)
            # a copy each, so that a kept layout does not hold on to the whole batch it came in
            found.update({k: np.ascontiguousarray(everywhere[j]) for j, k in enumerate(new)})
        for k in keys:
            self._maps[k] = found[k]
            self._maps.move_to_end(k)
        while len(self._maps) > MAPS_KEPT:
            self._maps.popitem(last=False)
        return [found[k] for k in keys]

    def satisfiable_goals(self, expr: Expr, codes: np.ndarray, pose: np.ndarray, steps: int) -> np.ndarray:
        """(goal,) Boolean: the goals that match ``expr`` and that the agent at ``pose`` (3,) can pick up within
        ``steps`` actions in the layout ``codes`` (side, side), all read from the learned values (see
        :meth:`candidates`)."""
        return self.candidates(codes[None], np.asarray(pose)[None], [expr], [steps])[0][1]

    def candidates(
        self,
        codes: np.ndarray,
        pose: np.ndarray,
        exprs: list[Expr],
        steps: list[int],
        goals: np.ndarray | None = None,
        held: list[int | None] | None = None,
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per layout (B, side, side), agent pose (B, 3), expression and steps left: the composed values at the
        pose (goal, action) and the satisfiable goals (goal,) Boolean, from one batched recurrence over the
        layouts not in the cache (the expressions must read as many base tasks each).

        A goal is satisfiable when it matches the expression and the agent can pick it up within its steps. The
        composed pickup values of the poses facing an object say what matches there: a pickup ends the episode, so
        its value is the composed terminal reward, undiscounted however far the object is. The poses the agent can
        reach in ``steps - 1`` moves come from the network's map of which cells can be entered.

        ``goals`` (B, K): only these goals' values are computed (the expressions may not negate then); the others
        come back at the lowest value and never satisfiable. ``held``: as :meth:`evaluate_layouts` takes it (a door
        a toggle opens can be passed)."""
        tasks = [expression_tasks(e, self.voc) for e in exprs]
        doors = self._doors_of(codes, held)
        everywhere = self._everywhere(codes, goals, np.array(tasks), doors)
        size = codes.shape[-1]
        geo = room_geometry(size)
        # a layout's cells are its tiles: their map is looked up, as their features are
        flat = codes.reshape(len(codes), -1).astype(np.int64)
        passable, holds = (per_tile[flat] for per_tile in self._map_of_tiles())
        if doors is not None:
            passable = np.where(doors[2], 1, passable)
        rows = geo.pose_rows(np.asarray(pose))
        out = []
        for i, (expr, t) in enumerate(zip(exprs, tasks)):
            composed = compose(expr, everywhere[i], self.voc, t)  # (poses, G or K, A)
            if goals is not None:
                full = np.full((len(composed), len(self.voc.goals), composed.shape[-1]), _LOWEST, composed.dtype)
                full[:, goals[i]] = composed
                composed = full
            mask = np.zeros(len(self.voc.goals), dtype=bool)
            if steps[i] >= 1:
                reach = reachable_rows(geo, passable[i][geo.front_cell] > 0.5, int(rows[i]), steps[i] - 1)
                at = reach & (holds[i][geo.front_cell] > 0.5).reshape(-1)
                if at.any():
                    # the poses become the last axis: a goal is satisfiable when its pickup value is above the
                    # threshold at any of them
                    mask = satisfiable(composed[at][..., PICKUP].T, self.threshold)
            out.append((composed[int(rows[i])], mask))
        return out

    def passable_cells(self, codes: np.ndarray) -> np.ndarray:
        """(side, side) Boolean: the cells of the layout ``codes`` that the network reads as passable."""
        return self._map_of_tiles()[0][codes.astype(np.int64)] > 0.5

    def object_cells(self, codes: np.ndarray) -> np.ndarray:
        """(side, side) Boolean: the cells of the layout ``codes`` that the network reads as holding an object."""
        return self._map_of_tiles()[1][codes.astype(np.int64)] > 0.5

    def matching_cells(self, codes: np.ndarray, expr: Expr) -> np.ndarray:
        """(side, side) Boolean: the cells whose object the learned values say matches ``expr`` (its composed
        pickup value, facing the cell from any pose, is above the threshold for some goal), reachable or not."""
        tasks = expression_tasks(expr, self.voc)
        named = named_goals(expr, self.voc)  # the others never match: their values are left out
        goals = None if named is None else np.array([named])
        everywhere = self._everywhere(codes[None], goals, np.array([tasks]))[0]
        composed = compose(expr, everywhere, self.voc, tasks)[..., PICKUP]  # (poses, G or the named goals)
        geo = room_geometry(codes.shape[-1])
        facing = geo.front_cell.reshape(-1)  # the cell each pose row faces
        holds = self.object_cells(codes).reshape(-1)[facing]
        match = (composed.max(axis=-1) > self.threshold) & holds
        out = np.zeros(codes.size, dtype=bool)
        out[facing[match]] = True
        return out.reshape(codes.shape)

    def glimpsed(self, codes: np.ndarray, expr: Expr) -> np.ndarray:
        """(side, side) Boolean: the cells whose object matches ``expr`` as the learned map alone says (the pickup
        value facing it before any backup: its terminal reward), with no recurrence: a cheap first look, which
        :meth:`matching_cells` confirms."""
        first = getattr(self.net, "first_pickup_values", None)
        if first is None:  # a network without the method: the full reading
            return self.matching_cells(codes, expr)
        tasks = expression_tasks(expr, self.voc)
        key = (str(expr), tasks)
        if key not in self._glimpses:
            table = first(self._tiles())[:, list(tasks)]  # (codes, T', G): per tile, as a layout's cells are tiles
            composed = compose(expr, table[..., None], self.voc, tasks)[..., 0]  # (codes, G)
            holds = self._map_of_tiles()[1] > 0.5
            self._glimpses[key] = (composed.max(axis=-1) > self.threshold) & holds
        return self._glimpses[key][codes.astype(np.int64)]

    def _map_of_tiles(self) -> tuple[np.ndarray, np.ndarray]:
        """What the map reads of each tile: (passable, holds an object) probabilities, once; a door the door reader
        reads holds nothing, and is passable where a step enters it now."""
        if self._tile_map is None:
            passable, holds = (x[0] for x in self.net.cell_map(self._tiles()[None]))
            table = self.door_table(None)
            if table is not None:
                passable, holds, _ = door_map(passable, holds, (table.door, table.passable, table.opens))
            self._tile_map = (passable, holds)
        return self._tile_map

    def door_table(self, held: int | None) -> DoorTable | None:
        """The door reader's reading of every tile with goal ``held`` held (None: nothing), once per thing held;
        None without a door reader."""
        if self.doors is None:
            return None
        if held not in self._door_tables:
            tiles = tile_table(self.voc.world, self.doors.config.tile_size)
            table = door_table(self.doors, tiles, tiles[0 if held is None else FIRST_OBJECT + held])
            agent = agent_tile_code(self.voc.world, 0)
            for x in (table.door, table.passable, table.opens):
                x[agent : agent + 4] = False  # the agent's own tiles are never a layout's cells
            self._door_tables[held] = table
        return self._door_tables[held]

    def _doors_of(
        self, codes: np.ndarray, held: list[int | None] | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Per layout (B, side, side), as (B, cells): (door, entered now, opened by a toggle) as the door reader
        reads its cells with what is held (``held`` per layout; None: nothing); None where no layout has a door (the
        network's map alone)."""
        if self.doors is None:
            return None
        flat = codes.reshape(len(codes), -1).astype(np.int64)
        bare = cast(DoorTable, self.door_table(None))  # what is held changes what opens, not what a door is
        door = bare.door[flat]
        if not door.any():
            return None
        tables = [cast(DoorTable, self.door_table(h)) for h in held or [None] * len(codes)]
        return door, bare.passable[flat], np.stack([t.opens[c] for t, c in zip(tables, flat)])

    def unlocks(self, colour: str, held: ObjectDesc) -> bool:
        """Whether, as the door reader reads it, holding ``held`` lets a toggle open a locked door of ``colour``
        (False without a door reader)."""
        table = self.door_table(self.voc.goal_index[held])
        return table is not None and bool(table.opens[door_code(self.voc.world, colour, DOOR_LOCKED)])

    def opens_cells(self, codes: np.ndarray, held: int | None) -> np.ndarray:
        """(side, side) Boolean: the cells of ``codes`` the door reader reads as doors a toggle opens, with goal
        ``held`` held (None: nothing)."""
        table = self.door_table(held)
        if table is None:
            return np.zeros(codes.shape, dtype=bool)
        return np.asarray(table.opens[codes.astype(np.int64)])

    def _tiles(self) -> np.ndarray:
        if self._tile_features is None:
            self._tile_features = self.net.cell_features_of_tiles(tile_table(self.voc.world, self.tile_size))
        return self._tile_features


def _per_goal(tasks: np.ndarray, goals: int) -> np.ndarray:
    """Base tasks (B, T') asked for each of ``goals`` goals alike: (B, goals, T'), as the recurrence takes them."""
    return np.broadcast_to(tasks[:, None, :], (len(tasks), goals, tasks.shape[-1]))


def _torch() -> ModuleType:
    """The torch side of value functions (``--backend torch`` and training), imported only there: the numpy path
    never imports torch."""
    from robotask.core.values.nets import torch_inference

    return torch_inference


def save_artifact(net: ValueNet, manifest: dict, path: str | Path) -> dict:
    """Write weights and the sealed manifest (with checksums) as a new folder that replaces ``path`` at once;
    returns the sealed manifest."""
    return write_artifact(Path(path), manifest, {WEIGHTS: lambda p: _torch().save_weights(net, p)})


__all__ = [
    "MANIFEST",
    "MAPS_KEPT",
    "SCHEMA_VERSION",
    "WEIGHTS",
    "ValueFunctions",
    "check_values_manifest",
    "match_threshold",
    "save_artifact",
    "trained_spec",
]
