#!/usr/bin/env python3
"""Writes the seed inputs of the `request` fuzz target to fuzz/seeds/request/ (committed; rerun
after a protocol change): two bytes giving the length of an encoded ResetRequest, then an encoded
StepBatchRequest (see gridsim::fuzzing::request). Needs the client's venv:
.venv/bin/python fuzz/make_request_seeds.py"""

import math
import sys
from pathlib import Path

here = Path(__file__).resolve().parent
sys.path.insert(0, str(here.parent / "client-py" / "src"))
from gridsim_client import pb  # noqa: E402


def seed(reset: pb.ResetRequest, actions: list[list[float]]) -> bytes:
    r = reset.SerializeToString()
    b = pb.StepBatchRequest(steps=[pb.StepRequest(session_id="s", action=a) for a in actions]).SerializeToString()
    return len(r).to_bytes(2, "big") + r + b


seeds = {
    "default-hold.bin": seed(pb.ResetRequest(case="ieee9", seed=1), [[0.0, 0.0]] * 3),
    "test90-extremes.bin": seed(pb.ResetRequest(case="ieee9", preset="test90"), [[1.0, -1.0], [5.0, -5.0]]),
    "nan-action.bin": seed(pb.ResetRequest(case="ieee9"), [[math.nan, 0.0], [math.inf, 0.0]]),
    "wrong-length.bin": seed(pb.ResetRequest(case="ieee9"), [[0.0], [0.0, 0.0, 0.0], []]),
    "overrides.bin": seed(
        pb.ResetRequest(case="ieee9", seed=7, scenario=pb.Scenario(warmup_s=1.0, max_steps=3, agent_step_s=0.5, observation_history_s=2.0, monitored_buses=[5, 8], load_model="z,z")),
        [[0.2, 0.2]] * 4,
    ),
}
out = here / "seeds" / "request"
out.mkdir(parents=True, exist_ok=True)
for name, data in seeds.items():
    (out / name).write_bytes(data)
print(f"{len(seeds)} seeds in {out}")
