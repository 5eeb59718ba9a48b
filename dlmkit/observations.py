"""Per-step features of the pusher env's observation (three steps are stacked, newest first),
each observation an :class:`Observation` in :data:`OBSERVATIONS`, where a new one is added (its
name, size and summary reach the env config, the flags and their help from there). Plain
Python, in the core, so that the config and the command line list them without the simulator.

* ``paper`` (6 floats, eq. 7): d_ro, cos and sin of the object's bearing, d_rg, cos and sin of
  the goal's bearing; bearings relative to the robot's heading.
* ``pose`` (10): those six, then cos and sin of the robot's heading on the map and of the
  object's yaw times 2π / its symmetry period.
* ``geodesic`` (9): the six, then the object's path length to the goal (m) and cos and sin of
  its shortest-path direction relative to the robot's heading. Nothing in it depends on the
  map's size or frame, so one network shape serves every map; unlike the paper's six floats
  it changes when robot and object turn together about the goal, so it tells the two sides of
  a wall apart.
* ``ranges`` (25): the nine geodesic floats, then 8 range gaps round the object and 8 round
  the robot (:mod:`dlmkit.sensing`: 0 touching, 1 free for 1.5 m or more).
* ``ahead`` (13): the nine, then cos and sin of the directions to the points 0.5 m and 1.5 m
  ahead along the object's route (:mod:`dlmkit.lookahead`).
* ``sensing`` (29): the nine, the 16 gaps, then the two look-ahead directions. All in the
  robot's frame and of one size on every map: what a policy needs to steer round obstacles it
  has never met.
"""

from __future__ import annotations

import math

from .sensing_options import SensingOptions

__all__ = [
    "Observation",
    "OBSERVATIONS",
    "frame_bounds",
    "features",
    "uses_path",
    "sensing_of",
]


class Observation:
    """The paper's six floats of a step (eq. 7); a subclass appends its own.

    Attributes
    ----------
    name : str
    summary : str
        What the floats after the six say, for the help of ``--observation``.
    extra_size : int
        Floats after the six.
    uses_path : bool
        The extras read the path-length field (the env then builds it).
    sensing : SensingOptions or None
        What the extras read of the map round the bodies (:class:`dlmkit.sensing.MapSensing`;
        the env then builds it per map), or None.
    """

    name = "paper"
    summary = "object and goal as seen from the robot"
    extra_size = 0
    uses_path = False
    sensing: SensingOptions | None = None

    @property
    def size(self) -> int:
        """Floats per step."""
        return 6 + self.extra_size

    def extra_bounds(self, dmax: float, lmax: float) -> tuple[list[float], list[float]]:
        """(low, high) of the extras; ``dmax`` bounds straight distances, ``lmax`` paths."""
        return [], []

    def extra(
        self,
        ca: float,
        sa: float,
        object_yaw: float,
        yaw_factor: float,
        path: tuple[float, float, float] | None,
        sensed: list[float] | None = None,
    ) -> list[float]:
        """The extras from cos and sin of the robot's heading, the object's yaw, 2π / its
        symmetry period, the path-length field at the object and the sensing features."""
        return []


class PoseObservation(Observation):
    name = "pose"
    summary = "also the robot's heading and the object's yaw on the map"
    extra_size = 4

    def extra_bounds(self, dmax, lmax):
        return [-1.0] * 4, [1.0] * 4

    def extra(self, ca, sa, object_yaw, yaw_factor, path, sensed=None):
        k = yaw_factor * object_yaw
        return [ca, sa, math.cos(k), math.sin(k)]


class GeodesicObservation(Observation):
    name = "geodesic"
    summary = (
        "also the object's path length to the goal and its path direction as seen from the robot"
    )
    extra_size = 3
    uses_path = True

    def extra_bounds(self, dmax, lmax):
        return [0.0, -1, -1], [lmax, 1, 1]

    def extra(self, ca, sa, object_yaw, yaw_factor, path, sensed=None):
        length, ux, uy = path  # type: ignore[misc]
        return [length, ux * ca + uy * sa, uy * ca - ux * sa]


