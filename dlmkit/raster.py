"""The raster route for occupancy-grid maps: C-space by dilation, obstacle clearance by
distance transforms.

A ROS map's obstacles are its blocked cells, squares of side ``res``. A footprint P at yaw θ
centred on a cell touches the blocked square whose centre is offset by e from it exactly when
e lies in P(θ) ⊕ S, S the cell square. The kernel of cell offsets inside P(θ) ⊕ S therefore
dilates the blocked raster into the C-obstacle of every blocked cell at once: the same cells
that the polygon route (:func:`dlmkit.cspace.build_cspace`) finds by scan-converting one
Minkowski sum per rectangle, in one OpenCV call per yaw. Outside the raster counts as blocked,
which is the map's boundary; the wall band follows from the footprint's extent at each yaw.

The route applies when the grid's cells are the raster's cells or an integer subdivision of
them (the fast-marching planner's finer grid); other grids take the polygon route.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np

from .grid import Grid
from .maps import Footprint, Map, convex_hull, rotate

__all__ = [
    "blocked_on",
    "clearance",
    "clearances",
    "footprint_kernel",
    "obstacle_groups",
    "raster_cspace",
]

_TOL = 1e-9  # in cells: points this close outside a shape count as inside, as in the scan


def blocked_on(m: Map, grid: Grid) -> np.ndarray | None:
    """The map's blocked cells on ``grid`` when its cells are the raster's (or each raster cell
    split into k × k), else None.

    Examples
    --------
    >>> from dlmkit.maps import Occupancy, map_from_dict
    >>> m = map_from_dict({"resolution": 1.0, "boundary": {"rect": [0, 0, 4, 4]},
    ...                    "goal": [2, 2], "object": {"radius": 0.3}})
    >>> blocked = np.zeros((4, 4), bool); blocked[0, 0] = True
    >>> m = m.replace(occupancy=Occupancy(blocked, (0.0, 0.0), 1.0))
    >>> blocked_on(m, Grid((0.0, 0.0), 0.5, (8, 8)))[:2, :3].astype(int)
    array([[1, 1, 0],
           [1, 1, 0]])
    >>> blocked_on(m, Grid((0.0, 0.0), 0.4, (10, 10))) is None
    True
    """
    occ = m.occupancy
    if occ is None or len(m.boundary) != 4:
        return None
    x0, x1, y0, y1 = grid.extent
    if max(abs(a - b) for a, b in zip(m.bounds, (x0, y0, x1, y1), strict=True)) > 1e-6:
        return None  # the boundary is not the raster's outline
    k = round(occ.resolution / grid.resolution)
    h, w = occ.blocked.shape
    tol = 1e-9 * occ.resolution
    if (
        k < 1
        or abs(k * grid.resolution - occ.resolution) > tol
        or grid.shape != (h * k, w * k)
        or max(abs(a - b) for a, b in zip(grid.origin, occ.origin, strict=True)) > tol
    ):
        return None
    return occ.blocked.repeat(k, axis=0).repeat(k, axis=1) if k > 1 else occ.blocked


def clearance(blocked: np.ndarray, resolution: float) -> np.ndarray:
    """Distance in metres from each cell centre to the nearest blocked cell (0 on blocked cells),
    measured to the blocked cell's edge rather than its centre."""
    free = (~blocked).astype(np.uint8)
    d = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return np.maximum(d - 0.5, 0.0) * resolution


