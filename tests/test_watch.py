"""`mas watch`: a GIF of a config's game (random play) and of a trained run (its learned policy)."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from trainers.cli import main

ROOT = Path(__file__).resolve().parents[1]
MAGENTA = np.array([230, 0, 200])


def frames_of(path: Path) -> list[np.ndarray]:
    frames = imageio.mimread(path)
    assert len(frames) > 5
    return frames


def test_watch_a_config_writes_a_gif_of_one_episode(tmp_path, capsys):
    out = tmp_path / "game.gif"
    main(["watch", str(ROOT / "configs/pass3on1_random.yaml"), "--out", str(out), "--every", "3"])
    frames = frames_of(out)
    assert frames[0].shape[:2] == (560, 800)
    assert (frames[0][:, :, :3] == MAGENTA).all(axis=2).any()  # the passer is drawn
    assert not np.array_equal(frames[1], frames[-1])  # something moved
    assert str(out) in capsys.readouterr().out


def test_watch_a_trained_run_plays_its_learned_tables(tmp_path, capsys):
    run = tmp_path / "run"
    main(["train", str(ROOT / "configs/duel1v1.yaml"), "--set", "trials=5", "--run-dir", str(run), "--workers", "0",
          "--set", "logging.tensorboard=false"])
    main(["watch", str(run), "--episodes", "2"])
    frames_of(run / "watch.gif")
    assert "2 episode(s)" in capsys.readouterr().out


def test_watch_refuses_a_missing_target(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["watch", str(tmp_path / "nope.yaml")])
    assert exc.value.code == 2 and "nope.yaml" in capsys.readouterr().err


@pytest.mark.parametrize("config, sets, label", [
    ("duel1v1.yaml", [], "passer_0: LM"),
    ("offense5on4.yaml", ["algo.pretrain.trials=40", "algo.image_every=0"], "offense_"),
])
def test_watch_strip_is_twelve_labelled_views_of_one_greedy_episode(tmp_path, capsys, monkeypatch, config, sets,
                                                                     label):
    from trainers import images

    run = tmp_path / "run"
    main(["train", str(ROOT / "configs" / config), "--set", "trials=4", "--run-dir", str(run), "--workers", "0",
          "--set", "logging.tensorboard=false", "--set", f"algo.pretrain.cache={tmp_path / 'cache'}"
          if "offense" in config else "seed=0", *sum((["--set", s] for s in sets), [])])
    seen = {}
    write = images.write_strip

    def spy(views, path, title, **kw):
        seen["labels"] = [views.labels[i] for i in images.spread(len(views.frames))]
        write(views, path, title, **kw)

    monkeypatch.setattr("trainers.watch.write_strip", spy)
    out = tmp_path / "strip.png"
    main(["watch", str(run), "--strip", str(out)])
    picture = imageio.imread(out)
    assert picture.ndim == 3 and picture.shape[1] > 600 and picture.std() > 0
    assert len(seen["labels"]) == 12 and all(label in text for text in seen["labels"][1:])
    assert str(out) in capsys.readouterr().out
