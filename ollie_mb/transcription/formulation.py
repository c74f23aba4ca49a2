"""The generic hybrid-mode transcription: a validated schedule + a symbolic model -> one NLP.

Knots are laid end to end through the phases (global index ``k``).  Every knot
holds ``q, v, a`` and the normal force of each active contact; each phase has one
time step ``h`` (s).  The last knot of a phase and the first knot of the next
share ``q`` (the transition takes no time); their velocities are equal, or
related by the declared impact law.

Rows of the NLP (each labelled in words):

- dynamics: the free joints' rows of ``M a + b = sum_c J_c^T f_c`` at every knot;
- integration: the rule's defects between consecutive knots of a phase;
- contact: an active contact point is at its height at every knot; its force >= 0;
- clearance: every other point of the phase is at or above its height;
- transition: the striking point is at its height before the impact; the impact
  law; a lifting contact's force is 0 at the phase's last knot;
- knot constraints and the initial and final conditions (as bounds);
- effort limits of the motion-controlled joints (constant or torque-speed line);
- design constraints (expressions of the design variables).

Design variables (the model's ``design``, see :mod:`ollie_mb.design`) are decision
variables like the others: the symbolic model is bound to them, so every row that
uses the dynamics or a frame depends on them with exact derivatives.  The scale
``W`` (total weight) is the start design's, a constant.

Nothing here knows what the model is: names come from the schedule.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import ScheduleError
from ..schedule import Liftoff, Schedule, Touchdown, resolve_knot
from . import dynamics, hermite_simpson, impacts
from .limits import add_effort_limits
from .variables import ConstraintSet, VariableSet

DEFAULT_STEP = (1e-4, 0.1)
IMPULSE_TIME = 0.1  # s: impulses are scaled by (total weight x this time)


@dataclass
class PhaseLayout:
    """Where a phase's knots and variables live."""

    name: str
    index: int
    start: int  # global index of the first knot
    knots: int
    contacts: list[str]  # point names
    clearance: list[str]
    h_all: list = field(default_factory=list)  # indices of the phase's time steps (all equal)

    @property
    def h_idx(self) -> int:
        """Index of the phase's first time step."""
        return self.h_all[0]


@dataclass
class Transition:
    """What happens at the start of phase ``phase`` (global knot ``knot`` = first knot of it)."""

    phase: int
    knot: int
    touchdown: Touchdown | None
    liftoffs: list[str]
    stay: list[str]
    impulse_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    actuators: dict = field(default_factory=dict)  # controlled joint name -> (ImpactActuator, declared)


