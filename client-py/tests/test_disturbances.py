"""Fault and trip disturbances through GridSimEnv: a preset of the scenario file, an override
with a bus fault (the client passes the proto through), and a bad fault refused naming the field."""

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
    with pytest.raises(GridSimError, match=r"INVALID_ARGUMENT.*disturbance\.bus_fault\.bus = 99"):
        GridSimEnv(server, scenario={"disturbance": {"bus_fault": {"bus": 99, "clearing_time_s": 0.1}}})
    with pytest.raises(GridSimError, match=r"INVALID_ARGUMENT.*disturbance\.bus_fault\.clearing_time_s = -0\.1"):
        GridSimEnv(server, scenario={"disturbance": {"bus_fault": {"bus": 7, "clearing_time_s": -0.1}}})
