"""Distributed training on a local Ray (2 CPUs): the result does not depend on the worker count, the
staleness bound holds, a SIGKILLed worker is restarted and its trials re-run exactly once."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

import mas  # noqa: E402
from trainers.config import load_config  # noqa: E402
from trainers.distributed import Options, train as train_run  # noqa: E402
from trainers.distributed.probe import TimingProbe  # noqa: E402
from trainers.distributed.ray_pool import runtime_env  # noqa: E402
from trainers.registry import get_algo  # noqa: E402
from trainers.run_dir import MetricsLogger, RunContext, make_run_dir  # noqa: E402

from tests.test_distributed import CFG, ROOT, TINY, records, same  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=runtime_env())
    yield
    ray.shutdown()


class Logger(MetricsLogger):
    """MetricsLogger that also keeps the scalars it was given."""

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.scalars: list[tuple[str, float, int]] = []

    def scalar(self, tag, value, step):
        self.scalars.append((tag, float(value), step))
        super().scalar(tag, value, step)


def train(run: Path, trials: int, options: Options, extra=(), probe=None) -> tuple[dict, Logger]:
    config = load_config(CFG, [f"trials={trials}", *TINY, *extra])
    make_run_dir(config, run)
    with Logger(run, tensorboard=False) as logger:
        return train_run(get_algo("modular"), config, RunContext(run, logger), options, probe=probe), logger


def _scaling_benchmark():
    import importlib.util

    spec = importlib.util.spec_from_file_location("scaling", ROOT / "benchmarks" / "scaling.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_scaling_benchmarks_in_process_baseline_plays_the_ray_runs_trials():
    """benchmarks/scaling.py divides episodes/s of 2 Ray workers by those of its in-process replica of
    their schedule: that is a ratio of the same work only if the replica plays the same trials."""
    scaling = _scaling_benchmark()
    cfg, trials, batch = Path(CFG), 15, 3
    replica = scaling.train_in_process(cfg, trials, batch, sets=TINY)
    two = scaling.train(cfg, trials, Options(workers=2, batch=batch, max_staleness=batch, checkpoint_every=0),
                        sets=TINY)
    strip = lambda recs: [{k: v for k, v in rec.items() if k != "wall_s"} for rec in recs]  # noqa: E731
    assert [r["trial"] for r in replica["records"]] == list(range(trials))
    assert strip(replica["records"]) == strip(two["records"])
    assert max(r["passer_0"]["n_modules"] for r in replica["records"]) == 2  # module assignment replayed too
    # a replica at another staleness plays other episodes (the comparison would fail if it ignored the lag)
    assert strip(scaling.train_in_process(cfg, trials, 1, sets=TINY)["records"]) != strip(replica["records"])


def test_worker_count_does_not_change_the_result(tmp_path):
    """Same batch and staleness bound: 1 and 2 workers give the same tables and metrics, to the bit."""
    probes = TimingProbe(), TimingProbe()
    one, _ = train(tmp_path / "one", 18, Options(workers=1, batch=3, max_staleness=3, checkpoint_every=9),
                   probe=probes[0])
    two, log = train(tmp_path / "two", 18, Options(workers=2, batch=3, max_staleness=3, checkpoint_every=9),
                     probe=probes[1])
    assert one["mode"] == two["mode"] == "ray" and one["lag"] == two["lag"] == 1
    assert [r["trial"] for r in records(tmp_path / "two")] == list(range(18))
    assert records(tmp_path / "one") == records(tmp_path / "two")
    assert same(mas.load(tmp_path / "one" / "tables.mas"), mas.load(tmp_path / "two" / "tables.mas"))
    staleness = [v for tag, v, _ in log.scalars if tag == "perf/staleness"]
    assert max(staleness) == 3 and len(staleness) == 6  # one per batch, never above max_staleness
    tags = {tag for tag, _, _ in log.scalars}
    assert {"perf/workers", "perf/merge_ms", "perf/staleness"} <= tags
    # the steady state (benchmarks/scaling.py) starts once every worker has returned a batch: with two
    # workers at most one batch can be merged by then (the second is the other worker's, or in flight)
    p1, p2 = probes
    assert p1.steady_from_trial == 0 and 0 <= p2.steady_from_trial <= 3
    assert 0 < p2.steady_from_s < two["wall_s"]
    # the benchmark's accounting: checkpoints at 9 and 18 are counted apart from the loop's own CPU time,
    # the master's replay and each version's publication are timed, and each worker's load
    assert p2.count["checkpoint"] == 2 and p2.cpu["checkpoint"] > 0 and p2.driver_cpu_s > 0
    assert p2.cpu["apply"] > 0 and p2.count["publish"] == 6 and p2.totals["load_cpu_s"] > 0


def test_outcomes_match_the_sequential_schedule_within_noise(tmp_path):
    """N=1 (sequential: staleness 0) vs N=2 (default bound: one batch) on the same seed, a random-side
    interceptor: the outcome distributions agree within a tolerance (small trial counts: coarse)."""
    extra = ["game.options.interceptor=random"]
    seq, _ = train(tmp_path / "seq", 32, Options(workers=1, batch=4), extra)
    par, log = train(tmp_path / "par", 32, Options(workers=2, batch=4), extra)
    assert seq["lag"] == 0 and par["lag"] == 1
    a, b = records(tmp_path / "seq"), records(tmp_path / "par")
    assert [r["trial"] for r in b] == list(range(32))
    for outcome in ("success", "failure", "draw"):
        ra = sum(r["outcome"] == outcome for r in a) / len(a)
        rb = sum(r["outcome"] == outcome for r in b) / len(b)
        assert abs(ra - rb) <= 0.25, (outcome, ra, rb)
    assert [r["trial"] for r in a[:4]] == [0, 1, 2, 3]
    assert a[:4] == b[:4]  # the first batch is played on the same (start) tables with the same streams
    assert max(v for tag, v, _ in log.scalars if tag == "perf/staleness") == 4


def _worker_pids(prefix: str) -> list[int]:
    names = [n for n in ray.util.list_named_actors() if n.startswith(prefix)]
    return [ray.get(ray.get_actor(n).pid.remote()) for n in names]


def test_killed_worker_is_restarted_and_its_trials_rerun_once(tmp_path):
    trials, options = 40, Options(workers=2, batch=2, max_staleness=2, checkpoint_every=0, max_restarts=2)
    result: dict = {}

    def target():
        try:
            result["summary"], _ = train(tmp_path / "killed", trials, options)
        except BaseException as err:  # noqa: BLE001 - reported by the main thread
            result["error"] = err

    thread = threading.Thread(target=target)
    thread.start()
    metrics = tmp_path / "killed" / "metrics.jsonl"
    deadline = time.monotonic() + 60
    while not (metrics.exists() and len(metrics.read_text().splitlines()) >= 6):
        assert thread.is_alive() and time.monotonic() < deadline, result
        time.sleep(0.02)
    pids = _worker_pids("mas-worker-0-")
    assert len(pids) == 1
    os.kill(pids[0], signal.SIGKILL)  # mid-run: its batch is in flight
    thread.join(timeout=120)
    assert not thread.is_alive() and "error" not in result, result
    assert result["summary"]["restarts"] >= 1
    got = records(tmp_path / "killed")
    assert [r["trial"] for r in got] == list(range(trials))  # exactly the configured trials, none twice
    # and, the schedule being deterministic, exactly what an undisturbed run gives
    train(tmp_path / "calm", trials, options)
    assert got == records(tmp_path / "calm")
    assert same(mas.load(tmp_path / "killed" / "tables.mas"), mas.load(tmp_path / "calm" / "tables.mas"))


def test_ray_run_resumed_from_a_checkpoint_logs_every_trial_once(tmp_path):
    """A Ray run cut back to an earlier checkpoint (as after a crash) and resumed with --resume: the
    records after the checkpoint are dropped and re-made, so every trial appears exactly once."""
    from trainers.cli import main
    from trainers.distributed import checkpoint as ckpt

    run = tmp_path / "run"
    summary, _ = train(run, 18, Options(workers=2, batch=3, checkpoint_every=6))
    assert [p.name for p in ckpt.list_checkpoints(run)] == ["ckpt-000000012.mas", "ckpt-000000018.mas"]
    ckpt.list_checkpoints(run)[-1].unlink()      # the run "died" after trial 17 was logged, before its checkpoint
    (run / "tables.mas").unlink()
    main(["train", "--resume", str(run)])        # workers, batch, ... from the checkpoint
    got = records(run)
    assert [r["trial"] for r in got] == list(range(18))
    assert (run / "tables.mas").is_file()
