"""The driver-side learner: schedules batches of trials on workers, merges their experience in trial
order into the master tables, circulates the merged tables, logs, checkpoints, survives worker deaths.

It knows no algorithm: the algorithm's :class:`~trainers.distributed.program.Program` (registered with
it, see :mod:`trainers.distributed.program`) builds the master and the workers' players, applies one
trial's experience, logs per trial and writes ``tables.mas``; ``DISTRIBUTED_ALGOS`` (``modular``,
``gate``) have one. ``program.setup`` runs once in the driver before any trial (the gate: load or
pretrain its behaviour modules, copy them into the run folder); its result is given to every worker
actor at construction (inlined when small, else ``ray.put`` once).

Schedule (deterministic, independent of timing and of how many workers there are):

- trials ``start..total-1`` are cut into batches of ``batch`` consecutive trials; batch ``j`` covers
  trials ``start + j*batch ...``; one remote call plays one batch (an episode of the 3-on-1 game is
  ~50 ms, of the 5-on-4 game ~20 ms, so a call is far above Ray's ~1 ms overhead and the table load
  is amortized over the batch);
- ``M_v`` is the master after merging batches ``0..v-1`` (``M_0``: the start tables). Batch ``j`` is
  played on ``M_{max(0, j - lag)}`` with ``lag = max_staleness // batch``; within the batch the worker
  learns from its own trials as the single-process run does;
- the learner applies batch results strictly in trial order (a batch that returns early waits in a
  buffer): trial ``k``'s experience goes into the master only after that of every trial ``< k``
  (``program.apply_batch``, a batch at a time; modular: each agent's transitions in the order they were
  observed, trial after trial, in compiled calls, gate: each episode's decisions through
  ``learn_episode``, then circulation); the per-trial records and the
  program's per-trial logging follow in the same order;
- so a trial is played on tables that lack at most ``lag * batch <= max_staleness`` earlier trials
  (its *staleness*, logged as ``perf/staleness``): the bound is enforced by not dispatching batch ``j``
  before batch ``j - lag`` is merged, i.e. at most ``lag + 1`` batches are in flight;
  ``max_staleness=0`` is the sequential schedule (one batch at a time).
- ``M_v`` travels to the workers as one pickle (``program.publish``), by value (inlined into the task)
  when it is small (the gate's tables), else through one ``ray.put`` per version (the modular tables,
  megabytes).
- Defaults (:meth:`Options.schedule`): staleness first, because stale tables slow this kind of learner
  (a success feeds back into the policy only once it is merged): from 3 workers on, ``batch = 1`` and
  ``max_staleness = workers - 1``, the least that keeps every worker busy (a trial lacks only the trials
  in flight); with 1 or 2 workers ``batch = 8`` and ``max_staleness = (workers - 1) * 8`` (0 or 8),
  because a batch's own trials are learned locally and shipping the 3-on-1 tables (~3 ms per version) is
  a good part of a 3-on-1 episode (~12 ms; see ``benchmarks/scaling.py``). ``mas reproduce workers``
  (Fig. 7 learner, 12 seeds, README): 1, 2 and 4 workers with these defaults within noise of the
  in-process run in every stage, 2 workers the lowest at the end of stage 1 (54.5 % against 61.2 %), the
  second module assigned at the side switch in 11 or 12 of 12 seeds on each. (With the earlier,
  run-length assignment rule, which assigned it too early in about half the seeds, 2 workers fell
  outside at the end of stage 1 in two 6-seed runs, and 4 workers at batch 2, staleness 8 assigned it
  early in 6 of 6.) A given ``--batch`` with no ``--max-staleness`` keeps every worker busy:
  ``max_staleness = (workers - 1) * batch``; a given ``--max-staleness`` with no ``--batch`` takes the
  largest batch up to 8 that does, ``max_staleness // (workers - 1)``.
- Each trial's action noise comes from its own stream (modular: ``trial_rng(seed, k)``, gate:
  ``(seed, k, GATE_STREAM)``, its single-process run's). Together with the fixed schedule this makes a
  Ray run a deterministic function of (config, batch, max_staleness): the same tables and metrics (but
  ``wall_s``) whatever the number of workers, their speed, or their deaths. The master is the
  single-process learner fed every trial's experience in trial order, that experience gathered on
  tables at most ``max_staleness`` trials old; for the gate, whose single-process run already uses
  per-trial streams, ``max_staleness=0`` gives exactly its single-process run.

``workers=0`` runs in the driver without Ray (``program.local``): exactly the algorithm's single-process
run (modular: one team, one continuing RNG stream), plus checkpoints and ``--resume``. A worker whose
process dies is restarted by Ray (``max_restarts``; it gets ``setup``'s object again, which the driver
holds for the whole run) and the batch it was playing is re-submitted with the same tables and trials; the
learner merges each batch once (by batch index), so every trial is played to completion and logged
exactly once. Workers are managed here, not by ``ray.util.ActorPool`` (which drops a restarted actor).
"""

