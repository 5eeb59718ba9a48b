"""Every python block of README.md and docs/*.md runs as written, the blocks of one file in
order in one namespace, from a scratch folder that sees the repository's examples/."""

from __future__ import annotations

import re

import pytest

from .conftest import ROOT

FILES = ["README.md"] + sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md"))


def blocks(name: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", (ROOT / name).read_text(), flags=re.S)


@pytest.mark.parametrize("name", [f for f in FILES if blocks(f)])
def test_python_blocks_run(name, tmp_path, monkeypatch):
    if any("dlmkit.rl" in b for b in blocks(name)):
        pytest.importorskip("torch")
    if any("gym" in b for b in blocks(name)):
        pytest.importorskip("gymnasium")
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "docs"}
    for k, block in enumerate(blocks(name)):
        exec(compile(block, f"{name} (python block {k + 1})", "exec"), namespace)


LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")


@pytest.mark.parametrize("name", FILES)
def test_links_reach_their_files_and_name_them(name):
    """A relative link points at a file of the repository, and a link labelled with a file
    name (``[train.md](...)``) points at that file."""
    base = (ROOT / name).parent
    for label, target in LINK.findall((ROOT / name).read_text()):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        path = target.split("#")[0]
        assert (base / path).exists(), f"{name}: [{label}]({target}) leads nowhere"
        if re.fullmatch(r"[\w./-]+\.(md|py|yaml)", label.strip("`")):
            want = label.strip("`").rsplit("/", 1)[-1]
            assert path.rsplit("/", 1)[-1] == want, f"{name}: [{label}]({target})"


@pytest.mark.parametrize("gif", ["push.gif", "hall-push.gif"])
def test_a_gif_is_what_its_quoted_command_makes(gif, tmp_path, monkeypatch):
    """docs/img/push.gif and hall-push.gif are, byte for byte, what the commands the README
    quotes beside them make."""
    pytest.importorskip("pymunk")
    import shlex

    from dlmkit.cli import main

    readme = (ROOT / "README.md").read_text()
    quoted = re.search(rf"`(dlmkit render [^`]*-o\s+{re.escape(gif)})`", readme)
    assert quoted, f"README: the command that makes docs/img/{gif}"
    monkeypatch.chdir(ROOT)
    args = shlex.split(quoted.group(1))[1:]
    args[args.index(gif)] = str(tmp_path / gif)
    assert main([*args, "-q"]) == 0
    assert (tmp_path / gif).read_bytes() == (ROOT / "docs" / "img" / gif).read_bytes()