@dataclass
class HybridNLP:
    """One NLP and the map from its variables back to knots.

    ``x, f, g`` are CasADi SX expressions; ``lbx, ubx, lbg, ubg`` numpy arrays;
    ``g_labels`` names every row.  ``q_idx[k]``, ``v_idx[k]``, ``a_idx[k]`` index
    ``x`` for knot ``k``; ``f_idx[k][point]`` the normal force of an active contact
    (scaled by ``force_scale``, N).
    """

    schedule: Schedule
    sym: object
    rule: str
    x: ca.SX
    f: ca.SX
    g: ca.SX
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    x_labels: list[str]
    g_labels: list[str]
    phases: list[PhaseLayout]
    transitions: list[Transition]
    q_idx: np.ndarray
    v_idx: np.ndarray
    a_idx: np.ndarray
    f_idx: list[dict]
    force_scale: float
    controlled: list[int]
    free: list[int]
    points: dict[str, str]  # point -> frame
    design_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # design variables in x
    design_names: tuple = ()

    def design_values(self, x) -> dict:
        """The design variables' values in ``x`` (name -> value; empty without a design)."""
        x = np.asarray(x, float).ravel()
        # IPOPT may end a hair outside a bound (bound_relax_factor): the design is read within them
        return {n: float(np.clip(x[i], self.lbx[i], self.ubx[i])) for n, i in zip(self.design_names, self.design_idx)}

    def numeric_sym(self, x=None):
        """The symbolic model bound to the design in ``x`` (its start without ``x``), for numeric use."""
        if not len(self.design_idx):
            return self.sym
        p = self.sym.design.start if x is None else list(self.design_values(x).values())
        return self.sym.bind(ca.DM(p))
    # per knot k: the midpoint of the interval k -> k+1 (Hermite-Simpson), else None
    midpoints: list = field(default_factory=list)

    @property
    def total_knots(self) -> int:
        return len(self.q_idx)

    # --- packing and unpacking -------------------------------------------
    def pack(self, q, v, a, forces: dict[str, np.ndarray], h: list[float], impulses=None, design=None) -> np.ndarray:
        """A vector ``x`` from knot arrays (``q, v, a``: T x n; ``forces[point]``: T, N; ``h``: per phase;
        ``design``: name -> value, default the start design)."""
        x = np.zeros(self.x.shape[0])
        for k in range(self.total_knots):
            x[self.q_idx[k]] = q[k]
            x[self.v_idx[k]] = v[k]
            x[self.a_idx[k]] = a[k]
            for p, i in self.f_idx[k].items():
                x[i] = forces.get(p, np.zeros(self.total_knots))[k] / self.force_scale
        if len(self.design_idx):
            x[self.design_idx] = self.sym.design.start if design is None else [design[n] for n in self.design_names]
        for ph, hv in zip(self.phases, h):
            x[ph.h_all] = hv
            for k in range(ph.start, ph.start + ph.knots - 1):
                mid = self.midpoints[k] if self.midpoints else None
                if mid is None:
                    continue
                fk = {p: forces.get(p, np.zeros(self.total_knots))[k] for p in mid.f_idx}
                fk1 = {p: forces.get(p, np.zeros(self.total_knots))[k + 1] for p in mid.f_idx}
                qm, vm, am, fm = hermite_simpson.midpoint_values(hv, q[k], v[k], a[k], q[k + 1], v[k + 1], a[k + 1], fk, fk1)
                x[mid.q_idx], x[mid.v_idx], x[mid.a_idx] = qm, vm, am
                for p, i in mid.f_idx.items():
                    x[i] = fm[p] / self.force_scale
        if impulses is not None:
            for tr, imp in zip(self.transitions, impulses):
                if len(tr.impulse_idx) and imp is not None:
                    x[tr.impulse_idx] = np.asarray(imp) / (self.force_scale * IMPULSE_TIME)
        return np.clip(x, self.lbx, self.ubx)

    def unpack(self, x: np.ndarray) -> dict:
        """Knot arrays from a vector ``x``: ``t, phase (index), q, v, a, forces, h, impulses``."""
        x = np.asarray(x, float).ravel()
        T = self.total_knots
        q = x[self.q_idx]
        v = x[self.v_idx]
        a = x[self.a_idx]
        forces = {}
        for p in self.contact_points:
            col = np.zeros(T)
            for k in range(T):
                if p in self.f_idx[k]:
                    col[k] = x[self.f_idx[k][p]] * self.force_scale
            forces[p] = col
        h = [float(x[ph.h_idx]) for ph in self.phases]
        t = np.zeros(T)
        phase = np.zeros(T, int)
        for ph, hv in zip(self.phases, h):
            phase[ph.start : ph.start + ph.knots] = ph.index
            t0 = t[ph.start - 1] if ph.start > 0 else 0.0
            t[ph.start : ph.start + ph.knots] = t0 + hv * np.arange(ph.knots)
        impulses = [x[tr.impulse_idx] * self.force_scale * IMPULSE_TIME if len(tr.impulse_idx) else None for tr in self.transitions]
        return dict(t=t, phase=phase, q=q, v=v, a=a, forces=forces, h=h, impulses=impulses)

    @property
    def contact_points(self) -> list[str]:
        """Points that are an active contact in at least one phase, in schedule order."""
        used = {c for ph in self.phases for c in ph.contacts}
        return [p for p in self.points if p in used]


def nominal_step(lo: float, hi: float) -> float:
    """A representative time step (s) within ``[lo, hi]``: their geometric mean."""
    return float(np.sqrt(lo * hi)) if lo > 0 else 0.5 * (lo + hi)


def _step_bounds(ph) -> tuple[float, float]:
    lo, hi = ph.step if ph.step is not None else DEFAULT_STEP
    if ph.duration is not None:
        n = ph.knots - 1
        lo, hi = max(lo, ph.duration[0] / n), min(hi, ph.duration[1] / n)
    if lo > hi:
        raise ScheduleError(f"phase '{ph.name}': step and duration bounds do not overlap ([{lo:g}, {hi:g}] s per step)")
    return lo, hi


