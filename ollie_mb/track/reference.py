"""The reference a tracking controller follows: an exact motion of the model near the plan's knots.

A solved plan is a transcription: its knots meet the dynamics only to the rule's local
error (on the default ollie 1e-3 mrad per interval in ``back_only``), and between the
knots it is an interpolation.  :class:`ModelMotion` replaces it by a motion of the model
itself, phase by phase: the re-simulation of :func:`ollie_mb.verify.simulate.resimulate`
(numeric Pinocchio, SciPy DOP853, rtol 1e-10; the motion-controlled joints'
accelerations as the transcription rule defines them between two knots,
:func:`~ollie_mb.verify.simulate.controlled_acceleration`: for ``trapezoidal`` the interval's mean
``(a_k + a_k+1) / 2``), from the phase's first written knot, or from verify's
*shadowing* start where the phase is open-loop unstable enough to leave verify's
tolerances (:class:`~ollie_mb.verify.tolerances.Tolerances`).  The reference state between
knots is that integration's dense output (the same integrator from the same start: the
same knot states as verify's), the reference control the rule's acceleration of the
interval.  A phase whose re-simulation stays outside the tolerances even shadowed (or
fails) keeps the plan's knots (``judged_by: "knots"`` in :attr:`ModelMotion.summary`).

Each phase starts on its own first knot: across an impact the reference jumps by the
difference between the next phase's start and the previous phase's end taken through the
declared impact law (``transitions`` in the summary).  A phase that ends on an impact is
shadowed to meet its last written knot where that brings its end closer (``END_SHADOW``,
:func:`end_shadow`: verify's shadowing with the last knot weighted ``END_WEIGHT`` times;
judged ``"shadowed to its last knot"``), so that the strike comes where the plan has it
(the plan's impacts meet the law on its written knots).  On the default ollie that jump is
what is left: the written knots of ``back_only`` drift 0.018 mm off the back wheel's
contact (verify's contact gap), so the model's motion, which holds the contact exactly,
brings the tail to the ground 31 µs after the plan, and the flight, which cannot change
the angular momentum, is entered off its reference by about 0.1 mrad and 1 mrad/s; the closed loop moves the pole
about 1.4 mrad in the flight to land on ``front_only``'s balance (1.47 mrad from the plan,
1.87 tracking the knots).  Two
remedies tried here (measured on the default ollie, unperturbed):

- ``CHAIN`` (off by default): a phase entered by an impact starts where the previous phase's motion
  reaches the guard, through the law (the reference continues past the phase's last knot
  to its guard); when its open-loop re-simulation from there leaves the tolerances (the
  one-wheel ``front_only``), verify's shadowing about that start, its corrections keeping
  the generalized momenta of the cyclic coordinates (:func:`cyclic_coordinates`).  The
  flight is then tracked within 0.004 mrad, but its landing is 0.3 mrad / 3 mrad/s off
  ``front_only``'s balance and the closed loop leaves the plan by 5.5 mrad there
  (against 1.47 mrad without).
- ``END_SHADOW`` (on by default, above) cannot help ``back_only`` (the 0.018 mm contact
  drift is no start's doing: its end stays 0.016 mm off); flight and ``front_only`` then
  end within 6e-5 / 3e-3 of their tolerances, and the deviation is unchanged (1.474
  mrad against 1.47 without).
"""

from __future__ import annotations

import numpy as np

CHAIN = False  # True: a phase entered by an impact starts where the previous phase's motion reaches the guard, through the law (see the module docstring)
END_SHADOW = True  # a phase that ends on an impact: shadowed to meet its last written knot (end_shadow)
KINDS = ("consistent", "knots")  # the reference: the model's motion (default) or the plan's knots as they are
DEFAULT = "consistent"
END_WEIGHT = 100.0  # a phase that ends on an impact: its last knot weighs this many times the others (end_shadow)
GUARD_SEARCH = 0.01  # s: how far past (or before) a phase's last knot its motion may reach the next impact's guard


