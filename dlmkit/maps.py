"""Map model and readers: dlmkit's YAML polygon maps (version 1) and ROS map_server maps.

A :class:`Map` is plain geometry in metres: a boundary polygon, obstacles (polygons and circles),
a goal, the robot's disc and the footprint of the pushed object. Everything downstream (C-space,
planners, DLM, sampler, simulator) reads only this model.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from .errors import MapError

__all__ = [
    "WAREHOUSE",
    "Footprint",
    "Obstacle",
    "Map",
    "Occupancy",
    "load_map",
    "map_from_dict",
    "rect_vertices",
    "rotate",
    "occupancy_from_ros",
    "ccw",
    "convex_hull",
    "is_convex",
]

#: The paper's warehouse (Table 2, Fig. 5), shipped with the package.
WAREHOUSE = Path(__file__).resolve().parent / "data" / "warehouse.yaml"

_CIRCLE_SEGMENTS = 64  # polygon sides used where a circle must become a polygon (shapely only)


def rotate(points: np.ndarray, yaw: float) -> np.ndarray:
    """Points (N, 2) turned counter-clockwise by ``yaw`` radians about the origin.

    Examples
    --------
    >>> rotate(np.array([[1.0, 0.0]]), math.pi / 2).round(12).tolist()
    [[0.0, 1.0]]
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return points @ np.array([[c, s], [-s, c]])


def rect_vertices(center: Sequence[float], size: Sequence[float], yaw: float = 0.0) -> np.ndarray:
    """Corners of a rotated rectangle, counter-clockwise.

    Examples
    --------
    >>> rect_vertices((0, 0), (2, 1)).tolist()
    [[-1.0, -0.5], [1.0, -0.5], [1.0, 0.5], [-1.0, 0.5]]
    """
    hx, hy = 0.5 * float(size[0]), 0.5 * float(size[1])
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return rotate(local, yaw) + np.asarray(center, float)


