"""MetricsLogger's TensorBoard events: every tag at the steps and values that one ``SummaryWriter.add_scalar``
per scalar gives (read back with EventAccumulator), images, ``log_every``, flushing, and the hparams summaries."""

from __future__ import annotations

import io
import itertools
import time

import numpy as np
import pytest

from trainers import run_dir
from trainers.run_dir import MetricsLogger

ea = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")


class Clock:
    """``run_dir``'s ``time`` with a ``perf_counter`` that ticks alike in every run (``perf/episodes_per_s``)."""

    def __init__(self):
        self._ticks = itertools.count(1.0, 0.25)

    def perf_counter(self) -> float:
        return next(self._ticks)

    def __getattr__(self, name):
        return getattr(time, name)


class Reference(MetricsLogger):
    """The logger's events as ``torch.utils.tensorboard.SummaryWriter`` writes them: one ``add_scalar`` event per
    scalar, ``add_image`` per image (what the logger wrote before its scalars were gathered into events)."""

    takes_scalars = True

    def __init__(self, path, log_every: int):
        from torch.utils.tensorboard import SummaryWriter

        super().__init__(path, tensorboard=False, log_every=log_every)
        self.writer = SummaryWriter(log_dir=str(path))

    def scalar(self, tag, value, step):
        if not tag.startswith(run_dir.TAG_PREFIXES):
            raise ValueError(tag)
        self.writer.add_scalar(tag, float(value), step)

    def image(self, tag, image, step):
        self.writer.add_image(tag, image, step, dataformats="HWC")

    def close(self):
        super().close()
        self.writer.close()


def picture(k: int) -> np.ndarray:
    img = np.zeros((24, 40, 3), dtype=np.uint8)
    img[:, : 2 + k % 30] = (230, 0, 200)
    img[k % 24, :, 1] = 255
    return img


def script(n: int = 60, seed: int = 0) -> list[tuple]:
    """A run's calls, alike for every logger: records (nested fields, lists that grow, None, numpy and bool
    values), a trial log's scalars after each record, images, and a learner's perf/ scalars for batches of
    trials (a tag twice at one step, a step already passed)."""
    rng = np.random.default_rng(seed)
    calls = []
    for k in range(n):
        n_modules = 1 + k // 20
        record = {"trial": k, "outcome": ("success", "failure", "draw")[rng.integers(3)],
                  "passes": np.int64(rng.integers(4)), "frames": int(rng.integers(50, 400)), "epsilon": 0.2,
                  "actions": {"pass_1": int(rng.integers(3)), "dribble": int(rng.integers(3))},
                  "passer_0": {"module": int(rng.integers(n_modules)), "n_modules": n_modules,
                               "reliability": [float(x) for x in rng.random(n_modules)],
                               "prediction_error": None if k % 4 == 0 else np.float32(rng.random()),
                               "spawned": bool(k % 20 == 0)},
                  "wall_s": float(rng.random())}
        calls.append(("write", record, k % 5 != 0))
        calls.append(("trial_log", k, float(rng.random()), float(rng.random())))
        if k % 10 == 0:
            calls.append(("image", k))
        if k % 7 == 6:
            calls.append(("scalar", "perf/merge_ms", float(rng.random()), k))
            calls.append(("scalar", "perf/workers", 2, k))
            calls.append(("scalar", "perf/workers", 3, k))
            calls.append(("scalar", "perf/staleness", int(rng.integers(3)), k - 3))
    calls.append(("scalar", "perf/learner_fraction", 0.25, n))
    calls.append(("scalar", "eval/success_rate", 0.5, n))
    return calls


def play(logger: MetricsLogger, calls: list[tuple]) -> None:
    with logger:
        for call in calls:
            if call[0] == "write":
                logger.write(call[1], flush=call[2])
            elif call[0] == "trial_log":  # as GateTrialLog.log: images every trial, scalars when due
                _, k, rate, freq = call
                if logger.scalars_due:
                    logger.scalar("train/success_rate", rate, k)
                    logger.scalar("train/action_freq/pass_1", freq, k)
            elif call[0] == "image":
                logger.image("train/episode", picture(call[1]), call[1])
            else:
                logger.scalar(*call[1:])


def read(path):
    from PIL import Image

    acc = ea.EventAccumulator(str(path), size_guidance={ea.SCALARS: 0, ea.IMAGES: 0})
    acc.Reload()
    scalars = {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}
    images = {tag: [(e.step, e.width, e.height, np.asarray(Image.open(io.BytesIO(e.encoded_image_string))))
                    for e in acc.Images(tag)] for tag in acc.Tags()["images"]}
    return scalars, images


def events_in(path) -> int:
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader

    (file,) = path.glob("events.out.tfevents.*")
    return sum(1 for _ in EventFileLoader(str(file)).Load())