def _plan_law(problem, ev):
    """The plan's own law of the motion-controlled joints through impact ``ev`` (``hold`` for
    :meth:`~ollie_mb.track.dynamics.PlantDynamics.impact`; ``"hold"`` where the joints' laws differ or it is no Newton
    impact): the jump of the reference at an impact is measured against it (before, always against a hold: on
    ``ollie_motor``, whose pole is free at the impacts, a 12.5 rad/s "jump" that the plan's own law has)."""
    from .dynamics import impact_laws

    if ev.impact is None or ev.impact.law != "newton":
        return "hold"
    laws = impact_laws(problem, ev, "ideal")
    return laws.pop() if len(laws) == 1 else "hold"


def verify_weights(model, tolerances=None) -> np.ndarray:
    """1 / tolerance per state coordinate (SI) from verify's tolerances (position mm / angle mrad, velocities)."""
    from ..numeric import joint_units
    from ..verify.tolerances import Tolerances

    return Tolerances.of(tolerances).weights(joint_units(model.pinocchio))


def cyclic_coordinates(plan, dyn, eps: float = 1e-6, tol: float = 1e-9) -> list[int]:
    """Free joint coordinates ``j`` whose generalized momentum ``(M v)_j`` every phase and impact conserves: the mass
    matrix and gravity do not depend on ``q_j`` and no point's height does (vertical contact forces and impulses have
    no component along it), checked at the plan's phase boundaries (the ollie: the horizontal position ``x``)."""
    n = plan.n
    out = []
    qs = [st.X_plan[k][:n] for st in plan.stages for k in (0, len(st.t) - 1)]
    for j in (j for j in range(n) if j not in plan.controlled):
        ok = True
        for q in qs:
            d = np.zeros(n)
            d[j] = eps
            dM = dyn.mass(q + d) - dyn.mass(q - d)
            dg = dyn.solve(q + d, np.zeros(n), np.zeros(len(plan.controlled)), [])[2] - \
                dyn.solve(q - d, np.zeros(n), np.zeros(len(plan.controlled)), [])[2]
            jz = dyn.jz(q, list(plan.points))[:, j] if plan.points else np.zeros(0)
            if (np.max(np.abs(dM)) > tol * max(1.0, np.max(np.abs(dyn.mass(q)))) or np.max(np.abs(dg)) > 1e-6
                    or np.max(np.abs(jz), initial=0.0) > 1e-9):
                ok = False
                break
        if ok:
            out.append(j)
    return out


class _Conserving:
    """A :class:`~ollie_mb.verify.simulate.PhaseSimulation` whose shadowing corrections keep the cyclic coordinates'
    generalized momenta (a correction along them would be an error no internal motor can undo)."""

    def __init__(self, sim, cyclic):
        self._sim, self._cyclic = sim, list(cyclic)

    def __getattr__(self, name):
        return getattr(self._sim, name)

    def tangent(self, s, free, heights, eps=1e-7):
        N = self._sim.tangent(s, free, heights, eps)
        if not self._cyclic:
            return N
        n = self._sim.n
        s = np.asarray(s, float)

        def p(x):
            return (self._sim.dyn.mass(x[:n]) @ x[n:])[self._cyclic]

        D = np.zeros((len(self._cyclic), len(s)))
        for k in range(len(s)):
            d = np.zeros(len(s))
            d[k] = eps
            D[:, k] = (p(s + d) - p(s - d)) / (2 * eps)
        _, sv, Vt = np.linalg.svd(D @ N)
        rank = int(np.sum(sv > 1e-9 * max(sv.max(initial=0.0), 1.0)))
        return N @ Vt[rank:].T


