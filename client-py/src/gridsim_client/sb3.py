"""stable-baselines3's `VecEnv` API over `GridSimVectorEnv`: N gridsim sessions stepped by one
StepBatch call, for SB3's algorithms (TD3, SAC, PPO, ...). Needs the `sb3` extra.

    from stable_baselines3 import TD3
    from gridsim_client.sb3 import SB3VecEnv
    env = SB3VecEnv(target="127.0.0.1:50051", case="ieee9", num_envs=4, reward="deviation")
    model = TD3("MlpPolicy", env, seed=0).learn(2000)

SB3's conventions, as its DummyVecEnv keeps them over N GridSimEnvs (tests/test_sb3.py checks that
they agree): an environment whose episode ends is reset within the same `step_wait`, which returns
the new episode's first observation, `done` = terminated or truncated, and in that environment's
info the step's own info plus "terminal_observation" and "TimeLimit.truncated" (truncated and not
terminated: SB3's off-policy algorithms then bootstrap from the terminal observation); the reset's
info goes to `reset_infos`. `seed(s)` makes the next `reset()` seed environment i with s + i.
Wrap it in SB3's `VecMonitor` for episode statistics.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from .vector_env import GridSimVectorEnv

__all__ = ["SB3VecEnv", "unbatch_info"]


def unbatch_info(infos: dict[str, Any], i: int) -> dict[str, Any]:
    """Environment i's info dict from gymnasium's batched infos (the keys its mask sets)."""
    out: dict[str, Any] = {}
    for key, value in infos.items():
        if key.startswith("_"):
            continue
        mask = infos.get("_" + key)
        if mask is not None and not mask[i]:
            continue
        out[key] = unbatch_info(value, i) if isinstance(value, dict) else value[i]
    return out


class SB3VecEnv(VecEnv):
    """SB3 VecEnv over a GridSimVectorEnv: pass one built with autoreset_mode SAME_STEP (venv=),
    or GridSimVectorEnv's arguments (target, case, num_envs, reward, scenario, preset, ...)."""

    def __init__(self, venv: GridSimVectorEnv | None = None, **kwargs: Any):
        if venv is None:
            venv = GridSimVectorEnv(autoreset_mode=AutoresetMode.SAME_STEP, **kwargs)
        elif kwargs:
            raise ValueError("pass either venv or GridSimVectorEnv's arguments, not both")
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError(f"SB3 resets an ended environment in the same step: build the GridSimVectorEnv with autoreset_mode=AutoresetMode.SAME_STEP (it has {venv.autoreset_mode})")
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None

    # -- the VecEnv API -------------------------------------------------------------------------

    def reset(self) -> VecEnvObs:
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        options = self._options[0] if self._options[0] else None
        if any(o != self._options[0] for o in self._options):
            raise ValueError("GridSimVectorEnv takes the same reset options for every environment")
        obs, infos = self.venv.reset(seed=seeds, options=options)
        self.reset_infos = [unbatch_info(infos, i) for i in range(self.num_envs)]
        self._reset_seeds()  # seeds and options are used once (SB3's rule)
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions.reshape(self.venv.action_space.shape))
        self._actions = None
        dones = terminated | truncated
        out: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            if dones[i]:
                info = unbatch_info(infos["final_info"], i)
                info["terminal_observation"] = infos["final_obs"][i]
                self.reset_infos[i] = {k: v for k, v in unbatch_info(infos, i).items() if k not in ("final_obs", "final_info")}
            else:
                info = unbatch_info(infos, i)
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            out.append(info)
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs

    # The environments are sessions of one GridSimVectorEnv: attributes and methods are its.

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self.venv, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _get_indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
