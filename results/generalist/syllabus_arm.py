"""Train the generalist with Syllabus's Learnability choosing each episode's (map, band) task.

The run has the shipped generalist's settings (``config.json`` beside this script: 1000
generated maps, geodesic reward and observation, 120 000 env steps), with Syllabus
(``pip install -e ".[rl,syllabus]"``) in place of MLRN. The tasks are the 1000 maps times 5
equal-area bins of each map's total DLM (MLRN's bins). Syllabus's ``Learnability`` rates a task
by its last 10 training episodes (``TrainingOutcomes``; a task not yet played rates 0.5) and,
with ``sampling="dist"``, draws tasks in proportion to p(1 - p); it re-reads the rates every 10
episodes.

    python results/generalist/syllabus_arm.py runs/syl-geo-s0 --seed 0
    python results/generalist/syllabus_arm.py runs/syl-geo-s0          # again: resumes

Test it as any run: ``python results/generalist/transfer.py OUT --runs syl-geo=runs/syl-geo-s0``.
"""

from __future__ import annotations

import argparse
import json
import signal
from pathlib import Path

from dlmkit.envs.syllabus import Learnability, MapBands, TrainingOutcomes
from dlmkit.rl.config import DQNConfig
from dlmkit.rl.schedule import curriculum_seed
from dlmkit.rl.starts import ManyMapsTask
from dlmkit.rl.syllabus import SyllabusCurriculum
from dlmkit.rl.trainer import train

HERE = Path(__file__).resolve().parent
LABEL = "Syllabus:Learnability"  # config.json's curriculum: what chose the tasks
BANDS, WINDOW, INTERVAL = 5, 10, 10


def curriculum(config: DQNConfig, task: ManyMapsTask) -> SyllabusCurriculum:
    """Syllabus's Learnability over the run's (map, band) tasks, on a stream of the run's
    seed."""
    tasks = MapBands.of(task.source, bands=BANDS)
    space = tasks.task_space()
    learn = Learnability(
        TrainingOutcomes(space, window=WINDOW, untried=0.5),
        space,
        sampling="dist",
        eval_interval=INTERVAL,
    )
    return SyllabusCurriculum(
        learn,
        tasks,
        epsilon=config.epsilon,
        epsilon_episodes=config.epsilon_episodes,
        seed=curriculum_seed(config.seed),
    )


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="the run directory (an existing one resumes)")
    ap.add_argument("--seed", type=int, default=0, help="the run's seed (new runs)")
    ap.add_argument("--like", type=Path, default=HERE / "config.json", help="settings to copy")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # a kill keeps the checkpoint
    resume = (args.out / "checkpoint.pt").exists()
    if resume:
        config = DQNConfig.from_dict(json.loads((args.out / "config.json").read_text()))
    else:
        saved = DQNConfig.from_dict(json.loads(args.like.read_text()))
        config = saved.replace(curriculum=LABEL, seed=args.seed, progress=False)
    task = ManyMapsTask(config)
    try:
        result = train(
            None if resume else config,
            args.out,
            resume=resume,
            curriculum=curriculum(config, task),
            starts=task,
            env_factory=task.env_factory,
        )
    except KeyboardInterrupt:
        print(f"{args.out}: interrupted; run the same command to resume")
        raise SystemExit(130) from None
    state = "finished" if result.finished else "stopped"
    print(
        f"{result.out}: {state} after {result.episodes} episodes, {result.env_steps} env steps, "
        f"{result.wall_time / 60:.1f} min; recent success rate {result.success_rate:.2f}"
    )


if __name__ == "__main__":
    main()
