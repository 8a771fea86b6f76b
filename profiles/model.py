"""A user's preferences: attribute frequency counts per class, P(x) = f(x)/N, and the ask-or-choose rule."""

from __future__ import annotations

from dataclasses import dataclass, field

from robotask.core.attributes import ObjectDesc, Vocabulary


@dataclass
class Profile:
    """Counts f(x) of every attribute value per class, for one user in one world."""

    voc: Vocabulary
    counts: dict[str, dict[str, int]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for cls in self.voc.classes:
            have = self.counts.setdefault(cls.name, {})
            for value in cls.values:
                have.setdefault(value, 0)

    def total(self, cls: str) -> int:
        """N: the interactions counted in class ``cls``."""
        return sum(self.counts[cls].values())

    def probabilities(self, cls: str) -> dict[str, float]:
        """P(x) = f(x)/N; uniform before any interaction."""
        n = self.total(cls)
        values = self.voc.attribute_class(cls).values
        if n == 0:
            return {v: 1.0 / len(values) for v in values}
        return {v: self.counts[cls][v] / n for v in values}

    def threshold(self, cls: str) -> float:
        """The smallest gap between the class's learned probabilities (thesis §4.2.2).

        >>> from robotask.core.attributes import TWO
        >>> p = Profile(TWO)
        >>> p.counts["type"].update(box=67, ball=28, key=5)
        >>> round(p.threshold("type"), 2)
        0.23
        """
        probs = sorted(self.probabilities(cls).values(), reverse=True)
        gaps = [a - b for a, b in zip(probs, probs[1:])]
        return min(gaps) if gaps else 0.0

    def choose(self, cls: str, candidates: list[str]) -> str | None:
        """The candidate value to take without asking, or None to ask.

        Choose the most probable candidate when its lead over the next candidate is positive and at least the
        threshold; ask when the candidates are equally probable or the lead is below the threshold."""
        if len(candidates) < 2:
            return candidates[0] if candidates else None
        probs = self.probabilities(cls)
        ranked = sorted(candidates, key=lambda v: -probs[v])
        lead = probs[ranked[0]] - probs[ranked[1]]
        if lead > 0 and lead >= self.threshold(cls) - 1e-12:
            return ranked[0]
        return None

    def record(self, desc: ObjectDesc) -> None:
        """Count the attributes of the object the user got once more."""
        for cls in self.voc.class_names:
            value = desc.get(cls)
            if value is not None:
                self.counts[cls][value] += 1

    def error(self, true: dict[str, dict[str, float]]) -> float:
        """Mean absolute error between the learned probabilities and a true distribution (per class, per value)."""
        learned = {c: self.probabilities(c) for c in true}
        diffs = [abs(learned[c][v] - p) for c, dist in true.items() for v, p in dist.items()]
        return sum(diffs) / max(1, len(diffs))
