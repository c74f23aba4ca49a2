"""The generic hybrid-mode transcription: a :class:`~ollie_mb.problem.HybridProblem` + a symbolic model -> one NLP.

:func:`transcribe` lays out the variables (:mod:`.layout`) and walks the row
families, each a small function of the layout and the constraint set:

- dynamics (:mod:`.dynamics`): the free joints' rows of ``M a + b = sum_c J_c^T f_c`` at every knot;
- contacts, clearance (:mod:`.contacts`): an active contact on its ground; every other point at or above it;
- limits (:mod:`.limits`): effort and torque-speed limits of the motion-controlled joints; the peak-torque epigraph;
- integration (:mod:`.rules`): equal steps in a phase and the rule's defects (each rule carries its own);
- impacts (:mod:`.impacts`): at the start of each phase, continuity or the declared impact law;
- constraints (:mod:`.constraints`): knot constraints and design constraints;
- costs (:mod:`.costs`): the objective.

Knot rows come knot by knot in that order (dynamics, contacts, clearance, limits,
integration), then the transitions, the knot constraints and the design constraints:
the row order, and so the NLP, is the one the solver has always seen.  Every row is
labelled in words.

Design variables (the model's ``design``, see :mod:`ollie_mb.design`) are decision
variables like the others: the symbolic model is bound to them, so every row that
uses the dynamics or a frame depends on them with exact derivatives.  The scale
``W`` (total weight) is the start design's, a constant.

Nothing here knows what the model is, nor reads a schedule file: names come from the problem.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..problem import HybridProblem, as_problem
from . import hermite_simpson
from .constraints import design_constraint_rows, knot_constraint_rows
from .contacts import clearance_rows, contact_rows
from .costs import objective
from .dynamics import dynamics_rows
from .impacts import IMPULSE_TIME, transition_rows
from .layout import PhaseLayout, Transition, lay_out
from .limits import limit_rows
from .mapping import knot_block
from .rules import get_rule, integration_rows
from .variables import ConstraintSet


@dataclass
class HybridNLP:
    """One NLP and the map from its variables back to knots.

    ``x, f, g`` are CasADi SX expressions; ``lbx, ubx, lbg, ubg`` numpy arrays;
    ``g_labels`` names every row.  ``q_idx[k]``, ``v_idx[k]``, ``a_idx[k]`` index
    ``x`` for knot ``k``; ``f_idx[k][point]`` the normal force of an active contact
    (scaled by ``force_scale``, N).
    """

    problem: HybridProblem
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
    ft_idx: list = field(default_factory=list)  # per knot: point -> indices of its tangential forces (stick)
    surfaces: dict = field(default_factory=dict)  # point -> its Surface (.surfaces)
    u_idx: list = field(default_factory=list)  # per knot: indices of the force-controlled joints' efforts (/ W)
    forced: list = field(default_factory=list)  # velocity indices of the force-controlled joints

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
    assembly: object = None  # the mapped NLP's pieces (.assembly.Assembly), None for the flat SX graph
    constraint_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # the row of each knot constraint

    def retarget(self, problem: HybridProblem) -> "HybridNLP":
        """This NLP for ``problem``, which differs from :attr:`problem` at most in its knot constraints' limits
        (and its parameters, source and solver options): the same functions, the constraints' rows' bounds
        ``problem``'s (:func:`bounds_only_key` says when two problems are so related)."""
        import copy

        out = copy.copy(self)
        out.problem = problem
        out.lbg, out.ubg = self.lbg.copy(), self.ubg.copy()
        for row, c in zip(self.constraint_rows, problem.constraints):
            out.lbg[row], out.ubg[row] = c.lower, c.upper
        return out

    @property
    def solvers(self) -> dict:
        """IPOPT functions made for this NLP's functions (by options), shared by its retargeted copies."""
        holder = self.assembly if self.assembly is not None else self
        if getattr(holder, "_solvers", None) is None:
            holder._solvers = {}
        return holder._solvers

    def ipopt_functions(self) -> dict:
        """IPOPT's derivative functions assembled from the pieces' own (``nlpsol`` options; empty for the flat
        graph, whose derivatives CasADi makes itself); made once per NLP."""
        if self.assembly is None:
            return {}
        if getattr(self, "_ipopt_functions", None) is None:
            self._ipopt_functions = self.assembly.ipopt_functions()
        return self._ipopt_functions

    @property
    def total_knots(self) -> int:
        return len(self.q_idx)

    @property
    def n_x(self) -> int:
        """Number of decision variables (the size of ``x``, read from its bounds: no SX needed)."""
        return len(self.lbx)

    @property
    def n_g(self) -> int:
        """Number of constraint rows (the size of ``g``, read from its bounds)."""
        return len(self.lbg)

    # --- packing and unpacking -------------------------------------------
    def pack(self, q, v, a, forces: dict[str, np.ndarray], h: list[float], impulses=None, design=None,
             tangential=None, efforts=None) -> np.ndarray:
        """A vector ``x`` from knot arrays (``q, v, a``: T x n; ``forces[point]``: T, N; ``h``: per phase;
        ``design``: name -> value, default the start design; ``tangential[point]``: T x m, N; ``efforts``: T x
        the force-controlled joints, N or N m, default zero)."""
        x = np.zeros(self.n_x)
        for k in range(self.total_knots):
            x[self.q_idx[k]] = q[k]
            x[self.v_idx[k]] = v[k]
            x[self.a_idx[k]] = a[k]
            for p, i in self.f_idx[k].items():
                x[i] = forces.get(p, np.zeros(self.total_knots))[k] / self.force_scale
            if self.forced and efforts is not None:
                x[self.u_idx[k]] = np.asarray(efforts)[k] / self.force_scale
            for p, i in (self.ft_idx[k] if self.ft_idx else {}).items():
                x[i] = np.asarray((tangential or {}).get(p, np.zeros((self.total_knots, len(i)))))[k] / self.force_scale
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
        u = (np.array([x[self.u_idx[k]] for k in range(T)]) * self.force_scale if self.forced
             else np.zeros((T, 0)))
        return dict(t=t, phase=phase, q=q, v=v, a=a, forces=forces, h=h, impulses=impulses,
                    tangential=self.tangential_forces(x, forces), applied=u)

    def friction_points(self) -> list[str]:
        """Contacts with friction (stick or slide) in at least one phase, in the problem's order."""
        used = {c for ph in self.problem.phases for c in ph.friction}
        return [p for p in self.points if p in used]

    def tangential_forces(self, x, forces: dict) -> dict:
        """``{point: T x m}``: the tangential force (N) of each contact with friction along its surface's kept
        tangents (:mod:`.surfaces`), at every knot (zero where it is not active or frictionless): the stick
        phases' variables, the slide phases' ``-mu f_n T^T d``."""
        x = np.asarray(x, float).ravel()
        out = {}
        for p in self.friction_points():
            s = self.surfaces[p]
            col = np.zeros((self.total_knots, s.tangents.shape[1]))
            for L in self.phases:
                fr = self.problem.phases[L.index].friction_of(p)
                for k in range(L.start, L.start + L.knots):
                    if fr.law == "stick" and p in self.ft_idx[k]:
                        col[k] = x[self.ft_idx[k][p]] * self.force_scale
                    elif fr.law == "slide" and p in L.contacts:
                        col[k] = -s.mu * forces[p][k] * (s.tangents.T @ s.slide_direction(fr.direction))
            out[p] = col
        return out

    @property
    def contact_points(self) -> list[str]:
        """Contacts that are active in at least one phase, in the problem's order."""
        used = {c for ph in self.phases for c in ph.contacts}
        return [p for p in self.points if p in used]


