"""`GridSimVectorEnv`: N gridsim sessions as one gymnasium `VectorEnv`, stepped by ONE StepBatch
call per `step()` (the server steps the sessions in parallel on its worker threads).

It behaves exactly like `gymnasium.vector.SyncVectorEnv` over N `GridSimEnv`s with the same
arguments (tests/test_vector_env.py checks observations, rewards, flags, infos and autoresets), only
without N round trips per step:

* spaces: `single_observation_space` / `single_action_space` are GridSimEnv's, the batched
  `observation_space` (N, n_obs) and `action_space` (N, n_actions) are gymnasium's `batch_space`;
* `reset(seed=s)` seeds environment i with s + i (a list gives one seed per environment); each
  environment draws its episodes' server seeds from its own generator, as GridSimEnv does;
  options: GridSimEnv's ("server_seed", "preset", "scenario"; "server_seed" may also be a list, one
  per environment) and gymnasium's "reset_mask" (reset only these environments);
* autoreset (`metadata["autoreset_mode"]`): NEXT_STEP by default, the step after an episode ends
  resets that environment (reward 0, flags False, the new episode's first observation and reset
  info); SAME_STEP resets it in the step that ends it (`infos["final_obs"]`, `infos["final_info"]`);
  DISABLED leaves an ended environment alone until `reset(options={"reset_mask": ...})`: it is not
  sent to the server and reports reward 0, flags False, its last observation and no info (a
  trainer that runs episodes in rounds, like gridsim-train, relies on this);
* infos: the single-environment dicts merged the gymnasium way (a key holds an array over the
  environments, "_key" the mask of those that set it), built in bulk from the batch response.

One session per environment: the first is opened by the constructor (its Reset tells the spaces),
the others by the first `reset()`; `close()` ends them all.
"""

from __future__ import annotations

from operator import attrgetter
from typing import Any, Callable, Mapping, Sequence

import grpc
import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .client import DEFAULT_TARGET, GridSimClient, GridSimError, UnknownSessionError, pb, reset_request
from .env import REWARD_COMPONENTS, clip_observation, make_reward_config, make_scenario, reset_info, step_info

__all__ = ["GridSimVectorEnv"]

#: A StepBatchResult's code -> its grpc.StatusCode.
_STATUS_CODES = {c.value[0]: c for c in grpc.StatusCode}

# Field getters of the decoding: a StepResponse's, its RewardComponents', its StepInfo's (the
# termination reason, a string, last); _NUMBER_FIELDS names the numbers in that order.
_TOP = attrgetter("reward", "terminated", "truncated")
_COMPONENTS = attrgetter(*REWARD_COMPONENTS)
_INFO = attrgetter("time_s", "step", "action_clipped", "integration_steps", "network_solutions", "wall_ms", "termination_reason")
_NUMBER_FIELDS = ("reward", "terminated", "truncated", *REWARD_COMPONENTS, "time_s", "step", "action_clipped", "integration_steps", "network_solutions", "wall_ms")

def _put(infos: dict[str, Any], key: str, values: Any, idx: np.ndarray, n: int, dtype: Any) -> None:
    """infos[key][idx] = values and infos["_" + key] = the mask of idx, as gymnasium's
    VectorEnv._add_info lays them out (zeros elsewhere; None for object arrays)."""
    values = np.asarray(values, dtype=dtype) if dtype is not object else values
    if dtype is object:
        arr = np.full(n, None, dtype=object)
        for i, v in zip(idx, values):  # element by element: a list value must stay one object
            arr[i] = v
    else:
        arr = np.zeros((n, *values.shape[1:]), dtype=dtype)
        arr[idx] = values
    mask = np.zeros(n, dtype=np.bool_)
    mask[idx] = True
    infos[key], infos["_" + key] = arr, mask


