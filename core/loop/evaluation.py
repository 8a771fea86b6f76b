"""The thesis' experiments (§4.1.2-§4.3) run through the same interaction loop people use, with a simulated user."""

from __future__ import annotations

import math
import random
import tomllib
from bisect import bisect_right
from collections.abc import Callable, Generator
from dataclasses import asdict, dataclass, field, replace
from itertools import accumulate
from pathlib import Path
from typing import Any

import numpy as np

from robotask.core.attributes import ObjectDesc, Vocabulary, vocabulary
from robotask.core.errors import InvalidInput
from robotask.core.expr import And, Token, canonical
from robotask.core.kinds import Status
from robotask.core.language.model import Translation
from robotask.core.language.task import Verb
from robotask.core.loop.interaction import Interaction, SimulatedUser, ValueRequest, drive
from robotask.core.loop.request import Part, Request
from robotask.core.population import fit_prior
from robotask.core.profile import Profile
from robotask.core.rules import RuleName, make_rule, rule_class
from robotask.core.spec import DISTRIBUTIONS, SETTINGS, WORLDS, WorldSpec
from robotask.core.strategies import STRATEGIES, learns_profile
from robotask.core.world import PickupEnv, sample_scene

EVAL_STRATEGIES = ("baseline", *STRATEGIES)
"""The strategies and the thesis' baseline (the full description named: nothing is ambiguous)."""

# Thesis Table 4.4 (two-attribute world). The three-attribute world's colours are those values renormalised over
# red, green and blue; its material distributions are ours (the thesis gives none).
_TYPE = {"flat": {"box": 0.37, "key": 0.33, "ball": 0.30}, "skewed": {"box": 0.04, "key": 0.05, "ball": 0.91}}
_COLOUR = {
    "flat": {"red": 0.19, "green": 0.15, "blue": 0.16, "yellow": 0.18, "grey": 0.16, "purple": 0.16},
    "skewed": {"red": 0.03, "green": 0.02, "blue": 0.84, "yellow": 0.01, "grey": 0.06, "purple": 0.04},
}
_MATERIAL = {"flat": {"metal": 0.52, "plastic": 0.48}, "skewed": {"metal": 0.9, "plastic": 0.1}}


def distribution(world: str, cls: str, kind: str) -> dict[str, float]:
    """The simulated user's distribution of class ``cls``: 'flat' or 'skewed' (thesis Table 4.4)."""
    if kind not in DISTRIBUTIONS:
        raise InvalidInput(f"unknown distribution {kind!r}: choose {' or '.join(repr(d) for d in DISTRIBUTIONS)}")
    voc = vocabulary(world)
    table = {"type": _TYPE, "colour": _COLOUR, "material": _MATERIAL}[cls][kind]
    values = voc.attribute_class(cls).values
    total = sum(table[v] for v in values)
    return {v: table[v] / total for v in values}


def finite_probability(value: object) -> bool:
    """A weight from a file: a real number (not a bool), finite and >= 0."""
    return type(value) in (int, float) and math.isfinite(value) and value >= 0  # type: ignore[arg-type,operator]


