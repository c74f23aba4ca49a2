"""Trust the result: check a written trajectory by independent re-simulation.

``ollie-mb verify DIR`` (and :func:`verify_trajectory`) never calls the optimizer
nor the project's CasADi functions.  It rebuilds the schedule that produced the
folder (:func:`schedule_of`) and, with numeric Pinocchio and SciPy only:

1. **Re-simulates every phase** from the phase's first written knot with
   ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12), interval by
   interval.  The motion-controlled joints follow the written accelerations as the
   transcription's rule defines their motion between two knots (:func:`_accel_fn`:
   ``trapezoidal`` the interval's mean ``(a_k + a_{k+1}) / 2``; ``hermite_simpson``
   the quadratic through ``a_k``, the midpoint acceleration Simpson's defect gives,
   and ``a_{k+1}``; ``euler`` the linear acceleration that meets both of its
   defects), so that a correct solve's controlled joints are reproduced exactly and
   only the free joints' motion is under test; the free joints' accelerations
   ``a_f`` and the contact forces ``lambda`` of the phase's active contacts solve
   the constrained dynamics

       [ M_ff   -J_f^T ] [ a_f    ]   [ -(M_fc a_c + b_f)  ]
       [ J_f     0     ] [ lambda ] = [ -(J_c a_c + gamma) ]

   (``M``, ``b`` and the joint Jacobians from one ``pin.computeAllTerms``, ``J`` the
   vertical rows of ``pin.getFrameJacobian(LOCAL_WORLD_ALIGNED)``, ``gamma`` the
   vertical ``pin.getFrameClassicalAcceleration`` at zero acceleration: the contact
   points' normal accelerations are zero, their forces vertical, frictionless).
   Reported per phase: the state error (re-simulated minus written) at the phase's
   end and its maximum over the phase's knots, in mm / mrad (velocities mm/s,
   mrad/s); the *one-step* error (each interval re-simulated from its own written
   first knot: the transcription's local error, free of any amplification); the
   re-simulated contact forces against the written ones.

   *Open-loop unstable phases.*  Balancing on one wheel is violently unstable
   (the state-transition matrix of the ollie's single-wheel phases amplifies a
   perturbation 1e4-1e5 times), so a re-simulation from the written first knot
   leaves any tolerance from local errors of micrometres.  When the plain
   re-simulation leaves the tolerances, verify looks for a *shadowing* start: a
   correction of the first knot's free coordinates (tangent to the active
   contacts, linearized about the written knots by finite differences of one
   Runge-Kutta step per interval, then refined on the real re-simulation, stopping
   at the first start whose re-simulation meets the tolerances) that keeps the
   re-simulation closest to the written knots.  If
   that start is within the tolerances of the written first knot and the
   re-simulation from it stays within them at every knot, the phase is judged
   "shadowed": an exact motion of the model follows the written one within the
   tolerances.  ``--no-shadow`` judges the open-loop re-simulation only.  When
   neither stays within the tolerances, the forces are compared with those the
   *written* knot states need (the diverged re-simulation says nothing more).
2. **Geometry**: every point's height above its touching height, at the written
   knots and along the re-simulation (4 samples per interval): penetration (below
   its height), active contacts off their height, the clearance.
3. **Bounds**: the schedule's joint position / velocity / acceleration bounds,
   forces >= 0 (written and re-simulated), phase durations, knot constraints,
   initial and final conditions.
4. **Transitions**: positions continuous (shared knot); without an impact, the
   velocities continuous and the force the lifting contact's last written state
   needs near 0 (an impact may lift a loaded contact: there, its velocity after the
   impact must point up); at an impact, ``v+``
   recomputed from ``v-`` by the declared law (Newton: ``M (v+ - v-) = J^T P`` on
   the free joints with the controlled joints' velocities continuous, the striking
   point's normal velocity reversed by ``-e``, the staying contacts' zero; guard:
   one joint's velocity times ``-e``), the difference with the written ``v+``, the
   impulses the jump needs (negative: the ground would have to pull; for the guard
   also the part of the momentum jump no vertical ground impulse can give), and
   the energy balance (the motor's impulsive work included).

Tolerances (:data:`DEFAULT_TOLERANCES`, the ``--tol-*`` options):

==================  =======  ==============================================
key                 default  meaning
==================  =======  ==============================================
position_mm         1.0      re-simulated length error (mm), position jumps
angle_mrad          1.0      re-simulated angle error (mrad), angle jumps
velocity_mm_s       20.0     re-simulated linear-velocity error (mm/s)
angular_mrad_s      20.0     re-simulated angular-velocity error (mrad/s)
force_rel           0.05     force error, as a fraction of the total weight
penetration_mm      1.0      depth below a point's height; active contact gap
bounds              1e-6     bound / constraint violation (SI; forces x weight,
                             impulses x weight x 0.1 s)
impact_mm_s         1.0      post-impact velocity against the law (mm/s, mrad/s)
==================  =======  ==============================================
"""

from __future__ import annotations

import argparse
import hashlib
import math
from pathlib import Path

import numpy as np

from .errors import InputError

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
IMPULSE_TIME = 0.1  # s: impulses are compared in units of (total weight x this time), as in the NLP
RTOL, ATOL = 1e-10, 1e-12
SAMPLES_PER_INTERVAL = 4  # dense-output samples per interval for the penetration check
MAX_EVALUATIONS = 200_000  # right-hand-side evaluations per interval before the re-simulation gives up


class SimulationFailure(Exception):
    """The re-simulation cannot go on (singular contact constraints, blow-up, stiffness)."""


