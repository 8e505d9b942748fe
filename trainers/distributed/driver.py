"""The one run loop of every algorithm: schedule batches, play them, merge in trial order, log, checkpoint.

It knows no algorithm: it is handed an :class:`trainers.algorithm.Algorithm` and drives it the same way
whether the trials are played in this process (``--workers 0``) or by Ray worker actors
(:class:`~trainers.distributed.ray_pool.RayPool`). The schedule is in :mod:`trainers.distributed.options`:
batch ``j`` is played on master version ``max(0, j - lag)`` and batches are merged strictly in trial
order (a batch that returns early waits), so a run is a deterministic function of (config, batch,
staleness), whatever the number of workers, their speed or their deaths.

In process, an algorithm's ``local`` player is its own master, learning in place as it plays (modular:
one team and one continuing action stream, the paper's single-process run); an algorithm without one
is played by a :class:`~trainers.distributed.workers.Worker` in this process on the published versions,
exactly as on Ray.

A run folder's newest checkpoint is resumed from (``mas train --resume``): its tables, RNG state and
logging windows restore the run exactly, ``metrics.jsonl`` is cut back to the checkpoint, and the run
goes on to the configured total; a checkpoint does not perturb a run, so any cadence gives the same run.
On Ray a checkpoint also holds the schedule's position (batch index, batch size, lag) and the master
versions the next batches are played on, so a run resumed on the same schedule is the uninterrupted run.
When the workers are lost for good (:class:`~trainers.distributed.ray_pool.WorkersLost`: a cluster that
lost its nodes, an embedded Ray that would not come back) the driver checkpoints what it merged and
stops with a :class:`~trainers.errors.RunError` naming ``mas train --resume RUN_DIR``.
"""

from __future__ import annotations

import pickle
import sys
import time
from collections import deque
from dataclasses import asdict
from pathlib import Path
from typing import Any

from tqdm import tqdm

from trainers.algorithm import Algorithm
from trainers.distributed import checkpoint as ckpt
from trainers.distributed.options import Options
from trainers.distributed.probe import Probe
from trainers.distributed.ray_pool import WorkersLost
from trainers.distributed.workers import Worker
from trainers.errors import ConfigError, RunError
from trainers.run_dir import OUTCOMES
from trainers.schema import dump_config


class InProcess:
    """Plays each batch at once, in this process: with the algorithm's in-place ``local`` player, or with
    a ``Worker`` on the published versions (then the driver applies the experience, as on Ray)."""

    workers = 1
    restarts = 0

    def __init__(self, play_batch):
        self._play_batch = play_batch
        self._done: list = []
        self.retry: deque[int] = deque()

    def forget(self, version: int) -> None:
        pass

    def alive(self) -> int:
        return 1

    def idle(self) -> bool:
        return not self._done

    def busy(self) -> bool:
        return bool(self._done)

    def submit(self, j: int, trials: list[int], version: int, published) -> None:
        self._done.append((j, 0, self._play_batch(trials, version, published)))

    def collect(self) -> list:
        done, self._done = self._done, []
        return done

    def close(self) -> None:
        pass


