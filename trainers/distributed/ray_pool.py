"""The Ray side of a run: starting or joining Ray, the worker actors, and surviving their deaths.

``RayPool`` hands batches to idle worker actors and gives back the batches that completed. A worker
whose process dies is restarted by Ray (``max_restarts``; it gets the algorithm's ``shared`` object
again, which the pool holds for the whole run) and the batch it was playing is queued to run again with
the same version and trials (``retry``); the driver merges each batch once (by batch index), so every
trial is played to completion and logged exactly once. Workers are managed here, not by
``ray.util.ActorPool`` (which drops a restarted actor).

A node can die too (its raylet, or a Ray process the raylet shares its fate with, such as the dashboard
agent): every actor on it dies and Ray cannot restart them there. The embedded Ray is then shut down and
started again (up to ``max_restarts`` times), new actors are made and the batches in flight re-run: the
run goes on as if nothing happened. A cluster joined with ``--address`` is not ours to restart: a worker
whose node is gone is dropped once the cluster has no CPU left for it, and when no worker is left the
pool raises :class:`WorkersLost`, on which the driver checkpoints what it merged and stops. A worker
whose construction fails (:meth:`RemoteWorker.ready`) stops the run at once with that worker's own error.

The embedded Ray starts lean (:data:`LEAN_SYSTEM_CONFIG`): no dashboard (``--dashboard`` asks for one),
no usage stats, no metrics collection, task events or event stats, and it may be started in a thread
(:func:`start_in_background`) while the driver loads the config, TensorBoard and the algorithm's setup.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
import time
import uuid
from collections import deque
from pathlib import Path
from typing import Any, Optional

from trainers.distributed.options import Options
from trainers.distributed.workers import pack, remote_worker_class
from trainers.errors import ConfigError, RunError

INLINE_BYTES = 64 * 1024  # below Ray's 100 KB limit for arguments inlined into a task
WAIT_S = 1.0              # longest wait for a batch before the pool looks at its node again
# Ray's own bookkeeping that a run never reads: each costs the embedded node's processes CPU time on
# a machine whose cores the workers need. The health check finds a dead raylet in ~5 s instead of ~30 s.
LEAN_SYSTEM_CONFIG = {"enable_metrics_collection": False, "task_events_report_interval_ms": 0,
                      "event_stats": False, "enable_timeline": False, "health_check_period_ms": 1000,
                      "health_check_failure_threshold": 5}


class WorkersLost(Exception):
    """No worker is left to play the remaining trials (the message says why)."""


class WorkerSetupError(RunError):
    """A worker's construction failed; the message is its own error (``mas`` exits 1)."""


class WorkerConfigError(ConfigError):
    """A worker's construction failed on the user's config or plug-in (``mas`` exits 2)."""


def runtime_env() -> dict:
    """Ray runtime env of the workers: ``PYTHONPATH`` leads to this checkout (harmless when installed)."""
    root = str(Path(__file__).resolve().parents[2])
    paths = [root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]
    return {"env_vars": {"PYTHONPATH": os.pathsep.join(paths)}}


