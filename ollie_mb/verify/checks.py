"""The verdict: every check of a written trajectory against its problem, in order (motion, forces,
geometry and bounds per phase; then the transitions; then the knot conditions), gathered into one
:class:`~ollie_mb.verify.report.VerifyReport` (the method and the table of tolerances: :mod:`ollie_mb.verify`)."""

from __future__ import annotations

import os

import numpy as np

from ..errors import InputError
from ..numeric import nanmax
from .bounds import phase_bounds
from .conditions import constraints, reported
from .evidence import Evidence, Findings
from .forces import phase_forces
from .geometry import phase_geometry
from .impacts import transition
from .motion import phase_motion
from .report import VerifyReport
from .tolerances import Tolerances


def verify_trajectory(traj, problem=None, tolerances=None, shadow: bool = True) -> VerifyReport:
    """Check ``traj`` against ``problem`` by re-simulation (the method: :mod:`ollie_mb.verify`).

    ``problem``: the :class:`~ollie_mb.problem.HybridProblem` (with its Model) ``traj`` solves (a
    Schedule is converted with ``to_problem()``); None: :meth:`Trajectory.load_problem
    <ollie_mb.trajectory.Trajectory.load_problem>`'s (``traj.problem``, attached by the solver, else the schedule
    ``solution.json`` records).
    ``tolerances``: a :class:`~ollie_mb.verify.tolerances.Tolerances` or a mapping of some of its fields.

    Returns a :class:`~ollie_mb.verify.report.VerifyReport`: ``ok``, ``verdict`` (one
    line), ``problems`` (one line each), ``phases``, ``impacts``, ``transitions``,
    ``constraints``, ``report``, ``tolerances``, ``weight_N``, ``rule``
    (``.to_json()`` is the dict of ``verify --json`` and ``solution.json``'s ``verify``;
    ``.format(title)`` the text ``ollie-mb verify`` prints; ``report["ok"]`` reads a field).
    """
    from ..model import total_weight
    from ..problem import as_problem
    from ..trajectory import Trajectory

    if isinstance(traj, (str, os.PathLike)):  # a written result's folder
        traj = Trajectory.read(traj)
    if not isinstance(traj, Trajectory):
        raise TypeError(f"verify: expected a Trajectory (what ollie_mb.solve returns, or Trajectory.read(folder)) or a "
                        f"result folder's path; found {type(traj).__name__}")
    tol = Tolerances.of(tolerances)
    problem = traj.load_problem() if problem is None else as_problem(problem)
    _check_match(traj, problem)
    W = total_weight(problem.model)
    arrays = [traj.t, traj.q, traj.v, traj.a] + list(traj.forces.values())
    if not all(np.all(np.isfinite(np.asarray(x, float))) for x in arrays):
        return _report(traj, W, tol, ["the trajectory holds NaN or infinite values"], summary="")
    ev = Evidence.gather(traj, problem, tol, W, shadow=shadow)
    found = Findings()
    phases = [_phase(ev, i, found) for i in range(len(problem.phases))]
    impacts, transitions = [], []
    for i in range(1, len(problem.phases)):
        is_impact, item = transition(ev, i, found)
        (impacts if is_impact else transitions).append(item)
    conditions = constraints(ev, found)
    return _report(traj, W, tol, found.problems, summary=_summary(phases, impacts, tol.as_dict(), W), phases=phases,
                   impacts=impacts, transitions=transitions, constraints=conditions, report=reported(ev))


def _phase(ev: Evidence, i: int, found: Findings) -> dict:
    """Phase ``i``'s record: its motion, then (trusting the re-simulation only when it stayed within the
    tolerances; otherwise the forces the written knot states need and the written geometry alone) its
    forces, geometry and bounds."""
    mark = found.mark()
    item = phase_motion(ev, i, found)
    state_ok = found.mark() == mark and not ev.R["phases"][i]["failure"]
    item["state_ok"] = state_ok
    phase_forces(ev, i, item, state_ok, found)
    phase_geometry(ev, i, item, state_ok, found)
    phase_bounds(ev, i, item, found)
    ks = ev.R["phases"][i]["knots"]
    item["peak_effort_resim"] = {ev.names[j]: float(nanmax(np.abs(ev.R["tau"][ks, j]))) for j in ev.controlled}
    item["problems"] = found.since(mark)
    item["ok"] = len(item["problems"]) == 0
    return item


