"""DDPG (Lillicrap et al., 2016) for gridsim, in one file, after CleanRL's `ddpg_continuous_action.py`.

The study's agent: an actor and a critic with two hidden layers of 32 units (actor ReLU, ReLU,
Tanh; critic ReLU, ReLU, linear), Adam with lr 0.001 for both, discount 0.9, mini-batches of 128
from a replay memory of 10,000 transitions, Gaussian exploration noise whose standard deviation
starts at 1.6 and decays per episode (xi_{j+1} = r_d * xi_j), and soft target updates
(theta' <- rho * theta + (1 - rho) * theta'). Every number is a field of `Args`.

The environment's action space is [-1, 1] per controlled generator (GridSimEnv maps it onto the
Vref bounds); the noise is in those units. Observations are voltages in pu; the networks centre
and scale them (`obs_loc`, `obs_scale`, stored as buffers so a saved actor carries them).

Training is deterministic on CPU for a given seed: torch, numpy and the episodes' server seeds
(drawn from `np.random.SeedSequence([seed, episode])`, so a resumed run sees the same
disturbances as an uninterrupted one) all derive from `Args.seed`.
"""

from __future__ import annotations

import json
import random
import time
from dataclasses import asdict, dataclass
from typing import Any, Callable

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from .args import Args  # noqa: F401  (re-exported: the hyperparameters live in args.py, without torch)


def seed_everything(seed: int, deterministic: bool = True, threads: int = 1) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)
    if threads > 0:
        torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(deterministic)


def episode_server_seed(seed: int, episode: int) -> int:
    """The server seed of training episode `episode` (0-based) of a run seeded `seed`."""
    return int(np.random.SeedSequence([seed, episode]).generate_state(1, np.uint64)[0] >> np.uint64(1))


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


class Actor(nn.Module):
    """mu(s): obs -> 32 -> ReLU -> 32 -> ReLU -> n_actions -> Tanh, scaled onto the action space."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int = 32, obs_loc: float = 1.0, obs_scale: float = 0.05, act_low=-1.0, act_high=1.0):
        super().__init__()
        self.fc1 = nn.Linear(obs_dim, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.fc_mu = nn.Linear(hidden, act_dim)
        low = torch.tensor(np.broadcast_to(act_low, (act_dim,)).copy(), dtype=torch.float32)
        high = torch.tensor(np.broadcast_to(act_high, (act_dim,)).copy(), dtype=torch.float32)
        self.register_buffer("action_scale", (high - low) / 2.0)
        self.register_buffer("action_bias", (high + low) / 2.0)
        self.register_buffer("obs_loc", torch.full((obs_dim,), float(obs_loc)))
        self.register_buffer("obs_scale", torch.full((obs_dim,), float(obs_scale)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = (x - self.obs_loc) / self.obs_scale
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        return torch.tanh(self.fc_mu(x)) * self.action_scale + self.action_bias


class Critic(nn.Module):
    """Q(s, a): [obs, action] -> 32 -> ReLU -> 32 -> ReLU -> 1."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int = 32, obs_loc: float = 1.0, obs_scale: float = 0.05):
        super().__init__()
        self.fc1 = nn.Linear(obs_dim + act_dim, hidden)
        self.fc2 = nn.Linear(hidden, hidden)
        self.fc3 = nn.Linear(hidden, 1)
        self.register_buffer("obs_loc", torch.full((obs_dim,), float(obs_loc)))
        self.register_buffer("obs_scale", torch.full((obs_dim,), float(obs_scale)))

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        x = torch.cat([(x - self.obs_loc) / self.obs_scale, a], dim=1)
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        return self.fc3(x)


