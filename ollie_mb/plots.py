"""Matplotlib figures of trajectories (PNG, headless).

Phases are shaded and named; axes carry units (by joint type: m and N for
prismatic joints, rad and N m for the others); impacts are dashed lines.
Nothing here knows a particular model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .schedule_report import marked_times, requested_values

_PHASE_COLOURS = ["#e8f0fe", "#fef3e0", "#e6f4ea", "#fce8e6", "#f3e8fd", "#e0f7fa"]


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def shade_phases(ax, traj, label: bool = False) -> None:
    """Shade each phase's time span; name them along the top when ``label``, a name that would overlap the one
    before it raised by a line (a short phase beside a long name)."""
    ends: list[float] = []  # per line of labels: where its last label ends (display units)
    renderer = None
    for i, name in enumerate(traj.phase_names):
        sl = traj.phase_slice(name)
        t0, t1 = traj.t[sl.start], traj.t[sl.stop - 1]
        ax.axvspan(t0, t1, color=_PHASE_COLOURS[i % len(_PHASE_COLOURS)], zorder=0, lw=0)
        if label:
            if renderer is None:
                ax.set_xlim(traj.t[0], traj.t[-1]) if ax.get_autoscalex_on() else None
                renderer = ax.figure.canvas.get_renderer()
            txt = ax.text(0.5 * (t0 + t1), 1.02, name, transform=ax.get_xaxis_transform(), ha="center",
                          va="bottom", fontsize=7)
            box = txt.get_window_extent(renderer)
            line = next((j for j, e in enumerate(ends) if box.x0 > e + 2), len(ends))
            if line == len(ends):
                ends.append(-float("inf"))
            ends[line] = box.x1
            txt.set_y(1.02 + 0.1 * line)


def joint_units(model, joints) -> dict[str, tuple[str, str]]:
    """``joint -> (position unit, effort unit)`` by the joint's type in ``model``: prismatic m and N, else rad and N m."""
    from .model import EFFORT_UNIT, POSITION_UNIT

    names = list(model.joint_names)
    out = {}
    for n in joints:
        kind = model.joint_kind(n) if n in names else "revolute"
        out[n] = (POSITION_UNIT[kind], EFFORT_UNIT[kind])
    return out


def _model_of(traj):
    """The model named in ``traj.info`` (for the joint types), or ``None``."""
    from .errors import OllieError
    from .model import load_model

    rec = traj.info.get("model") or {}
    try:
        return load_model(rec["path"], rec.get("args") or {}) if rec.get("path") else None
    except (OllieError, OSError, KeyError):
        return None


def impact_times(traj) -> list[float]:
    """Times (s) of the transitions with a touchdown (impacts), from ``traj.info['transitions']``."""
    return [float(tr["t"]) for tr in traj.info.get("transitions") or [] if tr.get("touchdown") is not None and "t" in tr]


