"""Exact Euclidean geodesic distance in the polygonal free space, for every cell of the grid.

The free space of the footprint is the polygon of :func:`dlmkit.cspace.free_geometry` (the union
over the C-space's yaws; circles are circumscribed 64-gons). A shortest path in a polygonal
domain is a polyline that bends only at reflex vertices of the free region, so

1. the *sources* are the goal and the reflex vertices of the goal's component;
2. a visibility graph over the sources and one Dijkstra from the goal give the geodesic ``D(v)``
   of every source;
3. every cell ``c`` takes ``min |c - v| + D(v)`` over the sources ``v`` that see it.

Step 3 is rasterised. A source can only be the last bend of a shortest path to cells inside its
*cone*: the directions between the straight continuation of a tight predecessor's segment and
the obstacle edge the path wraps around (the goal's cone is the whole plane). Inside a cone's
window, the cells hidden from the source are the union of the *shadows* of the boundary edges
that face it (plus the obstacle's own wedge at the source), filled as convex polygons with
OpenCV at sub-pixel precision. OpenCV marks every cell whose square touches a polygon (up to
0.71 cell outside it), so the union is shrunk by 0.8 cell along its outer rays and behind each
edge before filling (rays shared by neighbouring facing edges stay put: moving them would open
slits), and the cells in the margins are decided exactly:

* cells within two cells of the free boundary test their segment to the source with shapely;
* cells in the strip along an outer ray test the half-planes of the shadow piece they may lie
  in (a few multiply-adds per cell).

So every value is ``|c - v| + D(v)`` for a source ``v`` that sees ``c`` exactly, and the field is
the exact geodesic of the polygonal free space up to rounding (checked against a per-cell
shapely reference on the warehouse and on random maps: equal to 1e-12). It is not quite the
geodesic around true circular C-obstacles: the 64-gons are circumscribed, so a path that wraps
an angle ``theta`` around a circle of radius ``r`` comes out longer by at most
``theta r (1 / cos(pi / 64) - 1)``, 0.12 % of ``r`` per radian.

Cells that the raster calls free but that no source sees (the raster's circles and the
64-gons disagree within a cell of the boundary) take the value of the nearest cell that has
one, plus the distance between the two cell centres, if they lie within two cells of the
goal's component; other free cells that no source sees (other components) are NaN.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import shapely
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import Point, Polygon
from shapely.geometry.polygon import orient

from ..cspace import CSpace, free_geometry
from ..errors import PlanningError
from ..grid import Grid
from ..maps import Map

__all__ = ["distance_field", "free_region"]

_SHIFT = 8  # sub-pixel bits for OpenCV drawing, as in dlmkit.cspace
_SCALE = 1 << _SHIFT
_SHRINK = 0.8  # cells; OpenCV fills up to sqrt(2)/2 cell outside a polygon
_OVERFILL = 0.75  # cells; how far outside a polygon OpenCV may fill (measured: 0.708)
_BAND = 2  # cells; band along the boundary where visibility is tested exactly
_PIECE = math.pi / 3  # widest angle of one shadow or cone piece, so far chords stay far
_TWO_PI = 2.0 * math.pi


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def free_region(m: Map, cs: CSpace) -> Polygon:
    """The component of the polygonal free space that holds the goal.

    Raises
    ------
    PlanningError
        If the goal is not in the free space of ``cs.footprint``.

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> from dlmkit.grid import Grid
    >>> from dlmkit.cspace import build_cspace
    >>> m = map_from_dict({"resolution": 1.0, "boundary": {"rect": [0, 0, 4, 4]},
    ...                    "goal": [1.5, 1.5], "object": {"radius": 0.5}})
    >>> round(free_region(m, build_cspace(m, Grid.covering(m.bounds, 1.0), m.object)).area, 6)
    9.0
    """
    fg = free_geometry(m, cs.footprint, cs.yaws)
    goal = Point(m.goal)
    tol = 1e-9 * max(1.0, *(abs(b) for b in m.bounds))
    for part in shapely.get_parts(fg):
        if isinstance(part, Polygon) and part.buffer(tol).covers(goal):
            return orient(part, 1.0)  # exterior CCW, holes CW: free space on the left
    raise PlanningError(
        f"goal: {list(m.goal)} is not free for the {cs.footprint.kind} footprint of radius "
        f"{cs.footprint.radius:.3g} m; move the goal farther from obstacles and walls"
    )


class _Rings:
    """Vertices and edges of the free region, each edge with free space on its left."""

    def __init__(self, region: Polygon, tol: float):
        rings = [region.exterior, *region.interiors]
        pts, nxt, prv = [], [], []
        self.spans: list[tuple[int, int]] = []
        base = 0
        for ring in rings:
            r = np.asarray(ring.coords)[:-1]
            keep = np.linalg.norm(r - np.roll(r, 1, axis=0), axis=1) > tol  # drop repeats
            r = r[keep]
            k = len(r)
            pts.append(r)
            nxt.append(base + (np.arange(k) + 1) % k)
            prv.append(base + (np.arange(k) - 1) % k)
            self.spans.append((base, base + k))
            base += k
        self.xy = np.concatenate(pts)
        self.next = np.concatenate(nxt)
        self.prev = np.concatenate(prv)
        turn = _cross(self.xy - self.xy[self.prev], self.xy[self.next] - self.xy)
        self.reflex = turn < -tol * tol  # a right turn: the obstacle's convex corner
        self.a = self.xy  # edge i runs from vertex i to vertex next[i]
        self.b = self.xy[self.next]
        # each ring laid out twice in a row, for runs that wrap (see _chains)
        self.twice = np.concatenate(
            [np.r_[np.arange(lo, hi), np.arange(lo, hi)] for lo, hi in self.spans]
        )
        block = np.concatenate([[2 * lo] * (2 * (hi - lo)) for lo, hi in self.spans])
        self.block_lo = block
        self.block_hi = block + np.repeat(
            [2 * (hi - lo) for lo, hi in self.spans], [2 * (hi - lo) for lo, hi in self.spans]
        )
        self.pos1 = np.concatenate([2 * lo + np.arange(hi - lo) for lo, hi in self.spans])
        self.pos2 = self.pos1 + np.concatenate([[hi - lo] * (hi - lo) for lo, hi in self.spans])


def _visibility_graph(
    src: np.ndarray, lo: np.ndarray, hi: np.ndarray, region: Polygon, tol: float
) -> csr_matrix:
    """Sparse graph of the mutually visible sources that a shortest path can use, weighted by
    Euclidean length.

    A shortest path bends only round reflex vertices, so a segment it uses is tangent at each
    reflex end: both edges at that vertex (``lo`` = prev - v, ``hi`` = next - v; zero for the
    goal) lie on one side of its line. That cheap test drops most pairs before the polygon
    test. The pairs are taken in blocks to bound memory.
    """
    n = len(src)
    unit_lo = lo / np.maximum(np.linalg.norm(lo, axis=1), tol)[:, None]
    unit_hi = hi / np.maximum(np.linalg.norm(hi, axis=1), tol)[:, None]
    grown = region.buffer(tol)
    shapely.prepare(grown)
    rows, cols = [], []
    block = max(1, 4_000_000 // max(n, 1))
    for i0 in range(0, n, block):
        i, j = np.nonzero(np.triu(np.ones((min(block, n - i0), n), bool), k=i0 + 1))
        i += i0
        d = src[j] - src[i]
        d /= np.maximum(np.linalg.norm(d, axis=1), tol)[:, None]
        ok = np.ones(len(i), bool)
        for idx, sgn in ((i, 1.0), (j, -1.0)):
            c_lo = _cross(sgn * d, unit_lo[idx])
            c_hi = _cross(sgn * d, unit_hi[idx])
            ok &= ~(((c_lo < -1e-9) & (c_hi > 1e-9)) | ((c_lo > 1e-9) & (c_hi < -1e-9)))
        i, j = i[ok], j[ok]
        vis = shapely.covers(grown, shapely.linestrings(np.stack([src[i], src[j]], axis=1)))
        rows.append(i[vis])
        cols.append(j[vis])
    i, j = np.concatenate(rows), np.concatenate(cols)
    w = np.linalg.norm(src[j] - src[i], axis=1)
    return csr_matrix((np.r_[w, w], (np.r_[i, j], np.r_[j, i])), shape=(n, n))


def _segment_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from the origin to each segment a -> b (arrays of shape (n, 2))."""
    e = b - a
    t = np.clip(
        -np.einsum("ij,ij->i", a, e) / np.maximum(np.einsum("ij,ij->i", e, e), 1e-300), 0.0, 1.0
    )
    return np.hypot(a[:, 0] + t * e[:, 0], a[:, 1] + t * e[:, 1])