def preferences(world: str, dists: dict[str, str], file: Path | None = None) -> dict[str, dict[str, float]]:
    """The simulated user's distribution per class: 'flat' or 'skewed' per class (uniform where not given), or a
    TOML file with one table per class."""
    voc = vocabulary(world)
    out = {}
    for c in voc.class_names:
        values = voc.attribute_class(c).values
        out[c] = distribution(world, c, dists[c]) if c in dists else {v: 1 / len(values) for v in values}
    if file is not None:
        try:
            data = tomllib.loads(Path(file).read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise InvalidInput(f"cannot read the preferences file {file}: {exc}") from None
        for cls, table in data.items():
            if cls not in voc.class_names:
                raise InvalidInput(f"{file}: the {world}-attribute world has no attribute class {cls!r}")
            values = voc.attribute_class(cls).values
            if not isinstance(table, dict):
                raise InvalidInput(f"{file}: [{cls}] must be a table of probabilities, e.g. [{cls}] {values[0]} = 0.5")
            unknown = [v for v in table if v not in values]
            if unknown or not all(finite_probability(p) and p <= 1e6 for p in table.values()):
                raise InvalidInput(
                    f"{file}: bad [{cls}] table (values must be among {', '.join(values)}, "
                    "probabilities finite numbers >= 0)"
                )
            total = float(sum(table.values()))
            if total <= 0:
                raise InvalidInput(f"{file}: the [{cls}] probabilities sum to zero")
            out[cls] = {v: float(table.get(v, 0.0)) / total for v in values}
    return out


@dataclass
class EvalConfig:
    """One experiment row."""

    world: str = "two"
    """'two' or 'three'."""
    room: int = 5
    """The room, cells inside the walls (5: the thesis' world)."""
    distractors: int = -1
    """Distractors beside the goal (-1: the room's default, 4 in the 5x5 room)."""
    strategy: str = "q"
    """baseline (full instruction), r, r+q, q, up, up+q."""
    setting: str = "random"
    """Distractor setting: random, 1, 2, 3, 4."""
    ambiguity: str = "colour"
    """The ambiguity class: distractors share the goal's value of it; the instruction names only that value."""
    episodes: int = 100
    """Counted episodes per run."""
    runs: int = 10
    """Runs (mean and standard deviation over runs)."""
    init_episodes: int = 60
    """Uncounted episodes before each run of up / up+q, in which the profile learns."""
    seed: int = 0
    """Seed of scenes, wanted objects and random choices."""
    translator: bool = False
    """Phrase instructions and answers in natural language and translate them with the shipped translator."""
    phrasing: str = "corpus"
    """With ``translator``: 'corpus' (wordings like the translator's training templates, the thesis' Table 4.7) or
    'outside' (a second generator kept out of training)."""
    dists: dict[str, str] = field(default_factory=dict)
    """'flat' or 'skewed' per class."""
    rule: RuleName = RuleName.THESIS
    """up / up+q: when the profile picks without asking (:mod:`robotask.core.rules`: thesis, risk or oracle)."""
    risk: float = 0.05
    """The risk rule's bound on the probability of a wrong pick."""
    confirm_picks: bool | None = None
    """A pick the words left open: confirmed (the thesis' protocol), or said and corrected by the simulated user
    when wrong (what ``say`` and ``chat`` do). None: confirmed under the thesis rule, said under the others."""
    half_life: float = 0.0
    """Interactions after which a counted choice weighs half in the posterior (0: never forget)."""
    population: int = 0
    """Simulated users of a population (0: none). Each run's user and ``population`` others draw their
    distribution per class from Dirichlet(POPULATION_CONCENTRATION x the row's distribution); the others' counts
    (POPULATION_CHOICES choices each) are pooled into the new user's prior."""
    population_prior: bool = True
    """With ``population``: start from the pooled prior (else from the uniform one, with the same users)."""
    switch_at: int | None = None
    """Counted episode at which the simulated user's distribution changes (each class's probabilities move one
    value along the vocabulary's order); None: never."""
    verb: str = "pick up"
    """What the simulated user asks for: 'pick up' (the thesis) or 'go to' (done facing the wanted object)."""

    @property
    def spec(self) -> WorldSpec:
        return WorldSpec(self.world, self.room, self.distractors)


@dataclass
class Row:
    world: str
    strategy: str
    setting: str
    ambiguity: str
    translator: bool
    episodes: int
    runs: int
    accuracy: float
    accuracy_std: float
    env_steps: float
    optimal_steps: float
    questions: float
    wrong_pickups: float
    translation_errors: float
    preference_error: list[float] = field(default_factory=list)
    attempts: list[float] = field(default_factory=list)
    run_accuracies: list[float] = field(default_factory=list)
    learned_profile: dict[str, dict[str, float]] = field(default_factory=dict)
    true_profile: dict[str, dict[str, float]] = field(default_factory=dict)
    first_pick_accuracy: float = 0.0
    """Share of counted episodes whose first pickup was the wanted object."""
    confirmations: float = 0.0
    """Picks read back for the user to accept, per episode (not counted among questions)."""
    rule: str = RuleName.THESIS
    risk: float | None = None
    half_life: float = 0.0
    questions_curve: list[float] = field(default_factory=list)
    """Questions per counted episode, mean over runs (for windows: cold start, drift)."""
    wrong_curve: list[float] = field(default_factory=list)
    """Wrong pickups per counted episode, mean over runs."""
    init_episodes: int = 0
    """Uncounted initialisation episodes at the start of each run (the curves include them)."""
    phrasing: str = "corpus"
    rejections: float = 0.0
    """Episodes whose instruction the translator rejected (or whose reading the user turned down)."""
    reading_confirmations: float = 0.0
    """Episodes whose instruction was read back for confirmation."""
    prior: str = "uniform"
    """The risk rule's prior: 'uniform', or 'population' (pooled from the other users of a simulated population)."""
    switch_at: int | None = None
    room: int = 5
    distractors: int = 4
    verb: str = "pick up"
    """What the simulated user asked for (left out of the JSON for pick up, the thesis' rows)."""

    def as_json(self) -> dict:
        out = {k: (round(v, 6) if isinstance(v, float) else v) for k, v in asdict(self).items()}
        if out["verb"] == "pick up":
            del out["verb"]
        return out


INSTRUCTION_PHRASES = [
    "pick up the {np}",
    "could you get me the {np}",
    "i'd like the {np} please",
    "please fetch the {np}",
    "bring me the {np}",
    "grab the {np}",
    "can i have the {np}",
    "hand me the {np} please",
]
GO_TO_PHRASES = ["go to the {np}", "walk to the {np}", "could you go to the {np}", "head over to the {np} please"]
"""Requests of the go-to rows with the translator."""
ANSWER_PHRASES = ["{v}", "the {v} one", "{v} please", "i want the {v} one", "{v}, thanks"]
# A second generator, kept out of the translator's training: wordings the corpus has no template for.
OUTSIDE_INSTRUCTION_PHRASES = [  # {np_a}: the noun phrase with "a" or "an"
    "I'd love {np_a}",
    "{np_a}, if you can",
    "could I maybe get the {np}",
    "honestly I want the {np}",
    "my pick would be the {np}",
    "go on, fetch the {np}",
    "I was hoping for the {np}",
    "robot, the {np} please",
    "I'll go for the {np}",
    "the {np}, that's what I need",
    "hey, grab the {np} for me",
    "would be great to have the {np}",
]
OUTSIDE_ANSWER_PHRASES = [
    "I'll go with {v}",
    "{v} I think",
    "hmm, {v}",
    "the {v} one please",
    "{v}, definitely",
    "let's say {v}",
    "probably {v}",
]


def _np(voc: Vocabulary, desc: ObjectDesc, classes: list[str]) -> str:
    said = [desc.colour if "colour" in classes else None, desc.material if "material" in classes else None]
    words = [w for w in said if w]
    noun = desc.type if "type" in classes else "one"
    return " ".join(words + [noun])


@dataclass
class RunResult:
    """The counted episodes of one run, and per-episode curves including the initialisation phase."""

    hits: list[bool] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    optimal: list[int] = field(default_factory=list)
    questions: list[int] = field(default_factory=list)
    wrong: list[int] = field(default_factory=list)
    translation_errors: list[int] = field(default_factory=list)
    preference_error: list[float] = field(default_factory=list)
    attempts: list[int] = field(default_factory=list)
    first_hits: list[bool] = field(default_factory=list)
    confirmations: list[int] = field(default_factory=list)
    rejections: list[bool] = field(default_factory=list)
    reading_confirmations: list[bool] = field(default_factory=list)
    profile: Profile | None = None
    dist: dict[str, dict[str, float]] | None = None


POPULATION_CONCENTRATION = 10.0
"""Dirichlet concentration of a population's users around the row's distribution (10: users share the tendency,
each with tastes of their own)."""
POPULATION_CHOICES = 20
"""Choices counted in each other user's profile of a simulated population."""


def _population(
    config: EvalConfig, dist: dict[str, dict[str, float]], rng: np.random.Generator
) -> tuple[dict[str, dict[str, float]], dict[str, tuple[dict[str, float] | None, int]] | None]:
    """A run's user drawn from the population around ``dist``, and the prior pooled from ``config.population``
    other users of it (None with ``population_prior`` off)."""

    def draw() -> dict[str, dict[str, float]]:
        out = {}
        for cls, table in dist.items():
            values = list(table)
            p = rng.dirichlet([POPULATION_CONCENTRATION * max(table[v], 1e-3) for v in values])
            out[cls] = dict(zip(values, (float(x) for x in p)))
        return out

    user = draw()
    others = []
    for _ in range(config.population):
        d = draw()
        others.append({cls: {v: 0 for v in t} for cls, t in d.items()})
        for _ in range(POPULATION_CHOICES):
            for cls, t in d.items():
                others[-1][cls][_draw(t, rng)] += 1
    if not config.population_prior:
        return user, None
    return user, {cls: (fit_prior([o[cls] for o in others]), sum(sum(o[cls].values()) for o in others)) for cls in dist}


def _switched(dist: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
    """Each class's probabilities moved one value along (the drift experiment's change of taste)."""
    out = {}
    for cls, table in dist.items():
        values = list(table)
        out[cls] = {v: table[values[i - 1]] for i, v in enumerate(values)}
    return out


def _run(
    config: EvalConfig,
    seed: int,
    values_for: Callable[[PickupEnv], Any],
    translate: Callable[[str], Translation],
    dist: dict[str, dict[str, float]],
    on_episode: Callable[[], None] | None,
) -> Generator[ValueRequest, object, RunResult]:
    """The episodes of one run as a generator of value requests (see :func:`robotask.core.loop.interaction.drive`)."""
    voc = vocabulary(config.world)
    rng = np.random.default_rng(seed)
    prng = random.Random(int(rng.integers(2**63)))
    prior = None
    if config.population:
        dist, prior = _population(config, dist, np.random.default_rng(seed + 17))
    env = PickupEnv(config.spec, observe=False)  # the loop reads the layout itself
    profile = Profile(voc)
    warm = config.init_episodes if learns_profile(config.strategy) else 0
    out = RunResult(profile=profile, dist=dist)
    named = voc.class_names if config.strategy == "baseline" else [config.ambiguity]
    strategy = "q" if config.strategy == "baseline" else config.strategy
    rule = make_rule(config.rule, config.risk)
    thesis = rule.thesis_protocol
    verb = Verb(config.verb)
    for ep in range(warm + config.episodes):
        if config.switch_at is not None and ep == warm + config.switch_at:
            dist = _switched(dist)
        wanted = ObjectDesc(*[_draw(dist[c], rng) for c in voc.class_names])
        scene = sample_scene(config.spec, rng, config.setting, config.ambiguity, goal=wanted)
        env.reset(options={"scene": scene})
        prefs = rule.preferences(profile, prior, config.half_life, dist)
        # the thesis' protocol learns the profile in its initialisation episodes without asking (§4.2.2)
        acting = "up" if thesis and ep < warm else strategy
        loop = Interaction(
            env,
            values_for(env),
            translate,
            SimulatedUser(wanted, voc, _answer_phrase(config, prng)),
            profile,
            acting,
            prng,
            rule=rule,
            preferences=prefs,
            prior_source="population" if prior else "uniform",
            confirm_picks=config.confirm_picks,
        )
        if config.translator:
            np_ = _np(voc, wanted, list(named))
            phrases = OUTSIDE_INSTRUCTION_PHRASES if config.phrasing == "outside" else INSTRUCTION_PHRASES
            text = prng.choice(GO_TO_PHRASES if verb is Verb.GO_TO else phrases).format(
                np=np_, np_a=("an " if np_[0] in "aeiou" else "a ") + np_
            )
            outcome = yield from loop.steps(text)
        else:
            tokens = [Token(voc.token_of(wanted.value(c))) for c in named]
            expr = canonical(tokens[0] if len(tokens) == 1 else And(tuple(tokens)), voc)
            outcome = yield from loop.steps(" ".join(t.name for t in tokens), request=Request(verb, Part(expr)))
        if outcome.picked is not None:
            # the thesis counts every attribute of what the user got; the risk rule what the user showed
            profile.record(outcome.picked, None if thesis else outcome.counted())
        out.preference_error.append(profile.error(dist))
        out.attempts.append(1 + outcome.wrong_pickups)
        if on_episode:
            on_episode()
        if ep < warm:
            continue
        out.hits.append(outcome.picked == wanted)
        out.first_hits.append(outcome.first_pick == wanted)
        out.confirmations.append(outcome.confirmations)
        out.steps.append(outcome.steps)
        out.questions.append(len(outcome.questions))
        out.wrong.append(outcome.wrong_pickups)
        out.translation_errors.append(outcome.translation_errors)
        out.rejections.append(outcome.status == Status.NOT_UNDERSTOOD)
        # read back: confirmed, or read back and turned down
        out.reading_confirmations.append(
            outcome.confirmed_reading is not None
            or (outcome.status == Status.NOT_UNDERSTOOD and outcome.confirmations > 0)
        )
        optimal = scene.steps_to_nearest(wanted)
        # go to is done facing the object: one action fewer than picking it up
        assert optimal is not None  # a scene always holds its wanted object within reach
        out.optimal.append(optimal - 1 if verb is Verb.GO_TO and optimal else optimal)
    return out


def _answer_phrase(config: EvalConfig, prng: random.Random) -> Callable[[str], str] | None:
    """How the simulated user words an answer (None: the bare value, without the translator)."""
    answers = OUTSIDE_ANSWER_PHRASES if config.phrasing == "outside" else ANSWER_PHRASES
    return (lambda v: prng.choice(answers).format(v=v)) if config.translator else None


def _row(config: EvalConfig, dist: dict[str, dict[str, float]], runs: list[RunResult]) -> Row:
    voc = vocabulary(config.world)
    accs = [float(np.mean(r.hits)) for r in runs]

    def mean(name: str) -> float:
        return float(np.mean([x for r in runs for x in getattr(r, name)]))

    def curve(name: str, digits: int) -> list[float]:
        return [round(float(x), digits) for x in np.mean([getattr(r, name) for r in runs], axis=0)]

    learns = learns_profile(config.strategy)
    profile = runs[-1].profile
    assert profile is not None
    dist = runs[-1].dist or dist
    return Row(
        world=config.world,
        strategy=config.strategy,
        setting=config.setting,
        ambiguity=config.ambiguity,
        translator=config.translator,
        episodes=config.episodes,
        runs=config.runs,
        accuracy=float(np.mean(accs)),
        accuracy_std=float(np.std(accs)),
        env_steps=mean("steps"),
        optimal_steps=mean("optimal"),
        questions=mean("questions"),
        wrong_pickups=mean("wrong"),
        translation_errors=mean("translation_errors"),
        preference_error=curve("preference_error", 5),
        attempts=curve("attempts", 4),
        run_accuracies=accs,
        learned_profile={c: {v: round(p, 5) for v, p in profile.probabilities(c).items()} for c in voc.class_names}
        if learns
        else {},
        true_profile={c: {v: round(p, 5) for v, p in d.items()} for c, d in dist.items()} if learns else {},
        first_pick_accuracy=mean("first_hits"),
        confirmations=mean("confirmations"),
        rule=config.rule,
        risk=config.risk if rule_class(config.rule).has_risk else None,
        half_life=config.half_life,
        questions_curve=curve("questions", 4),
        wrong_curve=curve("wrong", 4),
        init_episodes=config.init_episodes if learns else 0,
        phrasing=config.phrasing,
        rejections=mean("rejections"),
        reading_confirmations=mean("reading_confirmations"),
        prior="population" if config.population and config.population_prior else "uniform",
        switch_at=config.switch_at,
        room=config.spec.room,
        distractors=config.spec.distractors,
        verb=config.verb,
    )


def _combine(config: EvalConfig, rows: list[Row]) -> Row:
    """Ambiguity 'all': each class of the world separately, combined with equal weight."""
    per_run = np.mean([r.run_accuracies for r in rows], axis=0)

    def mean(name: str) -> float:
        return float(np.mean([getattr(r, name) for r in rows]))

    def average(name: str, digits: int) -> list[float]:
        return [round(float(x), digits) for x in np.mean([getattr(r, name) for r in rows], axis=0)]

    return replace(
        rows[-1],
        ambiguity="all",
        episodes=config.episodes * len(rows),
        accuracy=float(np.mean(per_run)),
        accuracy_std=float(np.std(per_run)),
        env_steps=mean("env_steps"),
        optimal_steps=mean("optimal_steps"),
        questions=mean("questions"),
        wrong_pickups=mean("wrong_pickups"),
        translation_errors=mean("translation_errors"),
        preference_error=average("preference_error", 5),
        attempts=average("attempts", 4),
        run_accuracies=[float(x) for x in per_run],
        first_pick_accuracy=mean("first_pick_accuracy"),
        confirmations=mean("confirmations"),
        questions_curve=average("questions_curve", 4),
        wrong_curve=average("wrong_curve", 4),
        rejections=mean("rejections"),
        reading_confirmations=mean("reading_confirmations"),
    )


def run_experiments(
    configs: list[EvalConfig],
    values_for: Callable[[PickupEnv], object],
    translator_for: Callable[[str], Any] | None = None,
    pref_file: Path | None = None,
    on_episode: Callable[[], None] | None = None,
    batched: bool = True,
) -> list[Row]:
    """Run experiment rows; ``values_for(env)`` gives the value functions to act with, ``translator_for(world)``
    the translator of ``--translator`` rows. Ambiguity 'all' runs each class of the world separately and combines
    them with equal weight.

    ``batched``: every run of every row advances together and each round of decisions is one forward pass (the
    results equal those of one run at a time up to floating-point rounding in the batched network)."""
    plans = []  # (row config, per-class configs)
    for config in configs:
        voc = vocabulary(config.world)
        if config.ambiguity == "all":
            plans.append(
                (
                    config,
                    [replace(config, ambiguity=c, seed=config.seed + 7919 * i) for i, c in enumerate(voc.class_names)],
                )
            )
        else:
            plans.append((config, [config]))
    loops, index, dists = [], [], {}
    for p, (_, parts) in enumerate(plans):
        for q, part in enumerate(parts):
            dist = dists[p, q] = preferences(part.world, part.dists, pref_file)
            translator = translator_for(part.world) if (part.translator and translator_for) else None
            translate = translator.translate if translator is not None else _plain_translator(vocabulary(part.world))
            seeds = np.random.default_rng(part.seed).integers(2**63, size=part.runs)
            for seed in seeds:
                loops.append(_run(part, int(seed), values_for, translate, dist, on_episode))
                index.append((p, q))
    results = drive(loops) if batched else [drive([loop])[0] for loop in loops]
    rows = []
    for p, (config, parts) in enumerate(plans):
        part_rows = [
            _row(part, dists[p, q], [r for r, i in zip(results, index) if i == (p, q)]) for q, part in enumerate(parts)
        ]
        rows.append(part_rows[0] if config.ambiguity != "all" else _combine(config, part_rows))
    return rows


def episode_count(config: EvalConfig) -> int:
    """Episodes a row runs, the uncounted initialisation phase included (for progress bars and rates)."""
    classes = len(vocabulary(config.world).class_names) if config.ambiguity == "all" else 1
    warm = config.init_episodes if learns_profile(config.strategy) else 0
    return classes * config.runs * (config.episodes + warm)


def _draw(dist: dict[str, float], rng: np.random.Generator) -> str:
    values = list(dist)
    cumulative = list(accumulate(dist[v] for v in values))
    return values[min(bisect_right(cumulative, rng.random() * cumulative[-1]), len(values) - 1)]


def _plain_translator(voc: Vocabulary) -> Callable[[str], Translation]:
    """The expression-level path (no language model): answers are attribute values, "either" or "no"."""
    tokens = {v: voc.token_of(v) for c in voc.classes for v in c.values}

    def translate(text: str) -> Translation:
        word = text.strip().lower()
        if word in ("either", "any"):
            return Translation(text, None, ["ANY"], 1.0, no_preference=True)
        if word in tokens:
            return Translation(text, Token(tokens[word]), [tokens[word]], 1.0)
        return Translation(text, None, [], 0.0, error=f"not an attribute value: {text!r}")

    return translate


def thesis_configs(episodes: int, runs: int, init: int, seed: int) -> list[tuple[str, EvalConfig]]:
    """Every experiment of the thesis' Tables 4.1, 4.2, 4.3, 4.5, 4.6 and 4.7."""
    out = []
    base: dict[str, Any] = dict(episodes=episodes, runs=runs, init_episodes=init, seed=seed, ambiguity="all")
    for world in WORLDS:
        for setting in SETTINGS:
            out.append(("4.1", EvalConfig(world=world, strategy="baseline", setting=setting, **base)))
    for strategy in ("r", "r+q", "q"):
        for setting in SETTINGS:
            out.append(("4.2", EvalConfig(world="two", strategy=strategy, setting=setting, **base)))
    out.append(("4.3", EvalConfig(world="three", strategy="q", setting="2", **base)))
    for colour in DISTRIBUTIONS:
        for typ in DISTRIBUTIONS:
            for strategy in ("up", "up+q"):
                out.append(
                    (
                        "4.5",
                        EvalConfig(
                            world="two", strategy=strategy, setting="2", dists={"colour": colour, "type": typ}, **base
                        ),
                    )
                )
    out.append(
        (
            "4.6",
            EvalConfig(
                world="three",
                strategy="up+q",
                setting="2",
                dists={"colour": "skewed", "type": "skewed", "material": "skewed"},
                **base,
            ),
        )
    )
    out.append(
        (
            "4.7",
            EvalConfig(
                world="two",
                strategy="up+q",
                setting="2",
                translator=True,
                dists={"colour": "skewed", "type": "skewed"},
                **base,
            ),
        )
    )
    return out


def beyond_configs(episodes: int, runs: int, seed: int, half_life: float) -> list[tuple[str, EvalConfig]]:
    """The experiments beyond the thesis (two-attribute world, setting 2, skewed colour and type), as (experiment,
    row): calibration of the risk rule against the thesis rule and the oracle, cold start with and without the
    population prior, and a change of taste with and without forgetting."""
    base: dict[str, Any] = dict(
        world="two", setting="2", ambiguity="all", runs=runs, seed=seed, dists={"colour": "skewed", "type": "skewed"}
    )
    out: list[tuple[str, EvalConfig]] = [("calibration", EvalConfig(strategy="up+q", episodes=episodes, **base))]
    for risk in (0.01, 0.05, 0.10, 0.20, 0.50):
        out.append(
            (
                "calibration",
                EvalConfig(
                    strategy="up+q", rule=RuleName.RISK, risk=risk, half_life=half_life, episodes=episodes, **base
                ),
            )
        )
        out.append(
            ("calibration", EvalConfig(strategy="up+q", rule=RuleName.ORACLE, risk=risk, episodes=episodes, **base))
        )
    for prior in (True, False):
        out.append(
            (
                "cold start",
                EvalConfig(
                    strategy="up+q",
                    rule=RuleName.RISK,
                    risk=0.05,
                    half_life=half_life,
                    episodes=20,
                    init_episodes=0,
                    population=20,
                    population_prior=prior,
                    **base,
                ),
            )
        )
    switch = max(1, episodes // 2)
    for strategy in ("up+q", "up"):
        for h in (half_life, 0.0):
            out.append(
                (
                    "drift",
                    EvalConfig(
                        strategy=strategy,
                        rule=RuleName.RISK,
                        risk=0.05,
                        half_life=h,
                        episodes=2 * episodes,
                        switch_at=switch,
                        **base,
                    ),
                )
            )
    return out
