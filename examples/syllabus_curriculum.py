"""Syllabus's Learnability curriculum choosing the map and the DLM band of each episode.

The tasks are (map, band): a map of a generated family and one of the equal-area bins of its
total DLM. The env is dlmkit's pusher in Syllabus's task interface (``PusherTaskWrapper``):
``reset(new_task=...)`` draws the start in that band of that map. Syllabus's ``Learnability``
(SFL's p(1 - p), https://arxiv.org/abs/2408.15099) measures each task's success rate with its
own rollouts of the greedy policy (``GreedyEvaluator`` over ``GymnasiumEvaluationWrapper``
envs, every task in turn) and samples the tasks it rates most learnable. The learner is a
plain one-step DQN loop on dlmkit's agent and replay.

    pip install -e ".[rl,syllabus]"
    python examples/syllabus_curriculum.py                    # 4 rooms x 3 bands, 300 episodes
    python examples/syllabus_curriculum.py --maps shelves:3@2 --bands 4
    python examples/syllabus_curriculum.py --smoke            # a few short episodes, seconds

It prints every episode's task and, at the end, each task's success rate at the last
evaluation and the probability Learnability gives it now.
"""

from __future__ import annotations

import argparse

import numpy as np

from dlmkit.envs.syllabus import GreedyEvaluator, Learnability, PusherTaskWrapper, evaluation_envs
from dlmkit.rl.dqn import DQNAgent
from dlmkit.rl.replay import ReplayBuffer
from dlmkit.rl.settings import setting
from dlmkit.rl.starts import ManyMapsTask


def episode(env, agent, replay, task, epsilon, rng, learn_after):
    """One training episode of ``task``: act, step, store, learn. (return, steps, success)."""
    obs, _ = env.reset(new_task=task)
    ret, steps, done = 0.0, 0, False
    while not done:
        action = int(agent.act(obs[None], np.array([epsilon]), rng)[0])
        nxt, reward, terminated, truncated, info = env.step(action)
        replay.add(obs, action, reward, nxt, terminated)
        if len(replay) >= learn_after:
            agent.update(replay)
            if agent.updates % agent.config.target_period == 0:
                agent.sync_target()
        obs, ret, steps, done = nxt, ret + reward, steps + 1, terminated or truncated
    return ret, steps, bool(terminated and info["is_success"])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--maps", default="rooms:4@1", help="a family spec, folder or files")
    ap.add_argument("--bands", type=int, default=3, help="equal-area bins of the total DLM")
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--eval-every", type=int, default=30, help="episodes between evaluations")
    ap.add_argument("--eval-rounds", type=int, default=2, help="test episodes per task")
    ap.add_argument("--topk", type=int, default=4, help="Learnability's most learnable tasks")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--smoke", action="store_true", help="a few short episodes, for the tests")
    args = ap.parse_args(argv)
    episodes, steps, every, rounds = args.episodes, 100, args.eval_every, args.eval_rounds
    if args.smoke:
        episodes, steps, every, rounds = 6, 8, 3, 1

    config = setting(
        "tuned",
        maps=(args.maps,),
        max_steps=steps,
        hidden=(64, 64),
        batch_size=32,
        target_period=200,
        fused_adam=False,  # the fused kernel loads torch's compiler first: seconds, for a tiny net
        seed=args.seed,
    )
    task = ManyMapsTask(config)  # the maps, their DLMs (cached on disk) and the pusher env

    def make_env():
        return PusherTaskWrapper(task.env_factory(config), task.source, bands=args.bands)

    env = make_env()
    space = env.task_space
    n_tasks = space.num_tasks
    agent = DQNAgent(int(np.prod(env.observation_space.shape)), 6, config, seed=args.seed)
    replay = ReplayBuffer(int(np.prod(env.observation_space.shape)), 100_000)

    np.random.seed(args.seed)  # Syllabus samples tasks with NumPy's global generator
    evaluator = GreedyEvaluator(
        agent.q, task_space=space, eval_envs=evaluation_envs(make_env, space, seed=args.seed)
    )
    curriculum = Learnability(
        evaluator,
        space,
        sampling="topk",
        topk=min(args.topk, n_tasks),
        learnable_prob=0.8,  # the rest uniform over every task
        eval_interval=every,
        eval_eps=rounds * n_tasks,  # every task `rounds` times, in turn
    )
    print(
        f"Syllabus Learnability on {env.tasks.maps} maps x {args.bands} bands = {n_tasks} tasks, "
        f"top {curriculum.k} sampled with share {curriculum.learnable_prob}, evaluated every "
        f"{every} episodes ({rounds * n_tasks} test episodes)"
    )
    rng = np.random.default_rng(args.seed)
    learn_after = 16 if args.smoke else config.learning_starts
    env.reset(seed=args.seed)  # seeds the start draws; the first task comes next
    for k in range(episodes):
        t = int(curriculum.sample(k=1)[0])
        epsilon = max(0.1, 1.0 - 0.9 * k / max(episodes // 2, 1))
        ret, n, success = episode(env, agent, replay, t, epsilon, rng, learn_after)
        curriculum.update_task_progress(t, float(success))
        curriculum.update_on_episode(ret, n, t, float(success))
        print(
            f"episode {k + 1}: {env.tasks.name(t)}, {n} steps, "
            f"{'success' if success else 'no success'}, epsilon {epsilon:.2f}"
        )

    p = curriculum._sample_distribution()  # Syllabus's own distribution over the tasks
    print(f"DQN updates: {agent.updates}")
    print(
        f"evaluations: {evaluator.evaluations} ({evaluator.episodes} test episodes, the first "
        "before any training)"
    )
    print(f"{'task':40s} success  probability")
    for i in range(n_tasks):
        print(f"{env.tasks.name(i):40s} {curriculum.task_rates[i]:7.2f}  {p[i]:11.3f}")
    env.close()
    task.source.close()


if __name__ == "__main__":
    main()
