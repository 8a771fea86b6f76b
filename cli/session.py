"""What `say` and `chat` share: users at a terminal or a pipe, loading with a spinner, rendering events."""

from __future__ import annotations

import random
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, cast

from rich.console import Console
from rich.prompt import Prompt

from robotask.cli.household import household
from robotask.cli.models import load_translator, load_values
from robotask.cli.render import MOVES, PLAIN_MOVES, moves_line, render_scene
from robotask.cli.text import echoed, shown
from robotask.core.attributes import vocabulary
from robotask.core.errors import NoAnswer
from robotask.core.kinds import Event, EventKind, Outcome, Question, QuestionKind, Status
from robotask.core.language.vocabulary import QUIT_WORDS  # noqa: E402
from robotask.core.loop.interaction import Interaction
from robotask.core.loop.phrasing import describe_request
from robotask.core.loop.request import request_of
from robotask.core.world import describe
from robotask.profiles.preferences import beliefs

if TYPE_CHECKING:
    from robotask.core.attributes import ObjectDesc
    from robotask.core.language.model import Translation, Translator
    from robotask.core.loop.request import Request
    from robotask.core.loop.users import User
    from robotask.core.profile import Profile
    from robotask.core.spec import WorldSpec
    from robotask.core.values import ValueFunctions
    from robotask.core.world import PickupEnv
    from robotask.profiles.preferences import AskSettings
    from robotask.profiles.store import ProfileStore


class ChatCommand(Exception):
    """A chat command typed at any prompt, a question's included: it leaves the interaction under way."""


class Leave(ChatCommand):
    """quit, exit, bye, Ctrl-C or Ctrl-D: leave the chat."""


class NewScene(ChatCommand):
    """new: drop the request under way and draw another scene."""


class Cancel(ChatCommand):
    """cancel: drop the request under way, keep the scene."""


def _leave_on_quit(reply: str) -> str:
    """A person who answers a question of ``say`` with 'quit' wants to leave."""
    if reply.strip().lower() in QUIT_WORDS:
        raise NoAnswer("you asked to leave")
    return reply


class TerminalUser:
    """Asks at the terminal with a rich prompt; ``commands`` (chat's) sees every reply first."""

    def __init__(self, console: Console, commands: Callable[[str], bool] | None = None) -> None:
        self.console, self.commands = console, commands

    def answer(self, question: Question) -> str:
        if question.kind == QuestionKind.PICK:  # said, not asked: the person may correct it at the next prompt
            self.console.print(f"[bold cyan]robot[/]: {shown(question)}")
            return ""
        while True:
            try:
                reply = Prompt.ask(
                    f"[bold cyan]robot[/]: {shown(question)}\n[bold]you[/]",
                    console=self.console,
                    default="",
                    show_default=False,
                )
            except (EOFError, KeyboardInterrupt):
                if self.commands is None:
                    raise
                raise Leave() from None
            if self.commands is None:
                return _leave_on_quit(reply)
            if not self.commands(reply):
                return reply


class LineUser:
    """Answers from ``--answer`` options first, then lines of a non-terminal stdin; ``commands`` (chat's) sees
    every reply first."""

    def __init__(
        self,
        answers: list[str],
        lines: Iterator[str] | None,
        console: Console,
        commands: Callable[[str], bool] | None = None,
    ) -> None:
        self.answers, self.lines, self.console, self.commands = list(answers), lines, console, commands

    def answer(self, question: Question) -> str:
        if question.kind == QuestionKind.PICK:  # said, not asked: no answer is taken for it
            self.console.print(f"[bold cyan]robot[/]: {shown(question)}")
            return ""
        while True:
            self.console.print(f"[bold cyan]robot[/]: {shown(question)}")
            if self.answers:
                reply = self.answers.pop(0)
            else:
                reply = next(self.lines, None) if self.lines is not None else None
                if reply is None:
                    if self.commands is not None:
                        raise Leave()
                    if question.kind == QuestionKind.CONFIRM:
                        return ""
                    raise NoAnswer(
                        f'an answer was needed for the question "{question}" and none was given (use --answer)'
                    )
            self.console.print(f"[bold]you[/]: {echoed(reply)}", highlight=False)
            if self.commands is None:
                return _leave_on_quit(reply)
            if not self.commands(reply):
                return reply


