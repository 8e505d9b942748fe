"""The held-out checks: the paper's claims on the chosen point and on v0, after the choice is made.

They run with ``mas reproduce all``'s own experiments and claims (``DIR/heldout/v0``, ``DIR/heldout/v1``
have the layout of ``mas reproduce all --out``), so each line of the report has the command that
measures it alone.
"""

from __future__ import annotations

from pathlib import Path

from trainers.calibrate.protocol import Budget, Point, Protocol, option_sets


def _sets(protocol: Protocol, budget: Budget, point: Point | None) -> list[str]:
    """Family-prefixed overrides of ``mas reproduce all``: the budget's, and v1's options at ``point``."""
    return [f"{protocol.game}:{s}" for s in (*budget.heldout_extra, *option_sets(protocol, point))]


def command(protocol: Protocol, experiment: str, budget: Budget, version: int, point: Point | None) -> str:
    """The ``mas reproduce`` command that measures one held-out experiment alone."""
    sets = [*budget.heldout_extra, *option_sets(protocol, point)]
    return " ".join([f"mas reproduce {experiment} --out runs/heldout/v{version}/{experiment}",
                     f"--seeds {budget.heldout_seeds} --game-version {version}",
                     f"--eval-trials {budget.heldout_eval_trials}", *(f"--set '{s}'" for s in sets)])


def run(protocol: Protocol, budget: Budget, chosen: Point, out: Path) -> dict:
    """Per version (``v0``, ``v1`` at ``chosen``): each held-out and neighbour claim as the report judges it.
    Ray must be running."""
    from trainers.reproduce import all as everything
    from trainers.reproduce import fig13
    from trainers.reproduce.report import collect

    wanted = (*protocol.heldout_claims, *protocol.neighbour_claims)
    versions = {}
    for version, point in ((0, None), (1, chosen)):
        folder = out / "heldout" / f"v{version}"
        plan = [e for e in everything.experiments(folder, budget.heldout_seeds, version, (out / "cache").resolve(),
                                                  budget.heldout_eval_trials, _sets(protocol, budget, point))
                if e["name"] in protocol.heldout_experiments]
        jobs = [job for e in plan for job in e["jobs"]]
        if any(e["gate"] for e in plan):
            fig13.pretrain(jobs)
        everything.train_all(jobs)
        for e in plan:
            e["finish"]()
        claims = {c["id"]: c for c in collect(folder)["claims"]}
        versions[f"v{version}"] = {
            "claims": [{**claims[i], "heldout": i in protocol.heldout_claims} for i in wanted if i in claims],
            "commands": {e: command(protocol, e, budget, version, point) for e in protocol.heldout_experiments}}
    return versions
