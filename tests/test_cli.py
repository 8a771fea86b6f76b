import re

import pytest
from typer.testing import CliRunner

from robotask import __version__
from robotask.cli.app import app

runner = CliRunner()


def test_help_and_version():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0 and "scene" in result.output
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and __version__ in result.output


def test_scene_renders_with_legend():
    result = runner.invoke(app, ["scene", "--world", "three", "--seed", "4", "--setting", "2", "--ambiguity", "colour"])
    assert result.exit_code == 0
    assert "goal: the blue plastic key" in result.output
    assert "facing up" in result.output
    assert result.output.count("█") >= 24  # the walls
    again = runner.invoke(app, ["scene", "--world", "three", "--seed", "4", "--setting", "2", "--ambiguity", "colour"])
    assert again.output == result.output


def test_scene_bad_options():
    for args, needle in (
        (["--world", "four"], "'four' is not one of 'two', 'three'"),
        (["--setting", "7"], "'7' is not one of"),
        (["--world", "two", "--ambiguity", "material", "--setting", "2"], "no attribute class 'material'"),
    ):
        result = runner.invoke(app, ["scene", *args])
        assert result.exit_code == 2, args
        assert needle in result.output
        assert "Traceback" not in result.output


def test_train_values_tiny_run_and_continuation_keep_the_network(tmp_path):
    import json

    tiny = [
        "--steps",
        "300",
        "--warmup",
        "200",
        "--eval-every",
        "10000",
        "--eval-episodes",
        "2",
        "--final-episodes",
        "2",
        "--batch-size",
        "4",
        "--goals-per-state",
        "3",
        "--threads",
        "1",
    ]
    first = runner.invoke(
        app,
        [
            "train",
            "values",
            "--world",
            "two",
            "--iterations",
            "5",
            "--cell-features",
            "8",
            "--room",
            "4",
            "--out",
            str(tmp_path / "a"),
            *tiny,
        ],
    )
    assert first.exit_code == 0, first.output
    made = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert made["spec"] == {"world": "two", "room": 4, "distractors": 4, "budget": 16}
    assert made["config"]["batch_size"] == 4 and made["network"]["cell_features"] == 8
    # the continuation takes the artifact's network, whatever --iterations says
    again = runner.invoke(
        app,
        [
            "train",
            "values",
            "--world",
            "two",
            "--init-from",
            str(tmp_path / "a"),
            "--iterations",
            "9",
            "--out",
            str(tmp_path / "b"),
            *tiny,
        ],
    )
    assert again.exit_code == 0, again.output
    assert json.loads((tmp_path / "b" / "manifest.json").read_text())["network"]["iterations"] == 5
    bad = runner.invoke(app, ["train", "values", "--arch", "mlp", "--out", str(tmp_path / "c")])
    assert bad.exit_code == 2 and "'mlp' is not one of" in bad.output and "Traceback" not in bad.output


COMMANDS = [
    [],
    ["scene"],
    ["translate"],
    ["say"],
    ["chat"],
    ["eval"],
    ["babyai"],
    ["profile"],
    ["profile", "show"],
    ["profile", "list"],
    ["profile", "reset"],
    ["profile", "set"],
    ["train"],
    ["train", "values"],
    ["train", "translator"],
]


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c) or "robotask")
def test_every_help_teaches_with_an_example_and_no_type_metavars(command):
    result = runner.invoke(app, [*command, "--help"])
    assert result.exit_code == 0
    assert "Example" in result.output and "robotask " in result.output.split("Example", 1)[1]
    for metavar in ("<bool>", "<str>", "<int", "<float", "<list", "<Path>", "{TEXT}", "{text}"):
        assert metavar not in result.output, (command, metavar)
    assert not re.search(r"\[[\w+-]+\|[\w+|-]+\]", result.output), command  # choices are written <a|b>, once


