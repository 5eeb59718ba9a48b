"""The pusher env: a disc robot pushes an object to a goal on any dlmkit map (paper §IV, §V)."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..choices import CONTACT_BODIES, CONTACT_MODES, OBSERVATIONS, REWARDS
from ..collision import CollisionChecker
from ..errors import ConfigError, SamplingError
from ..maps import WAREHOUSE, Map, load_map
from .observations import features, frame_bounds
from .physics import PhysicsConfig, PushScene
from .rewards import Reward

__all__ = ["PusherEnv", "ACTIONS", "WAREHOUSE", "warehouse_map", "OBJECT_STARTS", "ROBOT_STARTS"]

#: Action names in index order; (forward sign, turn sign) for each.
ACTIONS: tuple[tuple[str, int, int], ...] = (
    ("F", 1, 0),
    ("B", -1, 0),
    ("FL", 1, 1),
    ("FR", 1, -1),
    ("BL", -1, 1),
    ("BR", -1, -1),
)

OBJECT_STARTS = ("dlm", "free")
ROBOT_STARTS = ("near", "behind", "uniform")
# Where a robot placement finds no free pose (e.g. "behind" an object whose back is at a wall),
# the next one is tried.
_FALLBACKS = {
    "near": ("near", "uniform"),
    "behind": ("behind", "near", "uniform"),
    "uniform": ("uniform",),
}

_MAX_TRIES = 2000  # rejection-sampling attempts before a start pose is declared impossible
_maps: dict[str, Map] = {}
_dlms: dict[int, tuple[Map, Any]] = {}


def warehouse_map() -> Map:
    """The paper's warehouse as a :class:`~dlmkit.maps.Map` (built once per process)."""
    if "<warehouse>" not in _maps:
        _maps["<warehouse>"] = load_map(WAREHOUSE)
    return _maps["<warehouse>"]


def _resolve_map(m: Map | str | os.PathLike | None) -> Map:
    if m is None:
        return warehouse_map()
    if isinstance(m, Map):
        return m
    if isinstance(m, (str, os.PathLike)):
        path = os.path.abspath(os.fspath(m))
        try:
            key = f"{path}@{os.stat(path).st_mtime_ns}"  # an edited file is read afresh
        except OSError:
            return load_map(path)  # raises the MapError that names the missing file
        if key not in _maps:  # one Map per file, so several envs share one DLM
            _maps[key] = load_map(path)
        return _maps[key]
    raise ConfigError(f"map: expected a Map, a path to a map YAML or None, got {type(m).__name__}")


def _cached_dlm(m: Map):
    """The map's DLM with default options, built on first use and shared within the process."""
    entry = _dlms.get(id(m))
    if entry is None or entry[0] is not m:
        from ..dlm import build_dlm  # the DLM is needed only for default start poses

        entry = (m, build_dlm(m))
        _dlms[id(m)] = entry
    return entry[1]


def _edges(verts: np.ndarray) -> list[tuple[float, float, float, float, float]]:
    """Polygon edges as (ax, ay, bx - ax, by - ay, 1 / |b - a|^2) for :func:`_outline_distance`."""
    out = []
    n = len(verts)
    for i in range(n):
        ax, ay = (float(v) for v in verts[i])
        bx, by = (float(v) for v in verts[(i + 1) % n])
        ex, ey = bx - ax, by - ay
        out.append((ax, ay, ex, ey, 1.0 / (ex * ex + ey * ey)))
    return out


def _outline_distance(px: float, py: float, edges: list) -> float:
    """Signed distance of a point to a polygon's outline, negative inside.

    Plain Python: for the few edges of a footprint it is several times faster than numpy.
    """
    best = math.inf
    inside = False
    for ax, ay, ex, ey, inv in edges:
        qx, qy = px - ax, py - ay
        t = (qx * ex + qy * ey) * inv
        t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
        dx, dy = qx - t * ex, qy - t * ey
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
        if (ay > py) != (ay + ey > py) and qx < ex * qy / ey:  # even-odd crossing rule
            inside = not inside
    d = math.sqrt(best)
    return -d if inside else d


