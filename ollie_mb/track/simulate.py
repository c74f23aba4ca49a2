"""Event-triggered closed-loop simulation of a plan with numeric Pinocchio and SciPy: the *plant* (a model,
possibly not the plan's) integrated by ``solve_ivp`` with terminal events the simulated state triggers
(touchdowns through Newton's impact law, lift-offs at a zero force), the controller on a clock restarted at
each detected impact, and the perturbations (initial offsets, model arguments, effort noise, ground offsets).
The method and its reasons: docs/tracking.md."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..numeric import SimulationFailure
from .dynamics import PlantDynamics

RTOL, ATOL = 1e-8, 1e-10
REST_SPEED = 1e-3  # m/s: a point landing slower than this after its impact stays down (no Zeno bouncing)
MAX_EVENTS = 200
METHOD = "LSODA"  # stiff-aware: the closed loop on one wheel is stiff (gains of 1e5 rad/s^2 per rad)
FALLBACK = "Radau"  # the integrator of a segment whose event location failed with METHOD
MAX_EVALUATIONS = 2_000_000
TOUCH_TOL = 1e-7  # m: a point touches down when it is this far below its height (a lifted contact starts at 0),
TOUCH_MARGIN = 1e-9  # m: or, one that starts a segment deeper (a held contact drifted below its height, then
# released), when it is this far below where it started: before, such a point never touched down and fell through
# the ground (the Hermite-Simpson ollie's front wheel, held at -1.135e-7 m, released by the back wheel's grazing
# landing and sinking, at rtol 1e-7).  A bounce leaves from -TOUCH_TOL: its next touchdown 1e-9 m deeper.
GRAZE_INTO_RESTING = True  # an early lift-off into a resting stage is a graze, as one within it (robustness._hop)
KEEP_PRESSED = True  # a lift-off that switches the controller: the point stays if the new command presses it again
BLEND = 0.0  # s: bumpless transfer at a switch on a lift-off event (0: none)
FORCE_MARGIN = None  # x the controller model's weight: the force the feedback correction leaves every pressed sensed
# contact at least (force_safe_command); None: the correction is not limited (the default)


@dataclass
class Perturbation:
    """What differs from the plan (all zero: the nominal run)."""

    offset: np.ndarray | None = None  # initial state offset (2n, SI), before projection on the contacts
    model_args: dict = field(default_factory=dict)  # xacro arguments of the plant
    effort_noise: float = 0.0  # N m (or N), standard deviation
    noise_rate: float = 100.0  # Hz
    ground: dict = field(default_factory=dict)  # point -> ground height offset (m)
    seed: int = 0

    @property
    def nominal_model(self) -> bool:
        return not self.model_args


class Controller:
    """Stage-switching tracking controller on the plan (``gains`` None: open loop)."""

    def __init__(self, plan, gains=None):
        self.plan, self.gains = plan, gains
        self.stage = 0
        self.t_switch = plan.t_start
        self.log = []  # (t, stage)
        self.blend = None
        self.handed_over = False  # entered the current stage at its planned time; its lift-off is still to come
        self._k = {}
        if gains is not None:
            for st in plan.stages:
                self._k[st.index] = (gains.parts[st.index] if gains.parts and st.index in gains.parts
                                     else (gains.t[st.knots], gains.K[st.knots]))

    def clock(self, t: float) -> float:
        return t - self.t_switch + self.plan.stages[self.stage].t0

    def switch(self, s: int, t: float, x=None, keep_clock: bool = False) -> None:
        """Track stage ``s`` from ``t``; with the state ``x``, a bumpless transfer: the difference between the old and
        the new stage's commands at ``t`` fades out linearly over ``BLEND`` s (the command stays continuous)."""
        if x is not None:
            old = self._raw(t, x)
        tau = self.clock(t)
        self.stage, self.t_switch = s, t
        if keep_clock:  # the plan's clock runs on through the switch: clock(t) unchanged
            self.t_switch = t + self.plan.stages[s].t0 - tau
        self.blend = None
        if x is not None:
            self.blend = (t, old - self._raw(t, x))
        self.log.append((t, s))

    def gain(self, s: int, tau: float):
        tk, Kk = self._k[s]
        if len(tk) < 2 or tau <= tk[0]:
            return Kk[0]
        if tau >= tk[-1]:
            return Kk[-1]
        k = int(np.searchsorted(tk, tau, side="right") - 1)
        w = (tau - tk[k]) / (tk[k + 1] - tk[k])
        return (1 - w) * Kk[k] + w * Kk[k + 1]

    def _raw(self, t: float, x) -> np.ndarray:
        s = self.stage
        tau = self.clock(t)
        x_ref, u_ref = self.plan.reference(s, tau)
        return u_ref if self.gains is None else u_ref - self.gain(s, tau) @ (np.asarray(x) - x_ref)

    def command(self, t: float, x) -> np.ndarray:
        """The saturated control (the motion-controlled joints' accelerations) at ``t`` in state ``x``."""
        u = self._raw(t, x)
        if self.blend is not None and t < self.blend[0] + BLEND:
            u = u + self.blend[1] * max(0.0, 1.0 - (t - self.blend[0]) / BLEND)
        return np.clip(u, self.plan.u_min, self.plan.u_max)

    def feedforward(self, t: float) -> np.ndarray:
        """The reference's control at ``t`` (no feedback), saturated as :meth:`command`."""
        return np.clip(self.plan.reference(self.stage, self.clock(t))[1], self.plan.u_min, self.plan.u_max)


