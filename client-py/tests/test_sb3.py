"""The SB3 VecEnv adapter over GridSimVectorEnv: the same as SB3's DummyVecEnv over GridSimEnvs,
and TD3 trains on 4 environments with it."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import TD3  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor  # noqa: E402

from gridsim_client import GridSimEnv, GridSimVectorEnv  # noqa: E402
from gridsim_client.sb3 import SB3VecEnv  # noqa: E402

SHORT = {"max_steps": 4}


def test_same_as_dummy_vec_env(server):
    ours = SB3VecEnv(target=server, case="ieee9", num_envs=3, scenario=SHORT)
    ref = DummyVecEnv([lambda: GridSimEnv(server, "ieee9", scenario=SHORT) for _ in range(3)])
    try:
        assert ours.num_envs == 3 and ours.observation_space == ref.observation_space and ours.action_space == ref.action_space
        ours.seed(5)
        ref.seed(5)
        np.testing.assert_array_equal(ours.reset(), ref.reset())
        assert [i["server_seed"] for i in ours.reset_infos] == [i["server_seed"] for i in ref.reset_infos]
        rng = np.random.default_rng(1)
        ends = 0
        for k in range(10):
            a = rng.uniform(-1, 1, size=(3, 2)).astype(np.float32)
            o1, r1, d1, i1 = ours.step(a)
            o2, r2, d2, i2 = ref.step(a)
            np.testing.assert_array_equal(o1, o2, err_msg=f"step {k}")
            assert r1.dtype == r2.dtype == np.float32
            np.testing.assert_array_equal(r1, r2)
            np.testing.assert_array_equal(d1, d2)
            for x, y in zip(i1, i2):
                assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
                assert ("terminal_observation" in x) == ("terminal_observation" in y)
                if "terminal_observation" in x:
                    ends += 1
                    np.testing.assert_array_equal(x["terminal_observation"], y["terminal_observation"])
                    assert x["step"] == y["step"] == 4
            if d1.any():
                assert [i["server_seed"] for i in ours.reset_infos] == [i["server_seed"] for i in ref.reset_infos]
        assert ends == 6  # every environment ended twice (steps 4 and 8)
    finally:
        ours.close()
        ref.close()


def test_adapter_needs_same_step_autoreset(server):
    venv = GridSimVectorEnv(server, num_envs=2)
    try:
        with pytest.raises(ValueError, match="SAME_STEP"):
            SB3VecEnv(venv)
    finally:
        venv.close()


def test_td3_trains_on_four_envs(server, tmp_path):
    env = VecMonitor(SB3VecEnv(target=server, num_envs=4, scenario={"max_steps": 20}))
    try:
        model = TD3("MlpPolicy", env, learning_starts=64, batch_size=32, buffer_size=2000, gamma=0.9, seed=0, policy_kwargs=dict(net_arch=[32, 32]))
        model.learn(total_timesteps=400)
        assert model.num_timesteps == 400
        assert len(model.ep_info_buffer) == 20  # 4 environments x 5 episodes of 20 steps
        assert all(e["l"] == 20 for e in model.ep_info_buffer)
        assert model._n_updates > 0
        model.save(tmp_path / "td3")
        loaded = TD3.load(tmp_path / "td3", env=env)
        obs = env.reset()
        actions, _ = loaded.predict(obs, deterministic=True)
        assert actions.shape == (4, 2) and np.all(np.abs(actions) <= 1)
        np.testing.assert_array_equal(actions, model.predict(obs, deterministic=True)[0])
    finally:
        env.close()
