"""The language package keeps its word lists in one place: every list of words is defined in
``core/language/vocabulary.py``, and the lists other modules use are built from it."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from robotask.core.attributes import vocabulary as world_vocabulary
from robotask.core.kinds import WordKind
from robotask.core.language import reader, task, vocabulary

LANGUAGE = Path(__file__).resolve().parents[1] / "core" / "language"
WORD = re.compile(r"[a-z]+")


def _word_lists(path: Path) -> dict[str, set[str]]:
    """The module-level tuples, lists and sets (and dicts of them) written out as words in ``path``, by name."""
    found: dict[str, set[str]] = {}
    for node in ast.parse(path.read_text()).body:
        targets = (
            node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
        )
        value = getattr(node, "value", None)
        for target in targets:
            if isinstance(target, ast.Name) and value is not None:
                words = _words_in(value)
                if len(words) >= 2:
                    found[target.id] = words
    return found


def _words_in(value: ast.expr) -> set[str]:
    if isinstance(value, ast.Dict):
        return set().union(*(_words_in(v) for v in value.values if v is not None)) if value.values else set()
    if isinstance(value, (ast.Tuple, ast.List, ast.Set)):
        items = [e.value for e in value.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]
        if items and len(items) == len(value.elts) and all(WORD.fullmatch(i) for i in items):
            return set(items)
    return set()


def test_no_word_form_is_listed_in_two_language_modules():
    where: dict[str, set[str]] = {}
    for path in sorted(LANGUAGE.glob("*.py")):
        for words in _word_lists(path).values():
            for w in words:
                where.setdefault(w, set()).add(path.name)
    twice = {w: sorted(m) for w, m in where.items() if len(m) > 1}
    assert twice == {}


def test_word_lists_live_in_the_vocabulary_module():
    elsewhere = {
        path.name: sorted(_word_lists(path))
        for path in sorted(LANGUAGE.glob("*.py"))
        if path.name != "vocabulary.py" and _word_lists(path)
    }
    assert elsewhere == {}


def test_the_verbs_are_listed_once_and_the_other_lists_built_from_them():
    lists = _word_lists(LANGUAGE / "vocabulary.py")
    verb_lists = [lists[name] for name in ("FETCH_VERBS", "GOING_VERBS", "PLACING_VERBS", "OTHER_VERBS")]
    for i, a in enumerate(verb_lists):
        for b in verb_lists[i + 1 :]:
            assert not a & b
    assert "FETCH" not in lists and "VERBS" not in lists and "TASK_VERBS" not in lists  # built, not written out
    assert set(vocabulary.FETCH_VERBS) | set(vocabulary.FETCH_VERBS_OF_TASKS) <= vocabulary.FETCH
    assert set(vocabulary.PLACING_VERBS) <= vocabulary.VERBS
    assert task.TASK_VERBS == (*vocabulary.GOING_VERBS, *vocabulary.PLACING_VERBS)


def test_a_word_kind_is_an_enum():
    r = reader.Reader(world_vocabulary("two"), set(), set())
    assert r.classify("red").kind is WordKind.ATTRIBUTE
    assert r.classify("ball").kind is WordKind.ATTRIBUTE
    assert r.classify("one").kind is WordKind.HEAD
    assert r.classify("not").kind is WordKind.NOT
    assert r.classify(",").kind is WordKind.SEPARATOR
    assert r.classify("zzqx").kind is WordKind.UNKNOWN
