"""Scaling of distributed training (trainers.distributed) on this machine, and a projection to a cluster.

Measures, in one run, for each config (default: the Fig. 7 multi-module 3-on-1 learner and the Fig. 13
5-on-4 gate, tensorboard off):
- episodes/s of the in-process run (``--workers 0``: the single-process baseline) and of 1 and 2 Ray
  workers (steady state: from the moment every worker has returned a batch to the end, so Ray's and the
  actors' start-up, ~1.5-2.5 s here, is excluded), at ``--batch`` trials per call and the staleness that
  keeps both workers busy, ``batch`` (one batch in flight beyond the oldest unmerged one);
- Ray's per-call overhead (round trip of an empty actor method) and, per episode, the circulation
  (worker table load + master export/``ray.put``), the master's merge (trial-order replay) and all of
  the driver's serial work (its loop minus the time blocked in ``ray.wait``);
- a projection of parallel efficiency at 8..256 workers from those costs, with the model printed.

Run: ``python benchmarks/scaling.py [--trials 640] [--batch 32] [--rounds 3] [--config C ...]`` (or
``mas bench scaling ...``). The gate's behaviour modules come from its pretrain cache (``runs/cache``
under the checkout; pretrained there first if missing, which takes minutes).
The three modes run in interleaved rounds and the best round of each counts (by frames/s).
Colleagues' jobs share the cores: the 1-minute load average before and after is printed; compare
ratios only within one run.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CONFIGS = [ROOT / "configs" / "pass3on1_multi_schedule.yaml", ROOT / "configs" / "offense5on4.yaml"]


def load(config_path: Path, trials: int, seed: int = 0):
    from trainers.config import load_config

    sets = [f"trials={trials}", f"seed={seed}", "logging.tensorboard=false"]
    if "offense5on4" in config_path.name:  # the gate: the checkout's module cache, whatever the cwd
        sets.append(f"algo.pretrain.cache={ROOT / 'runs' / 'cache'}")
    return load_config(config_path, sets)


def train(config_path: Path, trials: int, options, seed: int = 0) -> dict:
    from trainers.distributed import run
    from trainers.registry import RunContext
    from trainers.run_dir import MetricsLogger, make_run_dir

    config = load(config_path, trials, seed)
    with tempfile.TemporaryDirectory() as tmp:
        path = make_run_dir(config, Path(tmp) / "run")
        with MetricsLogger(path, tensorboard=False) as logger:
            t0 = time.perf_counter()
            out = run(config, RunContext(path, logger), options)
            out["total_s"] = time.perf_counter() - t0
        out["frames"] = [json.loads(line)["frames"] for line in (path / "metrics.jsonl").read_text().splitlines()]
    return out


def _steady_window(out: dict) -> tuple[int, float]:
    """(first trial, seconds) of a Ray run's steady state; a run too short for every worker to return a
    batch before the end has none, so --trials must leave a few batches per worker."""
    if out["steady_from_s"] is None or out["steady_from_trial"] >= out["trials"]:
        raise SystemExit(f"scaling: {out['trials']} trials at batch {out['batch']} end before every worker is "
                         f"up; raise --trials")
    return out["steady_from_trial"], max(out["wall_s"] - out["steady_from_s"], 1e-9)


def steady_eps(out: dict) -> float:
    if out["mode"] == "in-process":
        return out["trials"] / out["total_s"]
    first, seconds = _steady_window(out)
    return (out["trials"] - first) / seconds


def steady_fps(out: dict) -> float:
    """Physics frames per second: episodes differ in length (a success ends early, a draw runs to the
    time limit) and the in-process run draws its action noise from another stream than the Ray runs,
    so frames/s is the compute-fair rate; episodes/s is what the issue asks for."""
    if out["mode"] == "in-process":
        return sum(out["frames"]) / out["total_s"]
    first, seconds = _steady_window(out)
    return sum(out["frames"][first:]) / seconds


def call_overhead(config_path: Path, n: int = 300) -> float:
    import ray

    from trainers.distributed.program import program_for
    from trainers.distributed.workers import remote_worker_class

    config = load(config_path, 1)
    with tempfile.TemporaryDirectory() as tmp:
        shared = program_for(config).setup(config, Path(tmp))
    actor = remote_worker_class(0).remote(config.model_dump(mode="json"), ray.put(shared))
    ray.get(actor.ping.remote())
    t0 = time.perf_counter()
    for _ in range(n):  # sequential round trips on purpose: the latency of one call
        ray.get(actor.ping.remote())
    dt = (time.perf_counter() - t0) / n
    ray.kill(actor)
    return dt


def efficiency(n: int, t_ep: float, c_call: float, t_load: float, t_driver: float, batch: int) -> float:
    """Model: a worker spends batch*t_ep + c_call + t_load per batch; the driver works serially
    t_driver per episode (the CPU time of its loop outside ray.wait: submitting calls, fetching
    results, the trial-order merge, export/put, logging). Throughput X(N) = min(N*batch/(batch*t_ep +
    c_call + t_load), 1/t_driver); efficiency = X(N) / (N / t_ep)."""
    worker_rate = n * batch / (batch * t_ep + c_call + t_load)
    return min(worker_rate, 1.0 / t_driver) / (n / t_ep)


def measure(config_path: Path, args) -> dict:
    """The figures of one config (Ray is up)."""
    from trainers.distributed import Options

    runs: dict[str, list[dict]] = {"in_process": [], "ray_1": [], "ray_2": []}
    for _ in range(args.rounds):  # interleaved rounds, best of each: other jobs' load comes and goes
        runs["in_process"].append(train(config_path, args.trials, Options(workers=0, checkpoint_every=0)))
        runs["ray_1"].append(train(config_path, args.trials, Options(workers=1, batch=args.batch, checkpoint_every=0)))
        runs["ray_2"].append(train(config_path, args.trials, Options(workers=2, batch=args.batch, checkpoint_every=0)))
    c_call = call_overhead(config_path)
    base, r1, r2 = (max(runs[k], key=steady_fps) for k in ("in_process", "ray_1", "ray_2"))

    eps = {"in_process": steady_eps(base), "ray_1": steady_eps(r1), "ray_2": steady_eps(r2)}
    fps = {"in_process": steady_fps(base), "ray_1": steady_fps(r1), "ray_2": steady_fps(r2)}
    n_ep = r2["trials"]
    t_ep = r2["play_s"] / n_ep                       # worker time per episode (env + local learning)
    n_batches = -(-n_ep // args.batch)
    t_load = r2["load_s"] / n_batches                # table load on a worker, per batch
    t_apply = r2["apply_s"] / n_ep                   # master replay, per episode
    t_circ_master = (r2["merge_s"] - r2["apply_s"]) / n_ep   # master export + ray.put, per episode
    t_merge = r2["merge_s"] / n_ep
    # the driver's serial work per episode: its thread's CPU time outside ray.wait (wall time outside
    # ray.wait would also count the moments the 2 workers on these 2 cores held its core)
    t_driver = r2["driver_cpu_s"] / n_ep
    t_driver_wall = (r2["wall_s"] - r2["wait_s"]) / n_ep
    circulation = (t_load / args.batch + t_circ_master) / t_ep
    return {
        "config": str(config_path.relative_to(ROOT)), "trials": args.trials, "rounds": args.rounds,
        "batch": args.batch, "episodes_per_s": {k: round(v, 2) for k, v in eps.items()},
        "speedup_2_vs_in_process": round(eps["ray_2"] / eps["in_process"], 3),
        "speedup_1_vs_in_process": round(eps["ray_1"] / eps["in_process"], 3),
        "frames_per_s": {k: round(v, 1) for k, v in fps.items()},
        "frames_speedup_2_vs_in_process": round(fps["ray_2"] / fps["in_process"], 3),
        "frames_speedup_1_vs_in_process": round(fps["ray_1"] / fps["in_process"], 3),
        "episode_ms": round(1000 * t_ep, 2), "call_overhead_ms": round(1000 * c_call, 3),
        "call_overhead_per_episode_pct": round(100 * c_call / args.batch / t_ep, 3),
        "table_load_ms_per_batch": round(1000 * t_load, 2),
        "master_export_put_ms_per_episode": round(1000 * t_circ_master, 3),
        "circulation_pct_of_episode": round(100 * circulation, 2),
        "master_replay_ms_per_episode": round(1000 * t_apply, 3),
        "merge_ms_per_episode": round(1000 * t_merge, 3),
        "merge_pct_of_episode": round(100 * t_merge / t_ep, 2),
        "driver_cpu_ms_per_episode": round(1000 * t_driver, 3),
        "driver_wall_outside_wait_ms_per_episode": round(1000 * t_driver_wall, 3),
        "projection": {n: round(efficiency(n, t_ep, c_call, t_load, t_driver, args.batch), 3)
                       for n in (8, 16, 32, 64, 128, 256)},
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=640, help="trials per run (the steady state needs a few "
                    "batches per worker after start-up)")
    ap.add_argument("--batch", type=int, default=32, help="trials per remote call")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the best of each mode counts")
    ap.add_argument("--config", action="append", type=Path, metavar="C",
                    help="experiment config (repeatable; default: the Fig. 7 multi-module and the 5-on-4 gate)")
    ap.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = ap.parse_args(argv)

    import ray

    from trainers.distributed.learner import runtime_env

    load_before = os.getloadavg()[0]
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=runtime_env())
    try:
        results = [measure(Path(c).resolve(), args) for c in (args.config or CONFIGS)]
    finally:
        ray.shutdown()
    out = {"load_avg_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)], "results": results,
           "projection_model": efficiency.__doc__.replace("\n    ", " ")}
    print(json.dumps(out, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
