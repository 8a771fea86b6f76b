import json

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from robotask.core.artifacts import seal
from robotask.core.attributes import TWO, vocabulary
from robotask.core.errors import ArtifactError
from robotask.core.expr import parse
from robotask.core.spec import WorldSpec
from robotask.core.values import (
    NetworkConfig,
    ValueFunctions,
    bounds,
    build_network,
    compose,
    default_tiles,
    expression_tasks,
    policy,
    q_and,
    q_not,
    q_or,
    satisfiable,
    save_artifact,
)
from robotask.core.values.nets.value_iteration import PlanMap
from robotask.core.world import sample_scene
from tests.oracle import select

floats = st.floats(-3, 3, allow_nan=False, width=32)
tensors = arrays(np.float32, (4, 5), elements=floats)


@settings(max_examples=100, deadline=None)
@given(tensors, tensors, tensors)
def test_boolean_laws(a, b, c):
    eq = np.array_equal
    assert eq(q_and(a, a), a) and eq(q_or(a, a), a)
    assert eq(q_and(a, b), q_and(b, a)) and eq(q_or(a, b), q_or(b, a))
    assert eq(q_and(a, q_or(a, b)), a) and eq(q_or(a, q_and(a, b)), a)
    assert eq(q_and(a, q_and(b, c)), q_and(q_and(a, b), c))


@settings(max_examples=100, deadline=None)
@given(tensors, tensors, tensors, tensors)
def test_not_and_de_morgan_within_bounds(a, b, x, y):
    upper, lower = np.maximum(x, y) + 0.5, np.minimum(x, y) - 0.5
    a, b = np.clip(a, lower, upper), np.clip(b, lower, upper)
    assert np.allclose(q_not(q_not(a, upper, lower), upper, lower), a, atol=1e-5)
    assert np.allclose(
        q_not(q_and(a, b), upper, lower), q_or(q_not(a, upper, lower), q_not(b, upper, lower)), atol=1e-5
    )
    assert np.allclose(
        q_not(q_or(a, b), upper, lower), q_and(q_not(a, upper, lower), q_not(b, upper, lower)), atol=1e-5
    )


def _exact_like(voc):
    """Base values shaped like optimal extended values: +1 for goals in the task, -0.5 otherwise."""
    member = np.asarray(voc.membership(), dtype=np.float32)  # (T, G)
    return np.repeat((member * 1.5 - 0.5)[:, :, None], 4, axis=2)


def test_compose_selects_matching_goals():
    voc = TWO
    q = _exact_like(voc)
    sat = satisfiable(compose(parse("pickup_red AND pickup_ball"), q, voc))
    assert [voc.goals[i].words() for i in np.flatnonzero(sat)] == ["red ball"]
    sat = satisfiable(compose(parse("pickup_ball AND NOT pickup_red"), q, voc))
    assert {voc.goals[i].words() for i in np.flatnonzero(sat)} == {
        f"{c} ball" for c in voc.classes[1].values if c != "red"
    }
    upper, lower = bounds(q, voc)
    assert bool((satisfiable(upper)).all()) and not bool(satisfiable(lower).any())


def test_policy_is_argmax_of_max_over_goals():
    q = np.zeros((3, 4), dtype=np.float32)
    q[1, 2] = 1.0
    q[2, 0] = 0.5
    assert int(policy(q)) == 2


def test_frame_and_tile_paths_agree():
    voc = TWO
    net = build_network(NetworkConfig(), voc)
    from robotask.core.training import agent_codes
    from robotask.core.world import render_frames, sample_scene

    rng = np.random.default_rng(0)
    scenes = [sample_scene(WorldSpec("two"), rng) for _ in range(3)]
    codes = np.stack([s.codes() for s in scenes])
    pos = np.array([s.agent_pos for s in scenes])
    d = np.array([s.agent_dir for s in scenes])
    pose = torch.as_tensor(np.c_[pos, d])
    frames = torch.as_tensor(render_frames("two", codes, pos, d, 8))
    via_tiles = net.forward_cells(
        net.cell_features_of_tiles(default_tiles("two", 8))[torch.as_tensor(agent_codes("two", codes, pose.numpy()))],
        pose,
    )
    assert torch.allclose(net(frames, pose), via_tiles, atol=1e-5)
    # a network that evaluates every task answers requests for a few of them with those tasks of all of them
    vf = ValueFunctions(net, voc, {})
    tasks, goals = np.array([[4, 0]] * 3), np.array([[2]] * 3)
    full = vf.evaluate_layouts(codes, pos, d)
    assert np.allclose(vf.evaluate_layouts(codes, pos, d, goals, tasks), full[:, [4, 0]][:, :, [2]], atol=1e-5)


