"""Value-function training: settings (:mod:`.config`), worlds in numpy (:mod:`.vecworld`), replay, losses,
diagnostics and the loop (:mod:`.loop`)."""

from robotask.core.training.config import RewardConfig, TrainConfig
from robotask.core.training.diagnostics import (
    ValueProbe, base_task_outcomes, base_task_success, rollout, success_rates, value_error, value_probe,
)
from robotask.core.training.loop import Progress, TrainOutcome, train_values
from robotask.core.training.losses import select_goals, targets, twin_goals
from robotask.core.training.replay import Replay
from robotask.core.training.vecworld import VecWorld, agent_codes

__all__ = [
    "Progress", "Replay", "RewardConfig", "TrainConfig", "TrainOutcome", "ValueProbe", "VecWorld", "agent_codes",
    "base_task_outcomes", "base_task_success", "rollout", "select_goals", "success_rates", "targets", "train_values",
    "twin_goals", "value_error", "value_probe",
]
