"""Figures (the only module that imports matplotlib; it uses the headless Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from mfi.io import save_figure_atomic  # noqa: E402

__all__ = ["save", "forces_figure"]


def save(fig, path: str | Path) -> Path:
    """Save ``fig`` as PNG atomically and close it."""
    try:
        return save_figure_atomic(fig, path)
    finally:
        plt.close(fig)


def forces_figure(res):
    """Paper Fig. 2: body forces [mN] and torques [uN m] with the per-wingbeat means."""
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.5), sharex=True)
    t_ms = res.t_s * 1e3
    labels = ["$f_x$", "$f_y$", "$f_z$", r"$\tau_x$ (roll)", r"$\tau_y$ (pitch)",
              r"$\tau_z$ (yaw)"]
    T_ms = 1e3 / res.f_hz
    for i, ax in enumerate(axes.flat):
        scale, unit = (1e3, "mN") if i < 3 else (1e6, r"$\mu$N m")
        ax.plot(t_ms, res.wrench_b[:, i] * scale, lw=1.0, label="instantaneous")
        for k, m in enumerate(res.mean_per_wingbeat[:, i]):
            ax.hlines(m * scale, k * T_ms, (k + 1) * T_ms, colors="C3", lw=2,
                      label="wingbeat mean" if k == 0 else None)
        ax.set_title(labels[i])
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [ms]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"Body-frame aerodynamic wrench at rest, zero parameters, f = {res.f_hz:.1f} Hz")
    fig.tight_layout()
    return fig
