"""Forces: are the written contact forces the ones the motion needs, pushing (not pulling), and within
friction's law?  Forces in N, relative errors as fractions of the model's total weight ``W``."""

from __future__ import annotations

import numpy as np

from ..numeric import nanmax, nanmin
from .evidence import Evidence, Findings


def phase_forces(ev: Evidence, i: int, item: dict, state_ok: bool, found: Findings) -> None:
    """Each point's written force in phase ``i`` against the re-simulated one (``state_ok``: the re-simulation
    stayed within the tolerances) or else the one the written state needs; a point that is not a contact of
    the phase must carry none.  Adds the phase's force figures to ``item``."""
    ph, ks = ev.problem.phases[i], ev.R["phases"][i]["knots"]
    fig = {k: {} for k in ("force_error_max_N", "force_error_rel", "force_min_resim_N", "force_min_written_N",
                           "force_max_written_N", "force_error_at_written_state_rel", "force_error_interval_mean_rel")}
    for p in ev.points:
        written = ev.traj.forces.get(p)
        wr = np.zeros(len(ks)) if written is None else np.asarray(written)[ks]
        if p in ph.contacts:
            if written is None:
                found.add(f"phase {ph.name}: trajectory.csv has no force column R_{p} for active contact {p}")
                continue
            _contact_force(ev, ph, ks, p, wr, item, state_ok, fig, found)
        elif written is not None:
            mx = float(nanmax(np.abs(wr)))
            found.flag(mx > ev.btol * ev.W, f"phase {ph.name}: force {p} is {mx:.4g} N but {p} is not a contact of the phase")
    item.update(force_reference="re-simulation" if state_ok else "written states", **fig)


def _contact_force(ev: Evidence, ph, ks, p: str, wr, item: dict, state_ok: bool, fig: dict, found: Findings) -> None:
    """Active contact ``p``'s written force ``wr`` (at knots ``ks``) against the reference force, its sign, and
    its friction law; the worst knot is named, and a checkerboard (alternating) error is told apart."""
    where, W, tol = f"phase {ph.name}", ev.W, ev.tol.force_rel
    keys = ev.keys(ph)
    fw_state = np.array([ev.force_needed(k, keys, p) for k in ks])
    rs = ev.R["forces"][p][ks] if state_ok else fw_state
    src = "re-simulated" if state_ok else "needed by the written state"
    err = np.abs(rs - wr)
    ferr = fig["force_error_max_N"][p] = float(nanmax(err))
    frel = fig["force_error_rel"][p] = ferr / W
    fmin_r = fig["force_min_resim_N"][p] = float(nanmin(rs))
    fmin_w = fig["force_min_written_N"][p] = float(nanmin(wr))
    fig["force_max_written_N"][p] = float(nanmax(wr))
    i_worst = int(np.nanargmax(err)) if np.any(np.isfinite(err)) else 0
    kk = int(ks[i_worst])
    # averaged over each interval (as the trapezoidal rule uses them)
    mean_err = np.abs(0.5 * (rs[1:] + rs[:-1]) - 0.5 * (wr[1:] + wr[:-1])) if len(ks) > 1 else np.zeros(1)
    fig["force_error_at_written_state_rel"][p] = float(nanmax(np.abs(fw_state - wr))) / W
    frel_mean = fig["force_error_interval_mean_rel"][p] = float(nanmax(mean_err)) / W
    note = ""
    if frel > tol and kk == ks[-1] and ev.traj.rule == "euler":
        note = ("; at the phase's last knot, whose acceleration and force the euler rule does not tie to the "
                "motion (v_{k+1} = v_k + h a_k never uses them)")
    elif frel > tol and frel_mean <= tol and len(ks) > 2:
        alt = np.diff(np.sign(np.diff(wr - rs)))
        if np.mean(alt != 0) > 0.5:
            note = f"; it alternates from knot to knot (checkerboard): the interval means agree within {100 * frel_mean:.2g}%"
    found.flag(frel > tol,
               f"{where}: force {p} differs from the one {src} by {ferr:.4g} N = {100 * frel:.3g}% of the weight "
               f"at knot {kk} (written {wr[i_worst]:.4g} N, {src} {rs[i_worst]:.4g} N; tol {100 * tol:g}%)" + note)
    pulls = ev.problem.contacts[p].bilateral  # declared: it may pull
    found.flag(not pulls and fmin_w < -ev.btol * W, f"{where}: written force {p} is negative ({fmin_w:.4g} N)")
    found.flag(not pulls and fmin_r < -tol * W, f"{where}: the ground would have to pull at {p} (force {src} {fmin_r:.4g} N)")
    if ph.friction_of(p).law != "frictionless":
        friction(ev, ph, p, ks, rs if state_ok else fw_state, src, state_ok, item, found)


