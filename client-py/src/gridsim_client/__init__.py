"""gridsim_client: the Python side of gridsim-server.

* `GridSimClient`: direct RPC access (`gridsim.v1.GridSim`).
* `GridSimEnv`: a gymnasium environment (registered as "gridsim/IEEE9-v0").
* `GridSimVectorEnv`: N sessions as one gymnasium VectorEnv, one StepBatch per step
  (`gym.make_vec("gridsim/IEEE9-v0", num_envs=N)`); `gridsim_client.sb3` adapts it to SB3.
* `gridsim_client.agents.ddpg`: the study's DDPG agent.
* Commands `gridsim-train` and `gridsim-eval` (`gridsim_client.cli`).
"""

__version__ = "0.1.0"

from .client import DEFAULT_TARGET, GridSimClient, GridSimConnectionError, GridSimError, UnknownCaseError, UnknownSessionError, pb
from .env import ENV_ID, GridSimEnv, make_reward_config, make_scenario, register_envs
from .vector_env import GridSimVectorEnv

register_envs()

__all__ = [
    "__version__",
    "DEFAULT_TARGET",
    "ENV_ID",
    "GridSimClient",
    "GridSimConnectionError",
    "GridSimEnv",
    "GridSimVectorEnv",
    "GridSimError",
    "UnknownCaseError",
    "UnknownSessionError",
    "make_reward_config",
    "make_scenario",
    "pb",
    "register_envs",
]