def stdin_is_terminal() -> bool:
    return sys.stdin is not None and not sys.stdin.closed and sys.stdin.isatty()


def stdin_lines() -> Iterator[str] | None:
    """The lines of a non-terminal stdin (None when there is no stdin)."""
    if sys.stdin is None or sys.stdin.closed:
        return None
    # invalid UTF-8 becomes lone surrogates, which the translator reports as invalid text, line by line
    stream = getattr(sys.stdin, "buffer", None)
    if stream is None:
        return (line.rstrip("\n") for line in sys.stdin)
    return (line.decode("utf-8", "surrogateescape").rstrip("\r\n") for line in stream)


def make_user(
    answers: list[str],
    console: Console,
    lines: Iterator[str] | None = None,
    commands: Callable[[str], bool] | None = None,
) -> User:
    """Answers from --answer, then stdin lines when stdin is not a terminal; else a prompt at the terminal.
    ``commands``: chat's handler of commands typed at a question (see :class:`ChatCommand`)."""
    if answers or not stdin_is_terminal():
        return LineUser(
            answers, lines if lines is not None else (None if stdin_is_terminal() else stdin_lines()), console, commands
        )
    return TerminalUser(console, commands)


def show_scene(console: Console, env: PickupEnv, title: str | None = None, plain: bool = False) -> None:
    objects = [(o.desc, o.pos) for o in env.objects()]
    carrying = describe(env.carrying) if env.carrying is not None else None
    console.print(
        render_scene(
            objects,
            tuple(env.agent_pos),
            int(env.agent_dir),
            size=env.world_spec.grid,
            carrying=carrying,
            title=title,
            plain=plain,
        )
    )


class EventPrinter(Protocol):
    """Prints the loop's events as they come; ``flush`` prints the moves still held back."""

    def __call__(self, event: Event) -> None: ...

    def flush(self) -> None: ...


def event_printer(console: Console, plain: bool = False, outcomes: bool = True) -> EventPrinter:
    """Prints the loop's events; ``outcomes`` False leaves the last word to the command (``say`` puts a failure on
    stderr)."""
    moves: list[str] = []
    arrows = PLAIN_MOVES if plain else MOVES

    def flush() -> None:
        if moves:
            if not getattr(console, "_moves_explained", False):  # the legend once per session
                console.print("[dim]" + moves_line(plain) + "[/]")
                console._moves_explained = True  # type: ignore[attr-defined]
            console.print("moved: " + " ".join(moves))
            moves.clear()

    def on_event(event: Event) -> None:
        if event.kind == EventKind.STEP:
            moves.append(arrows[event.text])
            return
        flush()
        if event.kind == EventKind.CANDIDATES:
            # in the order the questions list them (the vocabulary's), not the values' order
            voc_order = sorted(event.data.get("candidates", []), key=_vocabulary_order)
            listed = ", ".join(c.words() for c in voc_order) if voc_order else event.text.split(": ", 1)[1]
            console.print(f"[bold]candidates[/]: {shown(listed)}")
        elif event.kind == EventKind.DROP:
            console.print(f"[yellow]{shown(event.text)}[/]")
        elif event.kind == EventKind.MESSAGE:
            console.print(shown(event.text))
        elif event.kind == EventKind.OUTCOME and outcomes:
            console.print(f"[bold]{shown(event.text)}[/]")

    on_event.flush = flush  # type: ignore[attr-defined]
    return cast(EventPrinter, on_event)


def _vocabulary_order(desc: ObjectDesc) -> tuple:
    voc = vocabulary("three" if desc.material else "two")
    return tuple(
        voc.attribute_class(c).values.index(desc.get(c))
        for c in ("colour", "type", "material")
        if desc.get(c) is not None
    )


def scene_title(spec: WorldSpec, what: str) -> str:
    """``"two-attribute world, seed 3"``, with the room where it is not the thesis' 5x5."""
    room = "" if spec.is_thesis_room else f", {spec.label()}"
    return f"{spec.world}-attribute world{room}, {what}"


def load_models(
    console: Console, spec: WorldSpec, models: Path | None, checkpoint: Path | None, quiet: bool
) -> tuple[ValueFunctions, Translator]:
    """The value functions serving the world ``spec`` and its translator, with a spinner unless ``quiet``."""
    with console.status("loading the value functions and the translator...", spinner="dots") if not quiet else _null():
        values = load_values(spec.world, models, spec)
        translator = load_translator(spec.world, models, checkpoint)
    return values, translator


