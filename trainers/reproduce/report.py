"""The one report of ``mas reproduce all``: ``results.json`` (every number) and ``report.md``.

``collect(version_dir)`` reads what each experiment wrote (``results.json``, Table 1's ``details.json``)
into the version's section: the tables with the paper's numbers beside ours as mean ± 95 % interval
over seeds (Student's t), and the claims of :mod:`trainers.reproduce.claims`, judged seed by seed.
``render(results)`` writes the markdown, v0 and v1 side by side where both were run;
``readme_section(results)`` the README's results table (between its markers).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from trainers.reproduce.claims import CLAIMS, judge

EXPERIMENTS = ("fig7", "table1", "fig13", "fig15", "neural")
LABELS = {"stage1_end": "end of stage 1", "stage2_mean": "stage 2", "stage2_end": "end of stage 2",
          "stage3_mean": "stage 3", "success_at_900": "success at trial 900 (80 % greedy, last 100 trials)",
          "greedy_success": "100 % greedy: success", "greedy_failure": "100 % greedy: failure",
          "greedy_draw": "100 % greedy: draw", "random_success": "100 % random: success",
          "random_failure": "100 % random: failure", "random_draw": "100 % random: draw",
          "converged_without": "without estimators: success, last 300 trials (80 % greedy)"}
PNGS = {"fig7": ["fig7.png"], "table1": ["table1.png"], "fig15": ["fig15_rates.png", "fig15_passes.png"],
        "neural": ["compare.png"]}
BEGIN, END = "<!-- results:begin (rendered from docs/results/results.json by mas reproduce all) -->", \
    "<!-- results:end -->"


def interval(values: list[float]) -> dict:
    """``{"mean", "ci95", "n"}``: the mean and the half width of its 95 % interval (Student's t)."""
    from scipy import stats

    xs = [float(v) for v in values if v is not None and v == v]
    n = len(xs)
    if n == 0:
        return {"mean": None, "ci95": None, "n": 0}
    mean = sum(xs) / n
    if n == 1:
        return {"mean": mean, "ci95": None, "n": 1}
    sd = math.sqrt(sum((x - mean) ** 2 for x in xs) / (n - 1))
    return {"mean": mean, "ci95": float(stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)), "n": n}


def _read(folder: Path, name: str) -> dict | None:
    path = folder / name
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


def experiment_data(version_dir: Path) -> dict[str, dict]:
    """Each finished experiment's files: ``{"fig7": {"results": ..., "details": ...}, ...}``; Figs. 13 and
    15 come from one ``fig15`` run (its ``estimators`` config is Fig. 13's)."""
    out = {}
    for name, folder in (("fig7", "fig7"), ("table1", "table1"), ("fig13", "fig15"), ("fig15", "fig15"),
                         ("neural", "neural")):
        results = _read(version_dir / folder, "neural.json" if name == "neural" else "results.json")
        if results is not None:
            out[name] = {"results": results, "details": _read(version_dir / folder, "details.json")}
    return out


def tables(data: dict[str, dict]) -> dict:
    """The paper's numbers beside ours (mean ± 95 % interval over seeds), per experiment."""
    out: dict = {}
    if "fig7" in data:
        configs = data["fig7"]["results"]["configs"]
        out["fig7"] = {name: {stat: interval([s[stat] for s in c["stages_per_seed"]]) for stat in c["stages"]}
                       for name, c in configs.items()}
    if "table1" in data:
        from trainers.reproduce.table1 import PAPER

        rows = []
        for row, paper in zip(data["table1"]["details"]["rows"], PAPER):
            seeds = [e for e in row["per_seed"] if "skipped" not in e]
            rows.append({"passer_modules": row["passer_modules"], "interceptor_modules": row["interceptor_modules"],
                         "paper": [p / 100 for p in paper],
                         "ours": [interval([e[k] for e in seeds]) for k in ("success", "failure", "draw")]})
        out["table1"] = rows
    if "fig13" in data:
        e = data["fig13"]["results"]["configs"]["estimators"]
        out["fig13"] = {"success_at_900": {"paper": 0.30, "ours": interval([p["success_at_900"] for p in
                                                                            e["summary"]["per_seed"]])},
                        **{f"{mode}_{o}": {"paper": paper[i], "ours": interval([x[o] for x in e["eval"][mode]["per_seed"]])}
                           for mode, paper in (("greedy", (0.55, 0.35, 0.10)), ("random", (0.02, 0.97, 0.01)))
                           for i, o in enumerate(("success", "failure", "draw"))}}
    if "fig15" in data and "no_estimators" in data["fig15"]["results"]["configs"]:
        n = data["fig15"]["results"]["configs"]["no_estimators"]
        out["fig15"] = {"converged_without": {"paper": 0.21, "ours": interval([p["converged_success"] for p in
                                                                               n["summary"]["per_seed"]])}}
    if "neural" in data:
        n = data["neural"]["results"]
        out["neural"] = {"greedy": {name: interval(g["per_seed"]) for name, g in n["greedy"].items()},
                         "baselines": {name: interval(b["per_seed"]) for name, b in n["baselines"].items()},
                         "trials_to": n["trials_to"], "ratio": n["ratio"], "budget": n["budget"],
                         "raw_factor": n["raw_factor"]}
    return out


