#!/usr/bin/env python3
"""Whether two gridsim-server binaries give the same episodes, bit for bit.

    python bench/compare_servers.py OLD_SERVER NEW_SERVER [--case ieee9|activsg2000]

Both servers run the same seeded episodes with the same random actions through
GridSimVectorEnv (ieee9: 8 environments x 6 episodes x 50 steps; activsg2000: 2 environments x 1
episode x 12 steps, its data from $GRIDSIM_ACTIVSG2000_DIR or ../shared/cases/ACTIVSg2000). Every
observation, reward and termination flag is compared exactly (float64 over gRPC, so no rounding
of a CSV in between). Exit status 0 when all are identical, 1 otherwise: use it to show that an
engine change that should not change the arithmetic does not.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "client-py" / "src"))

import numpy as np  # noqa: E402

from gridsim_client import GridSimVectorEnv  # noqa: E402
from gridsim_client._server import LocalServer  # noqa: E402

SIZES = {"ieee9": (8, 6, 50), "activsg2000": (2, 1, 12)}


def episodes(binary: Path, case: str) -> list[np.ndarray]:
    n, count, steps = SIZES[case]
    data = Path(os.environ.get("GRIDSIM_ACTIVSG2000_DIR", REPO.parent / "shared" / "cases" / "ACTIVSg2000"))
    args = ["--case-dir", str(data.parent)] if case == "activsg2000" else []
    out: list[np.ndarray] = []
    with LocalServer(binary, args=args) as srv:
        env = GridSimVectorEnv(srv.target, case, n)
        try:
            rng = np.random.default_rng(7)
            for ep in range(count):
                obs, _ = env.reset(seed=[1000 * ep + i for i in range(n)])
                out.append(obs.copy())
                for _ in range(steps):
                    obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, size=env.action_space.shape))
                    out += [obs.copy(), reward.copy(), terminated.astype(float), truncated.astype(float)]
        finally:
            env.close()
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("old", type=Path, help="a gridsim-server binary")
    p.add_argument("new", type=Path, help="another gridsim-server binary")
    p.add_argument("--case", choices=sorted(SIZES), default="ieee9")
    a = p.parse_args()
    for b in (a.old, a.new):
        if not b.is_file():
            p.error(f"{b}: no such gridsim-server binary")
    old, new = episodes(a.old, a.case), episodes(a.new, a.case)
    same = len(old) == len(new) and all(np.array_equal(x, y) for x, y in zip(old, new))
    diff = max((float(np.max(np.abs(x - y))) for x, y in zip(old, new)), default=0.0)
    print(f"{a.case}: {len(old)} arrays, {sum(x.size for x in old)} values: {'identical' if same else 'DIFFERENT'} (largest difference {diff:.3e})")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
