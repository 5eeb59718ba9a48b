"""Colour figures fit any map shape: panel titles, colour bars and the figure title never
overlap, nothing falls outside the figure, and the image keeps a usable shape."""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib.pyplot as plt
import pytest

from dlmkit import build_dlm, load_map, map_from_dict
from dlmkit.export import figure
from dlmkit.maps import WAREHOUSE

DEPOT = Path(__file__).resolve().parents[1] / "examples" / "maps" / "nav2" / "depot.yaml"


def _box_map(name: str, width: float, height: float):
    return map_from_dict(
        {
            "name": name,
            "resolution": 0.1,
            "boundary": {"rect": [0, 0, width, height]},
            "obstacles": [{"rect": {"center": [width / 2, height / 2], "size": [1.5, 0.5]}}],
            "goal": [1.5, 1.5],
            "object": {"rect": {"size": [1.2, 0.8]}},
        }
    )


MAPS = {
    "depot": lambda: load_map(DEPOT, goal=(5.0, 7.5)),  # 30 m x 15 m
    "warehouse": lambda: load_map(WAREHOUSE),  # 6 m x 7.5 m
    "tall": lambda: _box_map("tall", 4.0, 14.0),
    "30 x 50": lambda: _box_map("big", 30.0, 50.0),
    "strip": lambda: _box_map("strip", 40.0, 5.0),
}


def _problems(fig) -> list[str]:
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [("figure title", fig._suptitle.get_window_extent(renderer))]
    boxes += [
        (f"axes {k}", ax.get_tightbbox(renderer)) for k, ax in enumerate(fig.axes) if ax.axison
    ]
    edge = fig.bbox
    found = [
        f"{a} overlaps {b}" for (a, x), (b, y) in itertools.combinations(boxes, 2) if x.overlaps(y)
    ]
    found += [
        f"{name} outside the figure"
        for name, b in boxes
        if b.x0 < edge.x0 - 1 or b.y0 < edge.y0 - 1 or b.x1 > edge.x1 + 1 or b.y1 > edge.y1 + 1
    ]
    return found


@pytest.fixture(scope="module")
def dlms():
    return {name: build_dlm(make()) for name, make in MAPS.items()}


@pytest.mark.parametrize("name", sorted(MAPS))
@pytest.mark.parametrize("layers", [("total",), ("ddlm", "bdlm", "total")])
def test_figure_layout_has_no_overlaps(dlms, name, layers):
    fig = figure(dlms[name], layers)
    try:
        assert _problems(fig) == []
        w, h = fig.get_size_inches()
        assert w <= 16.5 and h <= 13.5
        assert 0.4 <= w / h <= 3.5, (w, h)  # no 2836 x 550 strips
    finally:
        plt.close(fig)


def test_raster_maps_draw_their_cells_not_their_rectangles(dlms):
    fig = figure(dlms["depot"])
    try:
        ax = fig.axes[0]
        assert len(ax.patches) == 0 and len(ax.images) == 2  # the layer and the blocked cells
    finally:
        plt.close(fig)
