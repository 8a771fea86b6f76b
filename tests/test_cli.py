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
    assert result.output.count("██") >= 24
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

    tiny = ["--steps", "300", "--warmup", "200", "--eval-every", "10000", "--eval-episodes", "2", "--final-episodes", "2",
            "--batch-size", "4", "--goals-per-state", "3", "--threads", "1"]
    first = runner.invoke(app, ["train", "values", "--world", "two", "--arch", "egocentric", "--out", str(tmp_path / "a"), *tiny])
    assert first.exit_code == 0, first.output
    # the continuation takes the artifact's network, whatever --arch says
    again = runner.invoke(app, ["train", "values", "--world", "two", "--init-from", str(tmp_path / "a"), "--out", str(tmp_path / "b"), *tiny])
    assert again.exit_code == 0, again.output
    assert json.loads((tmp_path / "b" / "manifest.json").read_text())["network"]["arch"] == "egocentric"
    bad = runner.invoke(app, ["train", "values", "--arch", "mlp", "--out", str(tmp_path / "c")])
    assert bad.exit_code == 2 and "'mlp' is not one of" in bad.output and "Traceback" not in bad.output
