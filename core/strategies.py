"""The strategies that resolve ambiguity, as objects: adding one is a class here and an entry in STRATEGIES.

A strategy says whether to ask before any pick, whether to ask after a rejected pick, and how to choose among the
candidates without asking (None: ask). The interaction loop does the asking and the acting.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from robotask.core.attributes import ObjectDesc
from robotask.core.errors import InvalidInput
from robotask.core.expr import Expr

if TYPE_CHECKING:
    from robotask.core.loop.interaction import Interaction

Choice = tuple[ObjectDesc | None, str | None, Expr]
"""(target, the reason said with a pick the words left open, the expression acted on). The reason is None where
the words or the user's answers single the target out (nothing to say or confirm); target None: no usable answer
(status set)."""


class Strategy:
    """Ask first, whatever the candidates (the base of every strategy)."""

    name = ""
    help = ""
    asks_first = False
    """Ask before the first pick."""
    asks_after_rejection = False
    """After a rejected pick, ask instead of choosing again."""
    uses_profile = False
    """Chooses by the user's profile (evaluation then runs the thesis' uncounted initialisation episodes)."""

    def choose(self, loop: Interaction, expr: Expr, cands: list[ObjectDesc]) -> Choice | None:
        """Choose among two or more candidates without asking; None: ask."""
        return None


class Ask(Strategy):
    name, help = "q", "ask upfront (clarifying questions)"
    asks_first = asks_after_rejection = True


class RandomPick(Strategy):
    name, help = "r", "pick a candidate at random; after a wrong pickup drop it and try another"

    def choose(self, loop: Interaction, expr: Expr, cands: list[ObjectDesc]) -> Choice | None:
        return loop.rng.choice(cands), " (chosen at random)", expr


class RandomThenAsk(RandomPick):
    name, help = "r+q", "random first; after a wrong pickup drop it and ask"
    asks_after_rejection = True


class ProfilePick(Strategy):
    name, help = "up", "the user's profile only"
    uses_profile = True
    confident_only = False
    """Pick only when the profile's rule is confident (else ask about what it could not decide)."""

    def choose(self, loop: Interaction, expr: Expr, cands: list[ObjectDesc]) -> Choice | None:
        return loop.profile_choice(expr, cands, self.confident_only)


class ProfileThenAsk(ProfilePick):
    name, help = "up+q", "the profile when it is confident, else ask; after a wrong pickup drop it and ask"
    asks_after_rejection = confident_only = True


STRATEGIES: dict[str, Strategy] = {
    s.name: s for s in (RandomPick(), RandomThenAsk(), Ask(), ProfilePick(), ProfileThenAsk())
}
"""Every strategy by the name the options and the thesis' tables use."""


def strategy(name: str) -> Strategy:
    try:
        return STRATEGIES[name]
    except KeyError:
        raise InvalidInput(f"unknown strategy {name!r}: choose one of {', '.join(STRATEGIES)}") from None


def learns_profile(name: str) -> bool:
    """Whether the strategy (or evaluation row) ``name`` chooses by a profile ('baseline' does not)."""
    return name in STRATEGIES and STRATEGIES[name].uses_profile
