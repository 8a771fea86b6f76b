"""The pickup worlds: scenes, their seeded sampling, a minigrid environment and fast RGB frames."""

from __future__ import annotations

import random
from dataclasses import dataclass, replace
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces
from minigrid.core.constants import COLOR_NAMES, COLOR_TO_IDX, COLORS, OBJECT_TO_IDX
from minigrid.core.grid import Grid
from minigrid.core.mission import MissionSpace
from minigrid.core.world_object import Ball, Box, Door, Key, Wall
from minigrid.minigrid_env import MiniGridEnv

from robotask.core.attributes import ObjectDesc, Vocabulary, vocabulary
from robotask.core.dynamics import EMPTY, FIRST_OBJECT, WALL
from robotask.core.errors import InvalidInput
from robotask.core.planner import optimal_steps
from robotask.core.resolve import matches
from robotask.core.spec import SETTINGS, WorldSpec  # noqa: F401 (SETTINGS re-exported)
from robotask.core.tile_cache import cached_tiles

if TYPE_CHECKING:
    from robotask.core.expr import Expr

METAL_SHADE = 0.55
SAMPLE_TRIES = 10_000
"""Layouts drawn for one scene before the request is called impossible (a goal walled in by distractors)."""


def shade(colour: str, material: str | None) -> tuple[int, int, int]:
    """The RGB colour an object is drawn in: metal is a darker shade of its colour than plastic."""
    rgb = COLORS[colour].astype(float)
    if material == "metal":
        rgb = rgb * METAL_SHADE
    return int(rgb[0]), int(rgb[1]), int(rgb[2])


@dataclass(frozen=True)
class PlacedObject:
    desc: ObjectDesc
    pos: tuple[int, int]


@dataclass(frozen=True)
class Scene:
    """A layout of the world ``spec``: the goal object first, then the distractors, and the agent's pose."""

    spec: WorldSpec
    objects: tuple[PlacedObject, ...]
    agent_pos: tuple[int, int]
    agent_dir: int
    goal: int = 0

    @property
    def world(self) -> str:
        return self.spec.world

    @property
    def goal_object(self) -> PlacedObject:
        return self.objects[self.goal]

    def steps_to_nearest(self, desc: ObjectDesc) -> int | None:
        """The planner's fewest steps from the agent's pose to pick up an object identical to ``desc`` (the
        reference of evaluation; None when none can be reached)."""
        return optimal_steps(
            (*self.agent_pos, self.agent_dir),
            {o.pos for o in self.objects},
            [o.pos for o in self.objects if o.desc == desc],
            size=self.spec.grid,
        )

    def codes(self) -> np.ndarray:
        """The compact layout: a (grid, grid) uint8 array indexed [x, y]."""
        voc = vocabulary(self.world)
        grid = np.full((self.spec.grid, self.spec.grid), WALL, dtype=np.uint8)
        grid[1:-1, 1:-1] = EMPTY
        for obj in self.objects:
            grid[obj.pos] = FIRST_OBJECT + voc.goal_index[obj.desc]
        return grid


class SceneError(InvalidInput):
    """A scene request that cannot be met."""


def check_setting(spec: WorldSpec, setting: str, ambiguity: str) -> None:
    """Raise :class:`SceneError` when the setting or ambiguity class does not exist in the world ``spec``, or the
    setting asks for more distractors than it has."""
    world, voc = spec.world, spec.voc
    if setting not in SETTINGS:
        raise SceneError(f"unknown setting {setting!r}: choose one of {', '.join(SETTINGS)}")
    if setting != "random" and int(setting) > spec.distractors:
        raise SceneError(f"setting {setting} needs {setting} distractors; the world has {spec.distractors}")
    if ambiguity not in voc.class_names:
        raise SceneError(
            f"the {world}-attribute world has no attribute class {ambiguity!r}: "
            f"choose one of {', '.join(voc.class_names)}"
        )


def _random_desc(voc: Vocabulary, rng: np.random.Generator, fixed: dict[str, str] | None = None) -> ObjectDesc:
    values = {c.name: (fixed or {}).get(c.name) or c.values[rng.integers(len(c.values))] for c in voc.classes}
    return ObjectDesc(values["type"], values["colour"], values.get("material"))


