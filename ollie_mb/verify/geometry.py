"""Geometry: do active contacts stay on their surfaces and the other points above theirs (mm)?"""

from __future__ import annotations

import numpy as np

from ..numeric import nanmax, nanmin
from .evidence import Evidence, Findings


def phase_geometry(ev: Evidence, i: int, item: dict, state_ok: bool, found: Findings) -> None:
    """Each point's height above its surface, less its declared height, in phase ``i``: at the written knots
    and in the re-simulation (its knots and the samples between them; only when ``state_ok``).  An active
    contact more than ``penetration_mm`` off it, or a free point that far below it, fails."""
    ph, sim = ev.problem.phases[i], ev.R["phases"][i]
    ks, dyn, pnames, where = sim["knots"], ev.dyn, ev.points, f"phase {ph.name}"
    hvec = np.array([ev.heights[p] for p in pnames])
    zw = np.array([dyn.heights(ev.Qw[k], pnames) for k in ks]) - hvec
    zr = np.vstack([np.array([dyn.heights(ev.Qr[k], pnames) for k in ks]), sim["samples"]]) - hvec
    gap_w, gap_r, clear, pen = {}, {}, {}, {}
    ptol = ev.tol.penetration_mm
    for j, p in enumerate(pnames):
        if p in ph.contacts:
            gap_w[p] = float(nanmax(np.abs(zw[:, j]))) * 1000
            gap_r[p] = float(nanmax(np.abs(zr[:, j]))) * 1000
            found.flag(gap_w[p] > ptol,
                       f"{where}: active contact {p} is {gap_w[p]:.3g} mm off its height in the written knots (tol {ptol:g} mm)")
            found.flag(state_ok and gap_r[p] > ptol,
                       f"{where}: active contact {p} drifts {gap_r[p]:.3g} mm off its height in the re-simulation "
                       f"(tol {ptol:g} mm)")
        else:
            zmin_w, zmin_r = float(nanmin(zw[:, j])), float(nanmin(zr[:, j]))
            clear[p] = (min(zmin_w, zmin_r) if state_ok else zmin_w) * 1000
            pen[p] = max(0.0, -clear[p])
            if pen[p] > ptol:
                where_z = "written knots" if zmin_w * 1000 <= clear[p] else "re-simulation, between knots"
                found.add(f"{where}: {p} is {pen[p]:.3g} mm below its height ({where_z}; tol {ptol:g} mm)")
    item.update(contact_gap_written_mm=gap_w, contact_gap_resim_mm=gap_r, clearance_min_mm=clear,
                penetration_mm=float(max(pen.values(), default=0.0)))
