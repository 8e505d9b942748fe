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
from trainers.distributed.workers import Worker
from trainers.errors import ConfigError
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

    def handle(self, blob):
        return blob

    def alive(self) -> int:
        return 1

    def idle(self) -> bool:
        return not self._done

    def busy(self) -> bool:
        return bool(self._done)

    def submit(self, j: int, trials: list[int], version: int, handle) -> None:
        self._done.append((j, 0, self._play_batch(trials, version, handle)))

    def collect(self) -> list:
        done, self._done = self._done, []
        return done

    def close(self) -> None:
        pass


class Run:
    """One training run; ``train`` makes and runs it."""

    def __init__(self, algorithm: Algorithm, config, ctx, options: Options, probe: Probe):
        self.algorithm, self.config, self.options, self.probe = algorithm, config, options, probe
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

            backend = RayPool(algorithm, config, shared, self.options, workers)
        self._closers.append(backend.close)
        env = algorithm.make_env(config, playing=False)
        self._closers.append(env.close)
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
        starts = range(self.start, config.trials, batch)
        batches = [list(range(s, min(s + batch, config.trials))) for s in starts]
        versions = {} if in_place else {0: self._publish(backend, master)}
        done: dict[int, list] = {}
        next_batch = merged = 0
        t0 = time.perf_counter()
        probe.event("started", workers=backend.workers)
        logger.scalar("perf/workers", n, self.start)
        if workers == 0:   # on Ray: per merged batch (_log)
            logger.scalar("perf/staleness", 0, self.start)
        with tqdm(total=config.trials, initial=self.start, desc=f"{config.game.name} {config.experiment}",
                  unit="trial", disable=None) as bar:
            while merged < len(batches):
                while backend.idle() and (backend.retry or (next_batch < len(batches) and next_batch - lag <= merged)):
                    if backend.retry:
                        j = backend.retry.popleft()
                    else:
                        j, next_batch = next_batch, next_batch + 1
                    v = max(0, j - lag)
                    backend.submit(j, batches[j], v, versions.get(v))
                if not backend.busy():
                    raise RuntimeError("no worker left to run the remaining trials")
                with probe.span("wait"):
                    for j, w, out in backend.collect():
                        done[j] = out["results"]
                        probe.event("returned", worker=w, merged_trials=sum(map(len, batches[:merged])),
                                    **{k: v for k, v in out.items() if k.endswith("_s")})
                while merged in done:  # merge strictly in trial order
                    results = done.pop(merged)
                    tm = time.perf_counter()
                    if not in_place:
                        with probe.span("apply"):
                            algorithm.apply_batch(master, [experience for _t, _r, experience in results])
                        with probe.span("publish"):
                            versions[merged + 1] = self._publish(backend, master)
                            for v in [v for v in versions if v < merged + 1 - lag]:
                                del versions[v]
                    merged += 1
                    merge_s = time.perf_counter() - tm
                    with probe.span("log"):
                        self._log(results, backend, merge_s, first_version=max(0, merged - 1 - lag) * batch,
                                  remote=workers != 0)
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
                            self._checkpoint(last + 1, master, in_place, "in-process" if workers == 0 else "ray")
        probe.event("merged_all")
        if in_place:
            master.finish(logger, config.trials)
        algorithm.save(self.run_dir, config, master.export(), shared)
        return {"mode": "in-process" if workers == 0 else "ray", "workers": n, "trials": config.trials - self.start,
                "restarts": backend.restarts, "lag": lag, "batch": batch, "staleness": staleness,
                "wall_s": time.perf_counter() - t0}

    def _publish(self, backend, master):
        """Master version for the players, pickled once (in-band: a player's unpickled arrays are its own)."""
        return backend.handle(pickle.dumps(self.algorithm.publish(master), protocol=5))

    def _log(self, results: list, backend, merge_s: float, first_version: int, remote: bool) -> None:
        logger = self.logger
        for trial, rec, experience in results:
            logger.write(rec, flush=False)
            self.trial_log.log(logger, trial, rec, experience)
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

    def _checkpoint(self, trials: int, master, in_place: bool, mode: str) -> Path:
        """A checkpoint of the master at ``trials`` merged trials. A snapshot restores the tables exactly
        (``ModularAgent``: the sweep queue, argmax table and entry order too), so the run goes on with its
        live tables: a run killed and resumed ends identical to an uninterrupted one."""
        options = self.options
        return ckpt.save_checkpoint(self.run_dir, {
            "trials": trials, "learners": master.export(), "rng": master.rng_state() if in_place else None,
            "mode": mode, "trial_log": self.trial_log.state(), "metrics_offset": ckpt.metrics_offset(self.run_dir),
            "logger": ckpt.logger_state(self.logger), "config": self.config_text, "options": asdict(options)},
            keep=options.keep)


def _due(every: int, before: int, after: int, total: int) -> bool:
    """A checkpoint is due when the merged-trial count crosses a multiple of ``every`` (or ends)."""
    if after >= total:
        return True
    return every > 0 and after // every > before // every


def train(algorithm: Algorithm, config, ctx, options: Options | None = None, probe: Probe | None = None) -> dict:
    """Train ``config`` with ``algorithm`` into ``ctx.run_dir`` (resuming from its newest checkpoint if it
    has one). Returns ``{"mode", "workers", "trials", "restarts", "lag", "batch", "staleness", "wall_s"}``."""
    return Run(algorithm, config, ctx, options or Options(), probe or Probe()).run()
