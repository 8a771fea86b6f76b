"""When to pick from the profile and when to ask, as objects: adding a rule is a class here and an entry in RULES.

- ``thesis``: the thesis' threshold rule on f/N; its protocol reads picks back, counts every attribute of what the
  user got, learns in uncounted initialisation episodes and never forgets (the thesis' tables use it).
- ``risk``: pick without asking only when the probability that the pick is the object the user wants is at least
  ``1 - risk``; otherwise ask the question with the fewest expected follow-ups, counting that after each answer the
  rule may pick. Per-class value probabilities multiply into object probabilities (the classes are independent in
  the profile), normalised over the candidates in view.
- ``oracle``: the risk rule on the simulated user's true distribution (evaluation only): the fewest questions any
  rule can ask at that risk.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, ClassVar

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.errors import InvalidInput
from robotask.core.expr import Expr, Token, conjoin
from robotask.core.population import yielding
from robotask.core.questions import OBJECTS, Probs, differing_classes, object_probabilities, options, plan
from robotask.core.resolve import profile_choice

if TYPE_CHECKING:
    from robotask.core.loop.interaction import Interaction
    from robotask.core.profile import Profile
    from robotask.core.strategies import Choice

__all__ = [
    "RuleName",
    "Rule",
    "ThesisRule",
    "RiskRule",
    "OracleRule",
    "RULES",
    "PEOPLE_RULES",
    "make_rule",
    "pick_reason",
    "DEFAULT_RISK",
    "DEFAULT_HALF_LIFE",
    "check_risk",
    "check_half_life",
    "object_probabilities",
]

Prior = dict[str, tuple[dict[str, float] | None, int]]
"""Per class, the household prior and how many pooled choices stand behind it (:mod:`robotask.core.population`)."""

DEFAULT_RISK = 0.05
DEFAULT_HALF_LIFE = 30.0
"""Interactions after which a choice counts half (chosen by the drift experiment, see the README)."""


class RuleName(StrEnum):
    THESIS = "thesis"
    RISK = "risk"
    ORACLE = "oracle"


def check_risk(risk: float) -> float:
    if not isinstance(risk, (int, float)) or isinstance(risk, bool) or not math.isfinite(risk) or not 0 < risk < 1:
        raise InvalidInput(f"the risk must be a number strictly between 0 and 1, not {risk!r}")
    return float(risk)


def check_half_life(half_life: float) -> float:
    if (
        not isinstance(half_life, (int, float))
        or isinstance(half_life, bool)
        or not math.isfinite(half_life)
        or half_life < 0
    ):
        raise InvalidInput(f"the half-life must be a number of interactions >= 0 (0: never forget), not {half_life!r}")
    return float(half_life)


@dataclass(frozen=True)
class Rule:
    """What a rule decides, and what its protocol does around the decision."""

    name: ClassVar[RuleName]
    thesis_protocol: ClassVar[bool] = False
    """The thesis' protocol: picks read back, every attribute of the pick counted, the profile learnt in
    uncounted initialisation episodes without asking, nothing forgotten; rows compare with the thesis' tables."""
    has_risk: ClassVar[bool] = False
    """Takes a risk bound (``--risk``)."""
    forgets: ClassVar[bool] = False
    """Weighs choices by a half-life (``--half-life``)."""
    for_people: ClassVar[bool] = True
    """Offered to people (``say``, ``chat``, profile settings); otherwise evaluation only."""

    def preferences(self, profile: Profile, prior: Prior | None, half_life: float, truth: Probs) -> Probs | None:
        """The value probabilities per class the rule acts on (None: the rule reads the profile's counts)."""
        return None

    def choose(self, loop: Interaction, expr: Expr, cands: list[ObjectDesc], confident_only: bool) -> Choice:
        """Choose among two or more candidates by the profile; ``confident_only``: where the rule is not confident,
        ask about what it could not decide (else pick anyway)."""
        raise NotImplementedError

    @classmethod
    def label(cls, risk: float | None, half_life: float) -> str:
        """The rule as a table row names it: "thesis", "risk 0.05, half-life 30", "oracle 0.05"."""
        return cls.name


@dataclass(frozen=True)
class ThesisRule(Rule):
    """The thesis' threshold rule on f/N."""

    name = RuleName.THESIS
    thesis_protocol = True

    def choose(self, loop: Interaction, expr: Expr, cands: list[ObjectDesc], confident_only: bool) -> Choice:
        voc = loop.voc
        chosen, _ = profile_choice(cands, voc, loop.profile, confident_only=confident_only)
        remaining = [c for c in cands if all(c.get(k) == v for k, v in chosen.items())]
        if len(set(remaining)) == 1 or (not confident_only and remaining):
            target = remaining[0] if len(set(remaining)) == 1 else loop.rng.choice(remaining)
            why = ", ".join(f"{v}" for v in chosen.values())
            return target, f" (you usually choose {why})" if why else " (chosen at random)", expr
        # not confident: ask about what the profile could not decide
        expr = conjoin(expr, *[Token(voc.token_of(v)) for v in chosen.values()])
        return loop.ask(expr, remaining)


