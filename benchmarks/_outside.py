"""``mas train`` timed from outside, as a user sees it: the command's wall time and its trials/s.

:func:`run` starts ``mas train CONFIG --run-dir TMP --set trials=N ...FLAGS`` in a subprocess (a fresh
interpreter, the imports, Ray's start and shutdown included) and samples the line count of the run's
``metrics.jsonl`` every ``POLL_S`` while it runs, as a user watching the file would; ``rate`` reads
trials/s off those samples between two fractions of the run (20 % and 80 % by default), the window a
user reads off a progress bar. :func:`compare` runs several flag sets in interleaved rounds so that the
ratios compare runs made in the same minutes of a shared machine.
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
POLL_S = 0.02
TREE_EVERY = 5      # polls between samples of the process tree's CPU time


def _kind(pid: int, root: int) -> str:
    """``driver`` (the ``mas train`` process), ``workers`` (Ray's worker processes, whose titles start
    with ``ray::``) or ``ray`` (Ray's own services: GCS, raylet, monitors, the dashboard agent)."""
    if pid == root:
        return "driver"
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            title = f.read()
    except OSError:
        return "ray"
    return "workers" if title.startswith(b"ray::") else "ray"


def _tree_cpu(root: int, seen: dict[int, float], kinds: dict[int, str] | None = None) -> None:
    """CPU seconds of ``root`` and every descendant (Ray's processes included) into ``seen`` (pid ->
    latest figure; a process's last figure stays after it exits), and each one's :func:`_kind` into
    ``kinds``. Linux ``/proc``; nothing elsewhere."""
    tick = os.sysconf("SC_CLK_TCK")
    parent, cpu = {}, {}
    try:
        names = [d for d in os.listdir("/proc") if d.isdigit()]
    except OSError:
        return
    for name in names:
        try:
            with open(f"/proc/{name}/stat", "rb") as f:
                stat = f.read()
        except OSError:
            continue
        fields = stat[stat.rindex(b")") + 2:].split()
        parent[int(name)] = int(fields[1])
        cpu[int(name)] = (int(fields[11]) + int(fields[12])) / tick
    mine, todo = set(), [root]
    children: dict[int, list[int]] = {}
    for pid, ppid in parent.items():
        children.setdefault(ppid, []).append(pid)
    while todo:
        pid = todo.pop()
        if pid in mine:
            continue
        mine.add(pid)
        todo.extend(children.get(pid, ()))
    for pid in mine & cpu.keys():
        seen[pid] = cpu[pid]
        if kinds is not None and (pid not in kinds or kinds[pid] == "ray"):   # a worker's title is set late
            kinds[pid] = _kind(pid, root)


def run(config: Path, trials: int, flags: list[str], sets: list[str] = ()) -> dict:
    """One ``mas train`` in a subprocess: ``wall_s`` (start to exit), ``samples`` ([(s, lines)]),
    ``cpu_s`` (the whole process tree's CPU seconds, Ray's processes included), ``cpu_by_kind`` (those
    seconds per :func:`_kind`), ``placement`` (the ``mas train: <mode>, N workers`` line)."""
    with tempfile.TemporaryDirectory(prefix="mas-outside-") as tmp:
        run_dir = Path(tmp) / "run"
        argv = [sys.executable, "-m", "trainers.cli", "train", str(config), "--run-dir", str(run_dir),
                "--set", f"trials={trials}", *sum((["--set", s] for s in sets), []), *flags]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
        err = Path(tmp) / "stderr"
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        with err.open("w") as stderr:
            child = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=stderr)
        metrics, seen, offset, samples, tree, polls = run_dir / "metrics.jsonl", 0, 0, [], {}, 0
        kinds: dict[int, str] = {}
        while True:
            if polls % TREE_EVERY == 0:
                _tree_cpu(child.pid, tree, kinds)
            polls += 1
            done = child.poll() is not None
            try:
                with metrics.open("rb") as f:
                    f.seek(offset)
                    chunk = f.read()
                offset += len(chunk)
                seen += chunk.count(b"\n")
            except FileNotFoundError:
                pass
            now = time.perf_counter() - t0
            if not samples or samples[-1][1] != seen:
                samples.append((now, seen))
            if done:
                break
            time.sleep(POLL_S)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        text = err.read_text()
        if child.returncode != 0:
            raise SystemExit(f"outside: {' '.join(argv[3:])} exited {child.returncode}:\n{text[-2000:]}")
        if seen != trials:
            raise SystemExit(f"outside: {trials} trials asked, {seen} in metrics.jsonl")
    lines = [line for line in text.splitlines() if line.startswith("mas train:")]
    reaped = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    by_kind = {kind: 0.0 for kind in ("driver", "workers", "ray")}
    for pid, cpu in tree.items():
        by_kind[kinds.get(pid, "ray")] += cpu
    return {"cpu_by_kind": by_kind, "flags": flags, "wall_s": wall, "samples": samples,
            "cpu_s": max(reaped, sum(tree.values())), "processes": len(tree),
            "placement": next((line for line in lines if " workers" in line and "trials:" not in line), "")}