class ReplayBuffer:
    """A ring buffer of (obs, action, reward, next_obs, terminated)."""

    def __init__(self, capacity: int, obs_dim: int, act_dim: int):
        self.capacity = int(capacity)
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.actions = np.zeros((capacity, act_dim), np.float32)
        self.rewards = np.zeros((capacity,), np.float32)
        self.terminated = np.zeros((capacity,), np.float32)
        self.pos = 0
        self.size = 0

    def add(self, obs, action, reward: float, next_obs, terminated: bool) -> None:
        i = self.pos
        self.obs[i], self.actions[i], self.rewards[i], self.next_obs[i], self.terminated[i] = obs, action, reward, next_obs, float(terminated)
        self.pos = (self.pos + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator, device: torch.device):
        idx = rng.integers(0, self.size, size=batch_size)
        t = lambda a: torch.as_tensor(a[idx], device=device)  # noqa: E731
        return t(self.obs), t(self.actions), t(self.rewards), t(self.next_obs), t(self.terminated)

    def state_dict(self) -> dict[str, Any]:
        n = self.size
        return {
            "capacity": self.capacity,
            "pos": self.pos,
            "size": n,
            **{k: torch.from_numpy(getattr(self, k)[:n].copy()) for k in ("obs", "next_obs", "actions", "rewards", "terminated")},
        }

    def load_state_dict(self, d: dict[str, Any]) -> None:
        n = int(d["size"])
        for k in ("obs", "next_obs", "actions", "rewards", "terminated"):
            getattr(self, k)[:n] = d[k].numpy()
        self.pos, self.size = int(d["pos"]), n


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    with torch.no_grad():
        for tp, p in zip(target.parameters(), source.parameters()):
            tp.mul_(1.0 - tau).add_(p, alpha=tau)


class DDPG:
    """The agent: networks, targets, optimisers, replay memory and exploration noise."""

    def __init__(self, obs_dim: int, act_dim: int, args: Args | None = None, act_low=-1.0, act_high=1.0):
        self.args = args = args or Args()
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.device = resolve_device(args.device)
        net = dict(hidden=args.hidden, obs_loc=args.obs_loc, obs_scale=args.obs_scale)
        self.actor = Actor(obs_dim, act_dim, act_low=act_low, act_high=act_high, **net).to(self.device)
        self.actor_target = Actor(obs_dim, act_dim, act_low=act_low, act_high=act_high, **net).to(self.device)
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.critic = Critic(obs_dim, act_dim, **net).to(self.device)
        self.critic_target = Critic(obs_dim, act_dim, **net).to(self.device)
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=args.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=args.critic_lr)
        self.buffer = ReplayBuffer(args.buffer_size, obs_dim, act_dim)
        self.rng = np.random.default_rng(args.seed)
        self.noise = float(args.exploration_noise)
        self.updates = 0

    def act(self, obs: np.ndarray, explore: bool = True) -> np.ndarray:
        with torch.no_grad():
            a = self.actor(torch.as_tensor(obs, dtype=torch.float32, device=self.device).unsqueeze(0))[0].cpu().numpy()
        if explore and self.noise > 0:
            scale = self.actor.action_scale.cpu().numpy()
            a = a + self.rng.normal(0.0, self.noise * scale)
        low = (self.actor.action_bias - self.actor.action_scale).cpu().numpy()
        high = (self.actor.action_bias + self.actor.action_scale).cpu().numpy()
        return np.clip(a, low, high).astype(np.float32)

    def act_batch(self, obs: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
        """Actions for a batch of observations (k, obs_dim), each row with its own exploration
        noise std (k,) (None: no noise). One row gives exactly `act`'s action and draws."""
        with torch.no_grad():
            a = self.actor(torch.as_tensor(obs, dtype=torch.float32, device=self.device)).cpu().numpy()
        if noise is not None and np.any(noise > 0):
            scale = self.actor.action_scale.cpu().numpy()
            # float32 like `act`'s `self.noise * scale` (a Python float times a float32 array).
            a = a + self.rng.normal(0.0, np.asarray(noise, dtype=np.float32)[:, None] * scale)
        low = (self.actor.action_bias - self.actor.action_scale).cpu().numpy()
        high = (self.actor.action_bias + self.actor.action_scale).cpu().numpy()
        return np.clip(a, low, high).astype(np.float32)

    def update(self) -> dict[str, float]:
        """One critic update (and, every policy_frequency, an actor and target update)."""
        a = self.args
        obs, actions, rewards, next_obs, terminated = self.buffer.sample(a.batch_size, self.rng, self.device)
        with torch.no_grad():
            next_q = self.critic_target(next_obs, self.actor_target(next_obs)).view(-1)
            # Truncation is not termination: only a diverged episode stops the bootstrap.
            target = rewards + (1.0 - terminated) * a.gamma * next_q
        q = self.critic(obs, actions).view(-1)
        critic_loss = F.mse_loss(q, target)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        out = {"critic_loss": float(critic_loss.item()), "q": float(q.mean().item())}
        self.updates += 1
        if self.updates % a.policy_frequency == 0:
            actor_loss = -self.critic(obs, self.actor(obs)).mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            soft_update(self.actor_target, self.actor, a.tau)
            soft_update(self.critic_target, self.critic, a.tau)
            out["actor_loss"] = float(actor_loss.item())
        return out

    def end_episode(self) -> None:
        """Decays the exploration noise: xi_{j+1} = r_d * xi_j."""
        self.noise = self.next_noise(self.noise)

    def next_noise(self, noise: float) -> float:
        """The noise of the episode after one with noise `noise`."""
        return max(self.args.noise_min, noise * self.args.noise_decay)

    # -- checkpoints ---------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        return {
            "args": asdict(self.args),
            "obs_dim": self.obs_dim,
            "act_dim": self.act_dim,
            "actor": self.actor.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "buffer": self.buffer.state_dict(),
            "rng": json.dumps(self.rng.bit_generator.state),
            "torch_rng": torch.get_rng_state(),
            "noise": self.noise,
            "updates": self.updates,
        }

    def load_state_dict(self, d: dict[str, Any]) -> None:
        for k in ("actor", "actor_target", "critic", "critic_target", "actor_opt", "critic_opt"):
            getattr(self, k).load_state_dict(d[k])
        self.buffer.load_state_dict(d["buffer"])
        self.rng.bit_generator.state = json.loads(d["rng"])
        torch.set_rng_state(d["torch_rng"])
        self.noise = float(d["noise"])
        self.updates = int(d["updates"])

    @classmethod
    def from_state_dict(cls, d: dict[str, Any], **overrides: Any) -> "DDPG":
        args = Args.from_dict({**d["args"], **overrides})
        act_scale, act_bias = d["actor"]["action_scale"].numpy(), d["actor"]["action_bias"].numpy()
        agent = cls(int(d["obs_dim"]), int(d["act_dim"]), args, act_low=act_bias - act_scale, act_high=act_bias + act_scale)
        agent.load_state_dict(d)
        return agent