class GridSimVectorEnv(VectorEnv):
    """`num_envs` gridsim sessions of one case as a gymnasium VectorEnv.

    The arguments are GridSimEnv's (target, case, reward, scenario, preset, reward_fn, client,
    connect_timeout, wait_for_server, timeout, token, obs_low, obs_high, info_timing), plus
    num_envs and autoreset_mode (an `AutoresetMode` or its value: "NextStep", "SameStep",
    "Disabled"). `gym.make_vec("gridsim/IEEE9-v0", num_envs=N, target=...)` builds one.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        target: str = DEFAULT_TARGET,
        case: str = "ieee9",
        num_envs: int = 1,
        reward: str | Mapping[str, Any] | pb.RewardConfig | None = None,
        scenario: Mapping[str, Any] | pb.Scenario | None = None,
        preset: str = "",
        *,
        reward_fn: Callable[[np.ndarray, dict], float] | None = None,
        client: GridSimClient | None = None,
        connect_timeout: float = 10.0,
        wait_for_server: bool = False,
        timeout: float | None = 600.0,
        token: str | None = None,
        obs_low: float = 0.0,
        obs_high: float = 2.0,
        info_timing: bool = False,
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
    ):
        if render_mode is not None:
            raise ValueError("GridSimVectorEnv has no render modes")
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self.num_envs = int(num_envs)
        self.autoreset_mode = autoreset_mode if isinstance(autoreset_mode, AutoresetMode) else AutoresetMode(autoreset_mode)
        self.metadata = {"render_modes": [], "autoreset_mode": self.autoreset_mode}
        self.render_mode = None
        self.case = case
        self.preset = preset
        self.reward_config = make_reward_config(reward)
        self.scenario_override = make_scenario(scenario)
        self.reward_fn = reward_fn
        self.info_timing = bool(info_timing)
        self.obs_low, self.obs_high = float(obs_low), float(obs_high)
        self.last_server_wall_ms = np.zeros(self.num_envs)
        self._sessions = [""] * self.num_envs
        self.closed = False
        self._owns_client = client is None
        self._client = client if client is not None else GridSimClient(target, connect_timeout=connect_timeout, wait_for_server=wait_for_server, timeout=timeout, token=token)
        self.target = self._client.target
        try:
            # One Reset tells the spaces (they depend on the scenario) and opens the first session.
            first = self._client.reset(case, 0, preset=preset, scenario=self.scenario_override, reward=self.reward_config)
        except BaseException:
            self.close()
            raise
        self._sessions[0] = first.session_id
        self._describe(first)
        n, n_obs, n_act = self.num_envs, len(first.observation.values), len(first.action_bounds)
        self.single_observation_space = gym.spaces.Box(low=self.obs_low, high=self.obs_high, shape=(n_obs,), dtype=np.float32)
        self.single_action_space = gym.spaces.Box(low=-1.0, high=1.0, shape=(n_act,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        # Per-environment state. The Vref bounds are kept per environment: a reset with a
        # "scenario" option and a reset_mask may give the environments different generators.
        self._vref_min = np.tile(self.vref_min, (n, 1))
        self._vref_max = np.tile(self.vref_max, (n, 1))
        self._observations = np.zeros((n, n_obs), dtype=np.float32)
        self._episode_over = np.ones(n, dtype=np.bool_)  # the server refuses Step (ended, or not started)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._rng_seeds: list[int | None] = [None] * n
        self._reset_done = False

    # -- description of the episodes (the last reset's, shared by the environments) --------------

    def _describe(self, r: pb.ResetResponse) -> None:
        self.scenario = r.scenario
        self.reward_in_force = r.reward
        self.observation_labels = list(r.observation_labels)
        self.monitored_buses = [int(b) for b in r.scenario.monitored_buses]
        self.controlled = [(int(g.bus), g.id or "1") for g in r.action_bounds]
        self.vref_min = np.array([g.vref_min for g in r.action_bounds], dtype=np.float64)
        self.vref_max = np.array([g.vref_max for g in r.action_bounds], dtype=np.float64)
        self.initial_vref = np.array([g.initial_vref for g in r.action_bounds], dtype=np.float64)
        self.max_steps = int(r.scenario.max_steps)
        self.agent_step_s = float(r.scenario.agent_step_s)
        self.warmup_s = float(r.scenario.warmup_s)

    @property
    def session_ids(self) -> list[str]:
        """The server session of each environment ("" before its first reset)."""
        return list(self._sessions)

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """Each environment's generator (its episodes' server seeds come from it), as SyncVectorEnv."""
        return tuple(self._rng(i) for i in range(self.num_envs))

    @property
    def np_random_seed(self) -> tuple[int | None, ...]:
        self.np_random  # noqa: B018  (creates the missing generators, as gymnasium does lazily)
        return tuple(self._rng_seeds)

    def _rng(self, i: int) -> np.random.Generator:
        if self._rngs[i] is None:
            self._rngs[i], self._rng_seeds[i] = seeding.np_random()
        return self._rngs[i]  # type: ignore[return-value]

    # -- action mapping -------------------------------------------------------------------------

    def action_to_vref(self, actions: np.ndarray) -> np.ndarray:
        """(num_envs, n_actions) in [-1, 1] -> absolute Vrefs, pu (GridSimEnv.action_to_vref per row)."""
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        return self._vref_min + (a + 1.0) * 0.5 * (self._vref_max - self._vref_min)

    # -- reset ----------------------------------------------------------------------------------

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Starts an episode in every environment (or in those of options["reset_mask"]).
        seed: None, an int (environment i gets seed + i) or one seed per environment."""
        self._check_open()
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"If seeds are passed as a list the length must match num_envs={n} but got length={len(seeds)}.")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=np.bool_)
        elif not isinstance(mask, np.ndarray) or mask.shape != (n,) or mask.dtype != np.bool_:
            raise ValueError(f"options['reset_mask'] must be a numpy bool array of shape ({n},)")
        elif not mask.any():
            raise ValueError("options['reset_mask'] must select at least one environment")
        server_seed = options.pop("server_seed", None)
        preset = options.pop("preset", self.preset)
        scenario = make_scenario(options.pop("scenario", None)) or self.scenario_override
        if options:
            raise ValueError(f"unknown reset options: {sorted(options)} (server_seed, preset, scenario, reset_mask)")
        idx = np.flatnonzero(mask)
        if server_seed is None:
            server_seeds = [None] * n
        elif isinstance(server_seed, (int, np.integer)):
            server_seeds = [int(server_seed)] * n
        else:
            server_seeds = [int(s) for s in server_seed]
            if len(server_seeds) != n:
                raise ValueError(f"options['server_seed'] has {len(server_seeds)} values, expected num_envs={n} (or one int)")
        for i in idx:
            if seeds[i] is not None:
                self._rngs[i], self._rng_seeds[i] = seeding.np_random(int(seeds[i]))
        infos: dict[str, Any] = {}
        self._reset_envs(idx, [server_seeds[i] for i in idx], preset, scenario, infos)
        self._reset_done = True
        return self._observations.copy(), infos

    def _reset_requests(self, idx: Sequence[int], server_seeds: Sequence[int | None], preset: str, scenario: pb.Scenario | None) -> tuple[list[pb.ResetRequest], list[int]]:
        drawn = [int(s) if s is not None else int(self._rng(i).integers(0, 2**63 - 1)) for i, s in zip(idx, server_seeds)]
        reqs = [reset_request(self.case, s, session_id=self._sessions[i], preset=preset, scenario=scenario, reward=self.reward_config) for i, s in zip(idx, drawn)]
        return reqs, drawn

    def _finish_resets(self, idx: Sequence[int], reqs: list[pb.ResetRequest], futures: list, drawn: list[int], infos: dict[str, Any]) -> None:
        """Waits for the Resets of environments idx and records them (observations, infos)."""
        what = f"Reset of case '{self.case}'"
        for i, req, fut, server_seed in zip(idx, reqs, futures, drawn):
            try:
                r = self._client._result(fut, what)
            except UnknownSessionError:
                if not req.session_id:
                    raise
                # The session was reaped after being idle: open another (as GridSimEnv does).
                req.session_id = ""
                r = self._client._call(self._client._stub.Reset, req, what)
            self._sessions[i] = r.session_id
            self._describe(r)
            obs = clip_observation(r.observation.values, self.obs_low, self.obs_high)
            if obs.shape != self.single_observation_space.shape:
                raise GridSimError(f"environment {i}: the observation has {obs.size} values, the observation space {self.single_observation_space.shape[0]}: a per-episode scenario must keep the monitored buses and history")
            self._observations[i] = obs
            self._vref_min[i], self._vref_max[i] = self.vref_min, self.vref_max
            self._episode_over[i] = bool(r.terminated)  # diverged in the warm-up: Step is refused
            self.last_server_wall_ms[i] = float(r.wall_ms)
            self._add_info(infos, reset_info(r, server_seed, self.info_timing), int(i))

    def _reset_envs(self, idx: Sequence[int], server_seeds: Sequence[int | None], preset: str, scenario: pb.Scenario | None, infos: dict[str, Any]) -> None:
        reqs, drawn = self._reset_requests(idx, server_seeds, preset, scenario)
        futures = [self._client._future(self._client._stub.Reset, r) for r in reqs]
        self._finish_resets(idx, reqs, futures, drawn, infos)

    # -- step -----------------------------------------------------------------------------------

    def step(self, actions):
        """One agent step of every environment, actions (num_envs, n_actions) in [-1, 1]."""
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions have shape {a.shape}, expected {self.action_space.shape} (num_envs, one per controlled generator)")
        return self.step_vref(self.action_to_vref(a))

    def step_vref(self, vrefs):
        """One agent step with absolute Vrefs (num_envs, n_actions), pu, bypassing the [-1, 1] mapping."""
        self._check_open()
        if not self._reset_done:
            raise GridSimError("call reset() before step()")
        n = self.num_envs
        v = np.asarray(vrefs, dtype=np.float64)
        if v.shape != (n, self._vref_min.shape[1]):
            raise ValueError(f"vrefs have shape {v.shape}, expected {(n, self._vref_min.shape[1])}")
        over = self._episode_over
        autoreset = self.autoreset_mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)
        reset_idx = np.flatnonzero(over) if autoreset else np.zeros(0, dtype=np.intp)
        step_idx = np.flatnonzero(~over)
        rewards = np.zeros(n, dtype=np.float64)
        terminated = np.zeros(n, dtype=np.bool_)
        truncated = np.zeros(n, dtype=np.bool_)
        infos: dict[str, Any] = {}

        # The autoresets and the batch go out together; the server runs them side by side.
        if len(reset_idx):
            reset_reqs, reset_seeds = self._reset_requests(reset_idx, [None] * len(reset_idx), self.preset, self.scenario_override)
            reset_futures = [self._client._future(self._client._stub.Reset, r) for r in reset_reqs]
        if len(step_idx):
            sessions = self._sessions
            rows = v[step_idx].tolist()
            req = pb.StepBatchRequest(steps=[pb.StepRequest(session_id=sessions[i], action=row) for i, row in zip(step_idx, rows)])
            resp = self._client._call(self._client._stub.StepBatch, req, "StepBatch")
            step_infos = self._record_steps(step_idx, resp, rewards, terminated, truncated)
            if self.autoreset_mode == AutoresetMode.SAME_STEP and (terminated | truncated).any():
                done = terminated[step_idx] | truncated[step_idx]
                self._merge(infos, step_infos, step_idx, ~done)
                done_idx = step_idx[done]
                final_info: dict[str, Any] = {}
                self._merge(final_info, step_infos, step_idx, done)
                final_obs = np.full(n, None, dtype=object)
                for i in done_idx:
                    final_obs[i] = self._observations[i].copy()
                mask = np.zeros(n, dtype=np.bool_)
                mask[done_idx] = True
                infos["final_obs"], infos["_final_obs"] = final_obs, mask
                infos["final_info"], infos["_final_info"] = final_info, mask.copy()
                # Reset the ended environments now (SAME_STEP), after those of NEXT_STEP kind.
                self._reset_envs(done_idx, [None] * len(done_idx), self.preset, self.scenario_override, infos)
            else:
                self._merge(infos, step_infos, step_idx, np.ones(len(step_idx), dtype=np.bool_))
        if len(reset_idx):
            self._finish_resets(reset_idx, reset_reqs, reset_futures, reset_seeds, infos)
        return self._observations.copy(), rewards, terminated, truncated, infos

    def _record_steps(self, idx: np.ndarray, resp: pb.StepBatchResponse, rewards: np.ndarray, terminated: np.ndarray, truncated: np.ndarray) -> dict[str, Any]:
        """Decodes the batch response of environments idx in bulk: their observations, rewards
        and flags go into the arrays, their infos come back as {key: values in idx order}."""
        results = resp.results
        if len(results) != len(idx):
            raise GridSimError(f"StepBatch answered {len(results)} results for {len(idx)} steps")
        if any(res.code for res in results):
            failed = [(int(i), res) for i, res in zip(idx, results) if res.code]
            i, res = failed[0]
            code = _STATUS_CODES.get(res.code)
            more = f" (and {len(failed) - 1} more environments)" if len(failed) > 1 else ""
            raise GridSimError(f"Step of environment {i} (session {self._sessions[i]}) failed ({code.name if code else res.code}): {res.message}{more}; the other environments of the batch did step", code)
        # One pass over the items, each field read once (a sub-message access costs more than
        # a scalar's), everything else in numpy.
        k = len(idx)
        responses, numbers, values, applied = [], [], [], []
        for res in results:
            s = res.response
            info = s.info
            responses.append(s)
            numbers.append(_TOP(s) + _COMPONENTS(info.reward_components) + _INFO(info))  # the reason last
            values.extend(s.observation.values)
            applied.extend(info.applied_action)
        n_obs = self.single_observation_space.shape[0]
        if len(values) != k * n_obs:
            raise GridSimError(f"StepBatch observations have {len(values)} values for {k} environments of {n_obs}")
        raw = np.array(values, dtype=np.float64).reshape(k, n_obs)
        reasons = [row[-1] for row in numbers]
        nums = np.array([row[:-1] for row in numbers], dtype=np.float64).reshape(k, len(_NUMBER_FIELDS))
        col = {name: nums[:, j] for j, name in enumerate(_NUMBER_FIELDS)}
        obs = clip_observation(raw, self.obs_low, self.obs_high)
        self._observations[idx] = obs
        terminated[idx] = col["terminated"] != 0
        truncated[idx] = col["truncated"] != 0
        self._episode_over[idx] = terminated[idx] | truncated[idx]
        self.last_server_wall_ms[idx] = col["wall_ms"]
        out: dict[str, Any] = {
            "t": col["time_s"].copy(),
            "step": col["step"].astype(np.int64),
            "reward_components": {name: col[name].copy() for name in REWARD_COMPONENTS},
            "server_reward": col["reward"].copy(),
            "vm": raw[:, : len(self.monitored_buses)].copy(),
            "applied_vref": np.array(applied, dtype=np.float64).reshape(k, -1),
            "action_clipped": col["action_clipped"] != 0,
            "termination_reason": reasons,
            "integration_steps": col["integration_steps"].astype(np.int64),
            # uint64 in the proto; the float64 column is exact below 2**53.
            "network_solutions": col["network_solutions"].astype(np.int64),
        }
        if self.info_timing:
            out["server_wall_ms"] = col["wall_ms"].copy()
        if self.reward_fn is None:
            rewards[idx] = out["server_reward"]
        else:  # the user's reward sees GridSimEnv's per-step info dict
            for j, (i, r) in enumerate(zip(idx, responses)):
                rewards[i] = float(self.reward_fn(obs[j], step_info(r, len(self.monitored_buses), self.info_timing)))
        return out

    def _merge(self, infos: dict[str, Any], step_infos: dict[str, Any], idx: np.ndarray, select: np.ndarray) -> None:
        """Adds the step infos of environments idx[select] to `infos` (gymnasium's layout)."""
        if not select.any():
            return
        n = self.num_envs
        sel = idx[select]
        for key, values in step_infos.items():
            if isinstance(values, dict):
                sub = infos.setdefault(key, {})
                for k2, v2 in values.items():
                    _put(sub, k2, v2[select], sel, n, np.float64)
                mask = np.zeros(n, dtype=np.bool_)
                mask[sel] = True
                infos["_" + key] = mask
            elif isinstance(values, list):  # strings
                _put(infos, key, [v for v, s in zip(values, select) if s], sel, n, object)
            else:
                _put(infos, key, values[select], sel, n, values.dtype)

    # -- lifetime -------------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self.closed:
            raise GridSimError("the environment is closed")

    def close_extras(self, **kwargs: Any) -> None:
        """Ends the sessions (and closes the channel unless the client was passed in)."""
        futures = [self._client._future(self._client._stub.CloseSession, pb.CloseSessionRequest(session_id=s)) for s in self._sessions if s]
        for f in futures:
            try:
                self._client._result(f, "CloseSession")
            except GridSimError:
                pass  # already reaped, or the server is gone
        self._sessions = [""] * self.num_envs
        if self._owns_client:
            self._client.close()

    def close(self, **kwargs: Any) -> None:
        if self.closed or not hasattr(self, "_client"):  # closed, or the constructor failed early
            self.closed = True
            return
        self.close_extras(**kwargs)
        self.closed = True

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def __repr__(self) -> str:
        return f"GridSimVectorEnv({self.case}, num_envs={self.num_envs}, target={self.target})"