def force_safe_command(dyn, q, v, contacts, u_ff, u, margin: float = 0.0):
    """``u`` with its feedback part ``u - u_ff`` scaled by the largest factor in [0, 1] under which no sensed contact
    that the feedforward ``u_ff`` presses (force >= 0 in ``dyn``, the controller's model) is pulled (force < 0): the
    correction may unload a contact to zero but not lift it.  The forces are affine in the controls (the
    motion-controlled joints' accelerations prescribed), so two solves give them for every factor.  ``u`` itself
    when no contact limits it.  ``margin`` (N): the correction keeps each pressed force at least ``min(margin, its
    feedforward force)`` (a margin against the model's error: under model mismatch the plant's forces differ)."""
    if not contacts:
        return u
    _, l0, _ = dyn.solve(q, v, u_ff, list(contacts))
    _, l1, _ = dyn.solve(q, v, u, list(contacts))
    a = 1.0
    for f0, f1 in zip(l0, l1):
        floor = min(margin, f0)
        if f0 >= 0.0 and f1 < floor:
            a = min(a, (f0 - floor) / (f0 - f1))
    return u if a >= 1.0 else u_ff + a * (u - u_ff)


@dataclass
class Segment:
    t0: float
    t1: float
    sol: object  # dense output
    contacts: tuple
    stage: int
    t_switch: float


@dataclass
class Run:
    """A simulated run: dense segments, events, and how it ended."""

    segments: list
    events: list  # dicts: t, kind, point, scheduled, stage, impulses, ...
    status: str  # "completed" (reached t_end) or "failed: ..."
    x_end: np.ndarray
    contacts_end: tuple
    stage_end: int
    t_end: float
    evaluations: int = 0

    def sample(self, times):
        """States (len(times) x 2n), contacts and stage at ``times`` (within the simulated span)."""
        X, C, S, TS = [], [], [], []
        for t in times:
            seg = next((g for g in self.segments if g.t0 <= t <= g.t1), self.segments[-1])
            tt = min(max(t, seg.t0), seg.t1)
            X.append(seg.sol(tt) if seg.sol is not None else np.full(0, np.nan))
            C.append(seg.contacts)
            S.append(seg.stage)
            TS.append(seg.t_switch)
        return np.array(X), C, np.array(S), np.array(TS)


