"""Resolving ambiguity: which candidates the words fit, which attribute tells them apart, what to do about it.

Everything here works on candidate descriptors taken from the learned values' satisfiable goals; nothing reads
the environment's object list.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.expr import And, Not, Token
from robotask.core.profile import Profile
from robotask.core.questions import VALUES, differing_classes, options, plan  # noqa: F401 (re-exported)

if TYPE_CHECKING:
    from robotask.core.expr import Expr


def matches(expr: Expr, desc: ObjectDesc, voc: Vocabulary) -> bool:
    """Whether the object ``desc`` satisfies the Boolean expression ``expr`` (logic on the descriptor)."""
    if isinstance(expr, Token):
        return voc.satisfies(desc, expr.name)
    if isinstance(expr, Not):
        return not matches(expr.operand, desc, voc)
    results = (matches(o, desc, voc) for o in expr.operands)
    return all(results) if isinstance(expr, And) else any(results)


def truth_table(expr: Expr | None, voc: Vocabulary, anything: bool = False) -> tuple[bool, ...]:
    """Which goals of the world ``expr`` selects (``anything``: every goal, a request with no preference): two
    expressions mean the same when their tables are equal."""
    return tuple(anything or (expr is not None and matches(expr, g, voc)) for g in voc.goals)


def expected_questions(candidates: Sequence[ObjectDesc], voc: Vocabulary, profile: Profile) -> float:
    """The expected number of questions to single out one candidate when each question is about the best class,
    the answers following the profile's probabilities."""
    return plan(candidates, voc, _probs_key(profile), VALUES)[0]


def best_class(candidates: Sequence[ObjectDesc], voc: Vocabulary, profile: Profile) -> str:
    """The class to ask about first: the one with the fewest expected follow-up questions (ties: class order)."""
    return plan(candidates, voc, _probs_key(profile), VALUES)[1]


def _probs_key(profile: Profile) -> tuple:
    return tuple((c, tuple(sorted(profile.probabilities(c).items()))) for c in profile.voc.class_names)


def profile_choice(
    candidates: Sequence[ObjectDesc], voc: Vocabulary, profile: Profile, confident_only: bool
) -> tuple[dict[str, str], list[str]]:
    """Narrow the candidates with the profile, class by class (best class first).

    Returns (chosen value per class, classes the profile could not decide). With ``confident_only`` the threshold
    rule decides; otherwise the most probable candidate value is taken whenever it is strictly ahead (ties stay
    undecided)."""
    chosen: dict[str, str] = {}
    undecided: list[str] = []
    remaining = list(candidates)
    while len({*remaining}) > 1:
        classes = [c for c in differing_classes(remaining, voc) if c not in undecided]
        if not classes:
            break
        cls = (
            best_class(remaining, voc, profile)
            if set(classes) == set(differing_classes(remaining, voc))
            else classes[0]
        )
        if cls in undecided:
            cls = classes[0]
        values = options(remaining, cls, voc)
        if confident_only:
            value = profile.choose(cls, values)
        else:
            probs = profile.probabilities(cls)
            ranked = sorted(values, key=lambda v: -probs[v])
            value = ranked[0] if probs[ranked[0]] > probs[ranked[1]] else None
        if value is None:
            undecided.append(cls)
            continue
        chosen[cls] = value
        remaining = [d for d in remaining if d.get(cls) == value]
    return chosen, undecided
