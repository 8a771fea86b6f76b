"""The frozen outside test set (``tests/data/outside_requests.tsv``) and how a translation is judged on it: by
meaning (the objects of the world an expression selects), never by its string."""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from robotask.core.attributes import vocabulary
from robotask.core.expr import parse
from robotask.core.resolve import truth_table

if TYPE_CHECKING:
    from robotask.core.expr import Expr
    from robotask.core.language.model import Translation

OUTSIDE_SET = Path(__file__).resolve().parents[2] / "tests" / "data" / "outside_requests.tsv"
VERDICTS = ("right", "confirmed", "refused", "confidently wrong", "silently dropped", "asked back wrong")
"""right: acted on the meaning (at once); confirmed: the meaning read back and confirmed; refused: an answerable
request rejected; confidently wrong: acted at once on another meaning; silently dropped: acted on a request that
needed a relation, history, two objects or another verb; asked back wrong: another meaning read back for confirmation
(the user says no: not acted on)."""


@dataclass(frozen=True)
class Line:
    world: str
    category: str
    text: str
    meaning: str  # an expression, ANY, or !kind
    batch: int | None = 1  # the blind batch it was written in (a "# Batch N" heading); None: added after the code


BATCH_HEADING = re.compile(r"#\s*Batch\s+(\d+)\b", re.IGNORECASE)


def load(path: Path = OUTSIDE_SET) -> list[Line]:
    """The lines of the set; a later line with the same world and text supersedes an earlier one (lines are never
    edited: a request whose expected meaning changed because robotask learnt to do it is written again below).
    A "# Batch N" heading starts a blind batch; a "# ---" heading starts lines written after the code they check."""
    out: dict[tuple[str, str], Line] = {}
    batch: int | None = 1
    for raw in path.read_text(encoding="utf-8").splitlines():
        if raw.startswith("#"):
            heading = BATCH_HEADING.match(raw)
            if heading:
                batch = int(heading.group(1))
            elif raw.startswith("# ---"):
                batch = None
            continue
        if not raw.strip():
            continue
        world, category, text, meaning = raw.split("\t")
        out.pop((world, text), None)
        out[(world, text)] = Line(world, category, text, meaning.strip(), batch)
    return list(out.values())


def task_of(meaning: str) -> tuple[str, str, str | None, str | None]:
    """A meaning as (verb, expression, place, anchor): ``go to: E``, ``put: E next to: F``, ``drop``, ``E @ place``
    (``@ on your left``, ``@ the nearest``, ``@ at the top``, ``@ next to: F``, ...), or a bare expression (pick up,
    no place)."""
    verb, rest, anchor = "pick up", meaning, None
    if meaning == "drop":
        return "drop", "", None, None
    for prefix, name in (("go to:", "go to"), ("put:", "put next to")):
        if meaning.startswith(prefix):
            verb, rest = name, meaning[len(prefix) :].strip()
    if verb == "put next to":
        rest, anchor = (part.strip() for part in rest.split("next to:"))
    expr, _, where = rest.partition("@")
    place = where.strip() or None
    if place is not None and place.startswith("next to:"):  # a place next to another object: "E @ next to: F"
        place, anchor = "next to", place.removeprefix("next to:").strip()
    return verb, expr.strip(), place, anchor


def truth(world: str, expr: Expr | None = None, anything: bool = False) -> tuple[bool, ...]:
    """The truth table of ``expr`` over every object of ``world`` (:func:`robotask.core.resolve.truth_table`)."""
    return truth_table(expr, vocabulary(world), anything)


def verdict(line: Line, tr: Translation) -> str:
    """How the translation ``tr`` of ``line`` fares (one of :data:`VERDICTS`)."""
    acted = tr.ok and (tr.expression is not None or tr.no_preference or getattr(tr, "task", None) is not None)
    if line.meaning.startswith("!"):
        if not acted or tr.confirm:
            return "right"
        return (
            "silently dropped"
            if line.meaning[1:] in ("relation", "history", "two_objects", "verb")
            else "confidently wrong"
        )
    verb, meaning, place, anchor = task_of(line.meaning)
    task = getattr(tr, "task", None)
    got_task = (
        ("pick up", None) if task is None else (task.verb.value, None if task.place is None else task.place.value)
    )
    if verb == "drop":
        if got_task[0] == "drop":
            return "confirmed" if tr.confirm else "right"
        return "refused" if not tr.ok else ("asked back wrong" if tr.confirm else "confidently wrong")
    if not acted:
        return "refused"
    want = truth(line.world, anything=True) if meaning == "ANY" else truth(line.world, parse(meaning))
    got = truth(line.world, tr.expression, tr.no_preference)
    same_anchor = anchor is None or (
        getattr(tr, "anchor", None) is not None and truth(line.world, tr.anchor) == truth(line.world, parse(anchor))
    )
    if got == want and got_task == (verb, place) and same_anchor:
        return "confirmed" if tr.confirm else "right"
    return "asked back wrong" if tr.confirm else "confidently wrong"


def judge(translators: dict, lines: list[Line] | None = None) -> tuple[list[tuple[Line, object, str]], dict]:
    """Translate every line with the translator of its world; returns (line, translation, verdict) and the counts
    per category and verdict."""
    lines = lines if lines is not None else load()
    results = []
    for world in sorted({line.world for line in lines}):
        mine = [line for line in lines if line.world == world]
        for line, tr in zip(mine, translators[world].translate_many([line.text for line in mine])):
            results.append((line, tr, verdict(line, tr)))
    counts: dict = {}
    for line, _, v in results:
        counts.setdefault(line.category, Counter())[v] += 1
    return results, counts
