"""The plan a controller tracks: a solved trajectory cut into its phases, in the model's coordinates.

:class:`Plan` holds, per phase (a *stage* of the tracking controller), the knot times
(s), the knot states ``x = (q, v)`` in the model's joint order (SI), the planned
controls ``u`` (the motion-controlled joints' accelerations), the active contacts and
the events that enter it (from the schedule).  :meth:`Plan.reference` interpolates
within one phase consistently with the transcription rule (trapezoidal: cubic
Hermite positions, linear velocities and controls; Euler: linear positions,
piecewise-constant velocities and controls), reusing
:meth:`ollie_mb.trajectory.Trajectory.state` on the phase's own knots, so a clock
clipped to a phase's end never reads the next phase's post-impact state.

*Resting contacts.*  A point a phase declares lifted (``enter: [{liftoff: P}]``) may
stay on the ground with zero force for the phase's first knots (the phase before sat
on its duration bound; its clearance bound is active): the plan's real lift-off is
later.  Such a phase becomes two stages: ``NAME (P resting)`` with P held as a contact
(the constrained dynamics the plan actually follows there), then ``NAME`` from the
knot where P leaves its height by more than ``GRAZE``.  The same at a phase's end: a
contact P that the next phase lifts smoothly may carry no force (within ``REST_FORCE``
of the weight) over the phase's last knots (the force's bound active: the plan's real
lift-off is earlier, where the force reached zero; on the default ollie with
``transcription.contact_projection`` and with Hermite-Simpson, 22 ms and 15 ms before
``both_down`` ends).  Such a phase becomes ``NAME`` up to the first knot of no force,
then ``NAME (P resting)`` to its end, P held and resting (its early lift-off a graze,
as at a phase's start).

*The reference* (``reference``): ``"consistent"`` (default) tracks the model's own motion near the knots
(:class:`~ollie_mb.track.reference.ModelMotion`, verify's re-simulation, shadowed where verify shadows):
``X`` and each stage's ``X`` are its knot states and :meth:`Plan.reference` its dense output; ``"knots"`` tracks
the plan's knots as before (:meth:`Plan.plan_reference`).  ``X_plan`` (and ``Stage.X_plan``) always hold the plan's
own knots.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..schedule import Touchdown
from ..trajectory import Trajectory

REFERENCE = "dynamics"  # between knots: "dynamics" (velocities from the knot accelerations) or "rule" (see reference)
GRAZE = 1e-6  # m: a declared lift-off point within this of its height still rests on the ground
REST_FORCE = 1e-6  # x the weight: a contact force within this of zero is none (IPOPT's bound relaxation: 1e-8)


@dataclass
class Stage:
    """One phase of the plan: ``t`` (K), ``X`` (K x 2n), ``U`` (K x nu), contacts, entry events."""

    name: str
    index: int
    knots: np.ndarray  # global knot indices
    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    contacts: list
    touchdown: object = None  # the schedule's Touchdown entering this phase, or None
    liftoffs: list = field(default_factory=list)
    sub: object = None  # Trajectory of this phase's knots only
    phase: str = ""  # the schedule's phase this stage is (part of)
    resting: list = field(default_factory=list)  # points the plan keeps on the ground with no force in this stage
    X_plan: object = None  # the plan's own knot states (X: the tracked reference's, see Plan)

    @property
    def t0(self) -> float:
        return float(self.t[0])

    @property
    def t1(self) -> float:
        return float(self.t[-1])


def plant_limits(spec) -> list[str]:
    """What a schedule uses that the tracking plant (:mod:`.dynamics`) does not simulate, in words (empty: none)."""
    out = []
    forced = [n for n, js in spec.joints.items() if js.control == "effort"]
    if forced:
        out.append(f"force-controlled joints ({', '.join(forced)})")
    for kind, names in (
        ("contacts on another body's surface", [n for n, p in spec.points.items() if p.surface_frame]),
        ("surfaces whose normal is not +z", [n for n, p in spec.points.items()
                                             if p.normal[0] != 0 or p.normal[1] != 0 or not p.normal[2] > 0]),
        ("rolling discs", [n for n, p in spec.points.items() if p.radius]),
        ("friction", sorted({c for ph in spec.phases for c, f in ph.friction.items() if f != "frictionless"}
                            | {ev.touchdown for ph in spec.phases for ev in ph.enter
                               if isinstance(ev, Touchdown) and ev.friction not in (None, "frictionless")})),
    ):
        if names:
            out.append(f"{kind} ({', '.join(names)})")
    for ph in spec.phases:
        landing = [ev.touchdown for ev in ph.enter if isinstance(ev, Touchdown)]
        if len(landing) > 1:
            out.append(f"points landing together into phase '{ph.name}' ({', '.join(landing)})")
    return out


def _check_trackable(schedule, reference: str) -> None:
    """The reference kind is known and the plant simulates what the plan uses (:func:`plant_limits`)."""
    from ..errors import InputError
    from .reference import KINDS

    if reference not in KINDS:
        raise InputError(f"tracking reference: expected one of {', '.join(KINDS)}, got {reference!r}")
    unsupported = plant_limits(schedule.spec)
    if unsupported:
        raise InputError(f"{schedule.path}: ollie-mb track's plant simulates motion-controlled actuators and "
                         f"frictionless point contacts on the world's horizontal ground, one touchdown per impact; "
                         f"this plan has {'; '.join(unsupported)}, which it would simulate wrongly, so it is not "
                         f"tracked (solve and verify handle them)")


class Plan:
    """A solved trajectory and its schedule, as the tracking controller reads them."""

    def __init__(self, traj: Trajectory, schedule, reference: str = "consistent"):
        _check_trackable(schedule, reference)
        spec, model = schedule.spec, schedule.model
        self.traj, self.schedule = traj, schedule
        self.names = list(model.joint_names)
        n = self.n = len(self.names)
        self.controlled = sorted(model.joint_index(j) for j, js in spec.joints.items() if js.control == "acceleration")
        self.input_names = [self.names[j] + "_ddot" for j in self.controlled]
        self.state_names = self.names + [j + "_dot" for j in self.names]
        self.rule = traj.rule
        order = [self.names.index(j) for j in traj.joints]
        T = len(traj.t)
        q, v, a = np.zeros((T, n)), np.zeros((T, n)), np.zeros((T, n))
        q[:, order], v[:, order], a[:, order] = traj.q, traj.v, traj.a
        self.X = np.hstack([q, v])
        self.U = a[:, self.controlled]
        self.points = {p: pt.frame for p, pt in spec.points.items()}
        self.heights = {p: float(pt.height) for p, pt in spec.points.items()}
        self.stages: list[Stage] = []
        kin = (model.pinocchio, model.pinocchio.createData())  # for the points' gaps
        for i_ph in range(len(spec.phases)):
            self._phase_stages(i_ph, (q, v, a), kin)
        # restitution of each point that the schedule lets touch down (the first declaration), for the simulation
        self.restitution: dict[str, float] = {}
        for st in self.stages:
            if st.touchdown is not None:
                self.restitution.setdefault(st.touchdown.touchdown, float(st.touchdown.restitution))
        self.contact_points = sorted({c for st in self.stages for c in st.contacts})
        bounds = [spec.joints[self.names[j]] for j in self.controlled]
        self.u_min = np.array([(js.acceleration or (-np.inf, np.inf))[0] for js in bounds], float)
        self.u_max = np.array([(js.acceleration or (-np.inf, np.inf))[1] for js in bounds], float)
        self.effort_bounds = [(js.effort, js.torque_speed) for js in bounds]
        self._set_reference(reference)

    def _gap(self, q, kin, p: str) -> float:
        """Point ``p``'s height above its ground at the configuration ``q`` (m)."""
        import pinocchio as pin

        m, data = kin
        pin.framesForwardKinematics(m, data, q)
        return data.oMf[m.getFrameId(self.points[p])].translation[2] - self.heights[p]

    def _add(self, qva, name, ks, contacts, td, lifts, phase, resting=()):
        """A controller stage over the knots ``ks`` (``qva``: the plan's positions, velocities, accelerations)."""
        q, v, a = qva
        traj = self.traj
        sub = Trajectory(joints=self.names, controlled=[self.names[j] for j in self.controlled], t=traj.t[ks],
                         phase=[phase] * len(ks), q=q[ks], v=v[ks], a=a[ks], forces={}, rule=traj.rule)
        self.stages.append(Stage(name, len(self.stages), ks, traj.t[ks].copy(), self.X[ks], self.U[ks], list(contacts),
                                 td, list(lifts), sub, phase, list(resting)))

    def _unloaded_from(self, ks, i_ph):
        """``(j, points)``: the contacts the next phase lifts smoothly that carry no force from local knot ``j`` to
        the phase's end (``j`` < the last knot), or ``(None, [])``."""
        from ..model import total_weight

        spec, traj = self.schedule.spec, self.traj
        weight = total_weight(self.schedule.model)
        if i_ph + 1 >= len(spec.phases):
            return None, []
        nxt = spec.phases[i_ph + 1]
        if any(isinstance(ev, Touchdown) for ev in nxt.enter):
            return None, []
        lifts = [ev.liftoff for ev in nxt.enter if not isinstance(ev, Touchdown)]
        pts = [p for p in lifts if p in traj.forces and len(ks) > 2
               and abs(traj.forces[p][ks[-2]]) <= REST_FORCE * weight]
        if not pts:
            return None, []
        j = len(ks) - 2
        while j > 1 and all(abs(traj.forces[p][ks[j - 1]]) <= REST_FORCE * weight for p in pts):
            j -= 1
        return j, pts

    def _phase_stages(self, i_ph: int, qva, kin) -> None:
        """The controller stages of phase ``i_ph``: the phase itself, or split where a point it declares lifting
        still rests on its height (no force) for its first knots, or where a point the next phase lifts carries
        no force over its last knots (the plan's real lift-off is where it leaves)."""
        ph = self.schedule.spec.phases[i_ph]
        sl = self.traj.phase_slice(ph.name)
        ks = np.arange(sl.start, sl.stop)
        td = next((ev for ev in ph.enter if isinstance(ev, Touchdown)), None)
        lifts = [ev.liftoff for ev in ph.enter if not isinstance(ev, Touchdown)]
        q = qva[0]
        resting = [p for p in lifts if td is None and len(ks) > 2 and abs(self._gap(q[ks[1]], kin, p)) < GRAZE]
        if resting:
            last = 0
            while last + 1 < len(ks) - 1 and all(abs(self._gap(q[ks[last + 1]], kin, p)) < GRAZE for p in resting):
                last += 1
            self._add(qva, f"{ph.name} ({', '.join(resting)} resting)", ks[: last + 1], list(ph.contacts) + resting,
                      None, [], ph.name, resting)
            self._add(qva, ph.name, ks[last:], ph.contacts, None, lifts, ph.name)
            return
        j, unloaded = self._unloaded_from(ks, i_ph)
        if j is None:
            self._add(qva, ph.name, ks, ph.contacts, td, lifts, ph.name)
        else:  # the phase's last knots carry no force at a point the next phase lifts: it rests there
            self._add(qva, ph.name, ks[: j + 1], ph.contacts, td, lifts, ph.name)
            self._add(qva, f"{ph.name} ({', '.join(unloaded)} resting)", ks[j:], ph.contacts, None, [], ph.name,
                      unloaded)

    def _set_reference(self, reference: str) -> None:
        """The reference tracked: the plan's knots (``X_plan``) or the model's motion near them (``X``;
        :mod:`.reference`)."""
        self.X_plan = self.X
        for st in self.stages:
            st.X_plan = st.X
        self.reference_kind = reference
        self.motion = None
        if reference == "consistent":
            from .reference import ModelMotion

            self.motion = ModelMotion(self)
            self.X = self.motion.X
            for st in self.stages:
                st.X = self.motion.knot_states(st)

    @property
    def reference_summary(self) -> dict:
        """Which reference is tracked and how far it is from the plan's knots (mm, mrad, mm/s, mrad/s)."""
        if self.motion is None:
            return {"kind": "knots", "error_to_knots": {k: 0.0 for k in self.state_names}}
        return self.motion.summary

    @property
    def duration(self) -> float:
        return float(self.traj.t[-1] - self.traj.t[0])

    @property
    def t_start(self) -> float:
        return float(self.traj.t[0])

    @property
    def t_end(self) -> float:
        return float(self.traj.t[-1])

    def knot_accelerations(self, s: int) -> np.ndarray:
        """Every joint's acceleration (K x n) at stage ``s``'s knots under the plan's controls and the stage's
        contacts, from the model's constrained dynamics (numeric Pinocchio; cached)."""
        cache = self.__dict__.setdefault("_acc", {})
        if s not in cache:
            from .lqr import plan_dynamics

            dyn = self.__dict__.get("_dyn") or self.__dict__.setdefault("_dyn", plan_dynamics(self))
            st, n = self.stages[s], self.n
            cache[s] = np.array([dyn.solve(x[:n], x[n:], u, list(st.contacts))[0] for x, u in zip(st.X_plan, st.U)])
        return cache[s]

    def reference(self, s: int, tau: float):
        """``(x_ref, u_ref)`` of stage ``s`` at plan time ``tau``: the tracked reference, the model's motion
        (:class:`~ollie_mb.track.reference.ModelMotion`) or with ``reference="knots"`` :meth:`plan_reference`."""
        if self.motion is not None:
            return self.motion.reference(self, s, tau)
        return self.plan_reference(s, tau)

    def plan_reference(self, s: int, tau: float):
        """``(x, u)`` of the plan's own knots of stage ``s`` at plan time ``tau``.

        Past the stage's end: its last knot.  Before its start, a stage entered by a lift-off (on the running clock,
        early): the state is the stage before's reference at ``tau`` (the plan's motion at that time; the stage's
        first knot would be a reference up to the early lift-off's lead ahead), the control the stage's first (the
        plan's command once the point is off).

        Between knots, with ``REFERENCE = "dynamics"`` (default) and the trapezoidal rule: the velocities are the
        integral of the knot accelerations linear in time, ``v = v_k + h (a_k s + (a_k+1 - a_k) s^2 / 2)`` (they
        meet both knots by the rule), the positions the cubic Hermite of the knots' ``q, v``, the controls linear.
        A velocity linear between knots (``"rule"``: the transcription's own interpolation, positions its
        integral) is off the motion by ``h^2 jerk / 8`` mid-interval, which the gains of the one-wheel phases
        (1e4 rad/s^2 per rad/s) turned into a spurious command of about 1.3 rad/s^2, one-signed, on the default
        ollie.  Other rules: ``"rule"``.
        """
        st = self.stages[s]
        if tau < st.t0 and s > 0 and st.touchdown is None:
            return self.plan_reference(s - 1, tau)[0], st.U[0].copy()
        tau = min(max(tau, st.t0), st.t1)
        if len(st.t) < 2 or st.t1 <= st.t0:
            q, v = st.sub.state(tau)
            return np.concatenate([q, v]), st.U[0].copy()
        if self.rule == "trapezoidal" and REFERENCE == "dynamics":
            k = int(np.clip(np.searchsorted(st.t, tau, side="right") - 1, 0, len(st.t) - 2))
            while k + 1 < len(st.t) - 1 and st.t[k + 1] <= tau and st.t[k + 1] == st.t[k + 2]:
                k += 1
            h = st.t[k + 1] - st.t[k]
            if h > 0:
                A = self.knot_accelerations(s)
                n = self.n
                x0, x1, a0, a1 = st.X_plan[k], st.X_plan[k + 1], A[k], A[k + 1]
                w = (tau - st.t[k]) / h
                v = x0[n:] + h * (a0 * w + (a1 - a0) * (0.5 * w * w))
                h00, h10, h01, h11 = 2 * w**3 - 3 * w**2 + 1, w**3 - 2 * w**2 + w, -2 * w**3 + 3 * w**2, w**3 - w**2
                q = h00 * x0[:n] + h10 * h * x0[n:] + h01 * x1[:n] + h11 * h * x1[n:]
                return np.concatenate([q, v]), st.U[k] + w * (st.U[k + 1] - st.U[k])
        q, v = st.sub.state(tau)
        if self.rule == "trapezoidal":
            u = np.array([np.interp(tau, st.t, st.U[:, i]) for i in range(st.U.shape[1])])
        else:
            k = min(int(np.searchsorted(st.t, tau, side="right") - 1), len(st.t) - 1)
            u = st.U[k].copy()
        return np.concatenate([q, v]), u
