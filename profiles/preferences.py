"""What a person's interaction asks of the profile: the rule, its risk and half-life, and the probabilities it uses.

Precedence of a setting: the command-line option, else the user's own ``[settings]`` in the profile, else the
default. The risk rule's probabilities are the posterior of each class, its prior pooled from the other users of
the store (empirical Bayes, :func:`robotask.core.population.fit_prior`) unless that is turned off or there is
nobody else, in which case it is Jeffreys' uniform prior.
"""

from __future__ import annotations

from dataclasses import dataclass

from robotask.core.errors import InvalidInput
from robotask.core.population import fit_prior, yielding
from robotask.core.profile import Profile
from robotask.core.rules import (
    DEFAULT_HALF_LIFE,
    DEFAULT_RISK,
    PEOPLE_RULES,
    Rule,
    RuleName,
    check_half_life,
    check_risk,
    make_rule,
    rule_class,
)


@dataclass(frozen=True)
class AskSettings:
    rule: RuleName = RuleName.RISK
    """One of :data:`robotask.core.rules.PEOPLE_RULES`: 'risk' (pick only when P(pick is wanted) >= 1 - risk) or
    'thesis' (the thesis' threshold rule on f/N)."""
    risk: float = DEFAULT_RISK
    half_life: float = DEFAULT_HALF_LIFE
    """In interactions; 0 never forgets."""
    population_prior: bool = True

    @property
    def ask_rule(self) -> Rule:
        """The rule itself, with its risk."""
        return make_rule(self.rule, self.risk)


def resolve_settings(
    own: dict, rule: str | None, risk: float | None, half_life: float | None, population_prior: bool = True
) -> AskSettings:
    """The settings of one interaction: options first, then the user's own, then the defaults."""
    rule = rule or RuleName.RISK
    if rule not in PEOPLE_RULES:
        raise InvalidInput(f"unknown rule {rule!r}: choose {' or '.join(PEOPLE_RULES)}")
    risk = check_risk(risk if risk is not None else own.get("risk", DEFAULT_RISK))
    half_life = check_half_life(half_life if half_life is not None else own.get("half_life", DEFAULT_HALF_LIFE))
    if not rule_class(rule).forgets:
        half_life = 0.0  # the thesis never forgets
    return AskSettings(RuleName(rule), risk, half_life, population_prior)


@dataclass
class Beliefs:
    """The value probabilities per class the risk rule acts on, and where the prior came from."""

    probs: dict[str, dict[str, float]]
    prior: dict[str, dict[str, float] | None]
    source: str
    """'population' when any class's prior was pooled from other users, else 'uniform'."""


def beliefs(profile: Profile, settings: AskSettings, others: dict[str, list[dict[str, int]]] | None) -> Beliefs:
    """The posterior of every class of ``profile`` under ``settings``, ``others`` the other users' count tables per
    class (None or empty: the uniform prior)."""
    prior: dict[str, dict[str, float] | None] = {}
    for cls in profile.voc.class_names:
        tables = (others or {}).get(cls, []) if settings.population_prior else []
        fitted = fit_prior(tables, profile.voc.attribute_class(cls).values) if tables else None
        prior[cls] = yielding(fitted, sum(sum(t.values()) for t in tables), profile.total(cls))
    probs = {c: profile.posterior(c, prior[c], settings.half_life) for c in profile.voc.class_names}
    return Beliefs(probs, prior, "population" if any(p is not None for p in prior.values()) else "uniform")


@dataclass
class ClassPlan:
    """What the risk rule will do next time a choice in one class is open."""

    cls: str
    favourite: str
    runner_up: str
    confidence: float
    """P(favourite | favourite or runner-up): the closest choice the favourite can face."""
    picks: bool
    """Whether it picks the favourite without asking even against the runner-up."""


def class_plans(probs: dict[str, dict[str, float]], risk: float) -> list[ClassPlan]:
    """Per class: the favourite, its closest rival and whether the risk rule would pick it without asking."""
    plans = []
    for cls, table in probs.items():
        ranked = sorted(table, key=lambda v: -table[v])
        if len(ranked) < 2:
            continue
        a, b = table[ranked[0]], table[ranked[1]]
        confidence = a / (a + b) if a + b > 0 else 0.5
        plans.append(ClassPlan(cls, ranked[0], ranked[1], confidence, confidence >= 1 - risk - 1e-12))
    return plans
