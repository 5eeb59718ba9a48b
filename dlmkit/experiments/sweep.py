"""Sweeps: train and test many runs of one protocol, in parallel on one machine, with nothing
lost when a worker dies.

Each run is a folder under the sweep's ``out``. Before a worker starts a run it **claims** the
folder (:class:`~dlmkit.experiments.claim.Claim`), so two sweeps over the same folder, on one
machine or on the nodes of a Ray cluster, never train one run twice; a claim whose holder is
gone is taken over. A finished run (its tests written) is never redone, whether or not its
policy is still there (a run's record: its config, log and tests); an unfinished one resumes
from its checkpoint.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError, DlmkitError
from .claim import Claim

__all__ = ["RunSpec", "Claim", "run_sweep", "default_jobs"]


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its folder, its config (plain data) and its tests."""

    folder: str
    config: dict[str, Any]
    tests: tuple[tuple[str, float, str], ...]  # (policy, epsilon, file)
    test_episodes: int = 200
    test_seed: int = 12345
    redo: tuple[str, ...] = ()  # test files to write again (made with another protocol)
    test_map: dict[str, Any] | None = None  # the test's map options (evaluate's map_changes)


def finished(spec: RunSpec) -> bool:
    """Every test written, none to write again: the policy is needed only to write a test, so
    a run kept as its record (config, log and tests) is finished too."""
    d = Path(spec.folder)
    return all((d / f).exists() for _, _, f in spec.tests) and not spec.redo


def run_one(spec: RunSpec, threads: int = 1) -> str:
    """Train (or resume) one run and write its tests; ``"done"``, ``"skipped"`` (another
    process holds it) or ``"kept"`` (already finished)."""
    if finished(spec):
        return "kept"
    claim = Claim(Path(spec.folder))
    if not claim.acquire():
        return "skipped"
    with claim.kept():  # renewed while it trains, released when it ends
        import torch

        torch.set_num_threads(threads)
        from ..rl.config import DQNConfig
        from ..rl.evaluation import evaluate
        from ..rl.trainer import train

        d = Path(spec.folder)
        if not (d / "policy.pt").exists():
            if (d / "config.json").exists():  # started before: from its checkpoint, or zero
                train(None, d, resume=True)
            else:
                train(DQNConfig.from_dict(spec.config), d)
        for policy, eps, file in spec.tests:
            if file in spec.redo or not (d / file).exists():
                evaluate(
                    d,
                    episodes=spec.test_episodes,
                    seed=spec.test_seed,
                    policy=policy,
                    epsilon=eps,
                    map_changes=spec.test_map,
                )
        return "done"


