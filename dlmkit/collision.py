"""Exact collision checks of a footprint against a map, with FCL (python-fcl).

This is the only module that imports ``fcl``. Every shape is a solid prism of the same height,
so that FCL's 3D tests answer the 2D question, containment included: polygons are split into
convex pieces (``fcl.Convex``), circles are ``fcl.Cylinder``, and the outside of the boundary is
covered by triangles of a frame around it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import fcl
import numpy as np
import shapely
from shapely.geometry import Polygon, box

from .maps import Footprint, Map, Obstacle, ccw

__all__ = ["CollisionChecker"]

_HALF_HEIGHT = 0.5


def _request() -> fcl.CollisionRequest:
    # FCL's libccd solver reports false contacts between thin convex prisms several cm apart;
    # its own GJK implementation is exact here.
    return fcl.CollisionRequest(gjk_solver_type=fcl.GJKSolverType.GST_INDEP)


def _prism(vertices: np.ndarray) -> fcl.Convex:
    vertices = ccw(np.asarray(vertices, float))  # faces must wind outwards
    n = len(vertices)
    verts = np.vstack(
        [np.c_[vertices, np.full(n, -_HALF_HEIGHT)], np.c_[vertices, np.full(n, _HALF_HEIGHT)]]
    )
    faces = [n, *range(n - 1, -1, -1), n, *range(n, 2 * n)]
    for i in range(n):
        j = (i + 1) % n
        faces += [4, i, j, n + j, n + i]
    return fcl.Convex(verts, n + 2, np.array(faces, dtype=np.int32))


def _shapes(parts: Sequence[np.ndarray]) -> list[fcl.Convex]:
    return [_prism(np.asarray(p, float)) for p in parts]


def _footprint_geoms(fp: Footprint) -> list:
    if fp.is_disc:
        return [fcl.Cylinder(fp.radius, 2 * _HALF_HEIGHT)]
    return _shapes(fp.parts)


def _obstacle_objects(o: Obstacle) -> list[fcl.CollisionObject]:
    if o.is_circle:
        t = fcl.Transform(np.array([o.center[0], o.center[1], 0.0]))
        return [fcl.CollisionObject(fcl.Cylinder(o.radius, 2 * _HALF_HEIGHT), t)]
    return [fcl.CollisionObject(g, fcl.Transform()) for g in _shapes(o.parts)]


def _transform(x: float, y: float, yaw: float) -> fcl.Transform:
    q = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])  # (w, x, y, z)
    return fcl.Transform(q, np.array([x, y, 0.0]))


class CollisionChecker:
    """Exact checks of one footprint against a map's obstacles and boundary.

    Parameters
    ----------
    m : Map
    footprint : Footprint
        The body to check (``m.object`` or ``m.robot``).
    wall_margin : float
        Metres the footprint must also keep from the boundary (0: touching is free); the
        start sampler passes the DLM's wall band, so that no start lies in it at its own yaw.

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> m = map_from_dict({"resolution": 0.1, "boundary": {"rect": [0, 0, 4, 4]}, "goal": [3, 3],
    ...                    "obstacles": [{"circle": {"center": [2, 2], "radius": 0.5}}],
    ...                    "object": {"rect": {"size": [1.0, 0.4]}}})
    >>> cc = CollisionChecker(m, m.object)
    >>> cc.is_free(1.0, 1.0, 0.0), cc.is_free(2.0, 1.4, 0.0), cc.is_free(0.3, 1.0, 0.0)
    (True, False, False)
    """

    def __init__(self, m: Map, footprint: Footprint, wall_margin: float = 0.0):
        self.map = m
        self.footprint = footprint
        objects = [obj for o in m.obstacles for obj in _obstacle_objects(o)]
        x0, y0, x1, y1 = m.bounds
        margin = footprint.radius + 1.0
        inner = Polygon(m.boundary)
        if wall_margin > 0:
            inner = inner.buffer(-wall_margin, join_style="mitre")
        outside = box(x0 - margin, y0 - margin, x1 + margin, y1 + margin).difference(inner)
        tris = shapely.constrained_delaunay_triangles(outside)
        objects += [
            fcl.CollisionObject(_prism(np.asarray(t.exterior.coords)[:3]), fcl.Transform())
            for t in tris.geoms
        ]
        self._static = fcl.DynamicAABBTreeCollisionManager()
        self._static.registerObjects(objects)
        self._static.setup()
        self._objects = objects  # keep the geometry alive as long as the manager
        self._body = [fcl.CollisionObject(g, fcl.Transform()) for g in _footprint_geoms(footprint)]
        self._request = _request()
        self._boundary = inner
        shapely.prepare(self._boundary)

    def is_free(self, x: float, y: float, yaw: float = 0.0) -> bool:
        """The footprint at (x, y, yaw) lies inside the boundary and touches no obstacle."""
        if not shapely.contains_xy(self._boundary, x, y):
            return False
        t = _transform(x, y, yaw)
        for body in self._body:
            body.setTransform(t)
            data = fcl.CollisionData(request=self._request)
            self._static.collide(body, data, fcl.defaultCollisionCallback)
            if data.result.is_collision:
                return False
        return True

    def free(self, poses: np.ndarray) -> np.ndarray:
        """:meth:`is_free` for each row (x, y, yaw) of an (N, 3) array; returns (N,) bool."""
        poses = np.asarray(poses, float).reshape(-1, 3)
        return np.fromiter((self.is_free(*p) for p in poses.tolist()), bool, len(poses))

    def free_any_yaw(self, x: float, y: float, yaws: Sequence[float]) -> bool:
        """Some yaw of ``yaws`` is free at (x, y)."""
        return any(self.is_free(x, y, yaw) for yaw in yaws)

    @staticmethod
    def overlap(
        a: Footprint, pose_a: Sequence[float], b: Footprint, pose_b: Sequence[float]
    ) -> bool:
        """Whether two footprints at their poses (x, y, yaw) intersect."""
        ta, tb = _transform(*pose_a), _transform(*pose_b)
        req = _request()
        for ga in _footprint_geoms(a):
            for gb in _footprint_geoms(b):
                if fcl.collide(
                    fcl.CollisionObject(ga, ta),
                    fcl.CollisionObject(gb, tb),
                    req,
                    fcl.CollisionResult(),
                ):
                    return True
        return False
