"""Pusher env speed: env steps per second (random actions, the warehouse, no rendering, one
process) beside gym-pusht's PushT (state observations) measured in the same run, and the time
of ``reset()``.

    python benchmarks/env.py                      # ours + the PushT re-implementation
    python benchmarks/env.py --pusht-python VENV/bin/python   # + the real gym-pusht

gym-pusht 0.1.8 needs pymunk < 7 (it calls ``Space.add_collision_handler``, gone in pymunk 7),
and dlmkit needs pymunk 7, so the two cannot share one environment. The real PushT is measured
in a subprocess whose interpreter has gym-pusht installed (``python -m venv V && V/bin/pip
install gym-pusht==0.1.8``); it is also tried in-process in case it imports. Either way a
faithful re-implementation of PushT's step loop on this process's pymunk — the same PD control,
10 physics steps of 0.01 s, shapely coverage reward, observation and info per step, and the
space rebuilt at every reset — is measured too and clearly labelled. The ratio printed is
against the real PushT when it was measured, else against the re-implementation.

Every figure is the median of ``--repeats`` runs, the runs of all envs interleaved so that
load from other processes on the machine hits them alike.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# ----------------------------------------------------------------------------- measuring


def steps_per_second(env, steps: int, seed: int, episode: int | None = None) -> float:
    """Random actions (pre-drawn), resetting on termination, truncation or ``episode`` steps."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    t = 0
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        t += 1
        if terminated or truncated or (episode is not None and t >= episode):
            env.reset()
            t = 0
    return steps / (time.perf_counter() - start)


def reset_seconds(env, n: int, options=None) -> float:
    env.reset(seed=0, options=options)
    start = time.perf_counter()
    for _ in range(n):
        env.reset(options=options)
    return (time.perf_counter() - start) / n


# ----------------------------------------------------------------------------- PushT

PUSHT_CHILD = r"""
import json, sys, time, statistics
import gymnasium as gym, gym_pusht  # noqa: F401
steps, repeats = int(sys.argv[1]), int(sys.argv[2])
env = gym.make("gym_pusht/PushT-v0", obs_type="state").unwrapped
def run(seed):
    env.reset(seed=seed); env.action_space.seed(seed)
    acts = [env.action_space.sample() for _ in range(steps)]
    t = 0; s = time.perf_counter()
    for a in acts:
        _, _, te, tr, _ = env.step(a); t += 1
        if te or tr or t >= 300:
            env.reset(); t = 0
    return steps / (time.perf_counter() - s)
rates = [run(k) for k in range(repeats)]
s = time.perf_counter()
for _ in range(200): env.reset()
import pymunk
print(json.dumps({"rates": rates, "reset_s": (time.perf_counter() - s) / 200,
                  "pymunk": pymunk.version}))
"""


def real_pusht_in_process():
    """The real PushTEnv if it imports and steps here, else (None, reason)."""
    try:
        import gym_pusht  # noqa: F401
        import gymnasium as gym

        env = gym.make("gym_pusht/PushT-v0", obs_type="state").unwrapped
        env.reset(seed=0)
        env.step(env.action_space.sample())
        return env, ""
    except ImportError as e:
        return None, f"gym-pusht is not installed here ({e.name})"
    except Exception as e:  # e.g. AttributeError: pymunk 7 has no add_collision_handler
        return None, f"gym-pusht fails here: {type(e).__name__}: {e}"


