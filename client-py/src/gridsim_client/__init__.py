"""gridsim_client: the Python side of gridsim-server.

* `GridSimClient`: direct RPC access (`gridsim.v1.GridSim`).
* `GridSimEnv`: a gymnasium environment (registered as "gridsim/IEEE9-v0").
* `gridsim_client.agents.ddpg`: the study's DDPG agent.
* Commands `gridsim-train` and `gridsim-eval` (`gridsim_client.cli`).
"""

__version__ = "0.1.0"

from .client import DEFAULT_TARGET, GridSimClient, GridSimConnectionError, GridSimError, UnknownCaseError, UnknownSessionError, pb
from .env import ENV_ID, GridSimEnv, make_reward_config, make_scenario, register_envs

register_envs()

__all__ = [
    "__version__",
    "DEFAULT_TARGET",
    "ENV_ID",
    "GridSimClient",
    "GridSimConnectionError",
    "GridSimEnv",
    "GridSimError",
    "UnknownCaseError",
    "UnknownSessionError",
    "make_reward_config",
    "make_scenario",
    "pb",
    "register_envs",
]
