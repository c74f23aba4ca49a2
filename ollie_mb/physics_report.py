"""What a solved trajectory says about its own idealisations, in SI units.

- :func:`impact_record`: at an impact, each motion-controlled joint's impulse
  (N m s revolute, N s prismatic) and the work it does (J), the contacts'
  impulses (N s) and work (J).  Work at an impact is impulse x the mean of the
  velocity before and after (Kelvin's theorem: for any impulsive generalized
  force ``Q = M (v+ - v-)``, ``K+ - K- = Q . (v- + v+) / 2`` exactly); for a
  held joint the velocity is continuous, so it is impulse x that velocity,
  which is also the limit of ``integral tau v dt`` over an impact of vanishing
  duration at constant velocity.  A free joint has zero impulse and does no work.
- :func:`phase_timing`: each phase's duration, its bounds and whether it sits on one.
- :func:`report_peaks`: the true peak of each report quantity over the whole
  trajectory, from the cubic Hermite interpolant of ``q`` through the knots'
  ``q`` and ``v`` (for the trapezoidal rule this is exactly the rule's own
  quadratic interpolant: ``v`` linear over an interval), not just the knots.

All of it is computed from the solution's numbers and numeric dynamics
(``sym`` evaluated at numbers), never read back from the NLP's rows.
"""

from __future__ import annotations

import numpy as np

# A duration within this fraction of a bound "sits on" it.  IPOPT ends a solve with its variables strictly inside
# their bounds by about its barrier parameter and its tolerance; measured on the shipped schedules, a duration held
# by its bound ends up to a few 1e-4 of it away (ollie_max.yaml: 1.4e-4 and 2.5e-4, 0.9998 s of a 1 s bound), a free
# one further (its last phase: 3.4e-2).
AT_BOUND_REL = 1e-3


def joint_kinds(model) -> list[str]:
    """``prismatic`` or ``revolute`` per velocity coordinate of a :class:`~ollie_mb.model.Model`."""
    from .model import coordinate_kinds

    return coordinate_kinds(model.pinocchio)


def impulse_unit(kind: str) -> str:
    return "N s" if kind == "prismatic" else "N m s"


def position_unit(kind: str) -> str:
    return "m" if kind == "prismatic" else "rad"


def kinetic_energy(sym, q, v) -> float:
    """``v^T M(q) v / 2`` (J), ``M`` the mass matrix of ``sym`` (a numeric :class:`~ollie_mb.symbolic.SymbolicModel`)."""
    v = np.asarray(v, float)
    return float(0.5 * v @ np.asarray(sym.M(q)) @ v)


