"""Table 1 of the paper: passer and interceptor learn simultaneously (1-vs-1, macro actions), then
each side is fixed to LM0, LM1 or both and the rates are measured.

Trains ``configs/duel1v1.yaml`` for seeds 0..K-1, then evaluates every run on the five rows
(``mas eval RUN --restrict passer_0=... --restrict interceptor_0=...``, ``--eval-trials`` trials,
no learning, greedy) and writes

* ``results.json``: ``{"rows": [{"passer_modules": [0, 1], "interceptor_modules": [0],
  "passer_success": .., "interceptor_success": .., "draw": .., "trials": 500, "seeds": 3}, ...]}``
  (rates in 0-1, averaged over the seeds whose agents have the modules the row needs);
* ``details.json``: per row and seed the rates, and per seed and agent the module-vs-opponent
  table of the unrestricted row (which module each agent selected against the opponent's left /
  right policy: evidence that the two modules correspond to the opponent's two policies);
* ``table1.png`` (ours beside the paper's) and ``table1.md``.

"interceptor_success" is the failure rate of the passer (the interceptor touched the ball).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trainers.reproduce.common import CONFIGS, run_parallel, train_one, write_json

CONFIG = CONFIGS / "duel1v1.yaml"
ROWS = (([0, 1], [0]), ([0, 1], [1]), ([0], [0, 1]), ([1], [0, 1]), ([0, 1], [0, 1]))
# Paper, Table 1: passer's success, interceptor's success, draw [%].
PAPER = ((59.0, 23.0, 18.0), (52.7, 34.3, 13.0), (25.6, 55.0, 19.4), (26.0, 59.3, 14.7), (27.6, 37.3, 25.1))


def eval_one(run_dir: str, passer: list[int], interceptor: list[int], trials: int, seed: int) -> dict | None:
    """One row for one run (a worker-process entry point); None if an agent lacks a needed module."""
    from trainers.errors import ConfigError
    from trainers.evaluate import evaluate_run

    try:
        res = evaluate_run(run_dir, trials=trials, restrict={"passer_0": passer, "interceptor_0": interceptor},
                           seed=seed)
    except ConfigError as err:
        return {"skipped": str(err)}
    return {k: res[k] for k in ("success", "failure", "draw", "trials", "modules", "correspondence", "n_modules")}


def plan(out: Path, *, seeds: int, overrides: list[str]) -> list[tuple]:
    """The training runs of the table: ``train_one`` jobs (config, overrides, seed, run folder)."""
    return [(str(CONFIG), overrides, seed, str(out / "runs" / f"duel1v1__seed{seed}")) for seed in range(seeds)]


def run(out: Path, *, seeds: int, workers: int | None, overrides: list[str], eval_trials: int) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    jobs = plan(out, seeds=seeds, overrides=overrides)
    run_dirs = [job[3] for job in jobs]
    run_parallel(train_one, jobs, workers)
    jobs = [(d, p, i, eval_trials, seed) for p, i in ROWS for seed, d in enumerate(run_dirs)]
    evals = run_parallel(eval_one, jobs, workers)
    rows, details = [], {"rows": [], "modules": {}}
    for r, (passer, interceptor) in enumerate(ROWS):
        per_seed = evals[r * seeds:(r + 1) * seeds]
        ok = [e for e in per_seed if "skipped" not in e]
        mean = lambda k: float(np.mean([e[k] for e in ok])) if ok else None  # noqa: E731
        rows.append({"passer_modules": passer, "interceptor_modules": interceptor,
                     "passer_success": mean("success"), "interceptor_success": mean("failure"),
                     "draw": mean("draw"), "trials": eval_trials, "seeds": len(ok)})
        details["rows"].append({"passer_modules": passer, "interceptor_modules": interceptor, "per_seed": [
            e if "skipped" in e else {k: e[k] for k in ("success", "failure", "draw", "trials")} for e in per_seed]})
    both = evals[(len(ROWS) - 1) * seeds:]
    for seed, e in enumerate(both):
        if "skipped" not in e:
            details["modules"][f"seed{seed}"] = {"n_modules": e["n_modules"], "selected_vs_opponent": e["modules"],
                                                 "correspondence": e["correspondence"]}
    results = {"rows": rows}
    write_json(out / "results.json", results)
    write_json(out / "details.json", details)
    plot(rows, out / "table1.png")
    (out / "table1.md").write_text(markdown(rows, details), encoding="utf-8")
    print(f"mas reproduce table1: {out / 'results.json'}, {out / 'table1.png'}, {out / 'table1.md'}")
    return results


def _modules(ids: list[int]) -> str:
    return ", ".join(f"LM{k}" for k in ids)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.2), dpi=120)
    x = np.arange(len(rows))
    keys = (("passer_success", "passer", "tab:red"), ("interceptor_success", "interceptor", "tab:blue"),
            ("draw", "draw", "tab:grey"))
    w = 0.13
    for j, (key, label, colour) in enumerate(keys):
        ours = [100 * r[key] if r[key] is not None else 0.0 for r in rows]
        paper = [p[j] for p in PAPER]
        ax.bar(x + (2 * j - 2.5) * w, ours, w, color=colour, label=f"{label} (ours)")
        ax.bar(x + (2 * j - 1.5) * w, paper, w, color=colour, alpha=0.35, hatch="//", label=f"{label} (paper)")
    ax.set_xticks(x, [f"P: {_modules(r['passer_modules'])}\nI: {_modules(r['interceptor_modules'])}" for r in rows],
                  fontsize=8)
    ax.set(ylabel="rate [%]", ylim=(0, 100), title="Table 1: passer (P) vs interceptor (I) module restrictions")
    ax.legend(fontsize=7, ncol=3, loc="upper right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def markdown(rows: list[dict], details: dict) -> str:
    pct = lambda v: "n/a" if v is None else f"{100 * v:.1f}"  # noqa: E731
    lines = ["# Table 1 reproduction: simultaneous learning of passer and interceptor (1500 trials)", "",
             "Rates in %, ours (mean over seeds) / paper. Evaluation: greedy, no learning.", "",
             "| passer | interceptor | passer success | interceptor success | draw | seeds | trials |",
             "|---|---|---|---|---|---|---|"]
    for r, p in zip(rows, PAPER):
        lines.append(f"| {_modules(r['passer_modules'])} | {_modules(r['interceptor_modules'])} | "
                     f"{pct(r['passer_success'])} / {p[0]} | {pct(r['interceptor_success'])} / {p[1]} | "
                     f"{pct(r['draw'])} / {p[2]} | {r['seeds']} | {r['trials']} |")
    lines += ["", "Switching side wins each asymmetric row (ours):", ""]
    for r in rows[:4]:
        if r["passer_success"] is None:
            continue
        passer_switches = len(r["passer_modules"]) > len(r["interceptor_modules"])
        ok = (r["passer_success"] > r["interceptor_success"]) == passer_switches
        who = "passer" if passer_switches else "interceptor"
        lines.append(f"- P {_modules(r['passer_modules'])} vs I {_modules(r['interceptor_modules'])}: "
                     f"switching side = {who}: {'yes' if ok else 'NO'}")
    lines += ["", "Module vs the opponent's policy (unrestricted row; trials per selected module and opponent "
              "policy; passer: interceptor's majority block side; interceptor: passer's pass direction):", ""]
    for seed, m in details["modules"].items():
        for agent, table in m["selected_vs_opponent"].items():
            cells = "; ".join(f"LM{k}: " + ", ".join(f"{lab} {c}" for lab, c in row.items())
                              for k, row in table.items())
            corr = m["correspondence"][agent]
            agree = "n/a" if corr["agreement"] is None else f"{corr['agreement']:.2f}"
            lines.append(f"- {seed} {agent} ({m['n_modules'][agent]} modules): {cells} "
                         f"(agreement {agree}, distinct {corr['distinct']})")
    return "\n".join(lines) + "\n"