class Run:
    """One training run; ``train`` makes and runs it."""

    def __init__(self, algorithm: Algorithm, config, ctx, options: Options, probe: Probe, starting=None):
        self.algorithm, self.config, self.options, self.probe = algorithm, config, options, probe
        self.starting = starting  # Ray being started in the background (ray_pool.Starting), or None
        self.run_dir, self.logger = Path(ctx.run_dir), ctx.logger
        self.config_text = dump_config(config)
        self.state, self.start = self._resume()

    def _resume(self) -> tuple[dict | None, int]:
        state = ckpt.latest_checkpoint(self.run_dir)
        if state is None:
            ckpt.truncate_metrics(self.run_dir, 0)  # a resumed run killed before its first checkpoint starts over
            return None, 0
        if state["config"] != self.config_text:
            raise ConfigError(f"{self.run_dir}: config.yaml differs from the config its checkpoint was made with")
        ckpt.truncate_metrics(self.run_dir, int(state["metrics_offset"]))
        ckpt.restore_logger(self.logger, state["logger"])
        return state, int(state["trials"])

    # ---------------------------------------------------------------------------------- placement
    def _place(self, workers: int | None, shared: Any):
        """(backend, master, in_place): who plays, and the learned state the driver keeps."""
        algorithm, config = self.algorithm, self.config
        if workers == 0:
            env = algorithm.make_env(config, playing=True)
            self._closers.append(env.close)
            local = algorithm.local(config, env, shared)
            if local is not None:
                return InProcess(lambda trials, v, blob: {"results": [local.play(env, k) for k in trials]}), local, True
            worker = Worker(algorithm, config.model_dump(mode="json"), shared)
            self._closers.append(worker.close)
            backend = InProcess(worker.run_batch)
        else:
            from trainers.distributed.ray_pool import RayPool

            backend = RayPool(algorithm, config, shared, self.options, workers, self.starting)
            self.starting = None
        self._closers.append(backend.close)
        env = algorithm.make_env(config, playing=False)
        self._closers.append(env.close)
        self._scratch = lambda: algorithm.master(config, env, shared)  # a master to convert versions with
        return backend, algorithm.master(config, env, shared), False

    # ---------------------------------------------------------------------------------------- run
    def run(self) -> dict[str, Any]:
        algorithm, config, options = self.algorithm, self.config, self.options
        if self.state is not None:
            print(f"mas train: resuming {self.run_dir} at trial {self.start} of {config.trials}", file=sys.stderr)
        shared = algorithm.setup(config, self.run_dir)  # once, in the driver (gate: the behaviour modules)
        self.trial_log = algorithm.trial_log(config)
        if self.state is not None:
            self.trial_log.restore(self.state.get("trial_log"))
        workers = options.workers if options.workers is not None else algorithm.default_workers
        self._closers: list = []
        try:
            backend, master, in_place = self._place(workers, shared)
            return self._loop(backend, master, in_place, shared, workers)
        finally:
            for close in reversed(self._closers):
                close()
            if self.starting is not None:  # started for a run that did not get to use it
                self.starting.close()

    def _loop(self, backend, master, in_place: bool, shared, workers) -> dict[str, Any]:
        algorithm, config, options, logger, probe = self.algorithm, self.config, self.options, self.logger, self.probe
        n = 0 if workers == 0 else backend.workers
        batch, staleness = options.schedule(n, algorithm.learns_while_playing)
        lag = options.lag(n, algorithm.learns_while_playing)
        self.every = options.checkpoint_interval(n)
        if self.state is not None:
            master.load(self.state["learners"])
            if in_place and self.state.get("rng") is not None:
                master.set_rng_state(self.state["rng"])
        # batch j (counted from the run's first trial when the checkpoint holds the schedule's position)
        # is trials base + j*batch.. and is played on master version max(0, j - lag)
        j0, versions = self._schedule_position(batch, lag, in_place)
        base = self.start - j0 * batch
        starts = range(self.start, config.trials, batch)
        batches = {j0 + i: list(range(s, min(s + batch, config.trials))) for i, s in enumerate(starts)}
        end = j0 + len(batches)
        if not in_place and not versions:
            versions = {max(0, j0 - lag): self._publish(master)}
        done: dict[int, list] = {}
        next_batch = merged = j0
        self.position = (batch, lag, versions)
        self.merged_trials = self.start
        t0 = time.perf_counter()
        probe.event("started", workers=backend.workers)
        logger.scalar("perf/workers", n, self.start)
        if workers == 0:   # on Ray: per merged batch (_log)
            logger.scalar("perf/staleness", 0, self.start)
        with tqdm(total=config.trials, initial=self.start, desc=f"{config.game.name} {config.experiment}",
                  unit="trial", disable=None) as bar:
            while merged < end:
                try:
                    while backend.idle() and (backend.retry or (next_batch < end and next_batch - lag <= merged)):
                        if backend.retry:
                            j = backend.retry.popleft()
                        else:
                            j, next_batch = next_batch, next_batch + 1
                        v = max(0, j - lag)
                        backend.submit(j, batches[j], v, versions.get(v))
                    with probe.span("wait"):
                        returned = backend.collect()
                except WorkersLost as lost:
                    raise self._stop(lost, master, in_place, workers, merged) from None
                for j, w, out in returned:
                    done[j] = out["results"]
                    probe.event("returned", worker=w, merged_trials=sum(map(len, (batches[i] for i in range(j0, merged)))),
                                **{k: v for k, v in out.items() if k.endswith("_s")})
                while merged in done:  # merge strictly in trial order
                    results = done.pop(merged)
                    tm = time.perf_counter()
                    learned = None
                    if not in_place:
                        with probe.span("apply"):
                            learned = algorithm.apply_batch(master, [experience for _t, _r, experience in results])
                        with probe.span("publish"):
                            versions[merged + 1] = self._publish(master)
                            for v in [v for v in versions if v < merged + 1 - lag]:
                                del versions[v]
                                backend.forget(v)
                    merged += 1
                    self.merged_trials = results[-1][0] + 1
                    merge_s = time.perf_counter() - tm
                    with probe.span("log"):
                        self._log(results, backend, merge_s, first_version=base + max(0, merged - 1 - lag) * batch,
                                  remote=workers != 0, learned=learned)
                    bar.update(len(results))
                    bar.set_postfix(success_50=f"{logger.recent_rate():.0%}",
                                    eps=f"{(results[-1][0] + 1 - self.start) / max(time.perf_counter() - t0, 1e-9):.1f}",
                                    refresh=False)
                    first, last = results[0][0], results[-1][0]
                    every = config.logging.eval_every
                    if every and (last + 1) // every > first // every:
                        with probe.span("eval"):
                            self._evaluate(master, shared, last)
                    if _due(self.every, first, last + 1, config.trials):
                        with probe.span("checkpoint"):
                            self._checkpoint(last + 1, master, in_place, "in-process" if workers == 0 else "ray",
                                             merged)
        probe.event("merged_all")
        if in_place:
            master.finish(logger, config.trials)
        algorithm.save(self.run_dir, config, master.export(), shared)
        return {"mode": "in-process" if workers == 0 else "ray", "workers": n, "trials": config.trials - self.start,
                "restarts": backend.restarts, "ray_restarts": getattr(backend, "ray_restarts", 0), "lag": lag,
                "batch": batch, "staleness": staleness, "wall_s": time.perf_counter() - t0}

    def _schedule_position(self, batch: int, lag: int, in_place: bool) -> tuple[int, dict]:
        """(index of the first batch to play, the published versions it needs) from the resumed
        checkpoint when it was made on this schedule; else (0, none yet): batches counted from here."""
        saved = (self.state or {}).get("schedule")
        if in_place or saved is None:
            return 0, {}
        if (saved["batch"], saved["lag"]) != (batch, lag):
            print(f"mas train: resuming at batch {batch}, lag {lag} (the run was at batch {saved['batch']}, lag "
                  f"{saved['lag']}): it goes on, but not as the uninterrupted run would", file=sys.stderr)
            return 0, {}
        scratch, versions = self._scratch(), {}
        for v, snapshot in self.state["published"]:  # plain snapshots: a master of each, published again
            scratch.load(snapshot)
            versions[int(v)] = self._publish(scratch)
        return int(saved["batches"]), versions

    def _stop(self, lost: Exception, master, in_place: bool, workers, merged: int) -> RunError:
        """The workers are gone for good: checkpoint what was merged; the error names the way back."""
        trials = self.merged_trials
        self._checkpoint(trials, master, in_place, "ray", merged)
        return RunError(f"{lost}; the {trials} merged trials of {self.config.trials} are checkpointed: continue "
                        f"with `mas train --resume {self.run_dir}`")

    def _plain(self, versions: dict[int, bytes]) -> list:
        """``[[version, snapshot], ...]`` of the published versions (a master loads what players load, so
        a scratch one turns each into its plain ``export()``, which a checkpoint can hold)."""
        scratch, out = self._scratch(), []
        for v in sorted(versions):
            scratch.load(pickle.loads(versions[v]))
            out.append([v, scratch.export()])
        return out

    def _publish(self, master) -> bytes:
        """Master version for the players, pickled once (in-band: a player's unpickled arrays are its own)."""
        return pickle.dumps(self.algorithm.publish(master), protocol=5)

    def _log(self, results: list, backend, merge_s: float, first_version: int, remote: bool,
             learned: list | None = None) -> None:
        """Each trial's record and trial log, and its learner scalars (``learned``: what ``apply_batch``
        returned, one dict or None per trial) as ``train/<key>`` when the logger's scalars are due."""
        logger = self.logger
        for i, (trial, rec, experience) in enumerate(results):
            logger.write(rec, flush=False)
            self.trial_log.log(logger, trial, rec, experience)
            scalars = learned[i] if learned else None
            if scalars and logger.scalars_due:
                for key, value in scalars.items():
                    logger.scalar(f"train/{key}", value, trial)
        logger.flush()   # the batch's trials finished (were merged) together: one flush
        if remote:
            first, last = results[0][0], results[-1][0]
            seen = first if self.algorithm.learns_while_playing else last
            logger.scalar("perf/merge_ms", 1000 * merge_s / len(results), last)
            logger.scalar("perf/staleness", seen - (self.start + first_version), last)
            logger.scalar("perf/workers", backend.alive(), last)
            logger.scalar("perf/restarts", backend.restarts, last)

    def _evaluate(self, master, shared, step: int) -> None:
        """A greedy evaluation of the master now (learning off): the ``eval/`` scalars at ``step``."""
        config, logger = self.config, self.logger
        out = self.algorithm.play_evaluation(config, master.export(), shared, trials=config.logging.eval_trials,
                                             epsilon=0.0, restrict={}, seed=config.seed)["trials"]
        for outcome in OUTCOMES:
            logger.scalar(f"eval/{outcome}_rate", sum(r["outcome"] == outcome for r in out) / len(out), step)
        logger.scalar("eval/passes", sum(r["passes"] for r in out) / len(out), step)

    def _checkpoint(self, trials: int, master, in_place: bool, mode: str, merged: int) -> Path:
        """A checkpoint of the master at ``trials`` merged trials (``merged``: the next batch's index). A
        snapshot restores the tables exactly (``ModularAgent``: the sweep queue, argmax table and entry
        order too), so the run goes on with its live tables: a run killed and resumed ends identical to an
        uninterrupted one."""
        options = self.options
        batch, lag, versions = self.position
        schedule = None if in_place else {"batch": batch, "lag": lag, "batches": merged}
        return ckpt.save_checkpoint(self.run_dir, {
            "schedule": schedule, "published": None if in_place else self._plain(versions),
            "trials": trials, "learners": master.export(), "rng": master.rng_state() if in_place else None,
            "mode": mode, "trial_log": self.trial_log.state(), "metrics_offset": ckpt.metrics_offset(self.run_dir),
            "logger": ckpt.logger_state(self.logger), "config": self.config_text, "options": asdict(options)},
            keep=options.keep)


def _due(every: int, before: int, after: int, total: int) -> bool:
    """A checkpoint is due when the merged-trial count crosses a multiple of ``every`` (or ends)."""
    if after >= total:
        return True
    return every > 0 and after // every > before // every


def train(algorithm: Algorithm, config, ctx, options: Options | None = None, probe: Probe | None = None,
          starting=None) -> dict:
    """Train ``config`` with ``algorithm`` into ``ctx.run_dir`` (resuming from its newest checkpoint if it
    has one; ``starting``: Ray already being started, :func:`~trainers.distributed.ray_pool.start_in_background`).
    Returns ``{"mode", "workers", "trials", "restarts", "ray_restarts", "lag", "batch", "staleness", "wall_s"}``."""
    return Run(algorithm, config, ctx, options or Options(), probe or Probe(), starting).run()