def rate(samples: list[tuple[float, int]], trials: int, lo: float = 0.2, hi: float = 0.8) -> float:
    """Trials/s between the moments ``lo`` and ``hi`` of the trials were in ``metrics.jsonl``."""
    def when(fraction: float) -> tuple[float, int]:
        need = fraction * trials
        return next((t, n) for t, n in samples if n >= need)

    (t_lo, n_lo), (t_hi, n_hi) = when(lo), when(hi)
    return (n_hi - n_lo) / max(t_hi - t_lo, 1e-9)


def compare(config: Path, trials: int, modes: dict[str, list[str]], rounds: int, sets: list[str] = (),
            baseline: str | None = None) -> dict:
    """Each mode (name -> flags) ``rounds`` times, interleaved; medians of wall time and of the 20-80 %
    trials/s, and each mode's ratios against ``baseline`` (the first mode by default), per round and
    as the median of the per-round ratios (each round's runs share the machine's load)."""
    baseline = baseline or next(iter(modes))
    per: dict[str, list[dict]] = {name: [] for name in modes}
    loads = [os.getloadavg()[0]]
    for _ in range(rounds):
        for name, flags in modes.items():
            per[name].append(run(config, trials, flags, sets))
        loads.append(os.getloadavg()[0])
    out = {"config": config.name, "trials": trials, "rounds": rounds, "baseline": baseline,
           "load_avg_1min": [round(x, 2) for x in loads], "modes": {}}
    for name, runs in per.items():
        walls = [r["wall_s"] for r in runs]
        rates = [rate(r["samples"], trials) for r in runs]
        base = per[baseline]
        wall_ratio = [w / b["wall_s"] for w, b in zip(walls, base)]
        rate_ratio = [x / rate(b["samples"], trials) for x, b in zip(rates, base)]
        out["modes"][name] = {
            "flags": " ".join(modes[name]) or "(defaults)", "placement": runs[-1]["placement"],
            "wall_s": [round(w, 2) for w in walls], "wall_s_median": round(statistics.median(walls), 2),
            "trials_per_s_20_80": [round(x, 1) for x in rates],
            "trials_per_s_20_80_median": round(statistics.median(rates), 1),
            "cpu_s_median": round(statistics.median(r["cpu_s"] for r in runs), 2),
            "processes": runs[-1]["processes"],
            "cpu_s_by_kind_median": {kind: round(statistics.median(r["cpu_by_kind"][kind] for r in runs), 2)
                                     for kind in runs[0]["cpu_by_kind"]},
            "wall_vs_baseline": round(statistics.median(wall_ratio), 3),
            "trials_per_s_vs_baseline": round(statistics.median(rate_ratio), 3),
        }
    return out


def summary(result: dict) -> str:
    lines = [f"{result['config']} x {result['trials']} trials, {result['rounds']} interleaved rounds "
             f"(load average {result['load_avg_1min']}); ratios against {result['baseline']}, median of rounds:"]
    for name, m in result["modes"].items():
        lines.append(f"  {name:<12} {m['flags']:<28} wall {m['wall_s_median']:7.2f} s (x{m['wall_vs_baseline']:.2f})"
                     f"  20-80 % {m['trials_per_s_20_80_median']:7.1f} trials/s (x{m['trials_per_s_vs_baseline']:.2f})"
                     f"  cpu {m['cpu_s_median']:.1f} s  [{m['placement'].removeprefix('mas train: ')}]")
        split = ", ".join(f"{kind} {cpu:.1f}" for kind, cpu in m["cpu_s_by_kind_median"].items() if cpu)
        cores = os.cpu_count() or 1
        floor = m["cpu_s_median"] / cores / result["modes"][result["baseline"]]["wall_s_median"]
        lines.append(f"  {'':<12} cpu s by process: {split}; the wall's floor on {cores} cores, cpu / {cores}: "
                     f"x{floor:.2f} of {result['baseline']}'s wall")
    return "\n".join(lines)
