"""The agent's side of an interaction: what it sees of the scene through its learned values (candidates, places)
and what it does there (follow the policy to a pickup, put something down)."""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Protocol

import numpy as np
import torch

from robotask.core.attributes import ObjectDesc
from robotask.core.loop.batching import ValueRequest, Values
from robotask.core.dynamics import ACTION_WORDS, DROP, PICKUP, Action
from robotask.core.expr import Expr, Token, conjoin
from robotask.core.kinds import EventKind, Outcome
from robotask.core.language.model import Translation
from robotask.core.resolve import matches
from robotask.core.values import expression_tasks, untried_best


class Environment(Protocol):
    """What the loop reads and drives of an environment (robotask's PickupEnv, reset to the scene)."""

    agent_pos: tuple[int, int]
    agent_dir: int

    def codes(self) -> np.ndarray: ...

    def step(self, action: int) -> tuple: ...


class Actor:
    """Sees through ``values`` and acts in ``env`` within a step budget, counting steps in the outcome."""

    def __init__(self, env: Environment, values: Values, budget: int, emit: Callable[..., None]) -> None:
        self.env, self.values, self.voc, self.budget, self.emit = env, values, values.voc, budget, emit
        self._cache_key: tuple[bytes, bytes] | None = None
        self._cache: dict[tuple[str, int], tuple] = {}  # candidates of the state _cache_key, by expression and steps

    def state(self) -> tuple[np.ndarray, np.ndarray, tuple[bytes, bytes]]:
        """The current layout, the agent's pose (1, 3) and a key naming the state."""
        codes = self.env.codes()
        pose = np.array([[*self.env.agent_pos, self.env.agent_dir]])
        return codes, pose, (codes.tobytes(), pose.tobytes())

    def candidates(self, expr: Expr, left: int) -> Generator[ValueRequest, object, list[ObjectDesc]]:
        """The goals the learned values say match ``expr`` and can be reached in ``left`` steps, best value first
        (one request per distinct state, expression and steps left; see :func:`robotask.core.loop.batching.drive`)."""
        codes, pose, key = self.state()
        if key != self._cache_key:
            self._cache_key, self._cache = key, {}
        ask = (str(expr), left)
        if ask not in self._cache:
            self._cache[ask] = yield ValueRequest(self.values, codes, pose, tasks=expression_tasks(expr, self.voc),
                                                  expr=expr, steps=left)
        q, mask = self._cache[ask]
        order = q.max(dim=-1).values.argsort(descending=True).tolist()
        return [self.voc.goals[g] for g in order if mask[g]]

    def sees(self, expr: Expr) -> bool:
        """Whether the learned values find an object that matches ``expr`` anywhere, reachable or not."""
        return bool(self.values.matching_cells(self.state()[0], expr).any())

    def in_place(self, expr: Expr, cands: list[ObjectDesc], tr: Translation) -> list[ObjectDesc] | None:
        """The candidates an answer by place picks ("the left one", "the red one at the top", "the one nearest
        you"), where the learned values find their objects; None when the answer names no place."""
        task = tr.task
        if not tr.ok or task is None or task.place is None or task.verb.value != "pick up":
            return None
        from robotask.core.loop.agent import place_cells
        from robotask.core.language.task import Place

        fits = [c for c in cands if tr.expression is None or matches(tr.expression, c, self.voc)]
        if task.place is Place.NEAREST:
            return fits[:1]  # the candidates come nearest first
        codes, pose, _ = self.state()
        narrowed = conjoin(expr, tr.expression) if tr.expression is not None else expr
        cells = place_cells(self.values, codes, task.place, tuple(int(v) for v in pose[0]), narrowed, tr.anchor)
        return [c for c in fits if (self.values.matching_cells(
            codes, conjoin(*[Token(t) for t in self.voc.full_expression_tokens(c)])) & cells).any()]

    def fetch(self, target: ObjectDesc, out: Outcome) -> Generator[ValueRequest, torch.Tensor, ObjectDesc | None]:
        """Follow the learned policy for ``target`` until a pickup; returns what was picked up (None: out of steps).

        Where the agent comes back to a state, it takes the best action it has not yet taken there."""
        goal = self.voc.goal_index[target]
        tried: dict[tuple[bytes, bytes], set[int]] = {}  # actions taken from each state of this approach
        while out.steps < self.budget:
            codes, pose, here = self.state()
            values = yield ValueRequest(self.values, codes, pose, goal)
            action = untried_best(values, tried.setdefault(here, set()))
            tried[here].add(action)
            _, _, _, _, info = self.env.step(action)
            out.steps += 1
            self.emit(EventKind.STEP, ACTION_WORDS[Action(action)], action=action)
            if action == PICKUP and "picked" in info:
                self.emit(EventKind.PICKUP, f"picked up the {info['picked'].words()}")
                return info["picked"]
        return None

    def drop(self, out: Outcome, why: str) -> bool:
        """Put down what the agent holds and say ``why``, if the step budget allows (returns whether it did)."""
        if out.steps >= self.budget:
            return False
        self.env.step(DROP)
        out.steps += 1
        self.emit(EventKind.STEP, "drop", action=DROP)
        self.emit(EventKind.DROP, why)
        return True

