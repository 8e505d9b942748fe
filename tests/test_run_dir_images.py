"""MetricsLogger.image writes a real TensorBoard image event and refuses a tag outside the namespaces."""

from __future__ import annotations

import numpy as np
import pytest

from trainers.run_dir import MetricsLogger


def test_image_is_written_to_tensorboard(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import IMAGES, EventAccumulator

    picture = np.zeros((20, 30, 3), dtype=np.uint8)
    picture[:, :15] = (230, 0, 200)
    with MetricsLogger(tmp_path, tensorboard=True, log_every=1) as logger:
        logger.image("train/episode", picture, 3)
        with pytest.raises(ValueError, match="episode"):
            logger.image("episode", picture, 3)
    acc = EventAccumulator(str(tmp_path), size_guidance={IMAGES: 0})
    acc.Reload()
    (event,) = acc.Images("train/episode")
    assert event.step == 3 and (event.width, event.height) == (30, 20)
