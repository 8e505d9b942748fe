"""What a training run shows its user: periodic greedy evaluations (``eval/``), 3-on-1 episode images,
the closing line, and a too-short ``mas reproduce fig7`` scaled or refused."""

from __future__ import annotations

import numpy as np
import pytest

from trainers.cli import main
from trainers.config import load_config
from trainers.distributed import Options, train
from trainers.registry import get_algo
from trainers.run_dir import MetricsLogger, RunContext, make_run_dir
from trainers.summary import closing_line

from tests.test_distributed import CFG, TINY, records


class Logger(MetricsLogger):
    """No event files; keeps the scalars and images it was given."""

    takes_scalars = True

    def __init__(self, run_dir):
        super().__init__(run_dir, tensorboard=False)
        self.scalars: list[tuple[str, float, int]] = []
        self.images: dict[int, np.ndarray] = {}

    def scalar(self, tag, value, step):
        self.scalars.append((tag, float(value), step))

    def image(self, tag, image, step):
        assert tag == "train/episode"
        self.images[step] = np.asarray(image)


def run(tmp_path, name: str, sets: list[str], options: Options) -> Logger:
    config = load_config(CFG, ["trials=7", *TINY, *sets])
    make_run_dir(config, tmp_path / name)
    with Logger(tmp_path / name) as logger:
        train(get_algo("modular"), config, RunContext(tmp_path / name, logger), options)
    return logger


@pytest.mark.parametrize("workers", [0, 2])
def test_periodic_greedy_evaluation_writes_eval_curves_and_leaves_training_alone(tmp_path, workers):
    options = Options(workers=workers, batch=2 if workers else None)
    plain = run(tmp_path, "plain", [], options)
    logged = run(tmp_path, "eval", ["logging.eval_every=3", "logging.eval_trials=4"], options)
    evals = [(tag, step) for tag, _, step in logged.scalars if tag.startswith("eval/")]
    want_steps = [2, 5] if workers == 0 else [3, 5]   # the trial that crosses each multiple of 3 (batches of 2)
    tags = ("eval/success_rate", "eval/failure_rate", "eval/draw_rate", "eval/passes")
    assert evals == [(tag, step) for step in want_steps for tag in tags]
    rates = {step: sum(v for tag, v, s in logged.scalars if s == step and tag.endswith("_rate")) for step in want_steps}
    assert rates == pytest.approx({step: 1.0 for step in want_steps})
    assert not [tag for tag, _, _ in plain.scalars if tag.startswith("eval/")]
    assert records(tmp_path / "eval") == records(tmp_path / "plain")   # learning off, its own seeds


@pytest.mark.parametrize("workers", [0, 2])
def test_3on1_runs_write_episode_images_every_image_every_trials(tmp_path, workers):
    logger = run(tmp_path, "img", ["algo.image_every=3", "logging.tensorboard=true"], Options(workers=workers))
    assert sorted(logger.images) == [0, 3, 6]
    image = logger.images[3]
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3 and image.std() > 0
    assert records(tmp_path / "img") == records(run(tmp_path, "none", [], Options(workers=workers)).run_dir)


def test_closing_line_gives_the_last_window_and_the_stages_of_a_scheduled_run():
    config = load_config(CFG, ["trials=9", "game.options.schedule_stage=3"])
    outcomes = ["success"] * 3 + ["failure", "draw", "draw"] + ["success", "draw", "failure"]
    line = closing_line(config, outcomes)
    assert line.startswith("9 trials; last 9: success 44.4 %, failure 22.2 %, draw 33.3 %")
    assert line.endswith("; stages (trials 1-3, 4-6, 7-9): success 100.0 / 0.0 / 33.3 %")
    unscheduled = load_config(CFG, ["trials=60", "game.options.interceptor=random"])
    line = closing_line(unscheduled, ["draw"] * 10 + ["success"] * 50)
    assert line == "60 trials; last 50: success 100.0 %, failure 0.0 %, draw 0.0 %"


def test_mas_train_ends_with_the_closing_line(tmp_path, capsys):
    main(["train", CFG, "--workers", "0", "--run-dir", str(tmp_path / "r"), "--set", "trials=6",
          *sum((["--set", s] for s in TINY), []), "--set", "game.options.schedule_stage=2"])
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("mas train: 6 trials; last 6: success") and "stages (trials 1-2, 3-4, 5-6)" in last


def test_a_too_short_fig7_is_scaled_to_three_stages_or_refused(tmp_path, capsys):
    from trainers.errors import ConfigError
    from trainers.reproduce import fig7

    assert fig7.fit_stages(["trials=60"]) == ["trials=60", "game.options.schedule_stage=20"]
    assert "stages are 20 trials each" in capsys.readouterr().err
    assert fig7.fit_stages(["trials=900"]) == ["trials=900"]
    with pytest.raises(ConfigError, match="trials=20 is too short .* trials >= 30"):
        fig7.fit_stages(["trials=20"])
    with pytest.raises(ConfigError, match="leaves stage 3 of schedule_stage=250 empty"):
        fig7.fit_stages(["trials=60", "game.options.schedule_stage=250"])
    res = fig7.run(tmp_path / "fig7", seeds=1, workers=1, overrides=["trials=30", "logging.tensorboard=false"])
    for data in res["configs"].values():
        assert all(np.isfinite(v) for v in data["stages"].values())
    assert "nan" not in (tmp_path / "fig7" / "fig7.md").read_text()
