"""The paper's claims, each judged seed by seed on what ``mas reproduce`` measured.

A claim reads the per-seed figures of one experiment's ``results.json`` (and Table 1's ``details.json``)
and says, for each seed, whether it held there; seeds are paired across an experiment's configs (seed k
of every config), so "multi above mono" compares the same seed's two runs. :func:`verdict` turns the
per-seed answers into the report's line: held on all seeds, on some (how many), or did not hold.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Claim:
    id: str
    experiment: str                           # fig7 | table1 | fig13 | fig15 | neural
    text: str                                 # what the paper says
    paper: str                                # the paper's figure(s), as it gives them
    per_seed: Callable[[dict], list[bool]]    # the experiment's data -> held, seed by seed
    value: Callable[[dict], str]              # ours, in a few words (means over seeds)


def _f7(data: dict) -> list[dict]:
    """Per seed: {config: stage stats}."""
    configs = data["results"]["configs"]
    n = len(next(iter(configs.values()))["stages_per_seed"])
    return [{name: c["stages_per_seed"][k] for name, c in configs.items()} for k in range(n)]


def _t1(data: dict) -> list[list[dict]]:
    """Per seed: the five rows' rates (None where the seed's agents lack a module the row needs)."""
    rows = data["details"]["rows"]
    n = len(rows[0]["per_seed"])
    return [[None if "skipped" in r["per_seed"][k] else r["per_seed"][k] for r in rows] for k in range(n)]


def _switching_side_wins(rows: list, indices: tuple[int, ...], passer_switches: bool) -> bool:
    picked = [rows[i] for i in indices]
    if any(r is None for r in picked):
        return False
    return all((r["success"] > r["failure"]) == passer_switches for r in picked)


def _g(data: dict, config: str = "estimators") -> dict:
    return data["results"]["configs"][config]


def _pct(x: float | None) -> str:
    return "–" if x is None or x != x else f"{100 * x:.1f} %"


def _mean(xs: list[float]) -> float:
    return sum(xs) / len(xs)


CLAIMS = [
    Claim("fig7_stage1", "fig7", "End of stage 1: multi- and mono-module with schedule both high (≥ 60 %)",
          "both high", lambda d: [s["multi_schedule"]["stage1_end"] >= 0.6 and s["mono_schedule"]["stage1_end"] >= 0.6
                                  for s in _f7(d)],
          lambda d: " / ".join(_pct(_mean([s[n]["stage1_end"] for s in _f7(d)])) for n in ("multi_schedule",
                                                                                          "mono_schedule"))),
    Claim("fig7_stage2", "fig7", "Stage 2: multi-module with schedule recovers, mono stays lower",
          "mono drops", lambda d: [s["multi_schedule"]["stage2_mean"] > s["mono_schedule"]["stage2_mean"] for s in _f7(d)],
          lambda d: " against ".join(_pct(_mean([s[n]["stage2_mean"] for s in _f7(d)])) for n in ("multi_schedule",
                                                                                                 "mono_schedule"))),
    Claim("fig7_mono50", "fig7", "Stage 3: mono-module with schedule near 50 % (±15)", "~50 %",
          lambda d: [abs(s["mono_schedule"]["stage3_mean"] - 0.5) <= 0.15 for s in _f7(d)],
          lambda d: _pct(_mean([s["mono_schedule"]["stage3_mean"] for s in _f7(d)]))),
    Claim("fig7_gap", "fig7", "Stage 3: multi-module with schedule ≥ mono with schedule + 15 points", "high vs ~50 %",
          lambda d: [s["multi_schedule"]["stage3_mean"] >= s["mono_schedule"]["stage3_mean"] + 0.15 for s in _f7(d)],
          lambda d: f"{100 * _mean([s['multi_schedule']['stage3_mean'] - s['mono_schedule']['stage3_mean'] for s in _f7(d)]):+.1f} points"),
    Claim("fig7_noschedule", "fig7", "Stage 3: multi-module without schedule the lowest curve", "the worst",
          lambda d: [s["multi_noschedule"]["stage3_mean"] < min(s[n]["stage3_mean"] for n in s if n != "multi_noschedule")
                     for s in _f7(d)],
          lambda d: _pct(_mean([s["multi_noschedule"]["stage3_mean"] for s in _f7(d)]))),
    Claim("table1_passer_switches", "table1", "Table 1 rows 1-2: the passer, who switches, wins",
          "59.0 / 23.0, 52.7 / 34.3", lambda d: [_switching_side_wins(rows, (0, 1), True) for rows in _t1(d)],
          lambda d: "; ".join(f"{_pct(r['passer_success'] or 0)} / {_pct(r['interceptor_success'] or 0)}"
                              for r in d["results"]["rows"][:2])),
    Claim("table1_interceptor_switches", "table1", "Table 1 rows 3-4: the interceptor, who switches, wins",
          "25.6 / 55.0, 26.0 / 59.3", lambda d: [_switching_side_wins(rows, (2, 3), False) for rows in _t1(d)],
          lambda d: "; ".join(f"{_pct(r['passer_success'] or 0)} / {_pct(r['interceptor_success'] or 0)}"
                              for r in d["results"]["rows"][2:4])),
    Claim("fig13_curve", "fig13", "5-on-4, 80 % greedy: ≥ 25 % success by trial 1000", "≈30 % around trial 900",
          lambda d: [p["success_at_1000"] >= 0.25 for p in _g(d)["summary"]["per_seed"]],
          lambda d: _pct(_g(d)["summary"]["success_at_1000"])),
    Claim("fig13_greedy", "fig13", "5-on-4, 100 % greedy: success ≥ 45 %", "55 / 35 / 10 %",
          lambda d: [e["success"] >= 0.45 for e in _g(d)["eval"]["greedy"]["per_seed"]],
          lambda d: " / ".join(_pct(_g(d)["eval"]["greedy"][o]) for o in ("success", "failure", "draw"))),
    Claim("fig13_random", "fig13", "5-on-4, 100 % random: success ≤ 10 %", "2 / 97 / 1 %",
          lambda d: [e["success"] <= 0.10 for e in _g(d)["eval"]["random"]["per_seed"]],
          lambda d: " / ".join(_pct(_g(d)["eval"]["random"][o]) for o in ("success", "failure", "draw"))),
    Claim("fig13_passes", "fig13", "5-on-4: passes per episode fall in the second half of learning",
          "fall after ~350 trials",
          lambda d: [p["passes_second_half"] < p["passes_first_half"] for p in _g(d)["summary"]["per_seed"]],
          lambda d: f"{_g(d)['summary']['passes_first_half']:.2f} then {_g(d)['summary']['passes_second_half']:.2f}"),
    Claim("fig15_estimators", "fig15", "5-on-4: the receivers' estimators are worth ≥ 5 points of success",
          "≈30 % with, ≈21 % without",
          lambda d: [a["converged_success"] - b["converged_success"] >= 0.05 for a, b in
                     zip(_g(d)["summary"]["per_seed"], _g(d, "no_estimators")["summary"]["per_seed"])],
          lambda d: f"{_pct(_g(d)['summary']['converged_success'])} with, "
                    f"{_pct(_g(d, 'no_estimators')['summary']['converged_success'])} without"),
]


def _n(data: dict) -> dict:
    return data["results"]


def _beats_baselines(d: dict) -> list[bool]:
    """Per seed: the neural gate on the values above every baseline on that seed's evaluation trials."""
    values, bases = _n(d)["greedy"]["values"]["per_seed"], [b["per_seed"] for b in _n(d)["baselines"].values()]
    return [v > max(b[k] for b in bases) for k, v in enumerate(values)]