from __future__ import annotations

import os
import pickle
import sys
import time
import uuid
from collections import deque
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Optional

from tqdm import tqdm

from trainers.config import ConfigError, dump_config
from trainers.distributed import checkpoint as ckpt
from trainers.distributed.program import program_for


INLINE_BYTES = 64 * 1024  # below Ray's 100 KB limit for arguments inlined into a task
DEFAULT_BATCH = 8       # trials per remote call with 1 or 2 workers, and the most a derived batch takes
CHECKPOINT_TRIALS = 100  # default trials between checkpoints, per worker


@dataclass
class Options:
    """How a run is distributed (``mas train --workers/--address/--batch/--max-staleness/...``)."""

    workers: Optional[int] = None        # 0: in the driver, no Ray; None: one Ray worker per CPU
    address: Optional[str] = None        # None: embedded local Ray; "auto" | "HOST:PORT": join a cluster
    batch: Optional[int] = None          # trials per remote call; None: see schedule()
    max_staleness: Optional[int] = None  # trials; None: see schedule()
    # trials between checkpoints (0: none but the final one); None: CHECKPOINT_TRIALS per worker (that many
    # in process), so that checkpoints come as often in time and cost the driver the same share of its
    # work on any number of workers (a checkpoint does not change the run, see _checkpoint)
    checkpoint_every: Optional[int] = None
    keep: int = 2                        # checkpoints kept
    max_restarts: int = 3                # restarts per worker before the run fails

    def __post_init__(self):
        if self.workers is not None and self.workers < 0:
            raise ConfigError(f"--workers: must be >= 0, got {self.workers}")
        if self.batch is not None and self.batch < 1:
            raise ConfigError(f"--batch: must be >= 1, got {self.batch}")
        if self.max_staleness is not None and self.max_staleness < 0:
            raise ConfigError(f"--max-staleness: must be >= 0, got {self.max_staleness}")
        if (self.checkpoint_every is not None and self.checkpoint_every < 0) or self.keep < 1 or self.max_restarts < 0:
            raise ConfigError("--checkpoint-every >= 0, keep >= 1, max_restarts >= 0 needed")

    def schedule(self, workers: int) -> tuple[int, int]:
        """``(batch, max_staleness)`` on ``workers`` workers, the defaults filled in (module docstring)."""
        busy = max(workers - 1, 0)  # batches beyond the oldest unmerged one that keep every worker busy
        if self.batch is not None:
            return self.batch, busy * self.batch if self.max_staleness is None else self.max_staleness
        if self.max_staleness is not None:
            batch = DEFAULT_BATCH if busy == 0 else min(DEFAULT_BATCH, max(1, self.max_staleness // busy))
            return batch, self.max_staleness
        if busy <= 1:
            return DEFAULT_BATCH, busy * DEFAULT_BATCH
        return 1, busy

    def checkpoint_interval(self, workers: int) -> int:
        """Trials between checkpoints on ``workers`` workers (0: only the final one)."""
        return CHECKPOINT_TRIALS * max(workers, 1) if self.checkpoint_every is None else self.checkpoint_every

    def lag(self, workers: int) -> int:
        batch, staleness = self.schedule(workers)
        return staleness // batch


def run(config, ctx, options: Options | None = None) -> dict[str, Any]:
    """Train ``config`` into ``ctx.run_dir`` (resuming from its newest checkpoint if it has one).

    Returns a summary: ``{"mode", "workers", "trials", "restarts", "lag", "merge_s", "wall_s"}`` (Ray runs
    add ``apply_s`` (merge without export/put), ``load_s``/``play_s`` (summed over workers), ``batch``,
    ``steady_from_s``/``steady_from_trial`` (for steady-state rates: the moment every worker had returned
    a batch, i.e. was up, and the trials merged by then), and the CPU time of the merge, its replay and
    the workers' loads (``merge_cpu_s``, ``apply_cpu_s``, ``load_cpu_s``: the calling thread's; what they
    cost where each process has a core, which wall clock overstates when workers and driver share
    cores), ``driver_cpu_s`` (the loop's CPU time outside ``ray.wait`` and the checkpoints), and the
    ``checkpoints`` taken and their ``checkpoint_cpu_s``).
    """
    options = options or Options(workers=ctx.workers, address=ctx.address)
    run_dir = Path(ctx.run_dir)
    state = ckpt.latest_checkpoint(run_dir)
    start = 0
    if state is None:
        ckpt.truncate_metrics(run_dir, 0)  # a resumed run killed before its first checkpoint starts over
    else:
        if state["config"] != dump_config(config):
            raise ConfigError(f"{run_dir}: config.yaml differs from the config its checkpoint was made with")
        start = int(state["trials"])
        ckpt.truncate_metrics(run_dir, int(state["metrics_offset"]))
        ckpt.restore_logger(ctx.logger, state["logger"])
        print(f"mas train: resuming {run_dir} at trial {start} of {config.trials}", file=sys.stderr)
    program = program_for(config)
    shared = program.setup(config, run_dir)  # once, in the driver (gate: the behaviour modules)
    trial_log = program.trial_log(config)
    if state is not None:
        trial_log.restore(state.get("trial_log"))
    if options.workers == 0:
        return _run_in_process(config, ctx, options, state, start, program, shared, trial_log)
    return _run_ray(config, ctx, options, state, start, program, shared, trial_log)


# ------------------------------------------------------------------------------------------ shared
def _checkpoint(run_dir: Path, config_text: str, options: Options, logger, trials: int, learners: dict,
                rng_state, mode: str, trial_log) -> Path:
    """Save a checkpoint of ``learners`` (the tables' ``export()``); ``config_text``: ``dump_config(config)``,
    made once per run (the YAML dump is ~4 ms, a third of what the rest of a 3-on-1 checkpoint costs).

    A snapshot restores the tables exactly (``ModularAgent``: the sweep queue, argmax table and entry
    order too; the gate's tables are plain arrays), so the run goes on with its live tables: a run
    killed and resumed from a checkpoint ends identical to the bit to an uninterrupted one, and the
    checkpoint cadence does not change a run (``workers=0`` is the single-process run at any
    ``checkpoint_every``).
    """
    return ckpt.save_checkpoint(run_dir, {
        "trials": trials, "learners": learners, "rng": rng_state, "mode": mode, "trial_log": trial_log.state(),
        "metrics_offset": ckpt.metrics_offset(run_dir), "logger": ckpt.logger_state(logger),
        "config": config_text, "options": asdict(options)}, keep=options.keep)


def _due(every: int, before: int, after: int, total: int) -> bool:
    """A checkpoint is due when the merged-trial count crosses a multiple of ``every`` (or ends)."""
    if after >= total:
        return True
    return every > 0 and after // every > before // every


def _bar(config, start: int):
    return tqdm(total=config.trials, initial=start, desc=f"{config.game.name} {config.experiment}",
                unit="trial", disable=None)


def _postfix(bar, logger, done: int, t0: float, **extra) -> None:
    bar.set_postfix(success_50=f"{logger.recent_rate():.0%}", eps=f"{done / max(time.perf_counter() - t0, 1e-9):.1f}",
                    **extra)


# -------------------------------------------------------------------------------------- in-process
def _run_in_process(config, ctx, options: Options, state, start: int, program, shared, trial_log) -> dict[str, Any]:
    run_dir, logger = Path(ctx.run_dir), ctx.logger
    env = program.make_env(config, playing=True)
    local = program.local(config, env, shared)
    every, config_text = options.checkpoint_interval(0), dump_config(config)
    if state is not None:
        local.load(state["learners"])
        if state.get("rng") is not None:
            local.set_rng_state(state["rng"])
    t0 = time.perf_counter()
    logger.scalar("perf/workers", 0, start)
    logger.scalar("perf/staleness", 0, start)
    try:
        with _bar(config, start) as bar:
            for k in range(start, config.trials):
                trial, rec, experience = local.play(env, k)
                logger.write(rec)
                trial_log.log(logger, trial, rec, experience)
                bar.update()
                _postfix(bar, logger, k + 1 - start, t0)
                if _due(every, k, k + 1, config.trials):
                    _checkpoint(run_dir, config_text, options, logger, k + 1, local.export(), local.rng_state(),
                                "in-process", trial_log)
        local.finish(logger, config.trials)
        program.save(run_dir, config, local.export(), shared)
    finally:
        env.close()
    return {"mode": "in-process", "workers": 0, "trials": config.trials - start, "restarts": 0, "lag": 0,
            "merge_s": 0.0, "wall_s": time.perf_counter() - t0}


# ---------------------------------------------------------------------------------------------- ray
def runtime_env() -> dict:
    """Ray runtime env of the workers: ``PYTHONPATH`` leads to this checkout (harmless when installed)."""
    import trainers

    root = str(Path(trainers.__file__).resolve().parents[1])
    paths = [root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]
    return {"env_vars": {"PYTHONPATH": os.pathsep.join(paths)}}


def _init_ray(options: Options) -> bool:
    """Connect to (or start) Ray; returns whether this call started it (and must shut it down)."""
    import ray

    if ray.is_initialized():
        return False
    if options.address:
        ray.init(address=options.address, runtime_env=runtime_env(), log_to_driver=False)
    else:
        cpus = max(os.cpu_count() or 1, options.workers or 0)
        # address="local": always a fresh embedded Ray, never a stray cluster found on this machine.
        ray.init(address="local", num_cpus=cpus, runtime_env=runtime_env(), include_dashboard=False,
                 log_to_driver=False)
    return True


def _actor_errors():
    import ray.exceptions as rex

    return tuple(e for e in (getattr(rex, "RayActorError", None), getattr(rex, "ActorUnavailableError", None),
                             getattr(rex, "ActorDiedError", None)) if e is not None)


def _run_ray(config, ctx, options: Options, state, start: int, program, shared, trial_log) -> dict[str, Any]:
    import ray

    from trainers.distributed.workers import remote_worker_class

    run_dir, logger = Path(ctx.run_dir), ctx.logger
    started = _init_ray(options)
    actors: list = []
    env = program.make_env(config, playing=False)
    try:
        n_workers = options.workers
        cpus = int(ray.cluster_resources().get("CPU", 1))
        if n_workers is None:
            n_workers = max(cpus, 1)
        deadline = time.monotonic() + (float(os.environ.get("MAS_WAIT_FOR_CPUS_S", "300")) if options.address else 0)
        while n_workers > cpus and time.monotonic() < deadline:  # worker nodes may still be joining
            time.sleep(2)
            cpus = int(ray.cluster_resources().get("CPU", 1))
        if n_workers > cpus:
            raise ConfigError(f"--workers {n_workers}: the Ray cluster has only {cpus} CPUs")
        B, _staleness = options.schedule(n_workers)
        lag = options.lag(n_workers)
        every, config_text = options.checkpoint_interval(n_workers), dump_config(config)
        master = program.master(config, env, shared)  # the master tables (never plays)
        if state is not None:
            master.load(state["learners"])
        batches = [list(range(s, min(s + B, config.trials))) for s in range(start, config.trials, B)]
        n_batches = len(batches)
        errors = _actor_errors()

        Actor = remote_worker_class(options.max_restarts)
        data = config.model_dump(mode="json")
        tag = uuid.uuid4().hex[:8]  # named actors: `ray list actors` shows them, tests find their pids
        # Each actor (a restarted one again) gets it at construction. Small (the gate's modules: ~26 KB):
        # by value, inlined in the actor's creation task; large: put once and held here for the whole run,
        # as a restart re-fetches it (Ray then warns once that restarts need it kept, ray-project/ray#53727).
        shared_ref = shared if shared is None or len(pickle.dumps(shared)) < INLINE_BYTES else ray.put(shared)
        actors = [Actor.options(name=f"mas-worker-{i}-{tag}").remote(data, shared_ref) for i in range(n_workers)]
        failures = [0] * n_workers
        suspect = [False] * n_workers
        idle = deque(range(n_workers))
        retry: deque[int] = deque()                      # batches to re-run (their worker died)
        def publish():
            """M_v for the calls, pickled once: small (the gate's tables) passed by value, inlined into each
            task (a put costs ~1 ms of driver time per version); large put once in the object store."""
            blob = pickle.dumps(program.publish(master), protocol=5)
            return blob if len(blob) < INLINE_BYTES else ray.put(blob)

        versions = {0: publish()}
        inflight: dict = {}                              # ObjectRef -> (batch, worker)
        done_results: dict[int, dict] = {}
        next_batch = merged = restarts = 0
        merge_s = apply_s = load_s = play_s = wait_s = wait_cpu_s = 0.0
        merge_cpu_s = apply_cpu_s = load_cpu_s = checkpoint_cpu_s = 0.0
        checkpoints = 0
        steady_from_s, steady_from_trial = None, 0
        returned: set[int] = set()                       # workers that have returned a batch
        t0, cpu0 = time.perf_counter(), time.thread_time()   # cpu: this thread's, the driver's own work
        logger.scalar("perf/workers", n_workers, start)

        def version_of(j: int) -> int:
            return max(0, j - lag)

        def submit(j: int, w: int) -> None:
            method = actors[w].run_batch
            if suspect[w]:  # just died: let Ray hold the call until the restarted actor is up
                method = method.options(max_task_retries=-1)
            v = version_of(j)
            inflight[method.remote(batches[j], v, versions[v])] = (j, w)

        with _bar(config, start) as bar:
            while merged < n_batches:
                while idle and (retry or (next_batch < n_batches and version_of(next_batch) <= merged)):
                    w = idle.popleft()
                    if retry:
                        submit(retry.popleft(), w)
                    else:
                        submit(next_batch, w)
                        next_batch += 1
                if not inflight:
                    raise RuntimeError("no worker left to run the remaining trials")
                tw, cw = time.perf_counter(), time.thread_time()
                ready, _ = ray.wait(list(inflight), num_returns=1)
                wait_s += time.perf_counter() - tw   # the rest of the loop is the driver's serial work
                wait_cpu_s += time.thread_time() - cw
                for ref in ready:
                    j, w = inflight.pop(ref)
                    try:
                        out = ray.get(ref)
                    except errors as err:
                        failures[w] += 1
                        restarts += 1
                        retry.append(j)
                        print(f"mas train: worker {w} died during trials {batches[j][0]}..{batches[j][-1]} "
                              f"({type(err).__name__}); re-running them", file=sys.stderr)
                        if failures[w] <= options.max_restarts:
                            suspect[w] = True
                            idle.append(w)
                        continue
                    suspect[w] = False
                    returned.add(w)
                    if steady_from_s is None and len(returned) == n_workers:
                        steady_from_s = time.perf_counter() - t0
                        steady_from_trial = sum(len(b) for b in batches[:merged])
                    load_s, play_s = load_s + out["load_s"], play_s + out["play_s"]
                    load_cpu_s += out["load_cpu_s"]
                    done_results[j] = out
                    idle.append(w)
                while merged in done_results:  # merge strictly in trial order
                    out = done_results.pop(merged)
                    tm, cm = time.perf_counter(), time.thread_time()
                    program.apply_batch(master, [experience for _trial, _rec, experience in out["results"]])
                    apply_s += time.perf_counter() - tm
                    apply_cpu_s += time.thread_time() - cm
                    merged += 1
                    versions[merged] = publish()
                    for v in [v for v in versions if v < merged - lag]:
                        del versions[v]
                    dt = time.perf_counter() - tm
                    merge_s += dt
                    merge_cpu_s += time.thread_time() - cm
                    for trial, rec, experience in out["results"]:
                        logger.write(rec, flush=False)
                        trial_log.log(logger, trial, rec, experience)
                    logger.flush()   # the batch's trials finished (were merged) together: one flush
                    first, last = batches[merged - 1][0], batches[merged - 1][-1]
                    staleness = first - (start + version_of(merged - 1) * B)  # trials missing from M_v
                    logger.scalar("perf/merge_ms", 1000 * dt / len(out["results"]), last)
                    logger.scalar("perf/staleness", staleness, last)
                    logger.scalar("perf/workers", n_workers - sum(f > options.max_restarts for f in failures), last)
                    logger.scalar("perf/restarts", restarts, last)
                    bar.update(len(out["results"]))
                    _postfix(bar, logger, last + 1 - start, t0, workers=n_workers)
                    if _due(every, first, last + 1, config.trials):
                        cc = time.thread_time()
                        _checkpoint(run_dir, config_text, options, logger, last + 1, master.export(), None, "ray",
                                    trial_log)
                        checkpoint_cpu_s += time.thread_time() - cc
                        checkpoints += 1
        # the loop's own work: not the checkpoints (every checkpoint_every trials and at the end) nor the final save
        driver_cpu_s = time.thread_time() - cpu0 - wait_cpu_s - checkpoint_cpu_s
        program.save(run_dir, config, master.export(), shared)
        return {"mode": "ray", "workers": n_workers, "trials": config.trials - start, "restarts": restarts,
                "lag": lag, "batch": B, "merge_s": merge_s, "apply_s": apply_s, "load_s": load_s,
                "play_s": play_s, "wait_s": wait_s, "steady_from_s": steady_from_s, "steady_from_trial": steady_from_trial,
                "driver_cpu_s": driver_cpu_s, "merge_cpu_s": merge_cpu_s, "apply_cpu_s": apply_cpu_s,
                "load_cpu_s": load_cpu_s, "checkpoints": checkpoints, "checkpoint_cpu_s": checkpoint_cpu_s,
                "wall_s": time.perf_counter() - t0}
    finally:
        for actor in actors:
            try:
                ray.kill(actor)
            except Exception:  # noqa: BLE001 - already dead
                pass
        env.close()
        if started:
            ray.shutdown()
