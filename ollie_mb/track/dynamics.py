"""Numeric dynamics for the tracking simulation: effort-driven forward dynamics and the impact map.

Extends :class:`ollie_mb.numeric.NumericModel` (numeric Pinocchio: ``crba``, ``nonLinearEffects``,
the vertical rows of the frames' ``LOCAL_WORLD_ALIGNED`` Jacobians) with

- :meth:`PlantDynamics.forward`: the accelerations and contact forces when the
  motion-controlled joints apply given *efforts* (N m or N) and the free joints none,
  the active contacts held (vertical, frictionless, bilateral while active):

      [ M     -J^T ] [ a      ]   [ S^T tau_c - b ]
      [ J      0   ] [ lambda ] = [ -gamma        ]

- :meth:`PlantDynamics.impact`: Newton's impact law at a striking point (its normal
  velocity after is ``-e`` times the one before), the staying contacts' normal
  velocities zero after, every normal impulse non-negative (a staying contact whose
  impulse would pull is released, a small linear complementarity problem solved by
  enumeration), and the motion-controlled joints' behaviour through the impact a
  parameter ``hold``:

  - ``"hold"``: their velocities are continuous (the motor takes whatever impulse is
    needed; the schedules' convention today);
  - ``"free"``: zero impulsive effort (the motor cannot deliver an impulse);
  - a number ``P`` (N m s): hold, but with an impulse no larger than ``P`` in magnitude
    (beyond that the impulse is ``+-P`` and the joint's velocity jumps).

Units SI; contact heights and forces along world z.
"""

from __future__ import annotations

import numpy as np

from ..numeric import NumericModel, SimulationFailure

IMPULSE_TOL = 1e-6  # x total weight x 0.1 s: a staying contact's impulse below -IMPULSE_TOL (N s, scaled) pulls and is released


def impact_laws(problem, ev, kind: str = "ideal") -> set:
    """The motion-controlled joints' laws through impact ``ev`` (a :class:`~ollie_mb.problem.Event` with a Newton
    impact) as :meth:`PlantDynamics.impact`'s ``hold``: ``"free"``, ``"hold"`` or an impulse bound (N m s).
    ``ideal``: the plan's own law (an unbounded hold where it holds without a bound); ``physical``: an unbounded
    hold is ``"free"`` (a finite actuator gives no impulse in an impact that takes no time)."""
    from ..transcription.impacts import impulse_bounds

    laws = set()
    for n in problem.controlled_joints:
        act, _ = ev.impact.actuator(n)
        if act.law == "free":
            laws.add("free")
        elif act.duration is None or (problem.joints[n].effort is None and problem.joints[n].torque_speed is None):
            laws.add("hold" if kind == "ideal" else "free")
        else:
            lo, hi = impulse_bounds(problem.joints[n], act)
            laws.add(float(min(abs(lo), abs(hi))))
    return laws


