"""``mas reproduce all --out DIR [--seeds K] [--game-version 0|1] [--workers N | --address A]``: the whole paper.

Every experiment's training runs (Fig. 7's four configs, Table 1's duel, Figs. 13 and 15's gates, the
neural comparison) go at once to Ray tasks of one CPU each, on the embedded local Ray (``--workers``
CPUs, default all) or on a cluster (``--address``), under one progress display (runs done, trials per
second, time left). Then each experiment's evaluations and tables (``mas reproduce NAME``'s own code,
its evaluations on Ray too), and the report: ``DIR/report.md`` and ``DIR/results.json``
(:mod:`trainers.reproduce.report`). Runs land in ``DIR/v<N>/<experiment>/runs/``; a finished run is
reused when the command runs again, and a run of the other game version into the same ``DIR`` puts
both versions side by side in the report.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

from tqdm import tqdm

from trainers.reproduce import fig7, fig13, neural, table1
from trainers.reproduce.common import on_ray, ray_tasks, resolve, train_one, write_json
from trainers.reproduce.report import calibration_summary, collect, readme_section, render
from trainers.reproduce.schema import Results

PACKAGES = ("numpy", "scipy", "pymunk", "numba", "pettingzoo", "ray", "torch", "torchrl", "tensordict", "pydantic")
QUIET = ["logging.tensorboard=false"]   # the report needs the records, not the event files


def split(overrides: list[str]) -> dict[str, list[str]]:
    """``--set`` overrides per game family: ``KEY=VALUE`` for every config, ``pass3on1:KEY=VALUE`` or
    ``offense5on4:KEY=VALUE`` for that game's only."""
    out: dict[str, list[str]] = {"pass3on1": [], "offense5on4": []}
    for item in overrides:
        family, sep, rest = item.partition(":")
        if sep and family in out and "=" not in family:
            out[family].append(rest)
        else:
            for sets in out.values():
                sets.append(item)
    return out


def experiments(version_dir: Path, seeds: int, version: int, cache: Path, eval_trials: int,
                overrides: list[str] = (), raw_factor: int = 10) -> list[dict]:
    """What ``all`` runs: per experiment its folder, the overrides of its configs, its training jobs and
    the call that evaluates and tabulates it (reusing the finished runs)."""
    extra = split(list(overrides))
    three = [f"game.name=pass3on1_v{version}", *QUIET, *extra["pass3on1"]]
    five = [f"game.name=offense5on4_v{version}", f"algo.pretrain.cache={cache}", *QUIET, *extra["offense5on4"]]
    out = []
    for name, module, sets in (("fig7", fig7, three), ("table1", table1, three), ("fig15", fig13, five)):
        folder = version_dir / name
        kwargs = {"figure": "fig15"} if module is fig13 else {}
        jobs = module.plan(folder, seeds=seeds, overrides=sets, **kwargs)
        if module is fig7:
            finish = lambda f=folder, s=sets: fig7.run(f, seeds=seeds, workers=None, overrides=s)  # noqa: E731
        elif module is table1:
            finish = lambda f=folder, s=sets: table1.run(f, seeds=seeds, workers=None, overrides=s,  # noqa: E731
                                                         eval_trials=eval_trials)
        else:
            finish = lambda f=folder, s=sets: fig13.run(f, seeds=seeds, workers=None, overrides=s,  # noqa: E731
                                                        eval_trials=eval_trials, figure="fig15")
        out.append({"name": name, "folder": folder, "jobs": jobs, "finish": finish, "gate": module is fig13})
    folder, tabular = version_dir / "neural", version_dir / "fig15" / "runs"   # the tabular gate: Fig. 15's runs
    jobs = [job for job in neural.plan(folder, seeds=seeds, overrides=five, raw_factor=raw_factor, tabular_runs=tabular)
            if not job[3].startswith(str(tabular))]
    out.append({"name": "neural", "folder": folder, "jobs": jobs, "gate": True,
                "finish": lambda: neural.run(folder, seeds=seeds, workers=None, overrides=five, eval_trials=eval_trials,
                                             raw_factor=raw_factor, tabular_runs=tabular)})
    return out