# =============================================================================
# the schedule that produced a folder
# =============================================================================
def schedule_of(traj, path: str | Path | None = None):
    """Rebuild the :class:`~ollie_mb.schedule.Schedule` that produced ``traj``.

    Uses ``solution.json``'s ``schedule.path`` (or ``path``), checks the file's
    sha256 against the recorded one, and loads it with the recorded values of the
    schedule's parameters and of the model's arguments.  Raises
    :class:`~ollie_mb.errors.InputError` naming the file when it is missing, has
    changed since the solve, or the model file has.
    """
    from .schedule import load_schedule

    info = traj.info or {}
    rec = info.get("schedule") or {}
    p = path if path is not None else rec.get("path")
    if not p:
        raise InputError("solution.json records no schedule path (schedule.path); pass the schedule file explicitly")
    p = Path(p)
    try:
        raw_bytes = p.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{p}: the schedule that produced this trajectory is missing (recorded in solution.json)") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read the schedule: {exc.strerror or exc}") from None
    sha = hashlib.sha256(raw_bytes).hexdigest()
    if rec.get("sha256") and rec["sha256"] != sha:
        raise InputError(
            f"{p}: the schedule has changed since the solve (sha256 {sha[:12]}..., solution.json records {rec['sha256'][:12]}...)"
        )
    from . import safe_yaml

    try:
        raw = safe_yaml.load(raw_bytes.decode("utf-8"), str(p)) or {}
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - load_schedule would report it the same way
        raise InputError(f"{p}: unreadable schedule: {exc}") from None
    params = info.get("parameters") or {}
    sched_params = raw.get("parameters") or {} if isinstance(raw, dict) else {}
    overrides = {k: params[k] for k in sched_params if k in params}
    margs = (info.get("model") or {}).get("args") or {}
    for k, v in margs.items():
        if k not in overrides:
            overrides[k] = v
    sch = load_schedule(p, overrides)
    msha = (info.get("model") or {}).get("sha256")
    if msha and sch.model.sha256 != msha:
        raise InputError(
            f"{sch.model.path}: the model file has changed since the solve (sha256 {sch.model.sha256[:12]}..., "
            f"solution.json records {msha[:12]}...)"
        )
    return sch


# =============================================================================
# numeric dynamics (Pinocchio only)
# =============================================================================
class _Dynamics:
    """Numeric constrained dynamics of a model with vertical frictionless point contacts."""

    def __init__(self, model, frames: dict[str, str], controlled: list[int]):
        import pinocchio as pin

        self.pin = pin
        self.m = model
        self.d = model.createData()
        self.nv = model.nv
        self.fid = {p: model.getFrameId(f) for p, f in frames.items()}
        self.c = list(controlled)
        self.f = [i for i in range(model.nv) if i not in self.c]
        self.zero = np.zeros(model.nv)
        # index arrays for the KKT assembly, computed once (numpy's per-call overhead, not
        # Pinocchio's microseconds, is the cost of one right-hand side for small models)
        self._ff = np.ix_(self.f, self.f)
        self._fc = np.ix_(self.f, self.c)
        self._fa = np.asarray(self.f, int)
        self._ca = np.asarray(self.c, int)
        self._lower = np.tril_indices(model.nv, -1)
        from scipy.linalg import lapack

        self._dgesv = lapack.dgesv

    def _gesv(self, K, rhs):
        """``(x, info)`` of ``K x = rhs`` by LAPACK's dgesv (info != 0: singular); numpy's
        ``linalg.solve`` costs several times more in call overhead on these small systems."""
        _, _, x, info = self._dgesv(K, rhs)
        return x, info

    def _symmetric(self, M):
        """The full mass matrix from Pinocchio's upper triangle (a copy)."""
        M = np.array(M)
        M[self._lower] = M.T[self._lower]
        return M

    def mass(self, q):
        return self._symmetric(self.pin.crba(self.m, self.d, q))

    def jz(self, q, points):
        """Vertical rows of the points' Jacobians (LOCAL_WORLD_ALIGNED), len(points) x nv (also for nv = 1,
        where Pinocchio returns the 6 x 1 Jacobian as a vector)."""
        pin = self.pin
        if not points:
            return np.zeros((0, self.nv))
        pin.computeJointJacobians(self.m, self.d, q)
        pin.updateFramePlacements(self.m, self.d)
        return np.array([np.reshape(pin.getFrameJacobian(self.m, self.d, self.fid[p], pin.LOCAL_WORLD_ALIGNED), (6, self.nv))[2]
                         for p in points])

    def heights(self, q, points):
        pin = self.pin
        pin.framesForwardKinematics(self.m, self.d, q)
        return np.array([self.d.oMf[self.fid[p]].translation[2] for p in points])

    def solve(self, q, v, a_c, contacts):
        """``(a, lambda, tau)``: full accelerations, contact forces (N), joint efforts.

        One ``pin.computeAllTerms`` (mass matrix, nonlinear effects, joint Jacobians and
        the joints' accelerations at zero joint acceleration), then the contact frames'
        vertical Jacobian rows and classical accelerations ``gamma``.
        """
        pin, m, d = self.pin, self.m, self.d
        q = np.asarray(q, float)
        v = np.asarray(v, float)
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise SimulationFailure("the state is not finite")
        pin.computeAllTerms(m, d, q, v)
        M = self._symmetric(d.M)
        b = np.array(d.nle)
        nc = len(contacts)
        J = np.zeros((nc, self.nv))
        gamma = np.zeros(nc)
        if nc:
            pin.updateFramePlacements(m, d)
            for i, p in enumerate(contacts):
                fid = self.fid[p]
                J[i] = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)[2]
                gamma[i] = pin.getFrameClassicalAcceleration(m, d, fid, pin.LOCAL_WORLD_ALIGNED).linear[2]
        f, c = self._fa, self._ca
        nf = len(f)
        a_c = np.asarray(a_c, float)
        K = np.zeros((nf + nc, nf + nc))
        K[:nf, :nf] = M[self._ff]
        Jf = J[:, f]
        K[:nf, nf:] = -Jf.T
        K[nf:, :nf] = Jf
        rhs = np.empty(nf + nc)
        rhs[:nf] = -(M[self._fc] @ a_c + b[f])
        rhs[nf:] = -(J[:, c] @ a_c + gamma)
        sol, info = self._gesv(K, rhs)
        if info != 0:
            raise SimulationFailure(f"the constrained dynamics are singular (contacts {', '.join(contacts)})")
        a = np.empty(self.nv)
        a[f], a[c] = sol[:nf], a_c
        lam = sol[nf:]
        tau = M @ a + b - J.T @ lam
        return a, lam, tau

    def newton(self, q, v_minus, strike, stay, e, held=None):
        """``(v+, impulses)`` by Newton's law: the ``held`` motion-controlled joints (default: all) keep
        their velocity; every other row of the momentum balance holds with no actuator impulse."""
        pts = [strike] + list(stay)
        J = self.jz(q, pts)
        M = self.mass(q)
        c = list(self.c) if held is None else list(held)
        f = [i for i in range(self.nv) if i not in c]
        nf, ni = len(f), len(pts)
        K = np.zeros((nf + ni, nf + ni))
        K[:nf, :nf] = M[np.ix_(f, f)]
        K[:nf, nf:] = -J[:, f].T
        K[nf:, :nf] = J[:, f]
        target = np.zeros(ni)
        target[0] = -e * (J[0] @ v_minus)
        rhs = np.concatenate([np.zeros(nf), target - J @ v_minus])
        sol = np.linalg.solve(K, rhs)
        vp = np.array(v_minus, float).copy()
        vp[f] += sol[:nf]
        return vp, sol[nf:]

    def impulses_for(self, q, v_minus, v_plus, pts):
        """Least-squares vertical impulses at ``pts`` for a given jump on the free rows; ``(P, residual norm)``."""
        J = self.jz(q, pts)
        M = self.mass(q)
        f = self.f
        need = (M @ (np.asarray(v_plus) - np.asarray(v_minus)))[f]
        if not pts:
            return np.zeros(0), float(np.linalg.norm(need))
        P, *_ = np.linalg.lstsq(J[:, f].T, need, rcond=None)
        return P, float(np.linalg.norm(J[:, f].T @ P - need))

    def kinetic(self, q, v):
        v = np.asarray(v, float)
        return float(0.5 * v @ self.mass(q) @ v)


