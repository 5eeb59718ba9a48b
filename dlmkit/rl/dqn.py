"""DQN pieces: the Q-network and the agent (acting, one gradient update, and its cache of
target values); the replay is :mod:`dlmkit.rl.replay`.

Speed notes (2 shared CPU cores, ``benchmarks/train.py``): the update dominates
(4-7 ms at batch 512), so it uses fused Adam, flushes denormals, samples the batch with one
``torch.randint`` and index reads on torch views of the numpy storage (no copies of the
buffer, no per-step allocations), and acts in ``inference_mode`` on all envs at once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from ..errors import TrainingError
from .config import DQNConfig
from .replay import ReplayBuffer

__all__ = [
    "QNetwork",
    "DQNAgent",
    "NonFiniteLossError",
    "set_threads",
]


class NonFiniteLossError(TrainingError):
    """The TD loss became NaN or infinite: training stops instead of going on with bad weights."""


def set_threads(threads: int) -> None:
    """Set torch's intra-op threads (and one inter-op thread) and flush denormals.

    Denormal floats appear as the ReLU network's small weights decay and make CPU matmuls
    several times slower; flushing them to zero changes results by less than 1e-38.
    """
    torch.set_num_threads(int(threads))
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # may be set only once per process, before any parallel work
        pass
    torch.set_flush_denormal(True)


class QNetwork(nn.Module):
    """The paper's MLP: obs -> hidden ReLU layers -> one Q-value per action.

    Parameters
    ----------
    obs_dim, n_actions : int
    hidden : sequence of int
        Hidden layer sizes (paper: 256, 256, 256).
    """

    def __init__(self, obs_dim: int, n_actions: int, hidden: Sequence[int] = (256, 256, 256)):
        super().__init__()
        layers: list[nn.Module] = []
        d = obs_dim
        for h in hidden:
            layers += [nn.Linear(d, h), nn.ReLU()]
            d = h
        layers.append(nn.Linear(d, n_actions))
        self.net = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


class DQNAgent:
    """Online and target Q-networks, their optimiser, ε-greedy acting and the TD update.

    Parameters
    ----------
    obs_dim, n_actions : int
    config : DQNConfig
        Uses hidden, gamma, lr, batch_size, loss, double_dqn, grad_clip, tau, fused_adam.
    seed : int
        Seeds the network initialisation and the replay sampling stream.
    """

    def __init__(self, obs_dim: int, n_actions: int, config: DQNConfig, seed: int = 0):
        self.config = config
        self.n_actions = int(n_actions)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.q = QNetwork(obs_dim, n_actions, config.hidden)
        self.target = QNetwork(obs_dim, n_actions, config.hidden)
        self.target.load_state_dict(self.q.state_dict())
        self.target.requires_grad_(False)
        self.optimizer = torch.optim.Adam(
            self.q.parameters(), lr=config.lr, fused=bool(config.fused_adam)
        )
        self.generator = torch.Generator().manual_seed(int(seed) + 1)  # replay sampling
        self.updates = 0
        # Between two hard target copies max_a Q_target(s', a) of a stored transition never
        # changes: it is computed once per copy (when first sampled) and read from the replay's
        # cache after that. Same maths, up to a quarter fewer FLOPs per update. A soft update
        # changes the target every update, so the cache is off then.
        self.use_cache = bool(config.target_cache) and config.tau >= 1.0
        self.target_version = 0
        self._cache = _TargetCache(self.n_actions)
        self._gamma = float(config.gamma)
        self._gamma_t = torch.tensor(self._gamma, dtype=torch.float32)
        self._multi_step = config.n_step > 1
        self._huber = config.loss == "huber"

    @torch.inference_mode()
    def greedy(self, obs: np.ndarray) -> np.ndarray:
        """Greedy actions for a batch of observations of shape (N, obs_dim)."""
        return self.q(torch.from_numpy(obs)).argmax(1).numpy()

    def act(self, obs: np.ndarray, epsilon: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """ε-greedy actions for a batch; ``epsilon`` holds one ε per row.

        The random draws are the same whatever the network says (two per row), so the
        exploration stream does not depend on the weights.
        """
        explore = rng.random(len(obs)) < epsilon
        random_actions = rng.integers(self.n_actions, size=len(obs))
        if explore.all():
            return random_actions
        return np.where(explore, random_actions, self.greedy(obs))

    def update(self, replay: ReplayBuffer) -> tuple[float, float]:
        """One gradient step on a uniform batch.

        Returns
        -------
        (float, float)
            The TD loss and the mean Q(s, a) of the batch.

        Raises
        ------
        NonFiniteLossError
            If the loss is NaN or infinite; the weights are left as they were before the step.
        """
        idx, (obs, action, reward, next_obs, done) = replay.sample(
            self.config.batch_size, self.generator
        )
        with torch.no_grad():
            if self.use_cache:
                next_q = self._cache.values(idx, replay, next_obs, self.target, self.target_version)
            else:
                next_q = self.target(next_obs)
            if self.config.double_dqn:
                best = self.q(next_obs).argmax(1, keepdim=True)
                next_v = next_q.gather(1, best).squeeze(1)
            else:
                next_v = next_q.max(1).values
            if self._multi_step:
                y = reward + self._gamma_t.pow(replay.steps_of(idx)) * (1.0 - done) * next_v
            else:
                y = reward + self._gamma * (1.0 - done) * next_v
        q_sa = self.q(obs).gather(1, action.unsqueeze(1)).squeeze(1)
        if self._huber:
            loss = nn.functional.smooth_l1_loss(q_sa, y)
        else:
            loss = nn.functional.mse_loss(q_sa, y)
        loss_value = loss.item()
        if not math.isfinite(loss_value):
            raise NonFiniteLossError(
                f"TD loss is {loss_value} at update {self.updates + 1}; training stopped (the "
                "last checkpoint holds the weights before it). Lower lr, use the huber loss "
                "with grad_clip=10, or check the rewards for NaN"
            )
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.config.grad_clip is not None:
            nn.utils.clip_grad_norm_(self.q.parameters(), self.config.grad_clip)
        self.optimizer.step()
        self.updates += 1
        return loss_value, float(q_sa.detach().mean())

    def sync_target(self) -> None:
        """Copy (tau = 1) or blend (tau < 1) the online weights into the target network."""
        tau = self.config.tau
        self.invalidate_cache()
        with torch.no_grad():
            if tau >= 1.0:
                for t, s in zip(self.target.parameters(), self.q.parameters(), strict=True):
                    t.copy_(s)
            else:
                for t, s in zip(self.target.parameters(), self.q.parameters(), strict=True):
                    t.lerp_(s, tau)

    def invalidate_cache(self) -> None:
        """Mark every cached target value stale (after a target change)."""
        self.target_version += 1

    def state_dict(self) -> dict[str, Any]:
        """Weights, optimiser, sampling stream, counters and the cached target values.

        The cache is saved because recomputing it is not bit-identical: a row's target
        computed among other stale rows in a different matrix product differs by ~1e-7, so a
        run resumed with an empty cache would part from the run that was not stopped.
        """
        return {
            "q": self.q.state_dict(),
            "target": self.target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "generator": self.generator.get_state(),
            "updates": self.updates,
            "target_version": self.target_version,
            "target_cache": self._cache.state(self.target_version),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.q.load_state_dict(state["q"])
        self.target.load_state_dict(state["target"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.generator.set_state(state["generator"])
        self.updates = int(state["updates"])
        self.target_version = int(state["target_version"])
        self._cache = _TargetCache(self.n_actions)
        if "target_cache" in state:  # older checkpoints saved none: every value is stale
            self._cache.load(state["target_cache"], self.target_version)


class _TargetCache:
    """max-able Q_target(s') of each replay slot, kept between hard target copies.

    A value is fresh while it was computed with the current target network (its version) for
    the transition the slot still holds (its monotonic index); stale ones are recomputed when
    sampled. Same numbers as computing them every update.
    """

    def __init__(self, n_actions: int):
        self.q = torch.zeros((0, n_actions))
        self.version = torch.zeros(0, dtype=torch.int64)
        self.index = torch.zeros(0, dtype=torch.int64)

    def _fit(self, size: int) -> None:
        if size > len(self.q):  # the replay grew: keep what is cached
            n = len(self.q)
            q, version, index = self.q, self.version, self.index
            self.q = torch.zeros((size, q.shape[1]))
            self.version = torch.full((size,), -1, dtype=torch.int64)
            self.index = torch.full((size,), -1, dtype=torch.int64)
            self.q[:n], self.version[:n], self.index[:n] = q, version, index

    def values(
        self,
        idx: torch.Tensor,
        replay: ReplayBuffer,
        next_obs: torch.Tensor,
        target: nn.Module,
        version: int,
    ) -> torch.Tensor:
        self._fit(replay.allocated)
        held = replay.index_of(idx)
        stale = ((self.version[idx] != version) | (self.index[idx] != held)).nonzero().squeeze(1)
        if len(stale):
            rows = idx[stale]
            self.q[rows] = target(next_obs[stale])
            self.version[rows] = version
            self.index[rows] = held[stale]
        return self.q[idx]

    def state(self, version: int) -> dict[str, torch.Tensor]:
        """The values computed with target ``version`` (the others are stale for good)."""
        rows = (self.version == version).nonzero().squeeze(1)
        return {"rows": rows, "q": self.q[rows].clone(), "index": self.index[rows].clone()}

    def load(self, state: dict[str, torch.Tensor], version: int) -> None:
        rows = state["rows"]
        self._fit(int(rows.max()) + 1 if len(rows) else 0)
        self.q[rows], self.index[rows] = state["q"], state["index"]
        self.version[rows] = version

    @property
    def filled(self) -> int:
        """Slots holding a value computed with some target network."""
        return int((self.version >= 0).sum())
