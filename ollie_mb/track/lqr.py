"""Time-varying LQR along a solved hybrid trajectory, phase by phase, on each phase's constrained dynamics
(state ``x = (q, v)``, input the motion-controlled joints' accelerations; SI): the linearization, the
symmetries, the Riccati equation backwards per phase with its terminal cost (chained through the impacts),
the gain schedule, and the file ``gains.npz``.  The method and its reasons: docs/tracking.md."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, OllieError
from .dynamics import PlantDynamics

GAINS_NAME = "gains.npz"
FD_STEP = 1e-6
SYMMETRY_TOL = 1e-6  # relative: a column of A below this (x its largest entry) is zero; central differences at FD_STEP
# carry round-off of about 1e-16 / FD_STEP^2 ~ 1e-9 in the acceleration rows, so a tolerance at that level misses a symmetry
CHAINS = ("none", "saltation", "event")  # a phase's terminal cost: terminal x Q, or the next phase's cost-to-go mapped
DEFAULT_SCALES = {"position": 0.01, "angle": 0.02, "velocity": 0.1, "angular_velocity": 0.2, "control": None,
                  "terminal": 10.0}


def plan_dynamics(plan, model=None) -> PlantDynamics:
    """Numeric constrained dynamics of ``model`` (default: the plan's) with the plan's points and controlled joints."""
    m = (model or plan.schedule.model).pinocchio
    return PlantDynamics(m, plan.points, plan.controlled)


def weights(plan, overrides: dict | None = None):
    """``(Q, R, Qf, scales)`` from the schedule's ``tracking`` section, then ``overrides`` (non-None values)."""
    from ..numeric import joint_units

    sc = dict(DEFAULT_SCALES)
    tr = plan.schedule.spec.tracking
    if tr is not None:
        sc.update({k: v for k, v in tr.model_dump(exclude={"force_margin"}).items() if v is not None})
    for k, v in (overrides or {}).items():
        if k not in sc:
            raise InputError(f"unknown tracking weight '{k}'; known: {', '.join(sc)}")
        if v is not None:
            v = float(v)
            if not np.isfinite(v) or v <= 0:
                raise InputError(f"tracking weight {k}: expected a number > 0, got {v}")
            sc[k] = v
    units = joint_units(plan.schedule.model.pinocchio)
    qs = [sc["position"] if u == "mm" else sc["angle"] for u in units]
    vs = [sc["velocity"] if u == "mm" else sc["angular_velocity"] for u in units]
    Q = np.diag(1.0 / np.square(qs + vs))
    if sc["control"] is not None:
        us = np.full(len(plan.controlled), sc["control"])
    else:
        us = np.maximum(np.abs(plan.u_min), np.abs(plan.u_max))
        if not np.all(np.isfinite(us)):
            raise InputError("tracking: a controlled joint has no acceleration bound; give tracking.control (rad/s^2)")
    R = np.diag(1.0 / np.square(us))
    return Q, R, sc["terminal"] * Q, sc


def linearize(dyn: PlantDynamics, x, u, contacts, eps: float = FD_STEP):
    """``(A, B)`` of ``x' = (v, a(q, v, u))`` under ``contacts`` (central differences)."""
    n = dyn.nv
    x = np.asarray(x, float)
    u = np.asarray(u, float)

    def f(xx, uu):
        a, _, _ = dyn.solve(xx[:n], xx[n:], uu, list(contacts))
        return np.concatenate([xx[n:], a])

    A = np.zeros((2 * n, 2 * n))
    B = np.zeros((2 * n, len(u)))
    for j in range(2 * n):
        d = np.zeros(2 * n)
        d[j] = eps
        A[:, j] = (f(x + d, u) - f(x - d, u)) / (2 * eps)
    for j in range(len(u)):
        d = np.zeros(len(u))
        d[j] = eps
        B[:, j] = (f(x, u + d) - f(x, u - d)) / (2 * eps)
    return A, B


def saltation(dyn: PlantDynamics, plan, s: int, hold="hold", eps: float = FD_STEP, resync: bool = False) -> np.ndarray:
    """Saltation matrix of the transition into stage ``s`` (identity without an impact).

    ``resync=True``: the map for a controller whose clock restarts at the *detected* impact (the simulation's
    controller does): the error after the impact, against the next phase's reference on the restarted clock, is
    ``DR (I - f- Dg / (Dg f-)) dx-`` -- the pre-impact error projected onto the guard along the flow (an earlier or
    later impact is no error once the clock restarts), then through the impact map.  Without it (the classical
    saltation matrix, both clocks running on) ``DR + (f+ - DR f-) Dg / (Dg f-)``."""
    st, prev = plan.stages[s], plan.stages[s - 1]
    n = dyn.nv
    if st.touchdown is None:
        return np.eye(2 * n)
    td = st.touchdown
    p = td.touchdown
    stay = [c for c in prev.contacts if c in st.contacts]
    xm = prev.X[-1]

    def reset(x):
        vp, _, _ = dyn.impact(x[:n], x[n:], p, stay, td.restitution, hold)
        return np.concatenate([x[:n], vp])

    DR = np.zeros((2 * n, 2 * n))
    for j in range(2 * n):
        d = np.zeros(2 * n)
        d[j] = eps
        DR[:, j] = (reset(xm + d) - reset(xm - d)) / (2 * eps)
    am, _, _ = dyn.solve(xm[:n], xm[n:], prev.U[-1], list(prev.contacts))
    fm = np.concatenate([xm[n:], am])
    xp = reset(xm)
    ap, _, _ = dyn.solve(xp[:n], xp[n:], st.U[0], list(st.contacts))
    fp = np.concatenate([xp[n:], ap])
    Dg = np.concatenate([dyn.jz(xm[:n], [p])[0], np.zeros(n)])
    rate = float(Dg @ fm)
    if abs(rate) < 1e-9:
        return DR
    if resync:
        return DR @ (np.eye(2 * n) - np.outer(fm, Dg) / rate)
    return DR + np.outer(fp - DR @ fm, Dg) / rate


def _between(tk, Vs, t):
    """``Vs`` (one per knot time ``tk``) linear between the knots at ``t``."""
    if len(tk) < 2:
        return Vs[0]
    k = int(np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2))
    w = float(np.clip((t - tk[k]) / (tk[k + 1] - tk[k]), 0.0, 1.0)) if tk[k + 1] > tk[k] else 0.0
    return (1 - w) * Vs[k] + w * Vs[k + 1]


