"""TensorBoard scalars of a gridsim-train run (`gridsim-train --tensorboard DIR`).

Written with PyTorch's own writer (torch.utils.tensorboard.SummaryWriter, which needs the
`tensorboard` package); view them with `tensorboard --logdir DIR`. The x axis is the episode
number (from 1). Tags:

* `train/episode_return`, `train/episode_return_moving_avg` (over --ma-window episodes),
  `train/episode_length`, `train/exploration_noise` (the noise std of the episode);
* `train/critic_loss`, `train/actor_loss`, `train/q_mean`: means over the episode's gradient
  updates (absent for episodes before learning starts);
* `time/simulation_s`, `time/learning_s`: the episode's wall time in env calls and in learning;
* `eval/return_mean`, `eval/return_min`, `eval/return_max`: the deterministic actor on the held-out
  evaluation episodes (every --eval-every episodes).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

__all__ = ["TensorBoardLogger"]

# DDPG.update's result keys -> tags.
_LOSS_TAGS = {"critic_loss": "train/critic_loss", "actor_loss": "train/actor_loss", "q": "train/q_mean"}


class TensorBoardLogger:
    """Collects a run's scalars and writes them to event files under `logdir`."""

    def __init__(self, logdir: str | Path):
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError as e:  # torch's writer imports the tensorboard package
            raise RuntimeError("--tensorboard needs the tensorboard package: pip install 'gridsim-client[tensorboard]' (or pip install tensorboard)") from e
        self.writer = SummaryWriter(log_dir=str(logdir))
        self._updates: dict[str, list[float]] = defaultdict(list)

    def watch(self, agent) -> None:
        """Records the losses of every `agent.update()` (whoever calls it: the training loop stays
        as it is)."""
        update = agent.update

        def update_and_record() -> dict[str, float]:
            out = update()
            for k, v in out.items():
                self._updates[k].append(v)
            return out

        agent.update = update_and_record

    def episode(self, st, moving_avg: float) -> None:
        """One finished training episode (an `EpisodeStats`)."""
        n = st.episode + 1
        w = self.writer
        w.add_scalar("train/episode_return", st.ret, n)
        w.add_scalar("train/episode_return_moving_avg", moving_avg, n)
        w.add_scalar("train/episode_length", st.length, n)
        w.add_scalar("train/exploration_noise", st.noise, n)
        w.add_scalar("time/simulation_s", st.sim_s, n)
        w.add_scalar("time/learning_s", st.learn_s, n)
        for k, values in self._updates.items():
            if values and k in _LOSS_TAGS:
                w.add_scalar(_LOSS_TAGS[k], float(np.mean(values)), n)
        self._updates.clear()

    def evaluation(self, episode: int, returns: list[float]) -> None:
        """Returns of the deterministic actor after `episode` training episodes."""
        r = np.asarray(returns, dtype=float)
        self.writer.add_scalar("eval/return_mean", float(r.mean()), episode)
        self.writer.add_scalar("eval/return_min", float(r.min()), episode)
        self.writer.add_scalar("eval/return_max", float(r.max()), episode)
        self.writer.flush()

    def close(self) -> None:
        self.writer.flush()
        self.writer.close()