def real_pusht_subprocess(python: str, steps: int, repeats: int):
    r = subprocess.run(
        [python, "-c", PUSHT_CHILD, str(steps), str(repeats)],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    if r.returncode != 0:
        tail = (r.stderr.strip().splitlines() or ["no output"])[-1]
        return None, f"{python}: {tail}"
    return json.loads(r.stdout.strip().splitlines()[-1]), ""


def make_pusht_reimplementation():
    """gym-pusht 0.1.8's PushTEnv (obs_type="state") step loop on this process's pymunk.

    Copied from gym_pusht/envs/pusht.py without the pygame drawing; only the collision
    handler call is changed (pymunk 7's ``Space.on_collision`` instead of
    ``add_collision_handler``).
    """
    import gymnasium as gym
    import pymunk
    import shapely.geometry as sg
    from gymnasium import spaces
    from pymunk.vec2d import Vec2d

    def pymunk_to_shapely(body, shapes):
        geoms = []
        for shape in shapes:
            verts = [body.local_to_world(v) for v in shape.get_vertices()]
            verts += [verts[0]]
            geoms.append(sg.Polygon(verts))
        return sg.MultiPolygon(geoms)

    class PushTReimplementation(gym.Env):
        metadata = {"render_modes": [], "render_fps": 10}

        def __init__(self):
            self.observation_space = spaces.Box(
                low=np.array([0, 0, 0, 0, 0]),
                high=np.array([512, 512, 512, 512, 2 * np.pi]),
                dtype=np.float64,
            )
            self.action_space = spaces.Box(low=0, high=512, shape=(2,), dtype=np.float32)
            self.k_p, self.k_v = 100, 20
            self.control_hz = self.metadata["render_fps"]
            self.dt = 0.01
            self.success_threshold = 0.95

        def _get_coverage(self):
            goal_body = self.get_goal_pose_body(self.goal_pose)
            goal_geom = pymunk_to_shapely(goal_body, self.block.shapes)
            block_geom = pymunk_to_shapely(self.block, self.block.shapes)
            return goal_geom.intersection(block_geom).area / goal_geom.area

        def step(self, action):
            self.n_contact_points = 0
            n_steps = int(1 / (self.dt * self.control_hz))
            self._last_action = action
            for _ in range(n_steps):
                acceleration = self.k_p * (action - self.agent.position) + self.k_v * (
                    Vec2d(0, 0) - self.agent.velocity
                )
                self.agent.velocity += acceleration * self.dt
                self.space.step(self.dt)
            coverage = self._get_coverage()
            reward = np.clip(coverage / self.success_threshold, 0.0, 1.0)
            terminated = is_success = coverage > self.success_threshold
            observation = self.get_obs()
            info = self._get_info()
            info["is_success"] = is_success
            info["coverage"] = coverage
            return observation, reward, terminated, False, info

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            self._setup()
            state = np.array(
                [
                    self.np_random.integers(50, 450),
                    self.np_random.integers(50, 450),
                    self.np_random.integers(100, 400),
                    self.np_random.integers(100, 400),
                    self.np_random.uniform(-np.pi, np.pi),
                ]
            )
            self._set_state(state)
            observation = self.get_obs()
            info = self._get_info()
            info["is_success"] = False
            return observation, info

        def get_obs(self):
            agent_position = np.array(self.agent.position)
            block_position = np.array(self.block.position)
            block_angle = self.block.angle % (2 * np.pi)
            return np.concatenate([agent_position, block_position, [block_angle]], dtype=np.float64)

        @staticmethod
        def get_goal_pose_body(pose):
            mass = 1
            inertia = pymunk.moment_for_box(mass, (50, 100))
            body = pymunk.Body(mass, inertia)
            body.position = pose[:2].tolist()
            body.angle = pose[2]
            return body

        def _get_info(self):
            n_steps = int(1 / self.dt * self.control_hz)
            n_contact_points_per_step = int(np.ceil(self.n_contact_points / n_steps))
            return {
                "pos_agent": np.array(self.agent.position),
                "vel_agent": np.array(self.agent.velocity),
                "block_pose": np.array(list(self.block.position) + [self.block.angle]),
                "goal_pose": np.array(self.goal_pose),
                "n_contacts": n_contact_points_per_step,
            }

        def _handle_collision(self, arbiter, space, data):
            self.n_contact_points += len(arbiter.contact_point_set.points)

        def _setup(self):
            self.space = pymunk.Space()
            self.space.gravity = 0, 0
            self.space.damping = 0.0
            walls = [
                self.add_segment(self.space, (5, 506), (5, 5), 2),
                self.add_segment(self.space, (5, 5), (506, 5), 2),
                self.add_segment(self.space, (506, 5), (506, 506), 2),
                self.add_segment(self.space, (5, 506), (506, 506), 2),
            ]
            self.space.add(*walls)
            self.agent = self.add_circle(self.space, (256, 400), 15)
            self.block, self._block_shapes = self.add_tee(self.space, (256, 300), 0)
            self.goal_pose = np.array([256, 256, np.pi / 4])
            self.space.on_collision(0, 0, post_solve=self._handle_collision)  # (changed)
            self.n_contact_points = 0

        def _set_state(self, state):
            self.agent.position = list(state[:2])
            self.block.position = list(state[2:4])
            self.block.angle = state[4]
            self.space.step(self.dt)

        @staticmethod
        def add_segment(space, a, b, radius):
            return pymunk.Segment(space.static_body, a, b, radius)

        @staticmethod
        def add_circle(space, position, radius):
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = position
            shape = pymunk.Circle(body, radius)
            space.add(body, shape)
            return body

        @staticmethod
        def add_tee(space, position, angle, scale=30):
            mass, length = 1, 4
            vertices1 = [
                (-length * scale / 2, scale),
                (length * scale / 2, scale),
                (length * scale / 2, 0),
                (-length * scale / 2, 0),
            ]
            inertia1 = pymunk.moment_for_poly(mass, vertices=vertices1)
            vertices2 = [
                (-scale / 2, scale),
                (-scale / 2, length * scale),
                (scale / 2, length * scale),
                (scale / 2, scale),
            ]
            inertia2 = pymunk.moment_for_poly(mass, vertices=vertices1)
            body = pymunk.Body(mass, inertia1 + inertia2)
            shape1 = pymunk.Poly(body, vertices1)
            shape2 = pymunk.Poly(body, vertices2)
            body.center_of_gravity = (shape1.center_of_gravity + shape2.center_of_gravity) / 2
            body.angle = angle
            body.position = position
            space.add(body, shape1, shape2)
            return body, [shape1, shape2]

    return PushTReimplementation()


# ----------------------------------------------------------------------------- main


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20000, help="env steps per run")
    ap.add_argument("--repeats", type=int, default=5, help="runs per env (median reported)")
    ap.add_argument(
        "--pusht-python",
        metavar="PYTHON",
        help="an interpreter with gym-pusht installed, to measure the real PushT",
    )
    args = ap.parse_args(argv)

    import gymnasium as gym
    import pymunk

    import dlmkit.envs  # noqa: F401
    from dlmkit.envs import PusherEnv

    ours = PusherEnv()  # the warehouse, default starts (DLM sampler), no rendering
    made = gym.make("dlmkit/Pusher-v0")  # the same behind gymnasium.make's wrappers
    made.reset(seed=0)  # builds the shared DLM before any timing
    # the path-length field in the reward and the observation (issue: map-aware learning)
    geo = PusherEnv(reward="geodesic", observation="geodesic")
    sparse = PusherEnv(reward="sparse")
    reimpl = make_pusht_reimplementation()
    real, why = real_pusht_in_process()
    for env in (ours, made, geo, sparse, reimpl):  # warm-up: first-use caches, allocator
        steps_per_second(env, 1000, seed=99, episode=300)

    rates: dict[str, list[float]] = {
        "ours": [],
        "ours_make": [],
        "geo": [],
        "sparse": [],
        "reimpl": [],
        "real": [],
    }
    real_reset = real_pymunk = None
    use_child = real is None and bool(args.pusht_python)
    for r in range(args.repeats):
        rates["ours"].append(steps_per_second(ours, args.steps, seed=r))
        rates["ours_make"].append(steps_per_second(made, args.steps, seed=r))
        rates["geo"].append(steps_per_second(geo, args.steps, seed=r))
        rates["sparse"].append(steps_per_second(sparse, args.steps, seed=r))
        rates["reimpl"].append(steps_per_second(reimpl, args.steps // 4, seed=r, episode=300))
        if real is not None:
            rates["real"].append(steps_per_second(real, args.steps // 4, seed=r, episode=300))
        elif use_child:  # one run per repeat, so that the real PushT is interleaved too
            out, why2 = real_pusht_subprocess(args.pusht_python, args.steps // 4, 1)
            if out is None:
                why, use_child = f"{why}; subprocess failed: {why2}", False
            else:
                why = ""
                rates["real"] += out["rates"]
                real_reset, real_pymunk = out["reset_s"], out["pymunk"]
    if real is not None:
        real_reset = reset_seconds(real, 200)
        real_pymunk = pymunk.version

    med = {k: statistics.median(v) for k, v in rates.items() if v}
    reset_default = statistics.median(reset_seconds(ours, 2000) for _ in range(3))
    poses = {"object_pose": (2.5, 0.0, 0.3), "robot_pose": (1.5, 0.4, 0.0)}
    reset_options = statistics.median(reset_seconds(ours, 2000, poses) for _ in range(3))
    reset_reimpl = reset_seconds(reimpl, 200)

    print(
        f"python {sys.version.split()[0]}, pymunk {pymunk.version}, gymnasium "
        f"{gym.__version__}; {args.steps} steps per run (PushT {args.steps // 4}), median of "
        f"{args.repeats}"
    )
    print(f"{'env':58s} {'steps/s':>10s}")
    print(f"{'dlmkit PusherEnv, warehouse (class)':58s} {med['ours']:10.0f}")
    print(
        f"{'dlmkit/Pusher-v0 via gymnasium.make (checker wrappers)':58s} {med['ours_make']:10.0f}"
    )
    print(
        f"{'  reward=geodesic, observation=geodesic (27 floats)':58s} {med['geo']:10.0f}"
        f"   ({med['geo'] / med['ours']:.2f}x of the paper's reward and observation)"
    )
    print(f"{'  reward=sparse':58s} {med['sparse']:10.0f}")
    if "real" in med:
        print(
            f"{'gym-pusht PushT-v0, state obs (real, pymunk ' + str(real_pymunk) + ')':58s} "
            f"{med['real']:10.0f}"
        )
    else:
        print(f"{'gym-pusht PushT-v0 (real)':58s} {'n/a':>10s}   ({why})")
    print(
        f"{'PushT re-implementation on pymunk ' + pymunk.version + ' (not gym-pusht)':58s} "
        f"{med['reimpl']:10.0f}"
    )
    ref_name, ref = (
        ("real PushT", med["real"]) if "real" in med else ("PushT re-implementation", med["reimpl"])
    )
    print(
        f"ratio dlmkit / {ref_name}: {med['ours'] / ref:.1f}x (target >= 5x; "
        f"{'met' if med['ours'] / ref >= 5 else 'NOT met'}), absolute target 20000 steps/s "
        f"{'met' if med['ours'] >= 20000 else 'NOT met'}; geodesic "
        f"{'met' if med['geo'] >= 20000 else 'NOT met'}"
    )
    print(
        f"reset(): default start (DLM sampler + robot near) {reset_default * 1e6:.0f} us, "
        f"with object_pose/robot_pose options {reset_options * 1e6:.0f} us (target < 1000 us);"
        f" PushT re-implementation {reset_reimpl * 1e6:.0f} us"
        + (f", real PushT {real_reset * 1e6:.0f} us" if real_reset else "")
    )
    return 0 if med["ours"] / ref >= 5 and reset_default < 1e-3 else 1


if __name__ == "__main__":
    sys.exit(main())