def _fan(v: np.ndarray, t0: float, width: float, far: float) -> np.ndarray:
    """Convex polygon: apex v and points at distance ``far`` from t0 to t0 + width (< pi)."""
    k = max(1, math.ceil(width / _PIECE))
    t = t0 + np.linspace(0.0, width, k + 1)
    return np.vstack([v, v + far * np.c_[np.cos(t), np.sin(t)]])


def _shadows(
    v: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    before: np.ndarray,
    after: np.ndarray,
    far: float,
    shrink: float,
    px: float,
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """Convex polygons that cover the union of the shadows of edges a -> b seen from v, less a
    margin of ``shrink`` along the union's boundary.

    Each edge faces v (v strictly on its left). Edges that follow each other along the boundary
    and all face v form a chain whose shadows tile one region; ``start`` and ``end`` give, per
    edge, the unit directions from v to the first and last vertex of its chain (NaN where the
    chain closes on itself or runs on into the wedge at v), and ``before`` / ``after`` the
    angle the chain sweeps (seen from v) before the edge starts and after it ends. Every piece
    is clipped to lie
    ``shrink`` behind its edge and ``shrink`` inside its chain's outer rays, so that OpenCV's
    generous fill never reaches a visible cell; rays shared inside a chain are not moved,
    which would open slits. A shadow wider than ``_PIECE`` is split into pieces so that the far
    chord of each piece stays beyond the grid.

    Returns the polygons to fill, and for the margins left along the chains' outer rays the
    strips that cover them (cell size ``px``) with the exact half-planes (rows nx, ny, c:
    hidden where nx x + ny y > c for all rows) of the shadow piece each strip belongs to.
    """
    e = b - a
    elen = np.linalg.norm(e, axis=1)
    nrm = np.c_[e[:, 1], -e[:, 0]] / elen[:, None]  # unit normal into the obstacle side
    level = np.einsum("ij,ij->i", a - v, nrm) + shrink  # distance of the shifted near side
    ra, rb = a - v, b - v
    ta = np.arctan2(ra[:, 1], ra[:, 0])
    phi = np.arctan2(_cross(ra, rb), np.einsum("ij,ij->i", ra, rb))  # CCW from a to b, (0, pi)
    pieces = np.maximum(1, np.ceil(phi / _PIECE)).astype(int)
    vx, vy = float(v[0]), float(v[1])
    out: list[np.ndarray] = []
    strips: list[np.ndarray] = []
    exact: list[np.ndarray] = []
    margin = shrink + _OVERFILL * px
    for k in range(int(pieces.max(initial=0))):
        sel = np.flatnonzero(pieces > k)
        n = pieces[sel]
        t0 = ta[sel] + phi[sel] * k / n
        t1 = ta[sel] + phi[sel] * (k + 1) / n
        # a chain's outer ray matters only for the pieces near it (within a right angle,
        # counted along the chain, which may wind once around v), where its half-plane is
        # the right test
        swept = phi[sel] * k / n
        clip_s = (before[sel] + swept + phi[sel] / n <= math.pi / 2) & np.isfinite(start[sel, 0])
        clip_e = (after[sel] + phi[sel] - swept <= math.pi / 2) & np.isfinite(end[sel, 0])
        # all pieces at once: the triangle (v, far at t0, far at t1) cut by the shifted near
        # side; v is always in front of it, so the cut keeps a quadrangle, a triangle or nothing
        d0 = np.c_[np.cos(t0), np.sin(t0)]
        d1 = np.c_[np.cos(t1), np.sin(t1)]
        nr = nrm[sel]
        g0 = -level[sel]  # at v
        g1 = far * np.einsum("ij,ij->i", d0, nr) - level[sel]
        g2 = far * np.einsum("ij,ij->i", d1, nr) - level[sel]
        f1, f2 = v + far * d0, v + far * d1
        x01 = v + (g0 / (g0 - g1))[:, None] * (f1 - v)
        x20 = v + (g0 / (g0 - g2))[:, None] * (f2 - v)
        with np.errstate(divide="ignore", invalid="ignore"):
            x12 = f1 + (g1 / (g1 - g2))[:, None] * (f2 - f1)
        in1, in2 = g1 >= 0.0, g2 >= 0.0
        quad = np.where(
            (in1 & in2)[:, None, None],
            np.stack([x01, f1, f2, x20], axis=1),
            np.where(
                (in1 & ~in2)[:, None, None],
                np.stack([x01, f1, x12, x12], axis=1),
                np.stack([x12, f2, x20, x20], axis=1),
            ),
        )
        nonempty = in1 | in2
        simple = nonempty & ~clip_s & ~clip_e
        out.extend(quad[simple])
        for q in np.flatnonzero(nonempty & (clip_s | clip_e)).tolist():
            i = int(sel[q])
            c0, s0 = float(d0[q, 0]), float(d0[q, 1])
            c1, s1 = float(d1[q, 0]), float(d1[q, 1])
            tri = [(vx, vy), (vx + far * c0, vy + far * s0), (vx + far * c1, vy + far * s1)]
            nx, ny = float(nrm[i, 0]), float(nrm[i, 1])
            near = vx * nx + vy * ny + level[i]
            poly = [tuple(p) for p in quad[q]]
            # the exact piece: beyond the edge's line, inside the piece's two rays
            planes = [
                (nx, ny, near - shrink),
                (-s0, c0, -s0 * vx + c0 * vy),
                (s1, -c1, s1 * vx - c1 * vy),
            ]
            for side, on in (("s", clip_s[q]), ("e", clip_e[q])):
                if not on or len(poly) < 3:
                    continue
                if side == "s":  # CCW of the start ray: cross(ds, x - v) >= shrink
                    dx, dy = float(start[i, 0]), float(start[i, 1])
                    hx, hy, hc = -dy, dx, -dy * vx + dx * vy
                else:  # CW of the end ray: cross(x - v, de) >= shrink
                    dx, dy = float(end[i, 0]), float(end[i, 1])
                    hx, hy, hc = dy, -dx, dy * vx - dx * vy
                # the margin left out along the ray is decided exactly, cell by cell
                strip = _clip(
                    _clip(_clip(tri, nx, ny, near - shrink), hx, hy, hc), -hx, -hy, -hc - margin
                )
                if len(strip) >= 3:
                    strips.append(np.array(strip))
                    exact.append(np.array(planes + [(hx, hy, hc)]))
                poly = _clip(poly, hx, hy, hc + shrink)
            if len(poly) >= 3:
                out.append(np.array(poly))
    return out, strips, exact


def _clip(poly: list, nx: float, ny: float, c: float) -> list:
    """The part of a convex polygon (a list of (x, y)) where nx * x + ny * y >= c."""
    out = []
    m = len(poly)
    g = [nx * x + ny * y - c for x, y in poly]
    for i in range(m):
        j = (i + 1) % m
        if g[i] >= 0.0:
            out.append(poly[i])
        if (g[i] >= 0.0) != (g[j] >= 0.0):
            t = g[i] / (g[i] - g[j])
            (x0, y0), (x1, y1) = poly[i], poly[j]
            out.append((x0 + t * (x1 - x0), y0 + t * (y1 - y0)))
    return out


def _chains(front: np.ndarray, phi: np.ndarray, rings: _Rings) -> tuple[np.ndarray, ...]:
    """Runs of facing edges along the boundary, seen from a source.

    Returns, per facing edge, the first and last edge of its run (-1 where the whole ring
    faces the source and the run has no ends), and the angles (``phi`` is each edge's) that
    the run sweeps before the edge and after it. Each ring is laid out twice in a row, so
    that a run that wraps past the ring's first edge is still one stretch.
    """
    twice = rings.twice
    f2 = front[twice]
    ph2 = np.where(f2, phi[twice], 0.0)
    upto = np.cumsum(ph2) - ph2  # angle swept before each position
    pos = np.arange(len(twice))
    starts = f2 & ~front[rings.prev[twice]]
    ends = f2 & ~front[rings.next[twice]]
    last_start = np.maximum.accumulate(np.where(starts, pos, -1))
    next_end = np.minimum.accumulate(np.where(ends, pos, len(twice))[::-1])[::-1]
    p1, p2 = rings.pos1, rings.pos2
    s_at = last_start[p2]
    e_at = next_end[p1]
    has = (s_at >= rings.block_lo[p2]) & (e_at < rings.block_hi[p1]) & front
    first = np.where(has, twice[np.maximum(s_at, 0)], -1)
    last = np.where(has, twice[np.minimum(e_at, len(twice) - 1)], -1)
    before = np.where(has, upto[p2] - upto[np.maximum(s_at, 0)], 0.0)
    e_safe = np.minimum(e_at, len(twice) - 1)
    after = np.where(has, upto[e_safe] + ph2[e_safe] - upto[p1] - ph2[p1], 0.0)
    return first, last, before, after


def _fill(
    mask: np.ndarray, polys: list[np.ndarray], grid: Grid, offset: tuple[int, int], value: int
) -> None:
    """Fill convex polygons (world coordinates) into ``mask``, whose top-left cell is
    ``offset`` = (row, col) of the grid."""
    if not polys:
        return
    sizes = [len(p) for p in polys]
    px = grid.to_pixels(np.concatenate(polys)) - (offset[1], offset[0])
    pts = np.rint(px * _SCALE).astype(np.int32)
    for p in np.split(pts, np.cumsum(sizes)[:-1]):
        cv2.fillConvexPoly(mask, p, value, lineType=cv2.LINE_8, shift=_SHIFT)


def distance_field(m: Map, cs: CSpace, *, prune: bool = True) -> np.ndarray:
    """Exact Euclidean geodesic distance (m) from every free cell centre to ``m.goal``.

    Parameters
    ----------
    m : Map
    cs : CSpace
        Its footprint and yaws give the polygonal free space; its ``free`` mask says which cells
        get a value.
    prune : bool
        Restrict each source to its cone (default). ``False`` lets every source update every
        cell it sees: slower, the same values up to rounding; kept for tests.

    Returns
    -------
    ndarray of shape (H, W), float64
        Path length in metres; NaN where ``cs.free`` is False or the goal cannot be reached.

    Raises
    ------
    PlanningError
        If the goal is not in the free space of the footprint.

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> from dlmkit.grid import Grid
    >>> from dlmkit.cspace import build_cspace
    >>> m = map_from_dict({"resolution": 1.0, "boundary": {"rect": [0, 0, 4, 4]},
    ...                    "goal": [1.5, 1.5], "object": {"radius": 0.6}})
    >>> cs = build_cspace(m, Grid.covering(m.bounds, 1.0), m.object)
    >>> distance_field(m, cs).round(3)
    array([[  nan,   nan,   nan,   nan],
           [  nan, 1.   , 1.414,   nan],
           [  nan, 0.   , 1.   ,   nan],
           [  nan,   nan,   nan,   nan]])
    """
    grid = cs.grid
    res = grid.resolution
    scale = max(1.0, *(abs(b) for b in m.bounds))
    tol = 1e-9 * scale
    region = free_region(m, cs)
    rings = _Rings(region, tol)
    goal = np.asarray(m.goal, float)

    # sources: the goal (index 0) and the reflex vertices
    vid = np.flatnonzero(rings.reflex)
    src = np.vstack([goal, rings.xy[vid]])
    lo = np.vstack([[np.nan, np.nan], rings.xy[rings.prev[vid]] - rings.xy[vid]])
    hi = np.vstack([[np.nan, np.nan], rings.xy[rings.next[vid]] - rings.xy[vid]])
    # obstacle wedge of a reflex vertex: CCW from (prev - v) to (next - v), less than pi
    graph = _visibility_graph(src, np.nan_to_num(lo), np.nan_to_num(hi), region, tol)
    dist = dijkstra(graph, directed=False, indices=0)

    h, w = grid.shape
    xs, ys = grid.centers()
    free = cs.free
    best = np.full((h, w), np.inf)
    free8 = free.astype(np.uint8)
    band8 = _band(region, grid) & free8
    grown = region.buffer(tol)
    shapely.prepare(grown)
    x0, y0 = grid.origin
    corners = np.array(
        [[x0, y0], [x0 + w * res, y0], [x0, y0 + h * res], [x0 + w * res, y0 + h * res]]
    )
    elen = np.linalg.norm(rings.b - rings.a, axis=1)
    coo = graph.tocoo()
    for s in np.argsort(dist, kind="stable"):
        ds = dist[s]
        if not np.isfinite(ds):
            break
        v = src[s]
        far = 2.0 * float(np.max(np.linalg.norm(corners - v, axis=1))) + 1.0
        cones = [None] if (s == 0 or not prune) else _cones(s, v, ds, dist, coo, src, lo[s], hi[s])
        if not cones:
            continue
        if s != 0:  # the vertex, the edge that ends at v, and the edge that leaves v
            me = vid[s - 1]
            before, after = rings.prev[me], me
            after_next = rings.next[me]
        else:
            before = after = after_next = -1
        # edges that face v cast shadows; a source's own edges pass through v and cast none
        front = _cross(rings.b - rings.a, v - rings.a) > tol * elen
        ra, rb = rings.a[front] - v, rings.b[front] - v
        ta = np.mod(np.arctan2(ra[:, 1], ra[:, 0]), _TWO_PI)
        phi = np.arctan2(_cross(ra, rb), np.einsum("ij,ij->i", ra, rb))
        phi_all = np.zeros(len(front))
        phi_all[front] = phi
        first, last, swept_before, swept_after = _chains(front, phi_all, rings)
        wide = phi > 1e-9  # a shadow narrower than this is empty once shrunk
        for cone in cones:
            if cone is None:
                poly, r0, r1, c0, c1 = None, 0, h, 0, w
                edges = np.ones(len(ra), bool)
            else:
                t0, width = cone
                rel = np.mod(ta - t0, _TWO_PI)
                edges = (rel <= width + 1e-12) | (rel + phi >= _TWO_PI - 1e-12)
                # a facing edge across the whole cone hides all beyond its far end: the cone
                # (and the edges worth casting) stop at the nearest such end
                across = edges & (
                    (rel + phi >= _TWO_PI + width) | ((rel <= 1e-12) & (phi >= width))
                )
                reach = far
                if across.any():
                    reach = float(
                        np.min(
                            np.maximum(
                                np.hypot(ra[across, 0], ra[across, 1]),
                                np.hypot(rb[across, 0], rb[across, 1]),
                            )
                        )
                    )
                    edges &= _segment_distance(ra, rb) <= reach
                    reach = min(far, (reach + 2.0 * res) / math.cos(_PIECE / 2))
                poly = _fan(v, t0, width, reach)
                px = grid.to_pixels(poly)
                c0, c1 = max(0, math.floor(px[:, 0].min())), min(w, math.ceil(px[:, 0].max()) + 1)
                r0, r1 = max(0, math.floor(px[:, 1].min())), min(h, math.ceil(px[:, 1].max()) + 1)
                if r1 <= r0 or c1 <= c0:
                    continue
                d0 = (math.cos(t0), math.sin(t0))
                d1 = (math.cos(t0 + width), math.sin(t0 + width))
            cone_mask = np.zeros((r1 - r0, c1 - c0), np.uint8)
            if poly is None:
                cone_mask.fill(1)
            else:
                _fill(cone_mask, [poly], grid, (r0, c0), 1)
            cone_mask &= free8[r0:r1, c0:c1]
            mask = cone_mask.copy()
            sel = np.flatnonzero(front)[edges & wide]
            # the outer rays of each edge's chain; a chain that runs into the wedge at v has
            # no outer ray there (the wedge carries the shadow on)
            ds_ = rings.a[first[sel]] - v
            de_ = rings.b[last[sel]] - v
            open_s = (first[sel] >= 0) & (rings.prev[first[sel]] != after)
            open_e = (last[sel] >= 0) & (rings.next[last[sel]] != before)
            ds_ = np.where(open_s[:, None], ds_, np.nan)
            de_ = np.where(open_e[:, None], de_, np.nan)
            ds_ /= np.linalg.norm(ds_, axis=1)[:, None]
            de_ /= np.linalg.norm(de_, axis=1)[:, None]
            polys, strips, exact = _shadows(
                v,
                rings.a[sel],
                rings.b[sel],
                ds_,
                de_,
                swept_before[sel],
                swept_after[sel],
                far,
                _SHRINK * res,
                res,
            )
            if s != 0:
                ends = (first, last, swept_before, swept_after, phi_all)
                wp, ws, we = _wedge(
                    v,
                    lo[s],
                    hi[s],
                    _chain_end(
                        v, rings, front, ends, rings.prev[before], after, before, at_start=True
                    ),
                    _chain_end(v, rings, front, ends, after_next, after, before, at_start=False),
                    far,
                    _SHRINK * res,
                    res,
                )
                polys += wp
                strips += ws
                exact += we
            _fill(mask, polys, grid, (r0, c0), 0)
            strip_mask = np.zeros_like(mask)
            _fill(strip_mask, strips, grid, (r0, c0), 1)
            # cells off the boundary band trust the raster; band cells get an exact test below
            mask &= ~band8[r0:r1, c0:c1]
            cone_mask &= band8[r0:r1, c0:c1]
            for cells, exact_test in ((mask, False), (cone_mask, True)):
                rr, cc = np.nonzero(cells)
                if rr.size == 0:
                    continue
                dx, dy = xs[c0 + cc] - v[0], ys[r0 + rr] - v[1]
                keep = np.ones(rr.size, bool)
                if cone is not None:
                    # OpenCV fills a little outside the fan; keep only cells exactly inside it
                    keep = (d0[0] * dy - d0[1] * dx >= -tol) & (dx * d1[1] - dy * d1[0] >= -tol)
                cand = ds + np.hypot(dx, dy)
                keep &= cand < best[r0 + rr, c0 + cc]
                if not exact_test and exact:
                    # cells in the margins along outer rays: hidden if inside a piece exactly
                    k = np.flatnonzero(keep & (strip_mask[rr, cc] > 0))
                    if k.size:
                        px_, py_ = xs[c0 + cc[k]], ys[r0 + rr[k]]
                        hid = np.zeros(k.size, bool)
                        for planes in exact:
                            inside = np.ones(k.size, bool)
                            for nx, ny, c in planes:
                                inside &= nx * px_ + ny * py_ > c
                            hid |= inside
                        keep[k[hid]] = False
                if exact_test and keep.any():
                    k = np.flatnonzero(keep)
                    seg = np.empty((k.size, 2, 2))
                    seg[:, 0, 0], seg[:, 0, 1] = xs[c0 + cc[k]], ys[r0 + rr[k]]
                    seg[:, 1] = v
                    keep[k] = shapely.covers(grown, shapely.linestrings(seg))
                best[r0 + rr[keep], c0 + cc[keep]] = cand[keep]

    return _finish(best, free, region, grid)


def _band(region: Polygon, grid: Grid) -> np.ndarray:
    """uint8 mask of the cells within about two cells of the free region's boundary."""
    band = np.zeros(grid.shape, np.uint8)
    rings = [np.asarray(r.coords) for r in (region.exterior, *region.interiors)]
    pts = [np.rint(grid.to_pixels(r) * _SCALE).astype(np.int32) for r in rings]
    cv2.polylines(band, pts, True, 1, thickness=2 * _BAND + 1, lineType=cv2.LINE_8, shift=_SHIFT)
    return band


def _cones(
    s: int,
    v: np.ndarray,
    ds: float,
    dist: np.ndarray,
    coo,
    src: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> list[tuple[float, float]]:
    """Cones (start angle, CCW width) of cells for which source s can be the last bend.

    A shortest path bends at v around v's obstacle wedge: coming from a tight predecessor p, it
    leaves in a direction between the straight continuation of p -> v and the wedge's far edge.
    """
    on = coo.col == s
    p = coo.row[on]
    tight = p[dist[p] + coo.data[on] <= ds + 1e-9 * (1.0 + ds)]
    a_lo = math.atan2(lo[1], lo[0])
    a_hi = math.atan2(hi[1], hi[0])
    wedge = (a_hi - a_lo) % _TWO_PI

    def turn(x: float) -> float:  # an angle in [0, 2 pi), with 2 pi - eps read as 0
        x %= _TWO_PI
        return 0.0 if x > _TWO_PI - 1e-9 else x

    out = []
    for q in tight:
        d = src[q] - v
        tp = math.atan2(d[1], d[0])
        ccw = turn(a_lo - tp) + wedge  # CCW from p's direction across the whole wedge
        cw = turn(tp - a_hi) + wedge  # CW from p's direction across the whole wedge
        if ccw <= math.pi:  # leaves CCW of the wedge, up to the continuation of p -> v
            out.append((a_hi, math.pi - ccw))
        elif cw <= math.pi:
            out.append((a_lo - (math.pi - cw), math.pi - cw))
    return [c for c in out if c[1] > 0.0]


def _chain_end(
    v: np.ndarray,
    rings: _Rings,
    front: np.ndarray,
    ends: tuple,
    edge: int,
    after: int,
    before: int,
    *,
    at_start: bool,
) -> np.ndarray | None:
    """For a chain of facing edges that runs into the wedge at v through ``edge``: the unit
    direction from v to its other, open end, if the chain sweeps at most a right angle
    (else NaN: too far to matter, or no open end); None if ``edge`` does not face v."""
    if not front[edge]:
        return None
    first, last, swept_before, swept_after, phi = ends
    if at_start:  # the chain ends at the wedge; its open end is where it starts
        f = first[edge]
        if f < 0 or rings.prev[f] == after or swept_before[edge] + phi[edge] > math.pi / 2:
            return np.full(2, np.nan)
        d = rings.a[f] - v
    else:  # the chain starts at the wedge; its open end is where it ends
        e = last[edge]
        if e < 0 or rings.next[e] == before or swept_after[edge] + phi[edge] > math.pi / 2:
            return np.full(2, np.nan)
        d = rings.b[e] - v
    return d / np.linalg.norm(d)


def _wedge(
    v: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    chain_lo: np.ndarray | None,
    chain_hi: np.ndarray | None,
    far: float,
    shrink: float,
    px: float,
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """The obstacle's own wedge at a reflex vertex v, as convex pieces.

    The wedge runs CCW from ``lo`` = prev - v to ``hi`` = next - v. Both sides move inwards by
    ``shrink``, so that cells along the two edges at v stay visible from v. Where a chain of
    facing edges carries the shadow on from a side (``chain_lo`` / ``chain_hi`` not None), a
    strip fills that side again beyond the neighbouring vertex, or a slit would open between
    the wedge and the chain; the strip is clipped ``shrink`` inside the chain's open end
    (``chain_lo`` / ``chain_hi``: the unit direction to it), as the chain's own pieces are.
    Returns the polygons to fill and, as :func:`_shadows` does, the strips along the shrunk
    sides with the wedge's exact half-planes.
    """
    a_lo = math.atan2(lo[1], lo[0])
    width = (math.atan2(hi[1], hi[0]) - a_lo) % _TWO_PI
    if width <= 0.0 or width >= math.pi:
        return [], [], []
    u_lo = np.array([math.cos(a_lo), math.sin(a_lo)])
    u_hi = np.array([math.cos(a_lo + width), math.sin(a_lo + width)])
    n_lo = shrink * np.array([-u_lo[1], u_lo[0]])  # inwards = CCW of lo
    n_hi = shrink * np.array([u_hi[1], -u_hi[0]])  # inwards = CW of hi
    mid = a_lo + width / 2
    apex = v + (shrink / math.sin(width / 2)) * np.array([math.cos(mid), math.sin(mid)])
    out = [_fan(apex, a_lo, width, far)]
    vx, vy = float(v[0]), float(v[1])
    # exact wedge: CCW of lo and CW of hi (it is narrower than pi)
    planes = np.array(
        [
            (-u_lo[1], u_lo[0], -u_lo[1] * vx + u_lo[0] * vy),
            (u_hi[1], -u_hi[0], u_hi[1] * vx - u_hi[0] * vy),
        ]
    )
    sector = [tuple(p) for p in _fan(v, a_lo, width, far)]
    margin = shrink + _OVERFILL * px
    strips, exact = [], []
    for chain, side, u, n, ccw in (
        (chain_lo, lo, u_lo, n_lo, True),
        (chain_hi, hi, u_hi, n_hi, False),
    ):
        hx, hy, hc = planes[0] if ccw else planes[1]
        if chain is None:  # a shrunk side: decide its margin exactly, cell by cell
            strip = _clip(_clip(sector, hx, hy, hc), -hx, -hy, -hc - margin)
            if len(strip) >= 3:
                strips.append(np.array(strip))
                exact.append(planes)
            continue
        p = v + side
        strip = [tuple(p), tuple(p + far * u), tuple(p + far * u + n), tuple(p + n)]
        if np.isfinite(chain).all():
            dx, dy = float(chain[0]), float(chain[1])
            if ccw:  # the chain opens CW of lo: keep CCW of its open ray
                strip = _clip(strip, -dy, dx, -dy * vx + dx * vy + shrink)
            else:  # the chain opens CCW of hi: keep CW of its open ray
                strip = _clip(strip, dy, -dx, dy * vx - dx * vy + shrink)
        if len(strip) >= 3:
            out.append(np.array(strip))
    return out, strips, exact


def _finish(best: np.ndarray, free: np.ndarray, region: Polygon, grid: Grid) -> np.ndarray:
    """NaN where not free; fill free cells that no source saw from their nearest valued cell."""
    seen = np.isfinite(best)
    missing = free & ~seen
    out = np.where(free & seen, best, np.nan)
    if missing.any() and seen.any():
        res = grid.resolution
        gap, (ni, nj) = ndimage.distance_transform_edt(~seen, return_indices=True)
        rr, cc = np.nonzero(missing)
        xs, ys = grid.centers()
        near = shapely.contains_xy(region.buffer(2.0 * res), xs[cc], ys[rr])
        rr, cc = rr[near], cc[near]
        out[rr, cc] = best[ni[rr, cc], nj[rr, cc]] + gap[rr, cc] * res
    return out
