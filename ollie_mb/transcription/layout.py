"""The variable layout of the transcription: which decision variables a problem's knots hold.

Knots are laid end to end through the phases (global index ``k``).  Every knot
holds ``q, v, a`` (all joints) and the normal force of each active contact
(scaled by the total weight ``W``, N), followed, for a contact that sticks in the
phase, by its tangential forces (one per kept tangent of its surface,
:mod:`.surfaces`); every interval of a phase holds a time
step (s), all equal along the phase.  The last knot of a phase and the first of
the next share ``q`` (a transition takes no time).  A rule with midpoints adds
their variables per interval; with the problem's ``contact_projection`` every
interval of a phase with contacts holds two slacks per active contact (the
projections of its position and velocity updates, :mod:`.contacts`).  Design variables, when the model has a design,
come first; the ``peak_torque`` epigraph variable, when a term asks for it, last
(then the impulses of the impacts, added with their rows).

:func:`lay_out` adds the variables with their bounds (joint limits, the initial
and final conditions, a smoothly lifting contact's zero force) and returns the
:class:`Layout` the row families read.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..model import total_weight
from . import hermite_simpson
from .rules import Rule
from .variables import VariableSet


def nominal_step(lo: float, hi: float) -> float:
    """A representative time step (s) within ``[lo, hi]``: their geometric mean."""
    return float(np.sqrt(lo * hi)) if lo > 0 else 0.5 * (lo + hi)


@dataclass
class PhaseLayout:
    """Where a phase's knots and variables live."""

    name: str
    index: int
    start: int  # global index of the first knot
    knots: int
    contacts: list[str]  # contact names
    clearance: list[str]
    h_all: list = field(default_factory=list)  # indices of the phase's time steps (all equal)

    @property
    def h_idx(self) -> int:
        """Index of the phase's first time step."""
        return self.h_all[0]

    @property
    def end(self) -> int:
        """Global index of the phase's last knot."""
        return self.start + self.knots - 1


@dataclass
class Transition:
    """What happens at the start of phase ``phase`` (global knot ``knot`` = first knot of it)."""

    phase: int
    knot: int
    touchdown: object  # the problem's Impact, or None
    liftoffs: list[str]
    stay: list[str]
    impulse_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    actuators: dict = field(default_factory=dict)  # controlled joint name -> (ImpactActuator, declared)
    tangential_idx: dict = field(default_factory=dict)  # point -> its tangential impulses in x (friction: stick)


