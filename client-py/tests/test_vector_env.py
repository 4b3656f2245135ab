"""GridSimVectorEnv against the real server: the same as gymnasium's SyncVectorEnv over N
GridSimEnvs (observations, rewards, flags, infos, autoresets), one StepBatch per step."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from gridsim_client import GridSimClient, GridSimEnv, GridSimError, GridSimVectorEnv

N = 3
SHORT = {"max_steps": 4}  # episodes of 4 steps: several episode boundaries in a few steps
# A random reactive-load step at bus 5 of 0..2500 Mvar at 5 s: small draws recover, large ones
# collapse the voltage and the simulation diverges (terminated, with the penalty).
COLLAPSE = {
    "max_steps": 6,
    "disturbance": {"random_load_step": {"buses": [{"bus": 5, "min_mvar": 0.0, "max_mvar": 2500.0}]}},
}


def assert_same(a, b, path="infos"):
    """Equal nested infos: the same keys, dtypes, shapes and values (session ids excepted)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            if k != "session_id":
                assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, f"{path}: {a.dtype}{a.shape} != {getattr(b, 'dtype', type(b))}{getattr(b, 'shape', '')}"
        if a.dtype == object:
            for i, (x, y) in enumerate(zip(a, b)):
                assert_same(x, y, f"{path}[{i}]")
        else:
            np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert type(a) is type(b) and a == b, f"{path}: {a!r} != {b!r}"


def pair(server, n=N, autoreset_mode=AutoresetMode.NEXT_STEP, **kw):
    vec = GridSimVectorEnv(server, "ieee9", n, autoreset_mode=autoreset_mode, **kw)
    ref = SyncVectorEnv([lambda: GridSimEnv(server, "ieee9", **kw) for _ in range(n)], autoreset_mode=autoreset_mode)
    return vec, ref


def run_side_by_side(vec, ref, steps, seed, action_seed=0):
    """Resets both with `seed`, steps them with the same random actions; asserts every output
    is the same. Returns the (terminated, truncated, rewards) history."""
    o1, i1 = vec.reset(seed=seed)
    o2, i2 = ref.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    assert o1.dtype == o2.dtype == np.float32
    assert_same(i1, i2, "reset infos")
    rng = np.random.default_rng(action_seed)
    history = []
    for k in range(steps):
        a = rng.uniform(-1, 1, size=vec.action_space.shape).astype(np.float32)
        r1, r2 = vec.step(a), ref.step(a)
        for name, x, y in zip(("obs", "rewards", "terminated", "truncated"), r1[:4], r2[:4]):
            assert x.dtype == y.dtype, f"step {k} {name}"
            np.testing.assert_array_equal(x, y, err_msg=f"step {k} {name}")
        assert_same(r1[4], r2[4], f"step {k} infos")
        history.append((r1[2], r1[3], r1[1]))
    return history


def test_make_vec_returns_it(server):
    envs = gym.make_vec("gridsim/IEEE9-v0", num_envs=4, target=server)
    try:
        assert isinstance(envs.unwrapped, GridSimVectorEnv)
        assert envs.num_envs == 4 and envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        assert envs.single_observation_space == gym.spaces.Box(0.0, 2.0, (3,), np.float32)
        assert envs.observation_space.shape == (4, 3) and envs.action_space.shape == (4, 2)
        obs, _ = envs.reset(seed=1)
        assert envs.observation_space.contains(obs)
        assert len(set(envs.unwrapped.session_ids)) == 4
    finally:
        envs.close()
    # gymnasium's own vectorisation is still there.
    ref = gym.make_vec("gridsim/IEEE9-v0", num_envs=2, target=server, vectorization_mode="sync")
    assert isinstance(ref, SyncVectorEnv)
    ref.close()


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=["next_step", "same_step"])
def test_same_as_sync_vector_env_across_episode_ends(server, mode):
    vec, ref = pair(server, autoreset_mode=mode, scenario=SHORT, reward="history")
    try:
        hist = run_side_by_side(vec, ref, steps=11, seed=42)
    finally:
        vec.close()
        ref.close()
    truncs = np.array([t for _, t, _ in hist])
    # Truncated at steps 4, 9 (NEXT_STEP spends a step on the reset) or 4, 8 (SAME_STEP).
    expected = [3, 8] if mode == AutoresetMode.NEXT_STEP else [3, 7]
    assert [k for k in range(len(truncs)) if truncs[k].all()] == expected
    # Distinct per-environment seeds: different disturbances, different rewards.
    assert len({float(r) for r in hist[0][2]}) == N