def sample_scene(
    spec: WorldSpec,
    rng: np.random.Generator,
    setting: str = "random",
    ambiguity: str = "type",
    goal: ObjectDesc | None = None,
) -> Scene:
    """Sample a scene whose goal can be picked up within the step budget.

    Args:
        spec: the world: attributes, room, number of distractors, step budget.
        rng: the random generator (seeded by the caller for reproducibility).
        setting: ``"random"`` distractors, or ``"1"``-``"4"``: at least that many distractors share the goal's
            value of the ``ambiguity`` class (they may be identical to the goal).
        ambiguity: the attribute class the distractors share with the goal.
        goal: the goal object; sampled uniformly when None.
    """
    check_setting(spec, setting, ambiguity)
    voc = spec.voc
    goal = goal or _random_desc(voc, rng)
    sharing = 0 if setting == "random" else int(setting)
    size = spec.grid
    cells = [(x, y) for x in range(1, size - 1) for y in range(1, size - 1)]
    for _ in range(SAMPLE_TRIES):
        distractors = [_random_desc(voc, rng, {ambiguity: goal.value(ambiguity)}) for _ in range(sharing)]
        distractors += [_random_desc(voc, rng) for _ in range(spec.distractors - sharing)]
        rng.shuffle(distractors)
        picks = rng.choice(len(cells), size=2 + spec.distractors, replace=False)
        positions = [cells[i] for i in picks]
        objects = tuple(PlacedObject(d, p) for d, p in zip([goal, *distractors], positions[1:]))
        agent = positions[0]
        direction = int(rng.integers(4))
        scene = Scene(spec, objects, agent, direction)
        blocked = {o.pos for o in objects}
        steps = optimal_steps((*agent, direction), blocked, [objects[0].pos], size=size)
        if steps is not None and steps <= spec.budget:
            return scene
    raise SceneError(
        f"no scene of {SAMPLE_TRIES} drawn lets the agent reach its goal within {spec.budget} steps "
        f"({spec.label()}): use fewer distractors or more steps"
    )


# --- objects with a material -------------------------------------------------------------------------------

MATERIAL_INDEX = {None: 0, "metal": 1, "plastic": 2}
"""A material's index in the symbolic encoding (0: none); minigrid's state field holds ten times it."""


class _MaterialMixin:
    """A minigrid object with a material: metal is drawn darker, and the material is part of its encoding."""

    material: str | None = None

    def encode(self) -> tuple[int, int, int]:
        kind, colour, state = super().encode()  # type: ignore[misc]
        return kind, colour, state + 10 * MATERIAL_INDEX[self.material]

    def render(self, r: np.ndarray) -> np.ndarray:
        if self.material != "metal":
            super().render(r)  # type: ignore[misc]
            return r
        scratch = np.zeros_like(r)
        super().render(scratch)  # type: ignore[misc]
        mask = np.all(scratch == COLORS[self.color], axis=-1)  # type: ignore[attr-defined]
        r[mask] = shade(self.color, "metal")  # type: ignore[attr-defined]
        return r


class MaterialBall(_MaterialMixin, Ball):
    pass


class MaterialBox(_MaterialMixin, Box):
    pass


class MaterialKey(_MaterialMixin, Key):
    pass


_OBJECT_CLASSES = {"ball": MaterialBall, "box": MaterialBox, "key": MaterialKey}


def make_object(desc: ObjectDesc) -> Ball | Box | Key:
    """The minigrid object for a descriptor."""
    obj = _OBJECT_CLASSES[desc.type](desc.colour)
    obj.material = desc.material
    return obj


class UnsupportedRoom(InvalidInput):
    """A minigrid grid robotask cannot read: not one walled room of box / ball / key objects of its world."""


def layout_of_grid(grid: Grid, voc: Vocabulary) -> np.ndarray:
    """The compact layout (side, side) uint8, indexed [x, y], of any minigrid grid that is one square room walled
    all round and holding box / ball / key objects of the world ``voc`` (robotask's own rooms and BabyAI's
    single-room levels alike); the one layout builder of robotask's environment, the agent and the BabyAI runs.

    Raises:
        UnsupportedRoom: another kind of cell (a door, lava, a goal square), an inner wall, a grid that is not
            square, or an object the world has no descriptor for, named.
    """
    if grid.width != grid.height:
        raise UnsupportedRoom(f"the grid is {grid.width}x{grid.height}: robotask reads square rooms only")
    size = grid.width
    codes = np.full((size, size), WALL, dtype=np.uint8)
    codes[1:-1, 1:-1] = EMPTY
    for x in range(size):
        for y in range(size):
            obj = grid.get(x, y)
            border = x in (0, size - 1) or y in (0, size - 1)
            if border:
                if obj is None or obj.type != "wall":
                    raise UnsupportedRoom(f"the room is not walled all round ({_kind(obj)} at {x}, {y})")
                continue
            if obj is None:
                continue
            if obj.type not in ("box", "ball", "key"):
                raise UnsupportedRoom(
                    f"the room holds {_kind(obj)} at {x}, {y}: robotask plays single rooms of boxes, balls and keys"
                )
            desc = describe(obj)
            if desc not in voc.goal_index:
                raise UnsupportedRoom(
                    f"the {obj.color} {obj.type} at {x}, {y} is not an object of the {voc.world}-attribute world"
                )
            codes[x, y] = FIRST_OBJECT + voc.goal_index[desc]
    return codes


