"""Integration rules and the dynamics of the free joints.

Every knot ``k`` carries ``q_k, v_k, a_k`` (positions, velocities and
accelerations of all joints).  The free joints' rows of

    M(q) a + b(q, v) = sum_c J_c(q)^T f_c        (+ effort on controlled joints)

hold at every knot; the controlled joints' rows give the effort the motion needs.
Between two knots of a phase, an integration rule ties them with the phase's
time step ``h`` (s): :mod:`ollie_mb.transcription.rules` (each rule carries its
defects, how it holds contacts, its quadrature and its interpolant).
"""

from __future__ import annotations

import casadi as ca

RULES = ("euler", "trapezoidal", "hermite_simpson")  # the rules' names (each rule: ollie_mb.transcription.rules)


def generalized_force(sym, q, contacts: list[str], forces) -> ca.SX:
    """``sum_c J_c(q)^T (0, 0, f_c)``: vertical point forces (N) at the contact frames."""
    tau = ca.SX.zeros(sym.nv, 1)
    for i, frame in enumerate(contacts):
        Jz = sym.jacobian(frame)(q)[2, :]
        tau += Jz.T * forces[i]
    return tau


def inverse_dynamics(sym, q, v, a, contacts: list[str], forces) -> ca.SX:
    """``M(q) a + b(q, v) - sum_c J_c^T f_c``: the joint efforts (N or N m) the motion needs."""
    return sym.M(q) @ a + sym.b(q, v) - generalized_force(sym, q, contacts, forces)


def contact_generalized_force(lay, L, k: int, q) -> ca.SX:
    """``sum_c J_c(q)^T f_c`` of phase ``L``'s active contacts at knot ``k`` (N, N m): the z rows for a
    frictionless point on horizontal ground (as always), the world force of :mod:`.surfaces` otherwise."""
    plain = [c for c in L.contacts if lay.surfaces[c].vertical and lay.friction(L, c).law == "frictionless"]
    tau = generalized_force(lay.sym, q, [lay.points[c] for c in plain], [lay.F[k][c] * lay.W for c in plain])
    for c in L.contacts:
        if c not in plain:
            J = lay.point_jacobian(c, q)
            tau += J.T @ (lay.contact_force(L, c, k) * lay.W)
    return tau


def _forced(lay, base, k: int):
    """``base`` (an nv column) with the force-controlled joints' entries set to their efforts at knot ``k`` (N)."""
    out = ca.SX(base)
    for i, j in enumerate(lay.forced):
        out[j] = lay.U[k][i] * lay.W
    return out


def _inverse_dynamics(lay, L, k: int) -> ca.SX:
    """``M a + b - sum_c J_c^T f_c`` at knot ``k`` of phase ``L`` (N, N m): what each joint's actuator gives."""
    q, v, a = lay.Q[k], lay.Vv[k], lay.A[k]
    return lay.sym.M(q) @ a + lay.sym.b(q, v) - contact_generalized_force(lay, L, k, q)


def knot_efforts(lay, L, k: int) -> ca.SX:
    """Every joint's effort (N, N m) at knot ``k`` of phase ``L``: ``M a + b - sum_c J_c^T f_c``, the
    force-controlled joints' their control variables (equal to it where the dynamics rows hold)."""
    tau = _inverse_dynamics(lay, L, k)
    return _forced(lay, tau, k) if lay.forced else tau


def dynamics_rows(lay, G, L, k: int) -> ca.SX:
    """Row family *dynamics*: the free joints' rows of ``M a + b = sum_c J_c^T f_c + u`` at knot ``k`` of phase
    ``L`` (``u``: the force-controlled joints' efforts; scaled by ``1/W``); returns every joint's effort there
    (N, N m) for the limits."""
    tau = _inverse_dynamics(lay, L, k)
    rows = tau - _forced(lay, ca.SX.zeros(lay.sym.nv, 1), k) if lay.forced else tau
    names = lay.joint_names
    G.add(rows[lay.free] / lay.W, [f"phase {L.name}, knot {k - L.start}: dynamics of joint {names[j]}" for j in lay.free])
    return _forced(lay, tau, k) if lay.forced else tau
