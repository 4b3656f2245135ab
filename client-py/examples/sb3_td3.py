"""Train stable-baselines3's TD3 (or SAC) on gridsim with N environments stepped together: the
SB3 VecEnv adapter (`gridsim_client.sb3.SB3VecEnv`) over GridSimVectorEnv sends one StepBatch
per step, and the server steps the sessions in parallel. Needs the `sb3` extra
(pip install './client-py[sb3]') and a server:

    gridsim-server --listen 127.0.0.1:50051 &
    python client-py/examples/sb3_td3.py --target 127.0.0.1:50051 --num-envs 4 --steps 5000

Without --target it starts a local gridsim-server (like gridsim-train). `--steps` counts
environment steps over all environments (50 per episode). GridSimEnv itself is a plain gymnasium
environment, so `TD3("MlpPolicy", gym.make("gridsim/IEEE9-v0", target=...))` works as well.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecMonitor

import gridsim_client  # noqa: F401  (registers gridsim/IEEE9-v0)
from gridsim_client._server import target_or_local
from gridsim_client.sb3 import SB3VecEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--target", default=None, help="HOST:PORT of gridsim-server (default: start a local one)")
    p.add_argument("--algo", choices=("td3", "sac"), default="td3")
    p.add_argument("--num-envs", type=int, default=4, help="environments stepped together (one StepBatch per step)")
    p.add_argument("--steps", type=int, default=5000, help="environment steps in all (50 per episode)")
    p.add_argument("--reward", default="deviation", choices=("deviation", "history", "rate"))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--save", default="sb3_gridsim", help="where to save the model (.zip)")
    a = p.parse_args()

    with target_or_local(a.target, log=print) as target:
        env = VecMonitor(SB3VecEnv(target=target, case="ieee9", num_envs=a.num_envs, reward=a.reward))
        n = env.action_space.shape[0]
        kw = dict(gamma=0.9, batch_size=128, buffer_size=10_000, learning_starts=128, seed=a.seed, verbose=1,
                  policy_kwargs=dict(net_arch=[32, 32]))
        if a.algo == "td3":
            model = TD3("MlpPolicy", env, action_noise=NormalActionNoise(np.zeros(n), 0.3 * np.ones(n)), **kw)
        else:
            model = SAC("MlpPolicy", env, **kw)
        model.learn(total_timesteps=a.steps, log_interval=10)
        model.save(a.save)

        # One deterministic episode on the study's test disturbance (case 4).
        test = gym.make("gridsim/IEEE9-v0", target=target, reward=a.reward, preset="case4")
        obs, _ = test.reset(seed=a.seed)
        done, ret = False, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, r, term, trunc, info = test.step(action)
            ret += r
            done = term or trunc
        print(f"case 4 return {ret:.4f}; final voltages {info['vm'].round(4).tolist()} pu, Vref {info['applied_vref'].round(4).tolist()} pu")
        test.close()
        env.close()


if __name__ == "__main__":
    main()
