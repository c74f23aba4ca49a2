"""The Hermite–Simpson rule (separated form): midpoint variables and rows of one interval.

Between knots ``0`` and ``1`` of a phase (step ``h``, s) the rule adds a midpoint
``m`` at ``t0 + h/2`` holding its own ``q_m, v_m, a_m`` (all joints) and the
normal force of every active contact.  The dynamics rows (free joints'
``M a + b = sum_c J_c^T f_c``), the contacts' zero normal acceleration and the
controlled joints' effort limits and the clearance of the points not in contact
hold at the midpoint as at the knots, and four
defects tie the three points:

    v_m = (v0 + v1) / 2 + h (a0 - a1) / 8          (Hermite: midpoint velocity)
    q_m = (q0 + q1) / 2 + h (v0 - v1) / 8          (Hermite: midpoint position)
    v1 - v0 = h (a0 + 4 a_m + a1) / 6              (Simpson)
    q1 - q0 = h (v0 + 4 v_m + v1) / 6              (Simpson)

Together they say: the acceleration is the quadratic through ``a0, a_m, a1`` and
``q, v`` are its exact integrals (``q`` quartic, ``v`` cubic); the knots alone
satisfy ``q1 - q0 = h (v0 + v1) / 2 + h^2 (a0 - a1) / 12``.  Fourth order on
smooth motions; integrals of the objective use Simpson's weights
``h/6, 4h/6, h/6``.  Nothing here knows what the model is.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import dynamics
from .limits import add_effort_limits


@dataclass
class Midpoint:
    """The midpoint of one interval: symbols and their indices in ``x``.

    ``f[point]`` is the normal force of an active contact, scaled by the total
    weight (as at the knots).
    """

    q: ca.SX
    v: ca.SX
    a: ca.SX
    q_idx: np.ndarray
    v_idx: np.ndarray
    a_idx: np.ndarray
    f: dict = field(default_factory=dict)
    f_idx: dict = field(default_factory=dict)


def add_variables(V, label: str, nv: int, q_bounds, v_bounds, a_bounds, contacts: list[str]) -> Midpoint:
    """Midpoint variables of one interval; joint bounds as at the knots, forces >= 0."""
    q, qi = V.add(f"q[{label}]", nv, *q_bounds)
    v, vi = V.add(f"v[{label}]", nv, *v_bounds)
    a, ai = V.add(f"a[{label}]", nv, *a_bounds)
    m = Midpoint(q, v, a, qi, vi, ai)
    for c in contacts:
        s, i = V.add(f"f[{label}][{c}]", 1, 0.0, np.inf, x0=1.0 / max(len(contacts), 1))
        m.f[c], m.f_idx[c] = s, int(i[0])
    return m


def defects(h, q0, v0, a0, m: Midpoint, q1, v1, a1) -> list[tuple[str, ca.SX]]:
    """The four defect blocks of the interval as ``(what, expression)`` (each must vanish)."""
    return [
        ("midpoint q", m.q - 0.5 * (q0 + q1) - h * (v0 - v1) / 8),
        ("midpoint v", m.v - 0.5 * (v0 + v1) - h * (a0 - a1) / 8),
        ("integration of q", q1 - q0 - h * (v0 + 4 * m.v + v1) / 6),
        ("integration of v", v1 - v0 - h * (a0 + 4 * m.a + a1) / 6),
    ]


def add_rows(G, sym, m: Midpoint, where: str, joint_names, free: list[int], contacts: list[str], frames: dict,
             W: float, joints: dict, jidx: dict, clearance=(), height=None) -> ca.SX:
    """Dynamics, contact, clearance and effort rows at the midpoint; returns the joint efforts there (N, N m).

    ``frames`` maps contact points to model frames; ``joints`` is the problem's
    joint table (effort and torque-speed limits), ``jidx`` joint name -> index;
    ``clearance`` the points that must stay at or above their height, ``height(p, q)``
    a point's height above its touching height (m).
    """
    fvec = [m.f[c] * W for c in contacts]
    tau = dynamics.inverse_dynamics(sym, m.q, m.v, m.a, [frames[c] for c in contacts], fvec)
    G.add(tau[free] / W, [f"{where}: dynamics of joint {joint_names[j]}" for j in free])
    for c in contacts:
        az = (sym.jacobian(frames[c])(m.q) @ m.a + sym.drift(frames[c])(m.q, m.v))[2]
        G.add(az, f"{where}: contact {c} does not accelerate off the ground")
    for c in clearance:
        G.add(height(c, m.q), f"{where}: clearance of {c}", 0.0, np.inf)
    add_effort_limits(G, tau, m.v, joints, jidx, where)
    return tau


def midpoint_values(h: float, q0, v0, a0, q1, v1, a1, f0: dict, f1: dict):
    """Numeric midpoint ``(q_m, v_m, a_m, forces)`` consistent with the knots (for initial guesses):
    the Hermite midpoints, the mean acceleration and the mean forces."""
    q0, v0, a0, q1, v1, a1 = (np.asarray(x, float) for x in (q0, v0, a0, q1, v1, a1))
    qm = 0.5 * (q0 + q1) + h * (v0 - v1) / 8
    vm = 0.5 * (v0 + v1) + h * (a0 - a1) / 8
    am = 0.5 * (a0 + a1)
    return qm, vm, am, {c: 0.5 * (f0.get(c, 0.0) + f1.get(c, 0.0)) for c in set(f0) | set(f1)}