def impact_record(sym, model, q, v_minus, v_plus, points: dict[str, str], strike: str, stay: list[str],
                  contact_impulses, actuators: dict, problem, normals: dict | None = None,
                  tangential: dict | None = None, offsets: dict | None = None, touching: dict | None = None) -> dict:
    """Impulses and work of every contact and motion-controlled joint at one impact.

    ``contact_impulses``: the solution's normal impulses at ``[strike] + stay``
    (N s), or None (the guard: then the least-squares vertical impulses that
    best explain the free joints' momentum jump are used).  ``actuators``:
    ``{joint: (ImpactActuator, declared)}``; ``problem`` (a :class:`~ollie_mb.problem.HybridProblem`)
    gives the joints' limits.  ``normals``: point -> its surface's unit normal (default +z);
    ``tangential``: point -> the world tangential impulse (N s, 3-vector) friction gives there; ``offsets``:
    point -> from its frame to where it touches (a wheel's ``-radius n``, m); ``touching``: point -> its
    (relative linear Jacobian 3 x nv, world normal) where its surface is fixed to a body.
    """
    from .transcription.impacts import impulse_bounds

    names = list(model.joint_names)
    kinds = joint_kinds(model)
    q, vm, vp = (np.asarray(x, float).ravel() for x in (q, v_minus, v_plus))
    M = np.asarray(sym.M(q), float)
    pts = [strike] + list(stay)
    from .transcription.surfaces import skew

    J6 = {p: np.asarray(sym.jacobian(points[p])(q), float).reshape(6, len(q)) for p in pts}
    Jl = {p: J6[p][:3] - (skew((offsets or {})[p]) @ J6[p][3:] if p in (offsets or {}) else 0.0) for p in pts}
    normals = dict(normals or {})
    for p, (Jr, n) in (touching or {}).items():
        Jl[p], normals[p] = np.asarray(Jr, float).reshape(3, len(q)), n
    J = np.array([np.asarray(normals.get(p, (0.0, 0.0, 1.0)), float) @ Jl[p] for p in pts]).reshape(len(pts), len(q))
    gen = M @ (vp - vm)
    tangential = {p: np.asarray(t, float) for p, t in (tangential or {}).items() if p in pts}
    if tangential:
        gen_t = sum(Jl[p].T @ t for p, t in tangential.items())
    else:
        gen_t = np.zeros(len(q))
    _, free = problem.controlled_split()  # the actuators are the motion-controlled joints
    if contact_impulses is None:
        P = np.linalg.lstsq(J[:, free].T, gen[free], rcond=None)[0]
    else:
        P = np.asarray(contact_impulses, float)
    joint = gen - J.T @ P - gen_t  # the impulse each joint's actuator (or nothing) has to give
    mean_v = 0.5 * (vm + vp)
    out_act = {}
    for n, (act, declared) in actuators.items():
        j = names.index(n)
        lo, hi = impulse_bounds(problem.joints[n], act, float(vm[j]))
        out_act[n] = {
            "law": act.law, "declared": declared, "duration_s": act.duration,
            "impulse": float(joint[j]), "impulse_unit": impulse_unit(kinds[j]),
            "impulse_bounds": [None if not np.isfinite(lo) else float(lo), None if not np.isfinite(hi) else float(hi)],
            "velocity_before": float(vm[j]), "velocity_after": float(vp[j]),
            "work_J": float(joint[j] * mean_v[j]),
        }
    for n in problem.force_controlled_joints:  # finite efforts: no impulse (what the momentum balance leaves them)
        j = names.index(n)
        out_act[n] = {"law": "effort", "declared": True, "duration_s": None, "impulse": float(joint[j]),
                      "impulse_unit": impulse_unit(kinds[j]), "impulse_bounds": [0.0, 0.0],
                      "velocity_before": float(vm[j]), "velocity_after": float(vp[j]), "work_J": float(joint[j] * mean_v[j])}
    contacts = {p: {"impulse_Ns": float(P[i]), "normal_velocity_before": float(J[i] @ vm),
                    "normal_velocity_after": float(J[i] @ vp),
                    "work_J": float(P[i] * (J[i] @ mean_v)) + (float(tangential[p] @ (Jl[p] @ mean_v)) if p in tangential else 0.0)}
                for i, p in enumerate(pts)}
    for p, t in tangential.items():
        contacts[p]["tangential_impulse_Ns"] = t.tolist()
    dK = kinetic_energy(sym, q, vp) - kinetic_energy(sym, q, vm)
    work = sum(a["work_J"] for a in out_act.values()) + sum(c["work_J"] for c in contacts.values())
    return {"actuators": out_act, "contacts": contacts,
            # what no contact and no actuator gives (the free joints' rows): 0 for Newton, not for the guard
            "unexplained_work_J": float(dK - work),
            "free_rows_residual": float(np.max(np.abs(joint[free]))) if free else 0.0}


def phase_timing(nlp, h: list[float]) -> list[dict]:
    """Per phase: duration (s), its bounds (s), ``at_bound`` (``max``, ``min`` or None) and ``bound_source``
    of the bound it sits on: ``declared`` (the phase's own ``step`` or ``duration``) or ``default`` (the
    default step bounds, :data:`ollie_mb.problem.DEFAULT_STEP`, which the schedule never wrote)."""
    out = []
    for L, hv in zip(nlp.phases, h):
        ph = nlp.problem.phases[L.index]
        lo, hi = ph.step_bounds()
        n = L.knots - 1
        dur, dlo, dhi = hv * n, lo * n, hi * n
        at = None
        if dur >= dhi * (1 - AT_BOUND_REL):
            at = "max"
        elif dur <= dlo * (1 + AT_BOUND_REL) + 1e-12:
            at = "min"
        rec = {"name": L.name, "duration_s": float(dur), "bounds_s": [float(dlo), float(dhi)], "at_bound": at}
        if at is not None:
            rec["bound_source"] = _bound_source(ph, at, lo, hi)
        out.append(rec)
    return out


