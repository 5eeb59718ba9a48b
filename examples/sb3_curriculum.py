"""Stable-Baselines3 on dlmkit's pusher, with a DLM curriculum living in the main process.

The envs run in subprocesses (``SubprocVecEnv``); each is wrapped in ``CurriculumWrapper``, which
draws every episode's start from the curriculum's band (autoresets included). The curriculum
itself stays here in a ``CurriculumHub``: the workers report outcomes through shared memory and
a callback syncs the hub after every step. The trained policy is then tested with dlmkit's own
test (the paper's: 200 starts anywhere on the map), so the number compares with ``dlmkit eval``.

    pip install -e ".[rl,sb3]"
    python examples/sb3_curriculum.py                 # DQN, 1000 episodes, about 12 min
    python examples/sb3_curriculum.py --algo ppo      # PPO with SB3's defaults, about 4 min
    python examples/sb3_curriculum.py --smoke         # a few hundred steps, seconds

DQN is the default by measurement: on the warehouse (NC, 1000 episodes, the paper's reward and
observation) it tested 0.785, level with dlmkit's own DQN, and PPO with SB3's defaults 0.165
(docs/train.md).
"""

from __future__ import annotations

import argparse

import torch
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import SubprocVecEnv

from dlmkit.envs.curriculum import CurriculumHub, CurriculumWrapper
from dlmkit.rl.evaluation import run_episodes
from dlmkit.rl.schedule import make_curriculum
from dlmkit.rl.settings import setting
from dlmkit.rl.starts import PusherTask


class HubSync(BaseCallback):
    """Feed the workers' outcomes to the curriculum after every step; stop when it is done."""

    def __init__(self, hub: CurriculumHub):
        super().__init__()
        self.hub = hub
        self.ended = 0  # episodes that ended in the workers, as SB3 saw them

    def _on_step(self) -> bool:
        self.ended += int(sum(self.locals["dones"]))
        self.hub.sync()
        return not self.hub.curriculum.done


class Greedy(torch.nn.Module):
    """An SB3 model as the scores dlmkit's test takes the argmax of."""

    def __init__(self, model, n_actions: int):
        super().__init__()
        self.model, self.n = model, n_actions

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a, _ = self.model.predict(x.numpy(), deterministic=True)
        return torch.nn.functional.one_hot(torch.as_tensor(a), self.n).float()


def make_env(task: PusherTask, config, client):
    def thunk():
        # the env and the wrapper draw from the run's one task source, as dlmkit's trainer does
        return CurriculumWrapper(task.env_factory(config, 0), task.source, client)

    return thunk


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--map", default=None, help="map YAML (default: the paper's warehouse)")
    ap.add_argument("--curriculum", default="NC", help="a dlmkit preset: NC, PP1, GS, ...")
    ap.add_argument("--episodes", type=int, default=1000, help="the curriculum's budget")
    ap.add_argument("--envs", type=int, default=2, help="subprocess envs")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reward", default=None, help="euclidean, geodesic, sparse (default: tuned's)")
    ap.add_argument("--observation", default=None, help="paper, pose, geodesic (default: tuned's)")
    ap.add_argument(
        "--algo",
        choices=("dqn", "ppo"),
        default="dqn",
        help="PPO with SB3's defaults, or DQN with dlmkit's tuned values where SB3 has them",
    )
    ap.add_argument("--smoke", action="store_true", help="a few hundred steps, for the tests")
    return ap.parse_args(argv)


def settings(args: argparse.Namespace):
    """The run's config and its curriculum. The env settings are those of dlmkit's tuned DQN
    runs (one action per second, 100 steps), so that both learners face the same task and the
    same test; the curriculum is made as ``dlmkit train`` makes it, so one that draws (GS)
    draws from a stream of ``--seed``: the same seed gives the same bands."""
    chosen = {k: v for k in ("reward", "observation") if (v := getattr(args, k)) is not None}
    episodes = 4 if args.smoke else args.episodes
    config = setting(
        "tuned",
        map=args.map,
        curriculum=args.curriculum,
        seed=args.seed,
        episodes=episodes,
        **chosen,
    )
    return config, make_curriculum(config)


def main(argv: list[str] | None = None) -> None:
    args = parse(argv)
    config, curriculum = settings(args)
    episodes = config.episodes
    task = PusherTask(config)
    hub = CurriculumHub(curriculum, args.envs)
    envs = SubprocVecEnv([make_env(task, config, hub.client(i)) for i in range(args.envs)])
    envs.seed(args.seed)

    budget = 256 if args.smoke else 100 * episodes  # at most 100 steps per episode
    if args.algo == "ppo":
        model = PPO("MlpPolicy", envs, seed=args.seed, n_steps=64 if args.smoke else 1024)
    else:
        model = DQN(
            "MlpPolicy",
            envs,
            seed=args.seed,
            policy_kwargs={"net_arch": list(config.hidden)},
            learning_rate=config.lr,
            gamma=config.gamma,
            batch_size=64 if args.smoke else config.batch_size,
            buffer_size=10**6,
            learning_starts=64 if args.smoke else config.learning_starts,
            target_update_interval=config.target_period,
            exploration_fraction=0.25,  # 1.0 -> 0.1 over the first quarter of the budget
            exploration_final_eps=config.epsilon[1],
            max_grad_norm=config.grad_clip or 10.0,
        )
    sync = HubSync(hub)
    model.learn(total_timesteps=budget, callback=sync)
    print(f"trained {model.num_timesteps} steps, {curriculum.episode} episodes ({curriculum!r})")
    print(
        f"episodes ended in the workers: {sync.ended}, outcomes the curriculum got: "
        f"{curriculum.episode}"
    )
    envs.close()
    hub.close()

    env = task.env_factory(config, 0)
    res = run_episodes(
        Greedy(model, int(env.action_space.n)), env, task, 5 if args.smoke else 200, seed=12345
    )
    print(
        f"test success {res['successes']}/{res['total']} = {res['success_rate']:.3f} "
        f"[95 % {res['ci_low']:.3f}, {res['ci_high']:.3f}]"
    )


if __name__ == "__main__":
    main()
