"""The numpy inference path against the torch one: the same values (within float32 rounding), the same decisions
and translations, the same errors, and commands that run with torch unimportable."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robotask.cli.models import translator_path, values_path
from robotask.core.artifacts import seal
from robotask.core.errors import ArtifactError
from robotask.core.expr import parse
from robotask.core.language.corpus import build_corpus
from robotask.core.language.model import Translator
from robotask.core.language.outside import load as outside_lines
from robotask.core.spec import WorldSpec
from robotask.core.values import TIE, ValueFunctions, best_first, untried_best
from robotask.core.world import sample_scene

ROOT = Path(__file__).resolve().parents[1]
NO_TORCH = "import sys; sys.modules['torch'] = None\n"


@pytest.fixture(scope="module", params=["two", "three"])
def both_values(request):
    world = request.param
    return tuple(ValueFunctions.load(values_path(world), world, backend=b) for b in ("numpy", "torch"))


def test_values_agree_within_rounding_and_satisfiable_goals_are_the_same(both_values):
    arrays, tensors = both_values
    world = arrays.voc.world
    rng = np.random.default_rng(11)
    scenes = [sample_scene(WorldSpec(world), rng) for _ in range(24)]
    codes = np.stack([s.codes() for s in scenes])
    pos, d = np.array([s.agent_pos for s in scenes]), np.array([s.agent_dir for s in scenes])
    a, t = arrays.evaluate_layouts(codes, pos, d), tensors.evaluate_layouts(codes, pos, d)
    assert a.dtype == t.dtype == np.float32 and a.shape == t.shape
    assert np.allclose(a, t, rtol=0, atol=2e-5)
    tokens = arrays.voc.tokens
    # one batch of candidates takes expressions that read as many base tasks each
    exprs = [parse(f"{tokens[i % (len(tokens) - 3)]} AND {tokens[-1 - i % 3]}") for i in range(len(scenes))]
    pose = np.c_[pos, d]
    for (qa, ma), (qt, mt) in zip(
        arrays.candidates(codes, pose, exprs, [20] * len(scenes)),
        tensors.candidates(codes, pose, exprs, [20] * len(scenes)),
    ):
        assert np.array_equal(ma, mt) and np.allclose(qa, qt, atol=2e-5)
    for c in codes[:6]:
        assert np.array_equal(arrays.passable_cells(c), tensors.passable_cells(c))
        assert np.array_equal(arrays.object_cells(c), tensors.object_cells(c))
        assert np.array_equal(arrays.matching_cells(c, exprs[0]), tensors.matching_cells(c, exprs[0]))
        assert np.array_equal(arrays.glimpsed(c, exprs[0]), tensors.glimpsed(c, exprs[0]))


def test_frames_give_the_same_values_on_both_paths(both_values):
    from robotask.core.world import render_frames

    arrays, tensors = both_values
    rng = np.random.default_rng(2)
    scenes = [sample_scene(WorldSpec(arrays.voc.world), rng) for _ in range(4)]
    codes = np.stack([s.codes() for s in scenes])
    pos, d = np.array([s.agent_pos for s in scenes]), np.array([s.agent_dir for s in scenes])
    frames = render_frames(arrays.voc.world, codes, pos, d, arrays.tile_size)
    assert np.allclose(arrays.evaluate(frames, np.c_[pos, d]), tensors.evaluate(frames, np.c_[pos, d]), atol=2e-5)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-3, 3, width=32), min_size=1, max_size=30), st.data())
def test_best_first_orders_by_value_and_breaks_ties_by_index(values, data):
    noise = data.draw(st.lists(st.floats(-TIE / 10, TIE / 10), min_size=len(values), max_size=len(values)))
    among = list(range(len(values)))
    order = best_first(values, among)
    assert sorted(order) == among
    for i, j in zip(order, order[1:]):
        assert values[i] >= values[j] - TIE  # never a clearly worse one first
    # rounding-sized changes never change the order of values that are far apart or exactly tied
    rounded = [round(v, 2) for v in values]
    assert best_first(rounded, among) == best_first([v + n for v, n in zip(rounded, noise)], among)


def test_untried_best_takes_the_lower_action_of_a_tie():
    assert untried_best(np.array([0.1, 0.5, 0.5 + TIE / 10, 0.2], dtype=np.float32), set()) == 1
    assert untried_best(np.array([0.1, 0.5, 0.5 + TIE / 10, 0.2], dtype=np.float32), {1}) == 2
    assert untried_best(np.array([0.1, 0.5, 0.6, 0.2], dtype=np.float32), set()) == 2


def _texts(world: str, n: int) -> list[str]:
    """``n`` held-out templates and every third line of the outside set (the whole sets: docs/figures.md)."""
    tr = Translator.load(translator_path(world), world)
    _, held = build_corpus(tr.voc, tr.manifest["corpus_seed"] + 1, n_train=0, n_held_out=n)
    return [e.text for e in held] + [line.text for line in outside_lines() if line.world == world][::3]


@pytest.mark.parametrize("world", ["two", "three"])
def test_translations_are_the_same_on_both_paths(world):
    texts = _texts(world, 100)
    got = {
        b: Translator.load(translator_path(world), world, backend=b).translate_many(texts) for b in ("numpy", "torch")
    }
    for a, t in zip(got["numpy"], got["torch"]):
        assert (a.expression, a.symbols, a.error_kind, a.confirm, a.no_preference) == (
            t.expression,
            t.symbols,
            t.error_kind,
            t.confirm,
            t.no_preference,
        ), a.text
        assert abs(a.confidence - t.confidence) < 1e-4, a.text


def test_the_numpy_t5_gives_the_torch_t5s_logits():
    import torch

    numpy_t5 = Translator.load(translator_path("two"), "two").runner
    torch_t5 = Translator.load(translator_path("two"), "two", backend="torch").runner
    ids = np.random.default_rng(0).integers(3, 250, (3, 17))
    mask = np.ones_like(ids)
    mask[1, 9:], ids[1, 9:] = 0, 0
    dec = np.random.default_rng(1).integers(0, 270, (3, 6))
    a = numpy_t5.logits(numpy_t5.encode(ids, mask), mask, dec)
    with torch.no_grad():
        t = torch_t5.logits(torch_t5.encode(ids, mask), mask, dec)
    assert np.allclose(a, t, atol=1e-4)


def _reshaped_copy(tmp_path: Path, kind: str, weights: str, name: str) -> Path:
    """A copy of a shipped artifact whose weight ``name`` is reshaped, resealed (so only the shape is wrong)."""
    from safetensors.numpy import load_file, save_file

    src = values_path("two") if kind == "values" else translator_path("two")
    dest = tmp_path / src.name
    shutil.copytree(src, dest)
    tensors = load_file(str(dest / weights))
    tensors[name] = np.ascontiguousarray(tensors[name].reshape(-1)[:-1])
    save_file(tensors, str(dest / weights))
    manifest = json.loads((dest / "manifest.json").read_text())
    (dest / "manifest.json").write_text(json.dumps(seal(manifest, dest, [weights])))
    return dest


def test_weights_that_do_not_match_the_manifest_are_refused_alike_on_both_paths(tmp_path):
    from robotask.core.language.model import ModelError

    values = _reshaped_copy(tmp_path / "v", "values", "values.safetensors", "reward_bias")
    messages = set()
    for backend in ("numpy", "torch"):
        with pytest.raises(ArtifactError, match="do not match their manifest") as err:
            ValueFunctions.load(values, "two", backend=backend)
        messages.add(str(err.value))
    assert len(messages) == 1 and "reward_bias" in messages.pop()
    translator = _reshaped_copy(tmp_path / "t", "translator", "model.safetensors", "encoder.final_layer_norm.weight")
    messages = set()
    for backend in ("numpy", "torch"):
        with pytest.raises(ModelError, match="do not match its manifest") as err:
            Translator.load(translator, "two", backend=backend)
        messages.add(str(err.value))
    assert len(messages) == 1 and "final_layer_norm" in messages.pop()


def _robotask(args: list[str], without_torch: bool) -> subprocess.CompletedProcess:
    code = (NO_TORCH if without_torch else "") + (
        f"import sys; sys.argv = ['robotask', *{args!r}]\nfrom robotask.cli.entry import main\nmain()\n"
    )
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT.parent, timeout=120, check=False
    )


def test_say_and_translate_run_with_torch_unimportable_and_answer_as_the_torch_path(tmp_path):
    say = ["say", "pick up the ball", "--user", "alice", "--seed", "25", "--answer", "red", "--json"]
    outputs = []
    for args in (
        [*say, "--profiles-dir", str(tmp_path / "a")],
        [*say, "--profiles-dir", str(tmp_path / "b"), "--backend", "torch"],
    ):
        done = _robotask(args, without_torch="torch" not in args)
        assert done.returncode == 0, done.stderr
        outputs.append(done.stdout)
    assert outputs[0] == outputs[1]
    numpy_one = _robotask(["translate", "the red or blue key", "--json"], without_torch=True)
    torch_one = _robotask(["translate", "the red or blue key", "--json", "--backend", "torch"], without_torch=False)
    assert numpy_one.returncode == 0 and numpy_one.stdout == torch_one.stdout


def test_the_torch_backend_without_torch_is_one_line_and_exit_2(tmp_path):
    for args in (
        ["translate", "the red ball", "--backend", "torch"],
        ["say", "the ball", "--user", "a", "--profiles-dir", str(tmp_path), "--backend", "torch"],
    ):
        done = _robotask(args, without_torch=True)
        assert done.returncode == 2, (args, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "pip install" in lines[0] and "torch" in lines[0], done.stderr
        assert "Traceback" not in done.stderr


def test_say_translate_and_the_agent_import_no_torch(tmp_path):
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from robotask.cli.app import app\n"
        f"for args in (['translate', 'the red ball'], ['say', 'pick up the ball', '--user', 'ann', '--seed', '25', "
        f"'--answer', 'red', '--profiles-dir', {str(tmp_path)!r}]):\n"
        "    result = CliRunner().invoke(app, args)\n"
        "    assert result.exit_code == 0, (args, result.output)\n"
        "    assert 'torch' not in sys.modules and 'pydantic' not in sys.modules, args\n"
        "import gymnasium as gym\n"
        "from robotask.core.loop.agent import Agent\n"
        "policy = Agent.for_world('two').policy()\n"
        "env = gym.make('BabyAI-GoToRedBallNoDists-v0'); obs, _ = env.reset(seed=0); policy.reset(obs)\n"
        "policy.act(obs)\n"
        "assert 'torch' not in sys.modules\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT.parent, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
