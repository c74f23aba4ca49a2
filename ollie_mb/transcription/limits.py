"""Effort limits of the motion-controlled joints, as rows at one knot (or midpoint).

- ``effort: [lo, hi]``: ``lo <= tau_j <= hi`` (N or N m, by joint type);
- ``torque_speed: {stall, free_speed}``: the motor's torque-speed line in all four
  quadrants, ``|tau_j| + stall |v_j| / free_speed <= stall`` written as four
  linear rows (``v_j`` in rad/s or m/s).
"""

from __future__ import annotations

import numpy as np


def add_effort_limits(G, tau, v, joints: dict, jidx: dict, where: str) -> None:
    """Add the rows of every joint's ``effort`` and ``torque_speed`` limits to ``G`` (labels start with ``where``)."""
    for n, js in joints.items():
        j = jidx[n]
        if js.effort is not None:
            G.add(tau[j], f"{where}: effort of {n}", js.effort[0], js.effort[1])
        if js.torque_speed is not None:
            ts = js.torque_speed
            for s1 in (1, -1):
                for s2 in (1, -1):
                    G.add(s1 * tau[j] + s2 * ts.stall * v[j] / ts.free_speed,
                          f"{where}: torque-speed limit of {n}", -np.inf, ts.stall)


def limit_rows(lay, G, L, k: int, tau) -> None:
    """Row family *limits* at knot ``k`` of phase ``L``: the ``peak_torque`` epigraph rows (when a term asks
    for it: ``|tau_j| / W <= peak``) and every controlled joint's effort and torque-speed limits."""
    where = f"phase {L.name}, knot {k - L.start}"
    if lay.peak is not None:
        names = lay.joint_names
        for j in lay.controlled:
            G.add(tau[j] / lay.W - lay.peak, f"{where}: peak torque bounds {names[j]}", -np.inf, 0.0)
            G.add(tau[j] / lay.W + lay.peak, f"{where}: peak torque bounds -{names[j]}", 0.0, np.inf)
    add_effort_limits(G, tau, lay.Vv[k], lay.problem.joints, lay.jidx, where)
