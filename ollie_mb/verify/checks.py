"""The verdicts: every check of a written trajectory against its problem, with the tolerances
(:data:`DEFAULT_TOLERANCES`; the method and the table of tolerances: :mod:`ollie_mb.verify`)."""

from __future__ import annotations

import os

import math

import numpy as np

from ..errors import InputError
from ..problem import IMPULSE_TIME  # noqa: F401 - impulses are compared in units of total weight x this time, as in the NLP
from .report import VerifyReport
from .simulate import phase_keys, SimulationFailure, _Dynamics, _joint_units, _nmax, _nmin, resimulate

DEFAULT_TOLERANCES = {
    "position_mm": 1.0,
    "angle_mrad": 1.0,
    "velocity_mm_s": 20.0,
    "angular_mrad_s": 20.0,
    "force_rel": 0.05,
    "penetration_mm": 1.0,
    "bounds": 1e-6,
    "impact_mm_s": 1.0,
}


def _tolerances(tolerances) -> dict:
    tol = dict(DEFAULT_TOLERANCES)
    for k, v in (tolerances or {}).items():
        if k not in tol:
            raise InputError(f"unknown tolerance '{k}'; known: {', '.join(tol)}")
        if v is None:
            continue
        v = float(v)
        if not math.isfinite(v) or v < 0:
            raise InputError(f"tolerance {k}: expected a number >= 0, got {v}")
        tol[k] = v
    return tol


