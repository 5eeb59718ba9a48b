"""The pymunk scene of the pusher env: static walls and obstacles, a driven disc robot, a pushed
object that slides with Coulomb floor friction.

Units are metres, kilograms and seconds. The geometry is cut into convex pieces once; each
episode gets a new pymunk space made from it (:meth:`PushScene.place`), so that an episode
depends on its start and its actions only, never on the episodes before it.

Why it is built the way it is (each point was measured while the scene was built):

* ``collision_slop`` defaults to 0.1, a value for pixel units; in metres it lets bodies sink
  15 cm into walls, so it is set to a few millimetres.
* Floor friction is four velocity-only pivot joints (``max_bias = 0``) between the object and the
  static body, one at the centroid of each quadrant of the footprint, each capped at its share of
  mu m g. Together they act like sliding friction spread over the footprint: the object stops
  when it is not pushed and an off-centre push turns it. One pivot plus one gear joint caps force
  and torque separately and hardly turns a pushed box; ``space.damping`` either freezes the box
  or lets it coast.
* The robot is a dynamic disc dragged by a kinematic control body through a pivot and a gear
  joint (as in pymunk's tank example). Contacts are hard constraints and the drive is capped, so
  the robot stops at walls and obstacles instead of being pushed through them, as happens when
  its velocity is set directly.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence

import numpy as np
import pymunk
import shapely
from shapely.geometry import Polygon, box

from ..env_config import PhysicsConfig
from ..maps import Footprint, Map, ccw

__all__ = [
    "PhysicsConfig",
    "PushScene",
    "friction_points",
    "convex_pieces",
    "wall_pieces",
    "GRAVITY",
]

GRAVITY = 9.81

# Collision types: the handlers count contacts of the moving bodies with static geometry, and of
# the robot with the object, without touching every contact pair.
_ROBOT, _OBJECT, _STATIC = 1, 2, 3


def friction_points(fp: Footprint, count: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Where the floor friction acts on a footprint, and each point's share of the weight.

    The footprint (in its own frame) is cut into the four quadrants around its centroid; each
    piece contributes its centroid and its area fraction. ``count = 1`` gives the centroid alone.

    Returns
    -------
    points : ndarray of shape (K, 2)
    weights : ndarray of shape (K,)
        Summing to 1.

    Examples
    --------
    >>> p, w = friction_points(Footprint.rect((2.0, 1.0)))
    >>> sorted(map(tuple, p.round(3).tolist())), w.tolist()
    ([(-0.5, -0.25), (-0.5, 0.25), (0.5, -0.25), (0.5, 0.25)], [0.25, 0.25, 0.25, 0.25])
    """
    geom = fp.geometry()
    c = geom.centroid
    if count == 1:
        return np.array([[c.x, c.y]]), np.ones(1)
    x0, y0, x1, y1 = geom.bounds
    pts, areas = [], []
    for qx0, qx1 in ((x0 - 1, c.x), (c.x, x1 + 1)):
        for qy0, qy1 in ((y0 - 1, c.y), (c.y, y1 + 1)):
            piece = geom.intersection(box(qx0, qy0, qx1, qy1))
            if piece.area > 1e-12:
                pc = piece.centroid
                pts.append((pc.x, pc.y))
                areas.append(piece.area)
    a = np.asarray(areas)
    return np.asarray(pts), a / a.sum()


