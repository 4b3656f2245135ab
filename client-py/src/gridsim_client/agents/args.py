"""The DDPG agent's hyperparameters (`Args`), in a module of their own without torch, so that
`gridsim-train --help` (whose options are these fields) starts without importing torch.
`gridsim_client.agents.ddpg` re-exports `Args`."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any


@dataclass
class Args:
    seed: int = 1
    """seed of torch, numpy and the episodes' disturbances"""
    hidden: int = 32
    """units in each of the two hidden layers of the actor and the critic"""
    actor_lr: float = 1e-3
    """Adam learning rate of the actor"""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic"""
    gamma: float = 0.9
    """discount factor"""
    batch_size: int = 128
    """mini-batch size of each update"""
    buffer_size: int = 10_000
    """replay memory size, transitions"""
    exploration_noise: float = 1.6
    """initial standard deviation xi_0 of the Gaussian exploration noise (action units, [-1, 1])"""
    noise_decay: float = 0.99
    """r_d: xi_{j+1} = r_d * xi_j after each episode (0.99 halves it every 69 episodes and brings
    1.6 below CleanRL's 0.1 after 276)"""
    noise_min: float = 0.0
    """floor of the exploration noise"""
    tau: float = 0.005
    """rho, the soft target update rate (CleanRL's default)"""
    learning_starts: int = 128
    """transitions in the replay memory before the updates start (one mini-batch)"""
    updates_per_step: int = 1
    """gradient updates per environment step (per transition: with N environments, N times
    this per vector step, so the updates per sample stay the study's)"""
    policy_frequency: int = 1
    """actor and target updates every this many critic updates (1: DDPG; 2: CleanRL's default)"""
    obs_loc: float = 1.0
    """observations are fed to the networks as (obs - obs_loc) / obs_scale (voltages around 1 pu)"""
    obs_scale: float = 0.05
    """see obs_loc"""
    torch_threads: int = 1
    """torch CPU threads (the networks are tiny; 1 is fastest and reproducible)"""
    torch_deterministic: bool = True
    """torch.use_deterministic_algorithms"""
    device: str = "cpu"
    """torch device ("cpu", "cuda", "auto")"""

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Args":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})