def _ratio_text(d: dict) -> str:
    r = _n(d)["ratio"]
    if r["ratio"] is None:
        return "no common success level"
    bound = "at least " if r["bound"] == "lower" else ""
    return f"{bound}{r['ratio']:.1f}× ({r['trials_raw'] or r['raw_budget']} against {r['trials_values']} trials)"


CLAIMS += [
    Claim("neural_values_learns", "neural", "The neural gate on the 9 values learns: above always dribble-shoot and "
          "random (greedy)", "(the comparison is ours)", _beats_baselines,
          lambda d: f"{_pct(_n(d)['greedy']['values']['mean'])} against " + ", ".join(
              f"{name} {_pct(b['mean'])}" for name, b in _n(d)["baselines"].items())),
    Claim("neural_ratio", "neural", "Raw observations need more trials than the state values to the same "
          "success", "~30× (900 against 30,000 trials)",
          lambda d: [bool(_n(d)["ratio"]["ratio"] and _n(d)["ratio"]["ratio"] > 1)], _ratio_text),
]


def judge(claim: Claim, data: dict) -> dict:
    """``{"id", "text", "paper", "ours", "per_seed", "held", "line"}`` of ``claim`` on ``data``."""
    per_seed = [bool(x) for x in claim.per_seed(data)]
    return {"id": claim.id, "experiment": claim.experiment, "text": claim.text, "paper": claim.paper,
            "ours": claim.value(data), "per_seed": per_seed, "held": verdict(per_seed)}


def verdict(per_seed: list[bool]) -> str:
    """``held on all K seeds`` | ``held on k of K seeds`` | ``did not hold (0 of K seeds)``; one answer (a
    claim on the seeds' mean curves): ``held`` | ``did not hold``."""
    k, n = sum(per_seed), len(per_seed)
    if n == 1:
        return "held (mean over seeds)" if k else "did not hold (mean over seeds)"
    if n and k == n:
        return f"held on all {n} seeds"
    if k:
        return f"held on {k} of {n} seeds"
    return f"did not hold (0 of {n} seeds)"