def friction(ev: Evidence, ph, p: str, ks, fn, src: str, state_ok: bool, item: dict, found: Findings) -> None:
    """Contact ``p``'s friction in phase ``ph``: the tangential force (re-simulated, or needed by the written
    states) against the written one, within the cone where it sticks; the sliding velocity along the declared
    direction where it slides (a stuck point whose force leaves the cone, or a sliding one that moves against
    its direction, is a failure).  ``fn``: its normal force at the knots ``ks`` (N)."""
    dyn, where, W, tol = ev.dyn, f"phase {ph.name}", ev.W, ev.tol
    s, fr = dyn.surfaces[p], ph.friction_of(p)
    written = np.asarray(ev.traj.tangential.get(p, np.zeros((len(ev.traj.t), s.tangents.shape[1]))))[ks]
    if state_ok:
        ft = ev.R["tangential"][p][ks]
    else:
        keys = ev.keys(ph)
        ft = np.array([_tangential_at(ev, k, keys, ph, p) for k in ks])
    err = float(nanmax(np.abs(ft - written))) if len(ks) else 0.0
    item.setdefault("tangential_force_error_rel", {})[p] = err / W
    found.flag(err > tol.force_rel * W, f"{where}: tangential force {p} differs from the one {src} by {err:.4g} N = "
                                        f"{100 * err / W:.3g}% of the weight (tol {100 * tol.force_rel:g}%)")
    if fr.law == "stick":
        over = np.linalg.norm(ft, axis=1) - s.mu * np.asarray(fn)
        worst = int(np.nanargmax(over)) if len(over) else 0
        item.setdefault("cone_margin_min_N", {})[p] = float(-over[worst]) if len(over) else 0.0
        found.flag(len(over) and over[worst] > tol.force_rel * W,
                   f"{where}: {p} sticks with a force outside its friction cone at knot {int(ks[worst])} (|f_t| "
                   f"{np.linalg.norm(ft[worst]):.4g} N > mu f_n {s.mu * fn[worst]:.4g} N, {src}): it would slide")
    else:
        Qs, Vs = (ev.Qr, ev.Vr) if state_ok else (ev.Qw, ev.Vw)
        d = s.slide_direction(fr.direction)
        vt = np.array([dyn.slide_velocity(Qs[k], Vs[k], p, d) for k in ks])
        item.setdefault("sliding_velocity_min_m_s", {})[p] = float(nanmin(vt))
        found.flag(nanmin(vt) < -tol.velocity_mm_s / 1000, f"{where}: {p} slides against its declared direction "
                                                           f"({nanmin(vt):+.4g} m/s along {np.round(d, 6).tolist()})")


def _tangential_at(ev: Evidence, k: int, keys, ph, point: str):
    """The tangential force (N, in the surface's tangents) that written knot ``k`` needs at ``point``."""
    from .simulate import tangential_of

    blocks = ev.multipliers_needed(k, keys)
    if blocks is None:
        return np.full(ev.dyn.surfaces[point].tangents.shape[1], np.nan)
    return tangential_of(ev.dyn, ph, point, blocks[point])
