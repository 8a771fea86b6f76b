"""The one planner of questions: the expected number of questions to single out the wanted candidate, and the
attribute class to ask about first.

Each question is about a class in which the candidates differ; each answer keeps the candidates of one value. Two
things vary with the rule that uses it (:mod:`robotask.core.resolve` for the thesis, :mod:`robotask.core.rules`
for the risk rule): how likely each answer is (``VALUES``: the profile's value probabilities among the values in
view, as the thesis plans; ``OBJECTS``: the probability mass of the candidates each answer keeps), and when asking
stops (one candidate left, or, with a ``risk``, once a pick is wanted with probability at least ``1 - risk``).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

from robotask.core.attributes import ObjectDesc, Vocabulary

VALUES, OBJECTS = "values", "objects"
Probs = dict[str, dict[str, float]]


def differing_classes(candidates: Sequence[ObjectDesc], voc: Vocabulary) -> list[str]:
    """The attribute classes in which the candidates differ, in the world's class order."""
    return [c for c in voc.class_names if len({d.get(c) for d in candidates}) > 1]


def options(candidates: Sequence[ObjectDesc], cls: str, voc: Vocabulary) -> list[str]:
    """The values of class ``cls`` among the candidates, in the vocabulary's order."""
    present = {d.get(cls) for d in candidates}
    return [v for v in voc.attribute_class(cls).values if v in present]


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


def plan(
    cands: Sequence[ObjectDesc], voc: Vocabulary, key: tuple, weighting: str, risk: float | None = None
) -> tuple[float, str]:
    """(expected questions, the class to ask first; "" when none is needed) for the distinct ``cands``. ``key``:
    the probabilities as a hashable tuple of (class, ((value, p), ...)), in the order they multiply."""
    return _plan(tuple(sorted(set(cands))), voc, key, weighting, risk)


@lru_cache(maxsize=8192)
def _plan(
    cands: tuple[ObjectDesc, ...], voc: Vocabulary, key: tuple, weighting: str, risk: float | None
) -> tuple[float, str]:
    if len(cands) <= 1:
        return 0.0, ""
    probs = {c: dict(t) for c, t in key}
    p = object_probabilities(cands, probs) if (risk is not None or weighting == OBJECTS) else {}
    if risk is not None and max(p.values()) >= 1 - risk - 1e-12:
        return 0.0, ""
    best: tuple[float, str] | None = None
    for cls in differing_classes(cands, voc):
        if weighting == VALUES:
            values = options(cands, cls, voc)
            weights = [probs[cls][v] for v in values]
            total = sum(weights)
            weights = [w / total for w in weights] if total > 0 else [1 / len(values)] * len(values)
            cost = 1.0 + sum(
                w * _plan(tuple(d for d in cands if d.get(cls) == v), voc, key, weighting, risk)[0]
                for v, w in zip(values, weights)
            )
        else:
            groups: dict[str, list[ObjectDesc]] = {}
            for d in cands:
                groups.setdefault(d.value(cls), []).append(d)
            cost = 1.0 + sum(
                sum(p[d] for d in g) * _plan(tuple(g), voc, key, weighting, risk)[0] for g in groups.values()
            )
        if best is None or cost < best[0] - 1e-12:
            best = (cost, cls)
    assert best is not None
    return best