def _ray_exit(ux: float, uy: float, edges: list) -> float:
    """Distance from the footprint's origin along the unit vector (ux, uy) to the last crossing
    of the outline (the farthest edge hit)."""
    best = 0.0
    for ax, ay, ex, ey, _ in edges:
        den = ux * ey - uy * ex
        if den == 0.0:
            continue
        t = (ax * ey - ay * ex) / den  # distance along the ray
        s = (ax * uy - ay * ux) / den  # position along the edge
        if t > best and -1e-12 <= s <= 1.0 + 1e-12:
            best = t
    return best


def _number_pair(value: Any, name: str, *, positive: bool = False) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: expected two numbers (low, high), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi) or (positive and lo < 0):
        raise ConfigError(f"{name}: need finite 0 <= low <= high, got {value!r}")
    return lo, hi


def _pose(value: Any, name: str) -> tuple[float, float, float]:
    try:
        x, y, yaw = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"options[{name!r}]: expected (x, y, yaw), got {value!r}") from None
    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise ConfigError(f"options[{name!r}]: must be finite numbers, got {value!r}")
    return x, y, yaw


class PusherEnv(gym.Env):
    """Push an object to a goal with a differential-drive disc robot, on any dlmkit map.

    ## Description

    The simulator of "Automatic Curriculum Design for Object Transportation Based on Deep
    Reinforcement Learning" (IEEE Access 2021, §IV, §V, §VII-A), rebuilt on pymunk. A disc robot
    (0.3 m, 1.8 kg in the paper's warehouse) must push an object (a 1.2 x 0.8 m, 0.1 kg pallet)
    until the object's centre is within ``d_success`` of the goal. The observation says nothing
    about walls and obstacles; the agent learns them from the contact penalty. The map —
    boundary polygon, obstacles (polygons of any shape, rotated rectangles, circles), goal,
    robot disc and object footprint (disc or polygon, convex or not) with their masses — comes
    from a dlmkit map.
    The object slides with Coulomb floor friction; the robot cannot push walls, obstacles or
    itself through the object (see :mod:`dlmkit.envs.physics`).

    ## Action Space

    ``Discrete(6)``: the robot's (forward speed, turn rate) held for one control period.

    | Num | Action | forward speed (m/s) | turn rate (rad/s, + is counter-clockwise) |
    |-----|--------|---------------------|-------------------------------------------|
    | 0   | F      | +v                  | 0                                         |
    | 1   | B      | -v                  | 0                                         |
    | 2   | FL     | +v                  | +w                                        |
    | 3   | FR     | +v                  | -w                                        |
    | 4   | BL     | -v                  | +w                                        |
    | 5   | BR     | -v                  | -w                                        |

    with v = ``linear_speed`` (0.3) and w = ``angular_speed`` (1.0).

    ## Observation Space

    ``Box(18,)`` float32: the paper's 6-float state (eq. 7) at steps t, t-1, t-2, newest first
    (indices 6 k .. 6 k + 5 hold step t - k). Angles are those of the target as seen from the
    robot, relative to the robot's heading; distances are between centres (the object's centre
    is the origin of its footprint frame). At reset, steps t-1 and t-2 repeat step t.

    | Index | Observation                                  | Min | Max |
    |-------|----------------------------------------------|-----|-----|
    | 0     | d_ro: distance robot - object (m)            | 0   | D   |
    | 1     | cos theta_ro: bearing of the object          | -1  | 1   |
    | 2     | sin theta_ro                                 | -1  | 1   |
    | 3     | d_rg: distance robot - goal (m)              | 0   | D   |
    | 4     | cos theta_rg: bearing of the goal            | -1  | 1   |
    | 5     | sin theta_rg                                 | -1  | 1   |
    | 6-11  | the same at step t-1                         |     |     |
    | 12-17 | the same at step t-2                         |     |     |

    D is the diagonal of the map's bounding box plus 1 m.

    ``observation="pose"`` gives ``Box(30,)``: 10 floats per step, the six above and then
    cos and sin of the robot's heading on the map and of the object's yaw times 2 pi / its
    symmetry period (a rectangle's yaw enters doubled; a disc gives 1, 0). The paper's six
    floats do not change when robot and object turn together about the goal, so they cannot
    tell where the walls are; these four can.

    ## Rewards

    * ``success_reward`` (+1) when the object's centre comes within ``d_success`` of the goal;
      the episode terminates.
    * Otherwise, on a step in which the robot or the object touched a wall or an obstacle
      (``contact_bodies="both"``; ``"robot"`` counts the robot's contacts only):
      ``-contact_penalty`` (-0.01), replacing the shaping term (``contact_mode="replace"``, the
      paper) or added to it (``"add"``).
    * Otherwise the shaping term ``robot_object_weight * (d_ro(t-1) - d_ro(t)) +
      object_goal_weight * (d_og(t-1) - d_og(t))`` with weights 0.1 and 0.5, positive when the
      robot nears the object and the object nears the goal.

    ## Starting State

    ``reset(options={"object_pose": (x, y, yaw), "robot_pose": (x, y, yaw)})`` places the bodies
    (either key may be left out); a pose that collides raises :class:`~dlmkit.errors.ConfigError`.
    ``options={"band": (low, high)}`` draws the object from that band of the start sampler's
    layer. Otherwise:

    * the object (``object_start``): ``"dlm"`` (default) — uniform over the valid start cells of
      the map's difficulty level map with :class:`dlmkit.sampler.StartSampler` (layer ``total``,
      band [0, 1)), a pose uniform inside the cell, yaw uniform, collision-free; ``"free"`` —
      uniform over the collision-free poses of the whole boundary box, no DLM needed.
    * the robot (``robot_start``): ``"near"`` (default) — its centre at a distance uniform in
      ``robot_distance`` (0.3 - 1.0 m) from the object's outline, in any direction, heading
      uniform; ``"behind"`` — on the far side of the object as seen from the goal (within
      ``behind_spread`` of that direction), facing the object's centre; ``"uniform"`` —
      anywhere collision-free on the map, heading uniform. Where a placement finds no free pose
      it falls back to the next (behind -> near -> uniform); the reset info's ``robot_start``
      says which one placed the robot ("given" for ``options["robot_pose"]``).

    All draws use ``self.np_random``; the same seed and actions give identical trajectories.

    ## Episode End

    * Termination: the object's centre is within ``d_success`` of the goal
      (``info["is_success"]`` is True).
    * Truncation: ``max_steps`` steps (1000) have passed, or — when ``stall_steps`` is set — the
      object has moved less than ``stall_distance`` over the last ``stall_steps`` steps
      (``info["stalled"]``). Neither is a success.

    ## Info

    ``is_success``, ``collision`` (the step touched a wall or obstacle, as counted for the
    reward), ``robot_collision`` and ``object_collision`` (which body did), ``touching`` (the
    robot touched the object), ``d_robot_object``, ``d_object_goal``, ``d_robot_goal`` (m),
    ``robot_travel`` and ``object_travel`` (path length of the centres so far in the episode,
    summed per step, m), ``stalled``, ``steps``, ``object_pose`` and ``robot_pose``; the reset
    info also has ``robot_start`` (the placement used). A start within ``d_success`` of the
    goal succeeds on the first step.

    ## Arguments

    ```python
    import gymnasium as gym
    import dlmkit.envs
    env = gym.make("dlmkit/Pusher-v0")                       # the paper's warehouse
    env = gym.make("dlmkit/Pusher-v0", map="my_map.yaml", d_success=0.3)
    ```

    map : Map, path or None
        A dlmkit map or its YAML file; None is the paper's warehouse.
    render_mode : {None, "rgb_array"}
    control_period : float, default 0.1
        Seconds per step (the paper does not give it; 0.1 s is a common ROS ``cmd_vel`` rate
        and lets a 1000-step episode cover 30 m of driving). DQN learns the warehouse far
        better at 1.0 s, which the paper's own figures point to (``docs/train.md``).
    d_success : float, default 0.5
        Success radius in metres (not given by the paper; 0.5 m was the only value with which a
        DQN probe learned, see ``shared/notes/dqn-pusher-probe.md``; 0.3 m keeps the goal
        under the pallet at success).
    max_steps : int, default 1000
    linear_speed, angular_speed : float, default 0.3 m/s and 1.0 rad/s
    success_reward, contact_penalty : float, default 1.0 and 0.01
    robot_object_weight, object_goal_weight : float, default 0.1 and 0.5
    contact_mode : {"replace", "add"}, default "replace"
    contact_bodies : {"both", "robot"}, default "both"
        Whose contacts with walls and obstacles are collisions: the paper says only "collides
        with obstacles or walls"; we count the pushed object's too.
    observation : {"paper", "pose"}, default "paper"
        The paper's 18 floats, or 30 with the robot's heading and the object's yaw.
    stall_steps : int or None, default None
        End the episode (truncation) when the object has moved less than ``stall_distance``
        (default 0.02 m) for this many steps; None never does (the paper).
    object_start : {"dlm", "free"}, default "dlm"
    robot_start : {"near", "behind", "uniform"}, default "near"
    robot_distance : (float, float), default (0.3, 1.0)
    behind_spread : float, default 0.5
        Half-width in radians of the "behind" direction window.
    dlm : DifficultyMap, optional
        A prebuilt DLM for ``object_start="dlm"``; built with ``build_dlm(map)`` on first use
        (and shared within the process) when None.
    physics : PhysicsConfig, optional
        Substeps (10), friction (floor 0.5, contacts 0.5), collision slop (5 mm), drive caps.
    render_size : int, default 480
        Longer side of rendered frames in pixels.
    render_background : ndarray or DifficultyMap, optional
        A DLM or an image (H, W) / (H, W, 3) covering the map's bounds, drawn under the scene.

    ## Version History

    * v0: First version: pymunk physics in metres, 4-point floor friction, kinematic drive.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        map: Map | str | os.PathLike | None = None,
        render_mode: str | None = None,
        *,
        control_period: float = 0.1,
        d_success: float = 0.5,
        max_steps: int = 1000,
        linear_speed: float = 0.3,
        angular_speed: float = 1.0,
        success_reward: float = 1.0,
        contact_penalty: float = 0.01,
        robot_object_weight: float = 0.1,
        object_goal_weight: float = 0.5,
        contact_mode: str = "replace",
        contact_bodies: str = "both",
        stall_steps: int | None = None,
        stall_distance: float = 0.02,
        observation: str = "paper",
        reward: str = "euclidean",
        shaping_discount: float | None = None,
        object_start: str = "dlm",
        robot_start: str = "near",
        robot_distance: Sequence[float] = (0.3, 1.0),
        behind_spread: float = 0.5,
        dlm: Any = None,
        physics: PhysicsConfig | None = None,
        render_size: int = 480,
        render_background: Any = None,
    ):
        self.map = _resolve_map(map)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(
                f"render_mode: {render_mode!r} is not supported; use None or 'rgb_array'"
            )
        for name, value in (
            ("control_period", control_period),
            ("d_success", d_success),
            ("linear_speed", linear_speed),
            ("angular_speed", angular_speed),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name}: must be a positive number, got {value!r}")
        if int(max_steps) != max_steps or max_steps < 1:
            raise ConfigError(f"max_steps: must be a positive integer, got {max_steps!r}")
        if observation not in OBSERVATIONS:
            raise ConfigError(
                f"observation: {observation!r} is not one of {', '.join(OBSERVATIONS)}"
            )
        if reward not in REWARDS:
            raise ConfigError(f"reward: {reward!r} is not one of {', '.join(REWARDS)}")
        if contact_mode not in CONTACT_MODES:
            raise ConfigError(
                f"contact_mode: {contact_mode!r} is not one of {', '.join(CONTACT_MODES)}"
            )
        if contact_bodies not in CONTACT_BODIES:
            raise ConfigError(f"contact_bodies: {contact_bodies!r} is not one of {CONTACT_BODIES}")
        if object_start not in OBJECT_STARTS:
            raise ConfigError(f"object_start: {object_start!r} is not one of {OBJECT_STARTS}")
        if robot_start not in ROBOT_STARTS:
            raise ConfigError(f"robot_start: {robot_start!r} is not one of {ROBOT_STARTS}")
        if stall_steps is not None and (int(stall_steps) != stall_steps or stall_steps < 1):
            raise ConfigError(
                f"stall_steps: must be a positive integer or None, got {stall_steps!r}"
            )
        self.render_mode = render_mode
        self.observation = observation
        self.control_period = float(control_period)
        self.d_success = float(d_success)
        self.linear_speed = float(linear_speed)
        self.angular_speed = float(angular_speed)
        self.max_steps = int(max_steps)
        self.reward = Reward(
            reward,
            success_reward=float(success_reward),
            contact_penalty=float(contact_penalty),
            robot_object_weight=float(robot_object_weight),
            object_goal_weight=float(object_goal_weight),
            contact_mode=contact_mode,
            discount=None if shaping_discount is None else float(shaping_discount),
        )
        self.contact_bodies = contact_bodies
        self._object_contacts_count = contact_bodies == "both"
        self.stall_steps = None if stall_steps is None else int(stall_steps)
        self.stall_distance = float(stall_distance)
        self.object_start = object_start
        self.robot_start = robot_start
        self.robot_distance = _number_pair(robot_distance, "robot_distance", positive=True)
        self.behind_spread = float(behind_spread)
        self.physics = physics if physics is not None else PhysicsConfig()
        self._dlm = dlm
        self._sampler = None  # built on first use: the DLM takes a while and may be unneeded
        self.render_size = int(render_size)
        self.render_background = render_background
        self._renderer = None

        m = self.map
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1 / control_period))}
        self.action_space = spaces.Discrete(len(ACTIONS))
        x0, y0, x1, y1 = m.bounds
        dmax = math.hypot(x1 - x0, y1 - y0) + 1.0
        # the path-length field, where the reward or the observation reads it
        self.path_field = None
        if self.reward.uses_path or observation == "geodesic":
            from ..field import PathField

            self.path_field = PathField.from_dlm(dlm if dlm is not None else _cached_dlm(m))
        self._frame = OBSERVATIONS[observation]
        lmax = self.path_field.maximum if self.path_field is not None else dmax
        low, high = frame_bounds(observation, dmax, lmax)
        self.observation_space = spaces.Box(
            np.tile(np.array(low, np.float32), 3),
            np.tile(np.array(high, np.float32), 3),
            dtype=np.float32,
        )
        # the object's yaw enters as (cos, sin) of yaw * 2 pi / its symmetry period
        sym = m.object.symmetry
        self._yaw_factor = 0.0 if sym == 0 else 2 * math.pi / sym
        self._commands = [
            (sv * self.linear_speed, sw * self.angular_speed) for _, sv, sw in ACTIONS
        ]
        self._goal = (float(m.goal[0]), float(m.goal[1]))

        self.scene = PushScene(m, self.physics, self.control_period)
        self._object_checker = CollisionChecker(m, m.object)
        self._robot_checker = CollisionChecker(m, m.robot)
        self._edges = [] if m.object.is_disc else _edges(m.object.vertices)

        self._state = [0.0] * (3 * self._frame)
        self._steps = 0
        self._d_ro = self._d_og = self._d_rg = self._path_og = 0.0
        self._shaped = (0.0, 0.0)  # (d_ro, d_og) as the reward reads them
        self._robot_travel = self._object_travel = 0.0
        self._last_r = self._last_o = (0.0, 0.0)
        self._stall_anchor = (0.0, 0.0)
        self._stall_since = 0

    # ------------------------------------------------------------------ state and observation

    def _measure(self) -> tuple[float, float, float, float, float, float]:
        """Push the current step's features onto the stack and update the distances and the
        potential; return robot (x, y), object (x, y), robot yaw and object yaw."""
        rb, ob = self.scene.robot, self.scene.object
        rx, ry = rb.position
        ox, oy = ob.position
        ra, oa = rb.angle, ob.angle
        gx, gy = self._goal
        path = None
        if self.path_field is not None:
            path = self.path_field.at(ox, oy)
            self._path_og = path[0]
        # a python list is cheaper than numpy for a few floats, and np.array() of it gives
        # check_env its new array per call
        new = features(
            self.observation,
            (rx, ry, ra),
            (ox, oy, oa),
            self._goal,
            yaw_factor=self._yaw_factor,
            path=path,
        )
        self._state = new + self._state[: 2 * self._frame]
        self._d_ro, self._d_rg = new[0], new[3]
        self._d_og = math.hypot(gx - ox, gy - oy)
        self._shaped = (self._d_ro, self._path_og if self.reward.uses_path else self._d_og)
        return rx, ry, ox, oy, ra, oa

    def _info(
        self,
        success: bool,
        collision: bool,
        touching: bool,
        stalled: bool,
        rx: float,
        ry: float,
        ra: float,
        ox: float,
        oy: float,
        oa: float,
    ) -> dict:
        info = {
            "is_success": success,
            "collision": collision,
            "touching": touching,
            "stalled": stalled,
            "d_robot_object": self._d_ro,
            "d_object_goal": self._d_og,
            "d_robot_goal": self._d_rg,
            "potential": self.reward.potential(*self._shaped),
            "robot_travel": self._robot_travel,
            "object_travel": self._object_travel,
            "steps": self._steps,
            "robot_pose": (rx, ry, math.remainder(ra, math.tau)),
            "object_pose": (ox, oy, math.remainder(oa, math.tau)),
        }
        if self.path_field is not None:
            info["path_object_goal"] = self._path_og
        return info

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"object_pose", "robot_pose", "band"}
        if unknown:
            raise ConfigError(
                f"reset options: unknown key(s) {sorted(unknown)}; use "
                "object_pose, robot_pose or band"
            )
        robot_pose = (
            _pose(options["robot_pose"], "robot_pose")
            if options.get("robot_pose") is not None
            else None
        )
        if options.get("object_pose") is not None:
            object_pose = _pose(options["object_pose"], "object_pose")
            if not self._object_checker.is_free(*object_pose):
                raise ConfigError(
                    f"options['object_pose']: {object_pose} puts the object in a "
                    "wall or an obstacle or outside the boundary; pick a free pose"
                )
        else:
            band = options.get("band")
            object_pose = self._draw_object(band, robot_pose)
        if robot_pose is not None:
            if not self._robot_checker.is_free(*robot_pose):
                raise ConfigError(
                    f"options['robot_pose']: {robot_pose} puts the robot in a "
                    "wall or an obstacle or outside the boundary; pick a free pose"
                )
            if self._robot_gap(robot_pose[0], robot_pose[1], object_pose) < 0:
                raise ConfigError(
                    f"options['robot_pose']: {robot_pose} overlaps the object at "
                    f"{object_pose}; move the robot away from it"
                )
            placement = "given"
        else:
            robot_pose, placement = self._draw_robot(object_pose)

        self.scene.place(robot_pose, object_pose)
        self._steps = 0
        self._robot_travel = self._object_travel = 0.0
        rx, ry, ox, oy, ra, oa = self._measure()
        self._state = self._state[: self._frame] * 3
        self._last_r, self._last_o = (rx, ry), (ox, oy)
        self._stall_anchor, self._stall_since = (ox, oy), 0
        info = self._info(False, False, False, False, rx, ry, ra, ox, oy, oa)
        info["robot_collision"] = info["object_collision"] = False
        info["robot_start"] = placement
        return np.array(self._state, np.float32), info

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        v, w = self._commands[action]
        robot_hit, object_hit, touching = self.scene.drive(v, w)
        collision = robot_hit or (object_hit and self._object_contacts_count)
        before = self._shaped
        rx, ry, ox, oy, ra, oa = self._measure()
        self._steps += 1
        lrx, lry = self._last_r
        lox, loy = self._last_o
        self._robot_travel += math.hypot(rx - lrx, ry - lry)
        self._object_travel += math.hypot(ox - lox, oy - loy)
        self._last_r, self._last_o = (rx, ry), (ox, oy)

        success = self._d_og <= self.d_success
        reward = self.reward(before, self._shaped, success=success, collision=collision)
        stalled = False
        if self.stall_steps is not None:
            ax, ay = self._stall_anchor
            if math.hypot(ox - ax, oy - ay) >= self.stall_distance:
                self._stall_anchor, self._stall_since = (ox, oy), self._steps
            elif self._steps - self._stall_since >= self.stall_steps:
                stalled = not success
        truncated = not success and (stalled or self._steps >= self.max_steps)
        info = self._info(success, collision, touching, stalled, rx, ry, ra, ox, oy, oa)
        info["robot_collision"] = robot_hit
        info["object_collision"] = object_hit
        return np.array(self._state, np.float32), float(reward), success, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from .render import Renderer

            self._renderer = Renderer(
                self.map,
                size=self.render_size,
                d_success=self.d_success,
                background=self.render_background,
            )
        s = self.scene
        return self._renderer.frame(
            (s.robot.position.x, s.robot.position.y, s.robot.angle),
            (s.object.position.x, s.object.position.y, s.object.angle),
        )

    def close(self) -> None:
        self._renderer = None

    # ------------------------------------------------------------------ start poses

    def _robot_gap(self, px: float, py: float, object_pose: Sequence[float]) -> float:
        """Distance from the robot's disc to the object's footprint (negative if they overlap)."""
        ox, oy, oyaw = object_pose
        fp = self.map.object
        r = self.map.robot.radius
        if fp.is_disc:
            return math.hypot(px - ox, py - oy) - fp.radius - r
        # The point in the object's frame, so that the footprint need not be moved.
        c, s = math.cos(oyaw), math.sin(oyaw)
        dx, dy = px - ox, py - oy
        return _outline_distance(c * dx + s * dy, -s * dx + c * dy, self._edges) - r

    def _outline_distance(self, px: float, py: float, object_pose: Sequence[float]) -> float:
        return self._robot_gap(px, py, object_pose) + self.map.robot.radius

    def _dlm_sampler(self):
        if self._sampler is None:
            from ..sampler import StartSampler  # needs the DLM, which needs the core's planners

            dlm = self._dlm if self._dlm is not None else _cached_dlm(self.map)
            self._sampler = StartSampler(dlm, self.map)
        return self._sampler

    def _draw_object(self, band: Any, robot_pose: tuple | None) -> tuple[float, float, float]:
        for _ in range(_MAX_TRIES):
            if band is not None or self.object_start == "dlm":
                low, high = (0.0, 1.0) if band is None else _number_pair(band, "options['band']")
                pose = tuple(
                    float(v) for v in self._dlm_sampler().sample(low, high, rng=self.np_random)
                )
            else:
                pose = self._free_object_pose()
            if robot_pose is None or self._robot_gap(robot_pose[0], robot_pose[1], pose) >= 0:
                return pose  # type: ignore[return-value]
        raise SamplingError(
            "no object start pose clear of the given robot_pose; move the robot "
            "or pass object_pose too"
        )

    def _free_object_pose(self) -> tuple[float, float, float]:
        x0, y0, x1, y1 = self.map.bounds
        rng = self.np_random
        for _ in range(_MAX_TRIES):
            x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
            yaw = rng.uniform(-math.pi, math.pi)
            if self._object_checker.is_free(x, y, yaw):
                return float(x), float(y), float(yaw)
        raise SamplingError(
            f"{self.map.name}: no collision-free object pose found in "
            f"{_MAX_TRIES} tries; the object may not fit in the map"
        )

    def _draw_robot(
        self, object_pose: tuple[float, float, float]
    ) -> tuple[tuple[float, float, float], str]:
        """A robot pose for ``object_pose`` and the placement that gave it."""
        for mode in _FALLBACKS[self.robot_start]:
            pose = getattr(self, f"_robot_{mode}")(object_pose)
            if pose is not None:
                return pose, mode
        raise SamplingError(
            f"{self.map.name}: no free robot pose next to the object at "
            f"{object_pose}; the map may be too tight for the robot"
        )

    def _robot_ok(self, x: float, y: float, object_pose) -> bool:
        return self._robot_gap(x, y, object_pose) > 0 and self._robot_checker.is_free(x, y)

    def _robot_near(self, object_pose) -> tuple[float, float, float] | None:
        lo, hi = self.robot_distance
        ox, oy, _ = object_pose
        reach = self.map.object.radius + hi
        rng = self.np_random
        for _ in range(_MAX_TRIES // 4):
            x, y = ox + rng.uniform(-reach, reach), oy + rng.uniform(-reach, reach)
            if lo <= self._outline_distance(x, y, object_pose) <= hi and self._robot_ok(
                x, y, object_pose
            ):
                return float(x), float(y), float(rng.uniform(-math.pi, math.pi))
        return None

    def _robot_behind(self, object_pose) -> tuple[float, float, float] | None:
        lo, hi = self.robot_distance
        ox, oy, _ = object_pose
        gx, gy = self._goal
        away = math.atan2(oy - gy, ox - gx)
        rng = self.np_random
        for _ in range(_MAX_TRIES // 20):
            phi = away + rng.uniform(-self.behind_spread, self.behind_spread)
            ux, uy = math.cos(phi), math.sin(phi)
            # Out along the ray to the outline, then the drawn distance beyond it.
            exit_t = self._ray_exit(ux, uy, object_pose)
            d = rng.uniform(lo, hi)
            t = exit_t + d
            x, y = ox + t * ux, oy + t * uy
            if self._robot_ok(x, y, object_pose):
                return float(x), float(y), math.atan2(oy - y, ox - x)
        return None

    def _ray_exit(self, ux: float, uy: float, object_pose: Sequence[float]) -> float:
        """Distance from the object's centre along the world direction (ux, uy) to its outline."""
        fp = self.map.object
        if fp.is_disc:
            return fp.radius
        c, s = math.cos(object_pose[2]), math.sin(object_pose[2])
        return _ray_exit(c * ux + s * uy, -s * ux + c * uy, self._edges)

    def _robot_uniform(self, object_pose) -> tuple[float, float, float] | None:
        x0, y0, x1, y1 = self.map.bounds
        rng = self.np_random
        for _ in range(_MAX_TRIES):
            x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
            if self._robot_ok(x, y, object_pose):
                return float(x), float(y), float(rng.uniform(-math.pi, math.pi))
        return None
