import numpy as np

from robotask.core.loop.evaluation import EvalConfig, run_experiments
from robotask.core.loop.interaction import ValueRequest, drive
from tests.oracle import OracleValues


class CountingValues:
    """Values that record the batch size of every call."""

    def __init__(self) -> None:
        self.batches: list[int] = []

    def evaluate_layouts(self, codes, pos, direction):
        self.batches.append(len(codes))
        return np.concatenate([pos, direction[:, None]], axis=1).astype(np.float32)


def _loop(n: int):
    values = yield ValueRequest(SHARED, np.zeros((7, 7), np.uint8), np.array([[n, 0, 0]]))
    total = float(values[0])
    for _ in range(n):
        values = yield ValueRequest(SHARED, np.zeros((7, 7), np.uint8), np.array([[n, 1, 0]]))
        total += float(values[1])
    return total


SHARED = CountingValues()


def test_drive_answers_each_round_in_one_batch_and_keeps_order():
    SHARED.batches.clear()
    assert drive([_loop(3), _loop(0), _loop(1)]) == [6.0, 0.0, 2.0]
    assert SHARED.batches == [3, 2, 1, 1]  # the longest loop sets the number of forward passes


def _configs():
    return [
        EvalConfig(world="two", strategy="q", setting="2", ambiguity="colour", episodes=6, runs=2, seed=3),
        EvalConfig(
            world="two",
            strategy="up+q",
            setting="2",
            ambiguity="all",
            episodes=4,
            runs=2,
            init_episodes=3,
            seed=5,
            dists={"colour": "skewed"},
        ),
    ]


def test_batched_evaluation_equals_one_episode_at_a_time():
    batched = run_experiments(_configs(), OracleValues, batched=True)
    single = run_experiments(_configs(), OracleValues, batched=False)
    assert [r.as_json() for r in batched] == [r.as_json() for r in single]
    q, upq = batched
    assert q.accuracy == 1.0 and q.questions > 0  # exact values and a truthful user: always right after asking
    assert upq.ambiguity == "all" and upq.episodes == 8 and len(upq.preference_error) == 7
