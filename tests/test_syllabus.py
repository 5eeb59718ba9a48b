"""Syllabus interop (extra ``syllabus``): the (map, band) task space, the pusher as a Syllabus
task env, Syllabus's Learnability with its rollouts and with training outcomes, and a Syllabus
curriculum driving dlmkit's trainer; on the real env, the real trainer and two tiny maps."""

from __future__ import annotations

import csv
import json
import signal
import time
import warnings
from collections import Counter

import numpy as np
import pytest

pytest.importorskip("syllabus")
torch = pytest.importorskip("torch")
pytest.importorskip("pymunk")
pytest.importorskip("dlmkit.envs.syllabus")  # before syllabus: it keeps numpy's error state

from syllabus.core import GymnasiumSyncWrapper, make_multiprocessing_curriculum  # noqa: E402
from syllabus.curricula import DomainRandomization  # noqa: E402
from syllabus.curricula import Learnability as PlainLearnability  # noqa: E402
from syllabus.task_space import MultiDiscreteTaskSpace  # noqa: E402

from dlmkit.curriculum import Curriculum  # noqa: E402
from dlmkit.envs.syllabus import (  # noqa: E402
    GreedyEvaluator,
    Learnability,
    MapBands,
    PusherTaskWrapper,
    TrainingOutcomes,
    evaluation_envs,
)
from dlmkit.errors import ConfigError  # noqa: E402
from dlmkit.rl.settings import setting  # noqa: E402
from dlmkit.rl.starts import ManyMapsTask  # noqa: E402
from dlmkit.rl.syllabus import SyllabusCurriculum  # noqa: E402
from dlmkit.rl.trainer import train  # noqa: E402
from tests.test_many_maps import write_two_maps  # noqa: E402


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    """Two tiny map files in a folder, with a DLM cache of their own."""
    root = tmp_path_factory.mktemp("syllabus")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("DLMKIT_CACHE", str(root / "cache"))
        write_two_maps(root / "maps")
        yield root / "maps"


def config(maps, **changes):
    base = dict(
        maps=(str(maps),),
        episodes=6,
        hidden=(16, 16),
        batch_size=16,
        learning_starts=16,
        threads=1,
        progress=False,
        checkpoint_every=2,
        buffer_size=2000,
        max_steps=12,
        seed=3,
    )
    return setting("tuned", **{**base, **changes})


@pytest.fixture(scope="module")
def task(maps):
    return ManyMapsTask(config(maps))


def wrapper(task, bands=3, mode="value", **env):
    return PusherTaskWrapper(
        task.env_factory(config(task.config.maps[0], **env)), task.source, bands=bands, mode=mode
    )


def test_task_indices_are_syllabus_flat_encoding():
    tasks, space = MapBands(3, 4), MultiDiscreteTaskSpace([3, 4], flatten=True)
    assert space.num_tasks == tasks.size == 12
    for i, pair in enumerate(space.tasks):
        assert tuple(space.decode(i)) == tasks.task(i) == pair
        assert int(space.encode(pair)) == tasks.index(*pair) == tasks.encode(pair) == i
    assert tasks.band_index(tasks.band(3)) == 3
    for bad in (12, -1, (3, 0), (0, 4), "a", (0.5, 1)):
        with pytest.raises(ConfigError):
            tasks.encode(bad)


def test_the_wrapper_draws_the_start_in_the_map_and_band_of_its_task(task):
    env = wrapper(task)
    for m in range(2):
        for b in range(3):
            _, info = env.reset(seed=m * 3 + b, new_task=(m, b))
            start = env.unwrapped.task
            assert start.map is task.source.map(m) and env.unwrapped.map is start.map
            assert b / 3 <= task.source.difficulty(start) <= (b + 1) / 3
            assert info["task"] == env.tasks.index(m, b) and env.task == (m, b)
            assert (info["map_index"], info["band_index"], info["task_completion"]) == (m, b, 0.0)
    # Syllabus's TaskWrapper would take the seed as the next task; here it seeds the draw
    _, a = env.reset(seed=7)
    pose = env.unwrapped.task.object_pose
    _, b = env.reset(seed=7)
    assert a["task"] == b["task"] == 5 and env.unwrapped.task.object_pose == pose
    _, c = env.reset(seed=8)
    assert env.unwrapped.task.object_pose != pose and c["task"] == 5
    with pytest.raises(ConfigError, match="new_task"):
        env.reset(options={"band": (0.0, 0.5)})


def test_completion_is_1_on_success_and_minus_1_at_any_other_end(task):
    env = wrapper(task, max_steps=2, stall_steps=None)
    env.reset(seed=0, new_task=(0, 2))
    completions = []
    for _ in range(2):
        _, _, terminated, truncated, info = env.step(0)
        completions.append((terminated, truncated, info["task_completion"], info["task"]))
    assert completions == [(False, False, 0.0, 2), (False, True, -1.0, 2)]
    near = wrapper(task, d_success=20.0)  # every start is within reach of the goal
    near.reset(seed=0, new_task=(1, 0))
    _, _, terminated, _, info = near.step(0)
    assert terminated and info["is_success"] and info["task_completion"] == 1.0


