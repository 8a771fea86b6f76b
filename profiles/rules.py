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

from robotask.core.attributes import ObjectDesc, Vocabulary
from robotask.core.errors import InvalidInput
from robotask.core.questions import OBJECTS, Probs, object_probabilities, plan

__all__ = ["RULES", "DEFAULT_RISK", "DEFAULT_HALF_LIFE", "RiskRule", "check_risk", "check_half_life",
           "object_probabilities"]

RULES = ("thesis", "risk")
DEFAULT_RISK = 0.05
DEFAULT_HALF_LIFE = 30.0
"""Interactions after which a choice counts half (chosen by the drift experiment, see the README)."""


def check_risk(risk: float) -> float:
    if not isinstance(risk, (int, float)) or isinstance(risk, bool) or not math.isfinite(risk) or not 0 < risk < 1:
        raise InvalidInput(f"the risk must be a number strictly between 0 and 1, not {risk!r}")
    return float(risk)


def check_half_life(half_life: float) -> float:
    if not isinstance(half_life, (int, float)) or isinstance(half_life, bool) or not math.isfinite(half_life) or half_life < 0:
        raise InvalidInput(f"the half-life must be a number of interactions >= 0 (0: never forget), not {half_life!r}")
    return float(half_life)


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
        return plan(cands, voc, _key(probs), OBJECTS, self.risk)[1]

    def expected_questions(self, cands: Sequence[ObjectDesc], probs: Probs, voc: Vocabulary) -> float:
        return plan(cands, voc, _key(probs), OBJECTS, self.risk)[0]


def _key(probs: Probs) -> tuple:
    return tuple((c, tuple(sorted(t.items()))) for c, t in sorted(probs.items()))
