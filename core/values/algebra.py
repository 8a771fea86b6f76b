"""The Boolean algebra on extended values: composition, bounds, the greedy policy, satisfiable goals.

Value tensors are shaped ``[..., task, goal, action]`` for the base tasks and ``[..., goal, action]`` once
composed. Composition never retrains: AND = min, OR = max, NOT = Q_upper + Q_lower - Q, where the bounding
tasks are derived from the base tasks (every object has exactly one type, so the OR of the type tasks is the
task of all goals and their AND the task of none).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from robotask.core.attributes import Vocabulary
from robotask.core.expr import And, Expr, Not, Or, Token


def q_and(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.minimum(a, b)


def q_or(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.maximum(a, b)


def q_not(q: np.ndarray, upper: np.ndarray, lower: np.ndarray) -> np.ndarray:
    return upper + lower - q


def bounds(q_tasks: np.ndarray, voc: Vocabulary, tasks: tuple[int, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(Q_upper, Q_lower) derived from the type tasks of ``q_tasks`` ``[..., task, goal, action]`` (``tasks``: the
    base tasks its task axis holds, as :func:`compose` takes them)."""
    types = [_task_slot(voc.tokens.index(t), tasks) for t, c in voc.token_class.items() if c == "type"]
    q_types = q_tasks[..., types, :, :]
    return q_types.max(axis=-3), q_types.min(axis=-3)


@functools.lru_cache(maxsize=1024)
def named_goals(expr: Expr, voc: Vocabulary) -> tuple[int, ...] | None:
    """The goals a conjunction of attributes can be satisfied by: those with every attribute it says (one goal for a
    full description, the six balls for "ball"). A base task rewards only the goals that have its attribute, so
    these goals' composed values are all such an expression needs. None for any other expression (a negation, a
    disjunction) or where every goal, or none, has them.

    >>> from robotask.core.attributes import TWO
    >>> from robotask.core.expr import parse
    >>> len(named_goals(parse("pickup_ball"), TWO)), named_goals(parse("NOT pickup_ball"), TWO)
    (6, None)
    """
    parts = expr.operands if isinstance(expr, And) else (expr,)
    if not all(isinstance(p, Token) for p in parts):
        return None
    said = {p.name for p in parts if isinstance(p, Token)}
    named = tuple(i for i, g in enumerate(voc.goals) if all(voc.satisfies(g, t) for t in said))
    return None if len(named) in (0, len(voc.goals)) else named


def expression_tasks(expr: Expr, voc: Vocabulary) -> tuple[int, ...]:
    """The base tasks (token indices, ascending) whose values composing ``expr`` reads: its tokens, and the type
    tasks that bound NOT. Evaluating only these gives the same composed values for less work."""
    names: set[str] = set()
    negated = False

    def walk(e: Expr) -> None:
        nonlocal negated
        if isinstance(e, Token):
            names.add(e.name)
        elif isinstance(e, Not):
            negated = True
            walk(e.operand)
        else:
            for o in e.operands:
                walk(o)

    walk(expr)
    if negated:
        names.update(t for t, c in voc.token_class.items() if c == "type")
    return tuple(sorted(voc.tokens.index(n) for n in names))


def _task_slot(task: int, tasks: tuple[int, ...] | None) -> int:
    if tasks is None:
        return task
    try:
        return tasks.index(task)
    except ValueError:
        raise ValueError(f"the values hold tasks {tasks}, not task {task} that the expression needs") from None


def compose(expr: Expr, q_tasks: np.ndarray, voc: Vocabulary, tasks: tuple[int, ...] | None = None) -> np.ndarray:
    """The extended values ``[..., goal, action]`` of ``expr`` composed from base-task values. ``tasks``: the base
    tasks (token indices) that the task axis of ``q_tasks`` holds, in order (default: all of them); it must hold
    :func:`expression_tasks` of ``expr``."""
    upper_lower: list[tuple[np.ndarray, np.ndarray]] = []

    def ev(e: Expr) -> np.ndarray:
        if isinstance(e, Token):
            return q_tasks[..., _task_slot(voc.tokens.index(e.name), tasks), :, :]
        if isinstance(e, Not):
            if not upper_lower:
                upper_lower.append(bounds(q_tasks, voc, tasks))
            return q_not(ev(e.operand), *upper_lower[0])
        parts = [ev(o) for o in e.operands]
        op = q_and if isinstance(e, And) else q_or
        out = parts[0]
        for p in parts[1:]:
            out = op(out, p)
        return out

    if not isinstance(e := expr, (Token, Not, And, Or)):
        raise TypeError(f"not an expression: {e!r}")
    return ev(expr)


def policy(q: np.ndarray) -> np.ndarray:
    """The greedy action ``argmax_a max_g Q[g, a]`` of composed values ``[..., goal, action]``."""
    return q.max(axis=-2).argmax(axis=-1)


TIE = 1e-4
"""Values closer than this are equal for ordering: float rounding (which differs between numpy and torch, and in
torch with the batch a layout is evaluated in) moves a value by about 1e-6, while two values that differ by one
step differ by more than 1e-2."""


def best_first(values: Any, among: list[int]) -> list[int]:
    """The indices ``among`` by value (``values[i]``), best first; values within :data:`TIE` of the best of a group
    are one group, in index order (so that rounding never decides between equal values)."""
    order = sorted(among, key=lambda i: -float(values[i]))
    out: list[int] = []
    group: list[int] = []
    top = 0.0
    for i in order:
        if group and top - float(values[i]) > TIE:
            out += sorted(group)
            group = []
        if not group:
            top = float(values[i])
        group.append(i)
    return out + sorted(group)


def untried_best(values: Any, tried: set[int]) -> int:
    """The greedy action of action values (action,) (an array or a tensor), unless it was already taken from this
    state: the world is deterministic, so repeating it would repeat the same loop until the steps run out. Then the
    best action not yet taken from here. Ties (values within :data:`TIE`): the lower action."""
    order = best_first(values, list(range(len(values))))
    return next((a for a in order if a not in tried), order[0])


def satisfiable(q: np.ndarray, threshold: float = 0.0) -> np.ndarray:
    """The goals of composed values ``[..., goal, action]`` whose best action value exceeds ``threshold``.

    Applied to the pickup values of the poses the agent can reach within its steps (as
    :meth:`ValueFunctions.satisfiable_goals` does) it gives the goals that match and can be reached; applied to the
    values at the agent's pose alone, the discount makes far objects look unsatisfiable."""
    return q.max(axis=-1) > threshold