def test_syllabus_sync_wrapper_hands_out_the_tasks_and_gets_each_episode_back(task):
    inner = wrapper(task, bands=2, max_steps=3, stall_steps=None)
    space, seen = inner.task_space, []

    class Recorded(DomainRandomization):
        def update_on_episode(self, episode_return, length, task, progress, env_id=None):
            seen.append((length, int(task), progress))
            super().update_on_episode(episode_return, length, task, progress, env_id)

    handler = signal.getsignal(signal.SIGINT)
    curriculum = make_multiprocessing_curriculum(Recorded(space))  # a thread; it takes SIGINT
    try:
        env = GymnasiumSyncWrapper(inner, space, curriculum.components)
        played = []
        for _ in range(3):
            _, info = env.reset()
            steps, done = 0, False
            while not done:
                _, _, terminated, truncated, info = env.step(0)
                steps, done = steps + 1, terminated or truncated
            played.append((steps, int(info["task"]), 1.0 if info["is_success"] else -1.0))
            assert inner.task == inner.tasks.task(played[-1][1])
        for _ in range(100):  # the curriculum's thread reads the updates
            if len(seen) == 3:
                break
            time.sleep(0.05)
    finally:
        curriculum.stop()
        signal.signal(signal.SIGINT, handler)
    assert seen == played


class Constant(torch.nn.Module):
    """Q-values that always prefer action 0."""

    def forward(self, x):
        return torch.nn.functional.one_hot(torch.zeros(len(x), dtype=torch.long), 6).float()


def test_syllabus_rollouts_measure_every_task_and_learnability_samples(task):
    def make():
        return wrapper(task, bands=2, mode="quantile", d_success=20.0)

    space = make().task_space
    ev = GreedyEvaluator(Constant(), task_space=space, eval_envs=evaluation_envs(make, space))
    _, rates, final, _ = ev.evaluate_agent(8)  # every task twice, each a success
    assert isinstance(rates, np.ndarray) and rates.tolist() == final.tolist() == [1.0] * 4
    assert (ev.evaluations, ev.episodes) == (1, 8)
    np.random.seed(0)
    c = Learnability(ev, space, sampling="dist", eval_interval=2, eval_eps=4)
    drawn = [int(c.sample(k=1)[0]) for _ in range(5)]  # plain Syllabus raises under NumPy 2
    assert set(drawn) <= set(range(4)) and ev.evaluations == 2
    assert np.isclose(sum(c._sample_distribution()), 1.0)
    with pytest.raises(ConfigError, match="bind"):
        GreedyEvaluator(task_space=space, eval_envs=evaluation_envs(make, space)).evaluate_agent(1)


def learnability(tasks, **kw):
    space = tasks.task_space()
    kw = {"sampling": "dist", "eval_interval": 1, **kw}
    return Learnability(TrainingOutcomes(space), space, **kw)


def test_band_and_next_map_read_one_task_from_a_stream_of_its_own():
    tasks = MapBands(2, 3)
    c = SyllabusCurriculum(learnability(tasks), tasks, seed=1)
    other = SyllabusCurriculum(learnability(tasks), tasks, seed=1)
    assert isinstance(c, Curriculum)  # dlmkit's protocol, which the trainer drives
    np.random.seed(5)
    before = np.random.get_state()[1].copy()
    pairs = []
    for k in range(6):  # the trainer's order, and the other
        if k % 2:
            m, band = c.next_map(), c.band()
        else:
            band, m = c.band(), c.next_map()
        pairs.append((m, tasks.band_index(band)))
        c.update(k % 3 == 0, band, map_index=m)
    assert np.array_equal(np.random.get_state()[1], before)  # NumPy's global stream untouched
    for m, b in pairs:  # same seed, same tasks, whatever else drew meanwhile
        np.random.random(3)
        assert (other.next_map(), other.tasks.band_index(other.band())) == (m, b)
        other.update(False, tasks.band(b), map_index=m)
    outcomes = c.curriculum.evaluator
    assert sum(len(o) for o in outcomes.state()) == 6 and c.episode == 6
    m, b = pairs[0]
    assert outcomes.state()[tasks.index(m, b)][0] == 1
    # restored from JSON, it goes on as the original does
    saved = json.loads(json.dumps(c.state_dict()))
    again = SyllabusCurriculum(learnability(tasks), tasks, seed=99)
    again.load_state_dict(saved)
    assert [again.band() for _ in range(4)] == [c.band() for _ in range(4)]
    assert np.allclose(again.probabilities(), c.probabilities())