def _report(traj, W, tol: Tolerances, problems: list[str], summary: str, phases=(), impacts=(), transitions=(),
            constraints=(), report=None) -> VerifyReport:
    """The report of the checks' findings: PASS with the summary line, or FAIL naming the first problem."""
    from ..trajectory import jsonable

    if not problems:
        verdict = f"PASS: {summary}"
    else:
        first = problems[0].split(" [open-loop amplification")[0]
        verdict = f"FAIL ({len(problems)} problem{'s' if len(problems) > 1 else ''}): {first}" + (
            f"; and {len(problems) - 1} more" if len(problems) > 1 else "")
    return VerifyReport.from_json(jsonable({
        "ok": not problems, "verdict": verdict, "summary": summary, "problems": list(problems), "rule": traj.rule,
        "weight_N": W, "tolerances": tol.as_dict(), "phases": list(phases), "impacts": list(impacts),
        "transitions": list(transitions), "constraints": list(constraints), "report": report or {}}))


def _summary(phases, impacts, tol, W) -> str:
    """One line of the judged figures (a shadowed phase counts with its shadowing re-simulation)."""
    def judged(ph, key):
        sh = ph.get("shadow") or {}
        return sh[key] if ph["judged_by"] == "shadowed" and key in sh else ph[key]

    def mx(key, unit):
        vals = [v for ph in phases for j, v in judged(ph, key).items() if ph["units"][j] == unit]
        return max(vals, default=0.0)

    f = max((v for ph in phases for v in ph["force_error_rel"].values()), default=0.0)
    pen = max((ph["penetration_mm"] for ph in phases), default=0.0)
    gap = max((v for ph in phases for v in list(ph["contact_gap_written_mm"].values()) + list(ph["contact_gap_resim_mm"].values())), default=0.0)
    imp = max((it.get("velocity_error_max", 0.0) for it in impacts), default=0.0)
    shadowed = [ph["name"] for ph in phases if ph["judged_by"] == "shadowed"]
    return (f"re-simulation error {mx('state_error_max', 'mm'):.3g} mm / {mx('state_error_max', 'mrad'):.3g} mrad "
            f"(tol {tol['position_mm']:g} / {tol['angle_mrad']:g}), velocity {mx('velocity_error_max', 'mm'):.3g} mm/s / "
            f"{mx('velocity_error_max', 'mrad'):.3g} mrad/s"
            + (f" ({', '.join(shadowed)} shadowed)" if shadowed else "")
            + f", force {100 * f:.3g}% of weight (tol {100 * tol['force_rel']:g}%), "
            f"penetration {pen:.3g} mm, contact gap {gap:.3g} mm, impact law {imp:.3g} mm/s")


def _check_match(traj, problem) -> None:
    """The trajectory's joints and phases must be the problem's."""
    model = problem.model
    rec = (traj.info or {}).get("schedule", {})
    src = rec.get("path", "the schedule") if rec is not None else f"the problem '{problem.name}'"
    if sorted(traj.joints) != sorted(model.joint_names):
        raise InputError(f"trajectory.csv: joints {traj.joints} are not the model's {list(model.joint_names)}")
    want = [p.name for p in problem.phases]
    if traj.phase_names != want:
        raise InputError(f"trajectory.csv: phases {traj.phase_names} are not {src}'s {want}")
    for p in problem.phases:
        sl = traj.phase_slice(p.name)
        if sl.stop - sl.start != p.knots or any(traj.phase[k] != p.name for k in range(sl.start, sl.stop)):
            raise InputError(f"trajectory.csv: phase {p.name} has {sl.stop - sl.start} knots (or is split); {src} says {p.knots}")
    want_c = sorted(problem.controlled_joints)
    if sorted(traj.controlled) != want_c:
        raise InputError(f"trajectory.csv: accelerations given for {traj.controlled}, the schedule controls {want_c}")


# =============================================================================
