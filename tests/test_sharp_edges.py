"""What a newcomer met: outputs that overwrote each other, typos taken silently, run folders
reused with other settings, and tracebacks where one line was due."""

from __future__ import annotations

import pytest

from .conftest import ROOT, run_cli

HALL = ROOT / "examples" / "maps" / "hall.yaml"


dlmkit = run_cli


def one_line(r, *needles):
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for n in needles:
        assert n in r.stderr, r.stderr


def test_a_typo_in_a_map_field_is_refused(tmp_path):
    path = tmp_path / "typo.yaml"
    path.write_text(HALL.read_text().replace("obstacles:", "obstacle:"))
    one_line(dlmkit("dlm", path, "-o", tmp_path / "h.png"), "obstacle", "did you mean 'obstacles'")
    assert not (tmp_path / "h.png").exists()


@pytest.mark.parametrize(
    "flag, name, message",
    [
        ("-o", "out.txt", "must end in .png"),
        ("--color", "out.txt", "must end in .png"),
        ("--npz", "out.png", "must end in .npz"),
        ("--ros", "rosmap.png", "must end in .yaml"),
    ],
)
def test_outputs_of_the_wrong_kind_are_refused_before_the_build(tmp_path, flag, name, message):
    one_line(dlmkit("dlm", HALL, flag, tmp_path / name, "-q"), message)
    assert list(tmp_path.iterdir()) == []


def test_the_ros_image_does_not_overwrite_the_dlm_image(tmp_path):
    from dlmkit import build_dlm, load_map

    dlm = build_dlm(load_map(HALL))
    dlm.save_png(tmp_path / "w.png")
    before = (tmp_path / "w.png").read_bytes()
    dlm.save_ros(tmp_path / "w.yaml")
    assert (tmp_path / "w.png").read_bytes() == before
    assert "image: w.ros.png" in (tmp_path / "w.yaml").read_text()


@pytest.fixture(scope="module")
def tiny_table(tmp_path_factory):
    pytest.importorskip("torch")
    out = tmp_path_factory.mktemp("table")
    args = ["--presets", "NC", "--seeds", 0, "--episodes", 2, "--test-episodes", 2]
    r = dlmkit("table4", "--out", out, "--map", "room", "--no-progress", *args)
    assert r.returncode == 0, r.stderr
    return out, args


def test_table4_refuses_a_run_made_with_other_settings(tiny_table):
    out, args = tiny_table
    r = dlmkit("table4", "--out", out, "--map", HALL, "--no-progress", *args)
    one_line(r, "holds a run with other settings", "map")
    r = dlmkit(
        "table4", "--out", out, "--map", "room", "--no-progress", *args[:-4], "--episodes", 3
    )
    one_line(r, "episodes 2 (asked 3)")
    r = dlmkit("table4", "--out", out, "--map", "room", "--no-progress", "--best", *args)
    one_line(r, "--best", "no best policy without --eval-every")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--window", "-3"], "--window"),
        (["--window", "0"], "--window"),
        (["-o", "curves.txt"], "must end in .png"),
    ],
)
def test_plot_options_are_checked(tiny_table, tmp_path, args, message):
    out, _ = tiny_table
    run = next(out.glob("tuned-NC-s0"))
    one_line(dlmkit("plot", run, *args, cwd=tmp_path), message)
    assert list(tmp_path.iterdir()) == []


def test_a_stuck_episode_does_not_freeze_the_gif(tmp_path):
    import imageio.v3 as iio
    import numpy as np

    from dlmkit.envs.render import write_video

    moving = [np.full((8, 8, 3), k, np.uint8) for k in range(3)]
    stuck = moving + [moving[-1]] * 40  # the robot stopped: 40 identical frames
    write_video(stuck, tmp_path / "s.gif", fps=5)
    meta = iio.immeta(tmp_path / "s.gif", index=2)
    assert len(iio.imread(tmp_path / "s.gif", index=None)) == 3
    assert meta["duration"] == 200  # the normal 1 / fps, not 41 frames' worth


def test_render_reports_the_frames_it_wrote(tmp_path):
    pytest.importorskip("pymunk")
    out = tmp_path / "e.gif"
    r = dlmkit("render", HALL, "--policy", "push", "--max-steps", 30, "-o", out)
    assert r.returncode == 0, r.stderr
    import imageio.v3 as iio

    n = len(iio.imread(out, index=None))
    assert f"({n} frames," in r.stderr


@pytest.mark.parametrize("args", [["--resolution", "0"], ["--object-size", "9", "9"]])
def test_dlm_errors_name_the_map_file(tmp_path, args):
    one_line(dlmkit("dlm", HALL, *args, "-o", tmp_path / "x.png", "-q"), f"{HALL}: ")