def test_an_outcome_without_its_map_is_credited_to_the_oldest_task_of_its_band():
    tasks = MapBands(2, 1)
    c = SyllabusCurriculum(learnability(tasks), tasks, seed=0)
    (band, first), (_, second) = [(c.band(), c.next_map()) for _ in range(2)]  # two envs
    c.update(True, band)  # band [0, 1) both: the older one
    assert c.curriculum.evaluator.state()[first] == [1]
    c.update(False, band)
    assert c.curriculum.evaluator.state()[second][-1] == 0
    c.band()  # this task's map is never read: its outcome may belong to another map
    with pytest.warns(UserWarning, match="next_map"):
        c.update(True)


def test_bad_syllabus_curricula_are_refused_or_warned_about():
    tasks = MapBands(2, 2)
    space = tasks.task_space()
    with pytest.raises(ConfigError, match="dlmkit.envs.syllabus.Learnability"):
        SyllabusCurriculum(PlainLearnability(TrainingOutcomes(space), space), tasks)
    with pytest.raises(ConfigError, match="4 tasks"):
        SyllabusCurriculum(learnability(MapBands(2, 2)), MapBands(3, 2))
    with pytest.raises(ConfigError, match="Syllabus curriculum"):
        SyllabusCurriculum(object(), tasks)
    with pytest.warns(UserWarning, match="uniform"):
        SyllabusCurriculum(Learnability(TrainingOutcomes(space), space), tasks)  # topk=1000


def test_the_trainer_plays_the_maps_and_bands_syllabus_picks_and_resumes(maps, task, tmp_path):
    tasks = MapBands.of(task.source, bands=2)
    names = [task.source.map(i).name for i in range(2)]

    def curriculum():
        space = tasks.task_space()
        learn = Learnability(
            TrainingOutcomes(space), space, topk=2, learnable_prob=0.8, eval_interval=2
        )
        return SyllabusCurriculum(learn, tasks, seed=0)

    c, out = curriculum(), tmp_path / "run"
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # every outcome's map was the one played
        train(
            config(maps, episodes=6),
            out,
            curriculum=c,
            starts=task,
            env_factory=task.env_factory,
        )
    with open(out / "log.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    played = Counter(
        tasks.index(
            names.index(r["map"]),
            tasks.band_index((float(r["band_low"]), float(r["band_high"]))),
        )
        for r in rows
    )
    credited = {i: len(o) for i, o in enumerate(c.curriculum.evaluator.state()) if o}
    assert len(rows) == 6 and played == credited
    state = torch.load(out / "checkpoint.pt", weights_only=False)["curriculum"]
    assert state["type"] == "SyllabusCurriculum" and state["episode"] == 6
    resumed = curriculum()
    train(
        None,
        out,
        resume=True,
        episodes=8,
        curriculum=resumed,
        starts=task,
        env_factory=task.env_factory,
    )
    assert resumed.episode == 8
    assert sum(len(o) for o in resumed.curriculum.evaluator.state()) == 8


def test_importing_syllabus_through_dlmkit_leaves_numpys_error_state_alone():
    import subprocess
    import sys

    code = (
        "import numpy as np; before = np.geterr(); import dlmkit.rl.syllabus; "
        "import syllabus.curricula; assert np.geterr() == before, np.geterr()"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-500:]


def test_a_process_that_imports_syllabus_through_dlmkit_ends_without_a_leaked_block():
    import subprocess
    import sys

    def stderr(code):
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert run.returncode == 0, run.stderr[-500:]
        return run.stderr

    leak = "leaked shared_memory"
    assert leak in stderr("import syllabus.core")  # Syllabus alone leaves its counter's block
    assert leak not in stderr("import dlmkit.envs.syllabus")
    assert leak not in stderr("import dlmkit.rl.syllabus; import syllabus.curricula")


def test_the_generalists_syllabus_arm_trains_with_its_label_and_resumes(maps, tmp_path):
    import subprocess
    import sys

    from tests.conftest import ROOT

    like = tmp_path / "like.json"
    cfg = config(maps, episodes=None, env_steps=60, max_steps=12)
    like.write_text(json.dumps(cfg.to_dict()))
    script = ROOT / "results" / "generalist" / "syllabus_arm.py"
    out = tmp_path / "run"

    def arm(*args):
        return subprocess.run(
            [sys.executable, script, out, *args], capture_output=True, text=True, timeout=300
        )

    first = arm("--seed", "4", "--like", like)
    assert first.returncode == 0, first.stderr
    saved = json.loads((out / "config.json").read_text())
    assert saved["curriculum"] == "Syllabus:Learnability" and saved["seed"] == 4
    rows = list(csv.DictReader(open(out / "log.csv", newline="")))
    assert int(rows[-1]["env_steps"]) == 60 and 1 <= len({r["map"] for r in rows}) <= 2
    state = torch.load(out / "checkpoint.pt", weights_only=False)["curriculum"]
    assert state["type"] == "SyllabusCurriculum" and state["episode"] == len(rows)
    again = arm()  # an existing run: resumed from its checkpoint, finished, nothing added
    assert again.returncode == 0 and "finished" in again.stdout
    assert len(list(csv.DictReader(open(out / "log.csv", newline="")))) == len(rows)
