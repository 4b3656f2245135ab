"""Fault and trip disturbances through GridSimEnv: a preset of the scenario file, an override
with a bus fault (the client passes the proto through), and a bad fault refused naming the field."""

import re

import pytest

from gridsim_client import GridSimEnv, GridSimError


def test_fault_preset_dips_and_recovers(server):
    # Bus 7 faulted at 5 s for 5 cycles, then line 5-7 opened; observed every 1/30 s.
    e = GridSimEnv(server, preset="fault7", scenario={"agent_step_s": 1 / 30, "max_steps": 30, "monitored_buses": [7, 5]})
    try:
        obs, info = e.reset(seed=0)
        assert [(d["kind"], d["bus"]) for d in info["events"]] == [("bus_fault", 7), ("clear_fault", 7), ("trip_branch", 0)]
        assert (info["events"][2]["from_bus"], info["events"][2]["to_bus"]) == (5, 7)
        assert info["disturbances"] == []
        assert info["t"] == pytest.approx(5.0) and obs[0] < 0.01  # the fault is on at the first observation
        vm = []
        for _ in range(30):
            _, _, terminated, _, step_info = e.step_vref(e.initial_vref)
            assert not terminated
            vm.append(step_info["vm"][0])
        assert vm[0] < 0.01 and vm[1] < 0.01, vm[:3]  # bolted fault
        assert vm[2] > 0.7 and vm[-1] > 0.95, (vm[2], vm[-1])  # cleared at 5.083 s
    finally:
        e.close()


def test_fault_override_and_contingency_draws(server):
    fault = {"bus_fault": {"bus": 8, "clearing_time_s": 0.05, "x_pu": 0.01, "trip_branch": {"from_bus": 7, "to_bus": 8}}}
    e = GridSimEnv(server, scenario={"disturbance": fault, "max_steps": 3})
    try:
        _, info = e.reset(seed=1)
        ev = info["events"]
        assert [d["kind"] for d in ev] == ["bus_fault", "clear_fault", "trip_branch"]
        assert ev[0]["x_pu"] == 0.01 and ev[1]["time_s"] == pytest.approx(5.05)
        # The N-1 preset: the same seed draws the same line, others differ.
        draws = {}
        for seed in range(12):
            _, info = e.reset(seed=seed, options={"preset": "n1_lines", "scenario": {"max_steps": 3}})
            (d,) = info["events"]
            draws[seed] = (d["from_bus"], d["to_bus"])
        _, info = e.reset(seed=5, options={"preset": "n1_lines", "scenario": {"max_steps": 3}})
        assert (info["events"][0]["from_bus"], info["events"][0]["to_bus"]) == draws[5]
        assert len(set(draws.values())) >= 3, draws
    finally:
        e.close()


def test_bad_fault_is_refused_naming_the_field(server):
    with pytest.raises(GridSimError, match=r"INVALID_ARGUMENT.*disturbance\.bus_fault\.bus = 99") as e:
        GridSimEnv(server, scenario={"disturbance": {"bus_fault": {"bus": 99, "clearing_time_s": 0.1}}})
    assert (e.value.reason, e.value.field) == ("INVALID_SCENARIO", "disturbance.bus_fault.bus")
    with pytest.raises(GridSimError, match=r"INVALID_ARGUMENT.*disturbance\.bus_fault\.clearing_time_s = -0\.1") as e:
        GridSimEnv(server, scenario={"disturbance": {"bus_fault": {"bus": 7, "clearing_time_s": -0.1}}})
    assert (e.value.reason, e.value.field) == ("INVALID_SCENARIO", "disturbance.bus_fault.clearing_time_s")


def test_describe_disturbances_reads_the_events():
    from gridsim_client.agents.ddpg import describe_disturbances

    fault = [
        {"time_s": 5.0, "kind": "bus_fault", "bus": 7, "r_pu": 0.0, "x_pu": 0.0},
        {"time_s": 5.0833333333333333, "kind": "clear_fault", "bus": 7},
        {"time_s": 5.0833333333333333, "kind": "trip_branch", "from_bus": 5, "to_bus": 7, "circuit": "1"},
    ]
    assert describe_disturbances([], fault) == "fault:bus7@5s clear:bus7@5.08333s trip:5-7(1)@5.08333s"
    assert describe_disturbances([], [{"time_s": 5.0, "kind": "bus_fault", "bus": 8, "x_pu": 0.01}]) == "fault:bus8(z=0+j0.01)@5s"
    assert describe_disturbances([], [{"time_s": 6.0, "kind": "trip_generator", "bus": 3, "id": ""}]) == "trip:gen3(1)@6s"
    step = {"time_s": 5.0, "bus": 6, "delta_p_mw": 0.0, "delta_q_mvar": 48.24}
    # A load step reads the same from either list; no events (an older server): the load changes.
    assert describe_disturbances([step], [dict(step, kind="change_load")]) == "bus6:+48.2Mvar@5s"
    assert describe_disturbances([step]) == describe_disturbances([step], []) == "bus6:+48.2Mvar@5s"
    assert describe_disturbances([], []) == "none"


def test_training_logs_name_the_fault_and_the_tripped_line(server):
    """The episodes' `disturbance` in train's and train_vector's statistics (the training logs)
    describes a fault episode, not "none" (the fault has no load change)."""
    from gridsim_client import GridSimVectorEnv
    from gridsim_client.agents.ddpg import DDPG, Args, seed_everything, train, train_vector

    args = dict(seed=3, learning_starts=1000, batch_size=32, buffer_size=500)
    e = GridSimEnv(server, preset="fault7", scenario={"max_steps": 2})
    try:
        seed_everything(3)
        (st,) = train(e, DDPG(3, 2, Args(**args)), 1)
    finally:
        e.close()
    assert st.disturbance == "fault:bus7@5s clear:bus7@5.08333s trip:5-7(1)@5.08333s"
    envs = GridSimVectorEnv(server, num_envs=2, preset="n1_lines", scenario={"max_steps": 2})
    try:
        seed_everything(3)
        got = train_vector(envs, DDPG(3, 2, Args(**args)), 2)
    finally:
        envs.close()
    assert len(got) == 2 and all(re.fullmatch(r"trip:\d-\d\(1\)@5s", s.disturbance) for s in got), [s.disturbance for s in got]