def _worker_start(parent: int, workers) -> None:
    """Pool workers end with their sweep (Linux): a sweep that is killed leaves no run
    training unseen; its claims then name dead processes, and the next sweep resumes them.
    Each worker tells the sweep its pid (``workers``, a queue), so that the sweep can
    interrupt it."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the sweep died before the line above ran
        os._exit(1)
    workers.put(os.getpid())


def run_sweep(
    specs: Sequence[RunSpec],
    jobs: int,
    *,
    backend: str = "local",
    address: str | None = None,
    report: Callable[[str], None] | None = None,
) -> dict[str, list[str]]:
    """Run every spec, one torch thread each: ``jobs`` at a time in a local process pool
    (1: in this process), or as Ray tasks of one CPU each (``backend="ray"``, on the cluster at
    ``address``, or on a local one started for the sweep and as large as ``jobs``).

    Returns
    -------
    dict
        Folder lists under ``done``, ``kept``, ``skipped`` and ``failed`` (with the error).

    Raises
    ------
    ConfigError
        For ``jobs`` below 1, an unknown ``backend``, or ``"ray"`` without Ray installed.
    """
    if jobs < 1:
        raise ConfigError(f"jobs: need at least 1, got {jobs}")
    if backend not in ("local", "ray"):
        raise ConfigError(f"backend: {backend!r} is not one of local, ray")
    report = report or (lambda line: print(line, file=sys.stderr, flush=True))
    outcome: dict[str, list[str]] = {"done": [], "kept": [], "skipped": [], "failed": []}
    todo = [s for s in specs if not finished(s)]
    outcome["kept"] = [s.folder for s in specs if finished(s)]
    start, durations = time.time(), []

    def line(running: int) -> str:
        left = len(todo) - len(durations) - running
        eta = ""
        if durations:
            per = sum(durations) / len(durations)
            eta = f", ETA {per * (left + running) / min(jobs, max(left + running, 1)) / 60:.0f} min"
        return (
            f"sweep: {len(outcome['done'])} done, {running} running, {len(outcome['failed'])} "
            f"failed, {left} waiting, {len(outcome['kept'])} kept{eta}"
        )

    def record(spec: RunSpec, fut_result: Callable[[], str], began: float) -> None:
        try:
            outcome[fut_result()].append(spec.folder)
        except DlmkitError as e:
            outcome["failed"].append(f"{spec.folder}: {e}")
        except Exception as e:  # a worker's crash is this run's failure, not the sweep's
            outcome["failed"].append(f"{spec.folder}: {type(e).__name__}: {e}")
        durations.append(time.time() - began)

    progress = lambda n: report(line(n))  # noqa: E731
    if backend == "ray":
        _ray_sweep(todo, jobs, address, record, progress)
    elif jobs == 1 or len(todo) <= 1:
        for spec in todo:
            progress(1)
            began = time.time()
            record(spec, lambda spec=spec: run_one(spec), began)
    else:
        _pool_sweep(todo, jobs, record, progress)
    report(line(0) + f" ({(time.time() - start) / 60:.1f} min)")
    return outcome


def _pool_sweep(todo, jobs, record, progress) -> None:
    """The runs in a pool of ``jobs`` worker processes; results come back as they end."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")  # no torch or pymunk state forked into workers
    pids = ctx.SimpleQueue()  # the workers' pids, each put there by the worker itself
    pool = ProcessPoolExecutor(
        max_workers=jobs, mp_context=ctx, initializer=_worker_start, initargs=(os.getpid(), pids)
    )
    try:
        pending: dict[Future, tuple[RunSpec, float]] = {}
        queue = list(todo)
        while queue or pending:
            while queue and len(pending) < jobs:
                spec = queue.pop(0)
                pending[pool.submit(run_one, spec)] = (spec, time.time())
            progress(len(pending))
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                spec, began = pending.pop(fut)
                record(spec, fut.result, began)
    except BaseException:
        _stop_workers(pool, pids)
        raise
    pool.shutdown()


def _stop_workers(pool: ProcessPoolExecutor, pids) -> None:
    """After Ctrl-C or a kill: interrupt the workers' runs now rather than wait for them to end
    (each resumes from its last checkpoint in the next sweep); a worker that has not left
    within seconds is killed, as after a crash."""
    import multiprocessing
    import signal

    mine = set()
    while not pids.empty():
        mine.add(pids.get())
    workers = [p for p in multiprocessing.active_children() if p.pid in mine]
    for proc in workers:
        if proc.is_alive():
            os.kill(proc.pid, signal.SIGINT)
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + 5.0
    for proc in workers:
        proc.join(max(0.0, deadline - time.monotonic()))
        if proc.is_alive():
            proc.kill()


def _ray_sweep(todo, jobs, address, record, progress) -> None:
    """The runs as Ray tasks (``pip install "dlmkit[ray]"``); results come back as they end."""
    try:
        import ray
    except ImportError:
        raise ConfigError(
            'backend "ray" needs Ray, which is not installed: pip install "dlmkit[ray]"'
        ) from None
    started = not ray.is_initialized()
    if started:
        kwargs = {"address": address} if address else {"num_cpus": jobs}
        ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(run_one)
        pending = {task.remote(spec): (spec, time.time()) for spec in todo}
        while pending:
            progress(len(pending))
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                spec, began = pending.pop(ref)
                record(spec, lambda ref=ref: ray.get(ref), began)
    finally:
        if started:
            ray.shutdown()