@pytest.mark.parametrize("world", ["two", "three"])
@pytest.mark.parametrize("seed", [0, 7, 31])
def test_plain_scene_is_ascii_and_names_every_object_by_letters(world, seed):
    import numpy as np

    from robotask.cli.render import COLOUR_LETTERS, MATERIAL_LETTERS, PLAIN_GLYPHS
    from robotask.core.spec import WorldSpec
    from robotask.core.world import sample_scene

    result = runner.invoke(app, ["scene", "--world", world, "--seed", str(seed), "--plain"])
    assert result.exit_code == 0
    result.output.encode("ascii")  # pure ASCII
    assert "\x1b" not in result.output
    sc = sample_scene(WorldSpec(world), np.random.default_rng(seed), "random", "type")
    grid = result.output.split("agent ")[0]
    for obj in sc.objects:
        code = (
            PLAIN_GLYPHS[obj.desc.type]
            + COLOUR_LETTERS[obj.desc.colour]
            + (MATERIAL_LETTERS[obj.desc.material] if obj.desc.material else "")
        )
        row = next(line for line in grid.splitlines() if line[:3].strip() == str(obj.pos[1]))
        width = 4 if world == "three" else 3
        assert row[3 + 1 + width * (obj.pos[0] - 1) :][: len(code)] == code, (obj, row)  # the wall column is 1 wide
        assert f"{code}  {obj.desc.words()} at column {obj.pos[0]}, row {obj.pos[1]}" in result.output


def test_scene_glyphs_are_in_dejavu_sans_mono():
    """Every glyph the rich scene and the moves use is in a common terminal font (checked with fontconfig
    where it is installed)."""
    import shutil
    import subprocess

    from robotask.cli.render import ARROWS, GLYPHS, MOVES

    if not shutil.which("fc-list"):
        pytest.skip("fontconfig is not installed")
    fonts = subprocess.run(["fc-list", ":family=DejaVu Sans Mono", "family"], capture_output=True, text=True).stdout
    if "DejaVu Sans Mono" not in fonts:
        pytest.skip("DejaVu Sans Mono is not installed")
    for glyph in [*GLYPHS.values(), *ARROWS, *MOVES.values(), "█", "·"]:
        out = subprocess.run(
            ["fc-list", f":family=DejaVu Sans Mono:charset={ord(glyph):x}", "family"], capture_output=True, text=True
        ).stdout
        assert "DejaVu Sans Mono" in out, f"{glyph!r} (U+{ord(glyph):04X}) is not in DejaVu Sans Mono"


def test_say_without_a_seed_draws_a_scene_the_words_fit_and_records_how_to_replay_it(tmp_path):
    import json as _json

    from robotask.core.spec import WorldSpec
    from robotask.core.world import PickupEnv

    for text in ("the red ball", "the blue box", "a purple key"):
        result = CliRunner().invoke(
            app,
            [
                "say",
                text,
                "--user",
                "bob",
                "--json",
                "--rule",
                "thesis",
                "--answer",
                "x",
                "--profiles-dir",
                str(tmp_path),
            ],
        )
        record = _json.loads(result.stdout.strip().splitlines()[-1])
        assert record["status"] != "nothing-matches", record
        assert record["world"] == "two" and record["room"] == 5 and isinstance(record["seed"], int)
        env = PickupEnv(WorldSpec())
        env.reset(seed=record["seed"])  # the seed gives the recorded scene again
        assert {(o["x"], o["y"]) for o in record["scene"]["objects"]} == {o.pos for o in env.objects()}
        actions = {"left": 0, "right": 1, "forward": 2, "pickup": 3}
        for move in record["moves"]:
            env.step(actions[move])
        if record["status"] == "done":
            assert env.carrying is not None and env.carrying.type == record["picked"]["type"]


def test_every_colour_letter_contrasts_on_any_background():
    from robotask.cli.render import MIN_CONTRAST, contrast, letter_colours
    from robotask.core.attributes import vocabulary

    for world in ("two", "three"):
        for desc in vocabulary(world).goals:
            fore, back = letter_colours(desc)
            # the letters sit on their own patch, so a black or a white terminal does not change what they are read on
            assert contrast(fore, back) >= MIN_CONTRAST, (desc, fore, back)
    assert round(contrast((0, 0, 0), (255, 255, 255)), 1) == 21.0