def project_initial(plan, model, x0, contacts, heights):
    """``x0`` moved onto ``contacts`` (free joints' positions by Gauss-Newton, velocities by least squares)."""
    from ..model import solve_configuration

    n = plan.n
    x = np.array(x0, float)
    if not contacts:
        return x
    free = [plan.names[j] for j in range(n) if j not in plan.controlled]
    frames = {plan.points[c]: heights[c] for c in contacts}
    x[:n] = solve_configuration(model, x[:n], frames, free)
    dyn = PlantDynamics(model.pinocchio, plan.points, plan.controlled)
    J = dyn.jz(x[:n], list(contacts))
    fj = [j for j in range(n) if j not in plan.controlled]
    dv = np.linalg.lstsq(J[:, fj], -(J @ x[n:]), rcond=None)[0]
    x[n + np.array(fj)] += dv
    return x


def simulate(plan, gains=None, perturbation: Perturbation | None = None, settle: float = 0.5, hold="hold",
             rtol: float = RTOL, atol: float = ATOL, plant_model=None, x0=None, servo: bool = False,
             force_margin: float | None = None) -> Run:
    """Simulate ``plan`` under ``gains`` (None: open loop) from the plan's first knot (plus the perturbation's
    offset) to the plan's end plus ``settle`` s.  ``plant_model``: the plant's :class:`~ollie_mb.model.Model`
    (default: the plan's with the perturbation's model arguments).  ``servo``: the motor is an acceleration servo
    (its effort is what the *plant* needs for the commanded acceleration, then limits and noise), instead of the
    default computed torque from the controller's (the plan's) model; the two differ only under model mismatch.
    ``force_margin`` (a fraction of the weight; default ``FORCE_MARGIN``, None: off): the feedback correction scaled
    so that it leaves every sensed contact that the feedforward presses at least that force in the controller's model
    (:func:`force_safe_command`): the correction lifts no contact."""
    return _Simulation(plan, gains, perturbation or Perturbation(), settle, hold, rtol, atol, plant_model, x0, servo,
                       force_margin).run()


