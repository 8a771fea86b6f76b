"""Many interactions' value requests answered together: each round of decisions is one batched forward pass per
value-function object and kind of request (evaluation runs thousands of episodes this way)."""

from __future__ import annotations

from collections.abc import Generator, Hashable
from dataclasses import dataclass
from functools import cache
from typing import Any, Protocol, cast

import numpy as np

from robotask.core.attributes import Vocabulary, vocabulary
from robotask.core.expr import Expr
from robotask.core.spec import WorldSpec


class Values(Protocol):
    """What the loop asks of the value functions (robotask's ValueFunctions; tests' exact oracle)."""

    voc: Vocabulary
    spec: WorldSpec

    def candidates(
        self,
        codes: np.ndarray,
        pose: np.ndarray,
        exprs: list[Expr],
        steps: list[int],
        goals: np.ndarray | None = None,
    ) -> list: ...

    def evaluate_layouts(
        self,
        codes: np.ndarray,
        pos: np.ndarray,
        direction: np.ndarray,
        goals: np.ndarray | None = None,
        tasks: np.ndarray | None = None,
    ) -> np.ndarray: ...

    def matching_cells(self, codes: np.ndarray, expr: Expr) -> np.ndarray: ...

    def object_cells(self, codes: np.ndarray) -> np.ndarray: ...

    def passable_cells(self, codes: np.ndarray) -> np.ndarray: ...


@dataclass
class ValueRequest:
    """What an interaction needs next: the base-task values of one observation, the RGB frame of the layout
    ``codes`` (side, side) with the agent at ``pose`` (1, 3), which :func:`drive` renders."""

    values: Values
    codes: np.ndarray
    pose: np.ndarray
    goal: int | None = None
    """When set, the answer is the action values (action,) towards this goal index: the conjunction of the goal's
    full description, computed from the values of that goal alone."""
    tasks: tuple[int, ...] | None = None
    """Otherwise the answer is the values (task, goal, action) of these base tasks (token indices; None: all)."""
    expr: Expr | None = None
    """With ``tasks`` (those ``expr`` reads): the answer is (the composed values (goal, action), the satisfiable
    goals (goal,) with ``steps`` left)."""
    steps: int = 0
    only: tuple[int, ...] | None = None
    """With ``expr``: the goals whose values are wanted (a marker's own, say); the others are left out of the
    recurrence, and come back as never satisfiable (None: every goal)."""
    held: int | None = None
    """The goal the agent holds (None: nothing), which values with a door reader read doors with."""


def drive(loops: list[Generator[ValueRequest, Any, Any]]) -> list:
    """Run generators that yield :class:`ValueRequest` until they return; returns their results in order.

    Each round answers the requests of all unfinished generators with one batched forward pass per value-function
    object and kind of request, so many episodes cost about as many forward passes as the longest of them. The
    order of requests in a batch is the order of ``loops``, so a run is deterministic."""
    results: list = [None] * len(loops)
    pending: dict[int, ValueRequest] = {}

    def advance(i: int, answer: np.ndarray | None) -> None:
        try:
            pending[i] = loops[i].send(answer)
        except StopIteration as stop:
            results[i] = stop.value

    for i in range(len(loops)):
        advance(i, None)
    while pending:
        groups: dict[tuple, list[int]] = {}
        for i, request in pending.items():
            groups.setdefault((id(request.values), _shape(request)), []).append(i)
        answers: dict[int, np.ndarray] = {}
        for (_, shape), group in groups.items():
            answer = _answers([pending[i] for i in group], shape)
            answers.update({i: answer[k] for k, i in enumerate(group)})
        pending = {}
        for i in sorted(answers):
            advance(i, answers[i])
    return results


def answer(request: ValueRequest) -> Any:
    """The answer to one request on its own (the public policy, one decision at a time)."""
    return _answers([request], _shape(request))[0]


def _shape(request: ValueRequest) -> Hashable:
    """Requests batch together when their answers have the same shape."""
    shape: Hashable = "act" if request.goal is not None else (None if request.tasks is None else len(request.tasks))
    only = None if request.only is None else len(request.only)
    return ("candidates", shape, only) if request.expr is not None else shape


def _answers(requests: list[ValueRequest], shape: Hashable) -> Any:
    """The answers to requests of one shape that share a values object, from one forward pass."""
    if shape == "act":  # the decisions of acting interactions, each for its own goal only
        goals = np.array([[r.goal] for r in requests])
        tasks = np.array([_goal_tasks(r.values.voc)[cast(int, r.goal)] for r in requests])
        q = _evaluate(requests, goals, tasks)[:, :, 0, :]  # (B, T', A): the goal's own tasks
        return q.min(axis=1)
    if isinstance(shape, tuple):  # candidates: composed values and satisfiable goals
        only = {} if requests[0].only is None else {"goals": np.array([r.only for r in requests])}
        only |= _held(requests)
        return requests[0].values.candidates(
            np.stack([r.codes for r in requests]),
            np.concatenate([r.pose for r in requests]),
            [cast(Expr, r.expr) for r in requests],
            [r.steps for r in requests],
            **only,
        )
    return _evaluate(requests, None, None if shape is None else np.array([r.tasks for r in requests]))


def _evaluate(requests: list[ValueRequest], goals: np.ndarray | None, tasks: np.ndarray | None) -> np.ndarray:
    """One forward pass over the layouts and poses of requests that share a values object."""
    pose = np.concatenate([r.pose for r in requests])
    codes = np.stack([r.codes for r in requests])
    values = requests[0].values
    options: dict[str, Any] = {k: x for k, x in (("goals", goals), ("tasks", tasks)) if x is not None}
    return values.evaluate_layouts(codes, pose[:, :2], pose[:, 2], **options, **_held(requests))


def _held(requests: list[ValueRequest]) -> dict[str, Any]:
    """What the agents hold, for values that read doors with it (a door reader's)."""
    if getattr(requests[0].values, "doors", None) is None:
        return {}
    return {"held": [r.held for r in requests]}


@cache
def _goal_tasks_of(world: str) -> tuple[tuple[int, ...], ...]:
    membership = np.asarray(vocabulary(world).membership(), dtype=bool)  # (task, goal)
    return tuple(tuple(np.flatnonzero(column).tolist()) for column in membership.T)


def _goal_tasks(voc: Vocabulary) -> tuple[tuple[int, ...], ...]:
    """Per goal index, the base tasks that contain it (one per attribute class: its full description)."""
    return _goal_tasks_of(voc.world)