class PlantDynamics(NumericModel):
    """Constrained dynamics of one model (see the module docstring)."""

    def gamma(self, q, v, points):
        """Normal (z) acceleration of ``points`` at zero joint acceleration (m/s^2)."""
        pin = self.pin
        if not points:
            return np.zeros(0)
        pin.forwardKinematics(self.m, self.d, q, v, self.zero)
        return np.array([pin.getFrameClassicalAcceleration(self.m, self.d, self.fid[p], pin.LOCAL_WORLD_ALIGNED).linear[2]
                         for p in points])

    def normal_velocity(self, q, v, points):
        return self.jz(q, points) @ np.asarray(v, float)

    def forward(self, q, v, tau_c, contacts):
        """``(a, lambda)`` under the controlled joints' efforts ``tau_c`` with ``contacts`` held."""
        pin = self.pin
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise SimulationFailure("the state is not finite")
        contacts = list(contacts)
        M = self.mass(q)
        b = np.array(pin.nonLinearEffects(self.m, self.d, q, v))
        tau = np.zeros(self.nv)
        tau[self.c] = tau_c
        n, nc = self.nv, len(contacts)
        if nc == 0:
            return np.linalg.solve(M, tau - b), np.zeros(0)
        J = self.jz(q, contacts)
        g = self.gamma(q, v, contacts)
        K = np.zeros((n + nc, n + nc))
        K[:n, :n], K[:n, n:], K[n:, :n] = M, -J.T, J
        try:
            sol = np.linalg.solve(K, np.concatenate([tau - b, -g]))
        except np.linalg.LinAlgError:
            raise SimulationFailure(f"the constrained dynamics are singular (contacts {', '.join(contacts)})") from None
        return sol[:n], sol[n:]

    def effort_affine(self, q, v, contacts):
        """``(tau0, G)``: the controlled efforts the motion needs are ``tau0 + G a_c`` (affine in the controls)."""
        nc = len(self.c)
        _, _, t0 = self.solve(q, v, np.zeros(nc), list(contacts))
        G = np.zeros((nc, nc))
        for i in range(nc):
            e = np.zeros(nc)
            e[i] = 1.0
            G[:, i] = self.solve(q, v, e, list(contacts))[2][self.c] - t0[self.c]
        return t0[self.c], G

    @property
    def weight(self) -> float:
        """Total weight (N)."""
        return float(sum(self.m.inertias[i].mass for i in range(self.m.njoints)) * np.linalg.norm(self.m.gravity.linear))

    def impact(self, q, v_minus, strike, stay, e, hold="hold"):
        """``(v+, impulses, released)`` of Newton's law (see the module docstring).

        ``strike``: the point that strikes (or ``None``: no restitution row); ``stay``: the
        contacts asked to stay; ``impulses``: point -> normal impulse (N s), the strike first;
        ``released``: the staying contacts whose impulse would pull (they leave the ground).
        """
        stay = list(stay)
        released = []
        tol = IMPULSE_TOL * max(self.weight, 1.0) * 0.1
        while True:
            vp, P, pc = self._impact(q, v_minus, strike, stay, e, hold)
            names = ([strike] if strike is not None else []) + stay
            neg = [(P[i], names[i]) for i in range(len(names)) if names[i] in stay and P[i] < -tol]
            if not neg:
                return vp, dict(zip(names, P)), released
            worst = min(neg)[1]
            stay.remove(worst)
            released.append(worst)

    def _impact(self, q, vm, strike, stay, e, hold):
        vm = np.asarray(vm, float)
        pts = ([strike] if strike is not None else []) + list(stay)
        J = self.jz(q, pts)
        M = self.mass(q)
        n, ni, c = self.nv, len(pts), self.c
        nc = len(c)
        S = np.zeros((nc, n))
        S[np.arange(nc), c] = 1.0
        target = np.zeros(ni)
        if strike is not None:
            target[0] = -e * (J[0] @ vm)

        def solve(mode, pc_fixed=None):
            # unknowns: dv (n), P (ni), p_c (nc)
            N = n + ni + nc
            A = np.zeros((N, N))
            r = np.zeros(N)
            A[:n, :n], A[:n, n:n + ni], A[:n, n + ni:] = M, -J.T, -S.T
            A[n:n + ni, :n] = J
            r[n:n + ni] = target - J @ vm
            if mode == "hold":
                A[n + ni:, :n] = S
            else:  # the controlled impulse is given (0 when free)
                A[n + ni:, n + ni:] = np.eye(nc)
                r[n + ni:] = 0.0 if pc_fixed is None else pc_fixed
            try:
                x = np.linalg.solve(A, r)
            except np.linalg.LinAlgError:
                raise SimulationFailure(f"the impact map is singular (points {', '.join(pts)})") from None
            return vm + x[:n], x[n:n + ni], x[n + ni:]

        if hold == "hold" or nc == 0:
            return solve("hold")
        if hold == "free":
            return solve("given")
        bound = float(hold)
        vp, P, pc = solve("hold")
        if np.all(np.abs(pc) <= bound):
            return vp, P, pc
        return solve("given", np.clip(pc, -bound, bound))