def ccw(vertices: np.ndarray) -> np.ndarray:
    """The polygon's vertices, ndarray of shape (N, 2), in counter-clockwise order (by twice
    its signed area, no rolls: this runs for every primitive the C-space rasterises).

    Examples
    --------
    >>> ccw(np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]])).tolist()
    [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
    """
    x, y = vertices[:, 0], vertices[:, 1]
    area2 = np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]) + x[-1] * y[0] - x[0] * y[-1]
    return vertices if area2 > 0 else vertices[::-1].copy()


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of points (N, 2), counter-clockwise, its corners the input points themselves
    (no float32 rounding).

    Examples
    --------
    >>> convex_hull(np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.2], [0.0, 1.0]])).tolist()
    [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    """
    import cv2

    points = np.asarray(points, float)
    return ccw(points[cv2.convexHull(points.astype(np.float32), returnPoints=False).ravel()])


def is_convex(vertices: np.ndarray) -> bool:
    """Whether a counter-clockwise polygon, ndarray of shape (N, 2), is convex."""
    d = np.roll(vertices, -1, axis=0) - vertices
    cross = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    return bool(np.all(cross >= -1e-12))


def _triangles(vertices: np.ndarray) -> tuple[np.ndarray, ...]:
    """Split a simple polygon into triangles (constrained Delaunay), each counter-clockwise."""
    tris = shapely.constrained_delaunay_triangles(Polygon(vertices))
    return tuple(ccw(np.asarray(t.exterior.coords)[:3]) for t in tris.geoms)


@dataclass(frozen=True, eq=False)
class Footprint:
    """Shape of a moving body in its own frame: a disc or a simple polygon (convex or not).

    Parameters
    ----------
    kind : {"disc", "polygon"}
    radius : float
        Disc radius; for a polygon, the radius of its circumscribed circle about the origin.
    vertices : ndarray of shape (N, 2)
        Polygon corners, counter-clockwise, in the body frame (empty for a disc).
    """

    kind: str
    radius: float
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    @staticmethod
    def disc(radius: float) -> Footprint:
        return Footprint("disc", float(radius))

    @staticmethod
    def polygon(vertices: Sequence[Sequence[float]]) -> Footprint:
        v = ccw(np.asarray(vertices, float))
        return Footprint("polygon", float(np.max(np.hypot(v[:, 0], v[:, 1]))), v)

    @staticmethod
    def rect(size: Sequence[float]) -> Footprint:
        return Footprint.polygon(rect_vertices((0.0, 0.0), size))

    @property
    def is_disc(self) -> bool:
        return self.kind == "disc"

    @cached_property
    def convex(self) -> bool:
        return self.is_disc or is_convex(self.vertices)

    @cached_property
    def parts(self) -> tuple[np.ndarray, ...]:
        """Convex pieces of a polygon footprint (itself when convex)."""
        return (self.vertices,) if self.convex else _triangles(self.vertices)

    @cached_property
    def symmetry(self) -> float:
        """Smallest yaw period: 0 for a disc, pi for a centrally symmetric polygon, else 2 pi."""
        if self.is_disc:
            return 0.0
        v = self.vertices
        flipped = {tuple(np.round(-p, 9)) for p in v}
        return math.pi if flipped == {tuple(np.round(p, 9)) for p in v} else 2 * math.pi

    @cached_property
    def inradius(self) -> float:
        """Distance from the origin to the nearest edge (the disc radius for a disc)."""
        if self.is_disc:
            return self.radius
        return float(Polygon(self.vertices).exterior.distance(Point(0.0, 0.0)))

    def vertices_at(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Polygon corners in the world at pose (x, y, yaw)."""
        return rotate(self.vertices, yaw) + (x, y)

    def geometry(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0):
        """Shapely geometry at a pose (a disc is a 64-gon)."""
        if self.is_disc:
            return Point(x, y).buffer(self.radius, quad_segs=_CIRCLE_SEGMENTS // 4)
        return Polygon(self.vertices_at(x, y, yaw))


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A static obstacle: a simple polygon (counter-clockwise) or a circle."""

    kind: str
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    center: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0

    @staticmethod
    def polygon(vertices: Sequence[Sequence[float]]) -> Obstacle:
        return Obstacle("polygon", ccw(np.asarray(vertices, float)))

    @staticmethod
    def circle(center: Sequence[float], radius: float) -> Obstacle:
        return Obstacle("circle", center=(float(center[0]), float(center[1])), radius=float(radius))

    @property
    def is_circle(self) -> bool:
        return self.kind == "circle"

    @cached_property
    def convex(self) -> bool:
        return self.is_circle or is_convex(self.vertices)

    @cached_property
    def parts(self) -> tuple[np.ndarray, ...]:
        """Convex pieces of a polygon obstacle."""
        return (self.vertices,) if self.convex else _triangles(self.vertices)

    @property
    def geometry(self):
        if self.is_circle:
            return Point(self.center).buffer(self.radius, quad_segs=_CIRCLE_SEGMENTS // 4)
        return Polygon(self.vertices)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        if self.is_circle:
            (cx, cy), r = self.center, self.radius
            return cx - r, cy - r, cx + r, cy + r
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


@dataclass(frozen=True, eq=False)
class Occupancy:
    """The blocked cells of an occupancy-grid map, kept beside its obstacle rectangles so that
    raster methods can work on the cells themselves.

    Attributes
    ----------
    blocked : ndarray of shape (H, W), bool
        Cells that are not free (occupied or unknown), row 0 at the top.
    origin : tuple of float
        World (x, y) of the lower-left corner of the lower-left cell.
    resolution : float
    """

    blocked: np.ndarray
    origin: tuple[float, float]
    resolution: float


@dataclass(frozen=True, eq=False)
class Map:
    """A 2D map for object transportation, in metres.

    Attributes
    ----------
    name : str
    resolution : float
        Default grid cell size in metres.
    boundary : ndarray of shape (N, 2)
        The outer wall, a simple polygon, counter-clockwise.
    obstacles : tuple of Obstacle
    goal : tuple of float
        Where the object's centre must be brought.
    robot : Footprint
        The pushing robot, a disc.
    object : Footprint
        The pushed object (the pallet).
    robot_mass, object_mass : float
        Masses in kg, used by the simulator.
    source : str
        The file the map was read from ("" when built in code).
    occupancy : Occupancy or None
        The raster a ROS map was read from (its obstacles are the same cells as rectangles);
        None for polygon maps, and dropped when the boundary or the obstacles are replaced.
    """

    name: str
    resolution: float
    boundary: np.ndarray
    obstacles: tuple[Obstacle, ...]
    goal: tuple[float, float]
    robot: Footprint
    object: Footprint
    robot_mass: float = 1.8
    object_mass: float = 0.1
    source: str = ""
    occupancy: Occupancy | None = None

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        lo, hi = self.boundary.min(axis=0), self.boundary.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    @property
    def boundary_polygon(self) -> Polygon:
        return Polygon(self.boundary)

    def obstacle_union(self):
        """Union of all obstacles as one shapely geometry."""
        return shapely.union_all([o.geometry for o in self.obstacles])

    def replace(self, **changes: Any) -> Map:
        """A copy with some fields changed (e.g. ``resolution``)."""
        if ("obstacles" in changes or "boundary" in changes) and "occupancy" not in changes:
            changes["occupancy"] = None  # the raster no longer describes the obstacles
        return replace(self, **changes)


# --------------------------------------------------------------------------- YAML version 1


def short(value: Any, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters, for error messages about file contents.

    Examples
    --------
    >>> short("x" * 200).endswith("… (202 chars)")
    True
    """
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 1]}… ({len(text)} chars)"