def test_artifact_errors(tmp_path):
    with pytest.raises(ArtifactError, match="no value-function artifact"):
        ValueFunctions.load(tmp_path / "missing")
    net = build_network(NetworkConfig(), TWO)
    manifest = {
        "kind": "values",
        "schema_version": 2,
        "world": "two",
        "network": NetworkConfig().__dict__,
        "spec": WorldSpec().as_dict(),
        "tokens": list(TWO.tokens),
        "goals": [g.as_dict() for g in TWO.goals],
    }
    sealed = save_artifact(net, manifest, tmp_path / "a")
    assert set(sealed["checksums"]) == {"values.safetensors", "manifest"}
    assert ValueFunctions.load(tmp_path / "a").voc.world == "two"
    with pytest.raises(ArtifactError, match="two-attribute world, not three"):
        ValueFunctions.load(tmp_path / "a", "three")
    weights = (tmp_path / "a" / "values.safetensors").read_bytes()
    (tmp_path / "a" / "values.safetensors").write_bytes(b"garbage")
    with pytest.raises(ArtifactError, match="damaged"):
        ValueFunctions.load(tmp_path / "a")
    (tmp_path / "a" / "values.safetensors").write_bytes(weights)
    (tmp_path / "a" / "manifest.json").write_text("{nope")
    with pytest.raises(ArtifactError, match="corrupt manifest"):
        ValueFunctions.load(tmp_path / "a")
    (tmp_path / "a" / "manifest.json").write_text(json.dumps({**sealed, "schema_version": 99}))
    with pytest.raises(ArtifactError, match="changed after training"):
        ValueFunctions.load(tmp_path / "a")
    (tmp_path / "a" / "manifest.json").write_text(
        json.dumps(seal({**sealed, "schema_version": 99}, tmp_path / "a", ["values.safetensors"]))
    )
    with pytest.raises(ArtifactError, match="schema"):
        ValueFunctions.load(tmp_path / "a")


@pytest.mark.parametrize("world", ["two", "three"])
def test_layout_values_equal_the_values_of_the_rendered_frame_for_any_goals_and_tasks(world):
    from robotask.cli.models import load_values
    from robotask.core.world import render_frames, sample_scene

    vf = load_values(world)
    rng = np.random.default_rng(3)
    scenes = [sample_scene(WorldSpec(world), rng) for _ in range(8)]
    codes = np.stack([s.codes() for s in scenes])
    pos, d = np.array([s.agent_pos for s in scenes]), np.array([s.agent_dir for s in scenes])
    frames = render_frames(world, codes, pos, d, vf.tile_size)
    from_frames = vf.evaluate(frames, np.c_[pos, d])
    full = vf.evaluate_layouts(codes, pos, d)
    assert np.allclose(full, from_frames, atol=1e-4)
    goals = rng.integers(len(vf.voc.goals), size=(8, 2))
    goal_frames = vf.evaluate(frames, np.c_[pos, d], goals)
    assert np.allclose(vf.evaluate_layouts(codes, pos, d, goals), goal_frames, atol=1e-4)
    assert np.array_equal(codes, np.stack([s.codes() for s in scenes]))  # the layouts are not written to
    # a few tasks: the same values as those tasks of all of them
    tasks = np.stack([rng.choice(len(vf.voc.tokens), size=2, replace=False) for _ in scenes])
    chosen = full[np.arange(len(scenes))[:, None], tasks]
    assert np.allclose(vf.evaluate_layouts(codes, pos, d, tasks=tasks), chosen, atol=1e-5)
    assert np.allclose(vf.evaluate(frames, np.c_[pos, d], tasks=tasks), chosen, atol=1e-4)
    one = vf.evaluate_layouts(codes, pos, d, goals[:, :1], tasks)
    assert np.allclose(one[:, :, 0], chosen[np.arange(len(scenes)), :, goals[:, 0]], atol=1e-5)
    expr = parse(f"{vf.voc.tokens[0]} AND NOT {vf.voc.tokens[-1]}")
    assert np.allclose(vf.composed(expr, frames, np.c_[pos, d]), compose(expr, full, vf.voc), atol=1e-4)