def test_plain_move_signs_share_no_letter_of_the_scene():
    from robotask.cli.render import COLOUR_LETTERS, MATERIAL_LETTERS, PLAIN_GLYPHS, PLAIN_MOVES

    letters = set(COLOUR_LETTERS.values()) | set(MATERIAL_LETTERS.values()) | set(PLAIN_GLYPHS.values())
    assert not letters & set(PLAIN_MOVES.values())


@pytest.mark.parametrize(
    "args, needle",
    [
        (["eval", "--suite", "thesis", "--strategy", "r"], "--strategy is ignored with --suite thesis"),
        (["eval", "--suite", "beyond", "--setting", "3", "--rule", "risk"], "ignored with --suite beyond"),
        (["eval", "--risk", "0.5", "--rule", "thesis"], "--risk is ignored by --rule thesis"),
        (["eval", "--half-life", "5"], "--half-life is ignored by --rule thesis"),
        (["scene", "--ambiguity", "colour"], "--ambiguity is ignored by --setting random"),
    ],
)
def test_ignored_options_are_refused(args, needle):
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and needle in result.stderr, result.output


def test_profile_set_on_an_unknown_user_asks_for_create(tmp_path):
    runner = CliRunner()
    assert (
        runner.invoke(
            app, ["profile", "set", "--user", "alice", "--risk", "0.1", "--create", "--profiles-dir", str(tmp_path)]
        ).exit_code
        == 0
    )
    result = runner.invoke(app, ["profile", "set", "--user", "alcie", "--risk", "0.1", "--profiles-dir", str(tmp_path)])
    assert result.exit_code == 2 and "--create" in result.stderr and "alice" in result.stderr
    assert not (tmp_path / "alcie.toml").exists()


@pytest.mark.parametrize("group", [[], ["train"], ["profile"]], ids=lambda g: " ".join(g) or "robotask")
def test_the_command_list_says_whole_sentences(group):
    result = runner.invoke(app, [*group, "--help"], terminal_width=80)
    listed = result.output.split("Commands:", 1)[1]
    assert "..." not in listed and "…" not in listed


HELP_COMMANDS = [
    [],
    ["say"],
    ["chat"],
    ["eval"],
    ["babyai"],
    ["translate"],
    ["scene"],
    ["profile"],
    ["profile", "show"],
    ["profile", "list"],
    ["profile", "reset"],
    ["profile", "set"],
    ["train"],
    ["train", "values"],
    ["train", "translator"],
]


def _help_words(command: list[str], columns: int) -> tuple[str, list[str]]:
    out = CliRunner().invoke(app, [*command, "--help"], env={"COLUMNS": str(columns), "NO_COLOR": "1"}).output
    words: list[str] = []
    for token in out.split():
        if words and words[-1].endswith("-") and len(words[-1]) > 1 and not words[-1].startswith("-"):
            words[-1] += token  # a word broken at its own hyphen ("two-" / "attribute") is whole
        else:
            words.append(token)
    return out, words


@pytest.mark.parametrize("command", HELP_COMMANDS, ids=lambda c: " ".join(c) or "robotask")
def test_every_help_fits_80_columns_with_no_word_broken(command):
    narrow, words = _help_words(command, 80)
    _, wide = _help_words(command, 1000)
    assert all(len(line) <= 80 for line in narrow.splitlines()), [s for s in narrow.splitlines() if len(s) > 80]
    assert set(words) <= set(wide), sorted(set(words) - set(wide))  # a broken word shows as two new ones


def test_chat_help_fits_80_columns():
    from robotask.cli.conversation import CHAT_HELP

    assert all(len(line) <= 80 for line in CHAT_HELP.splitlines())
