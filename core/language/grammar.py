"""Which output symbols may follow a partial expression, so that constrained decoding only ends in expressions the
parser accepts. An operand (a token, NOT, '(') comes where one is due; an operator, ')' or the end after one. ANY
stands alone, and only where the text names no attribute value (an answer without preference). No base-task token
comes twice: the corpus never names an attribute twice, and a decoder that does contradicts or repeats itself.

>>> p = Prefix(room=12)
>>> sorted(p.allowed()), sorted(p.allowed(free=0))
(['(', 'NOT', 'token'], ['ANY'])
>>> p.push("token", 7); sorted(p.allowed())
['AND', 'EOS', 'OR']
>>> sorted(p.allowed(free=0))
['EOS']
"""

from __future__ import annotations

class Prefix:
    """The state of one partial expression of at most ``room`` symbols, the end of sequence included."""

    def __init__(self, room: int) -> None:
        self.room, self.depth, self.expecting, self.length, self.any = room, 0, True, 0, False
        self.used: set[int] = set()
        """The ids of the tokens already in the expression."""

    @staticmethod
    def _to_finish(depth: int, expecting: bool) -> int:
        """The fewest symbols that complete a prefix: an operand if one is due, the closing brackets, the end."""
        return int(expecting) + depth + 1

    def allowed(self, free: int = 1) -> set[str]:
        """The kinds of the symbols that may come next: 'token', 'NOT', '(', ')', 'AND', 'OR', 'ANY', 'EOS'.
        ``free``: how many tokens the expression may still use; with none left, nothing that needs an operand."""
        if self.any:
            return {"EOS"}
        if not free:
            if self.expecting:
                return {"ANY"} if self.length == 0 and not self.used else set()
            return {")"} if self.depth else {"EOS"}
        left = self.room - self.length - 1  # symbols left after the next one
        out = set()
        if self.expecting:
            if self._to_finish(self.depth, False) <= left:
                out.add("token")
            if self._to_finish(self.depth, True) <= left:
                out.add("NOT")
            if self._to_finish(self.depth + 1, True) <= left:
                out.add("(")
            return out
        if self.depth:
            out.add(")")
        else:
            out.add("EOS")
        if self._to_finish(self.depth, True) <= left:
            out.update(("AND", "OR"))
        return out

    def push(self, kind: str, symbol: int | None = None) -> None:
        """Record the next symbol: its kind (one :meth:`allowed` returned) and, for a token, its id."""
        self.length += 1
        if kind == "ANY":
            self.any = True
        elif kind == "(":
            self.depth += 1
        elif kind == ")":
            self.depth -= 1
        elif kind == "token":
            self.used.add(symbol)
            self.expecting = False
        elif kind in ("AND", "OR"):
            self.expecting = True
