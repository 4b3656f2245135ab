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


def plot_training(returns: Sequence[float], path: str | Path, window: int = 20, title: str = "", evals: Sequence[tuple[int, float]] = (), best: dict | None = None) -> None:
    """evals: (after_episodes, mean return) of the held-out evaluations; best: the selected one
    (a dict with after_episodes and mean_return)."""
    plt = _pyplot()
    returns = np.asarray(returns, dtype=np.float64)
    ep = np.arange(1, returns.size + 1)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(ep, returns, color="0.75", lw=0.8, label="episode return (training, with noise)")
    ax.plot(ep, moving_average(returns, window), color="C0", lw=2, label=f"moving average ({window} episodes)")
    if len(evals):
        e = np.asarray(evals, dtype=np.float64).reshape(-1, 2)
        ax.plot(e[:, 0], e[:, 1], color="C1", marker="o", ms=3, lw=1.2, label="held-out evaluation, mean return")
        if best is not None:
            ax.plot([best["after_episodes"]], [best["mean_return"]], marker="*", ms=14, color="C3", ls="none", label=f"selected (episode {best['after_episodes']})")
    ax.set_xlabel("episode")
    ax.set_ylabel("reward")
    ax.set_title(title or "DDPG training")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_voltages(t_agent, vm_agent, t_base, vm_base, buses: Sequence[int], path: str | Path, band=(0.98, 1.02), title: str = "", integral=None) -> None:
    """vm_*: (samples, buses) arrays. integral: (t, vm, label) of the integral-law baseline, a
    third panel."""
    plt = _pyplot()
    vm_agent, vm_base = np.asarray(vm_agent), np.asarray(vm_base)
    panels = [(t_base, vm_base, "without agent (Vref held)"), (t_agent, vm_agent, "with agent")]
    if integral is not None:
        panels.append((integral[0], np.asarray(integral[1]), integral[2] if len(integral) > 2 else "integral law"))
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4), sharey=True)
    for ax, (t, vm, name) in zip(axes, panels):
        ax.axhspan(band[0], band[1], color="C2", alpha=0.12, label=f"{band[0]:g}-{band[1]:g} pu")
        for k, b in enumerate(buses):
            ax.plot(t, vm[:, k], marker=".", ms=3, lw=1.2, label=f"bus {b}")
        ax.set_title(name)
        ax.set_xlabel("time, s")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("voltage magnitude, pu")
    axes[-1].legend(loc="lower right", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_vref(t_agent, vref_agent, t_base, vref_base, labels: Sequence[str], path: str | Path, bounds=None, title: str = "", integral=None) -> None:
    """integral: (t, vref) of the integral-law baseline (dotted)."""
    plt = _pyplot()
    vref_agent, vref_base = np.asarray(vref_agent), np.asarray(vref_base)
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, name in enumerate(labels):
        (line,) = ax.step(t_agent, vref_agent[:, k], where="pre", lw=1.6, label=f"{name} (agent)")
        ax.step(t_base, vref_base[:, k], where="pre", ls="--", lw=1.0, color=line.get_color(), label=f"{name} (held)")
        if integral is not None:
            ax.step(integral[0], np.asarray(integral[1])[:, k], where="pre", ls=":", lw=1.4, color=line.get_color(), label=f"{name} (integral law)")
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
