"""The paper's test (§VII-B, Table 4): greedy episodes with the object started anywhere on the
map; successes / total with a 95 % Wilson interval, the mean travelled distance of the
robot and the object, and the object's SPL (:func:`dlmkit.metrics.object_spl`) with its
95 % interval."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..errors import ConfigError
from ..io import atomic_path

__all__ = [
    "wilson_interval",
    "run_episodes",
    "evaluate",
    "RandomPolicy",
    "ScriptedPolicy",
    "FieldPolicy",
    "greedy_policy",
    "result_name",
    "map_tag",
]


def wilson_interval(successes: int, total: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for the default z).

    Unlike the normal approximation it stays inside [0, 1] and is sensible at 0 or n
    successes.

    Examples
    --------
    >>> [round(v, 3) for v in wilson_interval(87, 100)]
    [0.79, 0.922]
    >>> wilson_interval(0, 0)
    (0.0, 1.0)
    """
    if total <= 0:
        return 0.0, 1.0
    p = successes / total
    denom = 1 + z * z / total
    centre = (p + z * z / (2 * total)) / denom
    half = z * math.sqrt(p * (1 - p) / total + z * z / (4 * total * total)) / denom
    lo, hi = centre - half, centre + half
    # At 0 or n successes the bound is exactly 0 or 1; rounding must not move it off.
    return (0.0 if successes == 0 else max(0.0, lo)), (1.0 if successes == total else min(1.0, hi))


def run_episodes(
    q: torch.nn.Module,
    env: Any,
    starts: Any,
    episodes: int,
    *,
    seed: int,
    band: tuple[float, float] = (0.0, 1.0),
    layer: str = "total",
    mode: str = "value",
    epsilon: float = 0.0,
) -> dict[str, Any]:
    """Greedy test episodes from starts drawn in ``band`` (default: anywhere on the map).

    Parameters
    ----------
    q : torch.nn.Module
        The Q-network; the action is its argmax.
    env : gymnasium.Env
    starts : object
        ``draw(band, layer, mode, rng)`` and ``difficulty(options)``, see
        :mod:`dlmkit.rl.starts`.
    episodes : int
    seed : int
        Seeds the start poses: the same seed gives the same test set.
    epsilon : float
        Share of random actions (0: greedy). A small one (Atari DQN tests with 0.05) shows
        whether a greedy policy fails by getting stuck in a loop.

    Returns
    -------
    dict
        successes, total, success_rate, ci_low, ci_high, mean robot_travel and
        object_travel (m, over all episodes), mean_steps, the mean object SPL (``spl``) with
        its 95 % t interval (``spl_ci``; None where the env has no path field to read the
        starts' path lengths from, or for one episode), and per episode the start poses,
        their difficulty, clearance and path length (``start_path_length``, m), the outcome
        and its ``spl``.
    """
    rng = np.random.default_rng([seed, 3])
    act_rng = np.random.default_rng([seed, 4])  # apart, so the starts do not depend on it
    records = []
    obs_dim = int(np.prod(env.observation_space.shape))
    lengths = _StartLength(env)
    for k in range(episodes):
        options = starts.draw(band, layer, mode, rng)
        o, info = env.reset(seed=seed * 1000 + k, options=options)
        shortest = lengths(info)
        steps, info, terminated, truncated = 0, {}, False, False
        while not (terminated or truncated):
            if epsilon > 0 and act_rng.random() < epsilon:
                a = int(act_rng.integers(env.action_space.n))
            else:
                with torch.inference_mode():
                    x = torch.from_numpy(np.asarray(o, np.float32).reshape(1, obs_dim))
                    a = int(q(x).argmax(1))
            o, _, terminated, truncated, info = env.step(a)
            steps += 1
        clearance = getattr(starts, "clearance", None)
        success = bool(terminated) and bool(info.get("is_success", False))
        travelled = float(info.get("object_travel", math.nan))
        records.append(
            {
                "object_pose": list(options["object_pose"]),
                "robot_pose": list(options["robot_pose"]) if "robot_pose" in options else None,
                "start_difficulty": starts.difficulty(options),
                "start_clearance": clearance(options) if clearance else None,
                "start_path_length": shortest,
                "success": success,
                "steps": steps,
                "robot_travel": float(info.get("robot_travel", math.nan)),
                "object_travel": travelled,
                "spl": _spl(success, shortest, travelled),
                **({"map": options["map"].name} if "map" in options else {}),
            }
        )
    n = len(records)
    s = sum(r["success"] for r in records)
    lo, hi = wilson_interval(s, n)
    return {
        "successes": s,
        "total": n,
        "success_rate": s / n if n else 0.0,
        "ci_low": lo,
        "ci_high": hi,
        "robot_travel": float(np.mean([r["robot_travel"] for r in records])) if n else 0.0,
        "object_travel": float(np.mean([r["object_travel"] for r in records])) if n else 0.0,
        "mean_steps": float(np.mean([r["steps"] for r in records])) if n else 0.0,
        **_mean_spl(records),
        "episodes": records,
    }


