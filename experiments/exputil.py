"""Helpers shared by the experiment scripts (not an experiment itself).

- where the schedules and results live;
- the analysis of an impact from a written trajectory: kinetic energy before and
  after, and the impulses ``M(q) (v+ - v-) = J_strike^T P + S^T P_motor`` would
  need (least squares, with the residual), and the work each impulse does;
- markdown tables; a wall-time record per experiment; the family figures with
  the phase changes marked.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SCHEDULES = HERE / "schedules"
RESULTS = HERE / "results"


# --------------------------------------------------------------------------- model and impacts
_MODELS: dict = {}


def model_of(traj):
    """The :class:`ollie_mb.model.Model` a written trajectory was solved with (its xacro/URDF and arguments)."""
    from ollie_mb.model import load_model

    m = traj.info["model"]
    key = (m["path"], json.dumps(m.get("args") or {}, sort_keys=True))
    if key not in _MODELS:
        _MODELS[key] = load_model(m["path"], m.get("args") or {})
    return _MODELS[key]


def mass_matrix(model, q) -> np.ndarray:
    import pinocchio as pin

    data = model.pinocchio.createData()
    M = pin.crba(model.pinocchio, data, np.asarray(q, float))
    return np.triu(M) + np.triu(M, 1).T


def frame_jacobian_z(model, frame: str, q) -> np.ndarray:
    """The world-vertical row of the frame's linear Jacobian (URDF z = the paper's y)."""
    import pinocchio as pin

    pm = model.pinocchio
    data = pm.createData()
    fid = pm.getFrameId(frame)
    J = pin.computeFrameJacobian(pm, data, np.asarray(q, float), fid, pin.LOCAL_WORLD_ALIGNED)
    return np.asarray(J[2, :]).ravel()


def kinetic_energy(model, q, v) -> float:
    v = np.asarray(v, float)
    return float(0.5 * v @ mass_matrix(model, q) @ v)


def strike_transition(traj) -> dict | None:
    """The transition with an elastic touchdown (restitution > 0): the ollie's tail strike."""
    for tr in traj.info.get("transitions", []):
        if tr.get("touchdown") and (tr.get("restitution") or 0) > 0:
            return tr
    return None


def impact_analysis(traj, point_frames: dict | None = None) -> dict:
    """What the strike (the elastic touchdown) does, from the written knots alone.

    Solves ``M(q) (v+ - v-) = J^T P + S^T P_m`` in least squares for the normal
    impulse ``P`` (N s) at the striking point and the impulse ``P_m`` (N m s) of
    each motion-controlled joint's motor, whatever the impact law; the residual
    (N s, the 2-norm of the rows not met) is 0 when an impulse at the point and
    the motor explain the jump, and ``P < 0`` means the ground must pull.  The
    work of each impulse is ``P (vz- + vz+) / 2`` and ``P_m (w- + w+) / 2`` (exact
    for an impulse: ``dKE = dv^T M (v+ + v-) / 2``).
    """
    tr = strike_transition(traj)
    if tr is None:
        return {}
    model = model_of(traj)
    k = int(tr["knot"])
    q = traj.q[k]
    vm, vp = traj.v[k - 1], traj.v[k]
    frames = point_frames or {"tail": "tail_tip", "nose": "nose_tip", "front": "front_axle", "back": "back_axle"}
    frame = frames.get(tr["touchdown"], tr["touchdown"])
    M = mass_matrix(model, q)
    Jz = frame_jacobian_z(model, frame, q)
    names = list(traj.joints)
    ctrl = [names.index(c) for c in traj.controlled]
    S = np.zeros((len(ctrl), len(names)))
    for i, j in enumerate(ctrl):
        S[i, j] = 1.0
    A = np.column_stack([Jz] + [S[i] for i in range(len(ctrl))])
    rhs = M @ (vp - vm)
    sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    resid = rhs - A @ sol
    P, Pm = float(sol[0]), [float(x) for x in sol[1:]]
    vz_m, vz_p = float(Jz @ vm), float(Jz @ vp)
    ke_m, ke_p = kinetic_energy(model, q, vm), kinetic_energy(model, q, vp)
    w_point = P * (vz_m + vz_p) / 2
    w_motor = sum(p * (vm[j] + vp[j]) / 2 for p, j in zip(Pm, ctrl))
    # horizontal momentum change (the x row of M dv): 0 under Newton's law with a vertical impulse
    px = float((M @ (vp - vm))[0]) if names and names[0] == "x" else float("nan")
    return {
        "t": float(traj.t[k]), "knot": k, "law": tr.get("law"), "restitution": tr.get("restitution"),
        "ke_before": ke_m, "ke_after": ke_p, "energy_lost": ke_m - ke_p,
        "impulse": P, "motor_impulse": Pm[0] if Pm else float("nan"), "residual": float(np.linalg.norm(resid)),
        "residual_rows": {n: float(r) for n, r in zip(names, resid)},
        "work_point": w_point, "work_motor": w_motor, "vz_before": vz_m, "vz_after": vz_p,
        "momentum_x_change": px,
        "v_before": {n: float(x) for n, x in zip(names, vm)}, "v_after": {n: float(x) for n, x in zip(names, vp)},
        "solver_impulses": tr.get("impulses"),
    }