#: Map files larger than this are refused before parsing (a map YAML is a few kB; a polygon
#: traced from a floor plan a few MB).
MAX_YAML_BYTES = 32 * 2**20


def _safe_yaml(text: str, source: str) -> Any:
    """Parse YAML text with anchors and aliases refused: a map has no use for them, and nested
    aliases expand a few hundred bytes into gigabytes (a "billion laughs" file)."""
    import yaml

    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
            mark = event.start_mark
            raise MapError(
                "YAML anchors and aliases (&name, *name) are not allowed in map files; write "
                "the values out",
                source=source,
                field=f"line {mark.line + 1}",
            )
    return yaml.safe_load(text)


#: Top-level fields of a dlmkit map file (version 1) and of a ROS map_server YAML.
MAP_KEYS = ("version", "name", "resolution", "boundary", "obstacles", "goal", "robot", "object")
ROS_KEYS = (
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "mode",
    "name",
    "goal",
    "robot",
    "object",
)


class _Reader:
    """Reads typed fields out of nested YAML data and reports errors with their path."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, message: str) -> MapError:
        return MapError(message, source=self.source, field=where)

    def known_keys(self, d: Mapping, known: tuple[str, ...]) -> None:
        """Refuse a top-level key that the format does not have (a typo would otherwise drop
        what it holds, e.g. ``obstacle:`` for ``obstacles:``)."""
        import difflib

        for key in d:
            if key not in known:
                close = difflib.get_close_matches(str(key), known, n=1)
                hint = f"did you mean {close[0]!r}?" if close else f"known: {', '.join(known)}"
                raise self.fail(str(key)[:80], f"unknown field; {hint}")

    def get(self, d: Mapping, key: str, where: str, default: Any = ...) -> Any:
        if not isinstance(d, Mapping):
            raise self.fail(where, f"expected a mapping, got {type(d).__name__}")
        if key not in d:
            if default is ...:
                raise self.fail(f"{where}.{key}" if where else key, "missing; add this field")
            return default
        return d[key]

    def number(self, value: Any, where: str, *, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(where, f"expected a number, got {short(value)}")
        v = float(value)
        if not math.isfinite(v):
            raise self.fail(where, f"must be a finite number, got {short(value)}")
        if positive and v <= 0:
            raise self.fail(where, f"must be positive, got {short(value)}")
        return v

    def point(self, value: Any, where: str, n: int = 2) -> tuple[float, ...]:
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise self.fail(where, f"expected a list of {n} numbers, got {short(value)}")
        return tuple(self.number(v, f"{where}[{i}]") for i, v in enumerate(value))

    def polygon(self, value: Any, where: str) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or len(value) < 3:
            raise self.fail(where, "a polygon needs a list of at least 3 [x, y] points")
        v = np.array([self.point(p, f"{where}[{i}]") for i, p in enumerate(value)])
        poly = Polygon(v)
        if not poly.is_valid or poly.area <= 0:
            reason = shapely.is_valid_reason(poly)
            raise self.fail(
                where,
                f"not a simple polygon ({reason}); list the corners in order "
                "so that no two edges cross",
            )
        return ccw(v)

    def rect(self, value: Any, where: str, *, centred: bool = False) -> np.ndarray:
        if isinstance(value, (list, tuple)):  # [xmin, ymin, xmax, ymax]
            x0, y0, x1, y1 = self.point(value, where, 4)
            if x1 <= x0 or y1 <= y0:
                raise self.fail(where, f"need xmin < xmax and ymin < ymax, got {list(value)}")
            return rect_vertices(((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0, y1 - y0))
        size = self.point(self.get(value, "size", where), f"{where}.size")
        if min(size) <= 0:
            raise self.fail(f"{where}.size", f"sizes must be positive, got {list(size)}")
        center = (
            (0.0, 0.0)
            if centred
            else self.point(self.get(value, "center", where), f"{where}.center")
        )
        angle = self.number(self.get(value, "angle_deg", where, 0.0), f"{where}.angle_deg")
        return rect_vertices(center, size, math.radians(angle))

    def shape(self, value: Any, where: str, *, allow: Sequence[str]) -> tuple[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(
                where, f"expected one of {{{', '.join(allow)}: ...}}, got {short(value)}"
            )
        kinds = [k for k in allow if k in value]
        if len(kinds) != 1:
            raise self.fail(
                where,
                f"give exactly one of {', '.join(allow)}; found "
                f"{sorted(map(str, value)) or 'none'}",
            )
        return kinds[0], value[kinds[0]]


def _footprint(r: _Reader, value: Any, where: str) -> Footprint:
    kind, spec = r.shape(value, where, allow=("rect", "circle", "polygon", "radius"))
    if kind == "radius":
        return Footprint.disc(r.number(spec, f"{where}.radius", positive=True))
    if kind == "circle":
        return Footprint.disc(
            r.number(
                r.get(spec, "radius", f"{where}.circle"), f"{where}.circle.radius", positive=True
            )
        )
    verts = (
        r.rect(spec, f"{where}.rect", centred=True)
        if kind == "rect"
        else r.polygon(spec, f"{where}.polygon")
    )
    fp = Footprint.polygon(verts)
    if not Polygon(fp.vertices).covers(Point(0.0, 0.0)):
        raise r.fail(where, "the footprint must contain its own origin (0, 0); shift its corners")
    return fp


def _obstacle(r: _Reader, value: Any, where: str) -> Obstacle:
    kind, spec = r.shape(value, where, allow=("rect", "circle", "polygon"))
    if kind == "circle":
        c = r.point(r.get(spec, "center", f"{where}.circle"), f"{where}.circle.center")
        rad = r.number(
            r.get(spec, "radius", f"{where}.circle"), f"{where}.circle.radius", positive=True
        )
        return Obstacle.circle(c, rad)
    if kind == "rect":
        return Obstacle.polygon(r.rect(spec, f"{where}.rect"))
    return Obstacle.polygon(r.polygon(spec, f"{where}.polygon"))


def _place_goal(r: _Reader, m: Map) -> None:
    gx, gy = m.goal
    if not m.boundary_polygon.contains(Point(gx, gy)):
        raise r.fail(
            "goal",
            f"{list(m.goal)} lies outside the boundary {list(m.bounds)}; move the goal inside",
        )
    for i, o in enumerate(m.obstacles):
        if o.geometry.covers(Point(gx, gy)):
            raise r.fail(
                "goal", f"{list(m.goal)} lies inside obstacle {i}; move the goal into free space"
            )


def _body(
    r: _Reader, d: Mapping, key: str, default: Footprint, default_mass: float
) -> tuple[Footprint, float]:
    spec = r.get(d, key, "", None)
    if spec is None:
        return default, default_mass
    mass = r.number(r.get(spec, "mass", key, default_mass), f"{key}.mass", positive=True)
    shape = {k: v for k, v in spec.items() if k != "mass"} if isinstance(spec, Mapping) else spec
    return _footprint(r, shape, key), mass


def map_from_dict(data: Mapping, *, source: str = "") -> Map:
    """Build a :class:`Map` from parsed YAML data of format version 1.

    Examples
    --------
    >>> m = map_from_dict({"resolution": 0.1, "boundary": {"rect": [0, 0, 4, 4]},
    ...                    "goal": [3, 2], "object": {"circle": {"radius": 0.2}}})
    >>> m.bounds, m.object.kind, len(m.obstacles)
    ((0.0, 0.0, 4.0, 4.0), 'disc', 0)
    """
    r = _Reader(source)
    if not isinstance(data, Mapping):
        raise r.fail("", "the file is not a YAML mapping; see examples/maps/warehouse.yaml")
    r.known_keys(data, MAP_KEYS)
    version = r.get(data, "version", "", 1)
    if version != 1:
        raise r.fail("version", f"unsupported format version {short(version)}; this dlmkit reads 1")
    resolution = r.number(r.get(data, "resolution", ""), "resolution", positive=True)
    kind, spec = r.shape(r.get(data, "boundary", ""), "boundary", allow=("rect", "polygon"))
    boundary = (
        r.rect(spec, "boundary.rect") if kind == "rect" else r.polygon(spec, "boundary.polygon")
    )
    raw_obstacles = r.get(data, "obstacles", "", []) or []
    if not isinstance(raw_obstacles, list):
        raise r.fail("obstacles", "expected a list of shapes")
    obstacles = tuple(_obstacle(r, o, f"obstacles[{i}]") for i, o in enumerate(raw_obstacles))
    robot, robot_mass = _body(r, data, "robot", Footprint.disc(0.15), 1.8)
    if not robot.is_disc:
        raise r.fail("robot", "the robot must be a disc: {radius: 0.15}")
    obj, obj_mass = _body(r, data, "object", Footprint.rect((1.2, 0.8)), 0.1)
    m = Map(
        name=str(r.get(data, "name", "", Path(source).stem if source else "map")),
        resolution=resolution,
        boundary=boundary,
        obstacles=obstacles,
        goal=r.point(r.get(data, "goal", ""), "goal"),
        robot=robot,
        object=obj,
        robot_mass=robot_mass,
        object_mass=obj_mass,
        source=source,
    )
    _place_goal(r, m)
    return m


# --------------------------------------------------------------------------- ROS map_server


def occupancy_from_ros(
    image: np.ndarray,
    *,
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
    mode: str = "trinary",
) -> np.ndarray:
    """Occupancy values of a map_server image, as Nav2's map_server computes them.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, C), uint8 or uint16
        The image as stored, row 0 at the top; channels in RGB(A) order.

    Returns
    -------
    ndarray of shape (H, W), int8
        0 free, 100 occupied, -1 unknown, values in between in ``scale`` and ``raw`` modes,
        row 0 at the top (the image's own order).

    Examples
    --------
    >>> img = np.array([[0, 254, 205]], np.uint8)
    >>> occupancy_from_ros(img, negate=False, occupied_thresh=0.65, free_thresh=0.196).tolist()
    [[100, 0, -1]]
    """
    img = image.astype(np.float64)
    if image.dtype == np.uint16:
        img /= 257.0
    alpha = None
    if img.ndim == 3:
        channels = img[..., :3] if img.shape[2] >= 3 else img[..., :1]
        if img.shape[2] in (2, 4):
            alpha = img[..., -1]
        if mode == "trinary" and alpha is not None:
            # Nav2 averages alpha in with the colour channels in trinary mode (it appends
            # MaxRGB - opacity, which is the alpha value), so transparency darkens a pixel.
            channels = np.concatenate([channels, alpha[..., None]], axis=2)
        mean = channels.mean(axis=2)
    else:
        mean = img
    shade = mean / 255.0
    occ = shade if negate else 1.0 - shade
    out = np.full(shade.shape, -1, np.int8)
    if mode == "raw":
        value = np.rint(shade * 255.0)
        ok = (value >= 0) & (value <= 100)
        out[ok] = value[ok].astype(np.int8)
        return out
    out[occ > occupied_thresh] = 100
    out[occ < free_thresh] = 0
    if mode == "scale":
        mid = (occ <= occupied_thresh) & (occ >= free_thresh)
        span = occupied_thresh - free_thresh
        # equal thresholds leave only occ == threshold in between: call it occupied (Nav2
        # divides by zero there)
        out[mid] = np.rint((occ[mid] - free_thresh) / span * 100.0) if span > 0 else 100
        if alpha is not None:
            out[alpha < 255.0] = -1
    return out


def _blocked_rectangles(blocked: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of a grid by rectangles (row0, row1, col0, col1), rows merged."""
    rects: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}  # (col0, col1) -> first row
    h = blocked.shape[0]
    for i in range(h + 1):
        runs: set[tuple[int, int]] = set()
        if i < h:
            row = np.concatenate([[False], blocked[i], [False]])
            edges = np.flatnonzero(row[1:] != row[:-1])
            runs = set(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))
        for run in list(open_runs):
            if run not in runs:
                rects.append((open_runs.pop(run), i, run[0], run[1]))
        for run in runs:
            open_runs.setdefault(run, i)
    return rects


