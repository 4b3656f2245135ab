#!/usr/bin/env python3
"""The integral law and the held Vrefs on the held-out evaluation episodes of a seed group's runs
(the disturbances `gridsim-train --eval-every` selected actor_best.pt on), under each run's
reward, beside the selected actor's evaluation return: is the agent better than the classical
law on its own training distribution?

    .venv/bin/python results/heldout_integral.py results/ieee9/seeds/case1-deviation-sel
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent / "client-py" / "src"))

from gridsim_client._server import target_or_local  # noqa: E402
from gridsim_client.agents.ddpg import load_actor  # noqa: E402
from gridsim_client.env import GridSimEnv  # noqa: E402
from gridsim_client.evaluate import DEFAULT_KI, DEFAULT_SIGNAL, INTEGRAL_KI, INTEGRAL_SIGNAL, integral_controller, run_once  # noqa: E402


def main(argv: list[str]) -> int:
    print("| group | seed | selected actor: held-out return | integral law | held Vrefs |")
    print("|---|---:|---:|---:|---:|")
    with target_or_local(None, log=lambda m: print(m, file=sys.stderr)) as target:
        for g in map(Path, argv):
            for run in sorted(g.glob("s*/train_summary.json"), key=lambda p: int(p.parent.name[1:])):
                t = json.loads(run.read_text())
                if not t.get("best_eval"):
                    continue
                _, meta = load_actor(run.parent / "actor_best.pt")
                case = meta["case"]
                env = GridSimEnv(target, case=case, reward=meta.get("reward_override") or None, preset=meta.get("preset") or "", scenario=meta.get("scenario_override") or None)
                try:
                    ctl = integral_controller(env, INTEGRAL_KI.get(case.lower(), DEFAULT_KI), INTEGRAL_SIGNAL.get(case.lower(), DEFAULT_SIGNAL))
                    integ = np.mean([run_once(env, s, controller=ctl)["reward"].sum() for s in t["eval_server_seeds"]])
                    hold = np.mean([run_once(env, s)["reward"].sum() for s in t["eval_server_seeds"]])
                finally:
                    env.close()
                print(f"| {g.name} | {run.parent.name[1:]} | {t['best_eval']['mean_return']:.3f} (episode {t['best_eval']['after_episodes']}) | {integ:.3f} | {hold:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