def end_shadow(sim, Sw, weights, free, contact_heights, factor: float = END_WEIGHT, iterations: int = 4):
    """A start (tangent to the phase's contacts, on the free coordinates) whose re-simulation follows the written
    knots and meets the last one: verify's shadowing (:func:`~ollie_mb.verify.simulate.shadowing`: the linearization
    about the written knots, ``sim.jacobians``, ``sim.tangent``, then chord iterations on the real re-simulation)
    with the last knot's rows weighted ``factor`` times more.  ``{"s0", "states", "error", "end_error",
    "correction"}`` (weighted: 1 = the tolerance) of the best start, or None when a re-simulation fails."""
    K, mdim = Sw.shape
    A = sim.jacobians(Sw)
    N = sim.tangent(Sw[0], free, contact_heights)
    ends = sim.one_step(Sw)
    if not np.all(np.isfinite(ends)):
        return None
    defects = ends - Sw[1:]
    E = np.zeros((K, mdim))
    P = np.zeros((K, mdim, N.shape[1]))
    P[0] = N
    for i in range(K - 1):
        E[i + 1] = A[i] @ E[i] + defects[i]
        P[i + 1] = A[i] @ P[i]
    rw = np.repeat(weights[None, :], K, axis=0)
    rw[-1] *= factor
    G = (P * rw[:, :, None]).reshape(K * mdim, -1)
    alpha = np.linalg.lstsq(G, -(E * rw).ravel(), rcond=None)[0]
    best = None
    for _ in range(iterations):
        s0 = Sw[0] + N @ alpha
        S, _ = sim.run(s0)
        if sim.failure is not None:
            break
        r = (S - Sw) * weights[None, :]
        score = float(np.sum((r * (rw / weights[None, :])) ** 2))
        if best is None or score < best["score"]:
            best = {"s0": s0, "states": S, "score": score, "error": float(np.max(np.abs(r))),
                    "end_error": float(np.max(np.abs(r[-1]))),
                    "correction": float(np.max(np.abs((s0 - Sw[0]) * weights)))}
        alpha = alpha + np.linalg.lstsq(G, -(r * (rw / weights[None, :])).ravel(), rcond=None)[0]
    return best


