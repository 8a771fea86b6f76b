"""Option types and checks shared by the commands."""

from __future__ import annotations

import math
import os
import tempfile
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from robotask.cli.errors import UsageError
from robotask.core.attributes import CLASS_NAMES, unknown_world
from robotask.core.backends import Backend
from robotask.core.rules import PEOPLE_RULES, RULES
from robotask.core.spec import DISTRIBUTIONS, MAX_ROOM, MIN_ROOM, SETTINGS, THESIS_ROOM, WORLDS, WorldSpec
from robotask.core.strategies import STRATEGIES


def _choices(name: str, values: Iterable[str]) -> type[Enum]:
    """A str Enum whose members are ``values`` (so that --help lists them and Typer checks them)."""
    return Enum(name, {v: v for v in values}, type=str)


WorldName = _choices("WorldName", WORLDS)
StrategyName = _choices("StrategyName", STRATEGIES)
EvalStrategyName = _choices("EvalStrategyName", ("baseline", *STRATEGIES))
RuleName = _choices("RuleName", PEOPLE_RULES)
EvalRuleName = _choices("EvalRuleName", RULES)
SettingName = _choices("SettingName", SETTINGS)
ClassName = _choices("ClassName", CLASS_NAMES)
AmbiguityName = _choices("AmbiguityName", ("all", *CLASS_NAMES))
DistName = _choices("DistName", DISTRIBUTIONS)
SuiteName = _choices("SuiteName", ("thesis", "beyond"))
PicksName = _choices("PicksName", ("confirm", "say"))
EvalVerbName = _choices("EvalVerbName", ("pick-up", "go-to"))
ObserveName = _choices("ObserveName", ("view", "grid"))
BackendName = _choices("BackendName", tuple(b.value for b in Backend))


def value(choice: Any) -> Any:
    """The plain value of an Enum option (None stays None)."""
    return choice.value if isinstance(choice, Enum) else choice


_backend = Backend.NUMPY


def use_backend(choice: Any) -> Any:
    """The ``--backend`` option's callback: the models this command loads run on the choice."""
    global _backend
    _backend = Backend(value(choice))
    return choice


def backend() -> Backend:
    """The backend the models of this command run on (numpy unless ``--backend torch``)."""
    return _backend


BACKEND_OPT = typer.Option(
    BackendName("numpy"),
    "--backend",
    callback=use_backend,
    help="What runs the networks: numpy (fast start, no torch import) or torch; the same decisions.",
)


WORLD_HELP = "The world: two (type x colour) or three (type x colour x material)."
World = typer.Option(WorldName("two"), "--world", "-w", help=WORLD_HELP)


ROOM_HELP = f"Cells per side of the room inside the walls: {THESIS_ROOM} is the thesis' world; up to {MAX_ROOM}."
Room = typer.Option(THESIS_ROOM, "--room", metavar="N", min=MIN_ROOM, max=MAX_ROOM, help=ROOM_HELP)
DISTRACTORS_HELP = "Objects beside the goal (default: 4 in rooms up to 5x5, else one per row: 8 in an 8x8 room)."
Distractors = typer.Option(None, "--distractors", metavar="K", min=0, help=DISTRACTORS_HELP)


def world_spec(world: Any, room: int = 5, distractors: int | None = None) -> WorldSpec:
    """The WorldSpec of the options (InvalidInput saying what does not fit)."""
    return WorldSpec(check_world(world), room, -1 if distractors is None else distractors)


def check_world(world: Any) -> str:
    world = value(world)
    if world not in WORLDS:
        raise unknown_world(world)
    return world


def _writable_folder(folder: Path, what: str) -> None:
    """``folder`` exists and can be written in, or can be created (its nearest existing parent writable)."""
    probe = folder
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise UsageError(f"{what} {folder}: {probe} is not a folder")
    try:  # a real write: permissions, read-only file systems and quotas all show
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise UsageError(f"{what} {folder}: cannot write in {probe} ({exc.strerror or exc})") from None


