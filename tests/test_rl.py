"""The DQN trainer (dlmkit.rl) on a tiny fake env: learning, exact resume, the curriculum's view,
NaN handling; and the train / eval commands on a tiny map with the real pusher env."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
gymnasium = pytest.importorskip("gymnasium")

from dlmkit.curriculum import NoCurriculum  # noqa: E402
from dlmkit.rl.config import DQNConfig  # noqa: E402
from dlmkit.rl.dqn import DQNAgent, NonFiniteLossError  # noqa: E402
from dlmkit.rl.evaluation import run_episodes, wilson_interval  # noqa: E402
from dlmkit.rl.replay import ReplayBuffer  # noqa: E402
from dlmkit.rl.settings import setting  # noqa: E402
from dlmkit.rl.trainer import train  # noqa: E402

REAL_EPISODES = 60  # training episodes of the test on the real env
MAX_D = 2.0  # fake task: distance range of the starts (m)
STEP = 0.1


class LinePush(gymnasium.Env):
    """A 1-D stand-in for the pusher: the object sits ``d`` metres from the goal; action 0
    pushes it 0.1 m closer, action 1 0.1 m away, actions 2-5 hit a wall (``collision``).
    Success (+1, terminated) below 0.15 m; shaping 0.5 * (decrease of d); 20 steps at most.
    ``reset(options={"object_pose": (d, 0, 0)})`` places it."""

    metadata = {"render_modes": []}

    def __init__(self, nan_reward: bool = False, interrupt_at: int | None = None):
        self.observation_space = gymnasium.spaces.Box(-5, 5, (4,), np.float32)
        self.action_space = gymnasium.spaces.Discrete(6)
        self.nan_reward = nan_reward
        self.interrupt_at = interrupt_at
        self.total_steps = 0

    def _obs(self):
        noise = self.np_random.normal(0, 0.01)  # uses the env's stream, as real envs may
        return np.array([self.d, self.d * self.d, 1.0, noise], np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.d = float((options or {}).get("object_pose", (1.0, 0, 0))[0])
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.total_steps += 1
        if self.interrupt_at is not None and self.total_steps == self.interrupt_at:
            raise KeyboardInterrupt  # as if Ctrl-C arrived in the middle of an episode
        self.t += 1
        old = self.d
        self.d += -STEP if action == 0 else STEP if action == 1 else 0.0
        self.d = min(max(self.d, 0.0), 3.0)
        success = self.d < 0.15
        reward = 1.0 if success else 0.5 * (old - self.d)
        if self.nan_reward:
            reward = math.nan
        truncated = not success and self.t >= 20
        info = {
            "is_success": success,
            "collision": action >= 2,
            "robot_travel": 0.0,
            "object_travel": abs(old - self.d),
        }
        return self._obs(), reward, success, truncated, info


class LineStarts:
    """Band b of the difficulty axis = distance b * MAX_D from the goal (at least 0.2 m)."""

    def draw(self, band, layer, mode, rng):
        lo, hi = band
        return {"object_pose": (max(0.2, rng.uniform(lo, hi) * MAX_D), 0.0, 0.0)}

    def difficulty(self, options):
        return options["object_pose"][0] / MAX_D


class Recorder:
    """A curriculum that passes everything to NoCurriculum and remembers each outcome."""

    def __init__(self, episodes):
        self.inner = NoCurriculum(episodes=episodes)
        self.layer, self.mode = self.inner.layer, self.inner.mode
        self.outcomes = []

    def band(self):
        return (0.1, 0.25)

    def update(self, success, band=None):
        self.outcomes.append((bool(success), band))
        self.inner.update(success, band)

    def __getattr__(self, name):
        return getattr(self.inner, name)


def small_config(**changes) -> DQNConfig:
    base = dict(
        curriculum="NC",
        episodes=40,
        hidden=(32, 32),
        batch_size=32,
        learning_starts=64,
        gamma=0.9,
        lr=3e-3,
        target_unit="updates",
        target_period=50,
        epsilon_source="run",
        epsilon_episodes=25,
        epsilon=(1.0, 0.05),
        threads=1,
        progress=False,
        checkpoint_every=5,
        buffer_size=10_000,
    )
    base.update(changes)
    return setting("paper", **base)


def fake_factory(**env_kwargs):
    return lambda config, index: LinePush(**env_kwargs)


def read_log(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# -- pieces -------------------------------------------------------------------------------------


def test_config_round_trip_and_settings():
    cfg = setting("tuned", seed=4, hidden="64 64")
    assert cfg.hidden == (64, 64) and cfg.seed == 4 and cfg.gamma == 0.95
    assert DQNConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    paper = setting("paper")
    assert (
        paper.gamma,
        paper.lr,
        paper.batch_size,
        paper.buffer_size,
        paper.target_period,
        paper.target_unit,
        paper.hidden,
    ) == (0.999, 1e-3, 512, 10**7, 20, "episodes", (256, 256, 256))


def test_the_settings_table_in_the_docs_matches_the_code():

    from dlmkit.rl.settings import TUNED_DEVIATIONS

    defaults = {name: f.default for name, f in DQNConfig.flat_fields().items()}
    text = (Path(__file__).parent.parent / "docs" / "train.md").read_text()
    rows = [line.split(" | ") for line in text.splitlines() if line.startswith("| `")]
    table = {r[0].strip("|` "): (r[1], r[2]) for r in rows if len(r) > 3}
    for name, value, _ in TUNED_DEVIATIONS:
        assert table.get(name) == (repr(defaults[name]), repr(value)), name
        assert getattr(setting("tuned"), name) == value != getattr(setting("paper"), name)


def test_package_names_are_the_functions_even_after_their_modules_are_imported():
    import types

    import dlmkit.rl
    import dlmkit.rl.evaluation  # noqa: F401
    import dlmkit.rl.trainer  # noqa: F401

    for name in dlmkit.rl.__all__:
        assert not isinstance(getattr(dlmkit.rl, name), types.ModuleType), name


def test_config_rejects_bad_values():
    from dlmkit.errors import ConfigError

    with pytest.raises(ConfigError, match="config.gamma"):
        setting("paper", gamma=1.5)
    with pytest.raises(ConfigError, match="loss"):
        setting("paper", loss="l1")
    with pytest.raises(ConfigError, match="unknown"):
        DQNConfig.from_dict({"gama": 0.9})
    with pytest.raises(ConfigError, match="config.wall_band"):
        setting("paper", wall_band=-0.1)
    with pytest.raises(ConfigError, match="config.epsilon_fraction"):
        setting("paper", epsilon_fraction=0.0)


def test_epsilon_fraction_runs_the_decay_faster_then_holds():
    from dlmkit.curriculum import preset
    from dlmkit.rl.schedule import epsilon_at

    for source, make in (("curriculum", lambda: preset("PP1")), ("run", lambda: None)):
        full = setting("paper", epsilon_source=source, epsilon_episodes=500)
        half = full.replace(epsilon_fraction=0.5)
        cur_full, cur_half = make(), make()
        eps_full, eps_half = [], []
        for k in range(500):
            eps_full.append(epsilon_at(full, cur_full, k))
            eps_half.append(epsilon_at(half, cur_half, k))
            for c in (cur_full, cur_half):
                if c is not None:
                    c.update(False)
        assert eps_full[0] == eps_half[0] == 1.0
        assert eps_full[-1] == pytest.approx(0.1) and eps_half[-1] == pytest.approx(0.1)
        assert eps_half[250:] == pytest.approx([0.1] * 250)  # held after half the decay
        assert eps_half[100] == pytest.approx(eps_full[200], abs=2e-3)  # twice as fast


def test_task_dlm_uses_the_configs_wall_band():
    from dlmkit.rl.starts import PusherTask

    task = PusherTask(setting("paper", map="room", wall_band=0.2))
    assert task.dlm.options.wall_band == 0.2
    rng = np.random.default_rng(0)
    wall = task.map.boundary_polygon.exterior
    for _ in range(50):
        pose = task.draw((0.0, 1.0), "total", "value", rng)["object_pose"]
        assert wall.distance(task.map.object.geometry(*pose)) >= 0.2 - 1e-6


@pytest.mark.parametrize("n", [1, 3, 5])
def test_n_step_transitions_match_a_direct_sum(n):
    """Two episodes (one terminated, one truncated) against sums written out per step."""
    from dlmkit.rl.replay import NStepWriter

    gamma = 0.9
    rng = np.random.default_rng(n)
    buf, writer = ReplayBuffer(1, capacity=64), NStepWriter(n, gamma)
    expected = []
    for length, terminal in ((7, True), (4, False)):
        rewards = rng.normal(size=length)
        for t in range(length):
            end = t == length - 1
            writer.push(
                buf,
                np.array([t], np.float32),
                t % 6,
                rewards[t],
                np.array([t + 1], np.float32),
                terminated=terminal and end,
                ended=end,
            )
        for t in range(length):
            k = min(n, length - t)
            ret = sum(gamma**j * rewards[t + j] for j in range(k))
            expected.append((t, ret, t + k, terminal and t + k == length, k))
    assert len(buf) == len(expected) == 11
    for row, (t, ret, nxt, done, k) in enumerate(expected):
        assert buf.obs[row, 0] == t and buf.next_obs[row, 0] == nxt
        assert buf.reward[row] == pytest.approx(ret, abs=1e-5)
        assert bool(buf.done[row]) == done and buf.steps[row] == k


def test_replay_grows_contiguously_and_wraps():
    buf = ReplayBuffer(3, capacity=10, initial=2)
    for k in range(13):
        buf.add(
            np.full(3, k, np.float32), k % 6, float(k), np.full(3, k + 1, np.float32), k % 5 == 0
        )
    assert len(buf) == 10 and buf.allocated == 10 and buf.added == 13
    assert buf.obs.flags["C_CONTIGUOUS"]
    # the three oldest were overwritten by 10, 11, 12
    assert sorted(buf.reward.tolist()) == [float(k) for k in range(3, 13)]
    # a chunk copy reloads to the same contents
    other = ReplayBuffer(3, capacity=10, initial=2)
    other.load_chunk(buf.chunk(3, 13))
    assert np.array_equal(other.obs, buf.obs) and other.added == 13
    idx, (obs, action, reward, next_obs, done) = buf.sample(64, torch.Generator().manual_seed(0))
    assert obs.shape == (64, 3) and torch.equal(next_obs[:, 0], obs[:, 0] + 1)
    assert torch.equal(buf.gather(idx).reward, reward)
    # each slot knows which transition it holds: the three oldest slots hold 10, 11, 12
    assert buf.index_of(torch.arange(10)).tolist() == [10, 11, 12, 3, 4, 5, 6, 7, 8, 9]


def test_wilson_interval():
    lo, hi = wilson_interval(146, 200)
    assert lo < 0.73 < hi and round(lo, 3) == 0.665 and round(hi, 3) == 0.787
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0


def test_loss_falls_on_a_fixed_batch():
    from dlmkit.rl.dqn import set_threads

    set_threads(1)
    cfg = small_config(batch_size=64)
    agent = DQNAgent(4, 6, cfg, seed=0)
    rng = np.random.default_rng(0)
    buf = ReplayBuffer(4, capacity=64)
    for _ in range(64):
        buf.add(
            rng.normal(size=4).astype(np.float32),
            int(rng.integers(6)),
            float(rng.normal()),
            rng.normal(size=4).astype(np.float32),
            bool(rng.random() < 0.2),
        )
    losses = [agent.update(buf)[0] for _ in range(300)]  # the target net stays fixed
    assert np.mean(losses[-20:]) < 0.1 * np.mean(losses[:5])


def test_target_cache_gives_the_same_updates():
    """Cached max Q_target(s') values equal freshly computed ones, also after a target copy."""
    from dlmkit.rl.dqn import set_threads

    set_threads(1)
    rng = np.random.default_rng(1)
    bufs = [ReplayBuffer(4, capacity=128, initial=16) for _ in range(2)]

    def transition():
        return (
            rng.normal(size=4).astype(np.float32),
            int(rng.integers(6)),
            float(rng.normal()),
            rng.normal(size=4).astype(np.float32),
            bool(rng.random() < 0.2),
        )

    for _ in range(100):
        t = transition()
        for b in bufs:
            b.add(*t)
    agents = [
        DQNAgent(4, 6, small_config(batch_size=32, target_cache=c), seed=0) for c in (True, False)
    ]
    for k in range(80):
        out = [a.update(b) for a, b in zip(agents, bufs, strict=True)]
        assert out[0] == pytest.approx(out[1], rel=1e-4, abs=1e-6)
        if k % 20 == 19:
            for a in agents:
                a.sync_target()
        # new transitions grow the replay and then overwrite cached slots of the ring
        t = transition()
        for b in bufs:
            b.add(*t)
    assert bufs[0].added > bufs[0].capacity
    assert agents[0].use_cache and agents[0]._cache.filled > 0


def test_nan_loss_stops_the_run_with_a_clear_error(tmp_path):
    cfg = small_config(episodes=20)
    with pytest.raises(NonFiniteLossError, match="TD loss is nan"):
        train(cfg, tmp_path / "run", env_factory=fake_factory(nan_reward=True), starts=LineStarts())


# -- the loop -----------------------------------------------------------------------------------


def test_agent_beats_a_random_policy_on_an_easy_band(tmp_path):
    cfg = small_config(episodes=60, eval_every=20, eval_episodes=10, eval_band=(0.1, 0.25))
    result = train(
        cfg,
        tmp_path / "run",
        env_factory=fake_factory(),
        starts=LineStarts(),
        curriculum=Recorder(60),
    )
    assert result.finished and result.episodes == 60
    from dlmkit.rl.checkpoint import load_policy

    assert len(read_log(tmp_path / "run" / "eval.csv")) == 3
    load_policy(tmp_path / "run", "best")  # the best tested policy is kept
    _, q = load_policy(tmp_path / "run")
    env, starts = LinePush(), LineStarts()
    trained = run_episodes(q, env, starts, 40, seed=1, band=(0.1, 0.25))

    class Random(torch.nn.Module):
        def forward(self, x):
            return torch.rand(len(x), 6)

    torch.manual_seed(0)
    random = run_episodes(Random(), env, starts, 40, seed=1, band=(0.1, 0.25))
    assert trained["success_rate"] >= 0.9
    assert trained["success_rate"] >= random["success_rate"] + 0.3


def test_agent_learns_to_push_in_the_real_env(tmp_path):
    # the pymunk warehouse, tuned setting, a small network: starts in the easiest fifth of the
    # DLM; the trained greedy policy must beat a random one on the same 40 test starts
    pytest.importorskip("pymunk")
    from dlmkit.rl.evaluation import evaluate

    cfg = setting(
        "tuned",
        curriculum="band:0:0.2",
        episodes=REAL_EPISODES,
        epsilon_episodes=REAL_EPISODES,
        seed=0,
        hidden=(64, 64),
        batch_size=64,
        learning_starts=64,
        target_period=200,
        lr=1e-3,
        checkpoint_every=1000,
        progress=False,
    )
    run = tmp_path / "run"
    train(cfg, run)
    kw = {"episodes": 40, "seed": 7, "band": (0.0, 0.2), "write": False}
    trained = evaluate(run, **kw)
    random = evaluate(run, random_policy=True, **kw)
    assert trained["success_rate"] >= random["success_rate"] + 0.25, (trained, random)
    # one test seed, one test set: both policies started from the same poses
    starts = [[e["object_pose"], e["robot_pose"]] for e in trained["episodes"]]
    assert starts == [[e["object_pose"], e["robot_pose"]] for e in random["episodes"]]
    assert sum(e["success"] for e in trained["episodes"]) == trained["successes"]


def test_curriculum_sees_every_episode_outcome(tmp_path):
    rec = Recorder(25)
    train(
        small_config(episodes=25),
        tmp_path / "run",
        env_factory=fake_factory(),
        starts=LineStarts(),
        curriculum=rec,
    )
    rows = read_log(tmp_path / "run" / "log.csv")
    assert len(rec.outcomes) == len(rows) == 25
    assert [s for s, _ in rec.outcomes] == [r["success"] == "1" for r in rows]
    assert all(b == (0.1, 0.25) for _, b in rec.outcomes)
    assert rec.inner.episode == 25 and rec.inner.done


def _final_state(out):
    state = torch.load(out / "checkpoint.pt", weights_only=False)
    rows = read_log(out / "log.csv")
    for r in rows:
        del r["wall_time"]
    return state, rows


@pytest.mark.parametrize("n_step", [1, 3])
def test_resume_after_interrupt_is_bit_identical(tmp_path, n_step):
    cfg = small_config(episodes=14, checkpoint_every=4, n_envs=1, n_step=n_step)
    kw = dict(starts=LineStarts())
    train(cfg, tmp_path / "whole", env_factory=fake_factory(), curriculum=Recorder(14), **kw)
    # Interrupt in the middle of episode 10, after the checkpoint at episode 8.
    steps = [int(r["env_steps"]) for r in read_log(tmp_path / "whole" / "log.csv")]
    with pytest.raises(KeyboardInterrupt):
        train(
            cfg,
            tmp_path / "cut",
            env_factory=fake_factory(interrupt_at=steps[8] + 1),
            curriculum=Recorder(14),
            **kw,
        )
    half = torch.load(tmp_path / "cut" / "checkpoint.pt", weights_only=False)
    assert half["stats"]["episode"] == 8  # the last checkpoint is usable
    train(
        None,
        tmp_path / "cut",
        resume=True,
        env_factory=fake_factory(),
        curriculum=Recorder(14),
        **kw,
    )
    a, rows_a = _final_state(tmp_path / "whole")
    b, rows_b = _final_state(tmp_path / "cut")
    assert rows_a == rows_b
    for part in ("q", "target"):
        for k, v in a["agent"][part].items():
            assert torch.equal(v, b["agent"][part][k]), (part, k)
    opt_a, opt_b = a["agent"]["optimizer"]["state"], b["agent"]["optimizer"]["state"]
    for k in opt_a:
        for name in opt_a[k]:
            assert torch.equal(opt_a[k][name], opt_b[k][name])
    assert a["agent"]["updates"] == b["agent"]["updates"]
    assert a["rng"]["act"] == b["rng"]["act"] and a["rng"]["start"] == b["rng"]["start"]
    assert a["curriculum"] == b["curriculum"]
    assert a["replay"]["added"] == b["replay"]["added"]


def test_resume_needs_a_checkpoint_and_a_new_run_needs_an_empty_dir(tmp_path):
    from dlmkit.errors import CheckpointError

    with pytest.raises(CheckpointError, match="not a run directory"):
        train(None, tmp_path / "none", resume=True)
    cfg = small_config(episodes=3)
    train(cfg, tmp_path / "run", env_factory=fake_factory(), starts=LineStarts())
    with pytest.raises(CheckpointError, match="already holds a run"):
        train(cfg, tmp_path / "run", env_factory=fake_factory(), starts=LineStarts())


def test_a_run_stopped_before_its_first_checkpoint_resumes_from_zero(tmp_path):
    cfg = small_config(episodes=6, checkpoint_every=4)
    whole = tmp_path / "whole"
    train(cfg, whole, env_factory=fake_factory(), starts=LineStarts())
    cut = tmp_path / "cut"
    cut.mkdir()
    cfg.save(cut / "config.json")  # what a run killed during its first episodes leaves
    (cut / "log.csv").write_text((whole / "log.csv").read_text().splitlines()[0] + "\n1,junk\n")
    train(None, cut, resume=True, env_factory=fake_factory(), starts=LineStarts())
    drop = {"wall_time"}
    a, b = read_log(whole / "log.csv"), read_log(cut / "log.csv")
    assert [{k: v for k, v in r.items() if k not in drop} for r in a] == [
        {k: v for k, v in r.items() if k not in drop} for r in b
    ]


def test_several_envs_and_logged_instruments(tmp_path):
    cfg = small_config(
        episodes=12,
        n_envs=3,
        train_every=3,
        double_dqn=True,
        loss="huber",
        grad_clip=10.0,
        tau=0.5,
        target_period=1,
    )
    res = train(cfg, tmp_path / "run", env_factory=fake_factory(), starts=LineStarts())
    rows = read_log(tmp_path / "run" / "log.csv")
    assert res.episodes == len(rows) == 12
    assert [int(r["episode"]) for r in rows] == list(range(1, 13))
    last = rows[-1]
    assert float(last["td_loss"]) >= 0 and math.isfinite(float(last["mean_q"]))
    assert 0 <= float(last["contact_share"]) <= 1
    assert {f"success_d{k}" for k in range(cfg.band_bins)} <= set(last)
    # about one update per 3 transitions once learning started
    assert abs(res.updates - (res.env_steps - cfg.learning_starts) / 3) < 3


# -- the command line, with the real pusher env on a tiny map ----------------------------------

TINY = """\
name: tiny
resolution: 0.1
boundary: {rect: [0, 0, 3, 2]}
goal: [2.5, 1.0]
robot: {radius: 0.1}
object: {rect: {size: [0.3, 0.2]}}
"""


def test_train_eval_plot_commands(tmp_path, capsys):
    pytest.importorskip("pymunk")
    from dlmkit.cli import main

    m = tmp_path / "tiny.yaml"
    m.write_text(TINY)
    out = tmp_path / "runs" / "nc"
    args = [
        "train",
        "--map",
        str(m),
        "--curriculum",
        "NC",
        "--episodes",
        "2",
        "--seed",
        "1",
        "--out",
        str(out),
        "--max-steps",
        "30",
        "--hidden",
        "16 16",
        "--batch-size",
        "16",
        "--learning-starts",
        "16",
        "--no-progress",
    ]
    assert main(args) == 0
    assert (out / "policy.pt").exists() and len(read_log(out / "log.csv")) == 2
    # no --setting: the tuned one, and the run's first line says so
    first = capsys.readouterr().err.strip().splitlines()[0]
    assert first.startswith("dlmkit train: setting tuned (1 s per action")
    assert json.loads((out / "config.json").read_text())["setting"] == "tuned"
    assert main(["train", "--resume", str(out), "--episodes", "3", "--no-progress"]) == 0
    assert len(read_log(out / "log.csv")) == 3
    assert main(["eval", str(out), "--episodes", "3", "--json"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["total"] == 3 and 0 <= report["ci_low"] <= report["ci_high"] <= 1
    assert sum(b["total"] for b in report["per_clearance"]) == 3
    assert [len(e["object_pose"]) for e in report["episodes"]] == [3, 3, 3]
    assert sum(e["success"] for e in report["episodes"]) == report["successes"]
    assert main(["eval", str(out), "--episodes", "2", "--random", "--epsilon", "0.1"]) == 0
    assert json.loads((out / "eps0.1-random-eval.json").read_text())["policy"] == "random"
    assert main(["eval", str(out), "--episodes", "2", "--scripted"]) == 0
    assert json.loads((out / "scripted-eval.json").read_text())["policy"] == "scripted"
    assert main(["eval", str(out), "--random", "--scripted"]) == 2
    assert main(["plot", str(out), "-o", str(tmp_path / "curves.png")]) == 0
    assert (tmp_path / "curves.png").stat().st_size > 1000
    assert main(["train", "--resume", str(tmp_path / "nowhere")]) == 2


def test_table4_trains_tests_and_tabulates(tmp_path, capsys):
    pytest.importorskip("pymunk")
    from dlmkit.cli import main

    m = tmp_path / "tiny.yaml"
    m.write_text(TINY)
    out = tmp_path / "t4"
    args = [
        "table4",
        "--presets",
        "NC",
        "--seeds",
        "0",
        "1",
        "--setting",
        "paper",
        "--out",
        str(out),
        "--map",
        str(m),
        "--episodes",
        "1",
        "--max-steps",
        "10",
        "--test-episodes",
        "2",
        "--hidden",
        "8",
        "--batch-size",
        "8",
        "--learning-starts",
        "8",
        "--no-progress",
        "--jobs",  # in this process: the pool of workers is test_sweep's
        "1",
    ]
    assert main(args) == 0
    rows = json.loads((out / "table.json").read_text())
    assert [r["preset"] for r in rows] == ["NC"] and rows[0]["seeds"] == [0, 1]
    assert rows[0]["pooled"].endswith("/4")
    assert "| NC | paper |" in (out / "table.md").read_text()
    assert main(args + ["--collect"]) == 0  # tabulating again needs no training
    assert main(args + ["--test-epsilon", "0.3"]) == 0  # tests more, trains nothing more
    presets = [r["preset"] for r in json.loads((out / "table.json").read_text())]
    assert presets == ["NC", "NC/eps0.3"]