@pytest.mark.parametrize("log_every", [1, 3])
def test_every_tag_has_the_steps_and_values_of_one_add_scalar_each(tmp_path, monkeypatch, log_every):
    calls = script()
    for name, make in (("new", lambda p: MetricsLogger(p, tensorboard=True, log_every=log_every)),
                       ("reference", lambda p: Reference(p, log_every))):
        (tmp_path / name).mkdir()
        monkeypatch.setattr(run_dir, "time", Clock())
        play(make(tmp_path / name), calls)
    scalars, images = read(tmp_path / "new")
    ref_scalars, ref_images = read(tmp_path / "reference")

    assert scalars == ref_scalars
    assert {"train/passes", "train/passer_0/reliability/2", "train/passer_0/prediction_error", "perf/wall_s",
            "train/success_rate_50", "perf/episodes_per_s", "train/success_rate", "perf/workers",
            "eval/success_rate"} <= set(scalars)
    due = [k for k in range(60) if (k + 1) % log_every == 0]   # log_every thins the per-trial scalars
    assert [s for s, _ in scalars["train/passes"]] == [s for s, _ in scalars["train/success_rate"]] == due
    assert [s for s, _ in scalars["perf/workers"]] == [k for k in range(60) if k % 7 == 6 for _ in (2, 3)]
    assert scalars.keys() == ref_scalars.keys() and len(scalars) > 15

    assert [(s, w, h) for s, w, h, _ in images["train/episode"]] == [(k, 40, 24) for k in range(0, 60, 10)]
    for (*_, pixels), (*_, ref_pixels) in zip(images["train/episode"], ref_images["train/episode"]):
        assert np.array_equal(pixels, ref_pixels)
    assert images.keys() == ref_images.keys()

    assert (tmp_path / "new" / "metrics.jsonl").read_bytes() == (tmp_path / "reference" / "metrics.jsonl").read_bytes()
    # the scalars logged together at one step are one event, not one each
    assert events_in(tmp_path / "new") * 4 < events_in(tmp_path / "reference")


def test_image_pixels_are_the_arrays_given(tmp_path):
    rng = np.random.default_rng(1)
    rgb = rng.integers(0, 256, (30, 50, 3), dtype=np.uint8)
    with MetricsLogger(tmp_path) as logger:
        logger.image("train/episode", rgb, 7)
        logger.image("eval/grey", rgb[:, :, :1], 8)
    _, images = read(tmp_path)
    ((step, width, height, pixels),) = images["train/episode"]
    assert (step, width, height) == (7, 50, 30) and np.array_equal(pixels, rgb)
    ((_, _, _, grey),) = images["eval/grey"]
    assert np.array_equal(grey, np.repeat(rgb[:, :, :1], 3, axis=2))


def test_an_image_of_another_shape_is_refused_at_once(tmp_path):
    with MetricsLogger(tmp_path) as logger:
        with pytest.raises(ValueError, match="shape"):
            logger.image("train/episode", np.zeros((20, 30), np.uint8), 0)


def test_close_writes_everything(tmp_path):
    """Nothing reaches the file before ``close`` (flush_secs an hour), everything after it."""
    logger = MetricsLogger(tmp_path, flush_secs=3600)
    for k in range(5):
        logger.write({"trial": k, "outcome": "success", "passes": 1})
        logger.scalar("train/extra", k / 10, k)
    logger.image("train/episode", picture(4), 4)
    logger.close()
    logger.close()  # twice: a no-op
    scalars, images = read(tmp_path)
    assert [s for s, _ in scalars["train/extra"]] == [s for s, _ in scalars["perf/episodes_per_s"]] == list(range(5))
    assert [s for s, *_ in images["train/episode"]] == [4]
    assert not logger.takes_scalars


def test_scalars_reach_the_file_while_the_run_goes_on(tmp_path):
    """A run that dies loses only its last moments: the event file is flushed every ``flush_secs`` while the
    logger is open; all but the step still being logged are on disk without ``close``."""
    with MetricsLogger(tmp_path, flush_secs=0.05) as logger:
        for k in range(10):
            logger.write({"trial": k, "outcome": "failure", "passes": 0})
        deadline = time.monotonic() + 30
        while True:
            steps = [s for s, _ in read(tmp_path)[0].get("train/passes", [])]
            if steps == list(range(9)) or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert steps == list(range(9))


def test_hparams_are_written_for_the_hparams_plugin(tmp_path):
    from tensorboard.plugins.hparams import metadata

    params = {"algo.alpha": 0.001, "algo.estimators": True, "game.name": "offense5on4", "trials": 5000}
    with MetricsLogger(tmp_path) as logger:
        logger.write({"trial": 0, "outcome": "success", "passes": 2})
        logger.hparams(params, {"eval/success_rate": 0.3}, step=5000)
        with pytest.raises(ValueError, match="success"):
            logger.hparams(params, {"success": 0.3})
        with pytest.raises(TypeError):
            logger.hparams({"algo.learners": [1, 2]}, {"eval/success_rate": 0.4})  # nothing written
    acc = ea.EventAccumulator(str(tmp_path))
    acc.Reload()
    content = acc.PluginTagToContent(metadata.PLUGIN_NAME)
    start = metadata.parse_session_start_info_plugin_data(content[metadata.SESSION_START_INFO_TAG])
    assert start.hparams["algo.alpha"].number_value == 0.001
    assert start.hparams["algo.estimators"].bool_value is True
    assert start.hparams["game.name"].string_value == "offense5on4"
    assert start.hparams["trials"].number_value == 5000
    experiment = metadata.parse_experiment_plugin_data(content[metadata.EXPERIMENT_TAG])
    assert sorted(h.name for h in experiment.hparam_infos) == sorted(params)
    assert [m.name.tag for m in experiment.metric_infos] == ["eval/success_rate"]
    assert [(e.step, e.value) for e in acc.Scalars("eval/success_rate")] == [(5000, pytest.approx(0.3))]
    assert [e.step for e in acc.Scalars("train/passes")] == [0]


def test_without_tensorboard_nothing_but_metrics(tmp_path):
    with MetricsLogger(tmp_path, tensorboard=False) as logger:
        logger.write({"trial": 0, "outcome": "draw", "passes": 0})
        logger.scalar("train/x", 1.0, 0)
        logger.image("train/episode", picture(0), 0)
        logger.hparams({"seed": 0}, {"eval/success_rate": 0.1})
        assert not logger.takes_scalars and not logger.scalars_due
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.jsonl"]
