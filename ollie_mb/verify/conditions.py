"""Conditions at given knots: the problem's knot constraints, its initial and final conditions, and the
reported quantities (apex, ...) read on the written knots and on the re-simulation."""

from __future__ import annotations

from .evidence import Evidence, Findings


def quantity(ev: Evidence, q, v, x) -> float:
    """A :class:`~ollie_mb.problem.Quantity` at the state ``(q, v)``: a joint's coordinate or velocity, or a
    frame's world position (m) or velocity (m/s, LOCAL_WORLD_ALIGNED) along an axis."""
    if x.joint is not None:
        j = ev.model.joint_index(x.joint)
        return float(v[j] if x.derivative else q[j])
    dyn, m = ev.dyn, ev.model.pinocchio
    ax = "xyz".index(x.axis)
    fid = dyn.fid.get(x.frame)
    if fid is None:
        dyn.fid[x.frame] = fid = m.getFrameId(x.frame)
    dyn.pin.framesForwardKinematics(m, dyn.d, q)
    if x.derivative:
        dyn.pin.computeJointJacobians(m, dyn.d, q)
        return float(dyn.pin.getFrameJacobian(m, dyn.d, fid, dyn.pin.LOCAL_WORLD_ALIGNED)[ax] @ v)
    return float(dyn.d.oMf[fid].translation[ax])


def constraints(ev: Evidence, found: Findings) -> list[dict]:
    """Each knot constraint (written value within its bounds) and each initial and final condition (written
    value equal to the declared one), within the ``bounds`` tolerance."""
    out, btol, problem = [], ev.btol, ev.problem
    for i, c in enumerate(problem.constraints):
        k = problem.knot(c.at)
        what = c.quantity.label()
        val = quantity(ev, ev.Qw[k], ev.Vw[k], c.quantity)
        val_r = quantity(ev, ev.Qr[k], ev.Vr[k], c.quantity)
        lo, hi = c.lower, c.upper
        over = max(lo - val, val - hi, 0.0)
        out.append({"what": what, "knot": int(k), "written": val, "resim": val_r, "min": lo, "max": hi, "violation": over})
        found.flag(over > btol, f"constraints[{i}]: {what} = {val:.6g} at knot {k} outside [{lo:.6g}, {hi:.6g}]")
    for label, knot, b in (("initial", 0, problem.initial), ("final", len(ev.traj.t) - 1, problem.final)):
        for kind, arr in (("position", ev.Qw), ("velocity", ev.Vw), ("acceleration", ev.Aw)):
            for jn, val in getattr(b, kind).items():
                got = float(arr[knot, ev.model.joint_index(jn)])
                out.append({"what": f"{label}.{kind}.{jn}", "knot": knot, "written": got, "min": val, "max": val,
                            "violation": abs(got - val)})
                found.flag(abs(got - val) > btol, f"{label} {kind} of {jn} is {got:.6g}, the schedule says {val:.6g}")
    return out


def reported(ev: Evidence) -> dict:
    """Each report item taken at a knot: its written and re-simulated value and their difference."""
    out = {}
    for name, r in ev.problem.report.items():
        if r.phase_start is not None or r.at is None:
            continue
        k = ev.problem.knot(r.at)
        wv = quantity(ev, ev.Qw[k], ev.Vw[k], r.quantity)
        rv = quantity(ev, ev.Qr[k], ev.Vr[k], r.quantity)
        out[name] = {"knot": int(k), "written": wv, "resim": rv, "error": rv - wv}
    return out
