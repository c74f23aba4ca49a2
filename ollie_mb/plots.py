"""Matplotlib figures of trajectories (PNG, headless).

Phases are shaded and named; axes carry units.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

_PHASE_COLOURS = ["#e8f0fe", "#fef3e0", "#e6f4ea", "#fce8e6", "#f3e8fd", "#e0f7fa"]


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def shade_phases(ax, traj, label: bool = False) -> None:
    """Shade each phase's time span; name them along the top when ``label``."""
    for i, name in enumerate(traj.phase_names):
        sl = traj.phase_slice(name)
        t0, t1 = traj.t[sl.start], traj.t[sl.stop - 1]
        ax.axvspan(t0, t1, color=_PHASE_COLOURS[i % len(_PHASE_COLOURS)], zorder=0, lw=0)
        if label:
            ax.text(0.5 * (t0 + t1), 1.02, name, transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=7)


def plot_trajectory(traj, path: str | Path, title: str | None = None) -> Path:
    """Board height, pitch, controlled joint angles and contact forces against time.

    Joint panels use the trajectory's joint names: the second coordinate (height,
    m), the angles of revolute joints (rad) and the controlled joints.
    """
    plt = _mpl()
    names = traj.joints
    panels = [(names[1] if len(names) > 1 else names[0], "m")]
    panels += [(n, "rad") for n in names[2:]]
    fig, axes = plt.subplots(len(panels) + 1, 1, figsize=(8, 2.0 * (len(panels) + 1)), sharex=True)
    for ax, (n, unit) in zip(axes, panels):
        shade_phases(ax, traj, label=ax is axes[0])
        ax.plot(traj.t, traj.joint(n), color="C0", lw=1.5)
        ax.set_ylabel(f"{n} ({unit})")
        ax.grid(alpha=0.3)
    ax = axes[-1]
    shade_phases(ax, traj)
    for i, (p, f) in enumerate(traj.forces.items()):
        ax.plot(traj.t, f, color=f"C{i + 1}", lw=1.2, label=f"R_{p}")
    ax.set_ylabel("force (N)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    i = traj.info
    title = title or f"{i.get('schedule_name', '')}: {i.get('status', '')}" + (
        f", jump height {i['jump_height']:.2f} m" if i.get("jump_height") is not None else "")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    _save(fig, path)
    return path


def _save(fig, path: Path) -> None:
    """Save ``fig`` to ``path`` through a temporary file and a rename; no temporary file survives an exception."""
    plt = _mpl()
    tmp = path.with_name(f".{path.name}.tmp.png")
    try:
        fig.savefig(tmp, dpi=110)
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)


def plot_family(trajs, joint: str, path: str | Path, unit: str, label_key: str = "jump_height", title: str = "") -> Path:
    """One joint's coordinate against time for several trajectories (the paper's Figs. 5 and 6)."""
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    cmap = plt.get_cmap("viridis")
    for i, tr in enumerate(trajs):
        lab = tr.info.get(label_key)
        ax.plot(tr.t, tr.joint(joint), color=cmap(i / max(len(trajs) - 1, 1)), lw=1.4,
                label=f"{label_key} = {lab:g}" if isinstance(lab, (int, float)) else str(lab))
        k = tr.info.get("report", {}).get("kickoff")
        if k is not None:
            ax.axvline(k, color=cmap(i / max(len(trajs) - 1, 1)), lw=0.6, ls=":")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{joint} ({unit})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or f"{joint} against time (dotted: kick-off)")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ["plot_trajectory", "plot_family", "shade_phases", "np"]