def save_actor(path, actor: Actor, meta: dict[str, Any]) -> None:
    """The actor alone, for evaluation: its state dict and what is needed to rebuild it."""
    obs_dim = actor.fc1.in_features
    act_dim = actor.fc_mu.out_features
    torch.save({"format": "gridsim-ddpg-actor/1", "obs_dim": obs_dim, "act_dim": act_dim, "hidden": actor.fc1.out_features, "state_dict": actor.state_dict(), "meta": meta}, path)


def load_actor(path, device: str = "cpu") -> tuple[Actor, dict[str, Any]]:
    """An actor saved by `save_actor` (or the actor of a full training checkpoint) and its meta."""
    d = torch.load(path, map_location=device, weights_only=True)
    if "state_dict" in d:
        sd, meta = d["state_dict"], d.get("meta", {})
        obs_dim, act_dim, hidden = int(d["obs_dim"]), int(d["act_dim"]), int(d["hidden"])
    elif "agent" in d:  # a training checkpoint
        sd, meta = d["agent"]["actor"], d.get("meta", {})
        obs_dim, act_dim, hidden = int(d["agent"]["obs_dim"]), int(d["agent"]["act_dim"]), int(d["agent"]["args"]["hidden"])
    else:
        raise ValueError(f"{path}: not a gridsim DDPG actor or training checkpoint")
    actor = Actor(obs_dim, act_dim, hidden)
    actor.load_state_dict(sd)
    actor.eval()
    return actor.to(device), meta


@dataclass
class EpisodeStats:
    episode: int
    """0-based episode index"""
    ret: float
    """episode return (sum of rewards)"""
    length: int
    terminated: bool
    """the simulation diverged"""
    noise: float
    """exploration noise std used in this episode"""
    server_seed: int
    disturbance: str
    """the disturbances drawn for the episode, e.g. "bus6:+48.2Mvar@5s" or
    "fault:bus7@5s clear:bus7@5.08333s trip:5-7(1)@5.08333s" (describe_disturbances)"""
    sim_s: float
    """wall time in env.reset/env.step (RPC + server simulation), s"""
    server_s: float
    """of which the server reported spending simulating, s"""
    learn_s: float
    """wall time in action selection and gradient updates, s"""


def _describe_load_change(d: dict) -> str:
    q, p = float(d.get("delta_q_mvar", 0.0)), float(d.get("delta_p_mw", 0.0))
    s = f"bus{d.get('bus')}:"
    if q:
        s += f"{q:+.1f}Mvar"
    if p:
        s += f"{p:+.1f}MW"
    return s


