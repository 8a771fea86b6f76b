"""The work of `robotask say` and `robotask chat`, once their options are checked: a scene, the models, and one
request (say) or one line after another (chat)."""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import typer
from rich.console import Console

from robotask.cli.errors import CommandError
from robotask.cli.household import household
from robotask.cli.render import make_console
from robotask.cli.session import (
    Cancel,
    Leave,
    NewScene,
    Session,
    load_models,
    make_user,
    scene_title,
    show_scene,
    stdin_is_terminal,
    stdin_lines,
)
from robotask.cli.text import echoed, one_line, shown, visible
from robotask.core.errors import NoAnswer
from robotask.core.expr import Not, conjoin
from robotask.core.kinds import Status
from robotask.core.language.mission import clauses
from robotask.core.language.task import Verb
from robotask.core.language.vocabulary import HELP_WORDS, QUIT_WORDS
from robotask.core.loop.acting import full_expression
from robotask.core.loop.interaction import correction_text, is_rejection
from robotask.core.loop.users import User
from robotask.core.spec import WorldSpec
from robotask.core.world import PickupEnv, reset_to_a_scene_for
from robotask.profiles.preferences import AskSettings, beliefs, class_plans
from robotask.profiles.store import ProfileStore

if TYPE_CHECKING:
    from collections.abc import Callable

    from robotask.core.kinds import Outcome
    from robotask.core.loop.request import Request

CHAT_HELP = """What you can say, in your own words:
  pick up the ball, the red key, a box or a key, anything but the green one
  go to the blue box                 go to a ball on your left
  put the red ball next to the box   put it next to the grey key
  drop it (put down what I carry)
Places: on your left / right, in front of you, behind you, the nearest,
the farthest, the leftmost, at the top, in a corner, next to the green box.
They refer to where I stand when you ask.
When your words fit more than one object I ask which one you mean, unless
your profile knows. Answer with a colour or type ("red", "the box"), a place
("the one on the left"), "either", or "neither" to stop.
After I pick something you left open, say "no, the blue one" at the next
prompt to change it: it works after every verb.
The scene goes on: what I hold stays in my hand until you say drop, put or
pick up something else.
Commands, at any prompt (a question's too): new (another scene), profile (what
I have learned about you), cancel (drop the request under way), help or ?
(this), quit (or Ctrl-D, Ctrl-C)."""


def replay_record(spec: WorldSpec, seed: int, env_before: dict, moves: list[str]) -> dict:
    """What ``say --json`` adds so that a run can be replayed: the world, the scene's seed and layout, the moves."""
    return {**spec.as_dict(), "seed": seed, "scene": env_before, "moves": moves}


def scene_record(env: PickupEnv) -> dict:
    """The objects and the agent's pose of the scene ``env`` shows now, in grid coordinates (the walls are 0)."""
    return {
        "agent": {"x": int(env.agent_pos[0]), "y": int(env.agent_pos[1]), "direction": int(env.agent_dir)},
        "objects": [{**o.desc.as_dict(), "x": o.pos[0], "y": o.pos[1]} for o in env.objects()],
    }


def say_once(
    *,
    text: str,
    user: str,
    spec: WorldSpec,
    seed: int | None,
    strategy: str,
    answer: list[str],
    as_json: bool,
    verbose: bool,
    plain: bool,
    store: ProfileStore,
    settings: AskSettings,
    models: Path | None,
    checkpoint: Path | None,
) -> None:
    """`robotask say` once its options are checked: the scene, the models, one request carried out, the profile
    saved; the outcome on the screen or as one JSON object."""
    console = make_console(plain, stderr=as_json, quiet=as_json)

    parts: list[str] = clauses(text)  # "A, then B": carried out clause by clause
    env = PickupEnv(spec, observe=False)  # the loop reads the layout itself
    if seed is not None:  # the scene of that seed, on screen before the models load
        env.reset(seed=seed)
        show_scene(console, env, title=scene_title(spec, f"seed {seed}"), plain=plain)
        values, translator = load_models(console, spec, models, checkpoint, as_json or plain)
    else:  # a new scene that holds something the words fit
        values, translator = load_models(console, spec, models, checkpoint, as_json or plain)

        tr = translator.translate(parts[0])
        seed = reset_to_a_scene_for(
            env,
            tr.expression if tr.ok and not tr.no_preference else None,
            random.Random(random.SystemRandom().randrange(2**63)),
        )
        show_scene(console, env, title=scene_title(spec, f"seed {seed}"), plain=plain)

    before = scene_record(env)
    user_io = make_user(answer, console)
    session = Session(
        console,
        store,
        user,
        spec,
        settings,
        strategy,
        values,
        translator,
        env,
        plain,
        verbose,
        quiet=as_json,
        seed=seed,
    )
    done = []
    try:
        for part in parts:  # "A, then B": clause by clause, each asking what it leaves open when it starts
            outcome, updated = session.turn(user_io, part, outcomes=False)
            done.append((outcome, updated))
            if outcome.status != Status.DONE:
                break
            if not as_json and part is not parts[-1] and not outcome.said_not_asked:
                console.print(f"[bold]{shown(outcome.message)}[/]")
    except NoAnswer as exc:
        raise CommandError(f"{exc}; the profile is unchanged") from None
    moves = session.moves
    unused = getattr(user_io, "answers", [])
    if unused:  # known only once the interaction is over: said, not refused
        typer.echo(
            f"Warning: {len(unused)} --answer {'value was' if len(unused) == 1 else 'values were'} not needed: "
            + ", ".join(repr(visible(a)) for a in unused),
            err=True,
        )
    if not as_json:
        if outcome.status == Status.DONE:
            if not outcome.said_not_asked:  # a pick said rather than asked about was said already
                console.print(f"[bold]{shown(outcome.message)}[/]")
        else:  # a failure is one line on stderr, as every error is
            unchanged = "; the profile is unchanged" if outcome.status == Status.NO_ANSWER else ""
            typer.echo(f"Error: {visible(one_line(outcome.message.rstrip('.')))}{unchanged}", err=True)
    if not as_json and outcome.steps:
        show_scene(console, env, title="after", plain=plain)
    if as_json:
        record = {**outcome.as_json(updated), **replay_record(spec, seed, before, moves)}
        if len(parts) > 1:
            record["clauses"] = [{"text": part, **o.as_json(u)} for part, (o, u) in zip(parts, done, strict=False)]
        typer.echo(json.dumps(record))
    if outcome.status != Status.DONE:
        raise typer.Exit(1)  # the outcome was shown above (or is in the JSON)


