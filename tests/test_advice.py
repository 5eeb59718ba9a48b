"""A run directory's errors: the library names its own parameters (``resume=``, the run
directory, ``eval_every``), never a flag; the command line says which flag to pass."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")

from dlmkit.cli import main  # noqa: E402
from dlmkit.errors import CheckpointError, ConfigError  # noqa: E402
from dlmkit.rl.checkpoint import policy_file, prepare_run_dir, read_checkpoint  # noqa: E402
from dlmkit.rl.settings import setting  # noqa: E402


@pytest.fixture
def run_dir(tmp_path):
    """A folder that holds a run's config.json (all a resume reads before it trains)."""
    run = tmp_path / "run"
    run.mkdir()
    setting("tuned", map="room", episodes=2).save(run / "config.json")
    return run


def test_the_library_names_its_parameters_not_flags(tmp_path, run_dir):
    cfg = setting("tuned", map="room", episodes=2)
    cases = [
        (lambda: prepare_run_dir(None, tmp_path / "none", True, None, {}), "(resume=False)"),
        (lambda: read_checkpoint(tmp_path / "none.pt"), "(resume=False)"),
        (lambda: prepare_run_dir(cfg, run_dir, False, None, {}), "(resume=True)"),
        (lambda: prepare_run_dir(None, run_dir, True, None, {"seed": 1}), "cannot change seed"),
        (lambda: policy_file(run_dir, "best"), "train with eval_every > 0"),
    ]
    for call, says in cases:
        with pytest.raises((CheckpointError, ConfigError)) as e:
            call()
        assert says in str(e.value) and "--" not in str(e.value), str(e.value)
    (tmp_path / "file").write_text("")
    with pytest.raises(ConfigError, match=r"file/run: cannot create the run directory") as e:
        prepare_run_dir(cfg, tmp_path / "file" / "run", False, None, {})
    assert "--" not in str(e.value)


def _error(capsys, *argv) -> str:
    """The one error line of a command that fails (a new run prints its settings first)."""
    assert main(list(map(str, argv))) == 2
    lines = capsys.readouterr().err.splitlines()
    assert [line for line in lines if "error" in line] == lines[-1:], lines
    return lines[-1]


def test_the_command_line_says_which_flag_to_pass(tmp_path, run_dir, capsys):
    err = _error(capsys, "train", "--resume", tmp_path / "none")
    assert err == (
        f"dlmkit train: error: {tmp_path / 'none'}: not a run directory (no config.json); "
        "start it with --out instead of --resume"
    )
    err = _error(capsys, "train", "--map", "room", "--episodes", 2, "--out", run_dir)
    assert err.endswith(
        f"{run_dir}: already holds a run; use --resume to continue it or choose another --out"
    )
    err = _error(capsys, "train", "--resume", run_dir, "--seed", 1)
    assert err.endswith(
        f"{run_dir}: a resumed run cannot change seed (only episodes, env_steps, progress, "
        "tensorboard); start a new run with --out instead"
    )
    err = _error(capsys, "eval", run_dir, "--best", "--episodes", 1)
    assert err.endswith("no best policy; train with --eval-every N to keep one")