class _Simulation:
    """One closed- (or open-) loop run of :func:`simulate`: the plant and the controller's model, the state, the
    contacts held, and the segments and events so far."""

    def __init__(self, plan, gains, pert, settle, hold, rtol, atol, plant_model, x0, servo, force_margin):
        from ..model import load_model

        self.plan, self.pert, self.hold, self.rtol, self.atol, self.servo = plan, pert, hold, rtol, atol, servo
        nominal = plan.schedule.model
        if plant_model is None:
            plant_model = nominal if pert.nominal_model else load_model(nominal.path, {**nominal.args, **pert.model_args})
        self.plant = PlantDynamics(plant_model.pinocchio, plan.points, plan.controlled)
        self.ctrl_dyn = self.plant if plant_model is nominal else PlantDynamics(nominal.pinocchio, plan.points,
                                                                                 plan.controlled)
        self.ctrl = Controller(plan, gains)
        fm = FORCE_MARGIN if force_margin is None else force_margin
        self.safe = fm is not None and gains is not None
        self.margin = float(fm or 0.0) * self.ctrl_dyn.weight
        self.n = plan.n
        self.heights = {p: h + float(pert.ground.get(p, 0.0)) for p, h in plan.heights.items()}
        limited = any(e is not None or ts is not None for e, ts in plan.effort_bounds)
        self.exact = (plant_model is nominal or servo) and pert.effort_noise == 0 and not limited
        self.t_end = plan.t_end + settle
        rng = np.random.default_rng(pert.seed)
        if pert.effort_noise > 0:
            self.nt = np.arange(plan.t_start, self.t_end + 2.0 / pert.noise_rate, 1.0 / pert.noise_rate)
            self.nw = rng.normal(0.0, pert.effort_noise, size=(len(self.nt), len(plan.controlled)))
        self.contacts = tuple(plan.stages[0].contacts)
        if x0 is None:
            x0 = plan.X[0] + (pert.offset if pert.offset is not None else 0.0)
            x0 = project_initial(plan, plant_model, x0, self.contacts, self.heights)
        self.x = np.array(x0, float)
        self.count = 0
        self.segments, self.events, self.status, self.t = [], [], "completed", plan.t_start

    # --- the model of the machine ------------------------------------------------------------
    def effort(self, t, q, v, u, C):
        """The motor's effort (N m) for the commanded accelerations ``u``: from the controller's model (or the
        plant's, as a servo), within the effort bounds and the torque-speed line, plus the effort noise."""
        plan, pert = self.plan, self.pert
        _, _, tau = (self.plant if self.servo else self.ctrl_dyn).solve(q, v, u, list(C))
        tc = tau[plan.controlled]
        for i, (rng_e, ts) in enumerate(plan.effort_bounds):
            if rng_e is not None:
                tc[i] = min(max(tc[i], rng_e[0]), rng_e[1])
            if ts is not None:
                lim = max(0.0, ts.stall * (1 - abs(v[plan.controlled[i]]) / ts.free_speed))
                tc[i] = min(max(tc[i], -lim), lim)
        if pert.effort_noise > 0:
            tc = tc + np.array([np.interp(t, self.nt, self.nw[:, i]) for i in range(len(tc))])
        return tc

    def dynamics(self, t, y, C):
        """``(a, lambda)``: the plant's accelerations and contact forces under the controller's command."""
        self.count += 1
        if self.count > MAX_EVALUATIONS:
            raise SimulationFailure(f"more than {MAX_EVALUATIONS} evaluations")
        q, v = y[:self.n], y[self.n:]
        u = self.ctrl.command(t, y)
        if self.safe and C:
            u = force_safe_command(self.ctrl_dyn, q, v, C, self.ctrl.feedforward(t), u, self.margin)
        if self.exact:
            a, lam, _ = self.plant.solve(q, v, u, list(C))
        else:
            a, lam = self.plant.forward(q, v, self.effort(t, q, v, u, C), list(C))
        return a, lam

    # --- the run ----------------------------------------------------------------------------------
    def run(self) -> Run:
        """Segment after segment until the end time, a failure or too many events."""
        while self.t < self.t_end - 1e-12:
            if not self._segment():
                break
        return Run(segments=self.segments, events=self.events, status=self.status, x_end=self.x,
                   contacts_end=tuple(self.contacts), stage_end=self.ctrl.stage, t_end=self.t, evaluations=self.count)

    def _fail(self, why: str) -> bool:
        self.status = f"failed: {why}"
        return False

    def _release_pulling(self):
        """The contacts held at the start of a mode, less those whose force would pull (they leave at once)."""
        C = self.contacts
        for _ in range(len(C) + 1):
            _, lam = self.dynamics(self.t, self.x, C)
            neg = [c for c, l in zip(C, lam) if l < 0]
            if not neg:
                break
            c = C[int(np.argmin(lam))]
            C = tuple(p for p in C if p != c)
            ev = _event(self.t, "liftoff", c, self.ctrl, False, note="force negative at a mode start")
            _advance(self.plan, self.ctrl, ev, C, self.t, self.x)
            self.events.append(ev)
        return C

    def _event_functions(self, C, others):
        """The integration's terminal events: each held contact's force reaching zero, each other point reaching
        its surface, then the handover at a phase end the controller leaves by a lift-off; ``(events, n_phys)``."""
        plan, ctrl, plant = self.plan, self.ctrl, self.plant
        evs = []
        for i, c in enumerate(C):
            def lift(tt, y, i=i, C=C):
                return self.dynamics(tt, y, C)[1][i]
            lift.terminal, lift.direction = True, -1
            evs.append(lift)
        handover = None
        s_next = ctrl.stage + 1
        if s_next < len(plan.stages) and plan.stages[s_next].touchdown is None:
            end = plan.stages[ctrl.stage].t1

            def handover(tt, y, end=end):
                return ctrl.clock(tt) - end
            handover.terminal, handover.direction = True, 1
        for p in others:
            floor = min(-TOUCH_TOL, plant.heights(self.x[:self.n], [p])[0] - self.heights[p] - TOUCH_MARGIN)

            def touch(tt, y, p=p, floor=floor):
                return plant.heights(y[:self.n], [p])[0] - self.heights[p] - floor
            touch.terminal, touch.direction = True, -1
            evs.append(touch)
        n_phys = len(evs)
        if handover is not None and ctrl.clock(self.t) < plan.stages[ctrl.stage].t1:
            evs.append(handover)
        return evs, n_phys

    def _segment(self) -> bool:
        """Integrate one contact mode to its first event and handle the event; False when the run ends."""
        from scipy.integrate import solve_ivp

        plan, n = self.plan, self.n
        try:
            C = self._release_pulling()
        except SimulationFailure as exc:
            return self._fail(exc)
        self.contacts = C
        others = [p for p in plan.points if p not in C]

        def rhs(tt, y, C=C):
            a, _ = self.dynamics(tt, y, C)
            return np.concatenate([y[n:], a])

        evs, n_phys = self._event_functions(C, others)
        try:
            sol = _integrate(solve_ivp, rhs, (self.t, self.t_end), self.x, self.rtol, self.atol, evs)
        except SimulationFailure as exc:
            return self._fail(exc)
        if sol.status == -1:
            return self._fail(sol.message)
        self.segments.append(Segment(self.t, float(sol.t[-1]), sol.sol, C, self.ctrl.stage, self.ctrl.t_switch))
        self.x = sol.y[:, -1].copy()
        self.t = float(sol.t[-1])
        if sol.status == 0:
            return False
        i = [k for k, te in enumerate(sol.t_events) if len(te)][0]  # which event
        if len(self.events) > MAX_EVENTS:
            return self._fail(f"more than {MAX_EVENTS} contact events")
        if i >= n_phys:  # the plan's clock reached the end of a phase the controller leaves by a lift-off
            ev = _event(self.t, "handover", None, self.ctrl, True)
            self.ctrl.switch(self.ctrl.stage + 1, self.t, keep_clock=True)
            self.ctrl.handed_over = True
            ev["stage"] = self.ctrl.stage
            self.events.append(ev)
            return True
        if i < len(C):
            self._liftoff(C, i)
            return True
        return self._touchdown(C, others[i - len(C)])

    def _liftoff(self, C, i: int) -> None:
        """Held contact ``C[i]`` lifts off; if the lift-off switched the controller and the new stage's command
        presses the point again (its held force >= 0: zero gap, zero normal velocity) it stays."""
        c = C[i]
        self.contacts = tuple(p for p in C if p != c)
        ev = _event(self.t, "liftoff", c, self.ctrl, False)
        stage_before = self.ctrl.stage
        _advance(self.plan, self.ctrl, ev, self.contacts, self.t, self.x)
        if self.ctrl.stage != stage_before and KEEP_PRESSED:
            try:
                lam = self.dynamics(self.t, self.x, C)[1]
            except SimulationFailure:
                lam = None
            if lam is not None and lam[i] >= 0.0:
                self.contacts = C
                ev = {**ev, "kind": "handover", "point": None, "scheduled": True, "kept": c}
        self.events.append(ev)

    def _touchdown(self, C, p: str) -> bool:
        """Point ``p`` reaches its surface: the plant's impact map (its restitution, the actuators' law through the
        impact), then ``p`` held if it lands to stay (plastic, or slower than ``REST_SPEED``)."""
        plan, plant, n, hold = self.plan, self.plant, self.n, self.hold
        if p not in plan.restitution:
            self.events.append(_event(self.t, "touchdown", p, self.ctrl, False,
                                      note="a point the schedule never lets touch the ground"))
            return self._fail(f"{p} touched the ground at t = {self.t:.4f} s")
        e = plan.restitution[p]
        q, vm = self.x[:n], self.x[n:]
        try:
            vp, P, released = plant.impact(q, vm, p, list(C), e, hold)
        except SimulationFailure as exc:
            return self._fail(exc)
        vn = float(plant.normal_velocity(q, vp, [p])[0])
        new = [c for c in C if c not in released]
        if p in plan.contact_points and (e == 0 or vn < REST_SPEED):
            new.append(p)
            if e > 0:
                vp, P, released = plant.impact(q, vm, p, list(C), 0.0, hold)
                new = [c for c in C if c not in released] + [p]
        self.x = np.concatenate([q, vp])
        self.contacts = tuple(new)
        ev = _event(self.t, "touchdown", p, self.ctrl, False, impulses=P, released=released,
                    approach=float(plant.normal_velocity(q, vm, [p])[0]),
                    kinetic_before=plant.kinetic(q, vm), kinetic_after=plant.kinetic(q, vp))
        _advance(plan, self.ctrl, ev, self.contacts, self.t)
        self.events.append(ev)
        return True