def _load_ros(r: _Reader, data: Mapping, path: Path, overrides: Mapping) -> Map:
    import cv2

    r.known_keys(data, ROS_KEYS)
    image_name = r.get(data, "image", "")
    if not isinstance(image_name, str) or not image_name:
        raise r.fail("image", "expected the image file name")
    image_path = Path(image_name) if os.path.isabs(image_name) else path.parent / image_name
    if not image_path.is_file():
        raise r.fail(
            "image",
            f"image file {str(image_path)!r} not found; check the path "
            "(it is relative to the YAML file)",
        )
    width, height = _image_size(image_path, r)
    from .grid import DEFAULT_MEMORY_LIMIT, bytes_per_cell

    need = width * height * bytes_per_cell(1)  # the least a DLM of this raster takes
    if need > DEFAULT_MEMORY_LIMIT:
        raise r.fail(
            "image",
            f"{width} x {height} pixels would need about {need / 2**30:.1f} GiB for the DLM, "
            f"over the {DEFAULT_MEMORY_LIMIT / 2**30:.1f} GiB limit; crop or downsample the image",
        )
    try:
        image = cv2.imread(str(image_path), cv2.IMREAD_UNCHANGED)
    except cv2.error as e:
        first = (str(e).strip().splitlines() or ["decoder error"])[-1][:120]
        raise r.fail("image", f"{str(image_path)!r} cannot be decoded ({first})") from None
    if image is None or image.shape[:2] != (height, width):
        raise r.fail("image", f"{str(image_path)!r} is not a readable PGM/PNG image")
    if image.ndim == 3:  # OpenCV gives BGR(A); Nav2 reads RGB(A)
        image = image[..., [2, 1, 0, 3][: image.shape[2]]] if image.shape[2] in (3, 4) else image
    resolution = r.number(r.get(data, "resolution", ""), "resolution", positive=True)
    origin = r.get(data, "origin", "")
    ox, oy, oyaw = r.point(origin, "origin", 3)
    if abs(oyaw) > 1e-9:
        raise r.fail(
            "origin",
            f"a rotated origin (yaw {oyaw}) is not supported; set yaw to 0 by rotating the image",
        )
    negate = r.get(data, "negate", "", 0)
    if negate not in (0, 1, True, False):
        raise r.fail("negate", f"expected 0 or 1, got {short(negate)}")
    occ_t = r.number(r.get(data, "occupied_thresh", "", 0.65), "occupied_thresh")
    free_t = r.number(r.get(data, "free_thresh", "", 0.196), "free_thresh")
    if not 0.0 <= free_t <= occ_t <= 1.0:
        raise r.fail(
            "free_thresh",
            f"need 0 <= free_thresh <= occupied_thresh <= 1, got {free_t} and {occ_t}",
        )
    mode = str(r.get(data, "mode", "", "trinary")).lower()
    if mode not in ("trinary", "scale", "raw"):
        raise r.fail("mode", f"unknown mode {short(mode)}; use trinary, scale or raw")
    occ = occupancy_from_ros(
        image, negate=bool(negate), occupied_thresh=occ_t, free_thresh=free_t, mode=mode
    )
    h, w = occ.shape
    # Only cells that map_server calls free (0) are free; occupied, unknown and partly occupied
    # cells are obstacles for planning.
    blocked = occ != 0
    obstacles = tuple(
        Obstacle.polygon(
            rect_vertices(
                (ox + (c0 + c1) / 2 * resolution, oy + (h - (i0 + i1) / 2) * resolution),
                ((c1 - c0) * resolution, (i1 - i0) * resolution),
            )
        )
        for i0, i1, c0, c1 in _blocked_rectangles(blocked)
    )
    merged = {**data, **{k: v for k, v in overrides.items() if v is not None}}
    if "goal" not in merged:
        raise r.fail(
            "goal", "a ROS map has no goal; add 'goal: [x, y]' to the YAML or pass --goal X Y"
        )
    robot, robot_mass = _body(r, merged, "robot", Footprint.disc(0.15), 1.8)
    obj, obj_mass = _body(r, merged, "object", Footprint.rect((1.2, 0.8)), 0.1)
    m = Map(
        name=str(merged.get("name", path.stem)),
        resolution=resolution,
        boundary=rect_vertices(
            (ox + w * resolution / 2, oy + h * resolution / 2), (w * resolution, h * resolution)
        ),
        obstacles=obstacles,
        goal=r.point(merged["goal"], "goal"),
        robot=robot,
        object=obj,
        robot_mass=robot_mass,
        object_mass=obj_mass,
        source=str(path),
        occupancy=Occupancy(blocked, (ox, oy), resolution),
    )
    _place_goal(r, m)
    return m