def _describe_event(e: dict) -> str:
    kind = e.get("kind", "")
    if kind == "change_load":
        what = _describe_load_change(e)
    elif kind == "bus_fault":
        r, x = float(e.get("r_pu", 0.0)), float(e.get("x_pu", 0.0))
        what = f"fault:bus{e.get('bus')}" + (f"(z={r:g}+j{x:g})" if r or x else "")
    elif kind == "clear_fault":
        what = f"clear:bus{e.get('bus')}"
    elif kind == "trip_branch":
        what = f"trip:{e.get('from_bus')}-{e.get('to_bus')}({e.get('circuit') or '1'})"
    elif kind == "trip_generator":
        what = f"trip:gen{e.get('bus')}({e.get('id') or '1'})"
    else:  # a kind this client does not know yet
        what = kind or "event"
    return what + f"@{float(e.get('time_s', 0.0)):g}s"


def describe_disturbances(ds: list[dict], events: list[dict] | None = None) -> str:
    """An episode's disturbance for the training logs, from its reset info: `events` (the info's
    "events", every engine event: load changes "bus6:+48.2Mvar@5s", a fault "fault:bus7@5s" (with
    "(z=R+jX)" when not bolted), its clearing "clear:bus7@5.08333s", branch trips
    "trip:5-7(1)@5.08333s", generator trips "trip:gen3(1)@5s") when given and not empty, else the
    load changes `ds` (the info's "disturbances"; a server without the events field). "none" when
    there is no disturbance."""
    if events:
        return " ".join(_describe_event(e) for e in events)
    return " ".join(_describe_load_change(d) + f"@{float(d.get('time_s', 0.0)):g}s" for d in ds) or "none"


def _events_of(infos: dict, i: int) -> list[dict] | None:
    """Environment i's "events" of a vector reset's infos (None when the infos have none)."""
    ev = infos.get("events")
    return None if ev is None or ev[i] is None else list(ev[i])


def run_episode(env, agent: DDPG, server_seed: int, explore: bool = True, learn: bool = True) -> tuple[float, int, bool, str, float, float, float]:
    """One episode; returns (return, steps, terminated, disturbances, sim_s, server_s, learn_s)."""
    sim_s = learn_s = server_s = 0.0
    t = time.perf_counter()
    obs, info = env.reset(options={"server_seed": server_seed})
    sim_s += time.perf_counter() - t
    server_s += getattr(env.unwrapped, "last_server_wall_ms", 0.0) / 1e3
    dist = describe_disturbances(info.get("disturbances", []), info.get("events"))
    if info.get("terminated"):  # diverged in the warm-up: nothing to learn from
        return 0.0, 0, True, dist, sim_s, server_s, learn_s
    ret, steps, terminated, done = 0.0, 0, False, False
    while not done:
        t = time.perf_counter()
        action = agent.act(obs, explore=explore)
        learn_s += time.perf_counter() - t
        t = time.perf_counter()
        next_obs, reward, terminated, truncated, info = env.step(action)
        sim_s += time.perf_counter() - t
        server_s += getattr(env.unwrapped, "last_server_wall_ms", 0.0) / 1e3
        t = time.perf_counter()
        if learn:
            agent.buffer.add(obs, action, reward, next_obs, terminated)
            if agent.buffer.size >= max(agent.args.learning_starts, agent.args.batch_size):
                for _ in range(agent.args.updates_per_step):
                    agent.update()
        learn_s += time.perf_counter() - t
        obs, ret, steps, done = next_obs, ret + reward, steps + 1, terminated or truncated
    return ret, steps, terminated, dist, sim_s, server_s, learn_s


def train(env, agent: DDPG, episodes: int, start_episode: int = 0, on_episode: Callable[[EpisodeStats], None] | None = None) -> list[EpisodeStats]:
    """Trains `agent` on `env` for episodes start_episode .. episodes-1."""
    out = []
    for j in range(start_episode, episodes):
        noise = agent.noise
        seed = episode_server_seed(agent.args.seed, j)
        ret, steps, term, dist, sim_s, server_s, learn_s = run_episode(env, agent, seed)
        agent.end_episode()
        st = EpisodeStats(j, ret, steps, term, noise, seed, dist, sim_s, server_s, learn_s)
        out.append(st)
        if on_episode is not None:
            on_episode(st)
    return out


