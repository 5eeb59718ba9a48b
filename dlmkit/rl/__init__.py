"""DQN training with dlmkit curricula (the RL extra: ``pip install "dlmkit[rl]"``).

>>> from dlmkit.rl import setting, train, evaluate          # doctest: +SKIP
>>> result = train(setting("tuned", curriculum="PP1"), "runs/pp1")   # doctest: +SKIP
>>> evaluate("runs/pp1", episodes=200)["success_rate"]      # doctest: +SKIP

Names are imported on first use, so that ``dlmkit.rl.config`` (and ``dlmkit train --help``)
never imports torch.
"""

from __future__ import annotations

from ..lazy import attach

__all__ = [
    "DQNConfig",
    "SETTINGS",
    "TUNED_DEVIATIONS",
    "setting",
    "train",
    "TrainResult",
    "evaluate",
    "wilson_interval",
    "DQNAgent",
    "QNetwork",
    "ReplayBuffer",
    "NonFiniteLossError",
    "load_policy",
    "greedy_policy",
    "plot_runs",
]

_WHERE = {
    "DQNConfig": "config",
    "SETTINGS": "settings",
    "TUNED_DEVIATIONS": "settings",
    "setting": "settings",
    "train": "trainer",
    "TrainResult": "trainer",
    "load_policy": "checkpoint",
    "evaluate": "evaluation",
    "wilson_interval": "evaluation",
    "greedy_policy": "evaluation",
    "DQNAgent": "dqn",
    "QNetwork": "dqn",
    "ReplayBuffer": "replay",
    "NonFiniteLossError": "dqn",
    "plot_runs": "plot",
}


__getattr__, __dir__ = attach(__name__, _WHERE, __all__)