def _image_size(path: Path, r: _Reader) -> tuple[int, int]:
    """(width, height) from a PNG or PNM (PGM, PPM, PBM) header, read before any decoding,
    so that the memory guard applies to what the image declares."""
    with open(path, "rb") as fh:
        head = fh.read(4096)
    if head.startswith(b"\x89PNG\r\n\x1a\n") and head[12:16] == b"IHDR":
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if len(head) > 2 and head[:1] == b"P" and head[1:2] in b"123456":
        # magic, then width and height as ASCII integers, with # comments anywhere between
        tokens = re.sub(rb"#[^\n]*", b" ", head[2:]).split()
        try:
            return int(tokens[0]), int(tokens[1])
        except (IndexError, ValueError):
            raise r.fail("image", f"{str(path)!r}: malformed PGM/PPM header") from None
    raise r.fail(
        "image",
        f"{str(path)!r} is not a readable PNG or PGM image (the formats of ROS map_server maps); "
        "convert it, e.g. with 'convert map.bmp map.png'",
    )


def load_map(
    path: str | os.PathLike,
    *,
    goal: Sequence[float] | None = None,
    object: Mapping | None = None,
    robot: Mapping | None = None,
) -> Map:
    """Read a map file: dlmkit YAML (version 1) or a ROS map_server YAML with its image.

    Parameters
    ----------
    path : path-like
        The YAML file.
    goal, object, robot : optional
        Override (or, for ROS maps, supply) the goal ``[x, y]``, the object footprint
        (e.g. ``{"rect": {"size": [1.2, 0.8]}}``) and the robot (``{"radius": 0.15}``).

    Raises
    ------
    MapError
        If the file is missing, not YAML, or a field is missing or wrong.
    """
    import yaml

    p = Path(path)
    source = str(p)
    r = _Reader(source)
    if not p.is_file():
        raise MapError("file not found; check the path", source=source)
    if p.stat().st_size > MAX_YAML_BYTES:
        raise MapError(
            f"{p.stat().st_size / 2**20:.0f} MB is too large for a map file (limit "
            f"{MAX_YAML_BYTES // 2**20} MB); is it the map's YAML?",
            source=source,
        )
    try:
        text = p.read_bytes().decode("utf-8")
        if "\x00" in text:
            raise UnicodeDecodeError("utf-8", b"", 0, 1, "NUL byte")
        data = _safe_yaml(text, source)
    except UnicodeDecodeError:
        raise MapError(
            "not a text YAML file (binary content); pass the map's .yaml file, not its image",
            source=source,
        ) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise MapError(
            f"malformed YAML ({problem}); fix the syntax", source=source, field=where
        ) from None
    if not isinstance(data, Mapping):
        raise r.fail("", "the file is not a YAML mapping; see examples/maps/warehouse.yaml")
    overrides = {"goal": goal, "object": object, "robot": robot}
    if "image" in data:
        return _load_ros(r, data, p, overrides)
    data = {**data, **{k: v for k, v in overrides.items() if v is not None}}
    return map_from_dict(data, source=source)