def _kind(obj: Any) -> str:
    return "nothing" if obj is None else f"a {obj.type}"


def describe(obj: Any) -> ObjectDesc:
    """The descriptor of a minigrid object made by :func:`make_object`."""
    return ObjectDesc(obj.type, obj.color, getattr(obj, "material", None))


# --- fast frames ---------------------------------------------------------------------------------------------


@cache
def tile_table(world: str, tile_size: int) -> np.ndarray:
    """Every tile a frame can contain, drawn by minigrid once (and kept on disk: :mod:`.tile_cache`).

    Rows: empty floor, wall, one per goal object (in vocabulary order), the agent facing 0..3, then the doors of
    every colour in each state (:func:`door_code`).
    """
    voc = vocabulary(world)

    def draw() -> np.ndarray:
        tiles = [Grid.render_tile(None, None, False, tile_size), Grid.render_tile(Wall(), None, False, tile_size)]
        tiles += [Grid.render_tile(make_object(g), None, False, tile_size) for g in voc.goals]
        tiles += [Grid.render_tile(None, d, False, tile_size) for d in range(4)]
        tiles += [Grid.render_tile(make_door(c, s), None, False, tile_size) for c in DOOR_COLOURS for s in range(3)]
        return np.stack(tiles).astype(np.uint8)

    return cached_tiles(world, tile_size, first_door_code(world) + 3 * len(DOOR_COLOURS), draw)


def agent_tile_code(world: str, direction: int) -> int:
    """The row of :func:`tile_table` holding the agent facing ``direction``."""
    return FIRST_OBJECT + len(vocabulary(world).goals) + direction


DOOR_COLOURS = tuple(COLOR_NAMES)
"""The colours a door can have (minigrid's six)."""
DOOR_OPEN, DOOR_CLOSED, DOOR_LOCKED = 0, 1, 2
"""minigrid's states of a door (the third channel of a door's cell in an observation)."""


def make_door(colour: str, state: int) -> Door:
    """A minigrid door of ``colour`` in ``state`` (:data:`DOOR_OPEN`, :data:`DOOR_CLOSED`, :data:`DOOR_LOCKED`)."""
    return Door(colour, is_open=state == DOOR_OPEN, is_locked=state == DOOR_LOCKED)


def first_door_code(world: str) -> int:
    """The first row of :func:`tile_table` holding a door (after the agent's four)."""
    return agent_tile_code(world, 0) + 4


def door_code(world: str, colour: str, state: int) -> int:
    """The layout code (a row of :func:`tile_table`) of a door of ``colour`` in ``state``: a cell the value
    network's door reader reads (:mod:`robotask.core.values.doors`)."""
    return first_door_code(world) + 3 * DOOR_COLOURS.index(colour) + state


