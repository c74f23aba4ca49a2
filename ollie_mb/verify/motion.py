"""Motion: does the model, driven by the written controls, move as the written knots say?"""

from __future__ import annotations

import numpy as np

from ..numeric import nanmax
from .evidence import Evidence, Findings


def phase_motion(ev: Evidence, i: int, found: Findings) -> dict:
    """The record of phase ``i``'s motion: the open-loop re-simulation's error against the written knots
    (mm, mrad; per joint, at the end and the largest), the one-step errors (each interval from its written
    first knot: the transcription's local error) and, where the phase was shadowed, the shadowing start.
    A phase judged open-loop fails when its error exceeds the tolerances; a re-simulation that failed fails."""
    ph, sim = ev.problem.phases[i], ev.R["phases"][i]
    ks, n, per_joint = sim["knots"], len(ev.names), ev.per_joint
    where = f"phase {ph.name}"
    Sw = np.hstack([ev.Qw[ks], ev.Vw[ks]])
    err = (sim["plain"] - Sw) * 1000.0
    if sim["failure"]:
        found.add(f"{where}: the re-simulation failed {sim['failure']}")
    one_step = sim["defects"]
    item = {
        "name": ph.name, "knots": int(len(ks)), "first_knot": int(ks[0]),
        "t0": float(ev.traj.t[ks[0]]), "duration_s": float(ev.traj.t[ks[-1]] - ev.traj.t[ks[0]]),
        "contacts": list(ph.contacts),
        "units": dict(zip(ev.names, ev.units)),
        "state_error_end": per_joint(err[-1, :n]),
        "state_error_max": per_joint(nanmax(np.abs(err[:, :n]), axis=0)),
        "velocity_error_end": per_joint(err[-1, n:]),
        "velocity_error_max": per_joint(nanmax(np.abs(err[:, n:]), axis=0)),
        "one_step_error_max": per_joint(nanmax(np.abs(one_step[:, :n]), axis=0) * 1000 if len(ks) > 1 else np.zeros(n)),
        "one_step_velocity_error_max": per_joint(nanmax(np.abs(one_step[:, n:]), axis=0) * 1000 if len(ks) > 1
                                                 else np.zeros(n)),
        "judged_by": sim["judged_by"],
    }
    if sim["shadow"] is not None:
        item["shadow"] = _shadow_record(ev, sim, Sw)
    if sim["judged_by"] == "open-loop":
        bad = [f"{j} by {item['state_error_max'][j]:.3g} {ev.units[k]} (tol {ev.pos_tol[k]:g})"
               for k, j in enumerate(ev.names) if item["state_error_max"][j] > ev.pos_tol[k]]
        bad += [f"{j}_dot by {item['velocity_error_max'][j]:.3g} {ev.units[k]}/s (tol {ev.vel_tol[k]:g})"
                for k, j in enumerate(ev.names) if item["velocity_error_max"][j] > ev.vel_tol[k]]
        found.flag(bool(bad), f"{where}: the re-simulation from the phase's first knot deviates: {', '.join(bad)}"
                   + shadow_note(item))
    return item


def _shadow_record(ev: Evidence, sim: dict, Sw) -> dict:
    """The shadowing start's record: its correction of the first knot (mm, mrad; per second for velocities),
    the normalized errors (1 = the tolerance) and, when it judged the phase, its error against the knots."""
    sh, n, per_joint = sim["shadow"], len(ev.names), ev.per_joint
    rec = {
        "amplification": sh["amplification"],
        "correction": per_joint(sh["correction_state"][:n] * 1000),
        "velocity_correction": per_joint(sh["correction_state"][n:] * 1000),
        "normalized_error": sh["error"], "normalized_correction": sh["correction"],
        "predicted_normalized_error": sh["predicted_error"],
    }
    if sim["judged_by"] == "shadowed":
        e_sh = (sim["accepted"] - Sw) * 1000.0
        rec.update(state_error_max=per_joint(nanmax(np.abs(e_sh[:, :n]), axis=0)),
                   velocity_error_max=per_joint(nanmax(np.abs(e_sh[:, n:]), axis=0)))
    return rec


def shadow_note(item) -> str:
    """Why a phase's open-loop error is not forgiven: the shadowing search's best, appended to its problem."""
    sh = item.get("shadow")
    if not sh:
        return ""
    return (f" [open-loop amplification {sh['amplification']:.3g}; no start within the tolerances keeps the re-simulation "
            f"within them: best {sh['normalized_error']:.3g} x tol from a start {sh['normalized_correction']:.3g} x tol away; "
            f"one-step error up to {max(item['one_step_velocity_error_max'].values()):.3g} mm/s|mrad/s]")
