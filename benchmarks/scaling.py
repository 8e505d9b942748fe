"""Scaling of distributed training (trainers.distributed) on this machine, and a projection to a cluster.

Measures, in one run, for each config (default: the Fig. 7 multi-module 3-on-1 learner and the Fig. 13
5-on-4 gate, tensorboard off), episodes/s of three ways of playing *the same trials*:

- ``in_process``: one :class:`~trainers.distributed.workers.Worker` and the master in this process, no
  Ray, playing the Ray runs' schedule (``--batch`` trials per batch, staleness ``batch``: batch j on
  the master of batches < j - 1) batch after batch (:func:`train_in_process`). The distributed runner's
  result is a function of (config, batch, staleness) only, so this plays exactly the Ray runs' trials
  (same episodes, same frames; ``tests/test_distributed_ray.py`` checks the records) and the ratios
  compare the same work: parallel speed-up and nothing else;
- ``ray_1``, ``ray_2``: 1 and 2 Ray workers at the same batch and staleness (steady state: from the
  moment every worker has returned a batch to the end, so Ray's and the actors' start-up is
  excluded);
- for reference, the single-process run (``--workers 0``: one continuing action stream, no staleness;
  other episodes, so its episodes/s differs by their lengths: compare its frames/s);
- ``two_processes``: two in-process replicas at once in two plain processes (no Ray): the most 2
  workers could get out of this machine's 2 cores (on these VMs two busy processes slow each other
  down by 0-20 %), so that Ray's own cost shows as ``ray_2`` below it;

and Ray's per-call overhead (round trip of an empty actor method) and, per episode, the circulation
(the call overhead, the worker's table load and the master's merge: its trial-order replay and the
export/``ray.put`` of each new version, against a target of <= 2 % of an episode; the load and the
merge as CPU time of the thread that does them, their cost where each process has a core, with the
wall-clock figure beside it, which on these 2 cores adds the moments the 2 workers and the driver wait
for one another's core), and all of
the driver's serial work (its loop minus the time blocked in ``ray.wait``), split into a per-batch part
(publishing a master version) and a per-episode part; then a projection of parallel efficiency at
8..256 workers and batch sizes 1..128 from those costs, with the model printed and the staleness each
batch size implies.

First, and what a user sees (``--view outside``): ``mas train CONFIG`` run as a subprocess in process
(``--workers 0``), on its defaults and with ``--workers 2``, interleaved in rounds; each run's wall time
(interpreter start, imports, Ray's start and shutdown included), the trials/s read off ``metrics.jsonl``
between 20 % and 80 % of the run as it is written, and the CPU seconds of its whole process tree (Ray's
processes included), split into the driver, Ray's workers and Ray's own services, with the floor that
CPU puts under the wall time on this machine's cores; ratios against the in-process run of the same
round, median over rounds (``benchmarks/_outside.py``). The runner's own figures below (``--view inside``) exclude start-up and
read a steady-state window, so they are higher than what a user sees.

Run: ``python benchmarks/scaling.py [--view outside|inside|both] [--trials 640] [--batch 32] [--rounds 3]
[--config C ...] [--outside-trials N ...]`` (or ``mas bench scaling ...``). The gate's behaviour modules come from its pretrain cache (``runs/cache``
under the checkout; pretrained there first if missing, which takes minutes).
The modes run in interleaved rounds and the best round of each counts.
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
sys.path.insert(0, str(ROOT / "benchmarks"))

import _outside  # noqa: E402  (benchmarks/_outside.py: `mas train` timed from outside)

CONFIGS = [ROOT / "configs" / "pass3on1_multi_schedule.yaml", ROOT / "configs" / "offense5on4.yaml"]


def load(config_path: Path, trials: int, seed: int = 0, sets=()):
    from trainers.config import load_config

    sets = [f"trials={trials}", f"seed={seed}", "logging.tensorboard=false", *sets]
    if "offense5on4" in config_path.name:  # the gate: the checkout's module cache, whatever the cwd
        sets.append(f"algo.pretrain.cache={ROOT / 'runs' / 'cache'}")
    return load_config(config_path, sets)


def train(config_path: Path, trials: int, options, seed: int = 0, sets=()) -> dict:
    """A run through the runner, timed by a :class:`~trainers.distributed.probe.TimingProbe`."""
    from trainers.distributed import train as train_run
    from trainers.distributed.probe import TimingProbe
    from trainers.registry import get_algo
    from trainers.reproduce.common import records
    from trainers.run_dir import MetricsLogger, RunContext, make_run_dir

    config = load(config_path, trials, seed, sets)
    probe = TimingProbe()
    with tempfile.TemporaryDirectory() as tmp:
        path = make_run_dir(config, Path(tmp) / "run")
        with MetricsLogger(path, tensorboard=False) as logger:
            t0 = time.perf_counter()
            out = train_run(get_algo(config.algo.name), config, RunContext(path, logger), options, probe=probe)
            out["total_s"] = time.perf_counter() - t0
        out["records"] = records(path)
    out.update(timings(probe))
    out["frames"] = [rec["frames"] for rec in out["records"]]
    return out


def timings(probe) -> dict:
    """The probe's figures under the names this benchmark reads."""
    merge = [probe.wall["apply"] + probe.wall["publish"], probe.cpu["apply"] + probe.cpu["publish"]]
    return {"steady_from_s": probe.steady_from_s, "steady_from_trial": probe.steady_from_trial,
            "play_s": probe.totals["play_s"], "load_s": probe.totals["load_s"],
            "load_cpu_s": probe.totals["load_cpu_s"], "apply_s": probe.wall["apply"],
            "apply_cpu_s": probe.cpu["apply"], "merge_s": merge[0], "merge_cpu_s": merge[1],
            "wait_s": probe.wall["wait"], "driver_cpu_s": probe.driver_cpu_s,
            "checkpoints": probe.count["checkpoint"], "checkpoint_cpu_s": probe.cpu["checkpoint"]}


