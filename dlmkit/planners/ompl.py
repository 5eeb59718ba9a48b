"""Path lengths from one OMPL PRM* roadmap with exact (FCL) validity, for every cell of the grid.

Planning from every cell is far too slow, so the planner answers all cells from one roadmap:

1. :class:`_RoadmapPlanner` owns every OMPL object (space -> validity checker -> problem ->
   PRM* roadmap -> export). The space is R^2 for a disc footprint and SE(2) for a polygon
   footprint, which may turn; its bounds are the map's. Validity is
   :meth:`dlmkit.collision.CollisionChecker.is_free` (FCL); motions are checked by OMPL every
   ``step`` metres (SE(2): every ``step`` of OMPL's SE(2) distance, ``|dxy| + 0.5 |dyaw|``).
   The roadmap grows to ``milestones`` vertices (or for ``build_time`` seconds); the goal is
   then joined to its nearest vertices by OMPL motion checks (in SE(2), at each yaw of the
   C-space that is free at the goal, and at that yaw plus pi for a centrally symmetric
   footprint). Everything is copied into numpy and the OMPL objects are dropped.
2. One Dijkstra from the goal over the roadmap, with each edge weighted by its length in the
   plane (metres; in SE(2) the xy length, not OMPL's SE(2) distance, which adds 0.5 |dyaw|).
3. Every free cell ``c`` takes ``min |c - v| + cost(v)`` over its ``k`` nearest roadmap
   vertices ``v`` whose straight segment from ``c`` is free. Checking ~10^5..10^6 segments with
   FCL from Python would take minutes, so the segment is checked on the rasterised C-space
   ``cs.free`` instead (points every half cell, vectorised). For SE(2) that is the union over
   yaws: the last stretch may need a turn that the raster does not check. A cell none of whose
   ``k`` nearest vertices passes tries ``4 k``; cells still without a value that lie in an
   8-connected component of ``cs.free`` where other cells have one take the nearest such
   cell's value plus the distance between the two cell centres. Other cells are NaN.

Determinism: the roadmap's vertices come from a sampler of ours driven by
``numpy.random.default_rng(seed)``, so the same seed gives the same roadmap and the same field
in any process. ``ou.RNG.setSeed(seed)`` is also called, but OMPL accepts it only before its
first random draw in the process, so later calls leave OMPL's own generator alone (PRM* draws
from it only in parts we do not use). Growing by ``build_time`` instead of ``milestones`` is not
reproducible: how many vertices fit in the time depends on the machine.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from ..collision import CollisionChecker
from ..cspace import CSpace
from ..errors import ConfigError, PlanningError
from ..grid import Grid
from ..maps import Footprint, Map

__all__ = ["distance_field"]

_GOAL_NEIGHBOURS = 30  # roadmap vertices the goal is joined to (nearest first)
_SAMPLES_PER_CELL = 2  # raster points per cell along a segment
_CHUNK = 500_000  # raster points per vectorised batch (memory bound)
_CELL_BATCH = 65_536  # cells answered at a time (memory bound)
_seed_sent = False  # OMPL takes a global seed only once per process


@dataclass(frozen=True)
class _Roadmap:
    """A roadmap copied out of OMPL: vertices, undirected edges and the goal vertices."""

    xy: np.ndarray  # (n, 2) vertex positions, metres
    yaw: np.ndarray | None  # (n,) vertex yaws (SE(2)), None in R^2
    src: np.ndarray  # (e,) edge ends, both directions listed
    dst: np.ndarray  # (e,)
    goals: np.ndarray  # indices of the goal vertices


class _RoadmapPlanner:
    """Owns every OMPL object: space -> validity checker -> problem -> PRM* roadmap -> export.

    Parameters
    ----------
    m : Map
    footprint : Footprint
        A disc plans in R^2, a polygon in SE(2).
    goal_yaws : ndarray of shape (K,)
        Yaws at which the goal is tried (SE(2) only).
    step : float
        Motion validity checking resolution, metres of OMPL's distance.
    seed : int
    """

    def __init__(self, m: Map, footprint: Footprint, goal_yaws: np.ndarray, step: float, seed: int):
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        global _seed_sent
        ou.setLogLevel(ou.LOG_WARN)
        if not _seed_sent:  # only the first call in a process reaches OMPL's generator
            ou.RNG.setSeed(int(seed) % 2**31 or 1)
            _seed_sent = True
        self._ob = ob
        self.se2 = not footprint.is_disc
        self.checker = CollisionChecker(m, footprint)
        x0, y0, x1, y1 = m.bounds
        self.space = ob.SE2StateSpace() if self.se2 else ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, x0)
        bounds.setHigh(0, x1)
        bounds.setLow(1, y0)
        bounds.setHigh(1, y1)
        self.space.setBounds(bounds)
        self.si = ob.SpaceInformation(self.space)
        is_free = self.checker.is_free
        if self.se2:
            self.si.setStateValidityChecker(lambda s: is_free(s.getX(), s.getY(), s.getYaw()))
        else:
            self.si.setStateValidityChecker(lambda s: is_free(s[0], s[1], 0.0))
        self.si.setStateValidityCheckingResolution(step / self.space.getMaximumExtent())
        lo = [x0, y0, -math.pi] if self.se2 else [x0, y0]
        hi = [x1, y1, math.pi] if self.se2 else [x1, y1]
        rng = np.random.default_rng(seed)
        se2 = self.se2
        # the allocator must not refer to self: OMPL keeps it, and a cycle through C++ is
        # never collected (nanobind then reports leaks at exit)
        self.si.setValidStateSamplerAllocator(
            lambda si: _make_sampler(ob, si, lo, hi, rng, is_free, se2)
        )
        self.si.setup()
        self.goals = [
            g for g in (self._state(*m.goal, yaw) for yaw in goal_yaws) if self.si.isValid(g)
        ]
        if not self.goals:
            raise PlanningError(
                f"goal: {list(m.goal)} is not free for the {footprint.kind} footprint of radius "
                f"{footprint.radius:.3g} m at any yaw; move the goal farther from obstacles"
            )
        self.pdef = ob.ProblemDefinition(self.si)
        self.pdef.setStartAndGoalStates(self.goals[0], self.goals[0])
        self.pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(self.si))
        self.prm = og.PRMstar(self.si)
        self.prm.setProblemDefinition(self.pdef)
        self.prm.setup()

    def _state(self, x: float, y: float, yaw: float = 0.0):
        s = self.si.allocState()
        if self.se2:
            s.setXY(float(x), float(y))
            s.setYaw(float(yaw))
            self.si.enforceBounds(s)  # a yaw of exactly +pi fails the bounds check
        else:
            s[0], s[1] = float(x), float(y)
        return s

    def build(self, milestones: int, build_time: float | None) -> None:
        """Grow the roadmap to ``milestones`` vertices, or for ``build_time`` seconds."""
        ob = self._ob
        if build_time is not None:
            self.prm.growRoadmap(float(build_time))
        else:
            prm = self.prm
            # growRoadmap draws only from our sampler, in this thread: reproducible
            self.prm.growRoadmapPtc(
                ob.PlannerTerminationCondition(lambda: prm.milestoneCount() >= milestones)
            )

    def export(self) -> _Roadmap:
        """Copy the roadmap into numpy and join the goal states to it."""
        pd = self._ob.PlannerData(self.si)
        self.prm.getPlannerData(pd)
        n = pd.numVertices()
        states = [pd.getVertex(i).getState() for i in range(n)]
        if self.se2:
            pose = np.array([(s.getX(), s.getY(), s.getYaw()) for s in states]).reshape(-1, 3)
        else:
            pose = np.array([s[0:2] for s in states]).reshape(-1, 2)
        nbrs = [pd.getEdges(i) for i in range(n)]
        deg = np.fromiter(map(len, nbrs), np.int64, n)
        src = np.repeat(np.arange(n), deg)
        dst = np.fromiter(itertools.chain.from_iterable(nbrs), np.int64, int(deg.sum()))
        # the goal states join the vertices nearest in OMPL's metric, by OMPL motion checks
        extra_src, extra_dst, extra_pose = [], [], []
        for gi, g in enumerate(self.goals):
            gpose = (g.getX(), g.getY(), g.getYaw()) if self.se2 else (g[0], g[1])
            d = np.hypot(pose[:, 0] - gpose[0], pose[:, 1] - gpose[1])
            if self.se2:
                dyaw = np.abs(pose[:, 2] - gpose[2])
                d = d + 0.5 * np.minimum(dyaw, 2 * math.pi - dyaw)
            for j in np.argsort(d)[:_GOAL_NEIGHBOURS].tolist():
                if self.si.checkMotion(g, states[j]):
                    extra_src += [n + gi, j]
                    extra_dst += [j, n + gi]
            extra_pose.append(gpose)
        pose = np.vstack([pose, np.array(extra_pose)])
        src = np.r_[src, np.array(extra_src, np.int64)]
        dst = np.r_[dst, np.array(extra_dst, np.int64)]
        del states, pd  # PlannerData states point into the planner: drop them first
        return _Roadmap(
            pose[:, :2].copy(),
            pose[:, 2].copy() if self.se2 else None,
            src,
            dst,
            np.arange(n, n + len(self.goals)),
        )


def _make_sampler(ob, si, lo, hi, rng, is_free, se2: bool):
    """A valid-state sampler that draws from a numpy generator, so roadmaps are reproducible."""

    class _Sampler(ob.ValidStateSampler):
        def sample(self, s) -> bool:
            p = rng.uniform(lo, hi).tolist()
            if se2:
                s.setXY(p[0], p[1])
                s.setYaw(p[2])
                return bool(is_free(p[0], p[1], p[2]))
            s[0], s[1] = p[0], p[1]
            return bool(is_free(p[0], p[1], 0.0))

        def sampleNear(self, s, near, distance) -> bool:  # PRM's growRoadmap never asks
            return self.sample(s)

    return _Sampler(si)


def _goal_yaws(cs: CSpace) -> np.ndarray:
    yaws = np.asarray(cs.yaws, float)
    if not cs.footprint.is_disc and cs.footprint.symmetry == math.pi:
        yaws = np.r_[yaws, yaws + math.pi]  # the same footprint, another point of SE(2)
    return yaws


def _segments_free(free: np.ndarray, grid: Grid, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether the segments a -> b (each (m, 2)) stay on free cells, sampled every half cell.

    The end b (a roadmap vertex, valid by FCL) is not sampled: the raster is conservative and
    may call a vertex next to an obstacle blocked.
    """
    length = np.linalg.norm(b - a, axis=1)
    n = np.maximum(2, np.ceil(length * _SAMPLES_PER_CELL / grid.resolution).astype(int) + 1)
    bucket = 2 ** np.ceil(np.log2(n)).astype(int)  # few distinct sample counts to vectorise
    out = np.ones(len(a), bool)
    h, w = grid.shape
    for size in np.unique(bucket).tolist():
        idx = np.flatnonzero(bucket == size)
        t = np.linspace(0.0, 1.0, size, endpoint=False)
        for lo in range(0, idx.size, max(1, _CHUNK // size)):
            part = idx[lo : lo + max(1, _CHUNK // size)]
            pts = a[part, None, :] + t[None, :, None] * (b[part] - a[part])[:, None, :]
            rr, cc = grid.cells_of(pts.reshape(-1, 2))
            ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
            ok[ok] = free[rr[ok], cc[ok]]
            out[part] = ok.reshape(len(part), size).all(axis=1)
    return out


def _answer_cells(cs: CSpace, xy: np.ndarray, cost: np.ndarray, k: int) -> np.ndarray:
    """min |c - v| + cost(v) over the k nearest vertices v with a free segment, per free cell."""
    grid = cs.grid
    free = cs.free
    out = np.full(grid.shape, np.nan)
    ok = np.isfinite(cost)
    if not ok.any():
        return out
    vx, vc = xy[ok], cost[ok]
    tree = cKDTree(vx)
    rows, cols = np.nonzero(free)
    xs, ys = grid.centers()
    for lo in range(0, rows.size, _CELL_BATCH):  # batches bound the memory at fine grids
        rr, cc = rows[lo : lo + _CELL_BATCH], cols[lo : lo + _CELL_BATCH]
        cells = np.c_[xs[cc], ys[rr]]
        todo = np.arange(len(cells))
        for kk in (k, 4 * k):
            kk = min(kk, len(vx))
            if todo.size == 0 or kk == 0:
                break
            d, j = tree.query(cells[todo], k=kk)
            d, j = d.reshape(len(todo), kk), j.reshape(len(todo), kk)
            cand = d + vc[j]
            order = np.argsort(cand, axis=1)  # try the best candidate of each cell first
            found = np.zeros(len(todo), bool)
            for r in range(kk):
                left = np.flatnonzero(~found)
                if left.size == 0:
                    break
                pick = j[left, order[left, r]]
                good = _segments_free(free, grid, cells[todo[left]], vx[pick])
                hit = left[good]
                found[hit] = True
                t = todo[hit]
                out[rr[t], cc[t]] = cand[hit, order[hit, r]]
            todo = todo[~found]
    _fill_missing(out, free, grid)
    return out


def _fill_missing(out: np.ndarray, free: np.ndarray, grid: Grid) -> None:
    """Give free cells without a value the nearest valued cell's value plus the distance,
    inside the 8-connected components of ``free`` that hold a valued cell."""
    seen = np.isfinite(out)
    missing = free & ~seen
    if not missing.any() or not seen.any():
        return
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), bool))
    reached = np.unique(labels[seen])
    fill = missing & np.isin(labels, reached)
    if not fill.any():
        return
    gap, (ni, nj) = ndimage.distance_transform_edt(~seen, return_indices=True)
    rr, cc = np.nonzero(fill)
    out[rr, cc] = out[ni[rr, cc], nj[rr, cc]] + gap[rr, cc] * grid.resolution


def distance_field(
    m: Map,
    cs: CSpace,
    *,
    milestones: int = 1000,
    build_time: float | None = None,
    k: int = 10,
    seed: int = 0,
    step: float | None = None,
) -> np.ndarray:
    """Path length (m) from every free cell centre to ``m.goal`` over one OMPL PRM* roadmap.

    Parameters
    ----------
    m : Map
    cs : CSpace
        Its footprint is planned for (R^2 for a disc, SE(2) for a polygon); its ``free`` mask
        says which cells get a value and checks the last segment from a cell to the roadmap.
    milestones : int
        Roadmap vertices to grow (ignored when ``build_time`` is given).
    build_time : float, optional
        Grow the roadmap for this many seconds instead (not reproducible).
    k : int
        Nearest roadmap vertices tried per cell.
    seed : int
        Seed of the roadmap's sampler.
    step : float, optional
        Motion checking resolution in metres; default half the footprint's inradius, at most
        5 cm.

    Returns
    -------
    ndarray of shape (H, W), float64
        Path length in metres; NaN where ``cs.free`` is False or no roadmap path was found.

    Raises
    ------
    PlanningError
        If the goal is not free for the footprint (at any of the C-space's yaws).
    ConfigError
        If an option is out of range.

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> from dlmkit.grid import Grid
    >>> from dlmkit.cspace import build_cspace
    >>> m = map_from_dict({"resolution": 1.0, "boundary": {"rect": [0, 0, 4, 4]},
    ...                    "goal": [1.5, 1.5], "object": {"radius": 0.6}})
    >>> cs = build_cspace(m, Grid.covering(m.bounds, 1.0), m.object)
    >>> d = distance_field(m, cs, milestones=50)
    >>> bool(np.isnan(d[0, 0])), round(float(d[2, 1]), 3), bool(abs(d[1, 2] - 2 ** 0.5) < 0.01)
    (True, 0.0, True)
    """
    if build_time is None and not (isinstance(milestones, (int, np.integer)) and milestones > 0):
        raise ConfigError(f"milestones: must be a positive integer, got {milestones!r}; try 1000")
    if build_time is not None and not (math.isfinite(build_time) and build_time > 0):
        raise ConfigError(
            f"build_time: must be a positive number of seconds, got {build_time!r}; try 2.0"
        )
    if not (isinstance(k, (int, np.integer)) and k > 0):
        raise ConfigError(f"k: must be a positive integer, got {k!r}; try 10")
    fp = cs.footprint
    if step is None:
        step = min(0.05, 0.5 * fp.inradius)
    if not (math.isfinite(step) and step > 0):
        raise ConfigError(f"step: must be a positive number of metres, got {step!r}; try 0.05")
    roadmap = _build_roadmap(
        m, fp, _goal_yaws(cs), float(step), int(seed), int(milestones), build_time
    )
    w = np.hypot(*(roadmap.xy[roadmap.src] - roadmap.xy[roadmap.dst]).T)
    n = len(roadmap.xy)
    graph = csr_matrix((w, (roadmap.src, roadmap.dst)), shape=(n, n))
    cost = dijkstra(graph, directed=True, indices=roadmap.goals, min_only=True)
    return _answer_cells(cs, roadmap.xy, cost, int(k))


def _build_roadmap(
    m: Map,
    footprint: Footprint,
    goal_yaws: np.ndarray,
    step: float,
    seed: int,
    milestones: int,
    build_time: float | None,
) -> _Roadmap:
    """Run the OMPL part in its own frame, so no OMPL object outlives it."""
    planner = _RoadmapPlanner(m, footprint, goal_yaws, step, seed)
    planner.build(milestones, build_time)
    return planner.export()
