"""Train RLlib's SAC (the new API stack: RLModule, Learner, EnvRunner) on gridsim, with
GridSimEnv unchanged and 2 env runners (`num_env_runners=2`).

Needs RLlib: pip install './client-py[rllib]' (RLlib pins its gymnasium version, which is why it
is not in the default install). Then, on one machine:

    python client-py/examples/rllib_sac.py --iterations 20

Each env runner is a Ray actor that starts its own gridsim-server on its node (the node's
installed binary, a free loopback port), so the same command trains on a cluster
(`ray start --head` here, `ray start --address HEAD:6379` on the others, with gridsim-server
and gridsim-client installed on each node) with --ray-address auto. --target HOST:PORT uses one
given server instead.
"""

from __future__ import annotations

import argparse
import json

import ray
from ray.rllib.algorithms.sac import SACConfig
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.tune.registry import register_env

ENV_NAME = "gridsim-ieee9"


def make_env(env_config: dict):
    """The env creator RLlib calls in each env runner: a plain GridSimEnv."""
    from gridsim_client import GridSimEnv
    from gridsim_client._server import LocalServer

    target = env_config.get("target")
    if not target:
        # One server per env runner process, stopped (SIGTERM) when that process exits.
        server = LocalServer(die_with_parent=True).start()
        _servers.append(server)
        target = server.target
    return GridSimEnv(target, case=env_config.get("case", "ieee9"), reward=env_config.get("reward"))


_servers: list = []  # the servers this process started (kept alive with it)


def build_config(target: str | None, case: str, reward: str | None, seed: int) -> SACConfig:
    return (
        SACConfig()
        .environment(ENV_NAME, env_config={"target": target, "case": case, "reward": reward})
        # 2 env runners, one environment each; 50-step episodes (one per env runner per fragment).
        .env_runners(num_env_runners=2, num_envs_per_env_runner=1, rollout_fragment_length=50)
        # The study's DDPG sizes where SAC has them: 32x32 networks, lr 1e-3, gamma 0.9, mini-batches of 128.
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[32, 32], head_fcnet_hiddens=[]))
        .training(
            gamma=0.9,
            actor_lr=1e-3,
            critic_lr=1e-3,
            alpha_lr=1e-3,
            train_batch_size_per_learner=128,
            num_steps_sampled_before_learning_starts=128,
            replay_buffer_config={"type": "EpisodeReplayBuffer", "capacity": 10_000},
        )
        .reporting(min_sample_timesteps_per_iteration=100, min_time_s_per_iteration=0)
        .debugging(seed=seed)
    )


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--iterations", type=int, default=20, help="RLlib training iterations (each: >= 100 sampled steps and the updates)")
    p.add_argument("--target", default=None, help="HOST:PORT of a gridsim-server for all env runners (default: each starts its own)")
    p.add_argument("--case", default="ieee9")
    p.add_argument("--reward", default=None, choices=("deviation", "history", "rate"))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ray-address", default=None, help="join this Ray cluster (auto, HOST:6379, ray://HOST:10001; default: start a local Ray)")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (default: all)")
    p.add_argument("--save", default=None, help="save the algorithm's checkpoint in this folder")
    a = p.parse_args(argv)

    if a.ray_address:
        ray.init(address=a.ray_address)
    else:
        ray.init(num_cpus=a.num_cpus, include_dashboard=False)
    register_env(ENV_NAME, make_env)
    algo = build_config(a.target, a.case, a.reward, a.seed).build_algo()
    last: dict = {}
    try:
        for i in range(a.iterations):
            r = algo.train()
            er = r.get("env_runners", {})
            last = {
                "iteration": i + 1,
                "env_steps": int(r.get("num_env_steps_sampled_lifetime", er.get("num_env_steps_sampled_lifetime", 0))),
                "episodes": int(er.get("num_episodes_lifetime", 0)),
                "episode_return_mean": er.get("episode_return_mean"),
            }
            print(json.dumps(last), flush=True)
        if a.save:
            print("saved", algo.save_to_path(a.save))
    finally:
        algo.stop()
        ray.shutdown()
    return last


if __name__ == "__main__":
    main()