class SensingObservation(GeodesicObservation):
    """The geodesic floats, then what :class:`dlmkit.sensing.MapSensing` with ``sensing``
    reads round the object and the robot."""

    def __init__(self, name: str, summary: str, sensing: SensingOptions):
        self.name, self.summary, self.sensing = name, summary, sensing
        self.extra_size = GeodesicObservation.extra_size + sensing.size

    def extra_bounds(self, dmax, lmax):
        low, high = super().extra_bounds(dmax, lmax)
        s_low, s_high = self.sensing.bounds()  # type: ignore[union-attr]
        return low + s_low, high + s_high

    def extra(self, ca, sa, object_yaw, yaw_factor, path, sensed=None):
        return super().extra(ca, sa, object_yaw, yaw_factor, path) + sensed  # type: ignore[operator]


#: The observations by name, in the order ``--help`` lists them.
OBSERVATIONS: dict[str, Observation] = {
    o.name: o
    for o in (
        Observation(),
        PoseObservation(),
        GeodesicObservation(),
        SensingObservation(
            "ranges",
            "the geodesic floats, then range gaps round the object and the robot",
            SensingOptions(lookahead=()),
        ),
        SensingObservation(
            "ahead",
            "the geodesic floats, then the route's direction 0.5 and 1.5 m ahead",
            SensingOptions(object_rays=0, robot_rays=0),
        ),
        SensingObservation(
            "sensing",
            "the geodesic floats, the range gaps and the route ahead",
            SensingOptions(),
        ),
    )
}


def sensing_of(kind: str) -> SensingOptions | None:
    """What the observation reads of the map round the bodies, or None."""
    return OBSERVATIONS[kind].sensing


def uses_path(kind: str) -> bool:
    """Whether the observation reads the path-length field (the env then builds it)."""
    return OBSERVATIONS[kind].uses_path


def frame_bounds(kind: str, dmax: float, lmax: float) -> tuple[list[float], list[float]]:
    """(low, high) of one step's features; ``dmax`` bounds straight distances (m) and
    ``lmax`` path lengths."""
    low, high = OBSERVATIONS[kind].extra_bounds(dmax, lmax)
    return [0.0, -1, -1, 0, -1, -1] + low, [dmax, 1, 1, dmax, 1, 1] + high


def features(
    kind: str,
    robot: tuple[float, float, float],
    obj: tuple[float, float, float],
    goal: tuple[float, float],
    *,
    yaw_factor: float = 0.0,
    path: tuple[float, float, float] | None = None,
    sensed: list[float] | None = None,
) -> list[float]:
    """One step's features.

    Parameters
    ----------
    kind : str
        A name in :data:`OBSERVATIONS`.
    robot, obj : (x, y, yaw)
    goal : (x, y)
    yaw_factor : float
        2π / the object's symmetry period (0 for a disc), for ``pose``.
    path : (length, ux, uy), optional
        The path-length field at the object (:meth:`dlmkit.field.PathField.at`), for
        ``geodesic`` and the sensing kinds.
    sensed : list of float, optional
        :meth:`dlmkit.sensing.MapSensing.features` at the poses, for the sensing kinds.

    Examples
    --------
    >>> f = features("geodesic", (0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0), (1.0, 2.0),
    ...              path=(2.5, 0.0, 1.0))
    >>> [round(v, 3) + 0.0 for v in f]
    [1.0, 0.0, -1.0, 2.236, 0.894, -0.447, 2.5, 1.0, 0.0]
    """
    rx, ry, a = robot
    ox, oy, oa = obj
    gx, gy = goal
    ca, sa = math.cos(a), math.sin(a)
    dxo, dyo, dxg, dyg = ox - rx, oy - ry, gx - rx, gy - ry
    d_ro = math.hypot(dxo, dyo)
    d_rg = math.hypot(dxg, dyg)
    # cos and sin of (bearing - heading) without atan2
    out = [d_ro, 1.0, 0.0, d_rg, 1.0, 0.0]
    if d_ro > 0:
        out[1], out[2] = (dxo * ca + dyo * sa) / d_ro, (dyo * ca - dxo * sa) / d_ro
    if d_rg > 0:
        out[4], out[5] = (dxg * ca + dyg * sa) / d_rg, (dyg * ca - dxg * sa) / d_rg
    return out + OBSERVATIONS[kind].extra(ca, sa, oa, yaw_factor, path, sensed)