class Chat:
    """One chat: the scene (kept from one request to the next until 'new'), the models (loaded after the first
    scene is shown), the lines read, and the request whose pick the next line may correct."""

    def __init__(
        self,
        spec: WorldSpec,
        store: ProfileStore,
        user: str,
        settings,
        strategy: str,
        seed: int | None,
        plain: bool,
        verbose: bool,
        models: Path | None,
        checkpoint: Path | None,
    ) -> None:
        self.spec, self.world, self.store, self.user, self.settings = spec, spec.world, store, user, settings
        self.strategy, self.plain, self.verbose, self.models, self.checkpoint = (
            strategy,
            plain,
            verbose,
            models,
            checkpoint,
        )
        self.console = make_console(plain)
        self.rng = np.random.default_rng(seed)
        self.env = PickupEnv(spec, observe=False)  # the loop reads the layout itself
        self.session: Session | None = None
        self.interactive = stdin_is_terminal()
        self.lines = None if self.interactive else (stdin_lines() or iter(()))
        self.fresh = True
        self.scene_seed = 0
        self.pending = None  # (outcome, request) of a pick said rather than asked about: the next line may correct it

    def run(self) -> None:
        """Greet, then one line at a time until the person leaves."""
        self.console.print(
            f'Hello {shown(self.user)}. Tell me what to fetch, for example "pick up the ball" or '
            '"go to the red key". Type help for more, quit to leave.'
        )
        while True:
            self._scene()
            text = self._read()
            if text is None or not self._line(text):
                return

    def _scene(self) -> None:
        """A new scene at the start or after 'new'; the models once."""
        if self.fresh:
            self.scene_seed = int(self.rng.integers(2**31))
            self.env.reset(seed=self.scene_seed)
            self._show()
            self.fresh = False
        if self.session is None:
            values, translator = load_models(self.console, self.spec, self.models, self.checkpoint, self.plain)
            self.session = Session(
                self.console,
                self.store,
                self.user,
                self.spec,
                self.settings,
                self.strategy,
                values,
                translator,
                self.env,
                self.plain,
                self.verbose,
            )

    def _show(self, after: str = "") -> None:
        show_scene(
            self.console, self.env, title=scene_title(self.spec, f"scene {self.scene_seed}{after}"), plain=self.plain
        )

    def _read(self) -> str | None:
        """The next line (None: the person left: end of input or Ctrl-C)."""
        try:
            if self.interactive:
                return self.console.input("[bold]you[/]: ")
            text = next(self.lines)
            self.console.print(f"[bold]you[/]: {echoed(text)}", highlight=False)
            return text
        except (EOFError, StopIteration, KeyboardInterrupt):
            self._settle()
            self.console.print("\nbye." if self.interactive else "bye.")  # on a line of its own, after the prompt
            return None

    def _commands(self, reply: str, at_question: bool = True) -> bool:
        """Chat's commands, at every prompt: True when the reply was one (handled), else it is an answer."""
        word = reply.strip().lower()
        if word in QUIT_WORDS:
            raise Leave()
        if word in HELP_WORDS:
            self.console.print(CHAT_HELP, markup=False)
            return True
        if word == "profile":
            profile_summary(self.console, self.store, self.user, self.world, self.settings)
            return True
        if word == "new":
            raise NewScene()
        if word == "cancel" and at_question:
            raise Cancel()
        return False

    def _settle(self) -> None:
        """The person went on without correcting the last pick: count it (with the classes it left open)."""
        if self.pending is not None and self.session is not None:
            done, _ = self.pending
            self.pending = None
            if self.session.record(done):
                self.console.print("[dim](profile saved)[/]")

    def _line(self, text: str) -> bool:
        """One line: a correction of the last pick, a command, or a request; False when the chat ends."""
        if self.pending is not None and is_rejection(text):
            pending, self.pending = self.pending, None
            return self._guarded(lambda: self._correct(text, *pending))
        try:
            if self._commands(text, at_question=False):
                return True
        except Leave:
            self._settle()
            self.console.print("bye.")
            return False
        except NewScene:
            self._settle()
            self.fresh = True
            return True
        self._settle()
        if not text.strip():
            self.console.print(
                'Say what to do, e.g. "pick up the ball" or "go to the red key"; help lists what you can say.'
            )
            return True
        return self._guarded(lambda: self._request(text))

    def _guarded(self, act: Callable[[], None]) -> bool:
        """Run one request (``act``); chat's commands typed at its questions end it. False when the chat ends."""
        try:
            act()
        except Leave:
            self.console.print("\nbye." if self.interactive else "bye.")
            return False
        except NewScene:
            self.fresh = True
        except Cancel:
            self.console.print("Cancelled: tell me what to do.")
        except NoAnswer:
            self.console.print("bye.")
            return False
        return True

    def _request(self, text: str, request: Request | None = None) -> None:
        """Carry out a request in the scene, which goes on afterwards (drawn again where the robot acted); a request
        of several clauses ("A, then B") clause by clause, each asking what it leaves open when it starts."""
        assert self.session is not None
        for part in clauses(text) if request is None else [text]:
            outcome, updated = self.session.turn(self.person(), part, request, defer_said=True)
            self._after(outcome, updated, self.session.request)
            if outcome.status != Status.DONE:
                return

    def _after(self, outcome: Outcome, updated: bool, request: Request | None) -> None:
        if outcome.status == Status.DONE:
            if updated:
                self.console.print("[dim](profile saved)[/]")
            if outcome.said_not_asked and request is not None:  # the next line may correct it
                self.pending = (outcome, request)
        if outcome.steps:
            self._show(", now")

    def _correct(self, text: str, done: Outcome, request: Request) -> None:
        """Change the last pick the words left open ("no, the blue one": that part of the request narrowed to blue;
        a bare "no": anything it fits but the object picked), from where the robot is now: what it picked up it
        puts down first, what it went to it leaves."""
        assert self.session is not None
        voc = self.session.values.voc
        which, picked = ("anchor", done.anchor) if done.anchor_announced is not None else ("obj", done.picked)
        part = getattr(request, which)
        wanted = correction_text(text)
        said = self.session.translator.translate(wanted) if wanted else None
        others = conjoin(part.expr, Not(full_expression(picked, voc)))
        narrowed = (
            conjoin(part.expr, said.expression)
            if said is not None and said.ok and said.expression is not None
            else others
        )
        fixed = request.narrowed(which, narrowed)
        if request.verb is Verb.PUT_NEXT_TO:  # the other part stays what it was
            if which == "anchor":
                fixed = fixed.narrowed("obj", full_expression(done.picked, voc)) if request.obj else fixed
            elif done.anchor is not None and fixed.anchor is not None:
                fixed = fixed.narrowed("anchor", full_expression(done.anchor, voc))
        self.console.print("Sorry: let me change that.")
        outcome, updated = self.session.turn(self.person(), done.instruction, fixed, defer_said=True)
        if outcome.status == Status.NOTHING_MATCHES and said is not None:  # it fits nothing here: ask among the rest
            outcome, updated = self.session.turn(
                self.person(), done.instruction, request.narrowed(which, others), defer_said=True, strategy="q"
            )
        self._after(outcome, updated, fixed)

    def person(self) -> User:
        """The person as the loop's User, answering at the prompt (chat's commands work there too)."""
        return make_user([], self.console, self.lines, self._commands)


def profile_summary(console: Console, store: ProfileStore, user: str, world: str, settings: AskSettings) -> None:
    """One line per class: the favourite value, its count and what the rule will do."""
    profile = store.load(user, world)
    belief = beliefs(profile, settings, household(store, world, user, settings))
    for plan in class_plans(belief.probs, settings.risk):
        n, f = profile.total(plan.cls), profile.counts[plan.cls][plan.favourite]
        if n == 0:
            console.print(f"{plan.cls}: no choices counted yet, so I ask")
        else:
            what = (
                f"I pick {plan.favourite} without asking"
                if plan.picks
                else f"I still ask (P({plan.favourite} rather than {plan.runner_up}) = {plan.confidence:.2f})"
            )
            console.print(f"{plan.cls}: {plan.favourite} {f} of {n} times; {what}")