def train_vector(envs, agent: DDPG, episodes: int, start_episode: int = 0, on_round: Callable[[list[EpisodeStats]], None] | None = None) -> list[EpisodeStats]:
    """Trains `agent` on a GridSimVectorEnv of N environments (autoreset_mode DISABLED) for
    episodes start_episode .. episodes-1, in rounds of N episodes run side by side.

    A round starts episodes j .. j+N-1 in environments 0 .. N-1, each with the server seed and
    the exploration noise that episode has in a one-environment run (episode_server_seed(seed,
    j+i); xi_{j+i}, the noise decayed once per earlier episode), steps them together (one StepBatch
    per step; an environment whose episode ended waits) and, when all have ended, decays the noise
    once per episode and reports them in episode order to `on_round` (a checkpoint there holds
    whole rounds only, so a resumed run equals an uninterrupted one).
    Learning: each transition goes to the replay memory, and each one (once the memory holds
    learning_starts) earns `updates_per_step` gradient updates, so a vector step of N transitions
    gives N updates and the updates per sample are those of one environment. With N = 1 this is
    `train` exactly, step for step and draw for draw (tests/test_train_vector.py).
    An episode's sim_s and learn_s are its share of its round's (the round's time / its
    episodes); server_s is its own session's simulation time (sessions run in parallel).
    """
    n = envs.num_envs
    a = agent.args
    warm = max(a.learning_starts, a.batch_size)
    out: list[EpisodeStats] = []
    j = start_episode
    while j < episodes:
        m = min(n, episodes - j)
        ids = list(range(j, j + m))
        seeds = [episode_server_seed(a.seed, e) for e in ids]
        noise = [agent.noise]
        for _ in range(m - 1):
            noise.append(agent.next_noise(noise[-1]))
        mask = np.zeros(n, dtype=np.bool_)
        mask[:m] = True
        sim_s = learn_s = 0.0
        server_s = np.zeros(n)
        t = time.perf_counter()
        obs, info = envs.reset(options={"reset_mask": mask, "server_seed": seeds + [0] * (n - m)})
        sim_s += time.perf_counter() - t
        server_s[:m] += envs.last_server_wall_ms[:m] / 1e3
        dists = [describe_disturbances(info["disturbances"][i], _events_of(info, i)) for i in range(m)]
        terminated = np.zeros(n, dtype=np.bool_)
        terminated[:m] = info["terminated"][:m]  # diverged in the warm-up: nothing to learn from
        active = mask & ~terminated
        noise_of = np.zeros(n)
        noise_of[:m] = noise
        rets = np.zeros(n)
        lengths = np.zeros(n, dtype=np.int64)
        while active.any():
            live = np.flatnonzero(active)
            t = time.perf_counter()
            actions = np.zeros(envs.action_space.shape, dtype=np.float32)
            actions[live] = agent.act_batch(obs[live], noise_of[live])
            learn_s += time.perf_counter() - t
            t = time.perf_counter()
            next_obs, rewards, term, trunc, _ = envs.step(actions)
            sim_s += time.perf_counter() - t
            server_s[live] += envs.last_server_wall_ms[live] / 1e3
            t = time.perf_counter()
            updates = 0
            for i in live:
                agent.buffer.add(obs[i], actions[i], rewards[i], next_obs[i], term[i])
                if agent.buffer.size >= warm:
                    updates += a.updates_per_step
            for _ in range(updates):
                agent.update()
            learn_s += time.perf_counter() - t
            rets[live] += rewards[live]
            lengths[live] += 1
            terminated[live] = term[live]
            active[live] = ~(term[live] | trunc[live])
            obs = next_obs
        stats = []
        for i, e in enumerate(ids):
            agent.end_episode()
            stats.append(EpisodeStats(e, float(rets[i]), int(lengths[i]), bool(terminated[i]), float(noise[i]), seeds[i], dists[i], sim_s / m, float(server_s[i]), learn_s / m))
        out += stats
        if on_round is not None:
            on_round(stats)
        j += m
    return out


def evaluate(env, actor: Actor, server_seeds: list[int]) -> list[float]:
    """Returns of the deterministic policy (no noise) on episodes with these server seeds
    (CleanRL's `ddpg_eval`)."""
    returns = []
    device = next(actor.parameters()).device
    for s in server_seeds:
        obs, info = env.reset(options={"server_seed": s})
        done, ret = bool(info.get("terminated")), 0.0
        while not done:
            with torch.no_grad():
                a = actor(torch.as_tensor(obs, device=device).unsqueeze(0))[0].cpu().numpy()
            obs, r, term, trunc, _ = env.step(a)
            ret += r
            done = term or trunc
        returns.append(ret)
    return returns