def verify_trajectory(traj, problem=None, tolerances: dict | None = None, shadow: bool = True) -> VerifyReport:
    """Check ``traj`` against ``problem`` by re-simulation (the method: :mod:`ollie_mb.verify`).

    ``problem``: the :class:`~ollie_mb.problem.HybridProblem` (with its Model) ``traj`` solves (a
    Schedule is converted with ``to_problem()``); None: the one :func:`~ollie_mb.verify.source.problem_of`
    gives (``traj.problem``, attached by the solver, else the schedule ``solution.json`` records).

    Returns a :class:`~ollie_mb.verify.report.VerifyReport`: ``ok``, ``verdict`` (one
    line), ``problems`` (one line each), ``phases``, ``impacts``, ``transitions``,
    ``constraints``, ``report``, ``tolerances``, ``weight_N``, ``rule``
    (``.to_json()`` is the dict of ``verify --json`` and ``solution.json``'s ``verify``;
    ``.format(title)`` the text ``ollie-mb verify`` prints; ``report["ok"]`` reads a field).
    """
    from ..model import total_weight
    from ..problem import as_problem
    from .source import problem_of

    from ..trajectory import Trajectory

    if isinstance(traj, (str, os.PathLike)):  # a written result's folder
        traj = Trajectory.read(traj)
    if not isinstance(traj, Trajectory):
        raise TypeError(f"verify: expected a Trajectory (what ollie_mb.solve returns, or Trajectory.read(folder)) or a "
                        f"result folder's path; found {type(traj).__name__}")
    tol = _tolerances(tolerances)
    problem = problem_of(traj) if problem is None else as_problem(problem)
    model = problem.model
    m = model.pinocchio
    names = list(model.joint_names)
    _check_match(traj, problem)
    units = _joint_units(m)
    W = total_weight(model)
    arrays = [traj.t, traj.q, traj.v, traj.a] + list(traj.forces.values())
    if not all(np.all(np.isfinite(np.asarray(x, float))) for x in arrays):
        from ..trajectory import _jsonable

        problem = "the trajectory holds NaN or infinite values"
        return VerifyReport.from_json(_jsonable({
            "ok": False, "verdict": f"FAIL (1 problem): {problem}", "summary": "", "problems": [problem],
            "rule": traj.rule, "weight_N": W, "tolerances": tol, "phases": [], "impacts": [],
            "transitions": [], "constraints": [], "report": {}}))
    heights = {p: float(pt.height) for p, pt in problem.contacts.items()}
    pos_tol = [tol["position_mm"] if u == "mm" else tol["angle_mrad"] for u in units]
    vel_tol = [tol["velocity_mm_s"] if u == "mm" else tol["angular_mrad_s"] for u in units]
    btol = tol["bounds"]
    imp_tol = tol["force_rel"] * W * IMPULSE_TIME

    weights = 1.0 / np.maximum(np.array(pos_tol + vel_tol) / 1000.0, 1e-15)
    R = resimulate(traj, problem, weights=weights, shadow=shadow)
    dyn: _Dynamics = R["dyn"]
    Qw, Vw, Aw = R["q_written"], R["v_written"], R["a_written"]
    # the written controls at each knot: the motion-controlled joints' accelerations, then the force-controlled
    # joints' efforts (what _Dynamics.solve takes)
    Cw = np.hstack([Aw[:, R["controlled"]], R["u_written"]])
    Qr, Vr = R["q"], R["v"]
    pnames = R["points"]
    controlled = R["controlled"]
    n = len(names)
    problems: list[str] = []

    def flag(cond, text):
        if cond:
            problems.append(text)
        return not cond

    # bounds per joint
    jb = {}
    for jn, js in problem.joints.items():
        jb[model.joint_index(jn)] = js

    def per_joint(arr):
        return {j: float(arr[i]) for i, j in enumerate(names)}

    phases = []
    for pi_, ph in enumerate(problem.phases):
        sim = R["phases"][pi_]
        ks = sim["knots"]
        where = f"phase {ph.name}"
        nprob = len(problems)
        Sw = np.hstack([Qw[ks], Vw[ks]])
        err = (sim["plain"] - Sw) * 1000.0
        if sim["failure"]:
            problems.append(f"{where}: the re-simulation failed {sim['failure']}")
        item = {
            "name": ph.name, "knots": int(len(ks)), "first_knot": int(ks[0]),
            "t0": float(traj.t[ks[0]]), "duration_s": float(traj.t[ks[-1]] - traj.t[ks[0]]),
            "contacts": list(ph.contacts),
            "units": dict(zip(names, units)),
            # the open-loop re-simulation from the phase's first written knot
            "state_error_end": per_joint(err[-1, :n]),
            "state_error_max": per_joint(_nmax(np.abs(err[:, :n]), axis=0)),
            "velocity_error_end": per_joint(err[-1, n:]),
            "velocity_error_max": per_joint(_nmax(np.abs(err[:, n:]), axis=0)),
            # each interval re-simulated from its written first knot (the transcription's local error)
            "one_step_error_max": per_joint(_nmax(np.abs(sim["defects"][:, :n]), axis=0) * 1000 if len(ks) > 1 else np.zeros(n)),
            "one_step_velocity_error_max": per_joint(_nmax(np.abs(sim["defects"][:, n:]), axis=0) * 1000 if len(ks) > 1 else np.zeros(n)),
            "judged_by": sim["judged_by"],
        }
        sh = sim["shadow"]
        if sh is not None:
            e_sh = (sim["accepted"] - Sw) * 1000.0 if sim["judged_by"] == "shadowed" else None
            item["shadow"] = {
                "amplification": sh["amplification"],
                "correction": per_joint(sh["correction_state"][:n] * 1000),
                "velocity_correction": per_joint(sh["correction_state"][n:] * 1000),
                "normalized_error": sh["error"], "normalized_correction": sh["correction"],
                "predicted_normalized_error": sh["predicted_error"],
            }
            if e_sh is not None:
                item["shadow"].update(state_error_max=per_joint(_nmax(np.abs(e_sh[:, :n]), axis=0)),
                                      velocity_error_max=per_joint(_nmax(np.abs(e_sh[:, n:]), axis=0)))
        if sim["judged_by"] == "open-loop":
            bad = [f"{j} by {item['state_error_max'][j]:.3g} {units[i]} (tol {pos_tol[i]:g})"
                   for i, j in enumerate(names) if item["state_error_max"][j] > pos_tol[i]]
            bad += [f"{j}_dot by {item['velocity_error_max'][j]:.3g} {units[i]}/s (tol {vel_tol[i]:g})"
                    for i, j in enumerate(names) if item["velocity_error_max"][j] > vel_tol[i]]
            flag(bool(bad), f"{where}: the re-simulation from the phase's first knot deviates: {', '.join(bad)}" + _shadow_note(item))

        # the re-simulation is trusted for forces and geometry only when it stays within the tolerances;
        # otherwise the forces are those the written knot states need, and only the written geometry counts
        state_ok = len(problems) == nprob and not sim["failure"]
        item["state_ok"] = state_ok

        # forces
        ferr, frel, fmin_r, fmin_w, fwritten_max, frel_state, frel_mean = {}, {}, {}, {}, {}, {}, {}
        for p in pnames:
            written = traj.forces.get(p)
            wr = np.zeros(len(ks)) if written is None else np.asarray(written)[ks]
            if p in ph.contacts:
                if written is None:
                    problems.append(f"{where}: trajectory.csv has no force column R_{p} for active contact {p}")
                    continue
                fw_state = np.array([_force_at(dyn, Qw[k], Vw[k], Cw[k], phase_keys(dyn, ph), p) for k in ks])
                rs = R["forces"][p][ks] if state_ok else fw_state
                src = "re-simulated" if state_ok else "needed by the written state"
                err = np.abs(rs - wr)
                ferr[p] = float(_nmax(err))
                frel[p] = ferr[p] / W
                fmin_r[p] = float(_nmin(rs))
                fmin_w[p] = float(_nmin(wr))
                fwritten_max[p] = float(_nmax(wr))
                i_worst = int(np.nanargmax(err)) if np.any(np.isfinite(err)) else 0
                kk = int(ks[i_worst])
                # averaged over each interval (as the trapezoidal rule uses them)
                mean_err = np.abs(0.5 * (rs[1:] + rs[:-1]) - 0.5 * (wr[1:] + wr[:-1])) if len(ks) > 1 else np.zeros(1)
                frel_state[p] = float(_nmax(np.abs(fw_state - wr))) / W
                frel_mean[p] = float(_nmax(mean_err)) / W
                note = ""
                if frel[p] > tol["force_rel"] and kk == ks[-1] and traj.rule == "euler":
                    note = ("; at the phase's last knot, whose acceleration and force the euler rule does not tie to the "
                            "motion (v_{k+1} = v_k + h a_k never uses them)")
                elif frel[p] > tol["force_rel"] and frel_mean[p] <= tol["force_rel"] and len(ks) > 2:
                    alt = np.diff(np.sign(np.diff(wr - rs)))
                    if np.mean(alt != 0) > 0.5:
                        note = (f"; it alternates from knot to knot (checkerboard): the interval means agree within "
                                f"{100 * frel_mean[p]:.2g}%")
                flag(frel[p] > tol["force_rel"],
                     f"{where}: force {p} differs from the one {src} by {ferr[p]:.4g} N = {100 * frel[p]:.3g}% of the weight "
                     f"at knot {kk} (written {wr[i_worst]:.4g} N, {src} {rs[i_worst]:.4g} N; tol {100 * tol['force_rel']:g}%)"
                     + note)
                pulls = problem.contacts[p].bilateral  # declared: it may pull
                flag(not pulls and fmin_w[p] < -btol * W, f"{where}: written force {p} is negative ({fmin_w[p]:.4g} N)")
                flag(not pulls and fmin_r[p] < -tol["force_rel"] * W,
                     f"{where}: the ground would have to pull at {p} (force {src} {fmin_r[p]:.4g} N)")
                if ph.friction_of(p).law != "frictionless":
                    _check_friction(dyn, traj, ph, p, ks, R, Qr if state_ok else Qw, Vr if state_ok else Vw,
                                    rs if state_ok else fw_state, src, state_ok, W, tol, item, flag, where,
                                    keys=phase_keys(dyn, ph), Cw=Cw, Qw=Qw, Vw=Vw)
            elif written is not None:
                mx = float(_nmax(np.abs(wr)))
                flag(mx > btol * W, f"{where}: force {p} is {mx:.4g} N but {p} is not a contact of the phase")
        item.update(force_reference="re-simulation" if state_ok else "written states",
                    force_error_max_N=ferr, force_error_rel=frel, force_min_resim_N=fmin_r, force_min_written_N=fmin_w,
                    force_max_written_N=fwritten_max, force_error_at_written_state_rel=frel_state,
                    force_error_interval_mean_rel=frel_mean)

        # geometry: written knots and re-simulated samples (knots + between)
        hvec = np.array([heights[p] for p in pnames])
        zw = np.array([dyn.heights(Qw[k], pnames) for k in ks]) - hvec
        zr = np.vstack([np.array([dyn.heights(Qr[k], pnames) for k in ks]), sim["samples"]]) - hvec
        gap_w, gap_r, clear, pen = {}, {}, {}, {}
        ptol = tol["penetration_mm"]
        for i, p in enumerate(pnames):
            if p in ph.contacts:
                gap_w[p] = float(_nmax(np.abs(zw[:, i]))) * 1000
                gap_r[p] = float(_nmax(np.abs(zr[:, i]))) * 1000
                flag(gap_w[p] > ptol, f"{where}: active contact {p} is {gap_w[p]:.3g} mm off its height in the written knots (tol {ptol:g} mm)")
                flag(state_ok and gap_r[p] > ptol,
                     f"{where}: active contact {p} drifts {gap_r[p]:.3g} mm off its height in the re-simulation (tol {ptol:g} mm)")
            else:
                zmin_w, zmin_r = float(_nmin(zw[:, i])), float(_nmin(zr[:, i]))
                clear[p] = (min(zmin_w, zmin_r) if state_ok else zmin_w) * 1000
                pen[p] = max(0.0, -clear[p])
                if pen[p] > ptol:
                    where_z = "written knots" if zmin_w * 1000 <= clear[p] else "re-simulation, between knots"
                    problems.append(f"{where}: {p} is {pen[p]:.3g} mm below its height ({where_z}; tol {ptol:g} mm)")
        item.update(contact_gap_written_mm=gap_w, contact_gap_resim_mm=gap_r, clearance_min_mm=clear,
                    penetration_mm=float(max(pen.values(), default=0.0)))

        # bounds of the written knots
        viol = []
        for j, js in jb.items():
            jn = names[j]
            for kind, arr in (("position", Qw), ("velocity", Vw), ("acceleration", Aw)):
                rng = getattr(js, kind)
                if rng is None or (kind == "acceleration" and j not in controlled):
                    continue
                vals = arr[ks, j]
                over = np.maximum(rng[0] - vals, vals - rng[1])
                worst = int(np.argmax(over))
                if over[worst] > btol:
                    sym = {"position": jn, "velocity": f"{jn}_dot", "acceleration": f"{jn}_ddot"}[kind]
                    viol.append(float(over[worst]))
                    problems.append(f"{where}: bound broken: {sym} = {vals[worst]:.6g} at knot {int(ks[worst])} outside "
                                    f"[{rng[0]:.6g}, {rng[1]:.6g}] by {over[worst]:.3g}")
        dur = item["duration_s"]
        if ph.duration is not None:
            # the NLP bounds each of the phase's K - 1 steps, each within the bounds' tolerance: their sum, the
            # duration, may be off by K - 1 times it (150 steps a hair over 1 s / 150 each are a correct optimum)
            dtol = btol * max(1, len(ks) - 1)
            over = max(ph.duration[0] - dur, dur - ph.duration[1])
            if over > dtol:
                viol.append(float(over))
                problems.append(f"{where}: duration {dur:.9g} s outside [{ph.duration[0]:g}, {ph.duration[1]:g}] s by "
                                f"{over:.3g} s (tol {dtol:.3g} s: {btol:g} per step)")
        for c in ph.contacts:  # where on its surface an active contact may touch
            rng = problem.contacts[c].along
            if rng is None:
                continue
            alongs = np.array([dyn.along(Qw[k], c) for k in ks])
            over = float(np.max(np.maximum(rng[0] - alongs, alongs - rng[1]))) if len(ks) else 0.0
            if over > btol:
                viol.append(over)
                problems.append(f"{where}: {c} touches its surface outside its patch [{rng[0]:.6g}, {rng[1]:.6g}] m by "
                                f"{over:.3g} m")
        for jn, (lo, hi) in ph.position.items():  # the phase's own position bounds
            vals = Qw[ks, model.joint_index(jn)]
            over = float(np.max(np.maximum(lo - vals, vals - hi))) if len(ks) else 0.0
            if over > btol:
                viol.append(over)
                problems.append(f"{where}: bound broken: {jn} outside the phase's [{lo:.6g}, {hi:.6g}] by {over:.3g}")
        _check_actuator_limits(problem, traj, ph, ks, Vw, model, btol * W, problems, item, viol, where)
        steps = np.diff(traj.t[ks])
        if len(steps) and np.ptp(steps) > 1e-9 * max(1.0, float(np.max(steps))):
            problems.append(f"{where}: time steps are not uniform (from {np.min(steps):.6g} to {np.max(steps):.6g} s)")
        if len(steps) and np.min(steps) <= 0:
            problems.append(f"{where}: time does not increase within the phase")
        item["bound_violation_max"] = float(max(viol, default=0.0))
        item["peak_effort_resim"] = {names[j]: float(_nmax(np.abs(R["tau"][ks, j]))) for j in controlled}
        item["problems"] = problems[nprob:]
        item["ok"] = len(problems) == nprob
        phases.append(item)

    # --- transitions -----------------------------------------------------------
    impacts, transitions = [], []
    starts = [traj.phase_slice(ph.name).start for ph in problem.phases]
    for i, ph in enumerate(problem.phases[1:], start=1):
        s = starts[i]
        e = s - 1
        prev = problem.phases[i - 1]
        where = f"entering {ph.name}"
        nprob = len(problems)
        jump = (Qw[s] - Qw[e]) * 1000
        event = problem.event(i)
        td = event.impact
        lifts = list(event.liftoffs)
        stay = problem.held_through(i)  # the contacts that stay, then those landing with the striking point
        item = {"phase": ph.name, "knot": int(s), "t": float(traj.t[s]),
                "position_jump": {j: float(jump[k]) for k, j in enumerate(names)}}
        for k, j in enumerate(names):
            flag(abs(jump[k]) > pos_tol[k], f"{where}: {j} jumps by {jump[k]:+.4g} {units[k]} between knots {e} and {s} (they share q)")
        flag(abs(traj.t[s] - traj.t[e]) > 1e-9, f"{where}: time jumps between knots {e} and {s}")
        for c in lifts:
            fw = float(traj.forces[c][e]) if c in traj.forces else 0.0
            fr = float(R["forces"][c][e])
            fn = _force_at(dyn, Qw[e], Vw[e], Cw[e], phase_keys(dyn, prev), c)
            item.setdefault("liftoff", {})[c] = {"force_written_N": fw, "force_resim_N": fr, "force_needed_N": fn}
            if td is None:
                # a smooth lift-off: the ground's push has gone to zero (an impact's impulse may lift a contact
                # whose force before is not zero, so that case is judged by the velocity after instead)
                flag(not abs(fn) <= tol["force_rel"] * W,
                     f"{where}: {c} lifts off while the written state still needs {fn:.4g} N from the ground "
                     f"(tol {100 * tol['force_rel']:g}% of the weight)")
        q = Qw[s]
        vm, vp = Vw[e], Vw[s]
        if td is None:
            dv = (vp - vm) * 1000
            item["velocity_jump"] = {j: float(dv[k]) for k, j in enumerate(names)}
            for k, j in enumerate(names):
                flag(abs(dv[k]) > tol["impact_mm_s"], f"{where}: {j}_dot jumps by {dv[k]:+.4g} {units[k]}/s without an impact")
            item["problems"] = problems[nprob:]
            item["ok"] = len(problems) == nprob
            transitions.append(item)
            continue
        strike = td.touchdown
        zs = float(dyn.heights(q, [strike])[0] - heights[strike]) * 1000
        vz_minus = float(dyn.jz(q, [strike])[0] @ vm)
        item.update(touchdown=strike, law=td.law, restitution=td.restitution, strike_height_mm=zs,
                    approach_velocity=vz_minus)
        flag(abs(zs) > tol["penetration_mm"], f"{where}: {strike} is {zs:+.3g} mm from its height at the impact")
        for c in td.together:  # the points landing with it
            zc = float(dyn.heights(q, [c])[0] - heights[c]) * 1000
            item.setdefault("together_height_mm", {})[c] = zc
            flag(abs(zc) > tol["penetration_mm"], f"{where}: {c} (landing with {strike}) is {zc:+.3g} mm from its height at the impact")
        flag(vz_minus > tol["impact_mm_s"] / 1000, f"{where}: {strike} moves away from the ground before the impact ({vz_minus:+.4g} m/s)")
        from ..problem import impact_friction_of

        laws = {c: impact_friction_of(ph, td, c) for c in [strike] + stay}  # their laws at the impact
        keys = [dyn.key(c, laws[c]) for c in [strike] + stay]
        fr_strike = laws[strike]
        if fr_strike.law == "slide":  # sliding along d through the impact: its velocity along d >= 0 at both ends
            d = dyn.surfaces[strike].slide_direction(fr_strike.direction)
            ends = {"before": dyn.slide_velocity(q, vm, strike, d), "after": dyn.slide_velocity(q, vp, strike, d)}
            item["sliding_velocity_m_s"] = ends
            for when, vt in ends.items():
                flag(vt < -tol["velocity_mm_s"] / 1000,
                     f"{where}: {strike} slides against its declared direction {[float(x) for x in np.round(d, 6)]} {when} the "
                     f"impact ({vt:+.4g} m/s): its friction impulse would push it along its slip")
        if td.law == "guard":
            jg = model.joint_index(td.joint)
            v_law = np.array(vm, float).copy()
            v_law[jg] = -td.restitution * vm[jg]
            P, resid = dyn.impulses_for(q, vm, vp, keys)
        else:
            # the declared actuator law of each motion-controlled joint (hold, free, bounded hold)
            acts = {names[j]: td.actuator(names[j])[0] for j in controlled}
            held = [j for j in controlled if acts[names[j]].law == "hold"]
            v_law, P = dyn.newton(q, vm, keys[0], keys[1:], td.restitution, held=held)
            _, resid = dyn.impulses_for(q, vm, vp, keys)
        # the part of the written jump's momentum change (free joints) no vertical ground impulse can give
        item["unproducible_momentum_Ns"] = resid
        flag(not resid <= imp_tol, f"{where}: the written velocity jump needs {resid:.4g} N s of momentum no vertical "
                                   f"ground impulse can give (tol {imp_tol:.3g} N s)")
        pts = [strike] + stay
        blocks = dyn.blocks(P, keys)
        item["impulses_Ns"] = {p: float(blocks[p][0]) for p in pts}
        rec = next((t for t in (traj.info.get("transitions") or []) if t.get("phase") == ph.name), {})
        if rec.get("impulses"):
            item["impulses_written_Ns"] = rec["impulses"]
        for p in pts:
            x = float(blocks[p][0])
            flag(not problem.contacts[p].bilateral and not x >= -btol * W * IMPULSE_TIME,
                 f"{where}: the impact needs the ground to pull at {p} (impulse {x:.4g} N s)")
            if len(blocks[p]) > 1:  # sticking after: the tangential impulse inside the cone
                mu = dyn.surfaces[p].mu
                pt = float(np.linalg.norm(blocks[p][1:]))
                item.setdefault("tangential_impulses_Ns", {})[p] = blocks[p][1:].tolist()
                flag(pt > mu * x + imp_tol, f"{where}: sticking after the impact takes a tangential impulse {pt:.4g} N s "
                                            f"at {p}, outside its friction cone (mu x normal = {mu * x:.4g} N s)")
        dlaw = (vp - v_law) * 1000
        item["velocity_error"] = {j: float(dlaw[k]) for k, j in enumerate(names)}
        item["velocity_error_max"] = float(np.max(np.abs(dlaw)))
        for k, j in enumerate(names):
            flag(abs(dlaw[k]) > tol["impact_mm_s"],
                 f"{where}: {j}_dot after the impact differs from the {td.law} law by {dlaw[k]:+.4g} {units[k]}/s (tol {tol['impact_mm_s']:g})")
        for c in lifts:
            vz = float(dyn.jz(q, [c])[0] @ vp)
            item["liftoff"][c]["velocity_after"] = vz
            flag(vz < -tol["impact_mm_s"] / 1000, f"{where}: {c} moves into the ground after the impact ({vz:+.4g} m/s)")
        # energy balance: dK = contact work + motor work (impulse on the controlled rows)
        Kb, Ka = dyn.kinetic(q, vm), dyn.kinetic(q, vp)
        Jp = dyn.force_rows(q, keys)
        M = dyn.mass(q)
        gen = M @ (vp - vm)
        contact = Jp.T @ P if len(pts) else np.zeros(len(vm))
        motor = gen - contact
        mean_v = 0.5 * (vm + vp)
        item.update(kinetic_energy_before=Kb, kinetic_energy_after=Ka,
                    contact_work=float(contact @ mean_v), motor_work=float(motor[controlled] @ mean_v[controlled]),
                    motor_impulse={names[j]: float(motor[j]) for j in controlled})
        if td.law == "newton":
            _check_actuator_impulses(problem, td, names, controlled, motor, vm, btol * W * IMPULSE_TIME, item, flag, where)
        item["problems"] = problems[nprob:]
        item["ok"] = len(problems) == nprob
        impacts.append(item)

    # --- knot constraints, initial and final conditions ------------------------
    constraints = []

    def quantity(qq, vv, x):
        if x.joint is not None:
            j = model.joint_index(x.joint)
            return float(vv[j] if x.derivative else qq[j])
        ax = "xyz".index(x.axis)
        fid = dyn.fid.get(x.frame)
        if fid is None:
            dyn.fid[x.frame] = fid = m.getFrameId(x.frame)
        dyn.pin.framesForwardKinematics(m, dyn.d, qq)
        if x.derivative:
            dyn.pin.computeJointJacobians(m, dyn.d, qq)
            Jf = dyn.pin.getFrameJacobian(m, dyn.d, fid, dyn.pin.LOCAL_WORLD_ALIGNED)
            return float(Jf[ax] @ vv)
        return float(dyn.d.oMf[fid].translation[ax])

    for i, c in enumerate(problem.constraints):
        k = problem.knot(c.at)
        what = c.quantity.label()
        val, val_r = quantity(Qw[k], Vw[k], c.quantity), quantity(Qr[k], Vr[k], c.quantity)
        lo, hi = c.lower, c.upper
        over = max(lo - val, val - hi, 0.0)
        constraints.append({"what": what, "knot": int(k), "written": val, "resim": val_r, "min": lo, "max": hi, "violation": over})
        flag(over > btol, f"constraints[{i}]: {what} = {val:.6g} at knot {k} outside [{lo:.6g}, {hi:.6g}]")
    for label, knot, b in (("initial", 0, problem.initial), ("final", len(traj.t) - 1, problem.final)):
        for kind, arr in (("position", Qw), ("velocity", Vw), ("acceleration", Aw)):
            for jn, val in getattr(b, kind).items():
                j = model.joint_index(jn)
                got = float(arr[knot, j])
                constraints.append({"what": f"{label}.{kind}.{jn}", "knot": knot, "written": got, "min": val, "max": val,
                                    "violation": abs(got - val)})
                flag(abs(got - val) > btol, f"{label} {kind} of {jn} is {got:.6g}, the schedule says {val:.6g}")

    # --- report items (apex ...) on the re-simulation ---------------------------
    report = {}
    for name, r in problem.report.items():
        if r.phase_start is not None or r.at is None:
            continue
        k = problem.knot(r.at)
        wv, rv = quantity(Qw[k], Vw[k], r.quantity), quantity(Qr[k], Vr[k], r.quantity)
        report[name] = {"knot": int(k), "written": wv, "resim": rv, "error": rv - wv}

    ok = not problems
    summary = _summary(phases, impacts, tol, W)
    if ok:
        verdict = f"PASS: {summary}"
    else:
        first = problems[0].split(" [open-loop amplification")[0]
        verdict = f"FAIL ({len(problems)} problem{'s' if len(problems) > 1 else ''}): {first}" + (
            f"; and {len(problems) - 1} more" if len(problems) > 1 else "")
    from ..trajectory import _jsonable

    return VerifyReport.from_json(_jsonable({
        "ok": ok,
        "verdict": verdict,
        "summary": summary,
        "problems": problems,
        "rule": traj.rule,
        "weight_N": W,
        "tolerances": tol,
        "phases": phases,
        "impacts": impacts,
        "transitions": transitions,
        "constraints": constraints,
        "report": report,
    }))


