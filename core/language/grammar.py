"""Which output symbols may follow a partial expression, so that constrained decoding only ends in expressions the
parser accepts and that account for what the text says.

- An operand (a token, NOT, '(') comes where one is due; an operator, ')' or the end after one.
- Base-task tokens: only those the text names (``tokens``), each at most once. ``groups`` are the words that must be
  accounted for: the expression ends only once it holds a token of every group (a word naming "red" is the group
  {pickup_red}; a typo such as "gren" names {pickup_green, pickup_grey}, one of which must appear).
- NOT and OR only where the text has a word for them (``operators``); AND always, since a plain noun phrase
  ("the red ball") is a conjunction.
- ANY stands alone, and only where the text names no attribute value (an answer without preference).
- Brackets only around an AND or OR, as the canonical form writes them, and so only where NOT or OR may appear:
  a conjunction of tokens needs none.

>>> p = Prefix(room=12, tokens=[7, 8], groups=[{7}], operators={"NOT"})
>>> sorted(p.kinds()), p.tokens()
(['(', 'NOT', 'token'], [7, 8])
>>> sorted(Prefix(room=12, tokens=[7, 8], groups=[{7}, {8}], operators=()).kinds())
['token']
>>> p.push("token", 8); sorted(p.kinds())
['AND']
>>> p.push("AND"); p.push("token", 7); sorted(p.kinds()), p.tokens()
(['EOS'], [])
>>> sorted(Prefix(room=12).kinds())
['ANY']
"""

from __future__ import annotations

from collections.abc import Collection, Iterable


class Prefix:
    """The state of one partial expression of at most ``room`` symbols, the end of sequence included."""

    def __init__(
        self,
        room: int,
        tokens: Iterable[int] = (),
        groups: Iterable[Collection[int]] = (),
        operators: Collection[str] = ("NOT", "OR"),
        brackets: bool = True,
    ) -> None:
        self.room, self.depth, self.expecting, self.length, self.any = room, 0, True, 0, False
        self.free = list(dict.fromkeys(tokens))
        """The ids of the tokens the expression may still use."""
        self.unmet = [frozenset(g) for g in groups]
        """The groups none of whose tokens the expression holds yet."""
        self.operators = set(operators) & {"NOT", "OR"}
        self.brackets = brackets
        """Brackets only around an AND or OR; without, a bracket may close after any operand."""
        self.open: list[bool] = []
        """Per open bracket, whether it holds an AND or OR yet (with ``brackets`` it may close only then)."""

    def _fits(self, kind: str, token: int | None = None) -> bool:
        """Whether the expression can still be completed within the room after the symbol ``kind`` (``token``).
        Each open bracket without an AND or OR still needs 'AND token'; each unmet group a token of its own."""
        expecting, depth = self.expecting, self.depth
        unflagged = sum(not f for f in self.open) if self.brackets else 0
        free, unmet = len(self.free), len(self.unmet)
        if kind == "token":
            expecting, free, unmet = False, free - 1, sum(token not in g for g in self.unmet)
        elif kind == "(":
            depth, unflagged = depth + 1, unflagged + self.brackets
        elif kind == ")":
            depth, unflagged = depth - 1, unflagged - (self.brackets and not self.open[-1])
        elif kind in ("AND", "OR"):
            expecting, unflagged = True, unflagged - (self.brackets and bool(self.open) and not self.open[-1])
        tokens = max(unmet, int(expecting) + unflagged)
        needed = int(expecting) + 2 * (tokens - int(expecting)) + depth + 1
        return free >= tokens and needed <= self.room - self.length - 1

    def tokens(self) -> list[int]:
        """The token ids that may come next (none unless :meth:`kinds` holds 'token')."""
        if not self.expecting or self.any:
            return []
        return [t for t in self.free if self._fits("token", t)]

    def kinds(self) -> set[str]:
        """The kinds of the symbols that may come next: 'token', 'NOT', '(', ')', 'AND', 'OR', 'ANY', 'EOS'."""
        if self.any:
            return {"EOS"}
        if self.expecting:
            if self.length == 0 and not self.free:
                return {"ANY"}
            out = {"token"} if any(self._fits("token", t) for t in self.free) else set()
            if "NOT" in self.operators and self._fits("NOT"):
                out.add("NOT")
            if (self.operators or not self.brackets) and self.free and self._fits("("):
                out.add("(")
            return out
        out = set()
        if self.depth:
            if (self.open[-1] or not self.brackets) and self._fits(")"):
                out.add(")")
        elif not self.unmet:
            out.add("EOS")
        for op in ("AND", "OR"):
            if (op == "AND" or op in self.operators) and self._fits(op):
                out.add(op)
        return out

    def push(self, kind: str, symbol: int | None = None) -> None:
        """Record the next symbol: its kind (one :meth:`kinds` returned) and, for a token, its id."""
        self.length += 1
        if kind == "ANY":
            self.any = True
        elif kind == "(":
            self.depth += 1
            self.open.append(False)
        elif kind == ")":
            self.depth -= 1
            self.open.pop()
        elif kind == "token":
            assert symbol is not None, "a token is pushed with its id"
            self.free.remove(symbol)
            self.unmet = [g for g in self.unmet if symbol not in g]
            self.expecting = False
        elif kind in ("AND", "OR"):
            self.expecting = True
            if self.open:
                self.open[-1] = True