def convex_pieces(parts: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Merge the triangles of a polygon into fewer convex pieces (greedy Hertel-Mehlhorn).

    Thin triangles are what a body can be pushed through: a piece's contact normal flips once
    it is overlapped by more than half its width. Merging neighbours while the union stays
    convex gives fatter pieces (two for a T instead of six) and fewer shapes to collide.

    Examples
    --------
    >>> t = Footprint.polygon([[-0.1, -0.3], [0.1, -0.3], [0.1, 0.1], [0.45, 0.1], [0.45, 0.3],
    ...                        [-0.45, 0.3], [-0.45, 0.1], [-0.1, 0.1]])
    >>> len(t.parts) > 2, len(convex_pieces(t.parts))
    (True, 2)
    """
    polys = [Polygon(p) for p in parts]
    merged = True
    while merged and len(polys) > 1:
        merged = False
        pairs = [(i, j) for i in range(len(polys)) for j in range(i + 1, len(polys))]
        for i, j in pairs:
            if polys[i].intersection(polys[j]).length <= 1e-9:
                continue  # no common edge
            u = shapely.union(polys[i], polys[j]).simplify(1e-9)
            if u.geom_type == "Polygon" and u.convex_hull.area - u.area <= 1e-9 * u.area:
                polys[i] = u
                del polys[j]
                merged = True
                break
    return [ccw(np.asarray(p.exterior.coords)[:-1]) for p in polys]


def _pieces_of(geom) -> list[np.ndarray]:
    """Convex pieces of a shapely (multi)polygon: itself when convex, else merged triangles."""
    out: list[np.ndarray] = []
    for g in getattr(geom, "geoms", [geom]):
        if g.geom_type != "Polygon" or g.area < 1e-12:
            continue
        g = g.simplify(1e-9)
        if g.convex_hull.area - g.area <= 1e-9 * g.area and not g.interiors:
            out.append(ccw(np.asarray(g.exterior.coords)[:-1]))
        else:
            tris = shapely.constrained_delaunay_triangles(g)
            out += convex_pieces([np.asarray(t.exterior.coords)[:3] for t in tris.geoms])
    return out


def wall_pieces(boundary: np.ndarray, thickness: float = 1.0) -> list[np.ndarray]:
    """The outer wall as solid convex pieces of the given thickness outside the boundary.

    A slab per edge, plus a wedge at each convex corner, each cut by the room so that a slab
    never reaches into another part of a non-convex room. Solid walls, unlike zero-thickness
    segments, have no far side for a squeezed body to be pushed out of.
    """
    room = Polygon(boundary)
    n = len(boundary)
    normals = []
    for i in range(n):
        (ax, ay), (bx, by) = boundary[i], boundary[(i + 1) % n]
        length = math.hypot(bx - ax, by - ay)
        normals.append(np.array([by - ay, ax - bx]) / length)  # outward: the room is on the left
    shapes = []
    for i in range(n):
        a, b, nrm = boundary[i], boundary[(i + 1) % n], normals[i]
        shapes.append(Polygon([a, b, b + thickness * nrm, a + thickness * nrm]))
        prev = normals[i - 1]
        if prev[0] * nrm[1] - prev[1] * nrm[0] > 0:  # a convex corner of the room
            shapes.append(Polygon([a, a + thickness * prev, a + thickness * nrm]))
    pieces = []
    for sh in shapes:
        pieces += _pieces_of(sh.difference(room) if sh.intersects(room) else sh)
    return pieces


def _empty(space: pymunk.Space) -> None:
    """Take everything out of ``space``, separating its contacts now."""
    space.remove(*space.constraints, *space.shapes, *space.bodies)


def _vertices(piece: np.ndarray) -> list[tuple[float, float]]:
    return [(float(x), float(y)) for x, y in piece]


class PushScene:
    """A pymunk space holding one map's walls and obstacles, the robot and the object.

    Parameters
    ----------
    m : Map
    config : PhysicsConfig
    control_period : float
        Seconds per :meth:`drive` call (one env step).

    Attributes
    ----------
    space : pymunk.Space
    robot, object : pymunk.Body
        ``robot.position`` is the disc centre; ``object.position`` is the origin of the object's
        footprint frame (its pose in the map), which need not be its centre of mass.
    robot_contacts, object_contacts, push_contacts : int
        Shape pairs touching now: robot - static geometry, object - static geometry,
        robot - object.
    """

    def __init__(self, m: Map, config: PhysicsConfig, control_period: float):
        self.map = m
        self.config = config
        self.substeps = max(1, round(config.substeps * control_period / 0.1))
        self.dt = control_period / self.substeps
        self.period = float(control_period)
        self._travel = float(config.max_travel)
        self._most = int(self.substeps * config.max_refine)
        # The geometry (shapely work, most of the cost) is cut into convex pieces once; the
        # pymunk space is made from it again for every episode (:meth:`place`).
        thickness = max(1.0, 2.0 * max(m.robot.radius, m.object.radius))
        # static pieces as vertex lists (polygons) or (radius, centre) pairs (circles)
        self._statics = [_vertices(p) for p in wall_pieces(m.boundary, thickness)]
        for o in m.obstacles:
            if o.is_circle:
                self._statics.append((float(o.radius), tuple(map(float, o.center))))
            else:
                self._statics += [_vertices(p) for p in convex_pieces(o.parts)]
        fp = m.object
        self._object_parts = None if fp.is_disc else convex_pieces(fp.parts)
        if self._object_parts is not None:
            areas = np.array([Polygon(p).area for p in self._object_parts])
            self._object_shares = (areas / areas.sum()).tolist()
        self._friction = friction_points(fp, config.friction_points)
        self._build()

    def _build(self) -> None:
        """A new pymunk space with the walls, the obstacles, the robot and the object."""
        m, config = self.map, self.config
        if getattr(self, "_emptier", None) is not None:
            # Emptied now, the last episode's space separates its contacts here rather than
            # when the garbage collector frees it (its collision handlers hold it in a cycle).
            # Chipmunk raises the floating-point divide-by-zero flag doing so; at a time the
            # collector chooses, that could be inside a numpy call of another thread, which
            # then warned of a division that was not its own.
            self._emptier()
        space = pymunk.Space()
        # The same for the last space of all, when the scene is dropped.
        self._emptier = weakref.finalize(self, _empty, space)
        self._emptier.atexit = False
        space.gravity = (0.0, 0.0)
        space.damping = 1.0  # no global damping: the floor friction joints do that job
        space.collision_slop = config.collision_slop
        space.collision_bias = (1.0 - config.contact_correction) ** (1.0 / self.dt)
        space.iterations = config.iterations
        self.space = space
        # Every contact pair gets contact_friction: pymunk multiplies the two shapes' values.
        mu = math.sqrt(config.contact_friction)

        static = space.static_body
        statics: list[pymunk.Shape] = [
            pymunk.Circle(static, *p) if isinstance(p, tuple) else pymunk.Poly(static, p)
            for p in self._statics
        ]
        for s in statics:
            s.friction, s.elasticity, s.collision_type = mu, 0.0, _STATIC
        space.add(*statics)

        # Robot: a dynamic disc dragged by a kinematic control body.
        self.robot = pymunk.Body()
        rshape = pymunk.Circle(self.robot, m.robot.radius)
        rshape.mass, rshape.friction, rshape.elasticity = m.robot_mass, mu, 0.0
        rshape.collision_type = _ROBOT
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        pivot = pymunk.PivotJoint(self.control, self.robot, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias, pivot.max_force = 0.0, config.drive_force  # follow velocity, not position
        gear = pymunk.GearJoint(self.control, self.robot, 0.0, 1.0)
        gear.max_bias, gear.max_force = 0.0, config.drive_torque
        space.add(self.robot, rshape, self.control, pivot, gear)

        # Object: its shapes carry the mass, so pymunk finds the centre of mass and the moment.
        self.object = pymunk.Body()
        fp = m.object
        if self._object_parts is None:
            oshapes = [pymunk.Circle(self.object, fp.radius)]
            shares = [1.0]
        else:
            oshapes = [pymunk.Poly(self.object, [tuple(v) for v in p]) for p in self._object_parts]
            shares = self._object_shares
        for s, share in zip(oshapes, shares, strict=True):
            s.mass, s.friction, s.elasticity = m.object_mass * share, mu, 0.0
            s.collision_type = _OBJECT
        space.add(self.object, *oshapes)
        # Farthest a footprint point lies from the centre of mass: bounds its speed below.
        self._reach = fp.radius + float(self.object.center_of_gravity.length)
        points, weights = self._friction
        weight = m.object_mass * GRAVITY * config.floor_friction
        for p, w in zip(points, weights, strict=True):
            j = pymunk.PivotJoint(space.static_body, self.object, (0.0, 0.0), tuple(p))
            j.max_bias, j.max_force = 0.0, weight * float(w)  # velocity-only, capped at mu N
            space.add(j)

        # begin/separate counters cost a few per cent; shape queries per step cost 25-50 %.
        # They count into an object of this space's own: a discarded space still calls its
        # handlers (pymunk separates its contacts when it is emptied), and must not touch the
        # counts of the next episode.
        self._contacts = c = _Contacts()
        space.on_collision(_ROBOT, _STATIC, begin=c.begin_robot, separate=c.end_robot)
        space.on_collision(_OBJECT, _STATIC, begin=c.begin_object, separate=c.end_object)
        space.on_collision(_ROBOT, _OBJECT, begin=c.begin_push, separate=c.end_push)

    @property
    def robot_contacts(self) -> int:
        return self._contacts.robot

    @property
    def object_contacts(self) -> int:
        return self._contacts.object

    @property
    def push_contacts(self) -> int:
        return self._contacts.push

    def place(self, robot_pose, object_pose) -> None:
        """Start an episode: a new space (:meth:`_build`) with both bodies at poses (x, y, yaw),
        at rest.

        The space is made again rather than the bodies teleported: pymunk keeps contact
        impulses (warm starting), joint impulses and its spatial index from step to step, so a
        reused space would let each episode depend, in its last bits, on the one before, and
        a run resumed from a checkpoint would part from the run that was not stopped.
        """
        self._build()
        for body, (x, y, yaw) in ((self.robot, robot_pose), (self.object, object_pose)):
            # Angle first: pymunk turns a body about its centre of mass, which would move the
            # footprint's origin away from (x, y) if the position were set first.
            body.angle = float(yaw)
            body.position = (float(x), float(y))
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
        self.control.position = self.robot.position
        self.control.velocity = (0.0, 0.0)
        self.control.angular_velocity = 0.0

    def drive(self, v: float, omega: float) -> tuple[bool, bool, bool]:
        """Run one control period with forward speed ``v`` (m/s) and turn rate ``omega`` (rad/s).

        Returns
        -------
        robot_hit, object_hit : bool
            The robot, the object touched a wall or an obstacle during the period.
        touching : bool
            The robot touched the object during the period.
        """
        c = self._contacts
        # Contacts that last from the previous period fire no begin(): count them here.
        c.robot_hit, c.object_hit, c.touched = c.robot > 0, c.object > 0, c.push > 0
        robot, control, step = self.robot, self.control, self.space.step
        n, dt = self.substeps, self.dt
        ob = self.object
        vx, vy = ob.velocity
        speed = math.hypot(vx, vy) + abs(ob.angular_velocity) * self._reach
        if speed * dt > self._travel:
            n = min(self._most, math.ceil(speed * self.period / self._travel))
            dt = self.period / n
        control.angular_velocity = omega
        cos, sin = math.cos, math.sin
        for _ in range(n):
            a = robot.angle
            control.velocity = (v * cos(a), v * sin(a))
            step(dt)
        return c.robot_hit or c.robot > 0, c.object_hit or c.object > 0, c.touched or c.push > 0


class _Contacts:
    """Shape pairs touching now, and whether one began during the period, counted by one
    space's collision handlers. The handlers only count; pymunk still resolves every
    contact as usual."""

    def __init__(self):
        self.robot = self.object = self.push = 0
        self.robot_hit = self.object_hit = self.touched = False

    def begin_robot(self, arbiter, space, data) -> None:
        self.robot += 1
        self.robot_hit = True

    def end_robot(self, arbiter, space, data) -> None:
        self.robot -= 1

    def begin_object(self, arbiter, space, data) -> None:
        self.object += 1
        self.object_hit = True

    def end_object(self, arbiter, space, data) -> None:
        self.object -= 1

    def begin_push(self, arbiter, space, data) -> None:
        self.push += 1
        self.touched = True

    def end_push(self, arbiter, space, data) -> None:
        self.push -= 1