def _clip(P, top):
    """The symmetric ``P`` with its eigenvalues clipped to ``[0, top]``."""
    w, V = np.linalg.eigh(0.5 * (P + P.T))
    return (V * np.clip(w, 0.0, top)) @ V.T


@dataclass
class Gains:
    """Per-knot gains along the plan (see the module docstring for the file)."""

    t: np.ndarray
    stage: np.ndarray
    phase: list
    K: np.ndarray
    P: np.ndarray
    x_ref: np.ndarray
    u_ref: np.ndarray
    state_names: list
    input_names: list
    Q: np.ndarray
    R: np.ndarray
    Qf: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    info: dict
    parts: dict | None = None  # stage index -> (t, K) of that stage's own knots (a knot two stages share has both)
    x_plan: np.ndarray | None = None  # the plan's own knot states (x_ref is the tracked reference's)

    def stage_gains(self, s: int):
        idx = np.flatnonzero(self.stage == s)
        return self.t[idx], self.K[idx]

    def write(self, folder) -> Path:
        path = Path(folder) / GAINS_NAME
        buf = io.BytesIO()
        fine = {}
        if self.parts:
            order = sorted(self.parts)
            fine = {"fine_t": np.concatenate([self.parts[s][0] for s in order]),
                    "fine_stage": np.concatenate([np.full(len(self.parts[s][0]), s) for s in order]),
                    "fine_K": np.concatenate([self.parts[s][1] for s in order])}
        if self.x_plan is not None:
            fine["x_plan"] = self.x_plan
        np.savez(buf, t=self.t, stage=self.stage, phase=np.array(self.phase), K=self.K, P=self.P, x_ref=self.x_ref,
                 u_ref=self.u_ref, state_names=np.array(self.state_names), input_names=np.array(self.input_names),
                 Q=self.Q, R=self.R, Qf=self.Qf, u_min=self.u_min, u_max=self.u_max, info=np.array(json.dumps(self.info)),
                 **fine)
        from ..trajectory import atomic_write

        atomic_write(path, buf.getvalue())
        return path

    @classmethod
    def read(cls, folder) -> "Gains":
        path = Path(folder) / GAINS_NAME
        try:
            z = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise InputError(f"{path}: unreadable gains: {exc}") from None
        parts = None
        if "fine_t" in z.files:
            fs = z["fine_stage"]
            parts = {int(s): (z["fine_t"][fs == s], z["fine_K"][fs == s]) for s in np.unique(fs)}
        return cls(t=z["t"], stage=z["stage"], phase=[str(p) for p in z["phase"]], K=z["K"], P=z["P"], x_ref=z["x_ref"],
                   u_ref=z["u_ref"], state_names=[str(s) for s in z["state_names"]],
                   input_names=[str(s) for s in z["input_names"]], Q=z["Q"], R=z["R"], Qf=z["Qf"], u_min=z["u_min"],
                   u_max=z["u_max"], info=json.loads(str(z["info"])), parts=parts,
                   x_plan=z["x_plan"] if "x_plan" in z.files else None)