def collect(version_dir: Path) -> dict:
    """One version's section of ``results.json``."""
    data = experiment_data(version_dir)
    claims = [judge(c, data[c.experiment]) for c in CLAIMS if c.experiment in data]
    return {"experiments": sorted(data), "tables": tables(data), "claims": claims,
            "pngs": {name: [f"{version_dir.name}/{'fig15' if name == 'fig13' else name}/{png}" for png in pngs
                            if (version_dir / name / png).is_file()] for name, pngs in PNGS.items() if name in data}}


def _cell(x: dict | None) -> str:
    if not x or x.get("mean") is None:
        return "–"
    ci = "" if x.get("ci95") is None else f" ± {100 * x['ci95']:.1f}"
    return f"{100 * x['mean']:.1f}{ci}"


def render(results: dict) -> str:
    """``report.md``: per experiment its figures, the paper beside each version, then the claims."""
    versions = sorted(results["versions"])
    head = " | ".join(f"ours, {v} (mean ± 95 % CI, %)" for v in versions)
    runs = [f"`{s['command']}` ({s['wall_s'] / 60:.1f} min)" if s.get("command") else
            f"`{results['command']}` ({results['wall_s'] / 60:.1f} min)" for _, s in sorted(results["versions"].items())]
    lines = ["# The paper, reproduced", "", *(f"{v}: {r}." for v, r in zip(versions, runs))]
    lines += ["", f"Machine: {results['machine']['summary']}. "
              f"Packages: {', '.join(f'{k} {v}' for k, v in results['packages'].items())}.", ""]
    lines += ["## Claims", "", f"| claim | paper | {' | '.join(versions)} |", "|---|---|" + "---|" * len(versions)]
    for claim in _claim_rows(results):
        lines.append(f"| {claim['text']} | {claim['paper']} | "
                     + " | ".join(claim.get(v, "not run") for v in versions) + " |")
    t = {v: results["versions"][v]["tables"] for v in versions}
    if any("fig7" in t[v] for v in versions):
        lines += ["", "## Fig. 7: success rate (last 50 trials), 3-on-1", "",
                  f"| configuration | stage statistic | {head} |", "|---|---|" + "---|" * len(versions)]
        from trainers.reproduce.fig7 import LABELS as CONFIGS

        first = next(t[v]["fig7"] for v in versions if "fig7" in t[v])
        for name, stats in first.items():
            for stat in stats:
                lines.append(f"| {CONFIGS.get(name, name)} | {LABELS.get(stat, stat)} | " + " | ".join(_cell(t[v].get("fig7", {}).get(name, {}).get(stat))
                                                                 for v in versions) + " |")
    if any("table1" in t[v] for v in versions):
        lines += ["", "## Table 1: passer success / interceptor success / draw", "",
                  f"| passer | interceptor | paper (%) | {head} |", "|---|---|---|" + "---|" * len(versions)]
        first = next(t[v]["table1"] for v in versions if "table1" in t[v])
        for k, row in enumerate(first):
            lm = lambda ids: ", ".join(f"LM{i}" for i in ids)  # noqa: E731
            paper = " / ".join(f"{100 * p:.1f}" for p in row["paper"])
            lines.append(f"| {lm(row['passer_modules'])} | {lm(row['interceptor_modules'])} | {paper} | "
                         + " | ".join(" / ".join(_cell(x) for x in t[v]["table1"][k]["ours"]) if "table1" in t[v]
                                      else "–" for v in versions) + " |")
    for name, title in (("fig13", "Fig. 13: the 5-on-4 gate"), ("fig15", "Fig. 15: without the receivers' estimators")):
        if any(name in t[v] for v in versions):
            lines += ["", f"## {title}", "", f"| quantity | paper (%) | {head} |", "|---|---|" + "---|" * len(versions)]
            first = next(t[v][name] for v in versions if name in t[v])
            for key, row in first.items():
                lines.append(f"| {LABELS.get(key, key)} | {100 * row['paper']:.0f} | "
                             + " | ".join(_cell(t[v].get(name, {}).get(key, {}).get("ours")) for v in versions) + " |")
    if any("neural" in t[v] for v in versions):
        lines += ["", "## The neural gate against the tabular gate (5-on-4, greedy success)", "",
                  f"| learner | {head} |", "|---|" + "---|" * len(versions)]
        first = next(t[v]["neural"] for v in versions if "neural" in t[v])
        for group in ("greedy", "baselines"):
            for name in first[group]:
                lines.append(f"| {name} | " + " | ".join(_cell(t[v].get("neural", {}).get(group, {}).get(name))
                                                        for v in versions) + " |")
        for v in versions:
            if "neural" in t[v]:
                n = t[v]["neural"]
                lines.append(f"\n{v}: tabular and values learners {n['budget']} trials, raw {n['raw_factor']}× "
                             f"that; trials to 20 % / 30 % training success (per seed): "
                             + "; ".join(f"{k} {x['20%']['per_seed']} / {x['30%']['per_seed']}"
                                         for k, x in n["trials_to"].items()))
    lines += calibration_lines(results.get("calibration"))
    lines += ["", "## Figures", ""]
    for v in versions:
        for name, pngs in results["versions"][v]["pngs"].items():
            lines += [f"![{name}, {v}]({png})" for png in pngs]
    return "\n".join(lines) + "\n"