@dataclass
class Layout:
    """The decision variables of one transcription and what the row families need to read them.

    Symbols per global knot ``k``: ``Q[k], V[k], A[k]`` (nv each), ``F[k][contact]`` (force / W),
    ``H[k]`` (the step of interval ``k -> k+1``, None at a phase's last knot), ``mids[k]`` (the
    interval's midpoint, or None); their indices in ``x``: ``q_idx, v_idx, a_idx`` (T x nv),
    ``f_idx[k][contact]``.
    """

    problem: object
    sym: object
    rule: Rule
    W: float  # total weight (N): the scale of forces, efforts and impulses
    points: dict  # contact -> frame
    heights: dict  # contact -> ground height (m)
    jidx: dict  # joint name -> velocity index
    controlled: list[int]
    free: list[int]
    phases: list[PhaseLayout]
    V: VariableSet
    Q: list = field(default_factory=list)
    Vv: list = field(default_factory=list)
    A: list = field(default_factory=list)
    F: list = field(default_factory=list)
    Ft: list = field(default_factory=list)  # per knot: contact -> its tangential forces / W (a sticking contact's)
    U: list = field(default_factory=list)  # per knot: the force-controlled joints' efforts / W (in ``forced`` order)
    u_idx: list = field(default_factory=list)
    forced: list = field(default_factory=list)  # velocity indices of the force-controlled joints
    u_bounds: tuple = ()  # the force-controlled joints' effort bounds / W: (lower, upper) arrays
    ft_idx: list = field(default_factory=list)
    surfaces: dict = field(default_factory=dict)  # contact -> its Surface (normal, tangents, mu)
    H: list = field(default_factory=list)
    mids: list = field(default_factory=list)
    # per knot k: the projection slacks of the interval k -> k+1 (``(gamma, mu)``, one entry per active contact of
    # the phase, scaled as the defects), or None (no projection, a phase's last knot, a phase without contacts)
    projections: list = field(default_factory=list)
    q_idx: np.ndarray = None
    v_idx: np.ndarray = None
    a_idx: np.ndarray = None
    f_idx: list = field(default_factory=list)
    h_nominal: dict = field(default_factory=dict)  # phase index -> nominal step (s), the defects' scale
    touching_at_end: dict = field(default_factory=dict)  # phase index -> contacts that touch down as the next starts
    zero_force_at_end: dict = field(default_factory=dict)  # phase index -> contacts lifting smoothly
    peak: object = None  # the peak_torque epigraph variable, or None
    design_block: list = field(default_factory=list)  # [(symbol, indices)] of the design variables
    design_syms: dict = field(default_factory=dict)
    design_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    lbx: np.ndarray = None  # the bounds after lay_out (of the knots' variables)
    ubx: np.ndarray = None
    joint_names: list = field(default_factory=list)  # the model's joints, in velocity order

    @property
    def T(self) -> int:
        return len(self.Q)

    def point_z(self, p: str, q) -> ca.SX:
        """Height of contact ``p`` above its surface, along the surface's normal (m), at configuration ``q``
        (a rolling disc's: its centre's less its radius; on a body's surface: ``n0 . R^T (p - p_B)`` less the
        height, in the body's axes)."""
        from .surfaces import local_position

        s = self.surfaces[p]
        z = s.along_normal(local_position(s, self.sym, self.points[p], q)) - self.heights[p]
        return z - s.radius if s.radius else z

    def point_jacobian(self, p: str, q) -> ca.SX:
        """The touching point's linear Jacobian (3 x nv; :func:`.surfaces.point_jacobian`), relative to the
        surface's body for a contact between bodies (``J_rel``, :mod:`.surfaces`)."""
        from .surfaces import point_jacobian, relative_kinematics

        s = self.surfaces[p]
        if s.body:
            return relative_kinematics(s, self.sym, self.points[p], q)[0]
        return point_jacobian(s, self.sym.jacobian(self.points[p])(q))

    def point_acceleration(self, p: str, q, v, a) -> ca.SX:
        """The touching point's acceleration (3; :func:`.surfaces.point_drift`), relative to the surface's body
        for a contact between bodies (``J_rel a + g_rel``, world components of ``R d2r_B/dt2``)."""
        from .surfaces import point_drift, relative_kinematics

        s = self.surfaces[p]
        if s.body:
            J, g = relative_kinematics(s, self.sym, self.points[p], q, v)
            return J @ a + g
        return self.point_jacobian(p, q) @ a + point_drift(s, self.sym.drift(self.points[p])(q, v))

    def point_along(self, p: str, q) -> ca.SX:
        """Contact ``p``'s coordinate (m) along its surface's first tangent, from the surface frame's origin (the
        world's for a world surface): where on the plane it touches (:attr:`~ollie_mb.problem.Contact.along`)."""
        from .surfaces import local_position

        s = self.surfaces[p]
        return ca.dot(ca.DM(s.first), local_position(s, self.sym, self.points[p], q))

    def rotation_of(self, p: str, q):
        """The rotation of contact ``p``'s surface body at ``q`` (3 x 3), None for a world surface."""
        s = self.surfaces[p]
        return self.sym.rotation(s.body)(q) if s.body else None

    def along_normal(self, p: str, q, vec) -> ca.SX:
        """``n . vec`` for contact ``p``'s surface normal (the world's, or its body's at ``q``), ``vec`` a world
        3-vector or 3 x nv (then a 1 x nv row)."""
        s = self.surfaces[p]
        if s.body:
            return (self.rotation_of(p, q) @ ca.DM(s.normal)).T @ vec
        if vec.shape[1] > 1:
            return s.along_normal([vec[i, :] for i in range(3)])
        return s.along_normal(vec)

    def along_tangents(self, p: str, q, vec) -> ca.SX:
        """``T^T vec``: a world 3-vector's components along contact ``p``'s kept tangents (at ``q``)."""
        s = self.surfaces[p]
        if s.body:
            return (self.rotation_of(p, q) @ ca.DM(s.tangents)).T @ vec
        return s.along_tangents(vec)

    def tangent_dirs(self, p: str, q):
        """Contact ``p``'s kept tangents in the world at ``q`` (3 x m)."""
        s = self.surfaces[p]
        return self.rotation_of(p, q) @ ca.DM(s.tangents) if s.body else ca.DM(s.tangents)

    def slide_dir(self, p: str, q, friction):
        """The declared sliding direction of contact ``p`` (projected onto its surface) in the world at ``q``."""
        s = self.surfaces[p]
        d = ca.DM(s.slide_direction(friction.direction))
        return self.rotation_of(p, q) @ d if s.body else d

    def normal_velocity(self, p: str, q, v) -> ca.SX:
        """Velocity of contact ``p`` along its surface's normal (m/s; relative to its body's)."""
        return self.along_normal(p, q, self.point_jacobian(p, q) @ v)

    def normal_jacobian(self, p: str, q) -> ca.SX:
        """The row ``n^T J(q)`` of contact ``p`` (1 x nv): its normal velocity per joint velocity."""
        return self.along_normal(p, q, self.point_jacobian(p, q))

    def friction(self, L, c: str):
        """The friction law (:class:`~ollie_mb.problem.Friction`) of contact ``c`` in phase ``L``."""
        return self.problem.phases[L.index].friction_of(c)

    def contact_force(self, L, c: str, k: int):
        """The world force (3-vector, / W) of active contact ``c`` of phase ``L`` at knot ``k`` (:mod:`.surfaces`)."""
        from .surfaces import force_world

        return force_world(self.surfaces[c], self.friction(L, c), self.F[k][c], self.Ft[k].get(c),
                           self.rotation_of(c, self.Q[k]))

    def fixed_at(self, knot: int) -> set[int]:
        """Joints whose position at ``knot`` is fixed by its bounds."""
        return {j for j in range(len(self.jidx)) if self.lbx[self.q_idx[knot][j]] == self.ubx[self.q_idx[knot][j]]}


