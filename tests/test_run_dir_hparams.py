"""``MetricsLogger.hparams``: a run's config values against its final metrics, as TensorBoard's hparams
plugin reads them (the experiment and session summaries, and the metric as a scalar)."""

from __future__ import annotations

import pytest

from trainers.config import load_config
from trainers.run_dir import MetricsLogger, hparams_of

from tests.test_cli_train import PASS


def test_hparams_are_written_as_the_plugin_reads_them(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    from tensorboard.plugins.hparams import plugin_data_pb2

    params = hparams_of(load_config(PASS))
    assert params["algo.name"] == "random" and params["trials"] > 0 and "game.options" in params
    with MetricsLogger(tmp_path) as logger:
        logger.hparams(params, {"train/final_success": 0.25})
    acc = EventAccumulator(str(tmp_path))
    acc.Reload()
    content = acc.PluginTagToContent("hparams")
    start = plugin_data_pb2.HParamsPluginData.FromString(content["_hparams_/session_start_info"])
    got = {k: v.string_value or v.number_value for k, v in start.session_start_info.hparams.items()}
    assert got["algo.name"] == "random" and got["trials"] == params["trials"]
    assert [e.value for e in acc.Scalars("train/final_success")] == [0.25]


def test_hparams_metrics_must_be_namespaced(tmp_path):
    with MetricsLogger(tmp_path, tensorboard=False) as logger, pytest.raises(ValueError, match="final"):
        logger.hparams({"a": 1}, {"final": 0.5})