class ModelMotion:
    """Per phase of ``plan``'s schedule: the exact motion of the model that verify's re-simulation finds (dense)."""

    def __init__(self, plan, tolerances=None):
        from ..problem import as_problem
        from ..schedule import Touchdown
        from ..verify.simulate import resimulate
        from .lqr import plan_dynamics

        traj = plan.traj
        problem = as_problem(plan.schedule)
        self.weights = w = verify_weights(plan.schedule.model, tolerances)
        R = resimulate(traj, problem, weights=w, shadow=True)
        Sw_all = np.hstack([R["q_written"], R["v_written"]])
        self.phases = {}
        rows = []
        self._dyn = plan_dynamics(plan)
        self._cyclic = cyclic_coordinates(plan, self._dyn)
        spec = {p.name: p for p in plan.schedule.spec.phases}
        prev = None
        phs = list(problem.phases)
        phases_after = {a.name: b.name for a, b in zip(phs[:-1], phs[1:])
                        if any(isinstance(ev, Touchdown) for ev in spec[b.name].enter)}
        for ph, res in zip(problem.phases, R["phases"]):
            td = next((ev for ev in spec[ph.name].enter if isinstance(ev, Touchdown)), None)
            cur, row = self._phase(plan, R, ph, res, td, prev, phases_after.get(ph.name), Sw_all[res["knots"]])
            if CHAIN and td is not None and prev is not None and prev["sols"]:
                rows[-1]["guard_time_s"] = prev["t_end"] - float(prev["t"][-1])
            self.phases[ph.name] = cur
            rows.append(row)
            prev = cur
        self.transitions = self._transitions(plan, problem)
        Xall = np.vstack([self.phases[ph.name]["X"] for ph in problem.phases])
        self.X = Xall
        self.error_knots = self._units(plan, np.abs(Xall - Sw_all).max(axis=0))
        self.summary = {"kind": "consistent", "method": "verify's re-simulation per phase (ollie_mb.verify.simulate."
                        "resimulate: DOP853 rtol 1e-10, the rule's controls between knots; shadowed where verify "
                        "shadows; a phase ending on an impact shadowed to its last knot where that brings its end "
                        "closer), dense between knots; each phase from its own start (transitions: the jumps)",
                        "chain": CHAIN, "end_shadow": END_SHADOW, "phases": rows, "error_to_knots": self.error_knots,
                        "transitions": self.transitions}

    def _phase(self, plan, R, ph, res, td, prev, nxt, Sw):
        """Phase ``ph``'s motion: verify's accepted start (or, entered by an impact with ``CHAIN``, the previous
        phase's motion through the law; ending on an impact with ``END_SHADOW``, shadowed to meet its last
        knot), integrated densely; ``(the phase's record, its summary row)``."""
        from ..verify.simulate import PhaseSimulation

        traj, w, dyn, controlled = plan.traj, self.weights, R["dyn"], R["controlled"]
        a_w, v_w = R["a_written"], R["v_written"]
        ks, S = res["knots"], res["accepted"]
        ok = res["failure"] is None and np.all(np.isfinite(S)) and float(np.max(np.abs((S - Sw) * w))) <= 1.0
        sim = PhaseSimulation(dyn, traj.t[ks], a_w[np.ix_(ks, controlled)], ph.contacts, traj.rule, list(R["points"]),
                              vc=v_w[np.ix_(ks, controlled)])
        judged = res["judged_by"] if ok else "knots"
        start = S[0] if ok else None
        end_info = None
        if CHAIN and td is not None and prev is not None and prev["sols"]:
            start, judged = self._chained_start(plan, R, ph, td, prev, sim, Sw, start, judged)
        if END_SHADOW and ok and not judged.startswith("chained") and nxt is not None and len(ks) > 2:
            start, judged, end_info = self._end_shadowed_start(plan, R, ph, sim, Sw, S, start, judged)
        X, sols, accs, judged = self._dense(traj, ks, sim, Sw, start, judged)
        cur = {"name": ph.name, "knots": ks, "t": traj.t[ks], "X": X, "sols": sols, "accs": accs, "judged_by": judged,
               "U": a_w[np.ix_(ks, controlled)], "contacts": list(ph.contacts), "sim": sim,
               "t_end": float(traj.t[ks[-1]]), "ext": None}
        row = {"phase": ph.name, "judged_by": judged, "reference_error": self._units(plan, np.abs(X - Sw).max(axis=0)),
               "shadow_correction": (None if res["shadow"] is None or judged != "shadowed" else
                                     self._units(plan, np.abs(res["shadow"]["correction_state"]))),
               "weighted_errors": end_info}
        return cur, row

    def _chained_start(self, plan, R, ph, td, prev, sim, Sw, start, judged):
        """Entered by an impact: start where the previous phase's motion reaches the guard, through the law (or
        verify's shadowing about that start, where it is open-loop unstable from there)."""
        from ..numeric import SimulationFailure
        from ..verify.simulate import shadowing

        w = self.weights
        chained = self._strike(plan, prev, td, [c for c in prev["contacts"] if c in ph.contacts])
        if chained is None:
            return start, judged
        Sc, _ = sim.run(chained)
        if sim.failure is None and float(np.max(np.abs((Sc - Sw) * w))) <= 1.0:
            return chained, "chained"
        S2 = Sw.copy()
        S2[0] = chained
        ends = sim.one_step(S2)
        try:
            sh = shadowing(_Conserving(sim, self._cyclic), S2, ends, ends - S2[1:], w, R["free"],
                           np.array([plan.heights[c] for c in ph.contacts]))
        except (SimulationFailure, np.linalg.LinAlgError):
            sh = None
        if sh is not None and sh["error"] <= 1.0 and sh["correction"] <= 1.0:
            return sh["s0"], "chained, shadowed"
        return start, judged

    def _end_shadowed_start(self, plan, R, ph, sim, Sw, S, start, judged):
        """The next phase begins with an impact: a start whose motion ends on the written last knot, so the strike
        comes when and where the plan has it (the plan's impacts meet the law on its written knots)."""
        from ..numeric import SimulationFailure

        w = self.weights
        try:
            es = end_shadow(sim, Sw, w, R["free"], np.array([plan.heights[c] for c in ph.contacts]))
        except (SimulationFailure, np.linalg.LinAlgError):
            es = None
        err0 = float(np.max(np.abs((S - Sw) * w)))
        end0 = float(np.max(np.abs((S[-1] - Sw[-1]) * w)))
        if es is not None and es["error"] <= 1.0 and es["correction"] <= 1.0 and es["end_error"] < end0:
            return es["s0"], "shadowed to its last knot", {"end_error_before": end0, "end_error": es["end_error"],
                                                            "error_before": err0, "error": es["error"]}
        return start, judged, None

    @staticmethod
    def _dense(traj, ks, sim, Sw, start, judged):
        """The motion densely from ``start`` (for verify's accepted start: the same integrator, the same states):
        ``(knot states, dense outputs, accelerations, judged_by)``; the written knots when there is no start or the
        integration fails."""
        from ..numeric import SimulationFailure

        sols, accs = [], []
        X = Sw.copy()
        if start is None:
            return X, sols, accs, judged
        X[0] = start
        try:
            for i in range(len(ks) - 1):
                X[i + 1], sol = sim.interval(i, X[i], dense=True)
                sols.append(None if sol is None else sol.sol)
                accs.append(sim._accel(i) if traj.t[ks[i + 1]] > traj.t[ks[i]] else None)
        except SimulationFailure:
            return Sw.copy(), [], [], "knots"
        return X, sols, accs, judged

    def _strike(self, plan, prev, td, stay):
        """The state after the impact where ``prev``'s motion brings the striking point to its height (moving
        down): the motion extended past its last knot (the last interval's control) or cut before it; sets
        ``prev["t_end"]`` (and ``prev["ext"]``, the extension's dense output).  None when it does not get there
        within ``GUARD_SEARCH`` s of the last knot."""
        from scipy.integrate import solve_ivp
        from scipy.optimize import brentq

        n, dyn, p = plan.n, self._dyn, td.touchdown
        hgt = plan.heights[p]

        def gap(x):
            return float(dyn.heights(x[:n], [p])[0] - hgt)

        t, X = prev["t"], prev["X"]
        x_end = X[-1]
        if gap(x_end) > 0:  # above at the last knot: on with the last interval's control
            acc = prev["accs"][-1] if prev["accs"] and prev["accs"][-1] is not None else (lambda tt: prev["U"][-1])

            def rhs(tt, x):
                a, _, _ = dyn.solve(x[:n], x[n:], acc(tt), prev["contacts"])
                return np.concatenate([x[n:], a])

            def ev(tt, x):
                return gap(x)
            ev.terminal, ev.direction = True, -1
            sol = solve_ivp(rhs, (float(t[-1]), float(t[-1]) + GUARD_SEARCH), x_end, method="DOP853", rtol=1e-10,
                            atol=1e-12, events=ev, dense_output=True)
            if not len(sol.t_events[0]):
                return None
            te = float(sol.t_events[0][0])
            prev["t_end"], prev["ext"] = te, sol.sol
            xm = np.asarray(sol.sol(te), float)
        else:  # at or below: the crossing within the last intervals
            i = len(t) - 2
            while i >= 0 and (prev["sols"][i] is None or gap(X[i]) <= 0):
                i -= 1
            if i < 0 or float(t[-1]) - float(t[i]) > GUARD_SEARCH:
                return None
            f = prev["sols"][i]
            te = brentq(lambda tt: gap(f(tt)), float(t[i]), float(t[i + 1]), xtol=1e-14)
            xm = np.asarray(f(te), float)
            prev["t_end"] = te
        vp, _, _ = dyn.impact(xm[:n], xm[n:], p, stay, float(td.restitution))
        return np.concatenate([xm[:n], vp])

    @staticmethod
    def _units(plan, e) -> dict:
        """``{name: value}`` in mm / mrad (positions) and mm/s / mrad/s (velocities) from SI values."""
        return {name: float(v) * 1000.0 for name, v in zip(plan.state_names, e)}

    def _transitions(self, plan, problem) -> list:
        """Per phase after the first: the jump of the reference at its start, against the previous phase's end taken
        through the declared impact law (or continuous without an impact)."""
        from ..schedule import Touchdown
        from .lqr import plan_dynamics

        dyn = plan_dynamics(plan)
        n = plan.n
        out = []
        phs = list(problem.phases)
        spec = {p.name: p for p in plan.schedule.spec.phases}
        for i, (prev, ph) in enumerate(zip(phs[:-1], phs[1:]), start=1):
            P = self.phases[prev.name]
            xm = self._at(P, P["t_end"])[0] if P["sols"] else P["X"][-1]
            xp = self.phases[ph.name]["X"][0]
            td = next((ev for ev in spec[ph.name].enter if isinstance(ev, Touchdown)), None)
            if td is not None:
                stay = [c for c in prev.contacts if c in ph.contacts]
                vp, _, _ = dyn.impact(xm[:n], xm[n:], td.touchdown, stay, float(td.restitution),
                                      _plan_law(problem, problem.event(i)))
                xm = np.concatenate([xm[:n], vp])
            out.append({"into": ph.name, "impact": td is not None, "jump": self._units(plan, np.abs(xp - xm))})
        return out

    def reference(self, plan, s: int, tau: float):
        """``(x_ref, u_ref)`` of stage ``s`` at plan time ``tau`` (clipped to the stage; before an early-entered
        stage's start: the stage before's state and this stage's first control, as
        :meth:`~ollie_mb.track.plan.Plan.reference`)."""
        st = plan.stages[s]
        if tau < st.t0 and s > 0 and st.touchdown is None:
            return self.reference(plan, s - 1, tau)[0], self.control(st, st.t0)
        ph = self.phases[st.phase]
        last = st.knots[-1] == ph["knots"][-1]  # the phase's last stage: its motion runs to the guard (t_end)
        tau = min(max(tau, st.t0), ph["t_end"] if last and ph["sols"] else st.t1)
        if not ph["sols"]:  # the plan's knots (the re-simulation left the tolerances)
            return plan.plan_reference(s, tau)
        return self._at(ph, tau)

    def _at(self, ph, tau):
        """``(x, u)`` of phase motion ``ph`` at ``tau`` (past its last knot: the extension to the guard)."""
        t = ph["t"]
        if tau > t[-1] and ph["ext"] is not None:
            acc = ph["accs"][-1]
            return np.asarray(ph["ext"](tau), float), (ph["U"][-1].copy() if acc is None else np.array(acc(tau), float))
        i = self._interval(t, tau)
        if ph["sols"][i] is None:
            return ph["X"][i].copy(), ph["U"][i].copy()
        acc = ph["accs"][i]
        return np.asarray(ph["sols"][i](tau), float), (ph["U"][i].copy() if acc is None else np.array(acc(tau), float))

    @staticmethod
    def _interval(t, tau) -> int:
        i = int(np.clip(np.searchsorted(t, tau, side="right") - 1, 0, len(t) - 2))
        while i > 0 and t[i + 1] <= t[i]:
            i -= 1
        return i

    def control(self, st, tau) -> np.ndarray:
        ph = self.phases[st.phase]
        if len(ph["t"]) < 2 or not ph["sols"]:
            return ph["U"][0].copy()
        i = self._interval(ph["t"], min(max(tau, st.t0), st.t1))
        acc = ph["accs"][i]
        return ph["U"][i].copy() if acc is None else np.array(acc(tau), float)

    def knot_states(self, st) -> np.ndarray:
        """The motion's states at stage ``st``'s knots (K x 2n)."""
        ph = self.phases[st.phase]
        return ph["X"][np.searchsorted(ph["knots"], st.knots)]