def joint_bounds(problem, jidx: dict, nv: int) -> tuple:
    """``(q, v, a)`` bounds, each ``(lower, upper)`` arrays over the velocity coordinates."""
    out = []
    for kind in ("position", "velocity", "acceleration"):
        lo, hi = np.full(nv, -np.inf), np.full(nv, np.inf)
        for n, js in problem.joints.items():
            r = getattr(js, kind)
            if r:
                lo[jidx[n]], hi[jidx[n]] = r
        out.append((lo, hi))
    return tuple(out)


def lay_out(problem, sym, rule: Rule) -> Layout:
    """Add every knot's variables with their bounds; the :class:`Layout` of ``problem`` (see the module)."""
    model = problem.model
    jidx = {n: model.joint_index(n) for n in model.joint_names}
    controlled, free = problem.controlled_split()
    V = VariableSet()
    lay = Layout(problem=problem, sym=sym, rule=rule, W=total_weight(model),
                 points={n: p.frame for n, p in problem.contacts.items()},
                 heights={n: p.height for n, p in problem.contacts.items()},
                 jidx=jidx, controlled=controlled, free=free, phases=[], V=V,
                 joint_names=list(model.joint_names))
    if getattr(sym, "design_size", 0):
        _add_design(lay, sym)
    start = 0
    for i, ph in enumerate(problem.phases):
        clearance = ph.clearance if ph.clearance is not None else [p for p in lay.points if p not in ph.contacts]
        lay.phases.append(PhaseLayout(ph.name, i, start, ph.knots, list(ph.contacts), list(clearance)))
        start += ph.knots
    _check_projection(problem, rule)
    _allocate(lay, start)
    bounds = joint_bounds(problem, jidx, model.nv)
    # One time step per interval, held equal along the phase by rows h[i+1] = h[i]:
    # a single step variable per phase would couple every knot of the phase and
    # fill the KKT factorization; the chain keeps it banded.
    for L in lay.phases:
        step_bounds = problem.phases[L.index].step_bounds()
        for k in range(L.start, L.start + L.knots):
            _knot_variables(lay, L, k, step_bounds, bounds)
    _phase_positions(lay)
    # Integration defects are divided by a nominal step (a constant): in units of
    # velocity and acceleration their gradients are O(1) in q, v and a alike,
    # instead of O(h) in v and a, which conditions the KKT system.
    lay.h_nominal = {L.index: nominal_step(*problem.phases[L.index].step_bounds()) for L in lay.phases}
    _boundary_conditions(lay, start - 1)
    _phase_ends(lay)
    lay.lbx, lay.ubx = V.lb, V.ub
    # the largest |effort| of the controlled joints (over W x 1 m), when an objective term asks for it
    if any(t.kind == "peak_torque" and t.weight != 0 for t in problem.terms) and controlled:
        lay.peak, _ = V.add("peak_torque", 1, 0.0, np.inf, x0=0.0)
    return lay


