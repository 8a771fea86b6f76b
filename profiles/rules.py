"""When to pick from the profile and when to ask: the thesis' threshold rule, and a risk rule on the posterior.

The risk rule picks without asking only when the probability that the pick is the object the user wants is at
least ``1 - risk``; otherwise it asks the question with the fewest expected follow-ups, counting that after each
answer the rule may pick. Per-class value probabilities multiply into object probabilities (the classes are
independent in the profile), normalised over the candidates in view.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.errors import InvalidInput

RULES = ("thesis", "risk")
DEFAULT_RISK = 0.05
DEFAULT_HALF_LIFE = 30.0
"""Interactions after which a choice counts half (chosen by the drift experiment, see the README)."""

Probs = dict[str, dict[str, float]]


def check_risk(risk: float) -> float:
    if not isinstance(risk, (int, float)) or isinstance(risk, bool) or not math.isfinite(risk) or not 0 < risk < 1:
        raise InvalidInput(f"the risk must be a number strictly between 0 and 1, not {risk!r}")
    return float(risk)


def check_half_life(half_life: float) -> float:
    if not isinstance(half_life, (int, float)) or isinstance(half_life, bool) or not math.isfinite(half_life) or half_life < 0:
        raise InvalidInput(f"the half-life must be a number of interactions >= 0 (0: never forget), not {half_life!r}")
    return float(half_life)


def object_probabilities(cands: Sequence[ObjectDesc], probs: Probs) -> dict[ObjectDesc, float]:
    """P(o | the candidates) for each distinct candidate: the product of its values' probabilities, normalised."""
    unique = list(dict.fromkeys(cands))
    weights = []
    for o in unique:
        w = 1.0
        for cls, table in probs.items():
            value = o.get(cls)
            if value is not None:
                w *= table[value]
        weights.append(w)
    total = sum(weights)
    if total <= 0:
        return {o: 1.0 / len(unique) for o in unique}
    return {o: w / total for o, w in zip(unique, weights)}


@dataclass(frozen=True)
class RiskRule:
    """Pick without asking when P(pick is wanted) >= 1 - risk."""

    risk: float = DEFAULT_RISK

    def pick(self, cands: Sequence[ObjectDesc], probs: Probs) -> tuple[ObjectDesc, float]:
        """The most probable candidate and its probability (ties: the first, i.e. the nearest by value)."""
        p = object_probabilities(cands, probs)
        best = max(p, key=lambda o: p[o])  # max keeps the first of equals
        return best, p[best]

    def confident(self, cands: Sequence[ObjectDesc], probs: Probs) -> bool:
        return len(set(cands)) == 1 or self.pick(cands, probs)[1] >= 1 - self.risk - 1e-12

    def question(self, cands: Sequence[ObjectDesc], probs: Probs, voc: Vocabulary) -> str:
        """The class to ask about: the fewest expected questions until the rule picks or one candidate is left."""
        return _plan(tuple(sorted(set(cands))), voc, _key(probs), self.risk)[1]

    def expected_questions(self, cands: Sequence[ObjectDesc], probs: Probs, voc: Vocabulary) -> float:
        return _plan(tuple(sorted(set(cands))), voc, _key(probs), self.risk)[0]


def _key(probs: Probs) -> tuple:
    return tuple((c, tuple(sorted(t.items()))) for c, t in sorted(probs.items()))


@lru_cache(maxsize=8192)
def _plan(cands: tuple[ObjectDesc, ...], voc: Vocabulary, key: tuple, risk: float) -> tuple[float, str]:
    probs = {c: dict(t) for c, t in key}
    p = object_probabilities(cands, probs)
    if len(cands) <= 1 or max(p.values()) >= 1 - risk - 1e-12:
        return 0.0, ""
    best: tuple[float, str] | None = None
    for cls in [c for c in voc.class_names if len({d.get(c) for d in cands}) > 1]:
        groups: dict[str, list[ObjectDesc]] = {}
        for d in cands:
            groups.setdefault(d.get(cls), []).append(d)
        cost = 1.0 + sum(sum(p[d] for d in g) * _plan(tuple(g), voc, key, risk)[0] for g in groups.values())
        if best is None or cost < best[0] - 1e-12:
            best = (cost, cls)
    assert best is not None
    return best