def _integrate(solve_ivp, rhs, span, x, rtol, atol, evs):
    """``solve_ivp`` with ``METHOD``; when its event location fails (SciPy's root bracketing on the dense output can
    miss a sign change the steps saw: ``ValueError`` from ``brentq``), the segment again with ``FALLBACK``."""
    try:
        return solve_ivp(rhs, span, x, method=METHOD, rtol=rtol, atol=atol, events=evs, dense_output=True)
    except ValueError as exc:
        try:
            return solve_ivp(rhs, span, x, method=FALLBACK, rtol=rtol, atol=atol, events=evs, dense_output=True)
        except ValueError:
            raise SimulationFailure(f"event location failed with {METHOD} and {FALLBACK}: {exc}") from None


def _event(t, kind, point, ctrl, scheduled, **extra):
    return {"t": float(t), "kind": kind, "point": point, "scheduled": scheduled, "stage": ctrl.stage,
            "plan_clock": float(ctrl.clock(t)), **extra}


def _after_resting(plan, s: int, point: str):
    """The first stage from ``s`` on in which ``point`` does not rest (a phase's resting end and the next phase's
    resting start are two stages in a row), or None."""
    while s < len(plan.stages) and point in plan.stages[s].resting:
        s += 1
    return plan.stages[s] if s < len(plan.stages) else None


