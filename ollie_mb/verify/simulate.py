"""Re-simulation of a written trajectory on the model's numeric twin (:class:`~ollie_mb.numeric.NumericModel`):
each phase re-simulated from its first knot with SciPy, the one-step errors, and the shadowing start of an
open-loop unstable phase (the method: :mod:`ollie_mb.verify`)."""

from __future__ import annotations

import numpy as np

from ..numeric import NumericModel, SimulationFailure

RTOL, ATOL = 1e-10, 1e-12
SAMPLES_PER_INTERVAL = 4  # dense-output samples per interval for the penetration check
MAX_EVALUATIONS = 200_000  # right-hand-side evaluations per interval before the re-simulation gives up


def controlled_acceleration(rule, t0, t1, a0, a1, v0=None, v1=None):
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


class PhaseSimulation:
    """Re-simulation of one phase: knot times ``t`` (K), controlled accelerations ``ac`` and
    velocities ``vc`` (K x nc, written)."""

    def __init__(self, dyn, t, ac, contacts, rule, points, vc=None, uc=None):
        self.dyn, self.t, self.ac, self.contacts, self.rule, self.points = dyn, np.asarray(t, float), ac, list(contacts), rule, points
        self.vc = vc
        self.uc = None if uc is None or np.asarray(uc).shape[1] == 0 else np.asarray(uc, float)  # K x forced: efforts
        self.n = dyn.nv
        self.evaluations = 0

    def _accel(self, i):
        t0, t1 = float(self.t[i]), float(self.t[i + 1])
        vc = (None, None) if self.vc is None else (self.vc[i], self.vc[i + 1])
        acc = controlled_acceleration(self.rule, t0, t1, self.ac[i], self.ac[i + 1], *vc)
        if self.uc is None:
            return acc
        u0, u1 = self.uc[i], self.uc[i + 1]  # the force-controlled joints' efforts: linear between the knots
        return lambda t: np.concatenate([acc(t), u0 + (u1 - u0) * ((t - t0) / (t1 - t0))])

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
        """Ends of each interval integrated from the written knot state (K-1 x 2n; NaN where that fails).

        All intervals at once: each interval's time is mapped onto ``[0, 1]`` and the phase's intervals
        are integrated as one stacked system (one DOP853 run, the dynamics of every interval evaluated
        together by :meth:`NumericModel.accelerations`).  The integrator's error norm is the RMS over all
        components, so both tolerances are divided by the square root of the number of intervals: the
        accepted error of the stack bounds every interval's own RMS error by the tolerances a single
        interval's integration uses (``RTOL``, ``ATOL``).  When the stacked run fails (blow-up,
        stiffness, singular contacts in some interval) the intervals are integrated one by one."""
        from scipy.integrate import solve_ivp

        K, dim = len(self.t), 2 * self.n
        out = np.full((K - 1, dim), np.nan)
        t = self.t
        idx = np.array([i for i in range(K - 1) if t[i + 1] > t[i]], dtype=int)
        for i in range(K - 1):
            if t[i + 1] <= t[i]:
                out[i] = Sw[i]
        if len(idx) == 0:
            return out
        t0, h = t[idx], t[idx + 1] - t[idx]
        accs = [self._accel(int(i)) for i in idx]
        n, dyn, contacts, m = self.n, self.dyn, self.contacts, len(idx)
        count = [0]

        def rhs(tau, x):
            count[0] += 1
            if count[0] > MAX_EVALUATIONS:
                raise SimulationFailure(f"more than {MAX_EVALUATIONS} evaluations (blow-up or stiffness)")
            X = x.reshape(m, dim)
            Ac = np.array([acc(tt) for acc, tt in zip(accs, t0 + tau * h)]).reshape(m, -1)
            A = dyn.accelerations(X[:, :n], X[:, n:], Ac, contacts)
            return (np.hstack([X[:, n:], A]) * h[:, None]).ravel()

        scale = 1.0 / np.sqrt(m)
        try:
            sol = solve_ivp(rhs, (0.0, 1.0), np.asarray(Sw[idx], float).ravel(), method="DOP853",
                            rtol=RTOL * scale, atol=ATOL * scale, first_step=1.0)
            ok = sol.success and np.all(np.isfinite(sol.y[:, -1]))
        except SimulationFailure:
            ok = False
        finally:
            self.evaluations += count[0] * m
        if ok:
            out[idx] = sol.y[:, -1].reshape(m, dim)
            return out
        for i in idx:  # one by one: a failing interval leaves NaN, the others their ends
            try:
                out[i] = self.interval(int(i), Sw[i])[0]
            except SimulationFailure:
                pass
        return out

    def jacobians(self, Sw, eps=1e-6):
        """One-step state-transition matrices ``A_i`` about the written knots: finite differences of
        one classical Runge-Kutta step per interval (the intervals are short against the motion's
        time scales, so these agree with the adaptive integrator's to ~1e-7; they only steer the
        shadowing search, whose result is judged on the adaptive re-simulation).  Every interval's
        step and its ``2n`` perturbed steps are taken together, their dynamics evaluated at once
        (:meth:`NumericModel.accelerations`)."""
        K, m, n = len(self.t), 2 * self.n, self.n
        A = np.zeros((K - 1, m, m))
        t = self.t
        idx = np.array([i for i in range(K - 1) if t[i + 1] > t[i]], dtype=int)
        A[[i for i in range(K - 1) if t[i + 1] <= t[i]]] = np.eye(m)
        if len(idx) == 0:
            return A
        M = len(idx)
        t0, h = t[idx], t[idx + 1] - t[idx]
        accs = [self._accel(int(i)) for i in idx]
        X = np.repeat(np.asarray(Sw[idx], float)[:, None, :], m + 1, axis=1)  # M x (1 + m) x m
        X[:, 1:, :] += eps * np.eye(m)[None]
        X = X.reshape(M * (m + 1), m)
        hh = np.repeat(h, m + 1)[:, None]

        def ac(frac):
            return np.repeat(np.array([acc(tt) for acc, tt in zip(accs, t0 + frac * h)]).reshape(M, -1), m + 1, axis=0)

        def f(x, a_c):
            return np.hstack([x[:, n:], self.dyn.accelerations(x[:, :n], x[:, n:], a_c, self.contacts)])

        a0, am, a1 = ac(0.0), ac(0.5), ac(1.0)
        k1 = f(X, a0)
        k2 = f(X + hh / 2 * k1, am)
        k3 = f(X + hh / 2 * k2, am)
        k4 = f(X + hh * k3, a1)
        self.evaluations += 4 * len(X)
        Y = (X + hh / 6 * (k1 + 2 * k2 + 2 * k3 + k4)).reshape(M, m + 1, m)
        A[idx] = np.swapaxes((Y[:, 1:, :] - Y[:, :1, :]) / eps, 1, 2)  # column j: the step from s + eps e_j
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
            return np.concatenate([dyn.heights(q, self.contacts) - heights, dyn.constraint_rows(q, self.contacts) @ v])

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