def _quantity(sym, model, quantity, q, v):
    if quantity.joint is not None:
        j = model.joint_index(quantity.joint)
        return v[j] if quantity.derivative else q[j]
    axis = "xyz".index(quantity.axis)
    if quantity.derivative:
        return (sym.jacobian(quantity.frame)(q) @ v)[axis]
    return sym.position(quantity.frame)(q)[axis]


def frames_used(schedule: Schedule) -> list[str]:
    """Every model frame the schedule refers to (points, constraints, objective)."""
    spec = schedule.spec
    frames = [p.frame for p in spec.points.values()]
    frames += [c.frame for c in spec.constraints if c.frame]
    frames += [t.frame for t in spec.objective if t.frame]
    return list(dict.fromkeys(frames))


def build_nlp(schedule: Schedule, sym=None, rule: str | None = None) -> HybridNLP:
    """Transcribe ``schedule`` into one NLP (see the module docstring)."""
    spec = schedule.spec
    model = schedule.model
    if sym is None:
        sym = model.symbolic(frames_used(schedule))
    rule = rule or spec.transcription.rule
    nv = model.nv
    W = float(sum(model.pinocchio.inertias[i].mass for i in range(model.pinocchio.njoints)) * model.gravity)
    W = W if W > 0 else 1.0
    points = {name: p.frame for name, p in spec.points.items()}
    heights = {name: p.height for name, p in spec.points.items()}
    jidx = {n: model.joint_index(n) for n in model.joint_names}
    controlled = sorted(jidx[n] for n, js in spec.joints.items() if js.control == "acceleration")
    free = [i for i in range(nv) if i not in controlled]

    V = VariableSet()
    G = ConstraintSet()
    design_idx, design_syms, design_block = np.zeros(0, int), {}, []
    if getattr(sym, "design_size", 0):
        dm = sym.design
        P, design_idx = V.add("design", dm.size, dm.lower, dm.upper, x0=dm.start)
        V._labels[-dm.size:] = [f"design {n}" for n in dm.names]
        design_syms = {n: P[i] for i, n in enumerate(dm.names)}
        design_block = [(P, design_idx)]
        sym = sym.bind(P)

    # --- layout ---------------------------------------------------------
    layouts: list[PhaseLayout] = []
    start = 0
    for i, ph in enumerate(spec.phases):
        clearance = ph.clearance if ph.clearance is not None else [p for p in points if p not in ph.contacts]
        layouts.append(PhaseLayout(ph.name, i, start, ph.knots, list(ph.contacts), list(clearance)))
        start += ph.knots
    T = start

    # position / velocity / acceleration bounds per joint
    qlb, qub = np.full(nv, -np.inf), np.full(nv, np.inf)
    vlb, vub = np.full(nv, -np.inf), np.full(nv, np.inf)
    alb, aub = np.full(nv, -np.inf), np.full(nv, np.inf)
    for n, js in spec.joints.items():
        j = jidx[n]
        if js.position:
            qlb[j], qub[j] = js.position
        if js.velocity:
            vlb[j], vub[j] = js.velocity
        if js.acceleration:
            alb[j], aub[j] = js.acceleration

    # --- variables --------------------------------------------------------
    Q, Vv, A = [None] * T, [None] * T, [None] * T
    q_idx = np.zeros((T, nv), int)
    v_idx = np.zeros((T, nv), int)
    a_idx = np.zeros((T, nv), int)
    Fs: list[dict] = [dict() for _ in range(T)]
    f_idx: list[dict] = [dict() for _ in range(T)]
    # One time step per interval, held equal along the phase by rows h[i+1] = h[i]:
    # a single step variable per phase would couple every knot of the phase and
    # fill the KKT factorization; the chain keeps it banded.
    H: list = [None] * T
    mids: list = [None] * T  # Hermite-Simpson: the midpoint of the interval k -> k+1
    for L in layouts:
        step_bounds = _step_bounds(spec.phases[L.index])
        for k in range(L.start, L.start + L.knots):
            if k < L.start + L.knots - 1:
                H[k], idx = V.add(f"h[{L.name}][{k - L.start}]", 1, *step_bounds)
                L.h_all.append(int(idx[0]))
            if k == L.start and L.index > 0:
                Q[k], q_idx[k] = Q[k - 1], q_idx[k - 1]  # shared with the previous phase's last knot
            else:
                Q[k], q_idx[k] = V.add(f"q[{k}]", nv, qlb, qub)
            Vv[k], v_idx[k] = V.add(f"v[{k}]", nv, vlb, vub)
            A[k], a_idx[k] = V.add(f"a[{k}]", nv, alb, aub)
            for c in L.contacts:
                s, i = V.add(f"f[{k}][{c}]", 1, 0.0, np.inf, x0=1.0 / max(len(L.contacts), 1))
                Fs[k][c], f_idx[k][c] = s, int(i[0])
            if rule in dynamics.MIDPOINT_RULES and k < L.start + L.knots - 1:
                mids[k] = hermite_simpson.add_variables(V, f"{k}+1/2", nv, (qlb, qub), (vlb, vub), (alb, aub), L.contacts)
    # Integration defects are divided by a nominal step (a constant): in units of
    # velocity and acceleration their gradients are O(1) in q, v and a alike,
    # instead of O(h) in v and a, which conditions the KKT system.
    h_nominal = {L.index: nominal_step(*_step_bounds(spec.phases[L.index])) for L in layouts}

    # initial and final conditions (bounds)
    for knot, b in ((0, spec.initial), (T - 1, spec.final)):
        for n, val in b.position.items():
            V.set_bounds(q_idx[knot][jidx[n]], val, val)
        for n, val in b.velocity.items():
            V.set_bounds(v_idx[knot][jidx[n]], val, val)
    lbx, ubx = V.lb, V.ub

    def fixed_at(knot):
        return {j for j in range(nv) if lbx[q_idx[knot][j]] == ubx[q_idx[knot][j]]}

    def point_z(p, q):
        return sym.position(points[p])(q)[2] - heights[p]

    # points that touch down when the next phase starts: at the phase's last knot
    # they are held at their height by the transition, not by a clearance row
    touching_at_end = {
        L.index - 1: {ev.touchdown for ev in spec.phases[L.index].enter if isinstance(ev, Touchdown)}
        for L in layouts[1:]
    }
    # A contact that lifts off smoothly (no impact at that transition) has zero
    # force at the phase's last knot: fix the variable (a row lambda = 0 beside the
    # bound lambda >= 0 would be degenerate).  One that lifts off at an impact
    # leaves by the impulse; its force before the impact is whatever it is.
    zero_force_at_end: dict[int, set] = {}
    for L in layouts[1:]:
        enter = spec.phases[L.index].enter
        impact = any(isinstance(ev, Touchdown) for ev in enter)
        for ev in enter:
            if isinstance(ev, Liftoff) and not impact:
                V.set_bounds(f_idx[L.start - 1][ev.liftoff], 0.0, 0.0)
                zero_force_at_end.setdefault(L.index - 1, set()).add(ev.liftoff)
    lbx, ubx = V.lb, V.ub

    # the largest |effort| of the controlled joints (over W x 1 m), when an objective term asks for it
    peak = None
    if any(t.term == "peak_torque" and t.weight != 0 for t in spec.objective) and controlled:
        peak, _ = V.add("peak_torque", 1, 0.0, np.inf, x0=0.0)

    # --- rows of every knot -------------------------------------------------
    for L in layouts:
        pname = L.name
        for k in range(L.start, L.start + L.knots):
            local = k - L.start
            q, v, a = Q[k], Vv[k], A[k]
            fvec = [Fs[k][c] * W for c in L.contacts]
            frames = [points[c] for c in L.contacts]
            tau = dynamics.inverse_dynamics(sym, q, v, a, frames, fvec)
            G.add(tau[free] / W, [f"phase {pname}, knot {local}: dynamics of joint {model.joint_names[j]}" for j in free])
            shared = local == 0 and L.index > 0
            level = dynamics.CONTACT_LEVEL[rule]
            last = k == L.start + L.knots - 1
            for c in L.contacts:
                if level == "acceleration" or (last and c not in zero_force_at_end.get(L.index, ())):
                    # zero normal acceleration: every knot for the trapezoidal rule (the
                    # phase starts on the ground at rest along the normal); the last knot
                    # for Euler, whose position rows leave that knot's force undetermined
                    az = (sym.jacobian(points[c])(q) @ a + sym.drift(points[c])(q, v))[2]
                    G.add(az, f"phase {pname}, knot {local}: contact {c} does not accelerate off the ground")
                if shared:
                    # shared q: held on the ground by the previous phase's rows (or its touchdown row)
                    continue
                if k == 0:
                    # the trajectory starts on the ground (and, at acceleration level, at rest
                    # along the normal): rows where the initial conditions leave freedom, a
                    # check where they fix everything
                    rows = [("position", "on the ground", point_z(c, q), "m")]
                    if level == "acceleration":
                        rows.append(("velocity", "at rest along the normal", (sym.jacobian(points[c])(q) @ v)[2], "m/s"))
                    for kind, what, expr, unit in rows:
                        val = _fixed_value(expr, [(q, q_idx[0]), (v, v_idx[0])] + design_block, lbx, ubx)
                        if val is None:
                            G.add(expr, f"phase {pname}, knot 0: contact {c} {what}")
                        elif abs(val) > 1e-9:
                            raise ScheduleError(
                                f"{schedule.path}: initial.{kind} gives point '{c}' {val:+.4g} {unit} where phase "
                                f"'{pname}' holds it {what}; expected initial conditions consistent with the contacts")
                    continue
                if level == "position":
                    G.add(point_z(c, q), f"phase {pname}, knot {local}: contact {c} on the ground")
            if not shared:
                for c in L.clearance:
                    if c in touching_at_end.get(L.index, ()) and k == L.start + L.knots - 1:
                        continue  # held at its height by the touchdown row: no duplicate
                    expr = point_z(c, q)
                    if (k in (0, T - 1) and _depends_only_on(expr, q, fixed_at(k))
                            and not (design_block and ca.depends_on(expr, design_block[0][0]))):
                        continue
                    G.add(expr, f"phase {pname}, knot {local}: clearance of {c}", 0.0, np.inf)
            if peak is not None:
                for j in controlled:
                    G.add(tau[j] / W - peak, f"phase {pname}, knot {local}: peak torque bounds {model.joint_names[j]}", -np.inf, 0.0)
                    G.add(tau[j] / W + peak, f"phase {pname}, knot {local}: peak torque bounds -{model.joint_names[j]}", 0.0, np.inf)
            add_effort_limits(G, tau, v, spec.joints, jidx, f"phase {pname}, knot {local}")
            if k + 1 < L.start + L.knots:
                if k + 2 < L.start + L.knots:
                    G.add((H[k + 1] - H[k]) / h_nominal[L.index], f"phase {pname}, knots {local}-{local + 2}: equal time steps")
                if mids[k] is not None:
                    where = f"phase {pname}, knots {local}-{local + 1}"
                    hermite_simpson.add_rows(G, sym, mids[k], f"{where}, midpoint", model.joint_names, free, L.contacts,
                                             points, W, spec.joints, jidx, L.clearance, point_z)
                    for what, d in hermite_simpson.defects(H[k], q, v, a, mids[k], Q[k + 1], Vv[k + 1], A[k + 1]):
                        G.add(d / h_nominal[L.index], [f"{where}: {what}[{n}]" for n in model.joint_names])
                    continue
                dq, dv = dynamics.defects(rule, H[k], q, v, a, Q[k + 1], Vv[k + 1], A[k + 1])
                dq, dv = dq / h_nominal[L.index], dv / h_nominal[L.index]
                G.add(dq, [f"phase {pname}, knots {local}-{local + 1}: integration of q[{n}]" for n in model.joint_names])
                G.add(dv, [f"phase {pname}, knots {local}-{local + 1}: integration of v[{n}]" for n in model.joint_names])

    # --- transitions ---------------------------------------------------------
    transitions: list[Transition] = []
    for L in layouts[1:]:
        ph = spec.phases[L.index]
        prev = layouts[L.index - 1]
        e, s = L.start - 1, L.start
        td = next((ev for ev in ph.enter if isinstance(ev, Touchdown)), None)
        lifts = [ev.liftoff for ev in ph.enter if isinstance(ev, Liftoff)]
        stay = [c for c in prev.contacts if c in L.contacts]
        tr = Transition(L.index, s, td, lifts, stay)
        q = Q[e]
        where = f"entering phase {L.name}"
        if td is None:
            G.add(Vv[s] - Vv[e], [f"{where}: velocity of {n} continuous" for n in model.joint_names])
        else:
            G.add(point_z(td.touchdown, q), f"{where}: {td.touchdown} touches the ground")
            tr.actuators = impact_actuators(spec, td, model)
            if td.law == "guard":
                # (under Newton's law, approaching follows from the impulse being >= 0)
                vz_minus = (sym.jacobian(points[td.touchdown])(q) @ Vv[e])[2]
                G.add(vz_minus, f"{where}: {td.touchdown} approaches the ground", -np.inf, 0.0)
                G.add(impacts.guard_rows(Vv[e], Vv[s], jidx[td.joint], td.restitution),
                      [f"{where}: guard law on v[{n}]" for n in model.joint_names])
            else:
                imp, tr.impulse_idx = V.add(f"impulse[{L.name}]", 1 + len(stay), 0.0, np.inf)
                lbx, ubx = V.lb, V.ub
                held = [jidx[n] for n, (act, _) in tr.actuators.items() if act.law == "hold"]
                held = sorted(held)
                unheld = sorted(set(free) | (set(controlled) - set(held)))
                bal, cont, rest, stays, held_imp = impacts.newton_rows(
                    sym, q, Vv[e], Vv[s], free, controlled, points[td.touchdown],
                    [points[c] for c in stay], imp * W * IMPULSE_TIME, td.restitution, held_rows=held)
                names = model.joint_names
                G.add(bal / (W * IMPULSE_TIME), [
                    f"{where}: impact momentum of joint {names[j]}" + (" (actuator free: zero impulse)" if j in controlled else "")
                    for j in unheld])
                G.add(cont, [f"{where}: actuator holds v[{names[j]}]" for j in held])
                G.add(rest, f"{where}: restitution at {td.touchdown}")
                G.add(stays, [f"{where}: {c} stays on the ground" for c in stay])
                for j, pj in zip(held, ca.vertsplit(held_imp)):
                    _impulse_bound_rows(G, spec.joints[names[j]], tr.actuators[names[j]][0], pj, Vv[e][j], W,
                                        f"{where}: impulse of {names[j]} within its effort limit x impact duration")
            for c in lifts:
                vz = (sym.jacobian(points[c])(q) @ Vv[s])[2]
                G.add(vz, f"{where}: {c} leaves the ground upward", 0.0, np.inf)
        transitions.append(tr)

    # --- knot constraints -----------------------------------------------------
    for i, c in enumerate(spec.constraints):
        k = resolve_knot(spec, c.at)
        expr = _quantity(sym, model, c, Q[k], Vv[k])
        what = c.joint if c.joint else f"{c.frame}.{c.axis}"
        label = f"constraints[{i}]: {what}{'_dot' if c.derivative else ''} at knot {k}"
        G.add(expr, label, *c.bounds())

    for i, c in enumerate(spec.design_constraints):
        from ..design import design_expression

        expr = design_expression(c.expr, design_syms)
        label = f"design_constraints[{i}]: {c.expr}"
        G.add(expr, label, *c.bounds())

    # --- objective ------------------------------------------------------------
    f = ca.SX(0)
    for term in spec.objective:
        if term.weight == 0:
            continue
        if term.term == "peak_torque":
            f += term.weight * (peak if peak is not None else 0)
            continue
        if term.term == "time":
            f += term.weight * sum(H[k] for L in layouts for k in range(L.start, L.start + L.knots - 1))
        elif term.term in ("maximize", "minimize") and term.design is not None:
            from ..design import design_expression

            val = design_expression(term.design, design_syms)
            f += (-1 if term.term == "maximize" else 1) * term.weight * val
        elif term.term in ("maximize", "minimize"):
            k = resolve_knot(spec, term.at)
            val = _quantity(sym, model, term, Q[k], Vv[k])
            f += (-1 if term.term == "maximize" else 1) * term.weight * val
        else:
            def running(q, v, a, fs, contacts, term=term):
                if term.term == "effort":
                    return ca.sumsqr(a[controlled]) if controlled else 0
                if term.term == "force":
                    return sum(fs[c] ** 2 for c in contacts) if contacts else 0
                tau = dynamics.inverse_dynamics(sym, q, v, a, [points[c] for c in contacts],  # torque
                                                [fs[c] * W for c in contacts])
                return ca.sumsqr(tau[controlled] / W) if controlled else 0

            acc = ca.SX(0)
            simpson = rule in dynamics.MIDPOINT_RULES
            for L in layouts:
                last = L.start + L.knots - 1
                for k in range(L.start, L.start + L.knots):
                    # quadrature weight of knot k: half (trapezoidal) or a sixth (Simpson) of each adjacent step
                    wh = (1 / 6 if simpson else 0.5) * ((H[k - 1] if k > L.start else 0) + (H[k] if k < last else 0))
                    acc += wh * running(Q[k], Vv[k], A[k], Fs[k], L.contacts)
                    if mids[k] is not None:  # Simpson: 4/6 of the step at the midpoint
                        m = mids[k]
                        acc += (4 / 6) * H[k] * running(m.q, m.v, m.a, m.f, L.contacts)
            f += term.weight * acc

    return HybridNLP(
        schedule=schedule, sym=sym, rule=rule, x=V.x, f=f, g=G.g,
        lbx=V.lb, ubx=V.ub, lbg=G.lb, ubg=G.ub, x_labels=V.labels, g_labels=G.labels,
        phases=layouts, transitions=transitions, q_idx=q_idx, v_idx=v_idx, a_idx=a_idx,
        f_idx=f_idx, force_scale=W, controlled=controlled, free=free, points=points,
        design_idx=np.asarray(design_idx, int), design_names=tuple(design_syms), midpoints=mids,
    )