def _check_actuator_limits(problem, traj, ph, ks, Vw, model, tol, problems, item, viol, where) -> None:
    """The written efforts of phase ``ph`` against the force-controlled joints' effort bounds and the problem's
    actuator limits (the sum of efforts, its rate between consecutive knots, the sum of powers; ``tol`` in N,
    the rate's per second of the phase's step, the power's per m/s)."""
    ks = np.asarray(ks)
    if not len(ks):
        return
    eff = traj.efforts
    for n in problem.force_controlled_joints:
        r = problem.joints[n].effort
        if r is None or n not in eff:
            continue
        vals = np.asarray(eff[n])[ks]
        over = float(np.max(np.maximum(r[0] - vals, vals - r[1])))
        if over > tol:
            viol.append(over)
            problems.append(f"{where}: effort of {n} outside [{r[0]:.6g}, {r[1]:.6g}] N by {over:.3g}")
    h = np.diff(traj.t[ks])
    for al in problem.actuator_limits:
        if not al.applies(ph.name) or not all(n in eff for n in al.joints):
            continue
        S = sum(c * np.asarray(eff[n])[ks] for n, c in zip(al.joints, al.weights))
        P = sum(c * np.asarray(eff[n])[ks] * Vw[ks, model.joint_index(n)] for n, c in zip(al.joints, al.weights))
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
                problems.append(f"{where}: the {kind} of {al.name} leaves [{rng[0]:.6g}, {rng[1]:.6g}] {unit} by {over:.3g}")


