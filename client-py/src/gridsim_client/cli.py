"""Console entry points `gridsim-train` and `gridsim-eval` (thin wrappers over `train.main` and
`evaluate.main`): expected failures (no server, unknown case, bad arguments) print one line
`gridsim-train: error: ...` and exit with status 2, without a traceback; a server that goes away
during a training run (train.ServerLostError) is told the same way, with how to resume, and exits
with status 3.

Importing this module (what the installed `gridsim-train` script does first) loads neither torch
nor matplotlib: `--help` and argument errors answer at once (tests/test_cli_imports.py)."""

from __future__ import annotations

import sys
from typing import Callable

from .client import GridSimError


def _run(prog: str, main: Callable[[list[str] | None], int], argv: list[str] | None) -> int:
    from ._server import ServerNotFoundError
    from .train import ServerLostError

    try:
        return main(argv)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except ServerLostError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 3
    except (GridSimError, ServerNotFoundError, FileNotFoundError, ValueError, RuntimeError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2


def train_main(argv: list[str] | None = None) -> int:
    from .train import main

    return _run("gridsim-train", main, argv)


def eval_main(argv: list[str] | None = None) -> int:
    from .evaluate import main

    return _run("gridsim-eval", main, argv)


if __name__ == "__main__":  # python -m gridsim_client.cli train|eval ...
    cmds = {"train": train_main, "eval": eval_main}
    if len(sys.argv) < 2 or sys.argv[1] not in cmds:
        print("usage: python -m gridsim_client.cli {train,eval} ...", file=sys.stderr)
        sys.exit(2)
    sys.exit(cmds[sys.argv[1]](sys.argv[2:]))