def test_same_as_sync_vector_env_with_a_diverging_env(server):
    vec, ref = pair(server, n=4, scenario=COLLAPSE, reward={"divergence_penalty": 100.0})
    try:
        hist = run_side_by_side(vec, ref, steps=14, seed=3)
    finally:
        vec.close()
        ref.close()
    terminated = np.array([t for t, _, _ in hist])
    truncated = np.array([t for _, t, _ in hist])
    assert terminated.any(), "some draw collapses the voltage (raise max_mvar if not)"
    assert truncated.any(), "some draw recovers"
    k, i = np.argwhere(terminated)[0]
    assert hist[k][2][i] == -100.0
    # The next step restarted it (NEXT_STEP): reward 0, flags cleared.
    assert hist[k + 1][2][i] == 0.0 and not terminated[k + 1][i] and not truncated[k + 1][i]


def test_partial_reset_per_env_server_seeds_and_disabled_autoreset(server):
    vec = GridSimVectorEnv(server, num_envs=N, scenario={"max_steps": 2}, autoreset_mode="Disabled")
    one = GridSimEnv(server, scenario={"max_steps": 2})
    try:
        obs, info = vec.reset(options={"server_seed": [11, 12, 13]})
        assert list(info["server_seed"]) == [11, 12, 13]
        a = np.zeros(vec.action_space.shape, np.float32)
        vec.step(a)
        _, _, _, trunc, _ = vec.step(a)
        assert trunc.all()
        # Ended environments are left alone until reset (DISABLED): not sent, reward 0, no info.
        o_before = vec.step(a)[0]
        o, r, term, trunc, info = vec.step(a)
        np.testing.assert_array_equal(o, o_before)
        assert not r.any() and not term.any() and not trunc.any() and info == {}
        mask = np.array([False, True, False])
        obs2, info = vec.reset(options={"reset_mask": mask, "server_seed": 12})
        assert list(info["_server_seed"]) == [False, True, False]
        np.testing.assert_array_equal(obs2[[0, 2]], o[[0, 2]])
        o1, _ = one.reset(options={"server_seed": 12})
        np.testing.assert_array_equal(obs2[1], o1)
        o, r, _, _, info = vec.step(a)
        o1, r1, *_ = one.step(np.zeros(2, np.float32))
        np.testing.assert_array_equal(o[1], o1)
        assert r[1] == r1 and r[0] == r[2] == 0.0
        assert list(info["_t"]) == [False, True, False]
    finally:
        vec.close()
        one.close()


def test_sessions_are_closed_and_errors_name_the_environment(server):
    with GridSimClient(server) as c:
        vec = GridSimVectorEnv(server, num_envs=2)
        vec.reset(seed=0)
        ids = vec.session_ids
        with pytest.raises(ValueError, match=r"shape \(3, 2\).*expected \(2, 2\)"):
            vec.step(np.zeros((3, 2), np.float32))
        # One session ended behind the env's back: that item fails, and the error says which.
        c.close_session(ids[1])
        with pytest.raises(GridSimError, match=r"environment 1 .*NOT_FOUND"):
            vec.step(np.zeros((2, 2), np.float32))
        vec.close()
        with pytest.raises(GridSimError, match="NOT_FOUND"):
            c.step(ids[0], [1.0, 1.0])
    with pytest.raises(GridSimError, match="closed"):
        vec.reset()
    with pytest.raises(ValueError, match="num_envs"):
        GridSimVectorEnv(server, num_envs=0)