def _offsets(half: int, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """World offsets (x, y) of the cells of a (2 half + 1)² kernel from its centre."""
    steps = np.arange(-half, half + 1) * resolution
    return np.meshgrid(steps, -steps)


def footprint_kernel(footprint: Footprint, yaw: float, resolution: float) -> np.ndarray:
    """Cells whose square the footprint at ``yaw``, centred on the kernel's middle cell,
    touches (closed sets, as the polygon route counts them).

    Returns
    -------
    ndarray of shape (2 n + 1, 2 n + 1), uint8
        Row 0 is the top (largest y), as in the grid.

    Examples
    --------
    >>> footprint_kernel(Footprint.rect((0.2, 0.1)), 0.0, 0.1)
    array([[0, 0, 0, 0, 0],
           [0, 1, 1, 1, 0],
           [0, 1, 1, 1, 0],
           [0, 1, 1, 1, 0],
           [0, 0, 0, 0, 0]], dtype=uint8)
    """
    half = math.ceil(footprint.radius / resolution + 0.75)  # a cell corner is 0.71 cells out
    x, y = _offsets(half, resolution)
    h = resolution / 2
    tol = _TOL * resolution
    if footprint.is_disc:
        dx = np.maximum(np.abs(x) - h, 0.0)
        dy = np.maximum(np.abs(y) - h, 0.0)
        return (np.hypot(dx, dy) <= footprint.radius + tol).astype(np.uint8)
    square = np.array([[h, h], [-h, h], [-h, -h], [h, -h]])
    inside = np.zeros(x.shape, bool)
    for part in footprint.parts:
        sums = (rotate(part, yaw)[:, None, :] + square[None, :, :]).reshape(-1, 2)
        inside |= _in_convex(convex_hull(sums), x, y, tol)
    return inside.astype(np.uint8)


def _in_convex(hull: np.ndarray, x: np.ndarray, y: np.ndarray, tol: float) -> np.ndarray:
    """Points (x, y) inside or within ``tol`` of a counter-clockwise convex polygon."""
    inside = np.ones(x.shape, bool)
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        d = b - a
        length = math.hypot(d[0], d[1])
        if length == 0:
            continue
        inside &= (d[0] * (y - a[1]) - d[1] * (x - a[0])) / length >= -tol
    return inside


def _dilate(blocked: np.ndarray, kernel: np.ndarray, outside: int) -> np.ndarray:
    return cv2.dilate(blocked, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=outside)


def _extent(footprint: Footprint, yaw: float) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of the footprint at ``yaw`` about its centre."""
    if footprint.is_disc:
        r = footprint.radius
        return -r, r, -r, r
    v = rotate(footprint.vertices, yaw)
    return v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max()


def _split(kernels: list[np.ndarray]) -> tuple[int, list[np.ndarray]]:
    """The disc of offsets that every kernel holds, as the squared length (in cells) of the
    nearest offset outside it, and each kernel's rim: the kernel less that disc.

    Dilation distributes over a union of kernels, and dilating by a disc is a threshold of the
    exact distance transform, so the disc's part of every yaw's dilation comes from one
    transform (:func:`_within`) and each yaw dilates by its rim alone.
    """
    n = kernels[0].shape[0] // 2
    i, j = np.mgrid[-n : n + 1, -n : n + 1]
    d2 = i * i + j * j
    # the nearest offset outside some kernel (the array's edge bounds them all)
    outside = min([(n + 1) ** 2] + [int(d2[k == 0].min()) for k in kernels if (k == 0).any()])
    return outside, [np.where(d2 < outside, 0, k).astype(np.uint8) for k in kernels]


def _within(src: np.ndarray, outside: int, border: int) -> np.ndarray:
    """Cells nearer than sqrt(outside) cells to a set cell of ``src`` (beyond the edge, every
    cell is set when ``border`` is 1)."""
    pad = math.isqrt(outside) + 1
    padded = cv2.copyMakeBorder(src, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=border)
    dist = cv2.distanceTransform(1 - padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return dist[pad:-pad, pad:-pad].astype(np.float64) ** 2 < outside - 0.5  # integer lengths


def _dilated(src: np.ndarray, core: np.ndarray, rim: np.ndarray, border: int) -> np.ndarray:
    """``src`` dilated by the disc (``core``, from :func:`_within`) and by ``rim``."""
    if not rim.any():  # (OpenCV reads an empty kernel as its default 3 x 3)
        return core
    return core | (_dilate(src, rim, border) > 0)


def raster_cspace(
    blocked: np.ndarray, grid: Grid, footprint: Footprint, yaws: np.ndarray, wall_band: float
) -> tuple[np.ndarray, np.ndarray]:
    """Free cells by yaw and the wall band, for a map whose obstacles are ``blocked`` cells and
    whose boundary is the grid's outline.

    Returns
    -------
    (free_by_yaw, near_wall) : ndarray of shape (K, H, W) and (H, W), bool
        As in :class:`dlmkit.cspace.CSpace`.
    """
    src = blocked.astype(np.uint8)
    xs, ys = grid.centers()
    x0, x1, y0, y1 = grid.extent
    tol = _TOL * grid.resolution
    outside, rims = _split([footprint_kernel(footprint, yaw, grid.resolution) for yaw in yaws])
    core = _within(src, outside, 1)
    free_by_yaw = np.empty((len(yaws), *grid.shape), bool)
    away = np.zeros(grid.shape, bool)
    for k, yaw in enumerate(yaws):
        free_by_yaw[k] = ~_dilated(src, core, rims[k], 1)
        if wall_band > 0:
            lo_x, hi_x, lo_y, hi_y = _extent(footprint, yaw)
            cols = (xs + lo_x - x0 > wall_band + tol) & (x1 - xs - hi_x > wall_band + tol)
            rows = (ys + lo_y - y0 > wall_band + tol) & (y1 - ys - hi_y > wall_band + tol)
            away |= free_by_yaw[k] & rows[:, None] & cols[None, :]
        else:
            away |= free_by_yaw[k]
    return free_by_yaw, free_by_yaw.any(axis=0) & ~away


def obstacle_groups(blocked: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Touching blocked cells (sides or corners) form one obstacle.

    Returns
    -------
    (labels, boxes) : ndarray of shape (H, W), int32, and ndarray of shape (G, 4)
        Group g + 1 in ``labels``; ``boxes[g]`` = (row0, row1, col0, col1), ends exclusive.
    """
    n, labels, stats, _ = cv2.connectedComponentsWithStats(
        blocked.astype(np.uint8), connectivity=8, ltype=cv2.CV_32S
    )
    x, y, w, h = (stats[1:, i] for i in range(4))
    return labels, np.stack([y, y + h, x, x + w], axis=1).reshape(n - 1, 4)


def _pieces(mask: np.ndarray, margin: int) -> list[tuple[slice, slice]]:
    """Sub-windows of a group's window that together hold every cell within ``margin`` of its
    cells: one per tile of side 4 ``margin`` that holds group cells (its cells' box grown by
    the margin), or the whole window when that is not smaller."""
    tile = 4 * margin
    r, c = np.nonzero(mask)
    h, w = mask.shape
    whole = [(slice(0, h), slice(0, w))]
    if h <= tile + 2 * margin and w <= tile + 2 * margin:
        return whole
    key = (r // tile) * (w // tile + 1) + c // tile
    order = np.argsort(key, kind="stable")
    r, c, key = r[order], c[order], key[order]
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    pieces = []
    for lo_r, hi_r, lo_c, hi_c in zip(
        np.minimum.reduceat(r, starts),
        np.maximum.reduceat(r, starts),
        np.minimum.reduceat(c, starts),
        np.maximum.reduceat(c, starts),
        strict=True,
    ):
        pieces.append(
            (
                slice(max(lo_r - margin, 0), min(hi_r + 1 + margin, h)),
                slice(max(lo_c - margin, 0), min(hi_c + 1 + margin, w)),
            )
        )
    area = sum((a.stop - a.start) * (b.stop - b.start) for a, b in pieces)
    return pieces if area < 0.7 * h * w else whole


def clearances(
    blocked: np.ndarray, grid: Grid, footprint: Footprint, yaws: np.ndarray, reach: float
):
    """Clearance of the footprint (its best yaw) to each obstacle group, near the group.

    The distance transform of the group's C-obstacle at each yaw, as
    :func:`dlmkit.cspace.obstacle_clearance` computes it; a large group is split into pieces
    whose distances are combined by their minimum, so work follows the group's cells rather
    than its bounding box. Groups of the same shape away from the grid's edge share one
    computation (the clearance near a group moves with it), and the work is spread over the
    cores.

    Yields
    ------
    (rows, cols, clearance) : (slice, slice, ndarray)
        A window of the grid holding every cell within ``reach`` metres of the group's
        C-obstacle, and the largest distance (m) from the footprint to the group over the yaws
        there: exact where it is below ``reach``, at least ``reach`` (possibly inf) elsewhere.
    """
    labels, boxes = obstacle_groups(blocked)
    outside, rims = _split([footprint_kernel(footprint, yaw, grid.resolution) for yaw in yaws])
    margin = math.ceil((footprint.radius + reach) / grid.resolution) + 2
    h, w = grid.shape
    windows, keys = [], []
    for g, (r0, r1, c0, c1) in enumerate(boxes.tolist()):
        rows = slice(max(r0 - margin, 0), min(r1 + margin, h))
        cols = slice(max(c0 - margin, 0), min(c1 + margin, w))
        mask = labels[rows, cols] == g + 1
        inner = rows.stop - rows.start == r1 - r0 + 2 * margin and (
            cols.stop - cols.start == c1 - c0 + 2 * margin
        )
        windows.append((rows, cols, mask))
        keys.append((mask.shape, np.packbits(mask).tobytes()) if inner else g)

    def best_clearance(task: tuple) -> np.ndarray:
        mask, pieces, rims_part = task
        src, best = mask.astype(np.uint8), np.zeros(mask.shape)
        parts = [(rs, cs, src[rs, cs], _within(src[rs, cs], outside, 0)) for rs, cs in pieces]
        for rim in rims_part:
            if len(parts) == 1:
                near = clearance(_dilated(parts[0][2], parts[0][3], rim, 0), grid.resolution)
            else:
                near = np.full(mask.shape, np.inf)
                for rs, cs, piece, core in parts:
                    part = clearance(_dilated(piece, core, rim, 0), grid.resolution)
                    np.minimum(near[rs, cs], part, out=near[rs, cs])
            np.maximum(best, near, out=best)
        return best

    first = {key: windows[g][2] for g, key in reversed(list(enumerate(keys)))}
    threads = min(os.cpu_count() or 1, 8)
    tasks = []
    for key, mask in first.items():
        pieces = _pieces(mask, margin)
        area = sum((a.stop - a.start) * (b.stop - b.start) for a, b in pieces)
        split = threads if area * 8 >= h * w else 1  # a large group shares its yaws out
        tasks += [(key, (mask, pieces, rims[part::split])) for part in range(split)]
    done: dict = {}
    with ThreadPoolExecutor(threads) as pool:
        results = pool.map(best_clearance, [task for _, task in tasks])
        for (key, _), best in zip(tasks, results, strict=True):
            done[key] = np.maximum(done[key], best) if key in done else best
    for (rows, cols, _), key in zip(windows, keys, strict=True):
        yield rows, cols, done[key]
