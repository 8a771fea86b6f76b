"""The door reader: door cells in the learned map (learned from minigrid transitions), the recurrence's step onto a
door a toggle opens, and rooms without doors valued exactly as before."""

from __future__ import annotations

import json

import numpy as np
import pytest
from minigrid.core.world_object import Key
from typer.testing import CliRunner

from robotask.cli.app import app
from robotask.core.artifacts import sha256_file, shipped_artifact
from robotask.core.dynamics import EMPTY, FIRST_OBJECT, WALL
from robotask.core.values.doors import DOOR_WEIGHTS, load_door_reader
from robotask.core.values.functions import ValueFunctions
from robotask.core.world import (
    DOOR_CLOSED,
    DOOR_COLOURS,
    DOOR_LOCKED,
    DOOR_OPEN,
    door_code,
    first_door_code,
    make_door,
    make_object,
    tile_table,
)


@pytest.fixture(scope="module")
def values() -> ValueFunctions:
    return ValueFunctions.load(shipped_artifact("values", "two"))


def test_the_shipped_reader_reads_every_door_and_nothing_else(values):
    voc = values.voc
    doors = set(range(first_door_code("two"), first_door_code("two") + 3 * len(DOOR_COLOURS)))
    for held in [None, *range(len(voc.goals))]:
        table = values.door_table(held)
        assert table is not None
        assert set(np.flatnonzero(table.door).tolist()) == doors
        for colour in DOOR_COLOURS:
            for state in (DOOR_OPEN, DOOR_CLOSED, DOOR_LOCKED):
                code = door_code("two", colour, state)
                thing = None if held is None else make_object(voc.goals[held])
                key_fits = isinstance(thing, Key) and thing.color == colour
                assert table.passable[code] == (state == DOOR_OPEN)
                assert table.opens[code] == (state == DOOR_CLOSED or (state == DOOR_LOCKED and key_fits))


def test_door_tiles_are_minigrid_doors():
    tiles = tile_table("two", 8)
    from minigrid.core.grid import Grid

    for colour in DOOR_COLOURS:
        for state in range(3):
            drawn = Grid.render_tile(make_door(colour, state), None, False, 8).astype(np.uint8)
            assert np.array_equal(tiles[door_code("two", colour, state)], drawn)


def _room(door: int | None, goal: int) -> np.ndarray:
    """A 9x9 room cut by a wall at x = 4 with ``door`` in it at y = 4 (None: a wall there too), the goal behind."""
    codes = np.full((9, 9), EMPTY, np.uint8)
    codes[[0, -1], :] = codes[:, [0, -1]] = WALL
    codes[4, 1:8] = WALL
    if door is not None:
        codes[4, 4] = door
    codes[6, 6] = FIRST_OBJECT + goal
    return codes


def test_a_door_a_toggle_opens_is_one_step_further_than_an_open_one(values):
    goal = 3
    s, g = float(values.net.step_reward), values.net.gamma

    def forward(state: int, held: int | None = None) -> float:
        codes = _room(door_code("two", "red", state), goal)
        q = values.evaluate_layouts(codes[None], np.array([[3, 4]]), np.array([0]), held=[held])
        return float(q[0, :, goal, 2].max())

    assert forward(DOOR_CLOSED) == pytest.approx(s + g * forward(DOOR_OPEN), abs=1e-5)
    walled = values.evaluate_layouts(_room(None, goal)[None], np.array([[3, 4]]), np.array([0]))
    assert forward(DOOR_LOCKED) == pytest.approx(float(walled[0, :, goal, 2].max()), abs=1e-4)  # a wall
    red_key = next(i for i, d in enumerate(values.voc.goals) if d.type == "key" and d.colour == "red")
    assert forward(DOOR_LOCKED, red_key) == pytest.approx(forward(DOOR_CLOSED), abs=1e-6)