def train_in_process(config_path: Path, trials: int, batch: int, seed: int = 0, sets=()) -> dict:
    """The schedule of a Ray run at ``batch`` trials per call and staleness ``batch`` (2 workers' default
    for a given batch) played in this process by one ``Worker``: batch j on master version
    max(0, j - 1), its trials' experience merged in trial order, each merged version published (pickled)
    as the runner publishes it, every record written. The same trials as the Ray runs, without Ray."""
    import pickle

    from trainers.distributed import Options
    from trainers.distributed.workers import Worker
    from trainers.registry import get_algo
    from trainers.reproduce.common import records
    from trainers.run_dir import MetricsLogger, make_run_dir

    config = load(config_path, trials, seed, sets)
    lag = Options(batch=batch, max_staleness=batch).lag(2)
    program = get_algo(config.algo.name)
    with tempfile.TemporaryDirectory() as tmp:
        path = make_run_dir(config, Path(tmp) / "run")
        shared = program.setup(config, path)
        worker = Worker(program, config.model_dump(mode="json"), shared)
        env = program.make_env(config, playing=False)
        master = program.master(config, env, shared)
        trial_log = program.trial_log(config)
        with MetricsLogger(path, tensorboard=False) as logger:
            start, t0 = time.monotonic(), time.perf_counter()
            versions = {0: pickle.dumps(program.publish(master), protocol=5)}
            for j, first in enumerate(range(0, trials, batch)):
                v = max(0, j - lag)
                out = worker.run_batch(list(range(first, min(first + batch, trials))), v, versions[v])
                program.apply_batch(master, [experience for _trial, _rec, experience in out["results"]])
                versions[j + 1] = pickle.dumps(program.publish(master), protocol=5)
                versions.pop(j - lag, None)   # batch j + 1 plays on j + 1 - lag
                for trial, rec, experience in out["results"]:
                    logger.write(rec, flush=False)
                    trial_log.log(logger, trial, rec, experience)
                logger.flush()
            total_s = time.perf_counter() - t0
            end = time.monotonic()
        worker.close()
        env.close()
        recs = records(path)
    return {"mode": "in-process", "trials": trials, "total_s": total_s, "records": recs,
            "frames": [rec["frames"] for rec in recs], "span": (start, end)}