@dataclass(frozen=True)
class RiskRule(Rule):
    """Pick without asking when P(pick is wanted) >= 1 - risk."""

    risk: float = DEFAULT_RISK
    name = RuleName.RISK
    has_risk = True
    forgets = True

    def preferences(self, profile: Profile, prior: Prior | None, half_life: float, truth: Probs) -> Probs | None:
        return {
            c: profile.posterior(c, yielding(*prior[c], profile.total(c)) if prior else None, half_life)
            for c in profile.voc.class_names
        }

    def pick(self, cands: Sequence[ObjectDesc], probs: Probs) -> tuple[ObjectDesc, float]:
        """The most probable candidate and its probability (ties: the first, i.e. the nearest by value)."""
        p = object_probabilities(cands, probs)
        best = max(p, key=lambda o: p[o])  # max keeps the first of equals
        return best, p[best]

    def confident(self, cands: Sequence[ObjectDesc], probs: Probs) -> bool:
        return len(set(cands)) == 1 or self.pick(cands, probs)[1] >= 1 - self.risk - 1e-12

    def question(self, cands: Sequence[ObjectDesc], probs: Probs, voc: Vocabulary) -> str:
        """The class to ask about: the fewest expected questions until the rule picks or one candidate is left."""
        return plan(cands, voc, _key(probs), OBJECTS, self.risk)[1]

    def expected_questions(self, cands: Sequence[ObjectDesc], probs: Probs, voc: Vocabulary) -> float:
        return plan(cands, voc, _key(probs), OBJECTS, self.risk)[0]

    def choose(self, loop: Interaction, expr: Expr, cands: list[ObjectDesc], confident_only: bool) -> Choice:
        """Pick when confident (not ``confident_only``: always pick), else ask one question (the fewest expected
        follow-ups) and look again."""
        probs = loop.preferences or {c: loop.profile.posterior(c) for c in loop.voc.class_names}
        while True:
            if len(set(cands)) == 1:
                return cands[0], None, expr
            if not confident_only or self.confident(cands, probs):
                target, p = self.pick(cands, probs)
                return target, pick_reason(target, cands, loop.profile, probs, p, loop.prior_source, loop.voc), expr
            asked = loop.ask_one(expr, cands, self.question(cands, probs, loop.voc))
            if asked is None:
                return None, None, expr
            expr, cands = asked  # "either" leaves one candidate: the loop picks it as asked

    @classmethod
    def label(cls, risk: float | None, half_life: float) -> str:
        return f"{cls.name} {risk:g}" + (f", half-life {half_life:g}" if cls.forgets else "")


@dataclass(frozen=True)
class OracleRule(RiskRule):
    """The risk rule on the simulated user's true distribution: the fewest questions any rule can ask at that risk."""

    name = RuleName.ORACLE
    forgets = False
    for_people = False

    def preferences(self, profile: Profile, prior: Prior | None, half_life: float, truth: Probs) -> Probs | None:
        return truth


def pick_reason(
    picked: ObjectDesc,
    cands: list[ObjectDesc],
    profile: Profile,
    probs: dict[str, dict[str, float]],
    p: float,
    prior_source: str,
    voc: Vocabulary,
) -> str:
    """Why the risk rule picked ``picked``, in words that claim no more than the profile shows: "you usually
    choose red: 7 of 9 times" only with at least 3 counted choices and a posterior of 0.5 or more; else "you chose
    red last time", "most people here choose red", or "a guess"."""
    parts = []
    for cls in differing_classes(cands, voc):
        value = picked.value(cls)
        n, f = profile.total(cls), profile.counts[cls][value]
        last = next((e.values[cls] for e in reversed(profile.events) if cls in e.values), None)
        if n >= 3 and probs[cls][value] >= 0.5 and f > n / 2:
            parts.append(f"you usually choose {value}: {f} of {n} times")
        elif last == value:
            parts.append(f"you chose {value} last time")
        elif prior_source == "population" and probs[cls][value] == max(probs[cls][v] for v in options(cands, cls, voc)):
            parts.append(f"most people here choose {value}")
        else:
            parts.append(f"a guess at {value}")
    return f" ({'; '.join(parts)}; {p:.0%} sure)" if parts else f" ({p:.0%} sure)"


RULES: dict[RuleName, type[Rule]] = {r.name: r for r in (ThesisRule, RiskRule, OracleRule)}
"""Every rule by the name the options, profiles and reports use."""

PEOPLE_RULES = tuple(name for name, r in RULES.items() if r.for_people)
"""The rules ``say``, ``chat`` and profile settings offer."""


def rule_class(name: str) -> type[Rule]:
    """The class of the rule ``name`` (an unknown name is an InvalidInput naming the choices)."""
    try:
        return RULES[RuleName(name)]
    except ValueError:
        raise InvalidInput(f"unknown rule {name!r}: choose {', '.join(RULES)}") from None


def make_rule(name: str, risk: float = DEFAULT_RISK) -> Rule:
    """The rule ``name``, with ``risk`` where it takes one."""
    cls = rule_class(name)
    return cls(risk=check_risk(risk)) if cls.has_risk else cls()  # type: ignore[call-arg]


def _key(probs: Probs) -> tuple:
    return tuple((c, tuple(sorted(t.items()))) for c, t in sorted(probs.items()))