class _RandomValues:
    """Random base-task values, one sample per x coordinate of the pose."""

    def __init__(self, voc, q) -> None:
        self.voc, self.q = voc, q

    def evaluate_layouts(self, codes, pos, direction, goals=None, tasks=None):
        return select(self.q[pos[:, 0]], goals, tasks)


@pytest.mark.parametrize("world", ["two", "three"])
def test_acting_requests_give_the_policy_of_the_full_description_restricted_to_the_goal(world):
    from robotask.core.loop.interaction import ValueRequest, drive

    voc = vocabulary(world)
    gen = np.random.default_rng(7)
    q = gen.standard_normal((40, len(voc.tokens), len(voc.goals), 4)).astype(np.float32)
    goals = gen.integers(len(voc.goals), size=40).tolist()
    values = _RandomValues(voc, q)

    def act(n: int, g: int):
        return (yield ValueRequest(values, np.zeros((7, 7), np.uint8), np.array([[n, 0, 0]]), g))

    got = drive([act(n, g) for n, g in enumerate(goals)])
    for n, g in enumerate(goals):
        expr = parse(" AND ".join(voc.full_expression_tokens(voc.goals[g])))
        assert np.allclose(got[n], compose(expr, q[n], voc)[g])


EXPRESSIONS = [
    "pickup_red",
    "pickup_red AND pickup_ball",
    "pickup_ball AND NOT pickup_red",
    "(pickup_blue OR pickup_green) AND NOT pickup_key",
    "NOT pickup_box",
]


@pytest.mark.parametrize("text", EXPRESSIONS)
def test_composing_only_the_tasks_an_expression_reads_gives_the_same_values(text):
    voc = TWO
    expr = parse(text)
    tasks = expression_tasks(expr, voc)
    assert set(tasks) >= {
        voc.tokens.index(t) for t in text.replace("(", " ").replace(")", " ").split() if t.startswith("pickup_")
    }
    q = np.random.default_rng(1).standard_normal((3, len(voc.tokens), len(voc.goals), 4)).astype(np.float32)
    assert np.array_equal(compose(expr, q[:, list(tasks)], voc, tasks), compose(expr, q, voc))
    with pytest.raises(ValueError, match="not task"):
        compose(expr, q[:, list(tasks[1:])], voc, tasks[1:])


def test_cell_features_of_frames_equal_the_per_cell_conv():
    net = build_network(NetworkConfig(), vocabulary("two"))
    frames = torch.randint(0, 256, (3, 56, 56, 3), dtype=torch.uint8)
    conv = net.cell(frames.permute(0, 3, 1, 2).float() / 255.0).permute(0, 3, 2, 1).reshape(3, 49, -1)
    assert torch.allclose(net.cell_features_of_frames(frames), conv, atol=1e-5)


