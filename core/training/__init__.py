"""Value-function training: settings (:mod:`.config`), worlds in numpy (:mod:`.vecworld`), replay, losses,
diagnostics and the loop (:mod:`.loop`).

Names load on first use, so that the training configuration (the options of ``robotask train values``) can be read
without importing torch.
"""

from robotask.core.lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(["RewardConfig", "TrainConfig"], "config"),
    **dict.fromkeys(
        [
            "ValueProbe",
            "base_task_outcomes",
            "base_task_success",
            "rollout",
            "success_rates",
            "value_error",
            "value_probe",
        ],
        "diagnostics",
    ),
    **dict.fromkeys(["Progress", "TrainOutcome", "train_values"], "loop"),
    **dict.fromkeys(["select_goals", "targets", "twin_goals"], "losses"),
    "Replay": "replay",
    **dict.fromkeys(["VecWorld", "agent_codes"], "vecworld"),
}
__getattr__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)
