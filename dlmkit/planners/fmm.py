"""Any-angle path lengths by the fast marching method (scikit-fmm), second order.

The front starts on a small circle around the goal and travels at unit speed through the free
cells only, so its arrival time is the geodesic distance up to the discretisation error.
"""

from __future__ import annotations

import cv2
import numpy as np
import skfmm

from ..cspace import CSpace
from ..maps import Map
from .grid import goal_cell

__all__ = ["distance_field", "reachable"]


def reachable(free: np.ndarray, cell: tuple[int, int]) -> np.ndarray:
    """Free cells 4-connected to ``cell`` (the connectivity the marching front uses)."""
    _, labels = cv2.connectedComponents(free.astype(np.uint8), connectivity=4)
    return labels == labels[cell]


def distance_field(m: Map, cs: CSpace, *, order: int = 2, seed_radius: float = 3.0
                   ) -> np.ndarray:
    """Fast-marching path length (m) from every free cell to the goal.

    Parameters
    ----------
    order : {1, 2}
        Order of the finite differences of scikit-fmm.
    seed_radius : float
        Radius, in cells, of the circle around the goal where the front starts (its exact
        distance is added back).

    Examples
    --------
    >>> from dlmkit.maps import map_from_dict
    >>> from dlmkit.grid import Grid
    >>> from dlmkit.cspace import build_cspace
    >>> m = map_from_dict({"resolution": 0.1, "boundary": {"rect": [0, 0, 4, 4]},
    ...                    "goal": [0.5, 0.5], "object": {"radius": 0.2}})
    >>> cs = build_cspace(m, Grid.covering(m.bounds, 0.1), m.object)
    >>> d = distance_field(m, cs)
    >>> i, j = cs.grid.cell_of(3.25, 3.25)
    >>> bool(abs(d[i, j] - np.hypot(2.75, 2.75)) < 0.02)
    True
    """
    cell = goal_cell(m, cs)
    grid = cs.grid
    region = reachable(cs.free, cell)
    xs, ys = grid.centers()
    r0 = seed_radius * grid.resolution
    phi = np.hypot(xs[None, :] - m.goal[0], ys[:, None] - m.goal[1]) - r0
    d = skfmm.distance(np.ma.MaskedArray(phi, ~region), dx=grid.resolution, order=order)
    out = np.where(region, np.ma.filled(d, np.nan) + r0, np.nan)
    inner = region & (phi < 0)  # inside the seed circle the straight line is the geodesic
    out[inner] = phi[inner] + r0
    return out
