"""``mas reproduce NAME --out DIR [--seeds K]``: re-run one of the paper's experiments and report it.

* ``fig7`` (:mod:`trainers.reproduce.fig7`): the four 3-on-1 learning curves of Fig. 7;
* ``table1`` (:mod:`trainers.reproduce.table1`): the 1-vs-1 simultaneous learning and Table 1's rows;
* ``fig13`` / ``fig15`` (:mod:`trainers.reproduce.fig13`): the 5-on-4 gate with / without the
  receivers' state value estimators;
* ``neural`` (:mod:`trainers.reproduce.neural`): the tabular gate against the neural gate on the 9
  values and on the raw observation (the comparison the paper makes with Kalyanakrishnan et al.);
* ``workers`` (:mod:`trainers.reproduce.workers`): not a figure of the paper but the claim of the
  distributed runner: the same seeds on 0, 1, 2 and 4 workers give the same success curve within noise.

Each writes into ``DIR``: ``results.json``, a PNG plot, a markdown table with the paper's numbers
beside ours, and ``runs/<config>__seed<k>/`` (ordinary run folders: ``mas eval`` works on them).
Training runs (and table1's evaluations) go to ``--workers`` processes (default ``os.cpu_count()``).
A run folder that already holds a finished run of the same resolved config is reused, so an
interrupted ``reproduce`` picks up where it stopped. ``--set KEY=VALUE`` overrides a key of every
config (e.g. ``--set trials=60 --set game.options.schedule_stage=20`` for a quick look).
"""

from __future__ import annotations

from pathlib import Path

FAMILY = {"fig7": "pass3on1", "table1": "pass3on1", "fig13": "offense5on4", "fig15": "offense5on4",
          "workers": "pass3on1"}  # the game family of each experiment's configs


def reproduce(name: str, out: str | Path, *, seeds: int = 3, workers: int | None = None,
              overrides: list[str] | None = None, eval_trials: int = 500, address: str | None = None,
              game_version: int | None = None, raw_factor: int | None = None) -> dict:
    from trainers.errors import ConfigError

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    if name == "all":
        from trainers.reproduce import all as everything

        return everything.run(out, seeds=seeds, game_version=game_version, workers=workers, address=address,
                              eval_trials=eval_trials, overrides=list(overrides or []), raw_factor=raw_factor or 1)
    if name == "neural":
        from trainers.reproduce import neural

        return neural.run(out, seeds=seeds, workers=workers, overrides=list(overrides or []), eval_trials=eval_trials,
                          game_version=game_version, raw_factor=raw_factor or 10)
    if game_version is not None and name in FAMILY:
        overrides = [f"game.name={FAMILY[name]}_v{game_version}", *(overrides or [])]
    if name == "fig7":
        from trainers.reproduce import fig7

        return fig7.run(out, seeds=seeds, workers=workers, overrides=list(overrides or []))
    if name == "table1":
        from trainers.reproduce import table1

        return table1.run(out, seeds=seeds, workers=workers, overrides=list(overrides or []),
                          eval_trials=eval_trials)
    if name in ("fig13", "fig15"):
        from trainers.reproduce import fig13

        return fig13.run(out, seeds=seeds, workers=workers, overrides=list(overrides or []),
                         eval_trials=eval_trials, figure=name)
    if name == "workers":
        from trainers.reproduce import workers as invariance

        return invariance.run(out, seeds=seeds, overrides=list(overrides or []))
    raise ConfigError(f"reproduce: unknown experiment {name!r} (all | fig7 | table1 | fig13 | fig15 | neural | "
                      "workers)")
