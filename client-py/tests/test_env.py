"""GridSimEnv against the real server."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gridsim_client
from gridsim_client import GridSimClient, GridSimEnv, GridSimError


@pytest.fixture
def env(server):
    e = GridSimEnv(server, case="ieee9")
    yield e
    e.close()


def test_spaces(env):
    assert env.observation_space == gym.spaces.Box(0.0, 2.0, (3,), np.float32)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))
    assert env.observation_labels == ["vm_bus5", "vm_bus6", "vm_bus8"]
    assert env.monitored_buses == [5, 6, 8]
    assert env.controlled == [(2, "1"), (3, "1")]
    np.testing.assert_allclose(env.vref_min, [0.9, 0.9])
    np.testing.assert_allclose(env.vref_max, [1.3, 1.3])
    assert np.all((env.initial_vref > 0.9) & (env.initial_vref < 1.3))


def test_check_env(env):
    check_env(env, skip_render_check=True)


def test_check_env_with_history_and_rate_reward(server):
    e = GridSimEnv(server, reward={"kind": "rate", "c3": 0.2}, scenario={"observation_history_s": 2.0, "max_steps": 10})
    try:
        assert e.observation_space.shape == (6,)  # now and one agent step earlier
        assert e.observation_labels[3:6] == ["vm_bus5_lag1", "vm_bus6_lag1", "vm_bus8_lag1"]
        assert e.reward_in_force.kind == gridsim_client.pb.REWARD_KIND_EQ14
        check_env(e, skip_render_check=True)
    finally:
        e.close()


def test_registered_id(server):
    e = gym.make("gridsim/IEEE9-v0", target=server)
    try:
        obs, info = e.reset(seed=3)
        assert e.observation_space.contains(obs)
        obs, r, term, trunc, info = e.step(e.action_space.sample())
        assert not term and not trunc
    finally:
        e.close()


def test_full_episode(env):
    obs, info = env.reset(seed=7)
    assert env.observation_space.contains(obs)
    assert info["t"] == pytest.approx(5.0) and info["step"] == 0
    assert len(info["disturbances"]) == 1 and info["disturbances"][0]["bus"] in (5, 6, 8)
    steps, ret = 0, 0.0
    while True:
        obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
        steps += 1
        ret += r
        assert env.observation_space.contains(obs)
        assert info["step"] == steps and info["t"] == pytest.approx(5.0 + steps)
        assert sum(info["reward_components"].values()) == pytest.approx(r, abs=1e-9)
        np.testing.assert_allclose(info["applied_vref"], [1.1, 1.1])  # 0 maps onto the middle
        assert not term
        if trunc:
            break
    assert steps == 50
    assert ret < 0
    with pytest.raises(GridSimError, match="truncated"):
        env.step(np.zeros(2, np.float32))
    # A new episode on the same session.
    obs, info = env.reset()
    assert info["step"] == 0


def test_action_mapping(env):
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.array([-1.0, 1.0], np.float32))
    np.testing.assert_allclose(info["applied_vref"], [0.9, 1.3])
    assert not info["action_clipped"]  # the bounds themselves are inside
    _, _, _, _, info = env.step(np.array([-5.0, 5.0], np.float32))  # clipped on the client side
    np.testing.assert_allclose(info["applied_vref"], [0.9, 1.3])
    assert info["action_clipped"], "an out-of-range action is reported as clipped"
    _, _, _, _, info = env.step(np.array([0.0, 1.5], np.float32))  # one value out of range
    np.testing.assert_allclose(info["applied_vref"], [1.1, 1.3])
    assert info["action_clipped"]
    _, _, _, _, info = env.step_vref([1.0, 2.0])  # clipped by the server
    np.testing.assert_allclose(info["applied_vref"], [1.0, 1.3])
    assert info["action_clipped"]
    _, _, _, _, info = env.step_vref([1.0, 1.2])
    assert not info["action_clipped"]
    np.testing.assert_allclose(env.action_to_vref(env.vref_to_action(env.initial_vref)), env.initial_vref, atol=1e-6)
    with pytest.raises(ValueError, match="expected 2"):
        env.step(np.zeros(3))


def _rollout(server, seed, actions):
    e = GridSimEnv(server)
    try:
        obs, info = e.reset(seed=seed)
        out = [obs]
        rewards = []
        for a in actions:
            obs, r, *_ = e.step(a)
            out.append(obs)
            rewards.append(r)
        return np.array(out), np.array(rewards), info["disturbances"]
    finally:
        e.close()


def test_reproducible_under_a_seed(server):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(20, 2)).astype(np.float32)
    o1, r1, d1 = _rollout(server, 42, actions)
    o2, r2, d2 = _rollout(server, 42, actions)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert d1 == d2
    o3, _, d3 = _rollout(server, 43, actions)
    assert d3 != d1 and not np.array_equal(o1, o3)


def test_presets_and_overrides(server):
    e = GridSimEnv(server, preset="case4", scenario={"max_steps": 3})
    try:
        _, info = e.reset(seed=0)
        assert [(d["time_s"], d["bus"], d["delta_q_mvar"]) for d in info["disturbances"]] == [(5.0, 8, 50.0), (20.0, 8, 30.0), (35.0, 8, 20.0)]
        assert e.max_steps == 3
        _, info = e.reset(options={"preset": "undisturbed"})
        assert info["disturbances"] == []
    finally:
        e.close()
    with pytest.raises(ValueError, match="bad scenario override"):
        GridSimEnv(server, scenario={"no_such_field": 1})
    with pytest.raises(ValueError, match="unknown reward"):
        GridSimEnv(server, reward="nope")
    with pytest.raises(GridSimError, match="INVALID_ARGUMENT"):
        GridSimEnv(server, scenario={"monitored_buses": [99]})


def test_reward_fn_and_timing(server):
    e = GridSimEnv(server, reward_fn=lambda obs, info: -float(np.abs(obs - 1.0).sum()), info_timing=True)
    try:
        obs, info = e.reset(seed=1)
        assert info["server_wall_ms"] >= 0
        obs2, r, _, _, info = e.step(np.zeros(2))
        assert r == pytest.approx(-np.abs(obs2 - 1.0).sum())
        assert info["server_reward"] != r and info["server_wall_ms"] > 0
    finally:
        e.close()


def test_close_ends_the_session(server):
    e = GridSimEnv(server)
    e.reset(seed=0)
    sid = e.session_id
    with GridSimClient(server) as c:
        assert c.observe(sid).step == 0
        e.close()
        with pytest.raises(GridSimError, match="NOT_FOUND"):
            c.observe(sid)
    e.close()  # idempotent
    with pytest.raises(GridSimError, match="closed"):
        e.reset()


def test_client_list_cases(server):
    with GridSimClient(server) as c:
        cases = {ci.name: ci for ci in c.list_cases()}
    ieee9 = cases["ieee9"]
    assert ieee9.available and ieee9.n_actions == 2 and ieee9.observation_size == 3
    assert "case4" in ieee9.presets


def test_sb3_env_checker(server):
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check

    e = GridSimEnv(server)
    try:
        sb3_check(e, warn=True)
    finally:
        e.close()
