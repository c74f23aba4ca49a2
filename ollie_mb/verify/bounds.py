"""Bounds: the written knots of each phase against the problem's bounds (joints, duration, contact patches,
the phase's own positions, effort and actuator limits) and its time grid.  Violations in the bound's SI unit."""

from __future__ import annotations

import numpy as np

from .evidence import Evidence, Findings


def phase_bounds(ev: Evidence, i: int, item: dict, found: Findings) -> None:
    """All bound checks of phase ``i``; adds the largest violation to ``item`` (``bound_violation_max``)."""
    ph, ks = ev.problem.phases[i], ev.R["phases"][i]["knots"]
    where = f"phase {ph.name}"
    viol = _joint_bounds(ev, ks, where, found)
    viol += _duration(ph, item["duration_s"], len(ks), ev.btol, where, found)
    viol += _patches_and_positions(ev, ph, ks, where, found)
    viol += actuator_limits(ev, ph, ks, item, where, found)
    steps = np.diff(ev.traj.t[ks])
    if len(steps) and np.ptp(steps) > 1e-9 * max(1.0, float(np.max(steps))):
        found.add(f"{where}: time steps are not uniform (from {np.min(steps):.6g} to {np.max(steps):.6g} s)")
    if len(steps) and np.min(steps) <= 0:
        found.add(f"{where}: time does not increase within the phase")
    item["bound_violation_max"] = float(max(viol, default=0.0))


def _joint_bounds(ev: Evidence, ks, where: str, found: Findings) -> list[float]:
    """Position, velocity and (motion-controlled joints) acceleration bounds of every bounded joint."""
    viol = []
    for j, js in {ev.model.joint_index(jn): js for jn, js in ev.problem.joints.items()}.items():
        jn = ev.names[j]
        for kind, arr in (("position", ev.Qw), ("velocity", ev.Vw), ("acceleration", ev.Aw)):
            rng = getattr(js, kind)
            if rng is None or (kind == "acceleration" and j not in ev.controlled):
                continue
            vals = arr[ks, j]
            over = np.maximum(rng[0] - vals, vals - rng[1])
            worst = int(np.argmax(over))
            if over[worst] > ev.btol:
                sym = {"position": jn, "velocity": f"{jn}_dot", "acceleration": f"{jn}_ddot"}[kind]
                viol.append(float(over[worst]))
                found.add(f"{where}: bound broken: {sym} = {vals[worst]:.6g} at knot {int(ks[worst])} outside "
                          f"[{rng[0]:.6g}, {rng[1]:.6g}] by {over[worst]:.3g}")
    return viol


def _duration(ph, dur: float, knots: int, btol: float, where: str, found: Findings) -> list[float]:
    """The phase's duration (s) within its bounds.  The NLP bounds each of the phase's K - 1 steps, each within
    the bounds' tolerance: their sum may be off by K - 1 times it (150 steps a hair over 1 s / 150 each are a
    correct optimum)."""
    if ph.duration is None:
        return []
    dtol = btol * max(1, knots - 1)
    over = max(ph.duration[0] - dur, dur - ph.duration[1])
    if over <= dtol:
        return []
    found.add(f"{where}: duration {dur:.9g} s outside [{ph.duration[0]:g}, {ph.duration[1]:g}] s by "
              f"{over:.3g} s (tol {dtol:.3g} s: {btol:g} per step)")
    return [float(over)]


def _patches_and_positions(ev: Evidence, ph, ks, where: str, found: Findings) -> list[float]:
    """Where on its surface each active contact touches (its patch, m along the first tangent), and the
    phase's own position bounds."""
    viol = []
    for c in ph.contacts:
        rng = ev.problem.contacts[c].along
        if rng is None:
            continue
        alongs = np.array([ev.dyn.along(ev.Qw[k], c) for k in ks])
        over = float(np.max(np.maximum(rng[0] - alongs, alongs - rng[1]))) if len(ks) else 0.0
        if over > ev.btol:
            viol.append(over)
            found.add(f"{where}: {c} touches its surface outside its patch [{rng[0]:.6g}, {rng[1]:.6g}] m by {over:.3g} m")
    for jn, (lo, hi) in ph.position.items():
        vals = ev.Qw[ks, ev.model.joint_index(jn)]
        over = float(np.max(np.maximum(lo - vals, vals - hi))) if len(ks) else 0.0
        if over > ev.btol:
            viol.append(over)
            found.add(f"{where}: bound broken: {jn} outside the phase's [{lo:.6g}, {hi:.6g}] by {over:.3g}")
    return viol


def actuator_limits(ev: Evidence, ph, ks, item: dict, where: str, found: Findings) -> list[float]:
    """The written efforts of phase ``ph`` against the force-controlled joints' effort bounds and the problem's
    actuator limits (the sum of efforts, its rate between consecutive knots, the sum of powers); the tolerance
    is ``bounds`` x the weight in N, the rate's per second of the phase's step, the power's per m/s."""
    ks, problem, eff, tol, viol = np.asarray(ks), ev.problem, ev.traj.efforts, ev.btol * ev.W, []
    if not len(ks):
        return viol
    for n in problem.force_controlled_joints:
        r = problem.joints[n].effort
        if r is None or n not in eff:
            continue
        vals = np.asarray(eff[n])[ks]
        over = float(np.max(np.maximum(r[0] - vals, vals - r[1])))
        if over > tol:
            viol.append(over)
            found.add(f"{where}: effort of {n} outside [{r[0]:.6g}, {r[1]:.6g}] N by {over:.3g}")
    h = np.diff(ev.traj.t[ks])
    for al in problem.actuator_limits:
        if not al.applies(ph.name) or not all(n in eff for n in al.joints):
            continue
        S = sum(c * np.asarray(eff[n])[ks] for n, c in zip(al.joints, al.weights))
        P = sum(c * np.asarray(eff[n])[ks] * ev.Vw[ks, ev.model.joint_index(n)] for n, c in zip(al.joints, al.weights))
        rate = np.diff(S) / np.where(h > 0, h, np.inf)
        rec = item.setdefault("actuator_limits", {})[al.name] = {}
        for kind, vals, rng, unit, t in (("effort", S, al.effort, "N", tol), ("power", P, al.power, "W", tol),
                                         ("rate", rate, al.rate, "N/s", tol / max(float(np.min(h)) if len(h) else 1.0, 1e-12))):
            if rng is None or not len(vals):
                continue
            over = float(np.max(np.maximum(rng[0] - vals, vals - rng[1])))
            rec[kind] = {"min": float(np.min(vals)), "max": float(np.max(vals)), "bounds": [rng[0], rng[1]]}
            if over > t:
                viol.append(over)
                found.add(f"{where}: the {kind} of {al.name} leaves [{rng[0]:.6g}, {rng[1]:.6g}] {unit} by {over:.3g}")
    return viol