@pytest.mark.parametrize("world", ["two", "three"])
def test_value_iteration_recurrence_on_the_true_map_gives_the_exact_values(world):
    """The value-iteration network's recurrence, fed the true map (free cells, objects, terminal rewards) and step
    reward, reproduces the planner's exact extended values at every pose."""
    from robotask.core.dynamics import room_geometry
    from robotask.core.planner import extended_values
    from robotask.core.training import RewardConfig
    from robotask.core.values import ValueIterationNet
    from robotask.core.world import FIRST_OBJECT, sample_scene

    voc, rw = vocabulary(world), RewardConfig()
    net = build_network(NetworkConfig(arch="value-iteration", iterations=40), voc)
    assert isinstance(net, ValueIterationNet)
    member = np.asarray(voc.membership(), dtype=bool)
    codes = sample_scene(WorldSpec(world), np.random.default_rng(3)).codes()
    exact = extended_values(
        codes, len(voc.goals), member, rw.r_max, rw.r_min, rw.r_min_bar, rw.step, rw.gamma, FIRST_OBJECT
    )
    flat = torch.as_tensor(codes.reshape(-1).astype(np.int64))
    holds = (flat >= FIRST_OBJECT).float()[None]
    reward = torch.full((1, len(voc.goals), len(voc.tokens), 49), rw.r_min_bar)
    for c in torch.nonzero(holds[0]).flatten().tolist():
        o = int(flat[c]) - FIRST_OBJECT
        reward[0, o, :, c] = torch.where(torch.as_tensor(member[:, o]), rw.r_max, rw.r_min)
    geo = room_geometry(7)
    front = torch.from_numpy(geo.front_cell)
    m = PlanMap(
        size=7,
        passable_f=(flat == 0).float()[None][:, front][:, None, None],
        stay_unless_object=1 - holds[:, front][:, None, None],
        pick_terminal=holds[:, front][:, None, None] * reward[..., front],
        passable_logit=torch.zeros(1, 49),
        holds_logit=torch.zeros(1, 49),
        reward=reward,
    )
    with torch.no_grad():
        net.step_reward.fill_(rw.step)
        v = torch.zeros(1, len(voc.goals), len(voc.tokens), 4, len(geo.interior))
        for _ in range(39):
            v = net._backup(v, m)
        poses = torch.tensor(
            [[c // 7, c % 7, d] for c in geo.interior.tolist() if codes.reshape(-1)[c] == 0 for d in range(4)]
        )
        q = net.values_at(v, m, poses[None])[0]  # (P, T, G, A)
    want = torch.as_tensor(exact[poses[:, 0], poses[:, 1], poses[:, 2]], dtype=torch.float32)
    assert torch.allclose(q, want, atol=1e-4)


def test_value_iteration_map_is_the_same_from_every_pose():
    """The agent's cell is read as floor, so the values of every pose come from one recurrence over the layout."""
    from robotask.core.training import agent_codes
    from robotask.core.world import sample_scene

    voc = vocabulary("two")
    torch.manual_seed(0)
    net = build_network(NetworkConfig(arch="value-iteration", iterations=8), voc)
    scene = sample_scene(WorldSpec("two"), np.random.default_rng(4))
    codes = scene.codes()
    table = net.cell_features_of_tiles(default_tiles("two", 8))
    free = [(x, y, d) for x in range(7) for y in range(7) for d in range(4) if codes[x, y] == 0]
    poses = torch.tensor(free)
    with torch.no_grad():
        per_pose = net.forward_cells(
            table[torch.as_tensor(agent_codes("two", np.repeat(codes[None], len(free), 0), poses.numpy()))], poses
        )
        v, m = net.value_map(table[torch.as_tensor(codes.reshape(1, -1).astype(np.int64))])
        from_map = net.values_at(v, m, poses[None])[0]
    assert torch.allclose(per_pose, from_map, atol=1e-6)


def test_value_iteration_layout_values_equal_those_of_the_frames_and_are_kept_per_layout():
    from robotask.core.values import MAPS_KEPT
    from robotask.core.world import render_frames, sample_scene

    voc = vocabulary("three")
    torch.manual_seed(1)
    vf = ValueFunctions(build_network(NetworkConfig(arch="value-iteration", iterations=8), voc), voc, {})
    scene = sample_scene(WorldSpec("three"), np.random.default_rng(5))
    codes = scene.codes()
    free = np.array([(x, y, d) for x in range(7) for y in range(7) for d in range(4) if codes[x, y] == 0][:12])
    batch = np.repeat(codes[None], len(free), 0)
    pos, d = free[:, :2], free[:, 2]
    from_frames = vf.evaluate(render_frames("three", batch, pos, d, vf.tile_size), free)
    assert np.allclose(vf.evaluate_layouts(batch, pos, d), from_frames, atol=1e-5)
    assert len(vf._maps) == 1  # one recurrence served every pose of the layout
    goals = np.random.default_rng(0).integers(18, size=(len(free), 3))
    picked = vf.evaluate_layouts(batch, pos, d, goals)
    assert np.allclose(picked, from_frames[np.arange(len(free))[:, None], :, goals].transpose(0, 2, 1, 3), atol=1e-5)
    rng = np.random.default_rng(6)
    others = np.stack([sample_scene(WorldSpec("three"), rng).codes() for _ in range(MAPS_KEPT + 5)])
    vf.evaluate_layouts(others, np.tile([1, 1], (len(others), 1)), np.zeros(len(others), dtype=np.int64))
    assert len(vf._maps) == MAPS_KEPT
    # each kept layout holds its own values, not the batch it was planned in
    assert all(q.base is None and q.flags.c_contiguous for q in vf._maps.values())


@pytest.mark.parametrize("world", ["two", "three"])
def test_value_iteration_fast_recurrence_equals_the_differentiable_one(world):
    """Without gradients the recurrence runs a rearranged, early-stopping version in numpy: the same values."""
    from robotask.cli.models import values_path
    from robotask.core.world import sample_scene, tile_table

    net = ValueFunctions.load(values_path(world), world, backend="torch").net.module
    rng = np.random.default_rng(8)
    codes = np.stack([sample_scene(WorldSpec(world), rng).codes() for _ in range(16)]).reshape(16, -1).astype(np.int64)
    cells = net.cell_features_of_tiles(torch.as_tensor(tile_table(world, 8)))[torch.as_tensor(codes)].detach()
    with torch.no_grad():
        fast, _ = net.value_map(cells)
    poses = torch.tensor([(x, y, d) for x in range(1, 6) for y in range(1, 6) for d in range(4)])
    with torch.enable_grad():
        slow, m = net.value_map(cells)
        actions = net.values_at(slow, m, poses.expand(len(cells), -1, -1)).detach()  # (B, P, T, G, A)
    assert torch.allclose(fast, slow.detach(), atol=1e-4)
    # and the action values it keeps for every pose
    planned = net.plan(cells)[:, net.pose_rows(poses.numpy(), 7)]
    assert torch.allclose(planned, actions, atol=1e-4)


FAR_OBJECTS = [(1725, "random"), (2907, "2"), (3672, "2"), (5617, "2")]
"""Scenes of the two-attribute world (ambiguity type) with an object 17 or 18 actions away, within the 20 allowed."""


@pytest.mark.parametrize("seed, setting", FAR_OBJECTS)
def test_far_objects_within_the_budget_are_satisfiable(seed, setting):
    from robotask.cli.models import load_values
    from robotask.core.world import PickupEnv

    vf = load_values("two")
    env = PickupEnv(WorldSpec("two"), setting=setting)
    env.reset(seed=seed)
    scene, voc = env.scene, vf.voc
    pose = np.array([*scene.agent_pos, scene.agent_dir])
    far = [o for o in scene.objects if scene.steps_to_nearest(o.desc) >= 17]
    assert far, "the scene has its far object"
    for obj in scene.objects:
        expr = parse(" AND ".join(voc.full_expression_tokens(obj.desc)))
        steps = scene.steps_to_nearest(obj.desc)
        assert vf.satisfiable_goals(expr, env.codes(), pose, 20)[voc.goal_index[obj.desc]], obj
        # one step fewer than the shortest path: out of reach
        assert not vf.satisfiable_goals(expr, env.codes(), pose, steps - 1)[voc.goal_index[obj.desc]], obj


def test_pick_up_the_far_red_ball():
    from robotask.cli.models import load_translator, load_values
    from robotask.core.loop.interaction import Interaction, ScriptedUser
    from robotask.core.profile import Profile
    from robotask.core.world import PickupEnv

    vf, tr = load_values("two"), load_translator("two")
    env = PickupEnv(WorldSpec("two"))
    env.reset(seed=1725)
    out = Interaction(env, vf, tr.translate, ScriptedUser([]), Profile(vf.voc), "q").run("pick up the red ball")
    assert out.status == "done" and out.picked.words() == "red ball" and out.steps == 17


@pytest.mark.parametrize("room", [8, 12])
def test_satisfiable_goals_are_the_reachable_matching_objects_in_bigger_rooms(room):
    from robotask.cli.models import load_values
    from robotask.core.expr import And, Token

    spec = WorldSpec("three", room)
    vf = load_values("three", spec=spec)
    voc, rng = vf.voc, np.random.default_rng(room)
    for _ in range(15):
        s = sample_scene(spec, rng)
        goal = s.objects[int(rng.integers(len(s.objects)))].desc
        classes = list(rng.choice(voc.class_names, size=int(rng.integers(1, 4)), replace=False))
        expr = And(tuple(Token(voc.token_of(goal.get(c))) for c in classes))
        got = {
            voc.goals[g]
            for g in np.flatnonzero(
                vf.satisfiable_goals(expr, s.codes(), np.array([*s.agent_pos, s.agent_dir]), spec.budget)
            )
        }
        truth = {
            o.desc
            for o in s.objects
            if all(o.desc.get(c) == goal.get(c) for c in classes)
            and s.steps_to_nearest(o.desc) is not None
            and s.steps_to_nearest(o.desc) <= spec.budget
        }
        assert got == truth


def test_a_network_that_cannot_serve_a_room_is_refused(monkeypatch):
    from robotask.cli.models import values_path
    from robotask.core.values import ValueIterationArrays, ValueIterationNet

    vf = ValueFunctions.load(values_path("two"), spec=WorldSpec("two", 12))
    assert vf.trained == WorldSpec("two") and vf.iterations == 48

    def refusal(trained, spec):
        return None if spec.room == trained.room else f"it was trained for {trained.room}x{trained.room} only"

    for arch in (ValueIterationNet, ValueIterationArrays):  # the torch network and its numpy inference
        monkeypatch.setattr(arch, "refusal", staticmethod(refusal))
    assert ValueFunctions.load(values_path("two")).spec.room == 5
    with pytest.raises(ArtifactError, match="cannot serve a 8x8 room.*trained for 5x5 only"):
        ValueFunctions.load(values_path("two"), spec=WorldSpec("two", 8))


@pytest.mark.parametrize("world, room", [("two", 5), ("two", 12), ("three", 8)])
def test_a_conjunction_needs_the_values_of_the_goals_it_names_alone(world, room):
    """The goals a positive conjunction names give the same composed values asked alone as in the recurrence of every
    goal, bit for bit, and no other goal is ever satisfiable: asking for them alone changes no decision."""
    from robotask.cli.models import load_values
    from robotask.core.expr import And, Token
    from robotask.core.values import named_goals

    spec = WorldSpec(world, room)
    vf = load_values(world, spec=spec)
    voc, rng = vf.voc, np.random.default_rng(room)
    for _ in range(8):
        s = sample_scene(spec, rng)
        goal = s.objects[int(rng.integers(len(s.objects)))].desc
        classes = list(rng.choice(voc.class_names, size=int(rng.integers(1, len(voc.class_names))), replace=False))
        expr = And(tuple(Token(voc.token_of(goal.get(c))) for c in classes))
        named = named_goals(expr, voc)
        assert named is not None and voc.goal_index[goal] in named
        pose = np.array([[*s.agent_pos, s.agent_dir]])
        ((q_all, every),) = vf.candidates(s.codes()[None], pose, [expr], [spec.budget])
        ((q_named, alone),) = vf.candidates(s.codes()[None], pose, [expr], [spec.budget], goals=np.array([named]))
        assert np.array_equal(q_all[list(named)], q_named[list(named)])
        assert np.array_equal(every, alone)
        assert not np.delete(every, list(named)).any()


@pytest.mark.parametrize("size", [3, 4, 7, 12, 19, 24])
@pytest.mark.parametrize("doors", [False, True])
def test_the_recurrence_reads_neighbouring_poses_as_slices_or_a_gather_with_bit_identical_values(size, doors):
    """Large arrays read the poses after a turn and ahead as slices of the values, small ones as a gather: the same
    values bit for bit (probabilities of exactly 0 and 1 included, doors a toggle opens or not), so which one runs
    never changes a decision."""
    from robotask.core.values.nets import recurrence

    rng = np.random.default_rng(size)
    cells = (size - 2) ** 2
    b, g, t = 2, 3, 2

    def probabilities(*shape: int) -> np.ndarray:
        p = rng.random(shape, dtype=np.float32)
        p[rng.random(shape) < 0.2] = 0.0
        p[rng.random(shape) < 0.2] = 1.0
        return p

    arrays = recurrence.plan_arrays(
        probabilities(b, 1, 1, 4, cells),
        probabilities(b, 1, 1, 4, cells),
        rng.choice(np.float32([-1.0, 0.0, 1.0]), (b, g, t, 4, cells)) * probabilities(b, g, t, 4, cells),
        -0.1,
        0.95,
        size,
        probabilities(b, 1, 1, 4, cells) if doors else None,
    )
    assert (arrays.toggle_rows is not None) == (doors and size > 3)  # a single cell faces walls only
    for backups in (1, 5, 400):
        shifted = recurrence._iterate_shifted(arrays, backups)
        gathered = recurrence._iterate_gathered(arrays, backups)
        assert shifted.tobytes() == gathered.tobytes()
    assert recurrence.iterate(arrays, 400).tobytes() == gathered.tobytes()


@pytest.mark.parametrize("size", [7, 24])
def test_the_recurrence_stops_within_its_tolerance_of_the_fixed_point_in_fewer_backups(size, monkeypatch):
    """A backup is a gamma-contraction: stopped once no value moves by more than TOLERANCE * (1 - gamma) / gamma, the
    values lie within TOLERANCE of those it reaches when it runs until no digit changes."""
    from robotask.core.values.nets import recurrence

    rng = np.random.default_rng(size)
    cells, b, g, t = (size - 2) ** 2, 2, 3, 2
    near_one = 1 - rng.random((b, 1, 1, 4, cells), dtype=np.float32) * 1e-6  # walls: forward almost never leaves
    passable = np.where(rng.random((b, 1, 1, 4, cells)) < 0.3, 1 - near_one, rng.random(near_one.shape) ** 0.1)
    holds = (rng.random((b, 1, 1, 4, cells)) < 0.05).astype(np.float32)  # an object in front: a pickup ends it all
    arrays = recurrence.plan_arrays(
        passable.astype(np.float32),
        1 - holds,
        holds * rng.choice(np.float32([-1.0, 1.0]), (b, g, t, 4, cells)),
        -0.1,
        0.97,
        size,
    )
    tolerance, finish, calls = recurrence.TOLERANCE, recurrence._finish_backup, [0]

    def counted(*args: np.ndarray) -> bool:
        calls[0] += 1
        return finish(*args)

    monkeypatch.setattr(recurrence, "_finish_backup", counted)
    stopped = recurrence.iterate(arrays, 2000)
    backups = {tolerance: calls[0]}  # backups to each stop
    monkeypatch.setattr(recurrence, "TOLERANCE", 0.0)
    exact = recurrence.iterate(arrays, 2000)
    backups[0.0] = calls[0] - backups[tolerance]
    assert np.abs(stopped - exact).max() <= tolerance
    assert 0 < backups[tolerance] < backups[0.0] < 2000, backups


def test_a_layouts_values_stopped_within_the_tolerance_do_not_depend_on_what_else_is_in_its_batch():
    """Columns settle at different backups; each keeps the values it settled at, so a layout's values (kept and read
    again later) are bit for bit those of a recurrence over it alone."""
    from robotask.core.values.nets import recurrence

    rng = np.random.default_rng(5)
    size, g, t = 12, 2, 2
    cells = (size - 2) ** 2
    passable = rng.random((2, 1, 1, 4, cells), dtype=np.float32)
    passable[0] = passable[0] ** 0.1  # an open room beside a cluttered one: they settle at different backups
    holds = (rng.random((2, 1, 1, 4, cells)) < 0.05).astype(np.float32)
    reward = holds * rng.choice(np.float32([-1.0, 1.0]), (2, g, t, 4, cells))

    def values(rows: slice) -> np.ndarray:
        arrays = recurrence.plan_arrays(passable[rows], 1 - holds[rows], reward[rows], -0.1, 0.97, size)
        return recurrence.iterate(arrays, 2000)

    both = values(slice(0, 2))
    alone = np.concatenate([values(slice(0, 1)), values(slice(1, 2))], axis=1)
    assert both.tobytes() == alone.tobytes()
