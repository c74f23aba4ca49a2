"""Impact maps at the start of a phase.

The knots before and after an impact share ``q``; their velocities are related
by the declared law.

- Newton: ``M(q) (v+ - v-) = sum_i J_i(q)^T (0, 0, P_i) + S^T P_u``, with
  non-negative normal impulses ``P_i`` (N s) at the striking point and at every
  contact that stays on the ground, and the actuators' impulses ``P_u`` (N m s
  or N s) on the motion-controlled rows: a joint that *holds* keeps its velocity
  (``P_u`` is whatever that needs, possibly bounded); a *free* joint has
  ``P_u = 0`` (its row of the balance holds with zero impulse); free joints have
  no actuator.  The striking point's normal velocity after is ``-e`` times the
  one before; contacts that stay have zero normal velocity after.
- Guard: the velocity of one joint is multiplied by ``-e``; all others are
  unchanged (the paper's rule; it need not conserve momentum).
"""

from __future__ import annotations

import casadi as ca


def newton_rows(sym, q, v_minus, v_plus, free_rows, controlled_rows, strike: str, stay: list[str], impulses, e: float,
                held_rows=None):
    """Equality rows of Newton's law and the held actuators' impulses.

    ``free_rows`` are the joints without an actuator, ``controlled_rows`` the
    motion-controlled ones, of which ``held_rows`` (default: all) hold.  Returns
    ``(momentum balance on every row that is not held, held velocities continuous,
    restitution at strike, zero normal velocity at each stay contact,
    the held joints' impulses)``; the last is ``(M (v+ - v-) - sum J^T P)[held]``.
    """
    held = list(controlled_rows) if held_rows is None else list(held_rows)
    unheld = sorted(set(free_rows) | (set(controlled_rows) - set(held)))
    tau = ca.SX.zeros(sym.nv, 1)
    frames = [strike] + list(stay)
    for i, f in enumerate(frames):
        tau += sym.jacobian(f)(q)[2, :].T * impulses[i]
    balance = sym.M(q) @ (v_plus - v_minus) - tau
    Jz = sym.jacobian(strike)(q)[2, :]
    restitution = Jz @ v_plus + e * (Jz @ v_minus)
    stays = [sym.jacobian(f)(q)[2, :] @ v_plus for f in stay]
    return (
        balance[unheld],
        v_plus[held] - v_minus[held],
        restitution,
        ca.vertcat(*stays) if stays else ca.SX(0, 1),
        balance[held],
    )


def guard_rows(v_minus, v_plus, joint_index: int, e: float) -> ca.SX:
    """``v+[j] = -e v-[j]`` and ``v+[i] = v-[i]`` for every other joint."""
    target = ca.SX(v_minus)
    target[joint_index] = -e * v_minus[joint_index]
    return v_plus - target