class _QuietThreadInit(logging.Filter):
    """ray.init in a thread warns that it cannot set a SIGTERM handler: the driver's main thread keeps its own."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "SIGTERM handler is not set" not in record.getMessage()


def init_ray(options: Options, cpus: Optional[int] = None) -> bool:
    """Connect to (or start) Ray; returns whether this call started it (and must shut it down). The
    embedded Ray gets ``cpus`` CPUs (default: this machine's, at least the workers asked)."""
    import ray

    if ray.is_initialized():
        return False
    if options.address:
        ray.init(address=options.address, runtime_env=runtime_env(), log_to_driver=False)
        return True
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # the embedded Ray reports nothing home
    cpus = cpus or max(os.cpu_count() or 1, options.workers or 0)
    quiet = _QuietThreadInit()
    logging.getLogger("ray._private.worker").addFilter(quiet)
    try:
        # address="local": always a fresh embedded Ray, never a stray cluster found on this machine.
        ray.init(address="local", num_cpus=cpus, runtime_env=runtime_env(), include_dashboard=options.dashboard,
                 log_to_driver=False, _system_config=LEAN_SYSTEM_CONFIG)
    finally:
        logging.getLogger("ray._private.worker").removeFilter(quiet)
    return True


class Starting:
    """Ray being started (or joined) in a thread; :meth:`result` waits and returns ``init_ray``'s answer.

    The thread lives on until :meth:`release`: Ray ties its processes' lives to the thread that started
    them (a parent-death signal, which Linux sends when that thread ends), so it may end only once Ray
    is shut down."""

    def __init__(self, options: Options):
        self._started: Optional[bool] = None
        self._error: Optional[BaseException] = None
        self._up, self._done = threading.Event(), threading.Event()
        self._thread = threading.Thread(target=self._run, args=(options,), name="mas-ray-start", daemon=True)
        self._thread.start()

    def _run(self, options: Options) -> None:
        try:
            self._started = init_ray(options)
        except BaseException as err:  # noqa: BLE001 - re-raised in the driver's thread by result()
            self._error = err
        self._up.set()
        self._done.wait()

    def result(self) -> bool:
        self._up.wait()
        if self._error is not None:
            raise self._error
        return bool(self._started)

    def release(self) -> None:
        """Ray is shut down: the thread may end."""
        self._done.set()

    def close(self) -> None:
        """Shut a Ray this started down (a run that never got to use it)."""
        try:
            started = self.result()
        except BaseException:  # noqa: BLE001 - it never started; the run reports its own error
            started = False
        if started:
            import ray

            ray.shutdown()
        self.release()


def start_in_background(options: Options) -> Starting:
    return Starting(options)


def _actor_errors() -> tuple:
    import ray.exceptions as rex

    return tuple(e for e in (getattr(rex, "RayActorError", None), getattr(rex, "ActorUnavailableError", None),
                             getattr(rex, "ActorDiedError", None)) if e is not None)


class RayPool:
    """``workers`` Ray actors playing batches (``None``: one per CPU of the cluster)."""

    def __init__(self, algorithm, config, shared: Any, options: Options, workers: Optional[int],
                 starting: Optional[Starting] = None):
        import ray

        self._ray = ray
        self.options = options
        self._starting = starting
        self.started = starting.result() if starting is not None else init_ray(options)
        self.actors: list = []
        self.restarts = 0          # worker deaths
        self.ray_restarts = 0      # embedded Ray started again after its node died
        self._errors = _actor_errors()
        self._task_error = ray.exceptions.RayTaskError
        self._algorithm, self._data = pack(algorithm), config.model_dump(mode="json")
        self._shared_blob = None if shared is None else pack(shared)
        try:
            self.workers = self._size(workers)
            self._spawn()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------------------- actors
    def _size(self, workers: Optional[int]) -> int:
        cpus = int(self._ray.cluster_resources().get("CPU", 1))
        n = max(cpus, 1) if workers is None else workers
        wait_s = float(os.environ.get("MAS_WAIT_FOR_CPUS_S", "300")) if self.options.address else 0.0
        deadline = time.monotonic() + wait_s
        while n > cpus and time.monotonic() < deadline:  # worker nodes may still be joining
            time.sleep(2)
            cpus = int(self._ray.cluster_resources().get("CPU", 1))
        if n > cpus:
            raise ConfigError(f"--workers {n}: the Ray cluster has only {cpus} CPUs")
        return n

    def _spawn(self) -> None:
        """The actors, their construction checked; the state of a fresh pool."""
        ray = self._ray
        Actor = remote_worker_class(self.options.max_restarts)
        tag = uuid.uuid4().hex[:8]  # named actors: `ray list actors` shows them, tests find their pids
        # Each actor (a restarted one again) gets `shared` at construction. Small: by value, inlined in
        # the creation task; large: put once and held here for the whole run, as a restart re-fetches it.
        blob = self._shared_blob
        self._shared = blob if blob is None or len(blob) < INLINE_BYTES else ray.put(blob)
        self.actors = [Actor.options(name=f"mas-worker-{i}-{tag}").remote(self._algorithm, self._data, self._shared)
                       for i in range(self.workers)]
        self.failures = [0] * self.workers
        self._suspect = [False] * self.workers
        self._refs: dict[int, Any] = {}          # version -> object ref of a large published version
        self._inflight: dict = {}                # ObjectRef -> (batch, worker, trials)
        if not hasattr(self, "retry"):
            self.retry: deque[int] = deque()     # batches to re-run (their worker died)
        self._check_ready([a.ready.remote() for a in self.actors])
        self._idle = deque(range(self.workers))

    def _check_ready(self, refs: list) -> None:
        """Wait for the actors' construction; a failed one stops the run with its own error."""
        pending = list(refs)
        while pending:
            ready, pending = self._ray.wait(pending, num_returns=len(pending), timeout=WAIT_S)
            for ref in ready:
                try:
                    failure = self._ray.get(ref)
                except self._errors:
                    continue  # died while starting: Ray restarts it, a batch sent to it waits for it
                if failure is not None:
                    raise _setup_error(failure)
            if pending and self._node_lost():
                raise WorkersLost("the Ray node died while the workers were starting")

    def _node_lost(self) -> bool:
        """Whether the nodes our workers need are gone: the embedded Ray's one node, or every node of the
        cluster with a CPU (or its head: the cluster cannot be asked)."""
        try:
            return not any(node.get("Alive") and node.get("Resources", {}).get("CPU", 0) > 0
                           for node in self._ray.nodes())
        except Exception:  # noqa: BLE001 - the GCS itself is gone
            return True

    def _restart_ray(self, why: str) -> None:
        """A fresh embedded Ray and fresh actors; the batches in flight go to ``retry`` (lowest first)."""
        lost = sorted(j for j, _w, _t in self._inflight.values())
        if self.options.address or not self.started or self.ray_restarts >= self.options.max_restarts:
            raise WorkersLost(why)
        self.ray_restarts += 1
        trials = sorted(t for _j, _w, ts in self._inflight.values() for t in ts)
        again = f"; re-running trials {trials[0]}..{trials[-1]}" if trials else ""
        print(f"mas train: {why}; starting the embedded Ray again ({self.ray_restarts} of "
              f"{self.options.max_restarts}){again}", file=sys.stderr)
        self.retry = deque(sorted(set(self.retry) | set(lost)))
        self._inflight = {}
        self.actors = []
        self._ray.shutdown()
        if self._starting is not None:
            self._starting.release()
            self._starting = None
        try:
            self.started = init_ray(self.options)
            self._spawn()
        except (WorkerSetupError, WorkerConfigError, WorkersLost):
            raise
        except Exception as err:  # noqa: BLE001 - reported as the reason the run stops
            raise WorkersLost(f"{why}, and the embedded Ray did not start again ({type(err).__name__}: {err})") from None

    # -------------------------------------------------------------------------------- batches
    def alive(self) -> int:
        return self.workers - sum(f > self.options.max_restarts for f in self.failures)

    def idle(self) -> bool:
        return bool(self._idle)

    def submit(self, j: int, trials: list[int], version: int, published: bytes) -> None:
        """Batch ``j`` on version ``version`` (``published``: its bytes; small by value, inlined into each
        call, large put once in the object store and held until :meth:`forget`)."""
        w = self._idle.popleft()
        method = self.actors[w].run_batch
        if self._suspect[w]:  # just died: let Ray hold the call until the restarted actor is up
            method = method.options(max_task_retries=-1)
        handle = published
        if len(published) >= INLINE_BYTES:
            handle = self._refs.get(version)
            if handle is None:
                handle = self._refs[version] = self._ray.put(published)
        self._inflight[method.remote(trials, version, handle)] = (j, w, trials)

    def forget(self, version: int) -> None:
        """No batch is to be played on ``version`` any more."""
        self._refs.pop(version, None)

    def busy(self) -> bool:
        return bool(self._inflight) or bool(self.retry)

    def collect(self) -> list[tuple[int, int, dict]]:
        """Wait for a batch; returns the completed ``(batch, worker, output)`` (a failed batch goes to ``retry``)."""
        if not self._inflight:
            if self.alive() == 0:
                self._lost("every worker died more than --max-restarts times")
            return []
        ready, _ = self._ray.wait(list(self._inflight), num_returns=1, timeout=WAIT_S)
        if not ready:
            if self._node_lost():
                self._lost("the Ray node died")
            return []
        done, died = [], False
        for ref in ready:
            j, w, trials = self._inflight.pop(ref)
            try:
                out = self._ray.get(ref)
            except self._errors as err:
                died = True
                self.failures[w] += 1
                self.restarts += 1
                self.retry.append(j)
                print(f"mas train: worker {w} died during trials {trials[0]}..{trials[-1]} ({type(err).__name__}); "
                      "re-running them", file=sys.stderr)
                if self.failures[w] <= self.options.max_restarts and self._cpus_for_restart():
                    self._suspect[w] = True
                    self._idle.append(w)
                else:
                    self.failures[w] = self.options.max_restarts + 1
                continue
            except self._task_error:
                failure = self._failure_of(w)  # a restarted worker that could not be built again?
                if failure is not None:
                    raise _setup_error(failure) from None
                raise
            self._suspect[w] = False
            self._idle.append(w)
            done.append((j, w, out))
        if died and self._node_lost():
            self._lost("the Ray node died")
        return done

    def _failure_of(self, w: int) -> Optional[dict]:
        try:
            return self._ray.get(self.actors[w].ready.remote(), timeout=60)
        except Exception:  # noqa: BLE001 - it cannot even say
            return None

    def _cpus_for_restart(self) -> bool:
        """Whether a dead worker can come back: on a cluster, only while it still has a CPU for each."""
        if not self.options.address:
            return True
        try:
            return int(self._ray.cluster_resources().get("CPU", 0)) >= self.alive()
        except Exception:  # noqa: BLE001 - the GCS itself is gone
            return False

    def _lost(self, why: str) -> None:
        self.retry = deque(sorted(set(self.retry) | {j for j, _w, _t in self._inflight.values()}))
        if self.options.address:
            raise WorkersLost(f"{why} (cluster {self.options.address})")
        self._restart_ray(why)

    def close(self) -> None:
        for actor in self.actors:
            try:
                self._ray.kill(actor)
            except Exception:  # noqa: BLE001 - already dead
                pass
        self.actors = []
        if self.started:
            self._ray.shutdown()
            self.started = False
        if self._starting is not None:
            self._starting.release()
            self._starting = None


def _setup_error(failure: dict) -> Exception:
    where = f" (at {failure['where']})" if failure.get("where") else ""
    text = f"a Ray worker could not be constructed: {failure['type']}: {failure['message']}{where}"
    return WorkerConfigError(text) if failure["user"] else WorkerSetupError(text)
