"""The README's code runs as written."""

from __future__ import annotations

import re

from .conftest import ROOT


def test_readme_sampler_example_runs(monkeypatch):
    text = (ROOT / "README.md").read_text()
    section = text.split("## Use the sampler in your own RL code", 1)[1].split("\n## ", 1)[0]
    (block,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    monkeypatch.chdir(ROOT)
    namespace: dict = {"__name__": "readme"}
    exec(compile(block, "README.md", "exec"), namespace)
    curriculum = namespace["curriculum"]
    assert curriculum.done and curriculum.episode >= 1000
    assert namespace["poses"].shape == (1000, 3)
