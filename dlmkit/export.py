"""Writing a :class:`~dlmkit.dlm.DifficultyMap` out: arrays, grayscale and colour images, and a
ROS map_server map. Every file is written atomically."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .io import atomic_path, atomic_paths

if TYPE_CHECKING:
    from .dlm import DifficultyMap

__all__ = ["save_npz", "save_png", "save_color", "save_ros", "grayscale", "NPZ_KEYS"]

#: Keys of the .npz file, in order.
NPZ_KEYS = ("distance", "ddlm", "bdlm", "total", "valid", "origin", "resolution")


def save_npz(dlm: DifficultyMap, path: str | os.PathLike) -> None:
    arrays = {
        "distance": dlm.distance,
        "ddlm": dlm.ddlm,
        "bdlm": dlm.bdlm,
        "total": dlm.total,
        "valid": dlm.valid,
        "origin": np.asarray(dlm.origin, float),
        "resolution": np.float64(dlm.resolution),
    }
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **arrays)


def grayscale(layer: np.ndarray) -> np.ndarray:
    """The paper's image of a layer: 255 (1 - difficulty) as uint8, NaN (invalid) as 0.

    Examples
    --------
    >>> grayscale(np.array([[0.0, 1.0, np.nan, 0.5]])).tolist()
    [[255, 0, 0, 128]]
    """
    img = np.zeros(layer.shape, np.uint8)
    ok = np.isfinite(layer)
    img[ok] = np.rint(255.0 * (1.0 - np.clip(layer[ok], 0.0, 1.0))).astype(np.uint8)
    return img


def _write_image(path: Path, img: np.ndarray) -> None:
    import cv2

    ext = path.suffix.lower() or ".png"
    ok, buf = cv2.imencode(ext, img)
    if not ok:
        from .errors import ConfigError

        raise ConfigError(f"output: cannot write image format {ext!r} ({path}); use .png")
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.tobytes())


def save_png(dlm: DifficultyMap, path: str | os.PathLike, layer: str = "total") -> None:
    _write_image(Path(path), grayscale(dlm.layer(layer)))


_TITLES = {
    "total": "total DLM",
    "ddlm": "distance DLM (DDLM)",
    "bdlm": "boundary DLM (BDLM)",
    "odlm": "obstacle DLM (ODLM, raw)",
    "wdlm": "wall DLM (WDLM, raw)",
}


def _draw_map(ax, dlm: DifficultyMap) -> None:
    m = dlm.map
    b = np.vstack([m.boundary, m.boundary[:1]])
    ax.plot(b[:, 0], b[:, 1], color="black", lw=1.5)
    for o in m.obstacles:
        if o.is_circle:
            t = np.linspace(0, 2 * math.pi, 65)
            xy = np.c_[o.center[0] + o.radius * np.cos(t), o.center[1] + o.radius * np.sin(t)]
        else:
            xy = np.vstack([o.vertices, o.vertices[:1]])
        ax.fill(xy[:, 0], xy[:, 1], facecolor="0.35", edgecolor="black", lw=1.0)
    ax.plot(
        *m.goal,
        marker="*",
        color="red",
        markersize=14,
        markeredgecolor="white",
        linestyle="none",
        label="goal",
    )


def figure(dlm: DifficultyMap, layers: tuple[str, ...] = ("total",), cmap: str = "viridis"):
    """A matplotlib figure of some layers, side by side (Agg backend, no screen needed)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = len(layers)
    (x0, x1, y0, y1) = dlm.grid.extent
    width = 4.2 * n * max((x1 - x0) / (y1 - y0), 0.5)
    fig, axes = plt.subplots(1, n, figsize=(width + 1.0, 5.0), squeeze=False, layout="constrained")
    colours = matplotlib.colormaps[cmap].with_extremes(bad="0.88")
    for ax, name in zip(axes[0], layers, strict=True):
        data = np.ma.masked_invalid(dlm.layer(name))
        im = ax.imshow(
            data,
            extent=dlm.grid.extent,
            origin="upper",
            cmap=colours,
            vmin=0.0,
            vmax=1.0 if name in ("total", "ddlm", "bdlm") else None,
            interpolation="nearest",
        )
        _draw_map(ax, dlm)
        ax.set_title(_TITLES.get(name, name))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        fig.colorbar(im, ax=ax, shrink=0.8, label="difficulty (0 easy, 1 hard)")
    o = dlm.options
    fig.suptitle(
        f"{dlm.map.name}: planner {o.planner}, {dlm.resolution:g} m cells, "
        f"footprint {o.footprint}; grey = not a valid start"
    )
    return fig


def save_color(
    dlm: DifficultyMap,
    path: str | os.PathLike,
    layers: tuple[str, ...] = ("total",),
    cmap: str = "viridis",
) -> None:
    import matplotlib.pyplot as plt

    fig = figure(dlm, layers, cmap)
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)


def ros_image_path(path: str | os.PathLike) -> Path:
    """The image that :func:`save_ros` writes beside ``NAME.yaml``: ``NAME.ros.png``, a name
    that :func:`save_png` of ``NAME.png`` does not overwrite (nor the reverse)."""
    path = Path(path)
    return path.with_name(f"{path.stem}.ros.png")


def save_ros(dlm: DifficultyMap, path: str | os.PathLike, layer: str = "total") -> None:
    """Write ``NAME.yaml`` + ``NAME.ros.png`` for ROS map_server.

    The image is gray + alpha in ``scale`` mode with thresholds 0 and 1, so map_server reads
    each valid cell as occupancy = round(100 difficulty) and invalid (transparent) cells as
    unknown (-1).
    """
    import yaml
    from PIL import Image

    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        from .errors import ConfigError

        raise ConfigError(f"--ros: {str(path)!r} must end in .yaml (the map_server YAML)")
    image_path = ros_image_path(path)
    gray = grayscale(dlm.layer(layer))
    alpha = np.where(np.isfinite(dlm.layer(layer)), 255, 0).astype(np.uint8)
    meta = {
        "image": image_path.name,
        "mode": "scale",
        "resolution": float(dlm.resolution),
        "origin": [float(dlm.origin[0]), float(dlm.origin[1]), 0.0],
        "negate": 0,
        "occupied_thresh": 1.0,
        "free_thresh": 0.0,
    }
    with atomic_paths(image_path, path) as (tmp_img, tmp_yaml):
        Image.fromarray(np.dstack([gray, alpha]), mode="LA").save(tmp_img, format="PNG")
        tmp_yaml.write_text(yaml.safe_dump(meta, sort_keys=False))