def test_rooms_without_doors_are_valued_exactly_as_without_a_reader(values):
    bare = ValueFunctions(values.net, values.voc, values.manifest, values.spec, doors=None)
    rng = np.random.default_rng(0)
    for _ in range(20):
        codes = np.full((7, 7), EMPTY, np.uint8)
        codes[[0, -1], :] = codes[:, [0, -1]] = WALL
        inner = rng.integers(0, 4, (5, 5))
        codes[1:-1, 1:-1] = np.where(inner == 0, FIRST_OBJECT + rng.integers(0, 18, (5, 5)), EMPTY)
        codes[rng.integers(1, 6), rng.integers(1, 6)] = EMPTY
        pos = np.argwhere(codes == EMPTY)[:1]
        held = [int(rng.integers(0, 18))]
        a = values.evaluate_layouts(codes[None], pos, np.array([1]), held=held)
        b = bare.evaluate_layouts(codes[None], pos, np.array([1]))
        assert a.tobytes() == b.tobytes()


def test_training_is_reproducible_and_writes_a_checked_artifact(tmp_path):
    runner = CliRunner()
    for name in ("a", "b"):
        result = runner.invoke(app, ["train", "doors", "--out", str(tmp_path / name), "--updates", "30"])
        assert result.exit_code == 0, result.output
    assert sha256_file(tmp_path / "a" / DOOR_WEIGHTS) == sha256_file(tmp_path / "b" / DOOR_WEIGHTS)
    manifest = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert manifest["config"]["seed"] == 0 and manifest["probes"] == 38 * 19
    assert load_door_reader("two", tmp_path / "a") is not None
    again = runner.invoke(app, ["train", "doors", "--out", str(tmp_path / "a")])
    assert again.exit_code == 2 and "--overwrite" in again.output
    (tmp_path / "a" / DOOR_WEIGHTS).write_bytes(b"damaged")
    from robotask.core.errors import ArtifactError

    with pytest.raises(ArtifactError, match="damaged"):
        load_door_reader("two", tmp_path / "a")


def test_the_shipped_reader_records_its_training():
    manifest = json.loads((shipped_artifact("doors", "two") / "manifest.json").read_text())
    assert manifest["metrics"]["door_accuracy"] == 1.0
    assert manifest["metrics"]["opens_accuracy_on_doors"] == 1.0
    assert set(manifest["checksums"]) == {DOOR_WEIGHTS, "manifest"}


def test_the_torch_backend_reads_doors_the_same(values):
    torch_values = ValueFunctions.load(shipped_artifact("values", "two"), backend="torch")
    for state in (DOOR_OPEN, DOOR_CLOSED, DOOR_LOCKED):
        codes = _room(door_code("two", "blue", state), 5)
        a = values.evaluate_layouts(codes[None], np.array([[2, 3]]), np.array([1]), held=[None])
        b = torch_values.evaluate_layouts(codes[None], np.array([[2, 3]]), np.array([1]), held=[None])
        np.testing.assert_allclose(a, b, atol=1e-4)
        assert (a.argmax(-1) == b.argmax(-1)).all()


def test_the_observation_policy_knows_which_key_opens_a_door_from_the_reader():
    from robotask.core.attributes import ObjectDesc
    from robotask.core.loop.agent import Agent

    seen = Agent.for_world("two").policy()._map
    assert seen.unlocks.__self__.doors is not None  # type: ignore[attr-defined]  # the value functions' reader
    for colour in DOOR_COLOURS:
        assert seen.openers(colour) == [ObjectDesc("key", colour)]


def test_a_damaged_door_reader_is_refused_with_the_command_that_retrains_it(tmp_path):
    import shutil

    models = tmp_path / "models"
    for kind in ("values", "translator", "doors"):
        shutil.copytree(shipped_artifact(kind, "two"), models / f"{kind}-two")
    (models / "doors-two" / DOOR_WEIGHTS).write_bytes(b"not weights")
    result = CliRunner().invoke(
        app,
        [
            "say",
            "pick up the ball",
            "--user",
            "alice",
            "--profiles-dir",
            str(tmp_path / "p"),
            "--models",
            str(models),
            "--seed",
            "1",
        ],
    )
    assert result.exit_code != 0 and "Traceback" not in result.output
    assert "door reader" in result.output and "robotask train doors --world two" in result.output