def plot_trajectory(traj, path: str | Path, title: str | None = None, model=None) -> Path:
    """Every joint against time (one panel each, in m or rad by joint type), the controlled joints' efforts
    (N or N m) and the contact forces (N; with friction the tangential ones dashed); phases shaded and named,
    impacts dashed.

    ``model`` (a :class:`~ollie_mb.model.Model`) gives the joint types; without it
    the model recorded in ``solution.json`` is loaded (joints of an unknown
    type are labelled rad).
    """
    plt = pyplot()
    model = model if model is not None else _model_of(traj)
    units = joint_units(model, traj.joints) if model is not None else {n: ("rad", "N m") for n in traj.joints}
    panels = [("joint", n) for n in traj.joints]
    if traj.efforts:
        panels.append(("effort", None))
    if traj.forces:
        panels.append(("force", None))
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 1.7 * len(panels) + 0.8), sharex=True, squeeze=False)
    axes = axes[:, 0]
    impacts = impact_times(traj)
    for ax, (kind, n) in zip(axes, panels):
        shade_phases(ax, traj, label=ax is axes[0])
        if kind == "joint":
            ax.plot(traj.t, traj.joint(n), color="C0", lw=1.5)
            ax.set_ylabel(f"{n} ({units[n][0]})")
        elif kind == "effort":
            for i, (j, e) in enumerate(traj.efforts.items()):
                ax.plot(traj.t, e, color=f"C{i + 1}", lw=1.2, label=f"{j} ({units.get(j, ('', 'N m'))[1]})")
            eunits = sorted({units.get(j, ("", "N m"))[1] for j in traj.efforts})
            ax.set_ylabel(f"effort ({', '.join(eunits)})")
            ax.legend(loc="upper right", fontsize=8)
        else:
            for i, (p, f) in enumerate(traj.forces.items()):
                ax.plot(traj.t, f, color=f"C{i + 1}", lw=1.2, label=f"R_{p}")
                ft = getattr(traj, "tangential", {}).get(p)
                if ft is not None:  # friction: the tangential force(s) dashed, in the same colour
                    for j in range(ft.shape[1]):
                        ax.plot(traj.t, ft[:, j], color=f"C{i + 1}", lw=1.0, ls="--" if j == 0 else ":",
                                label=f"Rt{'' if ft.shape[1] == 1 else j + 1}_{p} (along the surface)")
            ax.set_ylabel("contact force (N)")
            ax.legend(loc="upper right", fontsize=8)
        for t in impacts:
            ax.axvline(t, color="0.3", lw=0.8, ls="--", zorder=1)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)" + ("; dashed: impacts" if impacts else ""))
    i = traj.info
    title = title or f"{i.get('schedule_name', '')}: {i.get('status', '')}" + "".join(
        f", {f['label']} {v:.2f} {f['unit']}".rstrip() for _, f, v in requested_values(i))  # the schedule's figures:
    if not i.get("success", True) and not i.get("failure"):  # not solved: an iterate, not a motion, and it says so
        title = (f"NOT SOLVED ({i.get('status', '')}): IPOPT's last iterate, violating the constraints by up to "
                 f"{i.get('max_violation', float('nan')):.3g}\n" + title)
        fig.text(0.5, 0.5, "NOT A SOLUTION", fontsize=40, color="red", alpha=0.25, ha="center", va="center",
                 rotation=30, transform=fig.transFigure)
    fig.suptitle(title, fontsize=10, color="black" if i.get("success", True) or i.get("failure") else "red")
    fig.tight_layout()
    path = Path(path)
    _save(fig, path)
    return path


def _save(fig, path: Path) -> None:
    """Save ``fig`` to ``path`` through a temporary file and a rename; no temporary file survives an exception."""
    plt = pyplot()
    tmp = path.with_name(f".{path.name}.tmp.png")
    try:
        fig.savefig(tmp, dpi=110)
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)


def plot_family(trajs, joint: str, path: str | Path, unit: str, label_key: str | None = None, title: str = "") -> Path:
    """One joint's coordinate against time for several trajectories (the paper's Figs. 5 and 6).

    Each curve is labelled by ``label_key`` (a key of ``solution.json`` or a parameter; default: the
    schedule's first requested figure); the times the schedule's ``figures`` mark (``mark: true``) are
    dotted lines.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    cmap = plt.get_cmap("viridis")
    marked = []
    for i, tr in enumerate(trajs):
        key = label_key or next((n for n, _, _ in requested_values(tr.info)), None)
        lab = tr.info.get(key, (tr.info.get("parameters") or {}).get(key)) if key else None
        ax.plot(tr.t, tr.joint(joint), color=cmap(i / max(len(trajs) - 1, 1)), lw=1.4,
                label=f"{key} = {lab:g}" if isinstance(lab, (int, float)) else str(lab if key else f"#{i + 1}"))
        for _, f, k in marked_times(tr.info):
            ax.axvline(k, color=cmap(i / max(len(trajs) - 1, 1)), lw=0.6, ls=":")
            marked.append(f["label"])
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{joint} ({unit})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    marks = ", ".join(dict.fromkeys(marked))
    ax.set_title(title or f"{joint} against time" + (f" (dotted: {marks})" if marks else ""))
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ["plot_trajectory", "plot_family", "shade_phases", "np"]