def _advance(plan, ctrl, ev, contacts, t, x=None):
    """Switch the controller to the next stage when ``ev`` is the event that enters it (or label the lift-off that
    completes a phase the controller entered at its planned time)."""
    cur = plan.stages[ctrl.stage]
    if ev["kind"] == "liftoff" and ev["point"] in cur.resting:
        # the plan keeps it on the ground until this stage's end: no change of stage; it is the lift-off the plan
        # has coming (early) when it leaves the next stage's contacts
        ev["graze"] = True
        nxt = _after_resting(plan, ctrl.stage + 1, ev["point"])
        if nxt is not None and ev["point"] in nxt.liftoffs and set(contacts) == set(nxt.contacts):
            ev["scheduled"] = True
            ev["planned_t"] = nxt.t0
        return
    if (ctrl.handed_over and ev["kind"] == "liftoff" and ev["point"] in cur.liftoffs
            and set(contacts) == set(cur.contacts)):
        ev["scheduled"] = True
        ev["planned_t"] = cur.t0
        ev["contacts_match"] = True
        ctrl.handed_over = False
        return
    s = ctrl.stage + 1
    if s >= len(plan.stages):
        return
    st = plan.stages[s]
    if ev["kind"] == "touchdown" and st.touchdown is not None and st.touchdown.touchdown == ev["point"]:
        ok = True
    elif ev["kind"] == "liftoff" and st.touchdown is None and ev["point"] in st.liftoffs and set(contacts) == set(st.contacts):
        ok = True
    elif (ev["kind"] == "liftoff" and st.touchdown is None and ev["point"] in st.resting
          and _after_resting(plan, s + 1, ev["point"]) is not None
          and set(contacts) == set(_after_resting(plan, s + 1, ev["point"]).contacts)):
        ok = True  # the lift-off the plan has coming after a resting stage, early: into the resting stage
        ev["graze"] = GRAZE_INTO_RESTING  # as one within the resting stage: the plan keeps the point down till its end
    else:
        ok = False
    if ok:
        ev["scheduled"] = True
        ev["planned_t"] = st.t0
        ev["contacts_match"] = set(contacts) == set(st.contacts)
        ctrl.switch(s, t, x if BLEND > 0 else None, keep_clock=ev["kind"] == "liftoff")
        ctrl.handed_over = False
        ev["stage"] = s