def two_processes(config_path: Path, trials: int, batch: int) -> dict:
    """This machine's ceiling for 2 workers: two independent ``train_in_process`` replicas at once, in two
    fresh processes (this script with ``--replica``; no Ray, nothing shared); the combined episodes/s over
    the span from the first start to the last end (system-wide monotonic clock), as an ``in-process``
    result."""
    import subprocess

    cmd = [sys.executable, str(Path(__file__).resolve()), "--replica", str(config_path), "--trials", str(trials),
           "--batch", str(batch)]
    children = [subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = []
    for child in children:
        stdout, _ = child.communicate()
        if child.returncode != 0:
            raise SystemExit(f"scaling: a --replica process failed ({child.returncode})")
        outs.append(json.loads(stdout.strip().splitlines()[-1]))
    total_s = max(o["span"][1] for o in outs) - min(o["span"][0] for o in outs)
    return {"mode": "in-process", "trials": 2 * trials, "total_s": total_s, "frames": outs[0]["frames"] * 2}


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
    so frames/s is the compute-fair rate; episodes/s is what a user sees."""
    if out["mode"] == "in-process":
        return sum(out["frames"]) / out["total_s"]
    first, seconds = _steady_window(out)
    return sum(out["frames"][first:]) / seconds


OUTSIDE_TRIALS = {"pass3on1_multi_schedule.yaml": 750, "offense5on4.yaml": 4000}
OUTSIDE_MODES = {"in_process": ["--workers", "0"], "default": [], "workers_2": ["--workers", "2"]}


def outside_view(config_path: Path, trials: int, rounds: int) -> dict:
    """``mas train CONFIG`` as a user runs it, in process, on its defaults and on 2 workers (TensorBoard
    as configured; the gate's module cache of this checkout)."""
    sets = [f"algo.pretrain.cache={ROOT / 'runs' / 'cache'}"] if "offense5on4" in config_path.name else []
    return _outside.compare(config_path, trials, OUTSIDE_MODES, rounds, sets=sets)


def call_overhead(config_path: Path, n: int = 300) -> float:
    import ray

    from trainers.distributed.workers import pack, remote_worker_class
    from trainers.registry import get_algo

    config = load(config_path, 1)
    algorithm = get_algo(config.algo.name)
    with tempfile.TemporaryDirectory() as tmp:
        shared = algorithm.setup(config, Path(tmp))
    actor = remote_worker_class(0).remote(pack(algorithm), config.model_dump(mode="json"), ray.put(pack(shared)))
    ray.get(actor.pid.remote())
    t0 = time.perf_counter()
    for _ in range(n):  # sequential round trips of a near-empty call on purpose: the latency of one call
        ray.get(actor.pid.remote())
    dt = (time.perf_counter() - t0) / n
    ray.kill(actor)
    return dt


def efficiency(n: int, t_ep: float, c_call: float, t_load: float, t_driver: float, batch: int) -> float:
    """Model: a worker spends batch*t_ep + c_call + t_load per batch; the driver works serially
    t_driver per episode (the CPU time of its loop outside ray.wait: submitting calls, fetching
    results, the trial-order merge, export/put, logging), t_driver = d_ep + d_version / batch (a master
    version is published per merged batch). Throughput X(N) = min(N*batch/(batch*t_ep + c_call +
    t_load), 1/t_driver); efficiency = X(N) / (N / t_ep). The staleness that keeps N workers busy at
    that batch is (N - 1) * batch trials."""
    worker_rate = n * batch / (batch * t_ep + c_call + t_load)
    return min(worker_rate, 1.0 / t_driver) / (n / t_ep)


WORKERS = (8, 16, 32, 64, 128, 256)
BATCHES = (1, 8, 32, 64, 128)


def measure(config_path: Path, args) -> dict:
    """The figures of one config (Ray is up)."""
    from trainers.distributed import Options

    B = args.batch
    runs: dict[str, list[dict]] = {"in_process": [], "ray_1": [], "ray_2": [], "single_process": [],
                                   "two_processes": []}
    for _ in range(args.rounds):  # interleaved rounds, best of each: other jobs' load comes and goes
        runs["in_process"].append(train_in_process(config_path, args.trials, B))
        runs["ray_1"].append(train(config_path, args.trials, Options(workers=1, batch=B, max_staleness=B,
                                                                     checkpoint_every=0)))
        runs["ray_2"].append(train(config_path, args.trials, Options(workers=2, batch=B, max_staleness=B,
                                                                     checkpoint_every=0)))
        runs["single_process"].append(train(config_path, args.trials, Options(workers=0, checkpoint_every=0)))
        runs["two_processes"].append(two_processes(config_path, args.trials, B))
    same_trials = all(r["frames"] == runs["in_process"][0]["frames"] for k in ("in_process", "ray_1", "ray_2")
                      for r in runs[k])
    c_call = call_overhead(config_path)
    best = {k: max(v, key=steady_fps) for k, v in runs.items()}
    r2 = best["ray_2"]

    eps = {k: steady_eps(v) for k, v in best.items()}
    fps = {k: steady_fps(v) for k, v in best.items()}
    n_ep = r2["trials"]
    # worker time per episode (env + local learning) of the single Ray worker: on a cluster node each
    # worker has a core to itself, here the 2 workers share 2 cores with the driver and Ray's daemons
    t_ep = best["ray_1"]["play_s"] / n_ep
    n_batches = -(-n_ep // B)
    # the circulation's parts as CPU time of the thread doing them (worker: its load, driver: its merge):
    # their cost where each process has a core; on these 2 cores the 2 workers and the driver take turns,
    # and wall clock adds the turns (printed beside, as "wall clock")
    t_load = r2["load_cpu_s"] / n_batches            # table load on a worker, per batch
    t_apply = r2["apply_cpu_s"] / n_ep               # master replay, per episode
    t_version = (r2["merge_cpu_s"] - r2["apply_cpu_s"]) / n_batches   # master export + ray.put, per version
    t_merge = r2["merge_cpu_s"] / n_ep
    wall = {"load": r2["load_s"] / n_batches, "merge": r2["merge_s"] / n_ep,
            "version": (r2["merge_s"] - r2["apply_s"]) / n_batches}
    # the driver's serial work per episode: its thread's CPU time outside ray.wait (wall time outside
    # ray.wait would also count the moments the 2 workers on these 2 cores held its core)
    t_driver = r2["driver_cpu_s"] / n_ep              # checkpoints apart: below
    t_checkpoint = r2["checkpoint_cpu_s"] / max(r2["checkpoints"], 1)
    d_ep = max(t_driver - t_version / B, 0.0)        # what does not shrink with a larger batch
    t_driver_wall = (r2["wall_s"] - r2["wait_s"]) / n_ep
    # circulation: everything it costs to send the tables out and bring the experience back, per episode
    circulation = (c_call / B + t_load / B + t_merge) / t_ep
    circulation_wall = (c_call / B + wall["load"] / B + wall["merge"]) / t_ep
    return {
        "config": str(config_path.relative_to(ROOT)), "trials": args.trials, "rounds": args.rounds,
        "batch": B, "max_staleness": B, "same_trials_in_all_three": same_trials,
        "episodes_per_s": {k: round(v, 2) for k, v in eps.items()},
        "speedup_2_vs_in_process": round(eps["ray_2"] / eps["in_process"], 3),
        "speedup_1_vs_in_process": round(eps["ray_1"] / eps["in_process"], 3),
        "speedup_two_processes_vs_in_process": round(eps["two_processes"] / eps["in_process"], 3),
        "frames_per_s": {k: round(v, 1) for k, v in fps.items()},
        "frames_speedup_2_vs_single_process": round(fps["ray_2"] / fps["single_process"], 3),
        "frames_per_episode": {k: round(sum(v["frames"]) / len(v["frames"]), 1) for k, v in best.items()},
        "episode_ms_2_workers": round(1000 * r2["play_s"] / n_ep, 2),
        "episode_ms": round(1000 * t_ep, 2), "call_overhead_ms": round(1000 * c_call, 3),
        "call_overhead_per_episode_pct": round(100 * c_call / B / t_ep, 3),
        "table_load_ms_per_batch": round(1000 * t_load, 2),
        "table_load_pct_of_episode": round(100 * t_load / B / t_ep, 3),
        "export_put_pct_of_episode": round(100 * t_version / B / t_ep, 3),
        "master_export_put_ms_per_version": round(1000 * t_version, 3),
        "circulation_pct_of_episode": round(100 * circulation, 2),
        "circulation_wall_clock_pct_of_episode": round(100 * circulation_wall, 2),
        "wall_clock_ms": {"table_load_per_batch": round(1000 * wall["load"], 2),
                          "merge_per_episode": round(1000 * wall["merge"], 3),
                          "export_put_per_version": round(1000 * wall["version"], 3)},
        "master_replay_ms_per_episode": round(1000 * t_apply, 3),
        "merge_ms_per_episode": round(1000 * t_merge, 3),
        "merge_pct_of_episode": round(100 * t_merge / t_ep, 2),
        "driver_cpu_ms_per_episode": round(1000 * t_driver, 3),
        "driver_cpu_ms_per_episode_without_versions": round(1000 * d_ep, 3),
        "driver_wall_outside_wait_ms_per_episode": round(1000 * t_driver_wall, 3),
        "checkpoint_cpu_ms": round(1000 * t_checkpoint, 2),
        "checkpoint_pct_of_episode_every_100": round(100 * t_checkpoint / 100 / t_ep, 3),
        "projection": {n: round(efficiency(n, t_ep, c_call, t_load, t_driver, B), 3) for n in WORKERS},
        "projection_by_batch": {b: {n: round(efficiency(n, t_ep, c_call, t_load, d_ep + t_version / b, b), 3)
                                    for n in WORKERS} for b in BATCHES},
    }


def summary(r: dict) -> str:
    """The headline figures of one config and the projection grid, as text."""
    eps = r["episodes_per_s"]
    lines = [f"{r['config']} (batch {r['batch']}, staleness {r['max_staleness']}; the same trials in all "
             f"three: {r['same_trials_in_all_three']})",
             f"  episodes/s  in-process {eps['in_process']:.1f}  1 Ray worker {eps['ray_1']:.1f}  2 Ray workers "
             f"{eps['ray_2']:.1f}  ->  2 workers / in-process {r['speedup_2_vs_in_process']:.2f} (target >= 1.7)",
             f"  this machine's ceiling, two independent in-process replicas at once: "
             f"{r['speedup_two_processes_vs_in_process']:.2f}; episode {r['episode_ms']:.2f} ms on 1 worker, "
             f"{r['episode_ms_2_workers']:.2f} ms on each of 2",
             f"  single-process run (--workers 0): {eps['single_process']:.1f} episodes/s; 2 workers' frames/s "
             f"against it {r['frames_speedup_2_vs_single_process']:.2f}",
             f"  circulation {r['circulation_pct_of_episode']:.2f} % of an episode (target <= 2 %: call overhead "
             f"{r['call_overhead_per_episode_pct']:.2f} + table load {r['table_load_pct_of_episode']:.2f} + merge "
             f"{r['merge_pct_of_episode']:.2f}, of which export/put of the versions "
             f"{r['export_put_pct_of_episode']:.2f}; CPU time, wall clock "
             f"{r['circulation_wall_clock_pct_of_episode']:.2f} %); driver "
             f"{r['driver_cpu_ms_per_episode']:.3f} ms per episode of {r['episode_ms']:.2f} ms; a checkpoint "
             f"{r['checkpoint_cpu_ms']:.1f} ms of driver CPU, {r['checkpoint_pct_of_episode_every_100']:.2f} % "
             f"of an episode every 100 trials (the default per worker; not in the projection)",
             "  projected efficiency (model above); staleness (N - 1) * batch trials:",
             "    batch " + "".join(f"{n:>8}" for n in WORKERS)]
    for b, row in r["projection_by_batch"].items():
        lines.append(f"    {b:>5} " + "".join(f"{100 * row[n]:7.1f}%" for n in WORKERS))
    return "\n".join(lines)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=640, help="trials per run (the steady state needs a few "
                    "batches per worker after start-up)")
    ap.add_argument("--batch", type=int, default=32, help="trials per remote call")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the best of each mode counts")
    ap.add_argument("--config", action="append", type=Path, metavar="C",
                    help="experiment config (repeatable; default: the Fig. 7 multi-module and the 5-on-4 gate)")
    ap.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    ap.add_argument("--replica", type=Path, metavar="C", help=argparse.SUPPRESS)  # two_processes' children
    ap.add_argument("--view", choices=["outside", "inside", "both"], default="both",
                    help="outside: `mas train` as a user runs it (subprocess wall time, trials/s read off "
                    "metrics.jsonl between 20 and 80 %% of the run; in process against 2 workers, interleaved); "
                    "inside: the runner's steady state and costs, with the projection (default: both)")
    ap.add_argument("--outside-trials", type=int, action="append", metavar="N",
                    help="trials of each outside run, per config in order (default: the Fig. 7 config's own "
                    "750, 4000 for the 5-on-4 gate)")
    args = ap.parse_args(argv)
    if args.replica is not None:
        out = train_in_process(args.replica.resolve(), args.trials, args.batch)
        print(json.dumps({"span": out["span"], "frames": out["frames"]}))
        return out
    configs = [Path(c).resolve() for c in (args.config or CONFIGS)]
    outside = []
    if args.view in ("outside", "both"):
        outside = [outside_view(c, n, args.rounds) for c, n in
                   zip(configs, args.outside_trials or [OUTSIDE_TRIALS.get(c.name, 1000) for c in configs])]
        for r in outside:
            print(_outside.summary(r))
    if args.view == "outside":
        if args.json:
            Path(args.json).write_text(json.dumps({"outside": outside}, indent=2))
        return {"outside": outside}

    import ray

    from trainers.distributed.ray_pool import runtime_env

    load_before = os.getloadavg()[0]
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=runtime_env())
    try:
        results = [measure(c, args) for c in configs]
    finally:
        ray.shutdown()
    out = {"load_avg_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)], "results": results,
           "projection_model": efficiency.__doc__.replace("\n    ", " "), "outside": outside}
    print(json.dumps(out, indent=2))
    for r in outside:
        print(_outside.summary(r))
    for r in results:
        print(summary(r))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