class _StartLength:
    """The path length (m) of the object's start to the goal, from a pusher env's reset
    info (``path_object_goal``) or else its DLM's path field; None for an env with neither."""

    def __init__(self, env: Any):
        self.base = env.unwrapped
        self.fields: dict[int, Any] = {}  # id(dlm) -> (dlm, its PathField)

    def __call__(self, info: Mapping[str, Any]) -> float | None:
        if "path_object_goal" in info:
            return float(info["path_object_goal"])
        dlm = getattr(self.base, "dlm", None)
        pose = info.get("object_pose")
        if dlm is None or pose is None:
            return None
        held = self.fields.get(id(dlm))
        if held is None or held[0] is not dlm:
            from ..field import PathField

            held = self.fields[id(dlm)] = (dlm, PathField.from_dlm(dlm))
        return float(held[1].length(pose[0], pose[1]))


def _spl(success: bool, shortest: float | None, travelled: float) -> float | None:
    """The episode's object SPL; None without a path length or a travelled path."""
    from ..metrics import object_spl

    if shortest is None or not math.isfinite(travelled):
        return None
    return object_spl(success, shortest, travelled)


def _mean_spl(records: list[dict]) -> dict[str, Any]:
    """``spl``, the mean object SPL of the episodes that have one, and ``spl_ci``, its 95 %
    t interval cut to [0, 1] (None for one episode)."""
    from ..metrics import mean_interval

    spl = [r["spl"] for r in records if r["spl"] is not None]
    if not spl:
        return {"spl": None, "spl_ci": None}
    mean, half = mean_interval(spl)
    ci = None if math.isnan(half) else [max(0.0, mean - half), min(1.0, mean + half)]
    return {"spl": mean, "spl_ci": ci}


#: Edges (m) of the start-clearance bins of :func:`evaluate` (object footprint to the nearest
#: wall or obstacle): a disc robot cannot get between a wall and an object that starts at it.
CLEARANCE_BINS = (0.0, 0.1, 0.2, 0.35, 0.6, math.inf)


class RandomPolicy(torch.nn.Module):
    """Uniformly random actions, as a baseline (its own seeded stream)."""

    def __init__(self, n_actions: int, seed: int = 0):
        super().__init__()
        self.n_actions = n_actions
        self.generator = torch.Generator().manual_seed(seed)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.rand(len(x), self.n_actions, generator=self.generator)


class ScriptedPolicy(torch.nn.Module):
    """The scripted pusher of :func:`dlmkit.envs.pushers.push_policy` as a Q-network stand-in:
    it reads the poses from the env and drives behind the object, then through it toward the
    goal, knowing no obstacles. A reference for what the physics allows without learning."""

    def __init__(self, env: Any):
        super().__init__()
        self.n_actions = int(env.action_space.n)
        self._act = self._pusher(env)

    @staticmethod
    def _pusher(env: Any):
        from ..envs.pushers import push_policy

        return push_policy(env)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = torch.zeros(len(x), self.n_actions)
        out[0, self._act(x[0].numpy())] = 1.0
        return out


