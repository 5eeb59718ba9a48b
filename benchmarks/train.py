"""Throughput of dlmkit's DQN loop against Stable-Baselines3's DQN, and the wall time until the
agent first reaches 80 % test success on the warehouse.

Throughput: the same pusher env (warehouse, the paper's env settings, uniform starts drawn by
the same DLM sampler), the same network (18-256-256-256-6, ReLU), batch 512, gamma 0.999,
Adam 1e-3, Huber loss, gradient clipping at 10 (SB3's defaults, set on our side too), no
double DQN, epsilon fixed at 0.1, one update every 1 and every 4 env steps, one torch thread.
Each measurement runs in a fresh subprocess (so that thread, denormal and allocator state do
not leak between them), alternating ours and SB3's, ``--repeats`` times; the reported number is
the median.

Usage::

    python benchmarks/train.py                 # throughput table (about 4 min on 2 cores)
    python benchmarks/train.py --first-80 --seed 3   # also the wall time to 80 % test
                                                     # success (a tuned NC run, ~7 min)
    python benchmarks/train.py --steps 2000 --repeats 1    # quicker, noisier

SB3 is needed only here: ``pip install "stable-baselines3>=2.3"``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LEARNING_STARTS = 1000


def _common(train_every: int) -> dict:
    return dict(
        hidden=(256, 256, 256),
        batch_size=512,
        gamma=0.999,
        lr=1e-3,
        loss="huber",
        grad_clip=10.0,
        double_dqn=False,
        learning_starts=LEARNING_STARTS,
        buffer_size=1_000_000,
        train_every=train_every,
        target_unit="updates",
        target_period=max(1, 1000 // train_every),
        epsilon=(0.1, 0.1),
        epsilon_source="run",
        threads=1,
        progress=False,
        checkpoint_every=10**6,
    )


def measure_ours(train_every: int, steps: int, cache: bool = True) -> dict:
    """Steps/s and updates/s of dlmkit's loop (training time only, set-up excluded)."""
    from dlmkit.rl.settings import setting
    from dlmkit.rl.trainer import train

    cfg = setting(
        "paper", curriculum="NC", episodes=10_000, target_cache=cache, **_common(train_every)
    )
    marks = []

    def mark(row: dict) -> bool:
        # Rates are taken from the first episode end after learning started to the last one.
        if row["updates"] > 0:
            marks.append((row["env_steps"], row["updates"], row["wall_time"]))
        return row["env_steps"] < steps

    with tempfile.TemporaryDirectory() as d:
        train(cfg, Path(d) / "run", callback=mark)
    (s0, u0, t0), (s1, u1, t1) = marks[0], marks[-1]
    return {"env_steps": s1 - s0, "updates": u1 - u0, "wall": t1 - t0}


def measure_sb3(train_every: int, steps: int) -> dict:
    """The same for SB3's DQN on the same env with the same start sampler."""
    import torch
    from stable_baselines3 import DQN

    from dlmkit.curriculum import NoCurriculum
    from dlmkit.envs.curriculum import CurriculumWrapper
    from dlmkit.rl.settings import setting
    from dlmkit.rl.starts import PusherTask

    torch.set_num_threads(1)
    c = _common(train_every)
    cfg = setting("paper", curriculum="NC")
    task = PusherTask(cfg)
    env = CurriculumWrapper(task.env_factory(cfg), task.sampler, NoCurriculum(episodes=10**6))
    model = DQN(
        "MlpPolicy",
        env,
        learning_rate=c["lr"],
        buffer_size=c["buffer_size"],
        learning_starts=LEARNING_STARTS,
        batch_size=c["batch_size"],
        gamma=c["gamma"],
        train_freq=train_every,
        gradient_steps=1,
        target_update_interval=1000,
        exploration_initial_eps=0.1,
        exploration_final_eps=0.1,
        max_grad_norm=c["grad_clip"],
        policy_kwargs={"net_arch": [256, 256, 256]},
        device="cpu",
        seed=0,
        verbose=0,
    )
    from stable_baselines3.common.callbacks import BaseCallback

    class Mark(BaseCallback):
        """Starts the clock when learning starts, as on our side."""

        start = None

        def _on_step(self) -> bool:
            if self.start is None and self.model._n_updates > 0:
                self.start = (self.num_timesteps, self.model._n_updates, time.perf_counter())
            return True

    cb = Mark()
    model.learn(total_timesteps=steps, callback=cb)
    s0, u0, t0 = cb.start
    return {
        "env_steps": model.num_timesteps - s0,
        "updates": model._n_updates - u0,
        "wall": time.perf_counter() - t0,
    }


