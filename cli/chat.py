"""`robotask chat`: several instructions in a row with a person (or a script), the scene kept until one is
carried out; a pick said rather than asked about can be corrected at the next prompt."""

from __future__ import annotations

from pathlib import Path

import typer

from robotask.cli.errors import guarded
from robotask.cli.options import Distractors, Room, RuleName, StrategyName, WorldName, value, World, world_spec
from robotask.cli.say import (
    CHECKPOINT_OPT, HALF_LIFE_OPT, MODELS_OPT, POPULATION_OPT, PROFILES_OPT, RISK_OPT, RULE_OPT, STRATEGY_OPT,
    USER_OPT, VERBOSE_OPT, _interact, _settings, _store,
)
from robotask.cli.session import (
    PLAIN_OPT, Cancel, Leave, NewScene, event_printer, household, load_models, make_console, make_user, scene_title,
    show_scene, stdin_is_terminal, stdin_lines,
)
from robotask.cli.text import echoed, shown
from robotask.core.kinds import EventKind, Status
from robotask.core.language.vocabulary import HELP_WORDS, QUIT_WORDS
from robotask.core.spec import MAX_SEED

CHAT_HELP = """You can say what to fetch in your own words, e.g.
  pick up the ball          the red key          a box or a key
  anything but the green one
When your words fit more than one object I ask which one you mean, unless your profile knows.
After a pick you did not fully specify, say "no, the blue one" at the next prompt to change it.
Commands, at any prompt (a question's too): new (another scene), profile (what I have learned about you),
cancel (drop the request under way), help or ? (this), quit (or Ctrl-D, Ctrl-C).
To stop a question without choosing, say "neither"."""


@guarded
def chat(
    user: str = USER_OPT,
    world: WorldName = World,
    room: int = Room,
    distractors: int = Distractors,
    seed: int = typer.Option(None, "--seed", "-s", metavar="N", min=0, max=MAX_SEED, help="Seed of the first scene (later scenes follow it)."),
    strategy: StrategyName = STRATEGY_OPT,
    rule: RuleName = RULE_OPT,
    risk: float = RISK_OPT,
    half_life: float = HALF_LIFE_OPT,
    population_prior: bool = POPULATION_OPT,
    plain: bool = PLAIN_OPT,
    verbose: bool = VERBOSE_OPT,
    profiles_dir: Path = PROFILES_OPT,
    models: Path = MODELS_OPT,
    checkpoint: Path = CHECKPOINT_OPT,
) -> None:
    """Several instructions in a row. The scene stays until an instruction is carried out or you type 'new';
    'help' lists what you can say; 'quit' or Ctrl-D leaves. The profile is saved after every interaction.

    \b
    Examples:
      robotask chat --user alice
      robotask chat --user alice --world three --seed 5
      robotask chat --user alice --room 8
    """
    spec = world_spec(world, room, distractors)
    store = _store(profiles_dir, user)
    settings = _settings(store, user, value(rule), risk, half_life, population_prior)
    _Chat(spec, store, user, settings, value(strategy), seed, plain, verbose, models, checkpoint).run()