def knot_rows(lay, G, L, k: int) -> None:
    """Every row family of knot ``k`` of phase ``L`` (and of its interval to ``k + 1``), in the NLP's order."""
    tau = dynamics_rows(lay, G, L, k)
    contact_rows(lay, G, L, k)
    clearance_rows(lay, G, L, k)
    limit_rows(lay, G, L, k, tau)
    integration_rows(lay, G, L, k)


def transcribe(problem: HybridProblem, sym=None, rule: str | None = None, mapped: bool = True) -> HybridNLP:
    """Transcribe ``problem`` into one NLP (see the module docstring); ``rule`` overrides the problem's.

    ``mapped`` (default): each phase's interior knots as one mapped function (:mod:`.mapping`), ``x, f, g``
    MX; ``False``: every row an SX expression (the flat graph, ``x, f, g`` SX).  Both give the same rows."""
    model = problem.model
    if sym is None:
        sym = model.symbolic(problem.frames_used())
    lay = lay_out(problem, sym, get_rule(rule or problem.rule))
    x = lay.V.x
    G = ConstraintSet()
    for L in lay.phases:
        interior = range(L.start + 1, L.end - 1)  # the knots of one kind (see .mapping)
        block = (knot_block(x, interior, lambda Gk, k, L=L: knot_rows(lay, Gk, L, k), f"knot_of_phase_{L.index}")
                 if mapped else None)
        for k in range(L.start, L.start + L.knots):
            if block is not None and k in interior:
                if k == interior.start:
                    G.add_mapped(block)
                continue
            knot_rows(lay, G, L, k)
    transitions = transition_rows(lay, G)
    first = len(G.labels)
    knot_constraint_rows(lay, G)
    constraint_rows = np.arange(first, len(G.labels))  # one row per knot constraint, in the problem's order
    design_constraint_rows(lay, G)
    V = lay.V
    x, f = V.x, objective(lay)  # (the impacts added their impulses to x)
    assembly = G.assemble(x, f) if mapped else None
    if assembly is not None:
        x, f, g = assembly.x, assembly.f, assembly.g
    else:
        g = G.g
    return HybridNLP(
        problem=problem, sym=lay.sym, rule=lay.rule.name, x=x, f=f, g=g,
        lbx=V.lb, ubx=V.ub, lbg=G.lb, ubg=G.ub, x_labels=V.labels, g_labels=G.labels,
        phases=lay.phases, transitions=transitions, q_idx=lay.q_idx, v_idx=lay.v_idx, a_idx=lay.a_idx,
        f_idx=lay.f_idx, force_scale=lay.W, controlled=lay.controlled, free=lay.free, points=lay.points,
        design_idx=np.asarray(lay.design_idx, int), design_names=tuple(lay.design_syms), midpoints=lay.mids,
        assembly=assembly, constraint_rows=constraint_rows, ft_idx=lay.ft_idx, surfaces=lay.surfaces,
        u_idx=lay.u_idx, forced=lay.forced,
    )


def bounds_only_key(problem: HybridProblem, rule: str):
    """What the NLP of ``problem`` under ``rule`` is a function of: the problem less what enters only the bounds
    of its rows (the knot constraints' limits) and what the transcription does not read (parameters, source,
    solver options; the model's design variables are part of the model).  Two problems with equal keys have one
    NLP up to :meth:`HybridNLP.retarget`."""
    from dataclasses import replace

    from ..problem import SolverOptions

    constraints = tuple(replace(c, lower=0.0, upper=0.0) for c in problem.constraints)
    return (rule, problem.replace(constraints=constraints, parameters={}, source=None, solver=SolverOptions(),
                                  name=""))


def build_nlp(problem, sym=None, rule: str | None = None) -> HybridNLP:
    """:func:`transcribe` for a :class:`~ollie_mb.problem.HybridProblem` or a schedule (converted)."""
    return transcribe(as_problem(problem), sym=sym, rule=rule)
