"""What an algorithm's ``evaluate`` uses: the module restriction of ``mas eval --restrict``, opponent labels.

The 3-on-1 labels: for the passer the interceptor's side (``block_left`` / ``block_right``: the
scripted side, or the learning interceptor's majority action before the kick); for the interceptor the
passer's pass direction (``pass_left`` / ``pass_right``, from where the kicked ball ended up; ``no_pass``).
"""

from __future__ import annotations

from envs import family
from trainers.errors import ConfigError


def check_restrict(restrict: dict[str, list[int]], n_modules: dict[str, int]) -> None:
    """Refuse an unknown agent or module id, naming it (``n_modules``: learner -> its module count)."""
    for agent, ids in restrict.items():
        if agent not in n_modules:
            known = ", ".join(sorted(n_modules)) or "none"
            raise ConfigError(f"--restrict {agent}: unknown agent (learning agents of this run: {known})")
        bad = [k for k in ids if k >= n_modules[agent]]
        if bad:
            raise ConfigError(f"--restrict {agent}={','.join(map(str, ids))}: module {bad[0]} does not exist "
                              f"({agent} has {n_modules[agent]} module(s): 0..{n_modules[agent] - 1})")


# ------------------------------------------------------------------- game-specific labels
def opponent_labels(game: str, env, stats, learners) -> dict[str, str]:
    """Per learning agent, the opponent's policy in the trial just played (see the module docstring)."""
    if family(game) != "pass3on1":
        return {}
    labels = {}
    if "passer_0" in learners:
        actions = stats.actions.get("interceptor_0")
        if actions:  # a learning interceptor: its majority macro action before the kick
            labels["passer_0"] = "block_left" if actions[0] >= actions[1] else "block_right"
        else:
            labels["passer_0"] = f"block_{stats.info.get('side', 'none')}"
    if "interceptor_0" in learners:
        by = float(env.world.ball_pos[1])
        labels["interceptor_0"] = ("pass_left" if by > 0 else "pass_right") if stats.passes else "no_pass"
    return labels
