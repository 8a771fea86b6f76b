"""Boolean task expressions over base-task tokens: AST, parser, canonical formatter, validation.

The language: base-task tokens (``pickup_red``), ``AND``, ``OR``, ``NOT`` and parentheses; NOT binds tightest,
then AND, then OR.

>>> str(parse("pickup_ball AND NOT pickup_red"))
'pickup_ball AND NOT pickup_red'
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from robotask.core.attributes import Vocabulary
from robotask.core.errors import InvalidInput

OPERATORS = ("AND", "OR", "NOT")
_LEXEME = re.compile(r"\(|\)|[^\s()]+")


class ExprError(InvalidInput):
    """A malformed expression; ``position`` is the character offset of the bad token."""

    def __init__(self, message: str, text: str, position: int) -> None:
        pointer = " " * position + "^"
        super().__init__(f"{message}\n  {text}\n  {pointer}")
        self.position = position


@dataclass(frozen=True)
class Token:
    name: str

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class Not:
    operand: Expr

    def __str__(self) -> str:
        inner = str(self.operand)
        return f"NOT {inner}" if isinstance(self.operand, (Token, Not)) else f"NOT ({inner})"


@dataclass(frozen=True)
class And:
    operands: tuple[Expr, ...]

    def __str__(self) -> str:
        return " AND ".join(f"({o})" if isinstance(o, Or) else str(o) for o in self.operands)


@dataclass(frozen=True)
class Or:
    operands: tuple[Expr, ...]

    def __str__(self) -> str:
        return " OR ".join(str(o) for o in self.operands)


Expr = Token | Not | And | Or


def tokens_of(expr: Expr) -> list[str]:
    """The base-task tokens of ``expr``, in order of appearance."""
    if isinstance(expr, Token):
        return [expr.name]
    if isinstance(expr, Not):
        return tokens_of(expr.operand)
    return [t for o in expr.operands for t in tokens_of(o)]


def conjoin(*exprs: Expr) -> Expr:
    """The conjunction of ``exprs`` (flattened)."""
    parts: list[Expr] = []
    for e in exprs:
        parts.extend(e.operands if isinstance(e, And) else (e,))
    return parts[0] if len(parts) == 1 else And(tuple(parts))


def parse(text: str) -> Expr:
    """Parse the token language; raise :class:`ExprError` pointing at the bad token."""
    lexemes = [(m.group(), m.start()) for m in _LEXEME.finditer(text)]
    pos = 0

    def peek() -> tuple[str, int] | None:
        return lexemes[pos] if pos < len(lexemes) else None

    def fail(message: str) -> ExprError:
        at = peek()
        return ExprError(message, text, at[1] if at else len(text))

    def take() -> str:
        nonlocal pos
        pos += 1
        return lexemes[pos - 1][0]

    def parse_or() -> Expr:
        parts = [parse_and()]
        while (p := peek()) and p[0] == "OR":
            take()
            parts.append(parse_and())
        return parts[0] if len(parts) == 1 else Or(tuple(parts))

    def parse_and() -> Expr:
        parts = [parse_not()]
        while (p := peek()) and p[0] == "AND":
            take()
            parts.append(parse_not())
        return parts[0] if len(parts) == 1 else And(tuple(parts))

    def parse_not() -> Expr:
        p = peek()
        if p and p[0] == "NOT":
            take()
            return Not(parse_not())
        return parse_atom()

    def parse_atom() -> Expr:
        p = peek()
        if p is None:
            raise fail("expected a base-task token or '(' but the expression ended")
        if p[0] == "(":
            take()
            inner = parse_or()
            if (q := peek()) is None or q[0] != ")":
                raise fail("expected ')'")
            take()
            return inner
        if p[0] in OPERATORS or p[0] == ")" or not re.fullmatch(r"[a-z][a-z0-9_]*", p[0]):
            raise fail(f"expected a base-task token, got {p[0]!r}")
        return Token(take())

    if not lexemes:
        raise ExprError("the expression is empty", text, 0)
    expr = parse_or()
    if peek() is not None:
        raise fail(f"unexpected {peek()[0]!r} after a complete expression")  # type: ignore[index]
    return expr


_CLASS_RANK = {"colour": 0, "material": 1, "type": 2}


def canonical(expr: Expr, voc: Vocabulary) -> Expr:
    """A stable normal form: nested AND/OR flattened, duplicates removed, operands sorted
    (colour, material, type; then by value order), double negation removed."""

    def key(e: Expr) -> tuple:
        if isinstance(e, Token):
            cls = voc.token_class.get(e.name)
            rank = _CLASS_RANK.get(cls, 3) if cls else 3
            order = voc.tokens.index(e.name) if e.name in voc.tokens else 0
            return (0, rank, order, e.name)
        if isinstance(e, Not):
            return (1, *key(e.operand)[1:])
        return (2, 9, 0, str(e))

    def norm(e: Expr) -> Expr:
        if isinstance(e, Token):
            return e
        if isinstance(e, Not):
            inner = norm(e.operand)
            return inner.operand if isinstance(inner, Not) else Not(inner)
        kind = type(e)
        flat: list[Expr] = []
        for o in (norm(o) for o in e.operands):
            flat.extend(o.operands if isinstance(o, kind) else (o,))
        unique = sorted(set(flat), key=key)
        return unique[0] if len(unique) == 1 else kind(tuple(unique))

    return norm(expr)


def factored(expr: Expr) -> Expr:
    """``expr`` with the conjuncts every operand of a disjunction shares taken out of it, as a request says it:
    ``(red AND key) OR (green AND key)`` -> ``key AND (red OR green)``. The same objects; the form the translator
    writes.

    >>> str(factored(parse("(pickup_red AND pickup_key) OR (pickup_green AND pickup_key)")))
    'pickup_key AND (pickup_red OR pickup_green)'
    """
    if isinstance(expr, Token):
        return expr
    if isinstance(expr, Not):
        return Not(factored(expr.operand))
    operands = tuple(factored(o) for o in expr.operands)
    if isinstance(expr, And):
        return And(operands)
    parts = [list(o.operands) if isinstance(o, And) else [o] for o in operands]
    common = [c for c in parts[0] if all(c in p for p in parts[1:])]
    rests = [[c for c in p if c not in common] for p in parts]
    if not common or not all(rests):
        return Or(operands)
    alternatives = tuple(r[0] if len(r) == 1 else And(tuple(r)) for r in rests)
    return And((*common, Or(alternatives)))


def validate(expr: Expr, voc: Vocabulary) -> None:
    """Raise ValueError naming every token that is not a base task of the world."""
    unknown = [t for t in tokens_of(expr) if t not in voc.token_class]
    if unknown:
        raise ValueError(f"not a base task of the {voc.world}-attribute world: {', '.join(dict.fromkeys(unknown))}")


def parse_valid(text: str, voc: Vocabulary) -> Expr:
    """Parse, validate against ``voc`` and return the canonical form."""
    expr = parse(text)
    validate(expr, voc)
    return canonical(expr, voc)