# --------------------------------------------------------------------------- tables and records
def fmt(v, spec: str = ".4g") -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return "–"
        return format(float(v), spec)
    return str(v)


def md_table(rows: list[dict], cols: list[tuple]) -> str:
    """A markdown table; ``cols`` are ``(key, header)`` or ``(key, header, format spec)``."""
    head = "| " + " | ".join(c[1] for c in cols) + " |"
    sep = "|" + "|".join("---:" if len(c) > 2 else "---" for c in cols) + "|"
    lines = [head, sep]
    for r in rows:
        lines.append("| " + " | ".join(fmt(r.get(c[0]), c[2] if len(c) > 2 else ".4g") for c in cols) + " |")
    return "\n".join(lines)


class Record:
    """Wall time and a markdown report of one experiment: ``results/<name>/report.md`` and ``wall_time.json``."""

    def __init__(self, name: str, quick: bool, argv: list[str] | None = None):
        self.name = name
        self.quick = quick
        self.dir = RESULTS / (name + ("_quick" if quick else ""))
        self.dir.mkdir(parents=True, exist_ok=True)
        self.t0 = time.perf_counter()
        self.parts: list[str] = []
        self.command = "python experiments/" + Path(sys.argv[0]).name + "".join(" " + a for a in (argv if argv is not None else sys.argv[1:]))

    def add(self, text: str) -> None:
        self.parts.append(text)
        print(text, flush=True)

    def write(self, extra: dict | None = None) -> float:
        """Write ``report.md``; append this run's wall time to ``wall_time.json`` (every run is kept:
        a rerun that reuses the solved folders takes seconds, the first run's time stays on record)."""
        wall = time.perf_counter() - self.t0
        body = (f"<!-- {self.command}: {wall:.0f} s wall time in this run (every run: wall_time.json) -->\n\n"
                + "\n\n".join(self.parts) + "\n")
        (self.dir / "report.md").write_text(body)
        path = self.dir / "wall_time.json"
        try:
            runs = json.loads(path.read_text()).get("runs", [])
        except (OSError, ValueError, AttributeError):
            runs = []
        runs.append({"command": self.command, "wall_time_s": round(wall, 1),
                     "finished": time.strftime("%Y-%m-%d %H:%M:%S"), **(extra or {})})
        path.write_text(json.dumps({"runs": runs}, indent=2) + "\n")
        print(f"\n{self.command}: {wall:.1f} s wall time; wrote {self.dir}/report.md", flush=True)
        return wall


def write_csv(path: Path, rows: list[dict], cols: list[str] | None = None) -> None:
    import csv

    cols = cols or list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float) else r[c]) for c in cols])


def rel(path: Path) -> str:
    """``path`` relative to the experiments folder (for markdown links)."""
    try:
        return str(Path(path).resolve().relative_to(HERE))
    except ValueError:
        return str(path)


# --------------------------------------------------------------------------- figures
def mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


PHASE_MARKERS = ["o", "^", "s", "D", "v", "P"]