def _bound_source(ph, side: str, lo: float, hi: float) -> str:
    """Whether the step bound ``lo`` (``side`` min) or ``hi`` (max) of phase ``ph`` is one it declared."""
    from .problem import DEFAULT_STEP

    if ph.step is not None:
        return "declared"
    i, v = (0, lo) if side == "min" else (1, hi)
    return "default" if v == DEFAULT_STEP[i] and not (ph.duration and ph.duration[i] / (ph.knots - 1) == v) else "declared"


def _hermite(q0, q1, v0, v1, h, s):
    """Cubic Hermite position at fractions ``s`` in [0, 1] of an interval of length ``h``."""
    s = np.asarray(s)[:, None]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1


def _joint_interval_max(q0, q1, v0, v1, h):
    """Largest value of the cubic Hermite interpolant of one coordinate over an interval, and its fraction."""
    # p(s) = a s^3 + b s^2 + c s + d
    a = 2 * q0 + h * v0 - 2 * q1 + h * v1
    b = -3 * q0 - 2 * h * v0 + 3 * q1 - h * v1
    c = h * v0
    cands = [0.0, 1.0]
    roots = np.roots([3 * a, 2 * b, c]) if abs(a) > 1e-15 or abs(b) > 1e-15 else []
    cands += [float(r.real) for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and 0 < r.real < 1]
    vals = [((a * s + b) * s + c) * s + q0 for s in cands]
    i = int(np.argmax(vals))
    return vals[i], cands[i]


def report_peaks(problem, model, sym, t, phase_names, q, v, samples: int = 24) -> dict:
    """The true peak of every report quantity that is a position at a knot.

    ``{name: {value_at_knot, requested, peak, t_peak, phase_peak, unit, knot}}``;
    ``requested`` is the value a knot constraint on the same quantity at the same
    knot imposes (None when none does).  ``problem``: a :class:`~ollie_mb.problem.HybridProblem`.
    """
    names = list(model.joint_names)
    kinds = joint_kinds(model)
    t, q, v = np.asarray(t), np.asarray(q), np.asarray(v)
    out = {}
    for name, item in problem.report.items():
        r = item.quantity
        if item.phase_start is not None or r.derivative:
            continue
        k = problem.knot(item.at)
        if r.joint is not None:
            j = names.index(r.joint)
            unit = position_unit(kinds[j])

            def value_at(qq, j=j):
                return qq[:, j]
        else:
            ax = "xyz".index(r.axis)
            unit = "m"
            fn = sym.position(r.frame)

            def value_at(qq, fn=fn, ax=ax):
                return np.array([float(np.asarray(fn(x)).ravel()[ax]) for x in qq])
        knots = value_at(q)
        i0 = int(np.argmax(knots))
        best, tb, pb = float(knots[i0]), float(t[i0]), phase_names[i0]
        for i in range(len(t) - 1):
            if phase_names[i] != phase_names[i + 1]:
                continue
            h = t[i + 1] - t[i]
            if h <= 0:
                continue
            if r.joint is not None:
                val, s = _joint_interval_max(q[i, j], q[i + 1, j], v[i, j], v[i + 1, j], h)
            else:
                ss = np.linspace(0, 1, samples + 1)
                vals = value_at(_hermite(q[i], q[i + 1], v[i], v[i + 1], h, ss))
                m = int(np.argmax(vals))
                val, s = float(vals[m]), float(ss[m])
            if val > best:
                best, tb, pb = float(val), float(t[i] + s * h), phase_names[i]
        requested = None
        for c in problem.constraints:
            cq = c.quantity
            if c.equals is None or cq.derivative or problem.knot(c.at) != k:
                continue
            if (r.joint is not None and cq.joint == r.joint) or (r.frame is not None and cq.frame == r.frame and cq.axis == r.axis):
                requested = float(c.equals)
        out[name] = {"knot": int(k), "value_at_knot": float(knots[k]), "requested": requested, "peak": best,
                     "t_peak_s": tb, "phase_peak": pb, "t_knot_s": float(t[k]), "unit": unit}
    return out