def check_output_file(path: Path, what: str) -> Path:
    """Refuse, before any work, an output file that is empty, a folder, or in a folder that cannot be written."""
    if str(path).strip() == "":
        raise UsageError(f"{what} is an empty path")
    if path.is_dir():
        raise UsageError(f"{what} {path} is a folder: give a file name")
    if path.exists() and not os.access(path, os.W_OK):
        raise UsageError(f"{what} {path} cannot be written")
    _writable_folder(path.parent if str(path.parent) else Path("."), what)
    return path


def check_output_dir(path: Path, what: str) -> Path:
    """Refuse, before any work, an output folder that is empty, a file, or cannot be created or written."""
    if str(path).strip() == "":
        raise UsageError(f"{what} is an empty path")
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {path} is a file, not a folder")
    _writable_folder(path, what)
    return path


def given(ctx: typer.Context, *names: str) -> list[str]:
    """The options among ``names`` (parameter names) that the command line set, as they are spelled there."""
    out = []
    for name in names:
        source = ctx.get_parameter_source(name)
        if source is not None and source.name not in ("DEFAULT", "DEFAULT_MAP"):
            out.append("--" + name.replace("_", "-").replace("json-file", "json"))
    return out


def refuse_with(ctx: typer.Context, names: tuple[str, ...], why: str) -> None:
    """A usage error naming the options of ``names`` that were given where they would be ignored."""
    found = given(ctx, *names)
    if found:
        raise UsageError(
            f"{', '.join(found)} {'is' if len(found) == 1 else 'are'} ignored {why}: leave "
            f"{'it' if len(found) == 1 else 'them'} out"
        )


def PATH(value: str | Path) -> Path:
    """Parser of path options: refuses the empty string (which ``Path`` would silently read as the current folder)."""
    if isinstance(value, Path):
        return value
    if value.strip() == "":
        raise typer.BadParameter("an empty path is not a file or folder name")
    return Path(value)


def path_option(flag: str, metavar: str, help: str) -> Any:
    """An optional file or folder option (``--json FILE``, ``--models DIR``): None unless given, read by
    :func:`PATH`."""
    return typer.Option(None, flag, metavar=metavar, parser=PATH, help=help)


PROFILES_OPT = path_option(
    "--profiles-dir", "DIR", "Profile folder (default: $ROBOTASK_PROFILES, else your data directory)."
)


def _number(value: str | float, ok: Callable[[float], bool], what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise typer.BadParameter(f"{value!r} is not a number") from None
    if not math.isfinite(x) or not ok(x):
        raise typer.BadParameter(f"{value!r} is not {what}")
    return x


def POSITIVE(value: str | float) -> float:
    """Parser of options that must be finite and > 0."""
    return _number(value, lambda x: x > 0, "a finite number above 0")


def NONNEGATIVE(value: str | float) -> float:
    """Parser of options that must be finite and >= 0."""
    return _number(value, lambda x: x >= 0, "a finite number >= 0")


def FRACTION(value: str | float) -> float:
    """Parser of options that must lie in [0, 1]."""
    return _number(value, lambda x: 0 <= x <= 1, "a number between 0 and 1")


from typer.core import TyperArgument, TyperCommand  # noqa: E402

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable


class _PlainArgument(TyperArgument):
    """An argument shown as click shows one (``TEXT`` in the usage line, no ``<str>`` after its name)."""

    def _usage_display_name(self) -> str:
        name = self.display_name_raw
        return name if self.required else f"[{name}]"

    def display_type(self, ctx: Any) -> str:  # noqa: D102 - the metavar says it
        return None


class Command(TyperCommand):
    """Every robotask command: arguments in click's plain style."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        for param in self.params:
            if type(param) is TyperArgument:
                param.__class__ = _PlainArgument


PLAIN_OPT = typer.Option(
    False,
    "--plain",
    help="ASCII only and no colour, the same information (for fonts without the glyphs, screen readers and logs).",
)


MAX_EPISODES, MAX_RUNS, MAX_POPULATION = 1_000_000, 10_000, 10_000
"""What an evaluation can be asked for: beyond these a run would take days (or overflow an array), so it is refused."""
MAX_JOBS = 256
EPISODES_PER_JOB = 50
"""With --jobs left out, another worker process for every so many episodes, up to the machine's cores (a few
episodes are played faster by one process than spread over several that each load the models)."""
