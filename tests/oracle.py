"""Test doubles built on ground truth: exact values from the environment and a keyword translator."""

from __future__ import annotations

import numpy as np

from robotask.core.attributes import vocabulary
from robotask.core.dynamics import EMPTY, FIRST_OBJECT, WALL
from robotask.core.expr import And, Token, canonical
from robotask.core.language.model import Translation
from robotask.core.planner import extended_values, optimal_steps
from robotask.core.resolve import matches
from robotask.core.training import RewardConfig
from robotask.core.values import compose


def select(q: np.ndarray, goals=None, tasks=None) -> np.ndarray:
    """Values (B, task, goal, action) of the goals (B, K) and tasks (B, T') asked for, as ``evaluate_layouts``
    answers."""
    rows = np.arange(len(q))[:, None]
    if goals is not None:
        q = q[rows, :, np.asarray(goals)].transpose(0, 2, 1, 3)
    return q if tasks is None else q[rows, np.asarray(tasks)]


class OracleValues:
    """Exact extended values of a layout (value iteration), shaped like the network's: of the environment's
    current layout, or of the layout (a view) a request gives."""

    def __init__(self, env) -> None:
        self.env, self.voc, self.tile_size = env, env.voc, 4
        self.spec = env.world_spec
        self.rewards = RewardConfig()

    def _objects(self, codes) -> list[tuple[tuple[int, int], object]]:
        return [
            ((int(x), int(y)), self.voc.goals[int(codes[x, y]) - FIRST_OBJECT])
            for x, y in zip(*np.nonzero(codes >= FIRST_OBJECT))
        ]

    def satisfiable_goals(self, expr, codes, pose, steps) -> np.ndarray:
        """The goals of the objects that match ``expr`` and that the planner reaches within ``steps``."""
        objects = self._objects(codes)
        blocked = {p for p, _ in objects} | {(int(x), int(y)) for x, y in zip(*np.nonzero(codes == WALL))}
        out = np.zeros(len(self.voc.goals), dtype=bool)
        for pos, desc in objects:
            if matches(expr, desc, self.voc):
                n = optimal_steps(tuple(int(v) for v in pose), blocked, [pos], size=codes.shape[-1])
                out[self.voc.goal_index[desc]] |= n is not None and n <= steps
        return out

    def matching_cells(self, codes, expr) -> np.ndarray:
        """(side, side) Boolean: the cells of the objects that match ``expr``, reachable or not."""
        out = np.zeros(codes.shape, dtype=bool)
        for pos, desc in self._objects(codes):
            if matches(expr, desc, self.voc):
                out[pos] = True
        return out

    def object_cells(self, codes) -> np.ndarray:
        return np.asarray(codes) >= FIRST_OBJECT

    def passable_cells(self, codes) -> np.ndarray:
        return np.asarray(codes) == EMPTY

    def candidates(self, codes, pose, exprs, steps, goals=None) -> list:
        """As :meth:`ValueFunctions.candidates`: composed values at each pose and the satisfiable goals (of every
        goal: ``goals`` only saves work there)."""
        return [
            (compose(e, self.evaluate(None, p[None], c)[0], self.voc), self.satisfiable_goals(e, c, p, n))
            for c, p, e, n in zip(codes, pose, exprs, steps)
        ]

    def evaluate_layouts(self, codes, pos, direction, goals=None, tasks=None) -> np.ndarray:
        return select(
            np.concatenate([self.evaluate(None, np.array([[*p, d]]), c) for c, p, d in zip(codes, pos, direction)]),
            goals,
            tasks,
        )

    def evaluate(self, frame, pose, codes=None) -> np.ndarray:
        r = self.rewards
        codes = self.env.codes() if codes is None else codes
        q = extended_values(
            codes, len(self.voc.goals), self.voc.membership(), r.r_max, r.r_min, r.r_min_bar, r.step, r.gamma
        )
        return np.stack([np.asarray(q[int(x), int(y), int(d)], dtype=np.float32) for x, y, d in pose])


def keyword_translate(world: str):
    voc = vocabulary(world)
    values = {v: voc.token_of(v) for c in voc.classes for v in c.values}

    def translate(text: str) -> Translation:
        words = text.lower().replace(",", " ").split()
        if any(w in ("either", "any") for w in words):
            return Translation(text, None, ["ANY"], 1.0, no_preference=True)
        tokens = [Token(values[w]) for w in words if w in values]
        if not tokens:
            return Translation(text, None, [], 0.0, error=f"I did not understand {text!r}")
        expr = canonical(tokens[0] if len(tokens) == 1 else And(tuple(tokens)), voc)
        return Translation(text, expr, [t.name for t in tokens], 1.0)

    return translate