def resimulate(traj, problem, weights=None, shadow=True, only=None, one_step=True) -> dict:
    """Re-simulate every phase of ``traj`` against ``problem`` (a :class:`~ollie_mb.problem.HybridProblem`;
    a Schedule is converted) (see the module docstring).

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
    from ..problem import as_problem
    from ..transcription.surfaces import surfaces

    problem = as_problem(problem)
    model = problem.model
    m = model.pinocchio
    controlled, free = problem.controlled_split()
    points = {n: p.frame for n, p in problem.contacts.items()}
    forced_names = problem.force_controlled_joints
    dyn = NumericModel(m, points, controlled, surfaces(problem), forced=[model.joint_index(j) for j in forced_names])
    n, T = m.nv, len(traj.t)
    # the force-controlled joints' written efforts (their controls), T x len(forced)
    u_w = np.column_stack([np.asarray(traj.efforts[j], float) for j in forced_names]) if forced_names else np.zeros((T, 0))
    order = [list(model.joint_names).index(j) for j in traj.joints]
    q_w, v_w, a_w = np.zeros((T, n)), np.zeros((T, n)), np.zeros((T, n))
    q_w[:, order], v_w[:, order], a_w[:, order] = traj.q, traj.v, traj.a
    out = dict(q=q_w.copy(), v=v_w.copy(), q_written=q_w, v_written=v_w, a_written=a_w, u_written=u_w,
               forces={p: np.zeros(T) for p in points}, tau=np.zeros((T, n)), phases=[], points=list(points),
               controlled=controlled, free=free, dyn=dyn,
               tangential={p: np.zeros((T, dyn.surfaces[p].tangents.shape[1])) for p in points
                           if any(p in ph.friction for ph in problem.phases)})
    for ph in problem.phases:
        if only is not None and ph.name not in only:
            continue
        res = _phase(traj, problem, ph, out, weights if shadow else None, one_step)
        _record_forces(out, ph, res)
        out["phases"].append(res)
    return out


def _phase(traj, problem, ph, out: dict, weights, one_step: bool) -> dict:
    """One phase re-simulated from its first written knot (``plain``), its one-step ``defects`` and, with
    ``weights`` and the plain re-simulation outside the tolerances, the shadowing start (``accepted``: the
    re-simulation judged)."""
    dyn, controlled, n = out["dyn"], out["controlled"], out["dyn"].nv
    sl = traj.phase_slice(ph.name)
    ks = np.arange(sl.start, sl.stop)
    keys = phase_keys(dyn, ph)
    sim = PhaseSimulation(dyn, traj.t[ks], out["a_written"][np.ix_(ks, controlled)], keys, traj.rule, out["points"],
                          vc=out["v_written"][np.ix_(ks, controlled)], uc=out["u_written"][ks])
    Sw = np.hstack([out["q_written"], out["v_written"]])[ks]
    plain, z_plain = sim.run(Sw[0], samples=True)
    ends = sim.one_step(Sw) if one_step else np.full((len(ks) - 1, 2 * n), np.nan)
    defects = ends - Sw[1:]
    res = {"name": ph.name, "knots": ks, "plain": plain, "defects": defects, "samples": z_plain,
           "accepted": plain, "judged_by": "open-loop", "shadow": None, "failure": sim.failure}
    if weights is not None and len(ks) > 1 and np.all(np.isfinite(ends)):
        err_plain = float(np.max(np.abs((plain - Sw) * weights))) if sim.failure is None else np.inf
        if err_plain > 1.0:
            heights = np.array([float(problem.contacts[c].height) for c in ph.contacts])
            try:
                res["shadow"] = sh = shadowing(sim, Sw, ends, defects, weights, out["free"], heights)
            except (SimulationFailure, np.linalg.LinAlgError):
                sh = None
            if sh is not None and sh["error"] <= 1.0 and sh["correction"] <= 1.0:
                # the shadowing search's own re-simulation from that start (no second run)
                res["accepted"], res["samples"] = sh.pop("states"), sh.pop("samples")
                res["judged_by"] = "shadowed"
    res["keys"] = keys
    res["evaluations"] = sim.evaluations
    return res


def _record_forces(out: dict, ph, res: dict) -> None:
    """The accepted re-simulation's states, contact forces (N; tangential too where friction acts) and joint
    efforts at the phase's knots, into ``out``'s whole-trajectory arrays."""
    dyn, n, keys = out["dyn"], out["dyn"].nv, res.pop("keys")
    a_w, u_w, controlled = out["a_written"], out["u_written"], out["controlled"]
    S = res["accepted"]
    for i, k in enumerate(res["knots"]):
        out["q"][k], out["v"][k] = S[i, :n], S[i, n:]
        try:
            _, lam, tk = dyn.solve(out["q"][k], out["v"][k], np.concatenate([a_w[k, controlled], u_w[k]]), keys)
        except SimulationFailure:
            lam, tk = np.full(sum(dyn.rows(x) for x in keys), np.nan), np.full(n, np.nan)
        for p, block in dyn.blocks(lam, keys).items():
            out["forces"][p][k] = block[0]
            if p in out["tangential"]:
                out["tangential"][p][k] = tangential_of(dyn, ph, p, block)
        out["tau"][k] = tk


def phase_keys(dyn: NumericModel, ph) -> list[str]:
    """The contact keys (:class:`NumericModel`) of phase ``ph``'s active contacts, by their friction there."""
    return [dyn.key(c, ph.friction_of(c)) for c in ph.contacts]


def tangential_of(dyn: NumericModel, ph, point: str, block) -> np.ndarray:
    """The tangential force (N, along the surface's kept tangents) of ``point`` in phase ``ph`` from its
    multipliers ``block``: a sticking point's own, a sliding point's ``-mu f_n T^T d``, else zero."""
    s = dyn.surfaces[point]
    fr = ph.friction_of(point)
    if fr.law == "stick":
        return np.asarray(block[1:], float)
    if fr.law == "slide":
        return -s.mu * block[0] * (np.asarray(s.tangents).T @ s.slide_direction(fr.direction))
    return np.zeros(s.tangents.shape[1])


def shadowing(sim, Sw, ends, defects, weights, free, contact_heights, iterations=4) -> dict:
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


