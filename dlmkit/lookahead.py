"""Points a little ahead along the object's route, for any position on a map.

The object's route is the path field's descent (:class:`dlmkit.field.PathField`: it bends round
obstacles as the object's footprint must). From every cell centre it is followed,
in midpoint steps of at most one cell and never past the goal, for each look-ahead distance
(arc length); a query takes the points of the cell nearest to it and returns the directions
from the query point to them. Near the goal the points are the goal; at the goal, (0, 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import ConfigError
from .field import PathField
from .sensing_options import check_distances

__all__ = ["Lookahead", "check_distances"]


class Lookahead:
    """Points a given distance ahead along the object's route, from every cell of a path field.

    Parameters
    ----------
    field : PathField
    goal : (float, float)
        Where the route ends: a point within one step of it moves there.
    distances : sequence of float
        Arc lengths (m) along the route, increasing.
    step : float, optional
        Longest integration step (m); default one cell.

    Examples
    --------
    >>> from dlmkit.grid import Grid
    >>> f = PathField(np.array([[0.0, 1.0, 2.0, 3.0, 4.0]] * 2), Grid((0.0, 0.0), 1.0, (2, 5)))
    >>> ahead = Lookahead(f, (0.3, 0.5), (1.0, 6.0))
    >>> ahead.points(4.5, 0.5).round(3).tolist()          # 1 m ahead; 6 m is past the goal
    [[3.5, 0.5], [0.3, 0.5]]
    >>> (ahead.directions(4.5, 0.5, math.pi / 2).round(6) + 0.0).tolist()  # facing +y: left
    [[0.0, 1.0], [0.0, 1.0]]
    """

    def __init__(
        self,
        field: PathField,
        goal: Sequence[float],
        distances: Sequence[float],
        step: float | None = None,
    ):
        import cv2

        self.distances = check_distances(distances)
        self.field = field
        grid = field.grid
        h = grid.resolution if step is None else step
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not (h > 0 and h < math.inf):
            raise ConfigError(f"look-ahead step: must be a positive number of metres, got {step}")
        if max(grid.shape) >= 32767:  # OpenCV's remap addresses pixels with shorts
            raise ConfigError(
                f"look-ahead: a grid of {grid.shape} cells is too large (under 32767 per side); "
                "use a coarser resolution"
            )
        layers = field.layers
        rows, cols = np.mgrid[0 : grid.shape[0], 0 : grid.shape[1]].astype(np.float32)
        (x0, y0), r = grid.origin, grid.resolution
        end = ((goal[0] - x0) / r - 0.5, grid.shape[0] - 0.5 - (goal[1] - y0) / r)  # pixels
        table, done = [], 0.0
        for d in self.distances:
            n = max(1, math.ceil((d - done) / h - 1e-9))
            for _ in range(n):
                cols, rows = _midpoint_step(cv2, layers, cols, rows, (d - done) / n, r, end)
            table.append(np.dstack([x0 + (cols + 0.5) * r, y0 + (grid.shape[0] - rows - 0.5) * r]))
            done = d
        self._table = np.stack(table).astype(np.float32).reshape(len(table), -1, 2)
        self._flat = memoryview(self._table.ravel())  # reads as Python floats, quickly
        self._grid = grid

    def _index(self, x: float, y: float) -> int:
        """Flat index of the cell nearest (x, y) (clamped to the grid)."""
        (x0, y0), r, (hh, w) = self._grid.origin, self._grid.resolution, self._grid.shape
        j = min(int((x - x0) / r), w - 1) if x > x0 else 0
        i = min(int((y - y0) / r), hh - 1) if y > y0 else 0
        return (hh - 1 - i) * w + j

    def points(self, x: float, y: float) -> np.ndarray:
        """The look-ahead points (m) of the cell nearest (x, y), shape (len(distances), 2)."""
        return self._table[:, self._index(x, y)].astype(float)

    def directions(self, x: float, y: float, heading: float) -> np.ndarray:
        """Unit vectors from (x, y) to the look-ahead points, as (cos, sin) relative to
        ``heading``; (0, 0) for a point at (x, y). Shape (len(distances), 2)."""
        return np.array(self.direction_list(x, y, heading)).reshape(-1, 2)

    def direction_list(self, x: float, y: float, heading: float) -> list[float]:
        """:meth:`directions` as a flat list (cos, sin, cos, sin, ...), quicker for a few."""
        k, f, c, s = self._index(x, y), self._flat, math.cos(heading), math.sin(heading)
        out, stride = [], len(self._table[0]) * 2
        for d in range(len(self.distances)):
            vx, vy = f[d * stride + 2 * k] - x, f[d * stride + 2 * k + 1] - y
            n = math.hypot(vx, vy)
            if n < 1e-5:  # the table is float32: a point at (x, y) is within this
                out += [0.0, 0.0]
            else:
                out += [(vx * c + vy * s) / n, (vy * c - vx * s) / n]
        return out


def _midpoint_step(cv2, layers, cols, rows, h: float, res: float, end: tuple[float, float]):
    """Pixel positions (cols, rows) moved h metres along the field's descent (midpoint rule);
    those whose path length is at most h move to ``end``, the goal's pixel. ``layers`` is
    :attr:`PathField.layers`; OpenCV interpolates it bilinearly between cell centres and
    clamps at the edge, as :meth:`PathField.at` does."""

    def sample(c, r):
        f = cv2.remap(layers, c, r, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        n = np.hypot(f[..., 1], f[..., 2])
        n[n < 1e-9] = np.inf  # flat: no direction
        return f[..., 0], f[..., 1] / n, f[..., 2] / n

    length, ux, uy = sample(cols, rows)
    half = 0.5 * h / res
    _, ux, uy = sample(cols + half * ux, rows - half * uy)
    there = length <= h  # the path length is never shorter than the straight line
    move = h / res
    return np.where(there, end[0], cols + move * ux), np.where(there, end[1], rows - move * uy)