def _trials_done(run_dirs: list[str]) -> int:
    done = 0
    for d in run_dirs:
        try:
            done += (Path(d) / "metrics.jsonl").read_bytes().count(b"\n")
        except OSError:
            pass
    return done


def train_all(jobs: list[tuple]) -> None:
    """Every job a Ray task; one bar over all their trials (polled from the run folders' metrics)."""
    import ray

    total = sum(resolve(path, sets, seed).trials for path, sets, seed, _ in jobs)
    run_dirs = [job[3] for job in jobs]
    pending = ray_tasks(train_one, jobs)
    with tqdm(total=total, desc="mas reproduce all", unit="trial", disable=None) as bar:
        while pending:
            done, pending = ray.wait(pending, num_returns=len(pending), timeout=1.0)
            ray.get(done)   # a failed run raises here, with its error
            bar.n = _trials_done(run_dirs)
            bar.set_postfix(runs=f"{len(jobs) - len(pending)}/{len(jobs)}", refresh=False)
            bar.refresh()


def machine() -> dict:
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2 ** 30
    except (ValueError, OSError, AttributeError):
        memory = None
    cpus = os.cpu_count()
    summary = f"{platform.machine()}, {cpus} CPUs" + (f", {memory:.0f} GiB" if memory else "") + \
        f", {platform.system()} {platform.release()}, Python {platform.python_version()}"
    return {"summary": summary, "cpus": cpus, "memory_gib": memory, "platform": platform.platform(),
            "python": platform.python_version()}


def packages() -> dict:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def run(out: Path, *, seeds: int, game_version: int | None = None, workers: int | None = None,
        address: str | None = None, eval_trials: int = 500, overrides: list[str] = (), raw_factor: int = 10) -> dict:
    version = 1 if game_version is None else game_version
    out.mkdir(parents=True, exist_ok=True)
    (out / ".gitignore").write_text("# run folders and caches: the report is what is kept\n*/*/runs/\n*/*/evals/\ncache/\n",
                                    encoding="utf-8")
    t0 = time.time()
    plan = experiments(out / f"v{version}", seeds, version, (out / "cache").resolve(), eval_trials, overrides,
                       raw_factor)
    jobs = [job for e in plan for job in e["jobs"]]
    if any(e["gate"] for e in plan):
        fig13.pretrain([job for e in plan if e["gate"] for job in e["jobs"]])
    with on_ray(address, cpus=workers):
        train_all(jobs)
        for e in plan:
            e["finish"]()
    previous = out / "results.json"
    results = json.loads(previous.read_text(encoding="utf-8")) if previous.is_file() else {"versions": {}}
    command = " ".join(["mas reproduce all --out", str(out), "--seeds", str(seeds), "--game-version", str(version),
                        "--raw-factor", str(raw_factor), *(f"--set {o}" for o in overrides)])
    results.update({"schema": 1, "command": command,
                    "seeds": seeds, "wall_s": time.time() - t0, "machine": machine(), "packages": packages()})
    results["versions"][f"v{version}"] = {**collect(out / f"v{version}"), "command": command,
                                          "wall_s": time.time() - t0}
    results["calibration"] = calibration_summary(Path(__file__).resolve().parents[2] / "docs" / "calibration")
    Results.model_validate(results)
    write_json(previous, results)
    (out / "report.md").write_text(render(results), encoding="utf-8")
    root = Path(__file__).resolve().parents[2]
    if out.resolve() == root / "docs" / "results":   # the committed report: the README's section follows it
        write_readme(results, root / "README.md")
    print(f"mas reproduce all: {out / 'report.md'}, {previous} ({(time.time() - t0) / 60:.1f} min)", file=sys.stderr)
    return results


def write_readme(results: dict, readme: Path) -> None:
    """Put the results section rendered from ``results`` into ``readme`` (between its markers)."""
    from trainers.reproduce.report import readme_with

    readme.write_text(readme_with(readme.read_text(encoding="utf-8"), readme_section(results)), encoding="utf-8")