class _null:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class Session:
    """One person's requests in one scene, as ``say`` and ``chat`` carry them out: the profile store and its
    settings, the models, the console and the scene (``env``), which goes on from one request to the next."""

    def __init__(
        self,
        console: Console,
        store: ProfileStore,
        user: str,
        spec: WorldSpec,
        settings: AskSettings,
        strategy: str,
        values: ValueFunctions,
        translator: Translator,
        env: PickupEnv,
        plain: bool = False,
        verbose: bool = False,
        quiet: bool = False,
        seed: int = 0,
    ) -> None:
        self.console, self.store, self.user, self.spec, self.settings = console, store, user, spec, settings
        self.strategy, self.values, self.translator, self.env = strategy, values, translator, env
        self.plain, self.verbose, self.quiet, self.seed = plain, verbose, quiet, seed
        self.moves: list[str] = []
        """Every action taken, in words (for ``say --json``)."""
        self.request = None
        """The request of the last turn, as the loop read it (what a correction narrows)."""

    @property
    def world(self) -> str:
        return self.spec.world

    def turn(
        self,
        person: User,
        text: str,
        request: Request | None = None,
        outcomes: bool = True,
        defer_said: bool = False,
        strategy: str | None = None,
    ) -> tuple[Outcome, bool]:
        """Carry out ``text`` (or the ``request`` already read from it) with ``person`` answering; returns the
        outcome and whether the profile was updated. ``defer_said``: a pick said rather than asked about is left
        for :meth:`record`, once the person goes on without correcting it."""
        profile = self.store.load(self.user, self.world)
        belief = beliefs(profile, self.settings, household(self.store, self.world, self.user, self.settings))
        show = event_printer(self.console, self.plain, outcomes) if not self.quiet else None

        def printer(event: Event) -> None:  # keeps the moves, for the JSON record
            if event.kind == EventKind.STEP:
                self.moves.append(event.text)
            if show is not None:
                show(event)

        tr = self.translator.translate(text) if request is None else None
        if not self.quiet and tr is not None and tr.ok and not tr.confirm:
            self._understood(tr)
        # a person is never asked to confirm a pick: it is said, with the way to change it
        loop = Interaction(
            self.env,
            self.values,
            self.translator.translate,
            person,
            profile,
            strategy or self.strategy,
            random.Random(self.seed),
            printer,
            rule=self.settings.ask_rule,
            preferences=belief.probs,
            prior_source=belief.source,
            confirm_picks=False,
        )
        try:
            outcome = loop.run(text, translation=tr, request=request)
        finally:
            if show is not None:
                show.flush()
            self.request = loop.request
        if defer_said and outcome.said_not_asked and outcome.status == Status.DONE:
            return outcome, False
        return outcome, self.record(outcome)

    def _understood(self, tr: Translation) -> None:
        request = request_of(tr, self.values.voc)
        if request is None:
            return
        self.console.print(f"[bold]understood[/]: {shown(describe_request(request, self.values.voc))}")
        if self.verbose:
            parts = [
                ("object", request.obj.expr if request.obj else None),
                ("anchor", request.anchor.expr if request.anchor else None),
            ]
            said = "; ".join(f"{name} {e}" for name, e in parts if e is not None) or "none"
            self.console.print(f"[dim]expression: {shown(said)} (confidence {tr.confidence:.2f})[/]")

    def record(self, outcome: Outcome) -> bool:
        """Count what the person chose in a request carried out: the object, and the anchor of a put next to (the
        thesis' rule counts every attribute of each; the others what the person named, answered or confirmed, and
        what a pick said without being corrected left open). Returns whether the profile changed."""
        if outcome.status != Status.DONE or (outcome.picked is None and outcome.anchor is None):
            return False
        thesis = self.settings.ask_rule.thesis_protocol

        def count(p: Profile) -> Profile:
            if outcome.picked is not None:
                p.record(outcome.picked, None if thesis else outcome.counted())
            if outcome.anchor is not None and outcome.anchor_candidates:
                p.record(outcome.anchor, None if thesis else outcome.anchor_counted())
            return p

        self.store.update(self.user, self.world, count)
        return True