class _Chat:
    """One chat: the scene, the models (loaded after the first scene is shown), the lines read, and the pick that
    the next line may correct."""

    def __init__(self, spec, store, user: str, settings, strategy: str, seed: int | None, plain: bool, verbose: bool,
                 models: Path | None, checkpoint: Path | None) -> None:
        import numpy as np

        from robotask.core.world import PickupEnv

        self.spec, self.world, self.store, self.user, self.settings = spec, spec.world, store, user, settings
        self.strategy, self.plain, self.verbose, self.models, self.checkpoint = strategy, plain, verbose, models, checkpoint
        self.console = make_console(plain)
        self.rng = np.random.default_rng(seed)
        self.env = PickupEnv(spec)
        self.values = self.translator = None
        self.interactive = stdin_is_terminal()
        self.lines = None if self.interactive else (stdin_lines() or iter(()))
        self.fresh = True
        self.scene_seed = 0
        self.pending = None  # a pick said rather than asked about, and its scene: the next message may correct it

    def run(self) -> None:
        """Greet, then one line at a time until the person leaves."""
        self.console.print(f"Hello {shown(self.user)}. Tell me what to fetch, for example \"pick up the ball\" or "
                           "\"the red key\". Type help for more, quit to leave.")
        while True:
            self._scene()
            text = self._read()
            if text is None or not self._line(text):
                return

    def _scene(self) -> None:
        """A new scene where the last instruction was carried out (or at the start); the models once."""
        if self.fresh:
            self.scene_seed = int(self.rng.integers(2**31))
            self.env.reset(seed=self.scene_seed)
            show_scene(self.console, self.env, title=scene_title(self.spec, f"scene {self.scene_seed}"), plain=self.plain)
            self.fresh = False
        if self.values is None:
            self.values, self.translator = load_models(self.console, self.spec, self.models, self.checkpoint, self.plain)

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
            _profile_summary(self.console, self.store, self.user, self.world, self.settings)
            return True
        if word == "new":
            raise NewScene()
        if word == "cancel" and at_question:
            raise Cancel()
        return False

    def _settle(self) -> None:
        """The person went on without correcting the last pick: count it (with the classes it left open)."""
        if self.pending is not None:
            done, _ = self.pending
            named = None if self.settings.ask_rule.thesis_protocol else done.counted()
            self.store.update(self.user, self.world, lambda p: p.record(done.picked, named))
            self.console.print("[dim](profile saved)[/]")
            self.pending = None

    def _line(self, text: str) -> bool:
        """One line: a correction of the last pick, a command, or an instruction; False when the chat ends."""
        from robotask.core.loop.interaction import is_rejection

        if self.pending is not None and is_rejection(text):
            _correct(self, text)
            self.pending = None
            show_scene(self.console, self.env, title=scene_title(self.spec, f"scene {self.scene_seed}, again"), plain=self.plain)
            return True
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
            self.console.print("Say what to pick up, e.g. \"pick up the ball\"; help lists what you can say.")
            return True
        return self._instruction(text)

    def _instruction(self, text: str) -> bool:
        """Carry out an instruction in the scene; False when the chat ends during it."""
        from robotask.core.errors import NoAnswer
        from robotask.core.world import PickupEnv

        try:
            outcome, updated = _interact(self.console, self.store, self.user, self.world, self.env, self.values,
                                         self.translator, self.person(), self.strategy, self.scene_seed, text, False,
                                         self.settings, self.plain, verbose=self.verbose, defer_announced=True)
        except Leave:
            self.console.print("\nbye." if self.interactive else "bye.")
            return False
        except NewScene:
            self.fresh = True
            return True
        except Cancel:
            self.console.print("Cancelled: tell me what to fetch.")
            return True
        except NoAnswer:
            self.console.print("bye.")
            return False
        if outcome.status == Status.DONE:
            if updated:
                self.console.print("[dim](profile saved)[/]")
            if outcome.announced is not None:  # said, not asked: keep its scene for a correction at the next prompt
                self.pending, self.env = (outcome, self.env), PickupEnv(self.spec)
            self.fresh = True  # carried out: the next instruction gets a new scene
        # otherwise the message was said once by the loop, and the same scene stays for another wording
        return True

    def person(self):
        """The person as the loop's User, answering at the prompt (chat's commands work there too)."""
        return make_user([], self.console, self.lines, self._commands)


def _correct(chat: _Chat, text: str) -> None:
    """Back in the scene of the last pick: put it down, and fetch what the correction says ("no, the blue one": the
    request narrowed to blue; a bare "no": anything it fits but the object picked)."""
    from robotask.core.dynamics import DROP
    from robotask.core.expr import Not, Token, conjoin
    from robotask.core.loop.interaction import Event, correction_text

    console, store, user, world, values, translator = chat.console, chat.store, chat.user, chat.world, chat.values, chat.translator
    user_io, strategy, settings, plain, verbose = chat.person(), chat.strategy, chat.settings, chat.plain, chat.verbose
    done, env = chat.pending
    voc = values.voc
    console.print("Back to the last scene:")
    if env.carrying is not None:
        env.step(DROP)
        printer = event_printer(console, plain)  # the move line as every move is shown
        printer(Event(EventKind.STEP, "drop"))
        printer.flush()
        console.print(f"Sorry. I put the {done.picked.words()} down again.")
    asked = translator.translate(done.instruction)
    wanted = correction_text(text)
    said = translator.translate(wanted) if wanted else None
    picked = conjoin(*[Token(t) for t in voc.full_expression_tokens(done.picked)])
    if said is not None and said.ok and said.expression is not None:
        expression = conjoin(asked.expression, said.expression)
    else:
        expression = conjoin(asked.expression, Not(picked))
    outcome, updated = _interact(console, store, user, world, env, values, translator, user_io, strategy, 0,
                                 done.instruction, False, settings, plain, verbose=verbose, expression=expression)
    if outcome.status == Status.NOTHING_MATCHES and said is not None:  # it fits nothing here: ask among the rest
        outcome, updated = _interact(console, store, user, world, env, values, translator, user_io, "q", 0,
                                     done.instruction, False, settings, plain, verbose=verbose,
                                     expression=conjoin(asked.expression, Not(picked)))
    if outcome.status == Status.DONE and updated:
        console.print("[dim](profile saved)[/]")


def _profile_summary(console, store, user: str, world: str, settings) -> None:
    """One line per class: the favourite value, its count and what the rule will do."""
    from robotask.profiles.preferences import beliefs, class_plans

    profile = store.load(user, world)
    belief = beliefs(profile, settings, household(store, world, user, settings))
    for plan in class_plans(belief.probs, settings.risk):
        n, f = profile.total(plan.cls), profile.counts[plan.cls][plan.favourite]
        if n == 0:
            console.print(f"{plan.cls}: no choices counted yet, so I ask")
        else:
            what = f"I pick {plan.favourite} without asking" if plan.picks else f"I still ask (P({plan.favourite} rather than {plan.runner_up}) = {plan.confidence:.2f})"
            console.print(f"{plan.cls}: {plan.favourite} {f} of {n} times; {what}")
