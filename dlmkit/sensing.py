"""What a pusher can sense near it on any map: the room round the object and the robot, and
where the route goes a little ahead, as features of one fixed size on every map.

**Ranges.** A ray leaves a body's centre; its reading is the gap between the body's outline
and the first blocked cell along the ray, divided by ``max_range`` and clipped to [0, 1]: 0 when
the outline touches (or overlaps) a blocked cell in that direction, 1 when nothing is within
``max_range`` of it. Measuring from the outline rather than the centre makes a reading mean the
same for a long pallet and a small disc: how far the body can move that way before it hits.
Blocked cells are the obstacles and the outside of the boundary, a cell being blocked when its
centre is (the rule of the DLM's raster, :func:`dlmkit.cspace.rasterise`), or an occupancy
map's own cells; beyond the grid is blocked. The static map only: the robot's rays pass through
the object, whose pose the observation already holds.

A ray is sampled every half cell; the hit lies half-way between the last free sample and the
first blocked one, so it is within a quarter cell of where the ray enters the raster's blocked
cells (except where it clips a corner of a cell by less than half a cell), and within about
one cell of the obstacle's true edge unless the ray grazes that edge.

**Features** (:class:`MapSensing`): the object's gaps, the robot's gaps, and the directions to
points ahead along the object's route (:class:`dlmkit.lookahead.Lookahead`), everything in the
robot's frame like the rest of the pusher's observation. Ray k points at the robot's heading +
2 pi k / n (counter-clockwise, ray 0 straight ahead), for the object's rays (from its centre)
and the robot's (from its centre).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import ndimage

from .cspace import rasterise
from .errors import ConfigError
from .field import PathField
from .grid import Grid
from .lookahead import Lookahead
from .maps import Footprint, Map
from .raster import blocked_on
from .sensing_options import SensingOptions, _check_range, _check_rays

__all__ = [
    "blocked_cells",
    "footprint_extent",
    "RangeSensor",
    "SensingOptions",
    "MapSensing",
]

Pose = tuple[float, float, float]


def blocked_cells(m: Map, grid: Grid | None = None) -> tuple[np.ndarray, Grid]:
    """The map's blocked cells: obstacles and the outside of the boundary.

    Parameters
    ----------
    m : Map
    grid : Grid, optional
        Default: the map's bounds at its resolution (the DLM's grid).

    Returns
    -------
    (blocked, grid) : ndarray of shape (H, W), bool, and Grid
        A cell is blocked when its centre lies in an obstacle or outside the boundary; an
        occupancy map's own cells where the grid is theirs.

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> m = map_from_dict({"resolution": 1.0, "boundary": {"rect": [0, 0, 4, 4]}, "goal": [3, 3],
    ...                    "obstacles": [{"rect": {"center": [1, 1], "size": [2, 2]}}],
    ...                    "object": {"circle": {"radius": 0.3}}})
    >>> blocked_cells(m)[0].astype(int)
    array([[0, 0, 0, 0],
           [0, 0, 0, 0],
           [1, 1, 0, 0],
           [1, 1, 0, 0]])
    """
    grid = grid if grid is not None else Grid.covering(m.bounds, m.resolution)
    own = blocked_on(m, grid)
    if own is not None:
        return np.asarray(own, bool), grid
    inside = np.zeros(grid.shape, np.uint8)
    rasterise(inside, [("poly", m.boundary)], grid)
    solid = np.zeros(grid.shape, np.uint8)
    prims = [
        ("circle", o.center, o.radius) if o.is_circle else ("poly", o.vertices) for o in m.obstacles
    ]
    if prims:
        rasterise(solid, prims, grid)
    return (inside == 0) | (solid > 0), grid


def footprint_extent(footprint: Footprint, angles: np.ndarray) -> np.ndarray:
    """How far the footprint reaches from its centre along rays at body-frame ``angles``: the
    last crossing of its outline (the radius for a disc; 0 where a ray misses a polygon that
    does not hold its centre).

    Examples
    --------
    >>> fp = Footprint.rect((1.2, 0.8))
    >>> footprint_extent(fp, np.array([0.0, math.pi / 2, math.pi / 4])).round(3).tolist()
    [0.6, 0.4, 0.566]
    """
    angles = np.asarray(angles, float)
    if footprint.is_disc:
        return np.full(angles.shape, footprint.radius)
    a = footprint.vertices
    e = np.roll(a, -1, axis=0) - a
    dx, dy = np.cos(angles)[..., None], np.sin(angles)[..., None]
    den = dx * e[:, 1] - dy * e[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0]) / den  # along the ray
        u = (a[:, 0] * dy - a[:, 1] * dx) / den  # along the edge
    hit = (den != 0) & (u >= -1e-12) & (u <= 1 + 1e-12) & (t > 0)
    return np.where(hit, t, 0.0).max(axis=-1)


class RangeSensor:
    """Range readings round one body, from a map's blocked cells.

    Parameters
    ----------
    blocked : ndarray of shape (H, W), bool
        Blocked cells of ``grid`` (:func:`blocked_cells`).
    grid : Grid
    footprint : Footprint
        The body whose outline the gaps are measured from.
    rays : int
        Rays at the heading + 2 pi k / rays, k = 0 .. rays - 1.
    max_range : float
        Gap (m) that reads 1.

    Examples
    --------
    >>> from dlmkit.grid import Grid
    >>> blocked = np.zeros((8, 8), bool); blocked[:, 7] = True      # a wall at x >= 7
    >>> s = RangeSensor(blocked, Grid((0.0, 0.0), 1.0, (8, 8)), Footprint.disc(0.5),
    ...                 rays=4, max_range=4.0)
    >>> s.hits(3.3, 4.6, 0.0).tolist()  # ahead, left, behind; right is beyond 0.5 + 4 m
    [3.75, 3.25, 3.25, inf]
    >>> s.read((3.3, 4.6, 0.0), 0.0).tolist()  # the gaps from the disc's outline / 4 m
    [0.8125, 0.6875, 0.6875, 1.0]
    """

    def __init__(
        self,
        blocked: np.ndarray,
        grid: Grid,
        footprint: Footprint,
        *,
        rays: int = 8,
        max_range: float = 1.5,
    ):
        blocked = np.asarray(blocked, bool)
        if blocked.shape != grid.shape:
            raise ConfigError(f"range sensor: blocked cells {blocked.shape} are not the grid's")
        _check_rays(rays, "rays", least=1)
        _check_range(max_range)
        self.grid, self.footprint = grid, footprint
        self.rays, self.max_range = int(rays), float(max_range)
        res = grid.resolution
        self._step = res / 2
        samples = math.ceil((footprint.radius + max_range) / self._step) + 2
        reach = (samples - 1) * 0.5  # cells
        # a border of blocked cells wider than a ray's reach: no ray from inside the grid leaves
        # the padded raster, so no sample needs clipping
        pad = math.ceil(reach) + 2
        h, w = grid.shape
        padded = np.ones((h + 2 * pad, w + 2 * pad), bool)
        padded[pad:-pad, pad:-pad] = blocked
        self._blocked = padded.ravel()
        self._pad, self._h, self._w, self._stride = pad, h, w, w + 2 * pad
        # distance (cells) from each cell centre to the nearest blocked cell's centre: where it
        # exceeds the reach by a cell diagonal, no ray can hit anything
        self._open = (ndimage.distance_transform_edt(~padded) > reach + 1.5).ravel()
        angles = np.arange(rays) * (2 * math.pi / rays)
        self._angles = angles
        t = np.arange(samples) * 0.5  # cells
        self._dx, self._dy = np.outer(np.cos(angles), t), np.outer(np.sin(angles), t)
        self._last = samples - 1
        # the footprint's extent at 1/4 degree or finer, ray k of the table every `every` rows
        self._every = math.ceil(1440 / rays)
        table = np.arange(rays * self._every) * (2 * math.pi / (rays * self._every))
        self._extent = footprint_extent(footprint, table)
        self._extent_list = self._extent.tolist()

    def _first(self, x: float, y: float, heading: float) -> np.ndarray:
        """Index of the first blocked sample along each ray (the last sample when none)."""
        (x0, y0), inv, pad = self.grid.origin, 1.0 / self.grid.resolution, self._pad
        gx = (x - x0) * inv + pad  # continuous column in the padded raster
        gy = self._h + pad - (y - y0) * inv  # continuous row, cell tops at integers
        if not (pad - 1 < gx < self._w + pad + 1 and pad - 1 < gy < self._h + pad + 1):
            return np.zeros(self.rays, np.intp)  # far outside the grid: blocked
        if self._open[int(gy) * self._stride + int(gx)]:
            return np.full(self.rays, self._last, np.intp)
        c, s = math.cos(heading), math.sin(heading)
        col = self._dx * c
        col -= self._dy * s
        col += gx
        row = self._dx * s
        row += self._dy * c
        np.subtract(gy, row, out=row)
        # float -> int truncates, a floor here: every sample lies inside the padded raster
        cells = row.astype(np.intp)
        cells *= self._stride
        cells += col.astype(np.intp)
        b = self._blocked[cells]
        b[:, -1] = True
        return b.argmax(axis=1)

    def hits(self, x: float, y: float, heading: float) -> np.ndarray:
        """Distance (m) from (x, y) along each ray to the first blocked cell; inf when none is
        within the body's radius plus ``max_range``.

        Returns
        -------
        ndarray of shape (rays,)
        """
        first = self._first(x, y, heading)
        hit = np.maximum(first - 0.5, 0.0) * self._step
        return np.where(first < self._last, hit, np.inf)

    def read(self, pose: Sequence[float], heading: float) -> np.ndarray:
        """Gaps between the body at ``pose`` (x, y, yaw) and the blocked cells along the rays at
        ``heading``, over ``max_range``, in [0, 1].

        Returns
        -------
        ndarray of shape (rays,)
        """
        return np.array(self.read_list(pose, heading))

    def read_list(self, pose: Sequence[float], heading: float) -> list[float]:
        """:meth:`read` as a list, quicker for a few rays."""
        x, y, yaw = pose
        n, every, step, r = len(self._extent), self._every, self._step, self.max_range
        turn = round((heading - yaw) * n / (2 * math.pi))
        ext = self._extent_list
        out = []
        for k, first in enumerate(self._first(x, y, heading).tolist()):
            gap = ((first - 0.5) * step - ext[(k * every + turn) % n]) / r
            out.append(0.0 if gap < 0.0 else 1.0 if gap > 1.0 else gap)
        return out


class MapSensing:
    """A map's precomputed sensing data and the features it gives at a pose state.

    Parameters
    ----------
    m : Map
        Its object and robot footprints are the bodies sensed.
    field : PathField, optional
        The object's path field (``PathField.from_dlm(dlm)``); needed when
        ``options.lookahead`` is not empty. Its grid is the raster's.
    options : SensingOptions
    grid : Grid, optional
        The raster's grid when there is no field; default the map's bounds at its resolution.

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> m = map_from_dict({"resolution": 0.1, "boundary": {"rect": [0, 0, 4, 2]},
    ...                    "goal": [3, 1], "object": {"circle": {"radius": 0.2}},
    ...                    "robot": {"radius": 0.1}})
    >>> s = MapSensing(m, options=SensingOptions(object_rays=4, robot_rays=0, lookahead=()))
    >>> [round(v, 2) for v in s.features((0.5, 1.0, 0.0), (1.0, 1.0, 0.0))]
    [1.0, 0.55, 0.55, 0.52]
    """

    def __init__(
        self,
        m: Map,
        field: PathField | None = None,
        options: SensingOptions | None = None,
        grid: Grid | None = None,
    ):
        self.options = o = options if options is not None else SensingOptions()
        if o.lookahead and field is None:
            raise ConfigError(
                "sensing: the look-ahead needs the map's path field; pass "
                "field=PathField.from_dlm(dlm), or options with lookahead=()"
            )
        grid = field.grid if field is not None else grid
        blocked, self.grid = blocked_cells(m, grid)
        self.object_ranges = self.robot_ranges = self.lookahead = None
        if o.object_rays:
            self.object_ranges = RangeSensor(
                blocked, self.grid, m.object, rays=o.object_rays, max_range=o.max_range
            )
        if o.robot_rays:
            self.robot_ranges = RangeSensor(
                blocked, self.grid, m.robot, rays=o.robot_rays, max_range=o.max_range
            )
        if o.lookahead:
            self.lookahead = Lookahead(field, m.goal, o.lookahead)  # type: ignore[arg-type]

    @property
    def size(self) -> int:
        return self.options.size

    def bounds(self) -> tuple[list[float], list[float]]:
        return self.options.bounds()

    def features(self, robot: Pose, obj: Pose) -> list[float]:
        """The features at robot pose ``robot`` and object pose ``obj`` (x, y, yaw): object
        gaps, robot gaps, then cos and sin of each look-ahead direction, all in the robot's
        frame (:meth:`SensingOptions.names`)."""
        heading = robot[2]
        out: list[float] = []
        if self.object_ranges is not None:
            out += self.object_ranges.read_list(obj, heading)
        if self.robot_ranges is not None:
            out += self.robot_ranges.read_list(robot, heading)
        if self.lookahead is not None:
            out += self.lookahead.direction_list(obj[0], obj[1], heading)
        return out