def _claim_rows(results: dict) -> list[dict]:
    """One row per claim id: its text, the paper's figure, and per version "ours: verdict"."""
    rows: dict[str, dict] = {}
    for v, section in sorted(results["versions"].items()):
        for c in section["claims"]:
            row = rows.setdefault(c["id"], {"text": c["text"], "paper": c["paper"]})
            row[v] = f"{c['ours']}: {c['held']}"
    return list(rows.values())


def calibration_lines(calibration: dict | None) -> list[str]:
    """The calibration's summary (docs/calibration/<game>/calibration.json): per v1 game its chosen point,
    how near it came to its fit target, and the held-out checks it was then measured on."""
    if not calibration:
        return []
    lines = ["", "## Calibration of the v1 games ([docs/calibration.md](../calibration.md))", "",
             "| game | fit target | chosen | distance (pp, mean ± se) | meets ≤ tolerance |", "|---|---|---|---|---|"]
    for game, c in sorted(calibration.items()):
        point = ", ".join(f"{k}={'anywhere' if v is None else v}" for k, v in c["chosen"].items())
        se = "" if c["chosen_distance_se"] is None else f" ± {c['chosen_distance_se']:.1f}"
        lines.append(f"| {game} | {c['target_text']} | {point} | {c['chosen_distance']:.1f}{se} | "
                     f"{'yes' if c['meets'] else 'no'} ({c['tolerance_pp']:g} pp) |")
    return lines


def calibration_summary(root: Path) -> dict | None:
    """Each committed calibration's summary, by game, or None where none is committed."""
    import json

    out = {}
    for path in sorted(root.glob("*/calibration.json")):
        c = json.loads(path.read_text(encoding="utf-8"))
        out[c["game"]] = {k: c[k] for k in ("chosen", "chosen_distance", "chosen_distance_se", "meets",
                                             "tolerance_pp", "target_text", "grid")}
    return out or None


def readme_section(results: dict) -> str:
    """The README's results table, as rendered from ``results.json``: per claim, on how many seeds it held
    in each game version (the numbers are in the report)."""
    versions = sorted(results["versions"])
    lines = [BEGIN, "", "| the paper's claim | " + " | ".join(f"held on, {v}" for v in versions) + " |",
             "|---|" + "---|" * len(versions)]
    cells: dict[str, dict] = {}
    for v, section in sorted(results["versions"].items()):
        for c in section["claims"]:
            row = cells.setdefault(c["id"], {"text": c["text"]})
            row[v] = f"{sum(c['per_seed'])}/{len(c['per_seed'])}"
    lines += [f"| {r['text']} | " + " | ".join(r.get(v, "not run") for v in versions) + " |" for r in cells.values()]
    commands = [s.get("command") or results["command"] for _, s in sorted(results["versions"].items())]
    lines += ["", "Seeds where the claim held, of those run: "
              + ", ".join(f"`{c}`" for c in dict.fromkeys(commands)) + ".", "", END]
    return "\n".join(lines)


def readme_difference(text: str, results: dict) -> str | None:
    """None when the README's results section is what ``results`` renders, else the first line that differs."""
    if BEGIN not in text or END not in text:
        return "README.md has no results markers"
    have = text[text.index(BEGIN):text.index(END) + len(END)].splitlines()
    want = readme_section(results).splitlines()
    for k, (a, b) in enumerate(zip(have, want)):
        if a != b:
            return f"README results line {k + 1}: {a!r}, but results.json renders {b!r}"
    if len(have) != len(want):
        return f"README results section has {len(have)} lines, results.json renders {len(want)}"
    return None


def readme_with(text: str, section: str) -> str:
    """``text`` (the README) with its results section replaced by ``section``."""
    if BEGIN not in text or END not in text:
        raise ValueError("README.md has no results markers")
    start, end = text.index(BEGIN), text.index(END) + len(END)
    return text[:start] + section + text[end:]
