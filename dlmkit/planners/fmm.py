"""Any-angle path lengths by the fast marching method (scikit-fmm, second order).

The front starts on a small circle around the goal and travels at unit speed through the free
cells only, so its arrival time is the geodesic distance up to the discretisation error. That
error is largest just behind obstacles, where the front wraps the staircase outline of a
rasterised C-obstacle; it shrinks in proportion to the marching cell, so the front marches on
cells of at most 1 cm (an odd subdivision of the grid, so that every cell centre is a fine cell
centre) while that grid stays within 4 million cells, and the field is read back at the
centres. An occupancy-grid map's obstacles are its own cells: it marches on them.
"""

from __future__ import annotations

import cv2
import numpy as np

try:
    import skfmm
except ImportError:  # e.g. a failed source build: it has no wheel for some platforms
    skfmm = None

from ..cspace import CSpace, build_cspace
from ..errors import ConfigError
from ..grid import Grid
from ..maps import Map
from ..raster import blocked_on
from .grid import goal_cell

__all__ = ["distance_field", "reachable", "subdivision"]

#: Cell size (m) at or below which the marching grid needs no subdivision.
FINE_CELL = 0.01
#: Largest number of cells of a subdivided marching grid.
MAX_FINE_CELLS = 4_000_000


def reachable(free: np.ndarray, cell: tuple[int, int]) -> np.ndarray:
    """Free cells 4-connected to ``cell`` (the connectivity the marching front uses)."""
    _, labels = cv2.connectedComponents(free.astype(np.uint8), connectivity=4)
    return labels == labels[cell]


def subdivision(grid: Grid, fine_cell: float = FINE_CELL, max_cells: int = MAX_FINE_CELLS) -> int:
    """The odd number k of sub-cells per cell side for marching: the smallest with
    ``resolution / k <= fine_cell``, reduced while the fine grid would exceed ``max_cells``.

    Examples
    --------
    >>> subdivision(Grid((0, 0), 0.05, (150, 120))), subdivision(Grid((0, 0), 0.01, (750, 600)))
    (5, 1)
    """
    k = 1
    while grid.resolution / k > fine_cell * (1 + 1e-9):
        k += 2
    while k > 1 and grid.size * k * k > max_cells:
        k -= 2
    return k


def _march(m: Map, grid: Grid, free: np.ndarray, order: int, seed_radius: float) -> np.ndarray:
    cell = goal_cell_of(m, grid, free)
    region = reachable(free, cell)
    xs, ys = grid.centers()
    r0 = seed_radius * grid.resolution
    phi = np.hypot(xs[None, :] - m.goal[0], ys[:, None] - m.goal[1]) - r0
    if skfmm is None:
        from ..errors import PlanningError

        raise PlanningError(
            "planner fmm needs scikit-fmm, which is not installed: pip install scikit-fmm (where "
            "no wheel exists pip compiles it and needs a C++ compiler, e.g. apt install g++); "
            "or use the grid or exact planner"
        )
    d = skfmm.distance(np.ma.MaskedArray(phi, ~region), dx=grid.resolution, order=order)
    out = np.where(region, np.ma.filled(d, np.nan) + r0, np.nan)
    inner = region & (phi < 0)  # inside the seed circle the straight line is the geodesic
    out[inner] = phi[inner] + r0
    return out


def goal_cell_of(m: Map, grid: Grid, free: np.ndarray) -> tuple[int, int]:
    i, j = grid.cell_of(*m.goal)
    if not free[i, j]:  # the goal's own cell is blocked on the fine grid: take a free neighbour
        near = np.argwhere(free[max(i - 1, 0) : i + 2, max(j - 1, 0) : j + 2])
        if len(near) == 0:
            raise ConfigError(
                "planner fmm: the goal cell is blocked on the marching grid; use subdivide=1"
            )
        i, j = int(near[0][0]) + max(i - 1, 0), int(near[0][1]) + max(j - 1, 0)
    return i, j


def distance_field(
    m: Map, cs: CSpace, *, order: int = 2, seed_radius: float = 3.0, subdivide: int | None = None
) -> np.ndarray:
    """Fast-marching path length (m) from every free cell to the goal.

    Parameters
    ----------
    order : {1, 2}
        Order of the finite differences of scikit-fmm.
    seed_radius : float
        Radius, in marching cells, of the circle around the goal where the front starts (its
        exact distance is added back).
    subdivide : int, optional
        Odd number of marching cells per grid cell side; by default :func:`subdivision`
        (5 at 5 cm, 3 at 2 cm, 1 at 1 cm and finer), and 1 on an occupancy grid's own cells.

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> m = map_from_dict({"resolution": 0.1, "boundary": {"rect": [0, 0, 4, 4]},
    ...                    "goal": [0.5, 0.5], "object": {"radius": 0.2}})
    >>> cs = build_cspace(m, Grid.covering(m.bounds, 0.1), m.object)
    >>> d = distance_field(m, cs)
    >>> i, j = cs.grid.cell_of(3.25, 3.25)
    >>> x, y = cs.grid.cell_center(i, j)
    >>> bool(abs(d[i, j] - np.hypot(x - 0.5, y - 0.5)) < 0.005)
    True
    """
    goal_cell(m, cs)  # a clear error when the footprint does not fit at the goal
    if subdivide is not None:
        k = subdivide
    else:
        k = 1 if blocked_on(m, cs.grid) is not None else subdivision(cs.grid)
    if not (isinstance(k, int) and k >= 1 and k % 2 == 1):
        raise ConfigError(f"planner fmm: subdivide must be an odd positive integer, got {k!r}")
    if order not in (1, 2):
        raise ConfigError(f"planner fmm: order must be 1 or 2, got {order!r}")
    if k == 1:
        return np.where(cs.free, _march(m, cs.grid, cs.free, order, seed_radius), np.nan)
    h, w = cs.grid.shape
    fine = Grid(cs.grid.origin, cs.grid.resolution / k, (h * k, w * k))
    fine_cs = build_cspace(m, fine, cs.footprint, len(cs.yaws), wall_band=0.0)
    field = _march(m, fine, fine_cs.free, order, seed_radius)
    centre = field[k // 2 :: k, k // 2 :: k]
    return np.where(cs.free, centre, np.nan)