def with_agent(world: str, codes: np.ndarray, pos: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Tile codes of a batch of layouts (B, grid, grid) with the agent's tile (per direction) written at its cell
    (B, 2): what a frame shows, one code per cell (int64, a copy)."""
    out = codes.astype(np.int64).copy()
    out[np.arange(len(out)), pos[:, 0], pos[:, 1]] = agent_tile_code(world, 0) + direction
    return out


def render_frames(world: str, codes: np.ndarray, pos: np.ndarray, direction: np.ndarray, tile_size: int) -> np.ndarray:
    """RGB frames of a batch of layouts, bit-identical to minigrid's ``get_frame`` of the same grids.

    Args:
        codes: (B, grid, grid) layouts indexed [b, x, y].
        pos: (B, 2) agent positions. direction: (B,) agent directions.

    Returns:
        (B, H, W, 3) uint8 frames.
    """
    table = tile_table(world, tile_size)
    codes = with_agent(world, codes, pos, direction)
    tiles = table[codes.transpose(0, 2, 1)]  # (B, y, x, t, t, 3)
    n, h, w, t = tiles.shape[:4]
    return tiles.transpose(0, 1, 3, 2, 4, 5).reshape(n, h * t, w * t, 3)


def symbolic_grid(world: str, codes: np.ndarray, pos: tuple[int, int], direction: int) -> np.ndarray:
    """The symbolic encoding, (grid, grid, 4) uint8 indexed [x, y]:
    minigrid object index, colour index, material (0 none, 1 metal, 2 plastic), agent direction + 1 (0 elsewhere).
    """
    out = np.zeros((*codes.shape, 4), dtype=np.uint8)
    out[..., :3] = _symbol_table(world)[codes]
    out[pos[0], pos[1], 3] = direction + 1
    return out


@cache
def _symbol_table(world: str) -> np.ndarray:
    """(code, 3): the symbolic (object, colour, material) of every layout code."""
    voc = vocabulary(world)
    table = np.zeros((FIRST_OBJECT + len(voc.goals), 3), dtype=np.uint8)
    table[EMPTY, 0] = OBJECT_TO_IDX["empty"]
    table[WALL, :2] = OBJECT_TO_IDX["wall"], COLOR_TO_IDX["grey"]
    for i, g in enumerate(voc.goals):
        table[FIRST_OBJECT + i] = OBJECT_TO_IDX[g.type], COLOR_TO_IDX[g.colour], MATERIAL_INDEX[g.material]
    return table


# --- the environment ----------------------------------------------------------------------------------------


class PickupEnv(MiniGridEnv):
    """
    ## Description
    A square room (5x5 by default, the thesis' world; up to 16x16) holding one goal object and its distractors
    (four in the 5x5 room), fully observable: the :class:`~robotask.core.spec.WorldSpec` says which.
    Objects are a box, ball or key of a colour and, in the three-attribute world, of a material (metal is drawn in
    a darker shade of its colour than plastic). The agent starts at a random cell facing a random direction.

    ## Mission
    "pick up the {colour} [{material}] {type}"

    ## Action space
    | Num | Name | Action |
    |-----|------|--------|
    | 0 | left | turn left |
    | 1 | right | turn right |
    | 2 | forward | move forward |
    | 3 | pickup | pick up the object in front |
    | 4 | drop | drop the carried object in front |

    ## Observation space
    A dict: ``rgb``, the RGB frame of the whole grid (tile size configurable; 12 gives 84x84x3), and ``grid``, the
    symbolic encoding of :func:`symbolic_grid`.

    ## Rewards
    ``1 - 0.9 * (step_count / max_steps)`` for picking up an object identical to the goal, 0 otherwise.

    ## Termination
    The episode ends when an object identical to the goal is picked up, and is truncated after the world's step
    budget (20 steps in the 5x5 room). A wrong pickup does not end it: the object can be dropped again.
    """

    def __init__(
        self,
        world_spec: WorldSpec | None = None,
        tile_size: int = 12,
        setting: str = "random",
        ambiguity: str = "type",
        render_mode: str | None = None,
        observe: bool = True,
        max_steps: int | None = None,
    ) -> None:
        """``world_spec``: the world (default: the thesis' two-attribute 5x5 room). ``observe``: build the
        observation on every step and reset. False returns an empty observation, for callers that read the state
        through :meth:`codes` and :meth:`frame` when they need it (evaluation). ``max_steps``: the step budget,
        as every ``MiniGridEnv`` takes it (default: the world's)."""
        spec = world_spec or WorldSpec()
        if max_steps is not None:
            spec = replace(spec, budget=int(max_steps))
        self.world_spec = spec
        check_setting(spec, setting, ambiguity)
        self.observe = observe
        self.world = spec.world
        self.voc = spec.voc
        self.setting, self.ambiguity, self.frame_tile = setting, ambiguity, tile_size
        self.scene: Scene | None = None
        self._requested: Scene | None = None
        self._codes: np.ndarray | None = None
        super().__init__(
            mission_space=MissionSpace(mission_func=lambda: "pick up the object"),
            grid_size=spec.grid,
            max_steps=spec.budget,
            see_through_walls=True,
            render_mode=render_mode,
            tile_size=tile_size,
            highlight=False,
        )
        self.action_space = spaces.Discrete(5)
        side = spec.grid * tile_size
        self.observation_space = spaces.Dict(
            {
                "rgb": spaces.Box(0, 255, (side, side, 3), dtype=np.uint8),
                "grid": spaces.Box(0, 255, (spec.grid, spec.grid, 4), dtype=np.uint8),
            }
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        self._requested = (options or {}).get("scene")
        return super().reset(seed=seed)

    def _gen_grid(self, width: int, height: int) -> None:
        scene = self._requested or sample_scene(self.world_spec, self.np_random, self.setting, self.ambiguity)
        if scene.spec.grid != width:
            raise SceneError(
                f"a scene of a {scene.spec.room}x{scene.spec.room} room does not fit this "
                f"{self.world_spec.room}x{self.world_spec.room} environment"
            )
        self.scene = scene
        self._codes = None
        self.grid = Grid(width, height)
        self.grid.wall_rect(0, 0, width, height)
        for obj in scene.objects:
            self.grid.set(*obj.pos, make_object(obj.desc))
        self.agent_pos = scene.agent_pos
        self.agent_dir = scene.agent_dir
        goal = scene.goal_object.desc
        self.goal_desc = goal
        self.mission = f"pick up the {goal.words()}"

    def codes(self) -> np.ndarray:
        """The current layout (read-only), read from the grid once per change: objects may have been picked up
        and dropped elsewhere."""
        if self._codes is None:
            self._codes = self._read_codes()
            self._codes.setflags(write=False)
        return self._codes

    def _read_codes(self) -> np.ndarray:
        return layout_of_grid(self.grid, self.voc)

    def objects(self) -> list[PlacedObject]:
        """Ground truth: the objects now on the grid (for tests, the simulated user and evaluation only)."""
        codes = self.codes()
        return [
            PlacedObject(self.voc.goals[codes[x, y] - FIRST_OBJECT], (int(x), int(y)))
            for x, y in zip(*np.nonzero(codes >= FIRST_OBJECT))
        ]

    def frame(self, tile_size: int | None = None, codes: np.ndarray | None = None) -> np.ndarray:
        """The RGB frame of the whole grid (``codes``: the current layout, when the caller has it already)."""
        codes = self.codes() if codes is None else codes
        pos, direction = np.array([self.agent_pos]), np.array([self.agent_dir])
        return render_frames(self.world, codes[None], pos, direction, tile_size or self.frame_tile)[0]

    def gen_obs(self) -> dict[str, np.ndarray]:
        if not self.observe:
            return {}
        codes = self.codes()
        grid = symbolic_grid(self.world, codes, tuple(self.agent_pos), int(self.agent_dir))
        return {"rgb": self.frame(codes=codes), "grid": grid}

    def render(self) -> np.ndarray | None:
        if self.render_mode == "rgb_array":
            return self.frame()
        return None

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict[str, Any]]:  # type: ignore[override]
        carried_before = self.carrying
        if action in (self.actions.pickup, self.actions.drop, self.actions.toggle):
            self._codes = None  # the layout may change
        obs, _, _, truncated, info = super().step(action)
        reward, terminated = 0.0, False
        info = dict(info)
        if self.carrying is not None and carried_before is None:
            picked = describe(self.carrying)
            info["picked"] = picked
            if picked == self.goal_desc:
                terminated = True
                reward = float(self._reward())
        return obs, reward, terminated, truncated, info


SCENE_DRAWS = 1000
"""Scenes tried for one that holds an object the words fit, before the last one drawn is used as it is."""


def reset_to_a_scene_for(env: PickupEnv, expr: Expr | None, rng: random.Random, draws: int = SCENE_DRAWS) -> int:
    """Reset ``env`` to a new scene that holds at least one object ``expr`` fits (any object when ``expr`` is None)
    that can be fetched within the step budget, as the thesis' episodes always hold their target; returns the
    scene's seed (``env.reset(seed=...)`` gives it
    again). The object list only chooses the scene: what the robot then does comes from its learned values alone.

    Args:
        env: the environment to reset.
        expr: the request's expression, or None.
        rng: a ``random.Random`` that draws the seeds.
        draws: scenes tried before the last one is kept as it is.
    """
    for _ in range(draws):
        seed = rng.randrange(2**31)
        env.reset(seed=seed)
        objects = env.objects()
        blocked = {o.pos for o in objects}
        start = (int(env.agent_pos[0]), int(env.agent_pos[1]), int(env.agent_dir))
        fits = [o.pos for o in objects if expr is None or matches(expr, o.desc, env.voc)]
        steps = optimal_steps(start, blocked, fits, size=env.world_spec.grid) if fits else None
        if steps is not None and steps <= env.world_spec.budget:  # one of them can be fetched in time
            break
    return seed
