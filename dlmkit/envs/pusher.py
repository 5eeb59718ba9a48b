"""The pusher env: a disc robot pushes an object to a goal on any dlmkit map (paper §IV, §V)."""

from __future__ import annotations

import math
import operator
import os
import weakref
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..env_config import EnvConfig
from ..errors import ConfigError
from ..maps import WAREHOUSE, Map
from ..observations import OBSERVATIONS, features, frame_bounds, sensing_of, uses_path
from ..rewards import Reward
from ..sampler import StartSampler
from ..task import OneMap, Task, TaskSource
from .cache import SHARED, EnvCache, warehouse_map
from .options import read_options
from .physics import PushScene

__all__ = ["PusherEnv", "ACTIONS", "WAREHOUSE", "warehouse_map", "RENDER_MODES"]

RENDER_MODES = ("rgb_array",)

#: Action names in index order; (forward sign, turn sign) for each.
ACTIONS: tuple[tuple[str, int, int], ...] = (
    ("F", 1, 0),
    ("B", -1, 0),
    ("FL", 1, 1),
    ("FR", 1, -1),
    ("BL", -1, 1),
    ("BR", -1, -1),
)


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

    with v = ``linear_speed`` and w = ``angular_speed`` (0.3 m/s and 1 rad/s by default).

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

    D is the diagonal of the map's bounding box plus 1 m; with a task source of many maps
    (:class:`dlmkit.many_maps.ManyMaps`) distances and path lengths are bounded by infinity
    instead, so the space is the same on every map (the values are metres, unnormalised, on
    any map).

    ``observation="pose"`` gives ``Box(30,)``: 10 floats per step, the six above and then
    cos and sin of the robot's heading on the map and of the object's yaw times 2 pi / its
    symmetry period (a rectangle's yaw enters doubled; a disc gives 1, 0). The paper's six
    floats do not change when robot and object turn together about the goal, so they cannot
    tell where the walls are; these four can.

    ``observation="geodesic"`` gives ``Box(27,)``: 9 floats per step, the six above and then
    the object's path length to the goal round the obstacles (m, 0 to the field's maximum) and
    cos and sin of its shortest-path direction relative to the robot's heading, read from the
    DLM's distance field (:class:`dlmkit.field.PathField`). Map-independent, like the six: it
    tells two sides of a wall apart and points the way round it.

    ``observation="sensing"`` gives ``Box(87,)``: 29 floats per step, the nine geodesic ones,
    then 8 range gaps round the object and 8 round the robot (0 where the body's outline
    touches a wall or an obstacle that way, 1 where it is free for ``max_range`` = 1.5 m; ray
    k at the robot's heading + k * 45 deg; :class:`dlmkit.sensing.MapSensing`), then cos and
    sin of the directions to the points 0.5 m and 1.5 m ahead along the object's route, in the
    robot's frame. ``"ranges"`` (25 floats per step: the nine and the gaps) and ``"ahead"``
    (13: the nine and the route ahead) are its two halves. What it sees near the bodies is what
    lets one policy push on maps it never met.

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

    ``reward`` chooses d_og: the straight distance (``"euclidean"``, the paper), the object's
    path length round the obstacles (``"geodesic"``), or no shaping at all (``"sparse"``: the
    success reward and the contact penalty only). ``shaping_discount=γ`` turns the shaping into
    the potential-based form γ·Φ(s′) − Φ(s), Φ = −(w_ro·d_ro + w_og·d_og), which leaves the
    optimal policies unchanged (see :mod:`dlmkit.rewards`).

    ## Starting State

    Every start comes from the env's task source (``tasks``, :class:`dlmkit.task.OneMap`
    unless given): the one start placement of dlmkit, which the trainer, the
    :class:`~dlmkit.envs.curriculum.CurriculumWrapper` and ``dlmkit eval`` use too, so that an
    agent trained on this env's own starts is tested on the same ones.

    ``reset(options={"object_pose": (x, y, yaw), "robot_pose": (x, y, yaw)})`` places the bodies
    (either key may be left out); a pose that collides raises :class:`~dlmkit.errors.ConfigError`.
    ``options={"band": (low, high)}`` draws the object from that band of the start sampler's
    layer. A task source of many maps (:class:`dlmkit.many_maps.ManyMaps`) draws a map first;
    the env then plays it — its scene, DLM and path field — and ``options["map"]`` (a map of
    that source) picks one. Otherwise:

    * the object (``object_start``): ``"dlm"`` (default) — uniform over the valid start cells of
      the map's difficulty level map with :class:`dlmkit.sampler.StartSampler` (layer ``total``,
      band [0, 1)), a pose uniform inside the cell, yaw uniform, collision-free; ``"free"`` —
      uniform over the collision-free poses of the whole boundary box, no DLM needed.
    * the robot (``robot_side``): next to the object, its centre at an outline distance in
      ``robot_distance``, facing the object's centre, on any side (``"any"``) or within 45° of
      the far side as seen from the goal (``"behind"``, :func:`dlmkit.robot_start.sample_robot`).
      Where nothing fits behind a drawn object, other object poses are drawn (20), then the
      robot goes to any side of the last; next to a given object pose it goes to any side at
      once. The reset info's ``robot_start`` says which side placed the robot ("given" for
      ``options["robot_pose"]``), and :attr:`task` holds the episode's start.

    All draws use ``self.np_random``; the same seed and actions give identical trajectories.

    ## Episode End

    * Termination: the object's centre is within ``d_success`` of the goal
      (``info["is_success"]`` is True).
    * Truncation: the episode's step limit has passed, or — when ``stall_steps`` is set — the
      object has moved less than ``stall_distance`` over the last ``stall_steps`` steps
      (``info["stalled"]``). Neither is a success.

    The step limit (:attr:`step_limit`, reset info ``step_limit``) is ``max_steps`` (1000) with
    ``step_limit="fixed"`` (the default; the ``paper`` and ``tuned`` settings). ``"path"`` fits
    it to the start: ``max(limit_floor, ceil(L / (limit_speed * control_period)))``, L the
    object's path length to the goal at its start (m), ``limit_speed`` a nominal speed along
    the route (0.05 m/s), ``limit_floor`` 100 steps; not capped by ``max_steps``, so a start
    25 m away is not cut off at 100 steps (:meth:`EnvConfig.steps_for`).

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
    config : EnvConfig, optional
        The env's settings (:class:`dlmkit.env_config.EnvConfig`: each one's default, values
        and meaning), in five groups:

        * reward: ``reward``, ``success_reward``, ``contact_penalty``, ``contact_mode``,
          ``contact_bodies`` (the paper says only "collides with obstacles or walls"; by
          default the pushed object's contacts count too), ``robot_object_weight``,
          ``object_goal_weight``, ``shaping_discount``;
        * observation: ``observation``;
        * physics: ``control_period`` (seconds per step; the paper does not give it: 0.1 s
          is a common ROS ``cmd_vel`` rate and lets a 1000-step episode cover 30 m of
          driving; DQN learns the warehouse far better at 1.0 s, which the paper's own figures
          point to, ``docs/train.md``), ``linear_speed``, ``angular_speed``, ``physics`` (a
          :class:`PhysicsConfig`: substeps, friction, collision slop, drive caps);
        * starts: ``object_start``, ``robot_side``, ``robot_distance``, ``wall_band`` (of the
          env's own DLM: no object start nearer the boundary, eq. 11);
        * limits: ``d_success`` (not given by the paper; 0.5 m was the only value with which
          an early DQN probe learned of those tried; 0.3 m keeps the goal under the pallet at
          success), ``max_steps``, ``stall_steps``, ``stall_distance``, ``step_limit``,
          ``limit_speed``, ``limit_floor``.
    **settings
        Fields of :class:`~dlmkit.env_config.EnvConfig` that replace those of ``config``
        (``PusherEnv(d_success=0.3)``, as ``gym.make`` passes them).
    tasks : TaskSource, optional
        Where the episodes start (:mod:`dlmkit.task`); default: a :class:`~dlmkit.task.OneMap`
        on the map and the DLM with the config's starts group. Its tasks must be on ``map``.
    dlm : DifficultyMap, optional
        A prebuilt DLM for the starts and the path-length field; when None,
        ``build_dlm(map, wall_band=wall_band, planner="fmm")`` on first use, from ``cache``.
    cache : EnvCache, optional
        The maps (by file) and DLMs that envs share (:class:`dlmkit.envs.cache.EnvCache`);
        default :data:`dlmkit.envs.cache.SHARED`.
    render_size : int, default 480
        Longer side of rendered frames in pixels.
    render_background : ndarray or DifficultyMap, optional
        A DLM or an image (H, W) / (H, W, 3) covering the map's bounds, drawn under the scene.

    ## Version History

    * v0: First version: pymunk physics in metres, 4-point floor friction, kinematic drive;
      later within v0: the geodesic and sparse rewards and the geodesic observation, and the
      robot placed by the sampler (``robot_side`` replaces ``robot_start``).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 10}

    def __init__(
        self,
        map: Map | str | os.PathLike | None = None,
        render_mode: str | None = None,
        *,
        config: EnvConfig | None = None,
        tasks: TaskSource | None = None,
        dlm: Any = None,
        cache: EnvCache | None = None,
        render_size: int = 480,
        render_background: Any = None,
        **settings: Any,
    ):
        unknown = sorted(set(settings) - set(EnvConfig.names()))
        if unknown:  # as for any unknown keyword argument
            raise TypeError(
                f"PusherEnv got unexpected keyword argument(s) {', '.join(unknown)}; its settings "
                f"are the fields of EnvConfig: {', '.join(EnvConfig.names())}"
            )
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ConfigError(
                f"render_mode: {render_mode!r} is not supported; use None or 'rgb_array'"
            )
        self.config = cfg = (config if config is not None else EnvConfig()).replace(**settings)
        self.cache = cache if cache is not None else SHARED
        self.map = m = self.cache.map(map)
        self.render_mode = render_mode
        self.reward = Reward.of(cfg)
        self._object_contacts_count = cfg.contact_bodies == "both"
        self._dlm = dlm
        # The DLM's sampler is made on first need; asked for through a weak reference, so that
        # the env and its task source hold no cycle and the env is freed once dropped.
        self.tasks = tasks if tasks is not None else OneMap.of(m, _SamplerOf(self), cfg)
        self.task: Task | None = None  # the start of the current episode
        self.render_size, self.render_background = int(render_size), render_background
        self._renderer = None
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1 / cfg.control_period))}
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.path_field = self._path_field()
        self._sensings: dict[int, tuple[Map, Any]] = {}  # id(map): (map, its MapSensing)
        self.sensing = self._sensing_of(m)
        self._frame = OBSERVATIONS[cfg.observation].size  # floats per step; 3 steps stacked
        self.observation_space = self._observation_space()
        # the object's yaw enters as (cos, sin) of yaw * 2 pi / its symmetry period
        sym = m.object.symmetry
        self._yaw_factor = 0.0 if sym == 0 else 2 * math.pi / sym
        self._commands = [(sv * cfg.linear_speed, sw * cfg.angular_speed) for _, sv, sw in ACTIONS]
        self._goal = (float(m.goal[0]), float(m.goal[1]))
        self.scene = PushScene(m, cfg.physics, cfg.control_period)
        self._state = [0.0] * (3 * self._frame)  # episode state: set by reset()
        self._steps = self._stall_since = 0
        self.step_limit = cfg.max_steps  # of the current episode: set by reset()
        self._d_ro = self._d_og = self._d_rg = self._path_og = 0.0
        self._shaped = (0.0, 0.0)  # (d_ro, d_og) as the reward reads them
        self._robot_travel = self._object_travel = 0.0
        self._last_r = self._last_o = self._stall_anchor = (0.0, 0.0)

    def _path_field(self):
        """The path-length field, where the reward, the observation or the step limit reads
        it."""
        cfg = self.config
        if not (self.reward.uses_path or uses_path(cfg.observation) or cfg.step_limit == "path"):
            return None
        field_of = getattr(self.tasks, "field_of", None)
        if field_of is not None:  # many maps: the source's cache holds it
            return field_of(self.map)
        from ..field import PathField

        return PathField.from_dlm(self.dlm)

    def _sensing_of(self, m: Map):
        """The :class:`~dlmkit.sensing.MapSensing` of map ``m`` where the observation reads
        one, else None; the last few maps' are kept."""
        options = sensing_of(self.config.observation)
        if options is None:
            return None
        held = self._sensings.get(id(m))
        if held is not None and held[0] is m:
            return held[1]
        from ..sensing import MapSensing

        field = self.path_field if options.lookahead else None
        sensing = MapSensing(m, field, options, grid=None if field else self.dlm.grid)
        if len(self._sensings) >= 16:
            self._sensings.pop(next(iter(self._sensings)))
        self._sensings[id(m)] = (m, sensing)
        return sensing

    def _place(self, options: dict[str, Any]) -> Task:
        """The episode's task: from the source, on ``options["map"]`` where given."""
        m = options.pop("map", None)
        if m is None or m is self.map and not hasattr(self.tasks, "source_of"):
            return self.tasks.place(self.np_random, **options)
        if not hasattr(self.tasks, "source_of"):
            raise ConfigError(
                f"options['map']: {getattr(m, 'name', m)!r} is not this env's map "
                f"{self.map.name!r}, and its task source holds one map"
            )
        return self.tasks.place(self.np_random, map=m, **options)

    def _use_map(self, m: Map) -> None:
        """Play map ``m`` of a many-maps source from now on: its scene, DLM and path
        field."""
        cfg = self.config
        self.map = m
        self._dlm = self.tasks.dlm_of(m)
        if self.path_field is not None:
            self.path_field = self.tasks.field_of(m)
        self.sensing = self._sensing_of(m)
        sym = m.object.symmetry
        self._yaw_factor = 0.0 if sym == 0 else 2 * math.pi / sym
        self._goal = (float(m.goal[0]), float(m.goal[1]))
        self.scene = PushScene(m, cfg.physics, cfg.control_period)
        self._renderer = None

    def _observation_space(self) -> spaces.Box:
        """Three stacked frames of the observation's features, bounded on this map."""
        if hasattr(self.tasks, "dlm_of"):  # many maps: the same bounds on every map
            dmax = lmax = math.inf
        else:
            x0, y0, x1, y1 = self.map.bounds
            dmax = math.hypot(x1 - x0, y1 - y0) + 1.0
            lmax = self.path_field.maximum if self.path_field is not None else dmax
        low, high = frame_bounds(self.config.observation, dmax, lmax)
        return spaces.Box(
            np.tile(np.array(low, np.float32), 3),
            np.tile(np.array(high, np.float32), 3),
            dtype=np.float32,
        )

    @property
    def dlm(self):
        """The DLM of the env's starts and path-length field: the one it was given, else the
        map's with default options and ``wall_band`` (built on first use)."""
        if self._dlm is None:
            self._dlm = self.cache.dlm(self.map, self.config.wall_band)
        return self._dlm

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
            self.config.observation,
            (rx, ry, ra),
            (ox, oy, oa),
            self._goal,
            yaw_factor=self._yaw_factor,
            path=path,
            sensed=None
            if self.sensing is None
            else self.sensing.features((rx, ry, ra), (ox, oy, oa)),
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
        task = self._place(read_options(options))
        if task.map is not self.map:
            if not hasattr(self.tasks, "dlm_of"):
                raise ConfigError(
                    f"tasks: drew a start on map {task.map.name!r}, but this env plays "
                    f"{self.map.name!r}; give the env a task source of its own map"
                )
            self._use_map(task.map)
        self.task = task
        self.scene.place(task.robot_pose, task.object_pose)
        self._steps = 0
        self._robot_travel = self._object_travel = 0.0
        rx, ry, ox, oy, ra, oa = self._measure()
        self._state = self._state[: self._frame] * 3
        self._last_r, self._last_o = (rx, ry), (ox, oy)
        self._stall_anchor, self._stall_since = (ox, oy), 0
        self.step_limit = self.config.steps_for(self._path_og)
        info = self._info(False, False, False, False, rx, ry, ra, ox, oy, oa)
        info["robot_collision"] = info["object_collision"] = False
        info["robot_start"] = task.robot_start
        info["map"] = self.map.name
        info["step_limit"] = self.step_limit
        return np.array(self._state, np.float32), info

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        try:
            a = operator.index(action)  # ints, numpy integers and 0-d integer arrays
        except TypeError:
            a = -1
        if not 0 <= a < len(ACTIONS):
            raise ConfigError(f"action: {action!r} is not in Discrete(6); use an integer 0..5")
        v, w = self._commands[a]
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

        cfg = self.config
        success = self._d_og <= cfg.d_success
        reward = self.reward(before, self._shaped, success=success, collision=collision)
        stalled = False
        if cfg.stall_steps is not None:
            ax, ay = self._stall_anchor
            if math.hypot(ox - ax, oy - ay) >= cfg.stall_distance:
                self._stall_anchor, self._stall_since = (ox, oy), self._steps
            elif self._steps - self._stall_since >= cfg.stall_steps:
                stalled = not success
        truncated = not success and (stalled or self._steps >= self.step_limit)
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
                d_success=self.config.d_success,
                background=self.render_background,
            )
        s = self.scene
        return self._renderer.frame(
            (s.robot.position.x, s.robot.position.y, s.robot.angle),
            (s.object.position.x, s.object.position.y, s.object.angle),
        )

    def close(self) -> None:
        self._renderer = None


class _SamplerOf:
    """The start sampler of an env's DLM, made when first called."""

    def __init__(self, env: PusherEnv) -> None:
        self._env = weakref.ref(env)

    def __call__(self) -> StartSampler:
        env = self._env()
        if env is None:
            raise ConfigError("this task source's env was closed and dropped; draw from a new env")
        return StartSampler(env.dlm, env.map)