def _add_design(lay: Layout, sym) -> None:
    """The design variables first (one block shared by all knots); the symbolic model bound to them."""
    dm, V = sym.design, lay.V
    P, lay.design_idx = V.add("design", dm.size, dm.lower, dm.upper, x0=dm.start)
    V._labels[-dm.size:] = [f"design {n}" for n in dm.names]
    lay.design_syms = {n: P[i] for i, n in enumerate(dm.names)}
    lay.design_block = [(P, lay.design_idx)]
    lay.sym = sym.bind(P)


def _check_projection(problem, rule: Rule) -> None:
    """Contact projection is made for the trapezoidal rule's two defects only."""
    if bool(getattr(problem, "contact_projection", False)) and rule.name != "trapezoidal":
        from ..errors import ScheduleError

        source = problem.source[0] if problem.source else f"problem '{problem.name}'"
        raise ScheduleError(f"{source}: transcription.contact_projection: true is for the trapezoidal rule, not "
                            f"{rule.name}: the projection is made for the trapezoidal rule's two defects (euler holds "
                            f"contacts at position level already; hermite_simpson's midpoints drift at fourth order). "
                            f"Expected contact_projection: false or rule: trapezoidal")


def _allocate(lay: Layout, T: int) -> None:
    """Empty per-knot slots for ``T`` knots; the force-controlled joints' effort bounds (over the weight)."""
    problem, nv = lay.problem, lay.problem.model.nv
    lay.Q, lay.Vv, lay.A, lay.H, lay.mids = [None] * T, [None] * T, [None] * T, [None] * T, [None] * T
    lay.projections = [None] * T
    lay.q_idx, lay.v_idx, lay.a_idx = (np.zeros((T, nv), int) for _ in range(3))
    lay.F, lay.f_idx = [dict() for _ in range(T)], [dict() for _ in range(T)]
    lay.Ft, lay.ft_idx = [dict() for _ in range(T)], [dict() for _ in range(T)]
    forced_names = problem.force_controlled_joints
    lay.forced = [lay.jidx[n] for n in forced_names]
    lay.U, lay.u_idx = [None] * T, [np.zeros(0, int)] * T
    lay.u_bounds = (np.array([(problem.joints[n].effort or (-np.inf, np.inf))[0] for n in forced_names], float) / lay.W,
                    np.array([(problem.joints[n].effort or (-np.inf, np.inf))[1] for n in forced_names], float) / lay.W)
    from .surfaces import surfaces

    lay.surfaces = surfaces(problem)


