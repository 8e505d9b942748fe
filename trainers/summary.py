"""The line ``mas train`` ends with: the last window's rates, and per stage for a scheduled 3-on-1 run.

The rates over the whole run mix the start of learning with its end; the last window is what the
progress bar ends on (``success_50``) and what the paper's Fig. 7 plots. A run against the interceptor's
schedule (right, then left, then random sides) also gets each stage's success rate, as
``mas reproduce fig7`` tabulates them.
"""

from __future__ import annotations

from envs import family

WINDOW = 50


def stages(config) -> list[tuple[int, int]]:
    """``[(first, end), ...]`` trial ranges of the interceptor schedule's stages ([] without one)."""
    options = config.game.options
    if family(config.game.name) != "pass3on1" or options.get("interceptor") != "schedule":
        return []
    stage = int(options.get("schedule_stage", 250))
    bounds = [0, stage, 2 * stage, config.trials]
    return [(a, min(b, config.trials)) for a, b in zip(bounds, bounds[1:]) if a < config.trials and a < b]


def closing_line(config, outcomes: list[str]) -> str:
    """``N trials; last 50: success .. %, failure .. %, draw .. %[; stages ...: success a / b / c %]``."""
    last = outcomes[-WINDOW:]
    pct = lambda xs, o: 100.0 * xs.count(o) / max(len(xs), 1)  # noqa: E731
    line = (f"{len(outcomes)} trials; last {len(last)}: success {pct(last, 'success'):.1f} %, "
            f"failure {pct(last, 'failure'):.1f} %, draw {pct(last, 'draw'):.1f} %")
    parts = [(a, b) for a, b in stages(config) if b <= len(outcomes)]
    if parts:
        ranges = ", ".join(f"{a + 1}-{b}" for a, b in parts)
        rates = " / ".join(f"{pct(outcomes[a:b], 'success'):.1f}" for a, b in parts)
        line += f"; stages (trials {ranges}): success {rates} %"
    return line