def throughput(steps: int, repeats: int) -> list[dict]:
    rows = []
    for k in (1, 4):
        n = LEARNING_STARTS + steps * k  # about the same wall time for both update rates
        runs = {"dlmkit": [], "nocache": [], "sb3": []}
        for _ in range(repeats):
            for who in runs:
                out = subprocess.run(
                    [sys.executable, __file__, "--_child", who, str(k), str(n)],
                    capture_output=True,
                    text=True,
                )
                if out.returncode != 0:  # say why, not only that the child failed
                    tail = (out.stderr.strip().splitlines() or ["no output"])[-1]
                    sys.exit(f"benchmarks/train.py: the {who} measurement failed: {tail}")
                runs[who].append(json.loads(out.stdout.strip().splitlines()[-1]))
        row = {"train_every": k}
        for who, rs in runs.items():
            row[f"{who}_steps_s"] = statistics.median(r["env_steps"] / r["wall"] for r in rs)
            row[f"{who}_updates_s"] = statistics.median(r["updates"] / r["wall"] for r in rs)
        row["ratio"] = row["dlmkit_steps_s"] / row["sb3_steps_s"]
        row["ratio_nocache"] = row["nocache_steps_s"] / row["sb3_steps_s"]
        rows.append(row)
    return rows


def first_80(episodes: int, seed: int) -> dict:
    """Wall time until the greedy policy first passes 80 % on 50 test starts anywhere on the
    warehouse (the paper's test), tuned setting with the paper's reward and observation (those
    of the 8-seed NC runs in docs/experiments.md), no curriculum, a test every 50 episodes."""
    from dlmkit.rl.settings import setting
    from dlmkit.rl.trainer import train

    cfg = setting(
        "tuned",
        curriculum="NC",
        reward="euclidean",
        observation="paper",
        episodes=episodes,
        seed=seed,
        eval_every=50,
        eval_episodes=50,
        progress=False,
    )
    with tempfile.TemporaryDirectory() as d:
        res = train(cfg, Path(d) / "run", callback=None)
        return {"first_80": res.first_80, "episodes": res.episodes, "wall": res.wall_time}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--steps",
        type=int,
        default=3000,
        help="env steps per measurement at one update per step (x4 at one per 4)",
    )
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument(
        "--first-80",
        action="store_true",
        help="also train (tuned, NC, warehouse) and report the first 80 %% test success",
    )
    p.add_argument("--first-80-episodes", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--_child", nargs=3, help=argparse.SUPPRESS)
    a = p.parse_args()
    if a._child:
        who, k, n = a._child[0], int(a._child[1]), int(a._child[2])
        if who == "sb3":
            print(json.dumps(measure_sb3(k, n)))
        else:
            print(json.dumps(measure_ours(k, n, cache=who == "dlmkit")))
        return
    import importlib.util

    if importlib.util.find_spec("stable_baselines3") is None:
        sys.exit(
            "benchmarks/train.py measures beside Stable-Baselines3, which is not installed: "
            'pip install -e ".[rl,bench]"'
        )
    print(
        f"# {a.steps} / {4 * a.steps} env steps per measurement, {a.repeats} repeats, "
        "1 torch thread, medians"
    )
    print(
        "| updates | dlmkit steps/s (updates/s) | without target cache | SB3 | ratio | "
        "ratio without cache |"
    )
    print("|---|---|---|---|---|---|")
    for r in throughput(a.steps, a.repeats):
        print(
            f"| every {r['train_every']} | {r['dlmkit_steps_s']:.0f} "
            f"({r['dlmkit_updates_s']:.0f}) | {r['nocache_steps_s']:.0f} "
            f"({r['nocache_updates_s']:.0f}) | {r['sb3_steps_s']:.0f} "
            f"({r['sb3_updates_s']:.0f}) | {r['ratio']:.2f}x | {r['ratio_nocache']:.2f}x |",
            flush=True,
        )
    if a.first_80:
        r = first_80(a.first_80_episodes, a.seed)
        f = r["first_80"]
        if f is None:
            print(
                f"first 80 % test success: not reached in {r['episodes']} episodes "
                f"({r['wall'] / 60:.1f} min)"
            )
        else:
            print(
                f"first 80 % test success: {f['wall_time'] / 60:.1f} min of training "
                f"(episode {f['episode']}, {f['env_steps']} env steps, rate "
                f"{f['success_rate']:.2f})"
            )


if __name__ == "__main__":
    main()
