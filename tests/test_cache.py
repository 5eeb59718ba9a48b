"""The DLM cache: hits and misses, keys, a damaged file, two builders at once, bounded memory."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from dlmkit.cache import DlmCache, cache_dir
from dlmkit.dlm import build_dlm
from dlmkit.errors import ConfigError
from dlmkit.maps import map_from_dict

from .conftest import ROOT, run_cli

ARRAYS = ("distance", "ddlm", "odlm", "wdlm", "bdlm", "total", "valid")


def room(goal=(3.0, 1.5), name="room", obstacles=()) -> object:
    return map_from_dict(
        {
            "name": name,
            "resolution": 0.1,
            "boundary": {"rect": [0, 0, 4, 3]},
            "obstacles": list(obstacles),
            "goal": list(goal),
            "object": {"rect": {"size": [0.6, 0.4]}},
        }
    )


def same_dlm(a, b) -> bool:
    return (
        all(np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True) for k in ARRAYS)
        and np.array_equal(a.cspace.free_by_yaw, b.cspace.free_by_yaw)
        and np.array_equal(a.cspace.near_wall, b.cspace.near_wall)
        and a.grid == b.grid
        and a.options == b.options
    )


def test_miss_then_hit_in_memory_then_on_disk(tmp_path):
    m = room()
    cache = DlmCache(tmp_path)
    first = cache.get(m, wall_band=0.1)
    assert (cache.info().misses, cache.info().hits) == (1, 0)
    assert cache.get(m, wall_band=0.1) is first and cache.info().hits == 1
    assert same_dlm(first, build_dlm(m, wall_band=0.1))  # the cache gives what a build gives
    other = DlmCache(tmp_path)  # another process, say: the file is read, nothing is built
    from_disk = other.get(m, wall_band=0.1)
    assert (other.info().misses, other.info().hits) == (0, 1)
    assert same_dlm(from_disk, first) and from_disk.map is m
    assert other.info().disk_entries == 1


def test_keys_follow_content_options_and_code_not_names(monkeypatch):
    cache = DlmCache(False)
    m = room()
    key = cache.key(m)
    assert cache.key(room(name="renamed")) == key
    assert cache.key(m, wall_band=0.05) == key  # the default, written out
    assert cache.key(m, orientations=16, resolution=0.1) == key
    assert cache.key(m, wall_band=0.1) != key
    assert cache.key(m, planner="grid") != key
    assert cache.key(room(goal=(3.0, 1.4))) != key
    assert cache.key(room(obstacles=[{"circle": {"center": [1, 1], "radius": 0.2}}])) != key
    assert cache.key(m.replace(resolution=0.05)) != key
    with pytest.raises(ConfigError, match="unknown option"):
        cache.key(m, wall=0.1)
    import dlmkit.cache

    monkeypatch.setattr(dlmkit.cache, "_code_digest", lambda: "another dlmkit")
    assert cache.key(m) != key  # an upgraded DLM code never reads an older build


def test_a_renamed_map_gets_its_own_map_back(tmp_path):
    cache = DlmCache(tmp_path)
    cache.get(room())
    renamed = room(name="renamed")
    assert cache.get(renamed).map is renamed and cache.info().misses == 1


@pytest.mark.parametrize("damage", ["truncate", "garbage", "foreign"])
def test_a_damaged_file_is_rebuilt(tmp_path, damage):
    m, other = room(), room(goal=(1.0, 1.5))
    DlmCache(tmp_path).get(m)
    path = DlmCache(tmp_path).path(DlmCache(tmp_path).key(m))
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(data[:100] + bytes(len(data) - 100))
    else:  # another entry's (complete) file in this entry's place
        c = DlmCache(tmp_path)
        c.get(other)
        path.write_bytes(c.path(c.key(other)).read_bytes())
    cache = DlmCache(tmp_path)
    dlm = cache.get(m)
    assert cache.info().misses == 1 and same_dlm(dlm, build_dlm(m))
    again = DlmCache(tmp_path)
    assert same_dlm(again.get(m), dlm) and again.info().misses == 0  # a good file again


def test_two_processes_building_one_entry_leave_one_good_file(tmp_path):
    code = (
        "import sys; sys.path.insert(0, sys.argv[1])\n"
        "from tests.test_cache import room\nfrom dlmkit.cache import DlmCache\n"
        "c = DlmCache(sys.argv[2]); c.get(room()); print(c.info().misses)\n"
    )
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, str(ROOT), str(tmp_path)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    files = sorted(p.name for p in (tmp_path / "dlm").rglob("*") if p.is_file())
    assert len(files) == 1 and not files[0].startswith(".")  # no temporary file left
    cache = DlmCache(tmp_path)
    assert same_dlm(cache.get(room()), build_dlm(room())) and cache.info().misses == 0


def test_memory_is_bounded_by_count_and_bytes(tmp_path):
    maps = [room(goal=(1.0 + 0.5 * k, 1.5)) for k in range(4)]
    by_count = DlmCache(False, max_entries=2)
    for m in maps:
        by_count.get(m)
    assert by_count.info().memory_entries == 2
    by_count.get(maps[0])  # evicted: built again
    assert by_count.info().misses == 5
    by_bytes = DlmCache(tmp_path, max_bytes=1)
    for m in maps:
        by_bytes.get(m)
    info = by_bytes.info()
    assert info.memory_entries == 1 and info.disk_entries == 4  # the newest is kept, at least
    assert by_bytes.get(maps[0]) is not None and by_bytes.info().misses == 4  # from disk


def test_prefetch_builds_ahead_and_get_waits_for_it(tmp_path):
    maps = [room(goal=(1.0 + 0.5 * k, 1.5)) for k in range(3)]
    with DlmCache(tmp_path) as cache:
        futures = cache.prefetch(maps)
        dlm = cache.get(maps[2])  # under way or done: not built twice
        assert [f.result(timeout=120) for f in futures] == [cache.key(m) for m in maps]
        assert cache.info().misses == 3 and same_dlm(dlm, build_dlm(maps[2]))
        for m in maps:
            cache.get(m)
        assert cache.info().misses == 3


def test_path_field_is_kept_with_its_dlm():
    cache = DlmCache(False)
    m = room()
    field = cache.field(m)
    assert cache.field(m) is field
    assert abs(field.length(1.0, 1.5) - 2.0) < 0.05  # an empty room: the straight line


def test_cache_folder_and_the_command(tmp_path, monkeypatch):
    monkeypatch.setenv("DLMKIT_CACHE", str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c"
    DlmCache().get(room())
    r = run_cli("cache", "--info")
    assert r.returncode == 0 and f"{tmp_path / 'c'}: 1 DLMs" in r.stdout
    r = run_cli("cache", "--clear")
    assert r.returncode == 0 and "deleted 1 files" in r.stdout
    assert DlmCache().info().disk_entries == 0


def test_build_fills_the_cache_that_a_many_maps_run_reads(tmp_path, monkeypatch):
    from dlmkit.env_config import EnvConfig
    from dlmkit.many_maps import ManyMaps, resolve_maps

    monkeypatch.setenv("DLMKIT_CACHE", str(tmp_path / "c"))
    room_file = tmp_path / "room.yaml"
    room_file.write_text(
        "version: 1\nname: room\nresolution: 0.05\nboundary: {rect: {center: [2, 1.5], "
        "size: [4, 3]}}\ngoal: [3.2, 1.5]\n"
    )
    specs = ["rooms:2@5", str(room_file)]
    r = run_cli("cache", "--build", *specs, "--jobs", "2")
    assert r.returncode == 0, r.stderr
    assert "3 maps ready, 3 DLMs built" in r.stdout and "on 2 processes" in r.stdout
    # a run on the same maps (the tuned wall band) finds every DLM on disk and builds none
    run = ManyMaps(resolve_maps(specs), EnvConfig(wall_band=0.3), ahead=0, cache=DlmCache())
    for i in range(3):
        m = run.map(i)
        built = build_dlm(m, wall_band=0.3).total
        assert np.array_equal(run.dlm_of(m).total, built, equal_nan=True)
    assert DlmCache().info().disk_entries == 3
    again = run_cli("cache", "--build", *specs, "--jobs", "1")
    assert again.returncode == 0 and "3 maps ready, 0 DLMs built" in again.stdout
    bad = run_cli("cache", "--build", "boxes:2@1")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert "boxes" in bad.stderr and "Traceback" not in bad.stderr