def family_with_phases(trajs, labels, joint: str, unit: str, path: Path, title: str, *, hline=None,
                       derivative: int = 0, ylabel: str | None = None) -> Path:
    """A joint (or its velocity / acceleration with ``derivative``) against time for several trajectories,
    each phase change marked on its curve; the phase names are in the legend by marker."""
    plt = mpl()
    fig, ax = plt.subplots(figsize=(9, 5))
    cmap = plt.get_cmap("viridis")
    names_seen = []
    for i, (tr, lab) in enumerate(zip(trajs, labels)):
        col = cmap(i / max(len(trajs) - 1, 1))
        j = tr.joints.index(joint)
        y = tr.q[:, j] if derivative == 0 else (tr.v[:, j] if derivative == 1 else tr.a[:, j])
        ax.plot(tr.t, y, color=col, lw=1.5, label=lab)
        for m, name in enumerate(tr.phase_names[1:], start=1):
            k = tr.phase_slice(name).start
            ax.plot(tr.t[k], y[k], PHASE_MARKERS[(m - 1) % len(PHASE_MARKERS)], color=col, ms=5, mec="k", mew=0.5)
            if name not in names_seen:
                names_seen.append(name)
    for m, name in enumerate(names_seen, start=1):
        ax.plot([], [], PHASE_MARKERS[(m - 1) % len(PHASE_MARKERS)], color="w", mec="k", label=f"start of {name}")
    if hline is not None:
        ax.axhline(hline[0], color="grey", lw=0.8, ls="--")
        ax.text(ax.get_xlim()[0], hline[0], " " + hline[1], va="bottom", fontsize=8, color="grey")
    ax.set_xlabel("time (s)")
    sym = joint + ("" if derivative == 0 else ("_dot" if derivative == 1 else "_ddot"))
    ax.set_ylabel(ylabel or f"{sym} ({unit})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, ncol=2)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def read_folder(path):
    from ollie_mb.trajectory import Trajectory

    return Trajectory.read(path)


def verdict(folder) -> str:
    """``ollie-mb verify``'s verdict on a written result, short: ``PASS 0.06 mm / 0.07 mrad`` (the largest
    re-simulation errors of lengths and angles) or ``FAIL: <the first problem>``; ``not solved: no plan`` for a
    solve that did not converge; ``-`` without a folder."""
    from ollie_mb.errors import OllieError
    from ollie_mb.verify import verify_trajectory

    if not folder or not (Path(folder) / "solution.json").is_file():
        return "-"
    try:
        traj = read_folder(folder)
        if not traj.info.get("success") and not traj.info.get("solver_success"):
            return "not solved: no plan"  # an unconverged iterate (perhaps on a coarse grid) is no plan to check
        rep = verify_trajectory(traj)
    except OllieError as exc:
        return f"not checked: {str(exc).splitlines()[0][:80]}"
    if rep["ok"]:
        s = rep["summary"]
        return "PASS " + s[len("re-simulation error "):s.index(" (tol")] if s.startswith("re-simulation error ") else "PASS"
    return "FAIL: " + rep["problems"][0].split(" [open-loop")[0][:90]


# --------------------------------------------------------------------------- solving outside a sweep
def solve_folder(schedule, overrides: dict, folder: Path, warm=None, reuse: bool = True):
    """Solve ``schedule`` with ``overrides`` (warm-started from the Trajectory ``warm``), write ``folder``.

    Reuses ``folder`` when it holds a complete solution of the same schedule, model and values (as the sweep
    does).  A failed warm solve is retried cold.  Returns the Trajectory (``info["start"]`` says how).
    """
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import Solver
    from ollie_mb.sweep import reusable
    from ollie_mb.trajectory import Trajectory

    folder = Path(folder)
    sch = load_schedule(schedule, overrides)
    if reuse and reusable(folder, sch) is not None:
        tr = Trajectory.read(folder)
        tr.info["reused"] = True
        return tr
    t0 = time.perf_counter()
    solver = Solver.create(sch)
    tr = solver.run(warm=warm) if warm is not None else solver.run()
    start = "warm" if warm is not None else "cold"
    if warm is not None and not tr.success:
        cold = solver.run()
        start = "warm>cold"
        if cold.success or cold.info["max_violation"] <= tr.info["max_violation"]:
            tr = cold
    tr.info["start"] = start
    tr.info["total_time_s"] = time.perf_counter() - t0
    tr.write(folder)
    tr.info["reused"] = False
    return tr


def chain(schedule, overrides: dict, knots: list[int], folder: Path, warm=None):
    """Solve on each grid of ``knots`` (knots per phase) in turn, each warm-started from the previous one.

    Writes ``folder/knots=K/``; returns the list of Trajectories (the last is the finest).
    """
    out = []
    for k in knots:
        tr = solve_folder(schedule, {**overrides, "knots": k}, Path(folder) / f"knots={k}", warm=warm)
        out.append(tr)
        warm = tr if tr.success else warm
    return out
