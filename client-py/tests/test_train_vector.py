"""DDPG on N environments (train_vector, gridsim-train --num-envs): with one environment it is the
one-environment loop exactly; with several, the episodes keep their seeds, noise and order."""

import csv
import json

import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode

from gridsim_client import GridSimEnv, GridSimVectorEnv
from gridsim_client.agents.ddpg import DDPG, Args, seed_everything, train, train_vector
from gridsim_client.cli import train_main

SHORT = {"max_steps": 20}
ARGS = dict(seed=3, learning_starts=32, batch_size=32, buffer_size=500)


def _agent():
    seed_everything(ARGS["seed"])
    return DDPG(3, 2, Args(**ARGS))


def _same_agents(a, b):
    for k, v in a.actor.state_dict().items():
        assert torch.equal(v, b.actor.state_dict()[k]), k
    for k, v in a.critic.state_dict().items():
        assert torch.equal(v, b.critic.state_dict()[k]), k
    assert a.noise == b.noise and a.updates == b.updates


def test_one_env_is_the_single_env_loop_exactly(server):
    env = GridSimEnv(server, scenario=SHORT)
    try:
        single = _agent()
        ref = train(env, single, 4)
    finally:
        env.close()
    envs = GridSimVectorEnv(server, num_envs=1, scenario=SHORT, autoreset_mode=AutoresetMode.DISABLED)
    try:
        vec = _agent()
        got = train_vector(envs, vec, 4)
    finally:
        envs.close()
    assert [(s.episode, s.ret, s.length, s.terminated, s.noise, s.server_seed, s.disturbance) for s in got] == [
        (s.episode, s.ret, s.length, s.terminated, s.noise, s.server_seed, s.disturbance) for s in ref
    ]
    assert single.updates > 0
    _same_agents(single, vec)


def test_several_envs_keep_each_episodes_seed_noise_and_order(server):
    env = GridSimEnv(server, scenario=SHORT)
    try:
        ref = train(env, _agent(), 5)
    finally:
        env.close()
    seen_rounds = []
    envs = GridSimVectorEnv(server, num_envs=2, scenario=SHORT, autoreset_mode=AutoresetMode.DISABLED)
    try:
        agent = _agent()
        got = train_vector(envs, agent, 5, on_round=lambda st: seen_rounds.append([s.episode for s in st]))
    finally:
        envs.close()
    assert seen_rounds == [[0, 1], [2, 3], [4]]  # the last round uses one of the two environments
    assert [s.episode for s in got] == list(range(5))
    # Episode j has the disturbance and the noise it has with one environment.
    assert [(s.server_seed, s.disturbance, s.noise, s.length) for s in got] == [(s.server_seed, s.disturbance, s.noise, s.length) for s in ref]
    np.testing.assert_allclose(agent.noise, 1.6 * 0.99**5)
    # One update per transition once the memory is warm: 100 transitions, updates from the 32nd.
    assert agent.updates == 100 - 32 + 1
    assert all(np.isfinite(s.ret) for s in got)


def _returns(path):
    with open(path) as f:
        return [float(r["return"]) for r in csv.DictReader(f)]


def test_gridsim_train_num_envs(server, tmp_path):
    common = ["--target", server, "--seed", "5", "--no-progress", "--learning-starts", "32", "--batch-size", "32"]
    assert train_main(common + ["--episodes", "4", "--num-envs", "2", "--out", str(tmp_path / "full")]) == 0
    s = json.loads((tmp_path / "full" / "train_summary.json").read_text())
    assert s["num_envs"] == 2 and s["episodes"] == 4 and s["steps_this_run"] == 200
    t = s["time_s"]
    assert t["server_simulating_summed_over_sessions"] > 0 and "of_which_rpc_and_env" not in t
    rows = list(csv.DictReader((tmp_path / "full" / "returns.csv").read_text().splitlines()))
    assert [int(r["episode"]) for r in rows] == [1, 2, 3, 4]
    assert [float(r["noise"]) for r in rows] == pytest.approx([1.6 * 0.99**j for j in range(4)])
    # Checkpoints hold whole rounds: 2 episodes, then resumed to 4 (the checkpoint's 2 environments),
    # is the uninterrupted run.
    assert train_main(common + ["--episodes", "2", "--num-envs", "2", "--out", str(tmp_path / "part")]) == 0
    assert train_main(["--target", server, "--episodes", "4", "--resume", str(tmp_path / "part" / "checkpoint.pt"), "--no-progress"]) == 0
    np.testing.assert_array_equal(_returns(tmp_path / "part" / "returns.csv"), _returns(tmp_path / "full" / "returns.csv"))
    assert json.loads((tmp_path / "part" / "train_summary.json").read_text())["num_envs"] == 2
