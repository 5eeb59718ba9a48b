"""Files made to be hostile: policies and checkpoints that would run code when unpickled, image
bombs named as a ROS map's image, and YAML alias bombs. Each is refused with one short line,
exit 2, quickly, with nothing written and nothing run."""

from __future__ import annotations

import os
import struct
import time
import zlib

import pytest

from .conftest import ROOT, run_cli


def dlmkit(*args, cwd=None, timeout=60):
    start = time.perf_counter()
    r = run_cli(*args, cwd=cwd, timeout=timeout)
    return r, time.perf_counter() - start


def refused(r, seconds, *needles):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr
    assert 1 <= len(lines) <= 3 and all(len(line) < 400 for line in lines), r.stderr
    assert "Traceback" not in r.stderr
    for n in needles:
        assert n in r.stderr
    assert seconds < 30


# ----------------------------------------------------------------------------- policy files


class _Payload:
    """Unpickling this runs ``touch SENTINEL``."""

    def __init__(self, sentinel):
        self.sentinel = str(sentinel)

    def __reduce__(self):
        return (os.system, (f"touch {self.sentinel}",))


@pytest.fixture
def hostile_run(tmp_path):
    torch = pytest.importorskip("torch")
    from dlmkit.rl.settings import setting

    run = tmp_path / "run"
    run.mkdir()
    setting("tuned", map="room").save(run / "config.json")
    sentinel = tmp_path / "SENTINEL"
    evil = {"version": 1, "config": {}, "q": _Payload(sentinel), "stats": {"episode": 0}}
    for name in ("policy.pt", "best_policy.pt", "checkpoint.pt"):
        torch.save(evil, run / name)
    return run, sentinel


def test_eval_refuses_a_policy_that_runs_code(hostile_run):
    run, sentinel = hostile_run
    for extra in ([], ["--best"]):
        r, s = dlmkit("eval", run, "--episodes", 1, *extra)
        refused(r, s, "refused", "posix.system", "SECURITY.md")
    assert not sentinel.exists() and not (run / "eval.json").exists()


def test_render_refuses_a_policy_that_runs_code(hostile_run, tmp_path):
    run, sentinel = hostile_run
    for name in ("policy.pt", "best_policy.pt"):
        out = tmp_path / f"{name}.gif"
        r, s = dlmkit(
            "render", ROOT / "examples/maps/warehouse.yaml", "--policy", run / name, "-o", out
        )
        refused(r, s, "refused")
        assert not out.exists()
    assert not sentinel.exists()


def test_resume_refuses_a_checkpoint_that_runs_code(hostile_run):
    run, sentinel = hostile_run
    r, s = dlmkit("train", "--resume", run, "--no-progress")
    refused(r, s, "checkpoint.pt", "refused")
    assert not sentinel.exists() and not (run / "log.csv").exists()


def test_files_written_by_dlmkit_load_as_data(tmp_path):
    pytest.importorskip("torch")
    from dlmkit.rl.checkpoint import load_data, load_policy
    from dlmkit.rl.trainer import train

    from .test_rl import LineStarts, fake_factory, small_config

    out = tmp_path / "run"
    train(small_config(episodes=3), out, env_factory=fake_factory(), starts=LineStarts())
    for name in ("policy.pt", "checkpoint.pt"):
        assert isinstance(load_data(out / name), dict)
    chunks = list((out / "checkpoints").glob("replay-*.pt"))
    assert chunks and all(isinstance(load_data(c), dict) for c in chunks)
    config, q = load_policy(out)
    assert config.episodes == 3


# ----------------------------------------------------------------------------- maps


def _png(width: int, height: int) -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    rows = zlib.compress(b"\x00" + b"\xff" * width, 9)  # a few hundred bytes declaring it all
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", rows) + chunk(b"IEND", b"")


def _ros_yaml(tmp_path, image_name: str):
    path = tmp_path / "map.yaml"
    path.write_text(
        f"image: {image_name}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\ngoal: [1.0, 1.0]\n"
    )
    return path


@pytest.mark.parametrize(
    "name, content",
    [
        ("bomb.png", _png(20_000, 20_000)),
        ("bomb.pgm", b"P5\n# a comment\n60000 60000\n255\n" + b"\0" * 64),
    ],
)
def test_image_bombs_are_sized_before_they_are_decoded(tmp_path, name, content):
    (tmp_path / name).write_bytes(content)
    out = tmp_path / "out.png"
    r, s = dlmkit("dlm", _ros_yaml(tmp_path, name), "-o", out)
    refused(r, s, "pixels", "GiB", "crop or downsample")
    assert s < 5 and not out.exists()


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("torn.png", _png(64, 64)[:40], "cannot be decoded|not a readable"),
        ("text.pgm", b"P5\nwide tall\n255\n", "malformed PGM"),
        ("map.bmp", b"BM" + b"\0" * 64, "not a readable PNG or PGM"),
    ],
)
def test_broken_images_give_the_one_line_map_error(tmp_path, name, content, message):
    import re

    (tmp_path / name).write_bytes(content)
    r, s = dlmkit("dlm", _ros_yaml(tmp_path, name), "-o", tmp_path / "out.png")
    refused(r, s)
    assert re.search(message, r.stderr)


def test_yaml_alias_bombs_are_refused(tmp_path):
    lines = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for k in range(1, 10):
        prev, name = chr(96 + k), chr(97 + k)
        lines.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]")
    path = tmp_path / "lol.yaml"
    path.write_text("\n".join(lines) + "\n")
    assert path.stat().st_size < 700
    r, s = dlmkit("dlm", path, "-o", tmp_path / "out.png")
    refused(r, s, "anchors and aliases", "line 1")
    assert s < 5 and len(r.stderr) < 300


def test_long_values_are_cut_in_error_messages(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(
        "version: 1\nresolution: 0.05\nboundary: {rect: [0, 0, 4, 4]}\ngoal: [1, 1]\n"
        "object: {radius: 0.2}\nrobot: {radius: " + '"' + "9" * 100_000 + '"' + "}\n"
    )
    r, s = dlmkit("dlm", path, "-o", tmp_path / "out.png")
    refused(r, s, "robot")
    assert len(r.stderr) < 400


def test_table4_collect_refuses_foreign_results(tmp_path):
    pytest.importorskip("torch")
    run = tmp_path / "tuned-NC-s0"
    run.mkdir()
    (run / "eval.json").write_text('{"success_rate": "lots", "episodes": []}')
    r, s = dlmkit("table4", "--out", tmp_path, "--presets", "NC", "--seeds", 0, "--collect")
    refused(r, s, "not a dlmkit test result")


def test_the_curriculum_hubs_shared_block_is_private_to_the_user():
    pytest.importorskip("gymnasium")
    from dlmkit.envs.curriculum import _Board

    board = _Board(2, 8)
    mode = os.stat(f"/dev/shm/{board.shm.name.lstrip('/')}").st_mode & 0o777
    assert mode == 0o600


@pytest.mark.parametrize(
    "content, message",
    [
        ("a,b\n1,2\n", "not a dlmkit training log"),
        ("episode,return,success_rate\n1,x,2\n", "not a number"),
        ("\x00\x01garbage", "log.csv"),
    ],
)
def test_plot_refuses_foreign_logs(tmp_path, content, message):
    pytest.importorskip("matplotlib")
    run = tmp_path / "run"
    run.mkdir()
    (run / "log.csv").write_text(content)
    r, s = dlmkit("plot", run, "-o", tmp_path / "c.png")
    refused(r, s, message)
    assert not (tmp_path / "c.png").exists()
