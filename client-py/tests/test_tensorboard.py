"""gridsim-train --tensorboard: a short run writes event files with the documented tags (read back
with TensorBoard's own EventAccumulator), the CSV stays and matches them."""

import csv

import pytest

from gridsim_client.cli import train_main

event_accumulator = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")


def test_tensorboard_scalars(server, tmp_path):
    tb = tmp_path / "tb"
    out = tmp_path / "run"
    code = train_main(["--target", server, "--case", "ieee9", "--episodes", "4", "--seed", "3", "--out", str(out), "--no-progress",
                       "--tensorboard", str(tb), "--eval-every", "2", "--eval-episodes", "2", "--ma-window", "2"])
    assert code == 0
    assert list(tb.glob("events.out.tfevents.*")), list(tb.iterdir())
    acc = event_accumulator.EventAccumulator(str(tb))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    expected = {"train/episode_return", "train/episode_return_moving_avg", "train/episode_length", "train/exploration_noise",
                "train/critic_loss", "train/actor_loss", "train/q_mean", "time/simulation_s", "time/learning_s",
                "eval/return_mean", "eval/return_min", "eval/return_max"}
    assert expected <= tags, expected - tags

    rows = list(csv.DictReader((out / "returns.csv").open()))
    assert [int(r["episode"]) for r in rows] == [1, 2, 3, 4]
    ret = acc.Scalars("train/episode_return")
    assert [e.step for e in ret] == [1, 2, 3, 4]
    assert [e.value for e in ret] == pytest.approx([float(r["return"]) for r in rows], rel=1e-6)
    assert [e.value for e in acc.Scalars("train/episode_return_moving_avg")] == pytest.approx([float(r["moving_avg"]) for r in rows], rel=1e-6)
    assert [e.value for e in acc.Scalars("train/exploration_noise")] == pytest.approx([float(r["noise"]) for r in rows], rel=1e-6)
    # Learning starts after 128 transitions (the third episode): losses from then on.
    assert [e.step for e in acc.Scalars("train/critic_loss")] == [3, 4]
    ev = acc.Scalars("eval/return_mean")
    assert [e.step for e in ev] == [2, 4]
    assert all(e.value < 0 for e in ev)
    assert all(lo.value <= m.value <= hi.value for lo, m, hi in zip(acc.Scalars("eval/return_min"), ev, acc.Scalars("eval/return_max")))
