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
        (["--world", "four"], "unknown world"),
        (["--setting", "7"], "unknown setting"),
        (["--world", "two", "--ambiguity", "material", "--setting", "2"], "no attribute class 'material'"),
    ):
        result = runner.invoke(app, ["scene", *args])
        assert result.exit_code == 2, args
        assert needle in result.output
        assert "Traceback" not in result.output
