"""PNG plots of a :class:`~humotion.sim.check.Validation` (matplotlib, Agg backend).

- ``support.png``: CoM and ZMP paths over the support polygons, seen from above;
- ``margin.png``: CoM and ZMP stability margins over time, with the fall time;
- ``torque.png``: peak torque use (inverse dynamics / force limit) per joint.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humotion.fileio import atomic_write


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110, bbox_inches="tight"))
    _pyplot().close(fig)
    return path


def plot_support(validation, path) -> Path:
    """CoM and ZMP over the support polygons (every few frames drawn), top view."""
    plt = _pyplot()
    b = validation.balance
    fig, ax = plt.subplots(figsize=(6, 5))
    step = max(1, len(b.supports) // 25)
    for i, s in enumerate(b.supports[::step]):
        if len(s.polygon) >= 2:
            poly = np.vstack([s.polygon, s.polygon[:1]])
            ax.plot(poly[:, 0], poly[:, 1], color="0.6", lw=0.8, alpha=0.6, label="support polygon" if i == 0 else None)
    ax.plot(b.com[:, 0], b.com[:, 1], "-", color="tab:blue", lw=1.8, label="CoM (ground projection)")
    ax.plot(b.zmp[:, 0], b.zmp[:, 1], "-", color="tab:red", lw=1.0, alpha=0.8, label="ZMP")
    ax.plot(*b.com[0, :2], "o", color="tab:blue", ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, forward)")
    ax.set_ylabel("y (m, left)")
    ax.set_title("CoM and ZMP over the support polygon (top view)")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, Path(path))


def plot_margins(validation, path) -> Path:
    """Signed CoM and ZMP margins (m) over time; below zero is outside the polygon."""
    plt = _pyplot()
    t = np.asarray(validation.margins["times_s"])
    com = np.asarray(validation.balance.com_margin, float)
    zmp = np.asarray(validation.balance.zmp_margin, float)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(t, np.where(np.isfinite(com), com, np.nan), color="tab:blue", label="CoM margin")
    ax.plot(t, np.where(np.isfinite(zmp), zmp, np.nan), color="tab:red", lw=1.0, label="ZMP margin")
    ax.axhline(0.0, color="k", lw=0.8)
    if validation.fell_at_s is not None:
        ax.axvline(validation.fell_at_s, color="tab:orange", ls="--", label=f"fell at {validation.fell_at_s:.2f}s")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("margin (m), > 0 inside")
    ax.set_title("Stability margin")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, Path(path))


def plot_torques(validation, path) -> Path:
    """Peak |torque| / force limit per joint (bars); 1.0 is the servo's limit."""
    plt = _pyplot()
    # Joints compared against no limit (no servo, no force limit) have no bar.
    names = [n for n, v in validation.torque_ratio_per_joint.items() if v is not None and np.isfinite(v)]
    vals = np.array([validation.torque_ratio_per_joint[n] for n in names], float)
    fig, ax = plt.subplots(figsize=(max(6, 0.35 * len(names)), 3.8))
    colors = ["tab:red" if v > 1.0 else "tab:green" for v in vals]
    ax.bar(range(len(names)), vals, color=colors)
    ax.axhline(1.0, color="k", ls="--", lw=0.8, label="force limit")
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names, rotation=70, ha="right", fontsize=7)
    ax.set_ylabel("peak torque / limit")
    ax.set_title("Torque use per joint (inverse dynamics)")
    ax.legend(fontsize=8)
    return _save(fig, Path(path))


def plot_all(validation, out_dir) -> list[Path]:
    """All three plots into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    return [plot_support(validation, out / "support.png"), plot_margins(validation, out / "margin.png"),
            plot_torques(validation, out / "torque.png")]


save_plots = plot_all
