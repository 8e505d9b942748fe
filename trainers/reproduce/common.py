"""Shared pieces of ``mas reproduce``: training runs in worker processes (or Ray tasks), reading metrics back.

Inside :func:`on_ray` every :func:`run_parallel` sends its jobs to Ray tasks of one CPU each, on the
embedded local Ray or on a cluster (``mas reproduce all --address``); otherwise to spawned processes.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterable

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"


def resolve(config_path: str | Path, overrides: list[str], seed: int):
    """The config as ``mas train CONFIG --set ... --set seed=SEED`` would run it."""
    from trainers.config import load_config

    return load_config(config_path, [*overrides, f"seed={seed}"])


def finished(run_dir: Path, config) -> bool:
    """Whether ``run_dir`` holds a complete run of exactly ``config``."""
    from trainers.config import load_config

    try:
        if load_config(run_dir / "config.yaml") != config:
            return False
        lines = (run_dir / "metrics.jsonl").read_text(encoding="utf-8").splitlines()
    except Exception:  # noqa: BLE001 - anything unreadable is "not finished"
        return False
    return len(lines) == config.trials and (run_dir / "tables.mas").is_file()


def train_one(config_path: str, overrides: list[str], seed: int, run_dir: str) -> str:
    """One training run into ``run_dir`` (a worker-process entry point); returns the folder."""
    import shutil

    from trainers import registry, run_dir as rd
    from trainers.distributed import Options, train

    config = resolve(config_path, overrides, seed)
    path = Path(run_dir)
    if finished(path, config):
        return str(path)
    if path.exists():
        shutil.rmtree(path)
    path = rd.make_run_dir(config, path)
    with rd.MetricsLogger(path, tensorboard=config.logging.tensorboard,
                          log_every=config.logging.log_every) as logger:
        # in this process (reproduce runs many at once): only the final checkpoint
        train(registry.get_algo(config.algo.name), config, rd.RunContext(path, logger),
              Options(workers=0, checkpoint_every=0))
        rd.log_final(logger, config)
    return str(path)


_ON_RAY: list[bool] = []


@contextmanager
def on_ray(address: str | None = None, cpus: int | None = None):
    """Within the block, :func:`run_parallel` runs its jobs as Ray tasks: on the cluster at ``address``,
    else on an embedded local Ray of ``cpus`` CPUs (default: this machine's), started lean."""
    import ray

    from trainers.distributed.options import Options
    from trainers.distributed.ray_pool import init_ray

    started = init_ray(Options(address=address), cpus=cpus)
    _ON_RAY.append(True)
    try:
        yield
    finally:
        _ON_RAY.pop()
        if started:
            ray.shutdown()


def ray_tasks(fn: Callable, jobs: list[tuple]) -> list:
    """One Ray task of one CPU per job (their ObjectRefs, in the jobs' order)."""
    import ray

    remote = ray.remote(num_cpus=1, max_retries=2)(fn)
    return [remote.remote(*job) for job in jobs]


def run_parallel(fn: Callable, jobs: Iterable[tuple], workers: int | None) -> list[Any]:
    """``[fn(*job) for job in jobs]`` on ``workers`` processes (spawned: no inherited torch state), or as
    Ray tasks inside :func:`on_ray`."""
    jobs = list(jobs)
    if _ON_RAY:
        import ray

        return ray.get(ray_tasks(fn, jobs))
    workers = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
    if workers == 1:
        return [fn(*job) for job in jobs]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        futures = [pool.submit(fn, *job) for job in jobs]
        out = []
        for i, fut in enumerate(futures):
            out.append(fut.result())
            print(f"mas reproduce: {i + 1}/{len(jobs)} done", file=sys.stderr, flush=True)
        return out


def outcomes(run_dir: str | Path) -> list[str]:
    lines = Path(run_dir, "metrics.jsonl").read_text(encoding="utf-8").splitlines()
    return [json.loads(line)["outcome"] for line in lines]


def records(run_dir: str | Path) -> list[dict]:
    return [json.loads(line) for line in Path(run_dir, "metrics.jsonl").read_text(encoding="utf-8").splitlines()]


def rate_curve(outs: list[str], window: int = 50, outcome: str = "success") -> list[float]:
    """The logger's ``train/success_rate_50``: fraction over the last min(window, k + 1) trials."""
    curve, hits = [], []
    for k, o in enumerate(outs):
        hits.append(o == outcome)
        lo = max(0, k + 1 - window)
        curve.append(sum(hits[lo:k + 1]) / (k + 1 - lo))
    return curve


def write_json(path: Path, data: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, path)