def _check_actuator_impulses(problem, td, names, controlled, motor, vm, slack, item, flag, where) -> None:
    """Each motion-controlled joint's impulse at an impact against its declared law: zero when free,
    within effort limit x duration for a bounded hold (``motor``: the joint rows of M dv - J^T P)."""
    from ..transcription.impacts import impulse_bounds

    law = {}
    for j in controlled:
        n = names[j]
        act, declared = td.actuator(n)
        lo, hi = impulse_bounds(problem.joints[n], act, float(vm[j]))
        x = float(motor[j])
        law[n] = {"law": act.law, "declared": declared, "duration_s": act.duration, "impulse": x,
                  "bounds": [lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None]}
        if act.law == "free":
            flag(not abs(x) <= slack, f"{where}: {n} is free at the impact but takes an impulse of {x:+.4g} (tol {slack:.3g})")
        elif not (lo - slack <= x <= hi + slack):
            flag(True, f"{where}: {n}'s impulse {x:+.4g} is outside its declared bound [{lo:.4g}, {hi:.4g}] "
                       f"(effort limit x {act.duration:g} s)")
    item["actuators"] = law


def _check_friction(dyn, traj, ph, p, ks, R, Qs, Vs, fn, src, state_ok, W, tol, item, flag, where, keys, Cw,
                    Qw, Vw) -> None:
    """Contact ``p``'s friction in phase ``ph``: the tangential force (re-simulated, or needed by the written
    states) against the written one, within the cone where it sticks; the sliding velocity along the declared
    direction where it slides (a stuck point whose force leaves the cone, or a sliding one that moves against
    its direction, is a failure)."""
    s, fr = dyn.surfaces[p], ph.friction_of(p)
    m = s.tangents.shape[1]
    written = np.asarray(traj.tangential.get(p, np.zeros((len(traj.t), m))))[ks]
    if state_ok:
        ft = R["tangential"][p][ks]
    else:
        ft = np.array([_tangential_at(dyn, Qw[k], Vw[k], Cw[k], keys, ph, p) for k in ks])
    err = float(_nmax(np.abs(ft - written))) if len(ks) else 0.0
    item.setdefault("tangential_force_error_rel", {})[p] = err / W
    flag(err > tol["force_rel"] * W, f"{where}: tangential force {p} differs from the one {src} by {err:.4g} N = "
                                     f"{100 * err / W:.3g}% of the weight (tol {100 * tol['force_rel']:g}%)")
    if fr.law == "stick":
        over = np.linalg.norm(ft, axis=1) - s.mu * np.asarray(fn)
        worst = int(np.nanargmax(over)) if len(over) else 0
        item.setdefault("cone_margin_min_N", {})[p] = float(-over[worst]) if len(over) else 0.0
        flag(len(over) and over[worst] > tol["force_rel"] * W,
             f"{where}: {p} sticks with a force outside its friction cone at knot {int(ks[worst])} (|f_t| "
             f"{np.linalg.norm(ft[worst]):.4g} N > mu f_n {s.mu * fn[worst]:.4g} N, {src}): it would slide")
    else:
        d = s.slide_direction(fr.direction)
        vt = np.array([dyn.slide_velocity(Qs[k], Vs[k], p, d) for k in ks])
        item.setdefault("sliding_velocity_min_m_s", {})[p] = float(_nmin(vt))
        flag(_nmin(vt) < -tol["velocity_mm_s"] / 1000, f"{where}: {p} slides against its declared direction "
                                                      f"({_nmin(vt):+.4g} m/s along {np.round(d, 6).tolist()})")


def _tangential_at(dyn, q, v, a_c, keys, ph, point):
    from .simulate import tangential_of

    try:
        return tangential_of(dyn, ph, point, dyn.blocks(dyn.solve(q, v, a_c, keys)[1], keys)[point])
    except SimulationFailure:
        return np.full(dyn.surfaces[point].tangents.shape[1], np.nan)


def _force_at(dyn, q, v, a_c, keys, point) -> float:
    """The normal force (N) at ``point`` that the state needs, with the contact keys ``keys`` active."""
    try:
        return dyn.normal_of(dyn.solve(q, v, a_c, keys)[1], keys, point)
    except SimulationFailure:
        return float("nan")


def _shadow_note(item) -> str:
    sh = item.get("shadow")
    if not sh:
        return ""
    return (f" [open-loop amplification {sh['amplification']:.3g}; no start within the tolerances keeps the re-simulation "
            f"within them: best {sh['normalized_error']:.3g} x tol from a start {sh['normalized_correction']:.3g} x tol away; "
            f"one-step error up to {max(item['one_step_velocity_error_max'].values()):.3g} mm/s|mrad/s]")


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
