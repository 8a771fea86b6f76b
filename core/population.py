"""A new user's prior from the other users of a store (empirical Bayes).

The prior of a class is ``alpha * p``: ``p`` the pooled proportions of everybody else's counts (with Jeffreys'
half count per value, so no value is impossible), ``alpha`` the strength that maximises the Dirichlet-multinomial
marginal likelihood of the other users' count vectors: a household whose members agree gets a strong prior, one
whose members differ a weak one. Only the pooled proportions and the one fitted strength leave this module.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from robotask.core.profile import JEFFREYS

if TYPE_CHECKING:
    import numpy as np

STRENGTHS = (0.5, 200.0, 64)
"""The strengths tried by the fit: 64 of them, spaced geometrically from 0.5 to 200."""


def _log_marginal(counts: np.ndarray, prior: np.ndarray) -> float:
    """log P(counts | Dirichlet(prior)) up to the multinomial coefficient (which does not depend on the prior)."""
    n, a = counts.sum(), prior.sum()
    return math.lgamma(a) - math.lgamma(n + a) + sum(math.lgamma(c + p) - math.lgamma(p) for c, p in zip(counts, prior))


def fit_prior(users: Sequence[dict[str, int]], values: Sequence[str] | None = None) -> dict[str, float] | None:
    """The pseudo-counts per value pooled from ``users`` (one count table each, for one class); None when fewer
    than two users have counted anything (the caller then uses the uniform prior).

    >>> prior = fit_prior([{"red": 9, "blue": 1}, {"red": 8, "blue": 2}, {"red": 10, "blue": 0}])
    >>> prior["red"] > 4 * prior["blue"]
    True
    """
    tables = [t for t in users if sum(t.values()) > 0]
    if len(tables) < 2:
        return None
    import numpy as np  # only when there is a household to pool: numpy is off the path of `say --help`

    strengths = np.geomspace(*STRENGTHS)
    names = list(values or tables[0])
    counts = np.array([[t.get(v, 0) for v in names] for t in tables], dtype=float)
    pooled = counts.sum(axis=0) + JEFFREYS
    p = pooled / pooled.sum()
    scores = [sum(_log_marginal(row, alpha * p) for row in counts) for alpha in strengths]
    alpha = float(strengths[int(np.argmax(scores))])
    return {v: float(alpha * x) for v, x in zip(names, p)}


def yielding(prior: dict[str, float] | None, pooled: int, own: int) -> dict[str, float] | None:
    """The household prior as it weighs against one user's own ``own`` choices: never more pseudo-counts than the
    ``pooled`` choices behind it (a fitted strength may reach 200 from a handful of data), divided by ``1 + own``,
    so that it decides a new user's first picks and yields to the user's own history as soon as there is one.
    With ``own`` choices the prior weighs at most ``pooled / (1 + own)`` choices: after 11 choices of one's own
    against 6 pooled, half a choice, so the user's own ranking stands.

    >>> yielding({"red": 150.0, "blue": 50.0}, pooled=6, own=0)
    {'red': 4.5, 'blue': 1.5}
    >>> yielding({"red": 150.0, "blue": 50.0}, pooled=6, own=11)
    {'red': 0.375, 'blue': 0.125}
    """
    if prior is None:
        return None
    strength = sum(prior.values())
    scale = min(1.0, pooled / strength if strength > 0 else 0.0) / (1 + own)
    return {v: a * scale for v, a in prior.items()}
