"""Test doubles built on ground truth: exact values from the environment and a keyword translator."""

from __future__ import annotations

import numpy as np
import torch

from robotask.core.attributes import vocabulary
from robotask.core.expr import And, Token, canonical
from robotask.core.language.model import Translation
from robotask.core.planner import extended_values, optimal_steps
from robotask.core.resolve import matches
from robotask.core.values import compose
from robotask.core.training import RewardConfig


def select(q: torch.Tensor, goals=None, tasks=None) -> torch.Tensor:
    """Values (B, task, goal, action) of the goals (B, K) and tasks (B, T') asked for, as ``evaluate_layouts`` answers."""
    rows = torch.arange(len(q))[:, None]
    if goals is not None:
        q = q[rows, :, torch.as_tensor(goals)].permute(0, 2, 1, 3)
    return q if tasks is None else q[rows, torch.as_tensor(tasks)]


class OracleValues:
    """Exact extended values of the environment's current layout (value iteration), shaped like the network's."""

    def __init__(self, env) -> None:
        self.env, self.voc, self.tile_size = env, env.voc, 4
        self.spec = env.world_spec
        self.rewards = RewardConfig()

    def satisfiable_goals(self, expr, codes, pose, steps) -> np.ndarray:
        """The goals of the objects that match ``expr`` and that the planner reaches within ``steps``."""
        objects = self.env.objects()
        blocked = {o.pos for o in objects}
        out = np.zeros(len(self.voc.goals), dtype=bool)
        for o in objects:
            if matches(expr, o.desc, self.voc):
                n = optimal_steps(tuple(int(v) for v in pose), blocked, [o.pos], size=codes.shape[-1])
                out[self.voc.goal_index[o.desc]] |= n is not None and n <= steps
        return out

    def matching_cells(self, codes, expr) -> np.ndarray:
        """(side, side) Boolean: the cells of the objects that match ``expr``, reachable or not."""
        out = np.zeros(codes.shape, dtype=bool)
        for o in self.env.objects():
            if matches(expr, o.desc, self.voc):
                out[o.pos] = True
        return out

    def candidates(self, codes, pose, exprs, steps) -> list:
        """As :meth:`ValueFunctions.candidates`: composed values at each pose and the satisfiable goals."""
        return [(compose(e, self.evaluate(None, p[None])[0], self.voc), self.satisfiable_goals(e, c, p, n))
                for c, p, e, n in zip(codes, pose, exprs, steps)]

    def evaluate_layouts(self, codes, pos, direction, goals=None, tasks=None) -> torch.Tensor:
        return select(self.evaluate(None, np.concatenate([pos, direction[:, None]], axis=1)), goals, tasks)

    def evaluate(self, frame, pose) -> torch.Tensor:
        r = self.rewards
        q = extended_values(self.env.codes(), len(self.voc.goals), self.voc.membership(), r.r_max, r.r_min, r.r_min_bar, r.step, r.gamma)
        return torch.stack([torch.as_tensor(q[int(x), int(y), int(d)], dtype=torch.float32) for x, y, d in pose])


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
