"""8-connected grid shortest paths: one Dijkstra from the goal, and the paper's literal method,
an A* search from every cell, kept as the reference for tests and benchmarks.

Both use the same graph: free cell centres, steps to the 8 neighbours (length res or res*sqrt 2),
no diagonal step past a blocked cell, and a last straight step from the goal's cell centre to
the goal itself.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ..cspace import CSpace
from ..errors import PlanningError
from ..maps import Map

__all__ = ["distance_field", "astar_per_cell", "astar"]

_STEPS = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]


def goal_cell(m: Map, cs: CSpace) -> tuple[int, int]:
    """The goal's cell; a PlanningError if the footprint fits nowhere there."""
    i, j = cs.grid.cell_of(*m.goal)
    if not (cs.grid.contains(i, j) and cs.free[i, j]):
        fp = cs.footprint
        shape = f"disc r={fp.radius:g} m" if fp.is_disc else "polygon footprint"
        raise PlanningError(
            f"goal: the {shape} does not fit at the goal {list(m.goal)} at any of "
            f"{len(cs.yaws)} yaws; move the goal away from walls and obstacles, or plan for "
            "the robot's disc (footprint='robot')"
        )
    return i, j


def _allowed_steps(free: np.ndarray):
    """Yield (di, dj, mask) where mask[i, j] says the step (i, j) -> (i+di, j+dj) is allowed."""
    h, w = free.shape
    pad = np.zeros((h + 2, w + 2), bool)
    pad[1:-1, 1:-1] = free

    def shifted(di: int, dj: int) -> np.ndarray:
        return pad[1 + di : h + 1 + di, 1 + dj : w + 1 + dj]

    for di, dj in _STEPS:
        ok = free & shifted(di, dj)
        if di and dj:  # no corner cutting
            ok &= shifted(di, 0) & shifted(0, dj)
        yield di, dj, ok


def distance_field(m: Map, cs: CSpace, **options) -> np.ndarray:
    """Grid path length (m) from every free cell to the goal by one Dijkstra from the goal.

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> from dlmkit.grid import Grid
    >>> from dlmkit.cspace import build_cspace
    >>> m = map_from_dict({"resolution": 1.0, "boundary": {"rect": [0, 0, 4, 4]},
    ...                    "goal": [3.5, 3.5], "object": {"radius": 0.4}})
    >>> cs = build_cspace(m, Grid.covering(m.bounds, 1.0), m.object)
    >>> distance_field(m, cs).round(2)
    array([[3.  , 2.  , 1.  , 0.  ],
           [3.41, 2.41, 1.41, 1.  ],
           [3.83, 2.83, 2.41, 2.  ],
           [4.24, 3.83, 3.41, 3.  ]])
    """
    if options:
        raise TypeError(f"grid planner takes no options, got {sorted(options)}")
    gi, gj = goal_cell(m, cs)
    free = cs.free
    h, w = free.shape
    index = np.full((h, w), -1, np.int64)
    n = int(free.sum())
    index[free] = np.arange(n)
    rows, cols, weights = [], [], []
    res = cs.grid.resolution
    for di, dj, ok in _allowed_steps(free):
        src = np.flatnonzero(ok)
        dst = src + di * w + dj
        rows.append(index.ravel()[src])
        cols.append(index.ravel()[dst])
        weights.append(np.full(len(src), res * (math.sqrt(2) if di and dj else 1.0)))
    graph = csr_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )
    dist = dijkstra(graph, directed=False, indices=index[gi, gj])
    out = np.full((h, w), np.nan)
    cx, cy = cs.grid.cell_center(gi, gj)
    out[free] = dist + math.hypot(cx - m.goal[0], cy - m.goal[1])
    out[~np.isfinite(out)] = np.nan
    return out


def astar(
    free: np.ndarray, start: tuple[int, int], goal: tuple[int, int], resolution: float
) -> float:
    """Length (m) of the A* path between two cells on the 8-connected grid (inf if none)."""
    h, w = free.shape
    gi, gj = goal
    sq2 = math.sqrt(2)

    def heuristic(i: int, j: int) -> float:  # octile distance: admissible and consistent
        di, dj = abs(i - gi), abs(j - gj)
        return (max(di, dj) + (sq2 - 1) * min(di, dj)) * resolution

    best = {start: 0.0}
    frontier = [(heuristic(*start), 0.0, start)]
    while frontier:
        _, g, (i, j) = heapq.heappop(frontier)
        if (i, j) == goal:
            return g
        if g > best[(i, j)]:
            continue
        for di, dj in _STEPS:
            a, b = i + di, j + dj
            if not (0 <= a < h and 0 <= b < w and free[a, b]):
                continue
            if di and dj and not (free[i + di, j] and free[i, j + dj]):
                continue
            ng = g + resolution * (sq2 if di and dj else 1.0)
            if ng < best.get((a, b), math.inf):
                best[(a, b)] = ng
                heapq.heappush(frontier, (ng + heuristic(a, b), ng, (a, b)))
    return math.inf


def astar_per_cell(m: Map, cs: CSpace, cells: np.ndarray | None = None) -> np.ndarray:
    """The paper's Algorithm 1, lines 3-6: one A* search from each cell to the goal.

    Parameters
    ----------
    cells : ndarray of shape (N, 2), optional
        (row, col) of the cells to plan from; all free cells when omitted.

    Returns
    -------
    ndarray of shape (N,)
        Path length (m) of each cell, NaN where unreachable, with the same last step to the goal
        as :func:`distance_field`.
    """
    goal = goal_cell(m, cs)
    free = cs.free
    if cells is None:
        cells = np.argwhere(free)
    cx, cy = cs.grid.cell_center(*goal)
    last = math.hypot(cx - m.goal[0], cy - m.goal[1])
    out = np.array(
        [
            astar(free, (int(i), int(j)), goal, cs.grid.resolution) + last
            if free[i, j]
            else math.inf
            for i, j in cells
        ]
    )
    out[~np.isfinite(out)] = np.nan
    return out