def symmetries(dyn: PlantDynamics, plan, lins, tol: float = SYMMETRY_TOL) -> list[int]:
    """Joint coordinates along which the plan is invariant (cyclic): no phase's linearized dynamics depend on them
    and no point's height does (for the ollie: the horizontal position on flat frictionless ground)."""
    n = plan.n
    out = []
    for j in range(n):
        dyn_free = all(np.max(np.abs(A[:, j])) <= tol * max(1.0, np.max(np.abs(A))) for L in lins.values() for A, _ in L)
        h_free = all(np.max(np.abs(dyn.jz(st.X[k][:n], list(plan.points))[:, j]), initial=0.0) <= tol
                     for st in plan.stages for k in (0, len(st.t) - 1))
        if dyn_free and h_free:
            out.append(j)
    return out


def minimal_coordinates(dyn: PlantDynamics, plan, st, eps: float = FD_STEP, contacts=None):
    """``(ind, dep, N)``: the state coordinates kept (``ind``) and eliminated (``dep``) in stage ``st``, and per knot
    the basis ``N`` (2n x m) with ``dx = N dx[ind]`` on the linearized contact manifold (heights and normal
    velocities of the active contacts fixed).  The eliminated coordinates are the free joints' positions (and their
    velocities) chosen by a column-pivoted QR of the contacts' vertical Jacobian at the phase's middle knot."""
    from scipy.linalg import qr

    n = dyn.nv
    K = len(st.t)
    contacts = list(st.contacts if contacts is None else contacts)
    if not contacts:
        return list(range(2 * n)), [], np.repeat(np.eye(2 * n)[None], K, axis=0)
    free = [j for j in range(n) if j not in dyn.c]
    Xm = st.X[K // 2]
    J = dyn.jz(Xm[:n], contacts)[:, free]
    _, _, piv = qr(J, pivoting=True)
    depq = sorted(free[i] for i in piv[: len(contacts)])
    dep = depq + [n + j for j in depq]
    ind = [i for i in range(2 * n) if i not in dep]

    def g(x):
        return np.concatenate([dyn.heights(x[:n], contacts), dyn.jz(x[:n], contacts) @ x[n:]])

    N = np.zeros((K, 2 * n, len(ind)))
    for k in range(K):
        x = st.X[k]
        Dg = np.zeros((2 * len(contacts), 2 * n))
        for j in range(2 * n):
            d = np.zeros(2 * n)
            d[j] = eps
            Dg[:, j] = (g(x + d) - g(x - d)) / (2 * eps)
        N[k][ind] = np.eye(len(ind))
        N[k][dep] = -np.linalg.solve(Dg[:, dep], Dg[:, ind])
    return ind, dep, N


class RiccatiError(OllieError):
    """The Riccati equation of a phase could not be integrated (a result, not bad input: exit code 1)."""

    exit_code = 1


RICCATI_METHODS = ("RK45", "Radau")  # tried in turn: the explicit one (fast), then a stiff one


def riccati_atol(Qs, rtol: float) -> float:
    """The Riccati integration's absolute tolerance: ``rtol`` times the running weight's largest entry (at least 1).

    Not the terminal cost's: a mapped terminal cost can be 1e15 (a grazing touchdown, whose time is that sensitive
    to the state) and falls to the running cost's level within microseconds; a tolerance scaled by it (1e-8 x
    7.65e15) left the rest of the phase without accuracy, the solution went indefinite and blew up
    (``front_only`` of the Hermite-Simpson default ollie: "Required step size is less than spacing between numbers").
    """
    return rtol * max(1.0, float(np.max(np.abs(Qs))))


def integrate_riccati(rhs, st, PT, rtol: float, atol: float, methods=RICCATI_METHODS):
    """``solve_ivp`` of ``rhs`` backwards over stage ``st`` from ``PT`` (dense output): each method of ``methods`` in
    turn until one reaches the stage's start; :class:`RiccatiError` naming the phase, the time reached, the size of
    ``P`` there and every method's reason if none does."""
    from scipy.integrate import solve_ivp

    why = []
    for method in methods:
        sol = solve_ivp(rhs, (st.t1, st.t0), PT.ravel(), method=method, rtol=rtol, atol=atol, dense_output=True)
        if sol.success:
            sol.riccati_method = method
            return sol
        why.append(f"{method} stopped at t = {sol.t[-1]:.6g} s with max |P| {np.max(np.abs(sol.y[:, -1])):.3g}: "
                   f"{sol.message}")
    raise RiccatiError(f"tracking: the Riccati equation of phase '{st.name}' ({st.t0:.6g} .. {st.t1:.6g} s, "
                       f"integrated backwards from a terminal cost of max |P| {np.max(np.abs(PT)):.3g}) could not be "
                       f"integrated: " + "; ".join(why) + "; no gains written")


def tvlqr(plan, dyn: PlantDynamics | None = None, overrides: dict | None = None, hold="hold", rtol: float = 1e-8,
          chain="event", cap: float | None = None, rest_free: bool = True, liftoff_chain: bool = True,
          fine: bool = True) -> Gains:
    """Time-varying LQR gains along ``plan`` (a :class:`~ollie_mb.track.plan.Plan`), on each phase's minimal
    coordinates (see :func:`minimal_coordinates` and the module docstring)."""
    chain = {True: "saltation", False: "none", None: "none"}.get(chain, chain)
    if chain not in CHAINS:
        raise InputError(f"tracking chain: expected one of {', '.join(CHAINS)}, got {chain!r}")
    dyn = dyn or plan_dynamics(plan)
    Q, R, Qf, scales = weights(plan, overrides)
    def held(st):  # the contacts the gains assume: a resting point (no force in the plan) is not held
        return [c for c in st.contacts if not (rest_free and c in st.resting)]

    lins = {st.index: [linearize(dyn, st.X[k], st.U[k], held(st)) for k in range(len(st.t))] for st in plan.stages}
    sym = symmetries(dyn, plan, lins)
    for j in sym:  # an error along a symmetry of the plan is no error: not weighted, not corrected
        Q[j, j] = Qf[j, j] = 0.0
    Rinv = np.linalg.inv(R)
    mfull = 2 * plan.n
    T = len(plan.traj.t)
    K = np.zeros((T, len(plan.controlled), mfull))
    P = np.zeros((T, mfull, mfull))
    coords = {}
    riccati = {}  # phase -> the solve_ivp method that integrated its Riccati equation
    parts = {}
    Pnext = None  # cost-to-go at the start of the next stage, in its minimal coordinates
    ind_next = None
    for s in range(len(plan.stages) - 1, -1, -1):
        st = plan.stages[s]
        ind, dep, N = minimal_coordinates(dyn, plan, st, contacts=held(st))
        coords[st.name] = {"kept": [plan.state_names[i] for i in ind], "eliminated": [plan.state_names[i] for i in dep]}
        m = len(ind)
        lin = lins[st.index]
        As = np.array([a[ind] @ N[k] for k, (a, _) in enumerate(lin)])
        Bs = np.array([b[ind] for _, b in lin])
        Qs = np.array([N[k].T @ Q @ N[k] for k in range(len(st.t))])
        cont = rest_free and st.resting and set(held(st)) == set(plan.stages[s + 1].contacts)  # the same dynamics on
        if Pnext is None or chain == "none" or (chain == "event" and plan.stages[s + 1].touchdown is None and not cont
                                                     and not liftoff_chain):
            PT = N[-1].T @ Qf @ N[-1]
        else:
            Xi = saltation(dyn, plan, s + 1, hold, resync=chain == "event")
            Mx = Xi[ind_next] @ N[-1]
            PT = Mx.T @ Pnext @ Mx
            if cap is not None:  # eigenvalues clipped to cap x the largest of the terminal weight's
                PT = _clip(PT, cap * float(np.max(np.linalg.eigvalsh(N[-1].T @ Qf @ N[-1]))))
        Ps, tf, Pf, method = _riccati(st, As, Bs, Qs, Rinv, PT, m, rtol, fine)
        if method is not None:
            riccati[st.name] = method
        parts[st.index] = _stage_gains(plan, st, ind, Bs, Ps, tf, Pf, Rinv, sym, K, P)
        Pnext, ind_next = Ps[0], ind
    stage = np.zeros(T, int)
    for st in plan.stages:
        stage[st.knots] = st.index
    info = {"scales": scales, "rule": plan.rule, "hold": hold, "coordinates": coords, "chain": chain, "cap": cap, "rest_free": rest_free,
            "liftoff_chain": liftoff_chain, "fine": fine, "riccati_method": riccati,
            "symmetries": [plan.state_names[j] for j in sym], "reference": plan.reference_summary,
            "method": "continuous differential Riccati equation backwards per phase (solve_ivp RK45, Radau if it stops) on minimal "
                      "coordinates; saltation matrices at impacts; terminal weight terminal x Q",
            "linearization": f"central differences of the constrained dynamics, step {FD_STEP:g}"}
    return Gains(t=plan.traj.t.copy(), stage=stage, phase=list(plan.traj.phase), K=K, P=P, x_ref=plan.X.copy(),
                 u_ref=plan.U.copy(), state_names=plan.state_names, input_names=plan.input_names, Q=Q, R=R, Qf=Qf,
                 u_min=plan.u_min, u_max=plan.u_max, info=info, parts=parts, x_plan=plan.X_plan.copy())



def _riccati(st, As, Bs, Qs, Rinv, PT, m: int, rtol: float, fine: bool):
    """The stage's continuous Riccati equation backwards from ``PT`` (its matrices linear between knots):
    ``(P at the knots, the gain schedule's times, P at them, the solve_ivp method or None)``.  The gain schedule:
    the knots and the integrator's own steps, each in quarters (they crowd where P changes fast, as at a phase's
    end after a large terminal cost; a gain linear between knots is wrong there by orders of magnitude)."""
    if not st.t1 > st.t0:
        Ps = np.repeat(PT[None], len(st.t), axis=0)
        tf, Pf = st.t.copy(), Ps.copy()
        return 0.5 * (Ps + np.transpose(Ps, (0, 2, 1))), tf, Pf, None

    def rhs(t, p, As=As, Bs=Bs, Qs=Qs, tk=st.t, m=m):
        k = int(np.clip(np.searchsorted(tk, t, side="right") - 1, 0, len(tk) - 2))
        w = (t - tk[k]) / (tk[k + 1] - tk[k])
        A = (1 - w) * As[k] + w * As[k + 1]
        B = (1 - w) * Bs[k] + w * Bs[k + 1]
        Qt = (1 - w) * Qs[k] + w * Qs[k + 1]
        Pm = p.reshape(m, m)
        Pm = 0.5 * (Pm + Pm.T)
        dP = -(A.T @ Pm + Pm @ A - Pm @ B @ Rinv @ B.T @ Pm + Qt)
        return dP.ravel()

    sol = integrate_riccati(rhs, st, PT, rtol, riccati_atol(Qs, rtol))
    Ps = np.array([sol.sol(t) for t in st.t]).reshape(-1, m, m)
    steps = np.sort(sol.t)
    sub = (steps[:-1, None] + np.diff(steps)[:, None] * np.array([0.25, 0.5, 0.75])).ravel()
    tf = np.union1d(st.t, np.concatenate([steps, sub])) if fine else st.t.copy()
    Pf = np.array([sol.sol(t) for t in tf]).reshape(-1, m, m)
    return 0.5 * (Ps + np.transpose(Ps, (0, 2, 1))), tf, Pf, sol.riccati_method


def _stage_gains(plan, st, ind, Bs, Ps, tf, Pf, Rinv, sym, K, P):
    """The stage's gains ``R^-1 B^T P`` at its knots (into ``K`` and ``P``; a shared knot keeps the later stage's
    gain) and on its gain schedule: ``(times, gains)``; none along a symmetry."""
    mfull = 2 * plan.n
    Kst = np.zeros((len(st.t), len(plan.controlled), mfull))
    for i, k in enumerate(st.knots):
        Kst[i][:, ind] = Rinv @ Bs[i].T @ Ps[i]
        if i == 0 or not np.any(K[k]):
            P[k][np.ix_(ind, ind)] = Ps[i]
            K[k] = Kst[i]
    Kf = np.zeros((len(tf), len(plan.controlled), mfull))
    for i, t in enumerate(tf):
        Kf[i][:, ind] = Rinv @ _between(st.t, Bs, t).T @ (0.5 * (Pf[i] + Pf[i].T))
    for j in sym:  # no gain along a symmetry (what the round-off of the differences leaves there)
        Kst[:, :, j] = Kf[:, :, j] = 0.0
        K[st.knots, :, j] = 0.0
    return tf, Kf