def impact_actuators(spec, td: Touchdown, model) -> dict:
    """``{joint: (ImpactActuator, declared)}`` for every motion-controlled joint at touchdown ``td``."""
    return {n: td.actuator(n) for n in model.joint_names if n in spec.joints and spec.joints[n].control == "acceleration"}


def impulse_bounds(js, act, velocity: float = 0.0) -> tuple[float, float]:
    """Numeric bounds (N m s or N s) on a held joint's impulse at an impact; ``velocity`` is the held one.

    ``(-inf, inf)`` for an unbounded hold; ``(0, 0)`` for a free joint.
    """
    if act.law == "free":
        return 0.0, 0.0
    lo, hi = -np.inf, np.inf
    if act.duration is None:
        return lo, hi
    if js.effort is not None:
        lo, hi = js.effort[0] * act.duration, js.effort[1] * act.duration
    if js.torque_speed is not None:
        ts = js.torque_speed
        cap = act.duration * ts.stall * max(0.0, 1.0 - abs(velocity) / ts.free_speed)
        lo, hi = max(lo, -cap), min(hi, cap)
    return lo, hi


def _impulse_bound_rows(G, js, act, impulse, velocity, W, label) -> None:
    """Rows bounding a held joint's impulse by its effort limit times the impact's duration (scaled by W x 0.1 s)."""
    if act.duration is None:
        return
    scale = W * IMPULSE_TIME
    if js.effort is not None:
        G.add(impulse / scale, label, js.effort[0] * act.duration / scale, js.effort[1] * act.duration / scale)
    if js.torque_speed is not None:
        ts = js.torque_speed
        cap = act.duration * ts.stall
        for s1 in (1, -1):
            for s2 in (1, -1):
                G.add((s1 * impulse + s2 * cap * velocity / ts.free_speed) / scale, label + " (torque-speed line)",
                      -np.inf, cap / scale)


def _fixed_value(expr, blocks, lbx, ubx) -> float | None:
    """The value of ``expr`` when every variable it depends on is fixed by its bounds, else None.

    ``blocks`` pairs each symbol vector with its indices into ``x``.
    """
    syms, vals = [], []
    for sym, idx in blocks:
        for j in range(sym.shape[0]):
            if ca.depends_on(expr, sym[j]):
                if lbx[idx[j]] != ubx[idx[j]]:
                    return None
            syms.append(sym[j])
            vals.append(lbx[idx[j]] if np.isfinite(lbx[idx[j]]) else 0.0)
    f = ca.Function("fixed", [ca.vertcat(*syms)], [expr])
    return float(f(vals))


def _depends_only_on(expr, q, fixed: set[int]) -> bool:
    """True when ``expr`` depends on no coordinate of ``q`` outside ``fixed``."""
    return all(j in fixed or not ca.depends_on(expr, q[j]) for j in range(q.shape[0]))
