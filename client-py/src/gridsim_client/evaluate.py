"""`gridsim-eval`: runs a test disturbance twice, with the trained agent and without it (every
controlled generator's Vref held at its initial value), and writes to --out:

* `eval.csv`: one row per agent step and run ("agent", "baseline"): the time t_s, the monitored
  voltages at t_s, the Vref commands applied during the step that ends at t_s (as clipped by the
  server) and that step's reward (row 0: the first observation, the initial Vrefs, reward 0);
* `voltages.png`: the monitored voltages without and with the agent, with the voltage band;
* `vref.png`: the agent's Vref commands (dashed: the held values);
* `summary.json`: {"case", "eval_args", "monitored_buses", "agent": {"<bus>": {"final_vm",
  "min_vm", "time_to_band_s", "total_variation_pu"}}, "baseline": {...}}. `eval_args` are the arguments that reproduce
  the evaluation besides --target, --checkpoint and --out. `time_to_band_s` is the time from the
  first disturbance until the voltage is inside the band for good (0 if it never leaves it; null
  if it is outside at the end);
* `details.json`: the returns, the disturbances applied and the reward in force.

--disturbance takes a preset of the case's scenario file (ieee9: "test90", +90 Mvar at bus 8 at 5 s; "case4", the study's time-varying test:
+50, +30, +20 Mvar at bus 8 at 5, 20, 35 s; "undisturbed"), "none", "random" (the training
distribution drawn with --seed), "random:BUS" (the training distribution at that bus), or a
comma-separated list of load changes "T:BUS:DQ_MVAR[:DP_MW]", e.g. "5:6:50,20:6:20".
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

# torch, the agent and matplotlib are imported where they are used: `gridsim-eval --help` does
# without them.
from .client import DEFAULT_TARGET, GridSimClient, pb
from .env import GridSimEnv
from .train import WEIGHTS, add_reward_arguments, reward_from_args


def parse_disturbance(spec: str, case_info: pb.CaseInfo) -> tuple[str, dict[str, Any] | None]:
    """A --disturbance spec -> (preset, scenario override)."""
    s = spec.strip()
    presets = list(case_info.presets)
    if s in presets:
        return s, None
    if s.lower() == "none":
        return "", {"disturbance": {"none": {}}}
    if s.lower() == "random":
        return "", None
    default = case_info.default_scenario.disturbance
    if s.lower().startswith("random:"):
        if default.WhichOneof("kind") != "random_load_step":
            raise ValueError(f"--disturbance {spec}: case {case_info.name}'s disturbance is not a random load step")
        try:
            bus = int(s.split(":", 1)[1])
        except ValueError:
            raise ValueError(f"--disturbance {spec}: expected random:BUS") from None
        buses = [{"bus": r.bus, "min_mvar": r.min_mvar, "max_mvar": r.max_mvar} for r in default.random_load_step.buses]
        if bus not in [b["bus"] for b in buses]:
            raise ValueError(f"--disturbance {spec}: bus {bus} is not one of the case's load-step buses {[b['bus'] for b in buses]}")
        return "", {"disturbance": {"random_load_step": {"buses": buses, "bus": bus}}}
    changes = []
    for part in s.split(","):
        f = part.strip().split(":")
        if len(f) not in (3, 4):
            known = ", ".join(presets + ["none", "random", "random:BUS", "T:BUS:DQ[:DP],..."])
            raise ValueError(f"--disturbance {spec}: not a preset of case {case_info.name} nor a load change list (choose from {known})")
        try:
            c = {"time_s": float(f[0]), "bus": int(f[1]), "delta_q_mvar": float(f[2])}
            if len(f) == 4:
                c["delta_p_mw"] = float(f[3])
        except ValueError:
            raise ValueError(f"--disturbance {spec}: '{part}' is not T:BUS:DQ_MVAR[:DP_MW]") from None
        changes.append(c)
    return "", {"disturbance": {"schedule": {"changes": changes}}}


def time_to_band(t: np.ndarray, v: np.ndarray, band: tuple[float, float], t_start: float) -> float | None:
    """Seconds from t_start until v is inside the band for the rest of the run."""
    inside = (v >= band[0]) & (v <= band[1])
    if not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    if outside.size == 0:
        return 0.0
    return round(float(max(0.0, t[outside[-1] + 1] - t_start)), 6)


def run_once(env: GridSimEnv, seed: int, actor=None) -> dict[str, Any]:
    """One episode, with the actor or with Vref held at its initial value."""
    import torch

    obs, info = env.reset(options={"server_seed": seed})
    n = len(env.monitored_buses)
    t, vm, vref, rew = [info["t"]], [obs[:n].astype(np.float64)], [env.initial_vref.copy()], [0.0]
    terminated = done = bool(info["terminated"])
    while not done:
        if actor is None:
            obs, r, term, trunc, step_info = env.step_vref(env.initial_vref)
        else:
            with torch.no_grad():
                a = actor(torch.as_tensor(obs).unsqueeze(0))[0].numpy()
            obs, r, term, trunc, step_info = env.step(a)
        t.append(step_info["t"])
        vm.append(step_info["vm"])
        vref.append(step_info["applied_vref"])
        rew.append(r)
        terminated, done = term, term or trunc
    return {
        "t": np.array(t),
        "vm": np.array(vm),
        "vref": np.array(vref),
        "reward": np.array(rew),
        "terminated": bool(terminated),
        "disturbances": info["disturbances"],
    }


def metrics(run: dict[str, Any], buses: list[int], band: tuple[float, float], t_start: float) -> dict[str, dict[str, Any]]:
    out = {}
    for k, b in enumerate(buses):
        v = run["vm"][:, k]
        after = v[run["t"] >= t_start - 1e-9]
        out[str(b)] = {
            "final_vm": float(v[-1]),
            "min_vm": float(v.min()),
            "time_to_band_s": time_to_band(run["t"], v, band, t_start),
            # Smoothness: the total variation sum |v(k+1) - v(k)| of the per-step samples from the
            # first disturbance on (a monotone recovery has TV = its net change; overshoot and
            # oscillation add to it).
            "total_variation_pu": float(np.abs(np.diff(after)).sum()) if after.size > 1 else 0.0,
        }
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gridsim-eval", description="Evaluate a trained agent on a test disturbance, against Vrefs held at their initial values.")
    p.add_argument("--target", default=None, help=f"HOST:PORT of gridsim-server (e.g. {DEFAULT_TARGET}); without it a local gridsim-server is started")
    p.add_argument("--case", default=None, help="case name (default: the checkpoint's)")
    p.add_argument("--checkpoint", required=True, help="actor.pt (or checkpoint.pt) written by gridsim-train")
    p.add_argument("--disturbance", default=None, help="test disturbance: a preset (ieee9: case4, undisturbed), none, random, random:BUS, or T:BUS:DQ[:DP],... (default: case4 when the case has it, else random)")
    p.add_argument("--seed", type=int, default=0, help="server seed, which draws a random disturbance (default 0)")
    p.add_argument("--steps", type=int, default=None, help="agent steps (default: the case's max_steps)")
    p.add_argument("--band", type=float, nargs=2, default=(0.98, 1.02), metavar=("LOW", "HIGH"), help="voltage band, pu (default 0.98 1.02)")
    p.add_argument("--out", default=None, help="output folder (default: eval/ beside the checkpoint)")
    p.add_argument("--case-dir", action="append", default=None, metavar="DIR", help="case folder for the local server (repeatable; e.g. ../shared/cases for ACTIVSg2000; default: $GRIDSIM_CASE_DIR; ignored with --target)")
    p.add_argument("--token", default=None, help="bearer token of a server started with --auth-token (default: $GRIDSIM_AUTH_TOKEN)")
    p.add_argument("--wait-for-server", type=float, default=0.0, metavar="SECONDS", help="keep retrying the connection this long (a server still starting; default 0: fail at once)")
    add_reward_arguments(p, "reward (default: the one the agent was trained with)")
    return p


def run(a: argparse.Namespace, target: str, log=print) -> dict[str, Any]:
    from .agents.ddpg import load_actor
    from .plots import plot_voltages, plot_vref

    ckpt = Path(a.checkpoint)
    if not ckpt.is_file():
        raise FileNotFoundError(f"--checkpoint {ckpt}: no such file")
    actor, meta = load_actor(ckpt)
    case = a.case or meta.get("case") or "ieee9"
    reward = reward_from_args(a, meta.get("reward_override") or {})
    band = (float(a.band[0]), float(a.band[1]))
    if not band[0] < band[1]:
        raise ValueError(f"--band {band[0]} {band[1]}: LOW must be below HIGH")
    out = Path(a.out or ckpt.parent / "eval")
    out.mkdir(parents=True, exist_ok=True)

    wait = a.wait_for_server > 0
    client = GridSimClient(target, token=a.token or os.environ.get("GRIDSIM_AUTH_TOKEN") or None, wait_for_server=wait, connect_timeout=a.wait_for_server if wait else 10.0)
    try:
        infos = {c.name.lower(): c for c in client.list_cases()}
        if case.lower() not in infos:
            from .client import UnknownCaseError

            raise UnknownCaseError(f"unknown case '{case}' (cases: {', '.join(c.name for c in infos.values())})")
        info = infos[case.lower()]
        spec = a.disturbance or ("case4" if "case4" in info.presets else "random")
        preset, scenario = parse_disturbance(spec, info)
        # What the agent was trained with that shapes its observation (the history window).
        trained = meta.get("scenario_override") or {}
        if trained:
            scenario = {**trained, **(scenario or {})}
        if a.steps is not None:
            scenario = {**(scenario or {}), "max_steps": int(a.steps)}
        env = GridSimEnv(client=client, case=case, reward=reward or None, preset=preset, scenario=scenario)
        try:
            if env.observation_space.shape[0] != actor.fc1.in_features or env.action_space.shape[0] != actor.fc_mu.out_features:
                raise ValueError(
                    f"the checkpoint's actor takes {actor.fc1.in_features} observations and gives {actor.fc_mu.out_features} actions; "
                    f"case {case} has {env.observation_space.shape[0]} and {env.action_space.shape[0]}"
                )
            buses = env.monitored_buses
            agent_run = run_once(env, a.seed, actor)
            base_run = run_once(env, a.seed, None)
            labels = [f"bus{b}_{i}" for b, i in env.controlled]
            reward_in_force = env.reward_in_force
            bounds = (env.vref_min, env.vref_max)
        finally:
            env.close()
    finally:
        client.close()

    dist = agent_run["disturbances"]
    t_start = min((float(d.get("time_s", 0.0)) for d in dist), default=float(agent_run["t"][0]))
    eval_args = ["--case", case, "--disturbance", spec, "--seed", str(a.seed)]
    if a.steps is not None:
        eval_args += ["--steps", str(a.steps)]
    if reward.get("kind"):
        eval_args += ["--reward", str(reward["kind"])]
    for w in WEIGHTS:
        if w in reward:
            eval_args += ["--" + w.replace("_", "-"), repr(float(reward[w]))]
    eval_args += ["--band", repr(band[0]), repr(band[1])]
    summary = {
        "case": case,
        "eval_args": eval_args,
        "monitored_buses": [int(b) for b in buses],
        "agent": metrics(agent_run, buses, band, t_start),
        "baseline": metrics(base_run, buses, band, t_start),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    from google.protobuf import json_format

    details = {
        "checkpoint": str(ckpt),
        "band": list(band),
        "disturbances": dist,
        "reward": json_format.MessageToDict(reward_in_force, preserving_proto_field_name=True),
        "return": {"agent": float(agent_run["reward"].sum()), "baseline": float(base_run["reward"].sum())},
        "terminated": {"agent": agent_run["terminated"], "baseline": base_run["terminated"]},
    }
    (out / "details.json").write_text(json.dumps(details, indent=2) + "\n")

    with open(out / "eval.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", "t_s", "step"] + [f"vm_bus{b}" for b in buses] + [f"vref_{l}" for l in labels] + ["reward"])
        for name, r in (("agent", agent_run), ("baseline", base_run)):
            for k in range(len(r["t"])):
                w.writerow([name, f"{r['t'][k]:.4f}", k] + [f"{x:.6f}" for x in r["vm"][k]] + [f"{x:.6f}" for x in r["vref"][k]] + [f"{r['reward'][k]:.6f}"])
    title = f"{case}, disturbance {spec}"
    plot_voltages(agent_run["t"], agent_run["vm"], base_run["t"], base_run["vm"], buses, out / "voltages.png", band, title=title)
    plot_vref(agent_run["t"], agent_run["vref"], base_run["t"], base_run["vref"], labels, out / "vref.png", bounds=bounds, title=f"Vref commands, {title}")
    log(f"gridsim-eval: return with agent {details['return']['agent']:.4f}, without {details['return']['baseline']:.4f}")
    for b in buses:
        ag, ba = summary["agent"][str(b)], summary["baseline"][str(b)]
        fmt = lambda x: "never" if x is None else f"{x:.0f} s"  # noqa: E731
        log(f"  bus {b}: final {ag['final_vm']:.4f} pu (without {ba['final_vm']:.4f}), min {ag['min_vm']:.4f} (without {ba['min_vm']:.4f}), in band after {fmt(ag['time_to_band_s'])} (without {fmt(ba['time_to_band_s'])})")
    log(f"gridsim-eval: wrote {out}/summary.json, details.json, eval.csv, voltages.png, vref.png")
    return summary


def main(argv: list[str] | None = None) -> int:
    from ._server import local_server_args, target_or_local

    a = build_parser().parse_args(argv)
    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    with target_or_local(a.target, log=log, args=local_server_args(a.case_dir)) as target:
        run(a, target, log=log)
    return 0