# =============================================================================
# the check
# =============================================================================
def _nmax(x, axis=None):
    """``max`` ignoring NaN (NaN when nothing is finite); 0 for an empty array."""
    import warnings

    x = np.asarray(x, float)
    if x.size == 0:
        return 0.0 if axis is None else np.zeros(x.shape[1 - axis] if x.ndim == 2 else 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmax(x, axis=axis)


def _nmin(x, axis=None):
    return -_nmax(-np.asarray(x, float), axis=axis)


def _joint_units(model) -> list[str]:
    """``mm`` for a prismatic joint, ``mrad`` otherwise (revolute), per coordinate of a Pinocchio model."""
    from .model import coordinate_kinds

    return ["mm" if k == "prismatic" else "mrad" for k in coordinate_kinds(model)]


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


def _accel_fn(rule, t0, t1, a0, a1, v0=None, v1=None):
    """The controlled joints' acceleration on ``[t0, t1]`` as the rule defines their motion.

    Each rule's two defects on the interval are met exactly by integrating this
    acceleration from the knot ``(q0, v0)``, so a re-simulation reproduces the
    controlled joints' written knots whenever the written knots obey the rule:

    - ``euler`` (``v1 = v0 + h a0``, ``q1 = q0 + h v1``): the linear acceleration
      ``a0 (4 - 6 s / h)`` (its integral is ``h a0``, its moment ``h^2 a0``; the rule
      itself jumps the velocity at the interval's start);
    - ``trapezoidal`` (``v1 - v0 = h (a0 + a1) / 2``, ``q1 - q0 = h (v0 + v1) / 2``): the
      constant ``(a0 + a1) / 2`` (velocity linear, as the rule's interpolant);
    - ``hermite_simpson``: the quadratic through ``a0``, ``a_m``, ``a1``, with the
      midpoint acceleration (not written) recovered from the written velocities by
      Simpson's defect ``v1 - v0 = h (a0 + 4 a_m + a1) / 6``.

    Any other rule: linear between the knots.
    """
    h = t1 - t0
    a0, a1 = np.asarray(a0, float), np.asarray(a1, float)
    if rule == "euler":
        return lambda t: a0 * (4.0 - 6.0 * (t - t0) / h)
    if rule == "trapezoidal":
        mean = 0.5 * (a0 + a1)
        return lambda t: mean
    if rule == "hermite_simpson" and v0 is not None:
        am = (6.0 * (np.asarray(v1, float) - np.asarray(v0, float)) / h - a0 - a1) / 4.0
        # Lagrange basis on s in [0, 1] through s = 0, 1/2, 1
        return lambda t: (lambda s: a0 * (2 * s - 1) * (s - 1) + am * 4 * s * (1 - s) + a1 * s * (2 * s - 1))((t - t0) / h)
    return lambda t: a0 + (a1 - a0) * ((t - t0) / h)


class _PhaseSim:
    """Re-simulation of one phase: knot times ``t`` (K), controlled accelerations ``ac`` and
    velocities ``vc`` (K x nc, written)."""

    def __init__(self, dyn, t, ac, contacts, rule, points, vc=None):
        self.dyn, self.t, self.ac, self.contacts, self.rule, self.points = dyn, np.asarray(t, float), ac, list(contacts), rule, points
        self.vc = vc
        self.n = dyn.nv
        self.evaluations = 0

    def _accel(self, i):
        t0, t1 = float(self.t[i]), float(self.t[i + 1])
        vc = (None, None) if self.vc is None else (self.vc[i], self.vc[i + 1])
        return _accel_fn(self.rule, t0, t1, self.ac[i], self.ac[i + 1], *vc)

    def rk4(self, i, s):
        """One classical Runge-Kutta step over interval ``i`` from ``s`` (for linearizations only)."""
        t0, t1 = float(self.t[i]), float(self.t[i + 1])
        h, n, dyn, contacts = t1 - t0, self.n, self.dyn, self.contacts
        acc = self._accel(i)

        def f(t, x):
            return np.concatenate([x[n:], dyn.solve(x[:n], x[n:], acc(t), contacts)[0]])

        s = np.asarray(s, float)
        k1 = f(t0, s)
        k2 = f(t0 + h / 2, s + h / 2 * k1)
        k3 = f(t0 + h / 2, s + h / 2 * k2)
        k4 = f(t1, s + h * k3)
        self.evaluations += 4
        return s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def interval(self, i, s, dense=False):
        """Integrate interval ``i`` (knot i to i+1) from state ``s``; ``(end state, solution or None)``."""
        from scipy.integrate import solve_ivp

        t0, t1 = float(self.t[i]), float(self.t[i + 1])
        if t1 <= t0:
            return np.array(s, float), None
        n, dyn, contacts = self.n, self.dyn, self.contacts
        acc = self._accel(i)
        count = [0]

        def rhs(t, x):
            count[0] += 1
            if count[0] > MAX_EVALUATIONS:
                raise SimulationFailure(f"more than {MAX_EVALUATIONS} evaluations in one interval (blow-up or stiffness)")
            a, _, _ = dyn.solve(x[:n], x[n:], acc(t), contacts)
            return np.concatenate([x[n:], a])

        try:
            # first try the whole interval in one step (the error control shortens it when needed):
            # saves the initial-step search's evaluations on these short intervals
            sol = solve_ivp(rhs, (t0, t1), np.asarray(s, float), method="DOP853", rtol=RTOL, atol=ATOL, dense_output=dense,
                            first_step=t1 - t0)
        finally:
            self.evaluations += count[0]
        if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
            raise SimulationFailure(sol.message)
        return sol.y[:, -1], (sol if dense else None)

    def run(self, s0, samples=False):
        """States at the knots (K x 2n) from ``s0`` at the first knot; with ``samples`` also the
        points' heights between knots (``SAMPLES_PER_INTERVAL`` per interval)."""
        K = len(self.t)
        S = np.full((K, 2 * self.n), np.nan)
        S[0] = s0
        z = []
        self.failure = None
        for i in range(K - 1):
            try:
                S[i + 1], sol = self.interval(i, S[i], dense=samples)
            except SimulationFailure as exc:
                self.failure = f"between the phase's knots {i} and {i + 1} (t = {self.t[i]:.6g} s): {exc}"
                break
            if samples and sol is not None:
                for tt in np.linspace(self.t[i], self.t[i + 1], SAMPLES_PER_INTERVAL + 2)[1:-1]:
                    z.append(self.dyn.heights(sol.sol(tt)[: self.n], self.points))
        return S, np.array(z, dtype=float).reshape(len(z), len(self.points))  # (also with no points)

    def one_step(self, Sw):
        """Ends of each interval integrated from the written knot state (K-1 x 2n)."""
        out = np.full((len(self.t) - 1, 2 * self.n), np.nan)
        for i in range(len(self.t) - 1):
            try:
                out[i] = self.interval(i, Sw[i])[0]
            except SimulationFailure:
                pass
        return out

    def jacobians(self, Sw, eps=1e-6):
        """One-step state-transition matrices ``A_i`` about the written knots: finite differences of
        one classical Runge-Kutta step per interval (the intervals are short against the motion's
        time scales, so these agree with the adaptive integrator's to ~1e-7; they only steer the
        shadowing search, whose result is judged on the adaptive re-simulation)."""
        K, m = len(self.t), 2 * self.n
        A = np.zeros((K - 1, m, m))
        for i in range(K - 1):
            if self.t[i + 1] <= self.t[i]:
                A[i] = np.eye(m)
                continue
            end = self.rk4(i, Sw[i])
            for j in range(m):
                s = Sw[i].copy()
                s[j] += eps
                A[i, :, j] = (self.rk4(i, s) - end) / eps
        return A

    def tangent(self, s, free, heights, eps=1e-7):
        """Basis (2n x m) of the initial-state corrections on the free coordinates that keep the
        active contacts' heights and normal velocities (first order)."""
        n, dyn = self.n, self.dyn
        cols = list(free) + [n + j for j in free]
        if not self.contacts:
            N = np.zeros((2 * n, len(cols)))
            N[cols, np.arange(len(cols))] = 1.0
            return N

        def g(x):
            q, v = x[:n], x[n:]
            return np.concatenate([dyn.heights(q, self.contacts) - heights, dyn.jz(q, self.contacts) @ v])

        g0 = g(s)
        D = np.zeros((len(g0), len(cols)))
        for c, j in enumerate(cols):
            x = np.array(s, float)
            x[j] += eps
            D[:, c] = (g(x) - g0) / eps
        _, sv, Vt = np.linalg.svd(D)
        rank = int(np.sum(sv > 1e-9 * max(sv.max(initial=0.0), 1.0)))
        basis = Vt[rank:].T
        N = np.zeros((2 * n, basis.shape[1]))
        N[cols, :] = basis
        return N


def resimulate(traj, schedule, weights=None, shadow=True, only=None, one_step=True) -> dict:
    """Re-simulate every phase of ``traj`` (see the module docstring).

    For each phase: ``plain`` (knot states from the written first knot, K x 2n), the
    one-step ``defects`` (from each written knot to the next, minus the written next
    knot).  When ``shadow`` and ``weights`` (1 / tolerance per state coordinate, SI) are
    given and the plain re-simulation leaves the tolerances, a *shadowing* correction
    of the first knot (free coordinates, tangent to the active contacts) is sought by
    linearizing about the written knots (``amplification`` = the largest singular value
    of the phase's state-transition matrix); ``accepted`` is the re-simulation judged
    (plain, or shadowed when that brings it within the tolerances).
    Arrays over all knots: ``q, v`` (accepted re-simulation), ``forces`` (point ->
    re-simulated force, 0 where inactive), ``tau``.  ``only`` (phase names) limits the
    work to those phases (the others keep the written states); ``one_step=False`` skips
    the one-step errors (and with them the shadowing).
    """
    spec, model = schedule.spec, schedule.model
    m = model.pinocchio
    names = list(model.joint_names)
    controlled = sorted(model.joint_index(n) for n, js in spec.joints.items() if js.control == "acceleration")
    free = [j for j in range(m.nv) if j not in controlled]
    points = {n: p.frame for n, p in spec.points.items()}
    heights = {n: float(p.height) for n, p in spec.points.items()}
    dyn = _Dynamics(m, points, controlled)
    n = m.nv
    T = len(traj.t)
    order = [names.index(j) for j in traj.joints]
    q_w = np.zeros((T, n))
    v_w = np.zeros((T, n))
    a_w = np.zeros((T, n))
    q_w[:, order], v_w[:, order], a_w[:, order] = traj.q, traj.v, traj.a
    Sw_all = np.hstack([q_w, v_w])
    Q, V = q_w.copy(), v_w.copy()
    forces = {p: np.zeros(T) for p in points}
    tau = np.zeros((T, n))
    pnames = list(points)
    phases = []
    for ph in spec.phases:
        if only is not None and ph.name not in only:
            continue
        sl = traj.phase_slice(ph.name)
        ks = np.arange(sl.start, sl.stop)
        sim = _PhaseSim(dyn, traj.t[ks], a_w[np.ix_(ks, controlled)], ph.contacts, traj.rule, pnames,
                        vc=v_w[np.ix_(ks, controlled)])
        Sw = Sw_all[ks]
        plain, z_plain = sim.run(Sw[0], samples=True)
        ends = sim.one_step(Sw) if one_step else np.full((len(ks) - 1, 2 * n), np.nan)
        defects = ends - Sw[1:]
        res = {"name": ph.name, "knots": ks, "plain": plain, "defects": defects, "samples": z_plain,
               "accepted": plain, "judged_by": "open-loop", "shadow": None, "failure": sim.failure}
        if shadow and weights is not None and len(ks) > 1 and np.all(np.isfinite(ends)):
            err_plain = float(np.max(np.abs((plain - Sw) * weights))) if sim.failure is None else np.inf
            if err_plain > 1.0:
                try:
                    res["shadow"] = sh = _shadow(sim, Sw, ends, defects, weights, free,
                                                 np.array([heights[c] for c in ph.contacts]))
                except (SimulationFailure, np.linalg.LinAlgError):
                    sh = None
                if sh is not None and sh["error"] <= 1.0 and sh["correction"] <= 1.0:
                    # the shadowing search's own re-simulation from that start (no second run)
                    res["accepted"], res["samples"] = sh.pop("states"), sh.pop("samples")
                    res["judged_by"] = "shadowed"
        S = res["accepted"]
        for i, k in enumerate(ks):
            Q[k], V[k] = S[i, :n], S[i, n:]
            try:
                _, lam, tk = dyn.solve(Q[k], V[k], a_w[k, controlled], list(ph.contacts))
            except SimulationFailure:
                lam, tk = np.full(len(ph.contacts), np.nan), np.full(n, np.nan)
            for p, val in zip(ph.contacts, lam):
                forces[p][k] = val
            tau[k] = tk
        res["evaluations"] = sim.evaluations
        phases.append(res)
    return dict(q=Q, v=V, q_written=q_w, v_written=v_w, a_written=a_w, forces=forces, tau=tau, phases=phases,
                points=pnames, controlled=controlled, free=free, dyn=dyn)


def _shadow(sim, Sw, ends, defects, weights, free, contact_heights, iterations=4) -> dict:
    """The initial correction (tangent to the contacts) that keeps a re-simulation of an
    open-loop-sensitive phase closest to the written knots (weighted least squares on the
    linearization about the written knots, then chord iterations on the real re-simulation)."""
    K, mdim = Sw.shape
    A = sim.jacobians(Sw)
    N = sim.tangent(Sw[0], free, contact_heights)
    # linearized error from the written first knot: e_{i+1} = A_i e_i + d_i; sensitivity P_i = dE_i / d alpha
    E = np.zeros((K, mdim))
    P = np.zeros((K, mdim, N.shape[1]))
    P[0] = N
    Phi = np.eye(mdim)
    for i in range(K - 1):
        E[i + 1] = A[i] @ E[i] + defects[i]
        P[i + 1] = A[i] @ P[i]
        Phi = A[i] @ Phi
    amp = float(np.linalg.svd(Phi, compute_uv=False)[0])
    G = (P * weights[None, :, None]).reshape(K * mdim, -1)
    alpha = np.linalg.lstsq(G, -(E * weights).ravel(), rcond=None)[0]
    best = None
    for _ in range(iterations):
        s0 = Sw[0] + N @ alpha
        S, z = sim.run(s0, samples=True)
        if sim.failure is not None:
            break
        r = (S - Sw) * weights
        err = float(np.max(np.abs(r)))
        corr = float(np.max(np.abs((s0 - Sw[0]) * weights)))
        if best is None or err < best["error"]:
            best = {"s0": s0, "error": err, "correction": corr, "correction_state": s0 - Sw[0], "states": S, "samples": z}
        if err <= 1.0:
            break
        alpha = alpha + np.linalg.lstsq(G, -r.ravel(), rcond=None)[0]
    predicted = float(np.max(np.abs((E + P @ alpha) * weights)))
    if best is None:
        raise SimulationFailure("the shadowing re-simulation failed")
    best.update(amplification=amp, predicted_error=predicted)
    return best


def verify_trajectory(traj, schedule, tolerances: dict | None = None, shadow: bool = True) -> dict:
    """Check ``traj`` against ``schedule`` by re-simulation (see the module docstring).

    Returns a JSON-able dict: ``ok``, ``verdict`` (one line), ``problems`` (one line
    each), ``phases``, ``impacts``, ``transitions``, ``constraints``, ``report``,
    ``tolerances``, ``weight_N``, ``rule``.
    """
    from .schedule import Touchdown, resolve_knot

    tol = _tolerances(tolerances)
    spec, model = schedule.spec, schedule.model
    m = model.pinocchio
    names = list(model.joint_names)
    _check_match(traj, schedule)
    units = _joint_units(m)
    W = float(sum(m.inertias[i].mass for i in range(m.njoints)) * model.gravity) or 1.0
    arrays = [traj.t, traj.q, traj.v, traj.a] + list(traj.forces.values())
    if not all(np.all(np.isfinite(np.asarray(x, float))) for x in arrays):
        from .trajectory import _jsonable

        problem = "the trajectory holds NaN or infinite values"
        return _jsonable({"ok": False, "verdict": f"FAIL (1 problem): {problem}", "summary": "", "problems": [problem],
                          "rule": traj.rule, "weight_N": W, "tolerances": tol, "phases": [], "impacts": [],
                          "transitions": [], "constraints": [], "report": {}})
    heights = {p: float(pt.height) for p, pt in spec.points.items()}
    pos_tol = [tol["position_mm"] if u == "mm" else tol["angle_mrad"] for u in units]
    vel_tol = [tol["velocity_mm_s"] if u == "mm" else tol["angular_mrad_s"] for u in units]
    btol = tol["bounds"]
    imp_tol = tol["force_rel"] * W * IMPULSE_TIME

    weights = 1.0 / np.maximum(np.array(pos_tol + vel_tol) / 1000.0, 1e-15)
    R = resimulate(traj, schedule, weights=weights, shadow=shadow)
    dyn: _Dynamics = R["dyn"]
    Qw, Vw, Aw = R["q_written"], R["v_written"], R["a_written"]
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
    for jn, js in spec.joints.items():
        jb[model.joint_index(jn)] = js

    def per_joint(arr):
        return {j: float(arr[i]) for i, j in enumerate(names)}

    phases = []
    for pi_, ph in enumerate(spec.phases):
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
                fw_state = np.array([_force_at(dyn, Qw[k], Vw[k], Aw[k, controlled], list(ph.contacts), p) for k in ks])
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
                flag(fmin_w[p] < -btol * W, f"{where}: written force {p} is negative ({fmin_w[p]:.4g} N)")
                flag(fmin_r[p] < -tol["force_rel"] * W,
                     f"{where}: the ground would have to pull at {p} (force {src} {fmin_r[p]:.4g} N)")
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
            over = max(ph.duration[0] - dur, dur - ph.duration[1])
            if over > btol:
                viol.append(float(over))
                problems.append(f"{where}: duration {dur:.6g} s outside [{ph.duration[0]:g}, {ph.duration[1]:g}] s")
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
    starts = [traj.phase_slice(ph.name).start for ph in spec.phases]
    for i, ph in enumerate(spec.phases[1:], start=1):
        s = starts[i]
        e = s - 1
        prev = spec.phases[i - 1]
        where = f"entering {ph.name}"
        nprob = len(problems)
        jump = (Qw[s] - Qw[e]) * 1000
        td = next((ev for ev in ph.enter if isinstance(ev, Touchdown)), None)
        lifts = [ev.liftoff for ev in ph.enter if not isinstance(ev, Touchdown)]
        stay = [c for c in prev.contacts if c in ph.contacts]
        item = {"phase": ph.name, "knot": int(s), "t": float(traj.t[s]),
                "position_jump": {j: float(jump[k]) for k, j in enumerate(names)}}
        for k, j in enumerate(names):
            flag(abs(jump[k]) > pos_tol[k], f"{where}: {j} jumps by {jump[k]:+.4g} {units[k]} between knots {e} and {s} (they share q)")
        flag(abs(traj.t[s] - traj.t[e]) > 1e-9, f"{where}: time jumps between knots {e} and {s}")
        for c in lifts:
            fw = float(traj.forces[c][e]) if c in traj.forces else 0.0
            fr = float(R["forces"][c][e])
            fn = _force_at(dyn, Qw[e], Vw[e], Aw[e, controlled], list(prev.contacts), c)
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
        flag(vz_minus > tol["impact_mm_s"] / 1000, f"{where}: {strike} moves away from the ground before the impact ({vz_minus:+.4g} m/s)")
        if td.law == "guard":
            jg = model.joint_index(td.joint)
            v_law = np.array(vm, float).copy()
            v_law[jg] = -td.restitution * vm[jg]
            P, resid = dyn.impulses_for(q, vm, vp, [strike] + stay)
        else:
            # the declared actuator law of each motion-controlled joint (hold, free, bounded hold)
            acts = {names[j]: td.actuator(names[j])[0] for j in controlled}
            held = [j for j in controlled if acts[names[j]].law == "hold"]
            v_law, P = dyn.newton(q, vm, strike, stay, td.restitution, held=held)
            _, resid = dyn.impulses_for(q, vm, vp, [strike] + stay)
        # the part of the written jump's momentum change (free joints) no vertical ground impulse can give
        item["unproducible_momentum_Ns"] = resid
        flag(not resid <= imp_tol, f"{where}: the written velocity jump needs {resid:.4g} N s of momentum no vertical "
                                   f"ground impulse can give (tol {imp_tol:.3g} N s)")
        pts = [strike] + stay
        item["impulses_Ns"] = {p: float(x) for p, x in zip(pts, P)}
        rec = next((t for t in (traj.info.get("transitions") or []) if t.get("phase") == ph.name), {})
        if rec.get("impulses"):
            item["impulses_written_Ns"] = rec["impulses"]
        for p, x in zip(pts, P):
            flag(not x >= -btol * W * IMPULSE_TIME, f"{where}: the impact needs the ground to pull at {p} (impulse {x:.4g} N s)")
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
        Jp = dyn.jz(q, pts)
        M = dyn.mass(q)
        gen = M @ (vp - vm)
        contact = Jp.T @ P if len(pts) else np.zeros(len(vm))
        motor = gen - contact
        mean_v = 0.5 * (vm + vp)
        item.update(kinetic_energy_before=Kb, kinetic_energy_after=Ka,
                    contact_work=float(contact @ mean_v), motor_work=float(motor[controlled] @ mean_v[controlled]),
                    motor_impulse={names[j]: float(motor[j]) for j in controlled})
        if td.law == "newton":
            _check_actuator_impulses(spec, td, names, controlled, motor, vm, btol * W * IMPULSE_TIME, item, flag, where)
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

    for i, c in enumerate(spec.constraints):
        k = resolve_knot(spec, c.at)
        what = (c.joint if c.joint else f"{c.frame}.{c.axis}") + ("_dot" if c.derivative else "")
        val, val_r = quantity(Qw[k], Vw[k], c), quantity(Qr[k], Vr[k], c)
        lo = c.equals if c.equals is not None else (-np.inf if c.min is None else c.min)
        hi = c.equals if c.equals is not None else (np.inf if c.max is None else c.max)
        over = max(lo - val, val - hi, 0.0)
        constraints.append({"what": what, "knot": int(k), "written": val, "resim": val_r, "min": lo, "max": hi, "violation": over})
        flag(over > btol, f"constraints[{i}]: {what} = {val:.6g} at knot {k} outside [{lo:.6g}, {hi:.6g}]")
    for label, knot, b in (("initial", 0, spec.initial), ("final", len(traj.t) - 1, spec.final)):
        for kind, arr in (("position", Qw), ("velocity", Vw)):
            for jn, val in getattr(b, kind).items():
                j = model.joint_index(jn)
                got = float(arr[knot, j])
                constraints.append({"what": f"{label}.{kind}.{jn}", "knot": knot, "written": got, "min": val, "max": val,
                                    "violation": abs(got - val)})
                flag(abs(got - val) > btol, f"{label} {kind} of {jn} is {got:.6g}, the schedule says {val:.6g}")

    # --- report items (apex ...) on the re-simulation ---------------------------
    report = {}
    for name, r in spec.report.items():
        if r.phase_start is not None or r.at is None:
            continue
        k = resolve_knot(spec, r.at)
        wv, rv = quantity(Qw[k], Vw[k], r), quantity(Qr[k], Vr[k], r)
        report[name] = {"knot": int(k), "written": wv, "resim": rv, "error": rv - wv}

    ok = not problems
    summary = _summary(phases, impacts, tol, W)
    if ok:
        verdict = f"PASS: {summary}"
    else:
        first = problems[0].split(" [open-loop amplification")[0]
        verdict = f"FAIL ({len(problems)} problem{'s' if len(problems) > 1 else ''}): {first}" + (
            f"; and {len(problems) - 1} more" if len(problems) > 1 else "")
    from .trajectory import _jsonable

    return _jsonable({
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
    })


def _check_actuator_impulses(spec, td, names, controlled, motor, vm, slack, item, flag, where) -> None:
    """Each motion-controlled joint's impulse at an impact against its declared law: zero when free,
    within effort limit x duration for a bounded hold (``motor``: the joint rows of M dv - J^T P)."""
    from .transcription.formulation import impulse_bounds

    law = {}
    for j in controlled:
        n = names[j]
        act, declared = td.actuator(n)
        lo, hi = impulse_bounds(spec.joints[n], act, float(vm[j]))
        x = float(motor[j])
        law[n] = {"law": act.law, "declared": declared, "duration_s": act.duration, "impulse": x,
                  "bounds": [lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None]}
        if act.law == "free":
            flag(not abs(x) <= slack, f"{where}: {n} is free at the impact but takes an impulse of {x:+.4g} (tol {slack:.3g})")
        elif not (lo - slack <= x <= hi + slack):
            flag(True, f"{where}: {n}'s impulse {x:+.4g} is outside its declared bound [{lo:.4g}, {hi:.4g}] "
                       f"(effort limit x {act.duration:g} s)")
    item["actuators"] = law


def _force_at(dyn, q, v, a_c, contacts, point) -> float:
    try:
        return float(dyn.solve(q, v, a_c, contacts)[1][contacts.index(point)])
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


def _check_match(traj, schedule) -> None:
    """The trajectory's joints and phases must be the schedule's."""
    spec, model = schedule.spec, schedule.model
    src = traj.info.get("schedule", {}).get("path", "the schedule") if traj.info else "the schedule"
    if sorted(traj.joints) != sorted(model.joint_names):
        raise InputError(f"trajectory.csv: joints {traj.joints} are not the model's {list(model.joint_names)}")
    want = [p.name for p in spec.phases]
    if traj.phase_names != want:
        raise InputError(f"trajectory.csv: phases {traj.phase_names} are not {src}'s {want}")
    for p in spec.phases:
        sl = traj.phase_slice(p.name)
        if sl.stop - sl.start != p.knots or any(traj.phase[k] != p.name for k in range(sl.start, sl.stop)):
            raise InputError(f"trajectory.csv: phase {p.name} has {sl.stop - sl.start} knots (or is split); {src} says {p.knots}")
    want_c = sorted(n for n, js in spec.joints.items() if js.control == "acceleration")
    if sorted(traj.controlled) != want_c:
        raise InputError(f"trajectory.csv: accelerations given for {traj.controlled}, the schedule controls {want_c}")


# =============================================================================
# the table
# =============================================================================
def _table(header: list[str], rows: list[list[str]], indent: str = "  ") -> list[str]:
    """Left-aligned first column, right-aligned others, widths from the content."""
    cols = len(header)
    w = [max(len(str(r[i])) for r in [header] + rows) for i in range(cols)]
    out = []
    for r in [header] + rows:
        cells = [str(r[0]).ljust(w[0])] + [str(r[i]).rjust(w[i]) for i in range(1, cols)]
        out.append(indent + "  ".join(cells).rstrip())
    return out


def _g(x, fmt=".3g") -> str:
    return format(x, fmt)


def format_report(rep: dict, title: str = "") -> str:
    """A readable multi-line text of a :func:`verify_trajectory` result."""
    out = []
    tol = rep["tolerances"]
    if title:
        out.append(title)
    out.append(f"tolerances: position {tol['position_mm']:g} mm, angle {tol['angle_mrad']:g} mrad, velocity "
               f"{tol['velocity_mm_s']:g} mm/s, {tol['angular_mrad_s']:g} mrad/s, force {100 * tol['force_rel']:g}% of the weight "
               f"({rep['weight_N']:.1f} N), penetration {tol['penetration_mm']:g} mm, bounds {tol['bounds']:g}, impact "
               f"{tol['impact_mm_s']:g} mm/s | mrad/s")
    phases = rep["phases"]
    if not phases:
        return "\n".join(out + [f"verdict: {rep['verdict']}"])
    units = phases[0]["units"]
    joints = list(units)
    out += ["", f"re-simulation from each phase's first knot ({rep['rule']} rule): error at the phase's end (max over the phase)"]
    rows = []
    for p in phases:
        judged = p["judged_by"]
        if p.get("shadow"):
            judged += f" (amplification {p['shadow']['amplification']:.2g})"
        rows.append([p["name"], str(p["knots"]), f"{p['duration_s']:.4f}"]
                    + [f"{p['state_error_end'][j]:+.3g} ({p['state_error_max'][j]:.3g})" for j in joints]
                    + [judged, "ok" if p["ok"] else "FAIL"])
    out += _table(["phase", "knots", "dur [s]"] + [f"{j} [{units[j]}]" for j in joints] + ["judged by", ""], rows)
    out += ["", "velocity error at the phase's end (max over the phase)"]
    rows = [[p["name"]] + [f"{p['velocity_error_end'][j]:+.3g} ({p['velocity_error_max'][j]:.3g})" for j in joints] for p in phases]
    out += _table(["phase"] + [f"{j}_dot [{units[j]}/s]" for j in joints], rows)
    out += ["", "one-step error: each interval re-simulated from its written first knot (max over the phase)"]
    rows = [[p["name"]] + [_g(p["one_step_error_max"][j]) for j in joints] + [_g(p["one_step_velocity_error_max"][j]) for j in joints]
            for p in phases]
    out += _table(["phase"] + [f"{j} [{units[j]}]" for j in joints] + [f"{j}_dot [{units[j]}/s]" for j in joints], rows)
    sh_rows = []
    for p in phases:
        sh = p.get("shadow")
        if not sh:
            continue
        corr = ", ".join(f"{j} {sh['correction'][j]:+.2g}" for j in joints if sh["correction"][j] != 0)
        sh_rows.append([p["name"], f"{sh['amplification']:.3g}", corr or "-", f"{sh['normalized_error']:.3g}",
                        "within tolerances" if p["judged_by"] == "shadowed" else "no"])
    if sh_rows:
        out += ["", "open-loop sensitive phases: the start within the tolerances that keeps the re-simulation closest (shadowing)"]
        out += _table(["phase", "amplification", f"start correction [{'/'.join(sorted(set(units.values())))}]",
                       "max error / tol", "shadowed"], sh_rows)
    out += ["", "contact forces (re-simulated against written), geometry and bounds"]
    rows = []
    for p in phases:
        fe = ", ".join(f"{c} {p['force_error_max_N'][c]:.3g} N ({100 * p['force_error_rel'][c]:.2g}%)" for c in p["force_error_max_N"]) or "-"
        fm = ", ".join(f"{c} {v:.4g}" for c, v in p["force_min_resim_N"].items()) or "-"
        gp = ", ".join(f"{c} {max(p['contact_gap_written_mm'][c], p['contact_gap_resim_mm'][c]):.2g}" for c in p["contact_gap_written_mm"]) or "-"
        cl = ", ".join(f"{c} {v:.3g}" for c, v in p["clearance_min_mm"].items()) or "-"
        rows.append([p["name"], fe, fm, gp, cl, f"{p['bound_violation_max']:.2g}"])
    out += _table(["phase", "force error max (% weight)", "min force needed [N]", "contact gap [mm]", "min clearance [mm]",
                   "bounds"], rows)
    if rep["impacts"] or rep["transitions"]:
        out += ["", "transitions"]
        for it in rep["transitions"]:
            mxj = max(abs(v) for v in it["velocity_jump"].values())
            lo = ", ".join(f"{c} force {d['force_written_N']:.3g} N (the written state needs {d['force_needed_N']:.3g} N)"
                           for c, d in it.get("liftoff", {}).items())
            out.append(f"  entering {it['phase']} (knot {it['knot']}, t = {it['t']:.4f} s), no impact: velocity jump "
                       f"{mxj:.3g} mm/s|mrad/s; lift-off: {lo or '-'}")
        for it in rep["impacts"]:
            imp = ", ".join(f"{p} {v:.4g}" for p, v in it["impulses_Ns"].items())
            wr = it.get("impulses_written_Ns")
            wrs = (" (written " + ", ".join(f"{p} {v:.4g}" for p, v in wr.items()) + ")") if wr else ""
            extra = f", unproducible momentum {it['unproducible_momentum_Ns']:.3g} N s" if "unproducible_momentum_Ns" in it else ""
            out.append(f"  entering {it['phase']} (knot {it['knot']}, t = {it['t']:.4f} s): {it['touchdown']} strikes "
                       f"({it['law']}, e = {it['restitution']:g}) at {it['strike_height_mm']:+.2g} mm, approaching at "
                       f"{it['approach_velocity']:+.3f} m/s")
            lo = ", ".join(f"{c} (force before {d['force_written_N']:.3g} N, the written state needs {d['force_needed_N']:.3g} N; "
                           f"leaves at {d.get('velocity_after', float('nan')):+.3f} m/s)" for c, d in it.get("liftoff", {}).items())
            out.append(f"      v+ against the law: max {it['velocity_error_max']:.3g} mm/s|mrad/s; impulse needed [N s] "
                       f"{imp}{wrs}{extra}" + (f"; lift-off: {lo}" if lo else ""))
            out.append(f"      kinetic energy {it['kinetic_energy_before']:.4g} -> {it['kinetic_energy_after']:.4g} J "
                       f"(ground work {it['contact_work']:+.4g} J, motor work {it['motor_work']:+.4g} J)")
    if rep.get("report"):
        out.append("")
        for k, r in rep["report"].items():
            out.append(f"report {k} (knot {r['knot']}): written {r['written']:.6g}, re-simulated {r['resim']:.6g} "
                       f"(error {r['error']:+.3g})")
    if rep["problems"]:
        out += ["", f"problems ({len(rep['problems'])}):"]
        out += [f"  - {p}" for p in rep["problems"]]
    out += ["", f"verdict: {rep['verdict']}"]
    return "\n".join(out)


# =============================================================================
# the command
# =============================================================================
def _nonneg(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return v


def add_command(subparsers) -> None:
    """Register ``ollie-mb verify DIR [--tol-* ...]``."""
    d = DEFAULT_TOLERANCES
    p = subparsers.add_parser(
        "verify", help="check a written trajectory by independent re-simulation",
        description="Re-simulate each phase of a solved trajectory from its first knot (SciPy DOP853, numeric Pinocchio "
                    "constrained dynamics; no optimizer), and check the state error, contact forces, penetration, bounds "
                    "and the impact laws against tolerances. Exit 0 within tolerances, 1 not, 2 unreadable input.")
    p.add_argument("folder", metavar="DIR", help="a folder with trajectory.csv and solution.json")
    p.add_argument("--schedule", metavar="FILE", help="the schedule file to use instead of the one recorded in solution.json "
                                                      "(its sha256 must still match the recorded one)")
    p.add_argument("--tol-position", type=_nonneg, metavar="MM", default=d["position_mm"],
                   help=f"re-simulated length error and position jumps, mm (default {d['position_mm']:g})")
    p.add_argument("--tol-angle", type=_nonneg, metavar="MRAD", default=d["angle_mrad"],
                   help=f"re-simulated angle error, mrad (default {d['angle_mrad']:g})")
    p.add_argument("--tol-velocity", type=_nonneg, metavar="MM/S", default=d["velocity_mm_s"],
                   help=f"re-simulated linear-velocity error, mm/s (default {d['velocity_mm_s']:g})")
    p.add_argument("--tol-angular-velocity", type=_nonneg, metavar="MRAD/S", default=d["angular_mrad_s"],
                   help=f"re-simulated angular-velocity error, mrad/s (default {d['angular_mrad_s']:g})")
    p.add_argument("--tol-force-rel", type=_nonneg, metavar="X", default=d["force_rel"],
                   help=f"contact-force error as a fraction of the total weight (default {d['force_rel']:g})")
    p.add_argument("--tol-penetration", type=_nonneg, metavar="MM", default=d["penetration_mm"],
                   help=f"depth of a point below its height, and an active contact's gap, mm (default {d['penetration_mm']:g})")
    p.add_argument("--tol-bounds", type=_nonneg, metavar="X", default=d["bounds"],
                   help=f"bound and constraint violation, SI units (forces x weight) (default {d['bounds']:g})")
    p.add_argument("--tol-impact", type=_nonneg, metavar="MM/S", default=d["impact_mm_s"],
                   help=f"post-impact velocity against the declared law, mm/s or mrad/s (default {d['impact_mm_s']:g})")
    p.add_argument("--no-shadow", action="store_true",
                   help="judge every phase by its open-loop re-simulation from the first knot only (no shadowing correction "
                        "of the first knot for open-loop unstable phases)")
    p.add_argument("--json", metavar="FILE", help="also write the report as JSON to FILE")
    p.set_defaults(func=cmd_verify)


def cmd_verify(args) -> int:
    import json

    from .trajectory import Trajectory, _jsonable, atomic_write

    traj = Trajectory.read(args.folder)
    sch = schedule_of(traj, args.schedule)
    tol = {"position_mm": args.tol_position, "angle_mrad": args.tol_angle, "velocity_mm_s": args.tol_velocity,
           "angular_mrad_s": args.tol_angular_velocity, "force_rel": args.tol_force_rel,
           "penetration_mm": args.tol_penetration, "bounds": args.tol_bounds, "impact_mm_s": args.tol_impact}
    rep = verify_trajectory(traj, sch, tol, shadow=not args.no_shadow)
    i = traj.info
    title = (f"verify {args.folder}: '{sch.spec.name}', {len(traj.t)} knots, {traj.rule} rule, "
             f"solver {'succeeded' if i.get('success') else 'did NOT succeed'} ({i.get('status', '?')})")
    print(format_report(rep, title))
    if args.json:
        try:
            atomic_write(Path(args.json), json.dumps(_jsonable(rep), indent=2) + "\n")
        except OSError as exc:
            raise InputError(f"{args.json}: cannot write the report: {exc.strerror or exc}") from None
    return 0 if rep["ok"] else 1
