"""Effort limits of the motion-controlled joints, as rows at one knot (or midpoint).

- ``effort: [lo, hi]``: ``lo <= tau_j <= hi`` (N or N m, by joint type);
- ``torque_speed: {stall, free_speed}``: the motor's torque-speed line in all four
  quadrants, ``|tau_j| + stall |v_j| / free_speed <= stall`` written as four
  linear rows (``v_j`` in rad/s or m/s);
- the problem's actuator limits (:class:`~ollie_mb.problem.ActuatorLimit`): the sum of a set of joints'
  efforts, its rate of change between consecutive knots of a phase, ``(S[k+1] - S[k]) / h`` (the efforts at
  ``k + 1`` from the dynamics there, as the knot's own), and the sum of their powers ``tau_j v_j``, each
  divided by the weight ``W`` (rates by ``W`` per second) to keep the rows O(1).
"""

from __future__ import annotations

import numpy as np


def add_effort_limits(G, tau, v, joints: dict, jidx: dict, where: str) -> None:
    """Add the rows of every joint's ``effort`` and ``torque_speed`` limits to ``G`` (labels start with ``where``)."""
    for n, js in joints.items():
        j = jidx[n]
        if js.effort is not None and not js.force_controlled:  # a force-controlled joint's: its variable's bounds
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
    groups = [al for al in lay.problem.actuator_limits if al.applies(L.name)]
    if groups:
        actuator_limit_rows(lay, G, L, k, tau, groups, where)


def actuator_limit_rows(lay, G, L, k: int, tau, groups, where: str) -> None:
    """The rows of the actuator limits ``groups`` at knot ``k`` of phase ``L`` (see the module docstring)."""
    from .dynamics import knot_efforts

    W, v = lay.W, lay.Vv[k]
    tau_next = None
    for al in groups:
        idx = [(lay.jidx[n], c) for n, c in zip(al.joints, al.weights)]
        total = sum(c * tau[j] for j, c in idx)
        if al.effort is not None:
            G.add(total / W, f"{where}: effort of {al.name}", al.effort[0] / W, al.effort[1] / W)
        if al.power is not None:
            G.add(sum(c * tau[j] * v[j] for j, c in idx) / W, f"{where}: power of {al.name}", al.power[0] / W,
                  al.power[1] / W)
        if al.rate is not None and k < L.end:
            if tau_next is None:
                tau_next = knot_efforts(lay, L, k + 1)
            rate = (sum(c * tau_next[j] for j, c in idx) - total) / lay.H[k]
            G.add(rate / W, f"{where}: rate of effort of {al.name}", al.rate[0] / W, al.rate[1] / W)