def _knot_variables(lay: Layout, L: PhaseLayout, k: int, step_bounds, bounds) -> None:
    """Knot ``k``'s variables, in their order: its step (not at a phase's last knot), ``q`` (a phase's first
    knot shares the previous phase's last), ``v``, ``a``, the efforts of force-controlled joints, each contact's
    normal force (and tangential force where it sticks), the rule's midpoint and the contact projection."""
    problem, V, rule, nv = lay.problem, lay.V, lay.rule, lay.problem.model.nv
    (qlb, qub), (vlb, vub), (alb, aub) = bounds
    if k < L.end:
        lay.H[k], idx = V.add(f"h[{L.name}][{k - L.start}]", 1, *step_bounds)
        L.h_all.append(int(idx[0]))
    if k == L.start and L.index > 0:
        lay.Q[k], lay.q_idx[k] = lay.Q[k - 1], lay.q_idx[k - 1]  # shared with the previous phase's last knot
    else:
        lay.Q[k], lay.q_idx[k] = V.add(f"q[{k}]", nv, qlb, qub)
    lay.Vv[k], lay.v_idx[k] = V.add(f"v[{k}]", nv, vlb, vub)
    lay.A[k], lay.a_idx[k] = V.add(f"a[{k}]", nv, alb, aub)
    if lay.forced:
        lay.U[k], lay.u_idx[k] = V.add(f"u[{k}]", len(lay.forced), *lay.u_bounds, x0=0.0)
    for c in L.contacts:
        lo = -np.inf if problem.contacts[c].bilateral else 0.0  # a bilateral contact may pull
        s, i = V.add(f"f[{k}][{c}]", 1, lo, np.inf, x0=1.0 / max(len(L.contacts), 1))
        lay.F[k][c], lay.f_idx[k][c] = s, int(i[0])
        m = lay.surfaces[c].tangents.shape[1]
        if problem.phases[L.index].friction_of(c).law == "stick" and m:
            lay.Ft[k][c], lay.ft_idx[k][c] = V.add(f"f_t[{k}][{c}]", m, x0=0.0)
    if rule.midpoint and k < L.end:
        lay.mids[k] = hermite_simpson.add_variables(V, f"{k}+1/2", nv, (qlb, qub), (vlb, vub), (alb, aub), L.contacts)
    if bool(getattr(problem, "contact_projection", False)) and L.contacts and k < L.end:
        gamma, _ = V.add(f"projection of q[{L.name}][{k - L.start}]", len(L.contacts))
        mu, _ = V.add(f"projection of v[{L.name}][{k - L.start}]", len(L.contacts))
        lay.projections[k] = (gamma, mu)


def _phase_positions(lay: Layout) -> None:
    """A phase's own position bounds, at each of its knots (a shared first knot: with the previous phase's too)."""
    V = lay.V
    for L in lay.phases:
        for n, (lo, hi) in lay.problem.phases[L.index].position.items():
            j = lay.jidx[n]
            for k in range(L.start, L.start + L.knots):
                i = lay.q_idx[k][j]
                V.set_bounds(i, max(lo, V.lb[i]), min(hi, V.ub[i]))


def _boundary_conditions(lay: Layout, last: int) -> None:
    """The initial and final conditions, as bounds of the first and ``last`` knot's variables."""
    for knot, b in ((0, lay.problem.initial), (last, lay.problem.final)):
        for n, val in b.position.items():
            lay.V.set_bounds(lay.q_idx[knot][lay.jidx[n]], val, val)
        for n, val in b.velocity.items():
            lay.V.set_bounds(lay.v_idx[knot][lay.jidx[n]], val, val)
        for n, val in b.acceleration.items():
            lay.V.set_bounds(lay.a_idx[knot][lay.jidx[n]], val, val)


def _phase_ends(lay: Layout) -> None:
    """What a phase's last knot owes the next transition.  Points that touch down when the next phase starts
    are held at their height by the transition, not by a clearance row.  A contact that lifts off smoothly
    (no impact at that transition) has zero force there: the variable is fixed (a row lambda = 0 beside the
    bound lambda >= 0 would be degenerate); one that lifts off at an impact leaves by the impulse, its force
    before the impact whatever it is."""
    for L in lay.phases[1:]:
        ev = lay.problem.event(L.index)
        lay.touching_at_end[L.index - 1] = set(ev.impact.landing) if ev.impact is not None else set()
    for L in lay.phases[1:]:
        ev = lay.problem.event(L.index)
        if ev.impact is None:
            for c in ev.liftoffs:
                lay.V.set_bounds(lay.f_idx[L.start - 1][c], 0.0, 0.0)
                lay.zero_force_at_end.setdefault(L.index - 1, set()).add(c)