class FieldPolicy(ScriptedPolicy):
    """The field-following pusher of :func:`dlmkit.envs.pushers.field_policy` as a Q-network
    stand-in: as :class:`ScriptedPolicy`, but it pushes toward a point 1 m ahead along the
    object's shortest path round the obstacles (the DLM's path field). A second reference
    that needs no learning, one that knows the map."""

    @staticmethod
    def _pusher(env: Any):
        from ..envs.pushers import field_policy

        return field_policy(env)


#: The policies of :func:`evaluate` that need no learning, by name.
BASELINES = {"random": RandomPolicy, "scripted": ScriptedPolicy, "field": FieldPolicy}


def evaluate(
    run: str | Path,
    episodes: int = 200,
    seed: int = 12345,
    *,
    band: tuple[float, float] = (0.0, 1.0),
    write: bool = True,
    random_policy: bool = False,
    epsilon: float = 0.0,
    policy: str = "final",
    scripted_policy: bool = False,
    field_policy: bool = False,
    map_changes: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Test the policy of a run directory (the paper's test) and write ``eval.json`` there.

    Parameters
    ----------
    run : path
        A run directory of :func:`dlmkit.rl.trainer.train`.
    episodes : int
        Test episodes (paper: 200).
    seed : int
        Seeds the test starts; runs tested with one seed face the same starts.
    band : (float, float)
        Band of the total DLM the object starts in; (0, 1) is anywhere (the paper's test).
    write : bool
        Write ``<run>/eval.json`` (``eval-<band>.json`` for another band; ``random-`` in
        front for the random policy).
    random_policy : bool
        Test a uniformly random policy with the run's env settings instead (a baseline).
    scripted_policy : bool
        Test the :class:`ScriptedPolicy` pusher instead (a reference that needs no learning).
    field_policy : bool
        Test the :class:`FieldPolicy` pusher instead (a reference that knows the map's path
        field and needs no learning).
    epsilon : float
        Share of random actions in the test (0: greedy, the default).
    policy : {"final", "best"}
        The run's final policy, or the best one of its tests during training
        (``best_policy.pt``, with ``eval_every``).
    map_changes : mapping, optional
        Test on another map than the run's, or with another goal, object or robot: config
        fields (``map``, ``goal``, ``object_size``, ``object_radius``, ``robot_radius``). The
        result is then written to ``eval-on-<map name>.json`` (with a hash of the goal, object
        and robot when those change).

    Returns
    -------
    dict
        The numbers of :func:`run_episodes`, plus the run's curriculum, setting, seed,
        training episodes and wall time, the map tested (``test_map``,
        :func:`dlmkit.rl.on_map.map_record`: its name and file, whether the run trained on
        it), success per band of the total DLM (``per_band``) and per start clearance
        (``per_clearance``, :data:`CLEARANCE_BINS`); the per-episode list (``episodes``)
        comes last, for tallies by start pose.

    Raises
    ------
    CheckpointError
        If the directory holds no policy, or its network does not fit the env on the test
        map (:func:`dlmkit.rl.on_map.check_fits`).
    ConfigError
        For more than one of the baselines.
    """
    from .checkpoint import load_policy, policy_file
    from .dqn import set_threads
    from .on_map import check_fits, map_record
    from .starts import task_of

    flags = (random_policy, scripted_policy, field_policy)
    asked = [k for k, on in zip(BASELINES, flags, strict=True) if on]
    if len(asked) > 1:
        raise ConfigError(f"baselines {', '.join(asked)}: test one at a time")
    which = asked[0] if asked else policy
    run = Path(run)
    trained, q = load_policy(run, policy)
    config = trained
    if map_changes:
        more = {"maps": None} if map_changes.get("map") is not None else {}  # one test map
        config = config.replace(**map_changes, **more)
    set_threads(config.threads)
    task = task_of(config)
    env = task.env_factory(config, 0)
    if which == "random":
        q = RandomPolicy(q.net[-1].out_features, seed)
    elif asked:
        q = BASELINES[which](env)
    else:
        check_fits(q, env, policy_file(run, policy))
    res = run_episodes(q, env, task, episodes, seed=seed, band=band, epsilon=epsilon)
    records = res.pop("episodes")
    given = dict(map_changes or {})
    one_map = None if config.maps else task.map
    test_map = map_record(trained, one_map, given)
    test_map.update({k: getattr(config, k) for k in given})
    out = {
        **_run_fields(run, config, which, seed, band, epsilon),
        **res,
        "test_map": test_map,
        "per_band": _per_band(records, config.band_bins),
        "per_clearance": _per_clearance(records),
        "episodes": records,
    }
    if write:
        on = map_tag(task.map.name, given) if given else ""
        with atomic_path(run / result_name(band, epsilon, which, on)) as tmp:
            tmp.write_text(json.dumps(out, indent=2) + "\n")
    return out


def _run_fields(run: Path, config: Any, which: str, seed: int, band, epsilon: float) -> dict:
    """The head of a test result: the run, its training, and the test asked for."""
    summary_path = run / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    return {
        "run": str(run),
        "policy": which,
        "curriculum": config.curriculum,
        "setting": config.setting,
        "seed": config.seed,
        "test_seed": seed,
        "band": list(band),
        "epsilon": epsilon,
        "train_episodes": summary.get("episodes"),
        "train_env_steps": summary.get("env_steps"),
        "train_wall_time": summary.get("wall_time"),
    }


def _per_band(records: list[dict], bins: int) -> list[dict[str, Any]]:
    """Successes and totals of the test starts in each of ``bins`` bins of the total DLM."""
    out = []
    for k in range(bins):
        inside = [
            r["success"] for r in records if min(int(r["start_difficulty"] * bins), bins - 1) == k
        ]
        out.append(
            {
                "band": [k / bins, (k + 1) / bins],
                "successes": int(sum(inside)),
                "total": len(inside),
            }
        )
    return out


def _per_clearance(records: list[dict]) -> list[dict[str, Any]]:
    """Successes and totals by the start footprint's clearance (:data:`CLEARANCE_BINS`)."""
    out = []
    for lo, hi in itertools.pairwise(CLEARANCE_BINS):
        inside = [
            r["success"]
            for r in records
            if r["start_clearance"] is not None and lo <= r["start_clearance"] < hi
        ]
        out.append(
            {
                "clearance": [lo, hi if math.isfinite(hi) else None],
                "successes": int(sum(inside)),
                "total": len(inside),
            }
        )
    return out


def result_name(band: tuple[float, float], epsilon: float, which: str, on: str = "") -> str:
    """The file name of a test result: ``eval.json`` for the paper's test of the final policy;
    prefixes and suffixes say what else was tested (``best-``, ``random-``, ``scripted-``,
    ``field-``, ``eps0.3-``; ``-on-MAP``, a band).

    Examples
    --------
    >>> result_name((0.0, 1.0), 0.0, "final"), result_name((0.0, 0.5), 0.3, "field", "hall")
    ('eval.json', 'eps0.3-field-eval-on-hall-0-0.5.json')
    """
    stem = f"eval-on-{on}" if on else "eval"
    name = f"{stem}.json" if tuple(band) == (0.0, 1.0) else f"{stem}-{band[0]:g}-{band[1]:g}.json"
    if which in BASELINES:
        name = f"{which}-{name}"
    name = f"eps{epsilon:g}-{name}" if epsilon > 0 else name
    return f"best-{name}" if which == "best" else name


def map_tag(name: str, changes: Mapping[str, Any]) -> str:
    """The test map's name as a file-name part, with a short hash of the goal, object and
    robot changes when there are any (two tests on one map with other goals keep apart)."""
    import hashlib
    import re

    tag = re.sub(r"[^A-Za-z0-9._-]+", "_", name)[:60] or "map"
    parts = {
        k: list(v) if isinstance(v, tuple) else v
        for k, v in changes.items()
        if k != "map" and v is not None
    }
    if parts:
        digest = hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:8]
        tag = f"{tag}-{digest}"
    return tag


def greedy_policy(q: Any):
    """``obs -> action``: the argmax of a Q-network, for rendering and scripted use."""

    def act(obs: np.ndarray) -> int:
        with torch.inference_mode():
            return int(q(torch.as_tensor(np.asarray(obs, np.float32))[None]).argmax())

    return act
