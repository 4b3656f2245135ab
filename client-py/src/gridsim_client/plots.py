"""The figures of the commands (matplotlib, written as PNG, no display needed).

* `plot_training`: the moving-average episode reward (the study's Figs. 3, 6, 8).
* `plot_voltages`: monitored voltages without and with the agent, with the 0.98-1.02 pu band
  (Figs. 4 and 5).
* `plot_vref`: the agent's Vref commands (and the held initial values of the baseline).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np


def _pyplot():
    """matplotlib.pyplot on the Agg backend, imported at the first figure (not with this module:
    the commands' --help and `moving_average` do without it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def moving_average(x: Sequence[float], window: int) -> np.ndarray:
    """Trailing mean over the last `window` values (fewer at the start)."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return x
    c = np.cumsum(np.insert(x, 0, 0.0))
    n = np.arange(1, x.size + 1)
    lo = np.maximum(0, n - window)
    return (c[n] - c[lo]) / (n - lo)


def plot_training(returns: Sequence[float], path: str | Path, window: int = 20, title: str = "") -> None:
    plt = _pyplot()
    returns = np.asarray(returns, dtype=np.float64)
    ep = np.arange(1, returns.size + 1)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(ep, returns, color="0.75", lw=0.8, label="episode return")
    ax.plot(ep, moving_average(returns, window), color="C0", lw=2, label=f"moving average ({window} episodes)")
    ax.set_xlabel("episode")
    ax.set_ylabel("reward")
    ax.set_title(title or "DDPG training")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_voltages(t_agent, vm_agent, t_base, vm_base, buses: Sequence[int], path: str | Path, band=(0.98, 1.02), title: str = "") -> None:
    """vm_*: (samples, buses) arrays."""
    plt = _pyplot()
    vm_agent, vm_base = np.asarray(vm_agent), np.asarray(vm_base)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, t, vm, name in ((axes[0], t_base, vm_base, "without agent (Vref held)"), (axes[1], t_agent, vm_agent, "with agent")):
        ax.axhspan(band[0], band[1], color="C2", alpha=0.12, label=f"{band[0]:g}-{band[1]:g} pu")
        for k, b in enumerate(buses):
            ax.plot(t, vm[:, k], marker=".", ms=3, lw=1.2, label=f"bus {b}")
        ax.set_title(name)
        ax.set_xlabel("time, s")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("voltage magnitude, pu")
    axes[1].legend(loc="lower right", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_vref(t_agent, vref_agent, t_base, vref_base, labels: Sequence[str], path: str | Path, bounds=None, title: str = "") -> None:
    plt = _pyplot()
    vref_agent, vref_base = np.asarray(vref_agent), np.asarray(vref_base)
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, name in enumerate(labels):
        (line,) = ax.step(t_agent, vref_agent[:, k], where="pre", lw=1.6, label=f"{name} (agent)")
        ax.step(t_base, vref_base[:, k], where="pre", ls="--", lw=1.0, color=line.get_color(), label=f"{name} (held)")
    if bounds is not None:
        lo, hi = np.min(bounds[0]), np.max(bounds[1])
        ax.axhline(lo, color="0.5", lw=0.8, ls=":")
        ax.axhline(hi, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("time, s")
    ax.set_ylabel("Vref, pu")
    ax.set_title(title or "Vref commands")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
