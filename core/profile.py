"""A user's preferences: attribute frequency counts per class, the thesis' P(x) = f(x)/N and threshold rule, and
a Dirichlet-multinomial posterior with forgetting.

Counts are the stored truth. Every counted interaction is also an event with a sequence number, so that counts can
be forgotten with a half-life measured in interactions: an event ``k`` interactions old weighs ``0.5 ** (k / h)``.
The weights depend only on the stored sequence numbers, never on when the profile is read.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from robotask.core.attributes import ObjectDesc, Vocabulary

JEFFREYS = 0.5
"""Pseudo-count per value of the uniform prior (Jeffreys' prior of a multinomial)."""

MAX_EVENTS = 5000
"""Events kept per world; older ones are folded into the legacy counts (at most 0.5 ** (5000 / h) of their weight)."""


@dataclass
class Event:
    """One counted interaction: its sequence number and the value shown per class (classes left open are absent)."""

    seq: int
    values: dict[str, str]


@dataclass
class Profile:
    """Counts f(x) of every attribute value per class, for one user in one world, and the events behind them.

    ``legacy`` holds counts without events (a profile from before events were kept, or events folded away), all
    dated at ``legacy_seq``."""

    voc: Vocabulary
    counts: dict[str, dict[str, int]] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    seq: int = 0
    legacy_seq: int = 0

    def __post_init__(self) -> None:
        for cls in self.voc.classes:
            have = self.counts.setdefault(cls.name, {})
            for value in cls.values:
                have.setdefault(value, 0)

    # --- the thesis' estimate -------------------------------------------------------------------------------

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
        """The candidate value to take without asking, or None to ask (the thesis' rule).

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

    # --- recording ------------------------------------------------------------------------------------------

    def record(self, desc: ObjectDesc, classes: list[str] | tuple[str, ...] | None = None) -> None:
        """Count the attributes of ``desc`` once more: those of ``classes`` (default: every class it has) as one
        event with the next sequence number."""
        shown = {}
        for cls in self.voc.class_names if classes is None else classes:
            value = desc.get(cls)
            if value is not None:
                self.counts[cls][value] += 1
                shown[cls] = value
        if not shown:
            return
        self.seq += 1
        self.events.append(Event(self.seq, shown))
        if len(self.events) > MAX_EVENTS:
            folded = self.events[: len(self.events) - MAX_EVENTS]
            self.events = self.events[len(folded) :]
            self.legacy_seq = folded[-1].seq  # the folded events count as of the newest of them

    def legacy(self, cls: str) -> dict[str, int]:
        """Counts of ``cls`` that no kept event explains."""
        out = dict(self.counts[cls])
        for e in self.events:
            if cls in e.values:
                out[e.values[cls]] -= 1
        return out

    # --- the posterior ------------------------------------------------------------------------------------

    def effective_counts(self, cls: str, half_life: float = 0.0) -> dict[str, float]:
        """The counts of ``cls`` with each interaction weighted ``0.5 ** (age / half_life)`` (``half_life`` 0:
        never forget, the plain counts). The age is in interactions, from the stored sequence numbers."""
        if half_life <= 0:
            return {v: float(n) for v, n in self.counts[cls].items()}
        decay = 0.5 ** (1.0 / half_life)
        out = {v: n * decay ** (self.seq - self.legacy_seq) for v, n in self.legacy(cls).items()}
        for e in self.events:
            if cls in e.values:
                out[e.values[cls]] += decay ** (self.seq - e.seq)
        return out

    def posterior(self, cls: str, prior: dict[str, float] | None = None, half_life: float = 0.0) -> dict[str, float]:
        """The Dirichlet-multinomial posterior predictive P(x) = (f(x) + a(x)) / (N + sum a), ``prior`` giving the
        pseudo-counts a(x) (default: Jeffreys', 0.5 each) and f the effective counts.

        >>> from robotask.core.attributes import TWO
        >>> p = Profile(TWO)
        >>> p.counts["type"].update(box=3)
        >>> round(p.posterior("type")["box"], 4)  # (3 + 0.5) / (3 + 1.5)
        0.7778
        """
        values = self.voc.attribute_class(cls).values
        a = prior or {v: JEFFREYS for v in values}
        f = self.effective_counts(cls, half_life)
        total = sum(f[v] + a[v] for v in values)
        return {v: (f[v] + a[v]) / total for v in values}

    def error(self, true: dict[str, dict[str, float]]) -> float:
        """Mean absolute error between the learned probabilities and a true distribution (per class, per value)."""
        learned = {c: self.probabilities(c) for c in true}
        diffs = [abs(learned[c][v] - p) for c, dist in true.items() for v, p in dist.items()]
        return sum(diffs) / max(1, len(diffs))
