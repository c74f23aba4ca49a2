"""Re-simulation of a written trajectory: numeric constrained dynamics (Pinocchio only), each phase
re-simulated from its first knot with SciPy, the one-step errors, and the shadowing start of an
open-loop unstable phase (the method: :mod:`ollie_mb.verify`)."""

from __future__ import annotations

import numpy as np

RTOL, ATOL = 1e-10, 1e-12
SAMPLES_PER_INTERVAL = 4  # dense-output samples per interval for the penetration check
MAX_EVALUATIONS = 200_000  # right-hand-side evaluations per interval before the re-simulation gives up


class SimulationFailure(Exception):
    """The re-simulation cannot go on (singular contact constraints, blow-up, stiffness)."""



# =============================================================================
# numeric dynamics (Pinocchio only)
# =============================================================================
class _Dynamics:
    """Numeric constrained dynamics of a model with point contacts on planes, frictionless or with friction.

    A contact enters the system by a *key*: the point's name (frictionless: held and pushed along its surface's
    normal ``n``), ``point|stick`` (held and pushed along ``n`` and the surface's tangents ``T``: the force's
    components are the multipliers) or ``point|slide|i`` (held along ``n``, pushed along ``n - mu d_i``, ``d_i``
    the i-th registered sliding direction: one multiplier, the normal force).  For each key, ``C`` (3 x r) the
    directions its rows hold the point's acceleration (velocity, at an impact) at zero, ``F`` (3 x r) those its
    multipliers push along; the KKT system is ``[M_ff, -(F^T J)_f^T; (C^T J)_f, 0]``.  Without surfaces every
    key is a point on horizontal ground: ``C = F = e_z``, the vertical Jacobian rows.  A surface fixed to a body
    (a contact between bodies) has ``C``, ``F`` in the body's axes, turned by its rotation ``R`` at each state,
    and the point's Jacobian and acceleration relative to the body's material point under it (``J_rel``,
    ``g_rel``: :func:`_relative`)."""

    def __init__(self, model, frames: dict[str, str], controlled: list[int], surfaces: dict | None = None,
                 forced: list[int] | None = None):
        import pinocchio as pin

        self.pin = pin
        self.m = model
        self.d = model.createData()
        self.nv = model.nv
        self.fid = {p: model.getFrameId(f) for p, f in frames.items()}
        self.surfaces = surfaces or {}
        self.bid = {p: model.getFrameId(s.body) for p, s in self.surfaces.items() if s.body}
        self._dirs: dict = {}  # key -> (point, C, F)
        self._slides: list = []  # registered sliding directions (world, unit, on the surface)
        self.c = list(controlled)
        self.f = [i for i in range(model.nv) if i not in self.c]
        # force-controlled joints (among the free ones): a control vector longer than the controlled joints
        # carries their efforts (N, N m) after the accelerations
        self.forced = list(forced or [])
        self._uf = np.array([self.f.index(j) for j in self.forced], int)
        self.zero = np.zeros(model.nv)
        # index arrays for the KKT assembly, computed once (numpy's per-call overhead, not
        # Pinocchio's microseconds, is the cost of one right-hand side for small models)
        self._fa = np.asarray(self.f, int)
        self._ca = np.asarray(self.c, int)
        self._lower = np.tril_indices(model.nv, -1)
        self._layouts: dict = {}
        from scipy.linalg import lapack

        self._dgesv = lapack.dgesv

    def _gesv(self, K, rhs):
        """``(x, info)`` of ``K x = rhs`` by LAPACK's dgesv (info != 0: singular); numpy's
        ``linalg.solve`` costs several times more in call overhead on these small systems."""
        _, _, x, info = self._dgesv(K, rhs)
        return x, info

    def _symmetric(self, M):
        """The full mass matrix (or a stack of them, ... x nv x nv) from Pinocchio's upper triangle (a copy)."""
        M = np.array(M)
        i, j = self._lower
        M[..., i, j] = M[..., j, i]
        return M

    def mass(self, q):
        return self._symmetric(self.pin.crba(self.m, self.d, q))

    # --- contact keys -------------------------------------------------------
    def key(self, point: str, friction=None) -> str:
        """The key of ``point`` under ``friction`` (a :class:`~ollie_mb.problem.Friction`; None: frictionless)."""
        if friction is None or friction.law == "frictionless":
            return point
        if friction.law == "stick":
            return f"{point}|stick"
        d = self.surfaces[point].slide_direction(friction.direction)
        for i, e in enumerate(self._slides):
            if np.allclose(e, d, atol=1e-15, rtol=0):
                return f"{point}|slide|{i}"
        self._slides.append(d)
        return f"{point}|slide|{len(self._slides) - 1}"

    def point_of(self, key: str) -> str:
        return key.split("|", 1)[0]

    def normal(self, point: str) -> np.ndarray:
        s = self.surfaces.get(point)
        return np.array([0.0, 0.0, 1.0]) if s is None else np.asarray(s.normal, float)

    def dirs(self, key: str):
        """``(point, C, F)`` of a contact key (see the class docstring)."""
        got = self._dirs.get(key)
        if got is None:
            parts = key.split("|")
            p = parts[0]
            n = self.normal(p)[:, None]
            if len(parts) == 1:
                C = F = n
            elif parts[1] == "stick":
                C = F = np.hstack([n, np.asarray(self.surfaces[p].tangents, float)])
            else:
                d = self._slides[int(parts[2])][:, None]
                C, F = n, n - self.surfaces[p].mu * d
            got = self._dirs[key] = (p, C, F)
        return got

    def rows(self, key: str) -> int:
        return self.dirs(key)[1].shape[1]

    def normal_of(self, lam, keys, point: str) -> float:
        """The normal force (the first multiplier of ``point``'s block) in ``lam`` of ``keys``."""
        i = 0
        for k in keys:
            if self.point_of(k) == point:
                return float(lam[i])
            i += self.rows(k)
        raise KeyError(point)

    def blocks(self, lam, keys) -> dict:
        """``{point: its multipliers}`` of ``lam`` (the system of ``keys``)."""
        out, i = {}, 0
        for k in keys:
            r = self.rows(k)
            out[self.point_of(k)] = np.asarray(lam[i:i + r], float)
            i += r
        return out

    def offset(self, point: str) -> np.ndarray:
        """From the point's frame to where it touches (world, m): ``-radius n`` for a rolling disc, else zero."""
        s = self.surfaces.get(point)
        return np.zeros(3) if s is None or not s.radius else -s.radius * np.asarray(s.normal, float)

    def _touching(self, point: str, J6, g6=None):
        """The touching point's linear Jacobian (and classical acceleration at zero joint acceleration) from its
        frame's 6 x nv Jacobian (and 6-vector): the frame's for a point, ``J_lin - [rho]x J_ang`` for a rolling disc."""
        from ..transcription.surfaces import skew

        rho = self.offset(point)
        if not rho.any():
            return (J6[:3], None if g6 is None else g6[:3])
        S = skew(rho)
        return (J6[:3] - S @ J6[3:], None if g6 is None else g6[:3] - S @ g6[3:])

    def _relative(self, point: str, v=None):
        """``(J, g, R)`` of a point whose surface is fixed to a body, from the current data (placements and, with
        ``v``, the frames' classical accelerations at zero joint acceleration): the Jacobian of its velocity
        relative to the body's material point under it, ``J_p - J_B + [r]x J_B,ang`` (``r = p - p_B``), that
        velocity's derivative at zero joint acceleration in the world, ``g_p - g_B + [r]x g_B,ang - 2 w x (v_p -
        v_B) + w x (w x r)`` (``R`` times the second derivative of the point's position in the body's axes), and
        the body's rotation ``R``."""
        from ..transcription.surfaces import skew

        pin, m, d, nv = self.pin, self.m, self.d, self.nv
        fid, bid, frame = self.fid[point], self.bid[point], pin.LOCAL_WORLD_ALIGNED
        JA = np.reshape(pin.getFrameJacobian(m, d, fid, frame), (6, nv))
        JB = np.reshape(pin.getFrameJacobian(m, d, bid, frame), (6, nv))
        r = d.oMf[fid].translation - d.oMf[bid].translation
        J = JA[:3] - JB[:3] + skew(r) @ JB[3:]
        R = np.array(d.oMf[bid].rotation)
        if v is None:
            return J, None, R
        gA = np.asarray(pin.getFrameClassicalAcceleration(m, d, fid, frame).linear)
        aB = pin.getFrameClassicalAcceleration(m, d, bid, frame)
        w = JB[3:] @ v
        dv = (JA[:3] - JB[:3]) @ v
        g = gA - np.asarray(aB.linear) + skew(r) @ np.asarray(aB.angular) - 2 * np.cross(w, dv) + np.cross(w, np.cross(w, r))
        return J, g, R

    def _linear(self, q, keys, update=True, rotations=False):
        """The touching points' linear Jacobians (len x 3 x nv; relative to a surface's body), with
        ``rotations`` also each surface's rotation (None for a world surface)."""
        pin = self.pin
        if update:
            pin.computeJointJacobians(self.m, self.d, q)
            pin.updateFramePlacements(self.m, self.d)
        out = []
        for k in keys:
            p = self.point_of(k)
            if p in self.bid:
                J, _, R = self._relative(p)
            else:
                J6 = np.reshape(pin.getFrameJacobian(self.m, self.d, self.fid[p], pin.LOCAL_WORLD_ALIGNED), (6, self.nv))
                J, R = self._touching(p, J6)[0], None
            out.append((J, R) if rotations else J)
        return out

    @staticmethod
    def _turn(R, X):
        """``R X``: a surface's directions in the world (``X`` itself for a world surface, ``R`` None)."""
        return X if R is None else R @ X

    def constraint_rows(self, q, keys):
        """``C^T J`` of every key, stacked (sum of r x nv)."""
        if not keys:
            return np.zeros((0, self.nv))
        return np.vstack([self._turn(R, self.dirs(k)[1]).T @ J for k, (J, R) in zip(keys, self._linear(q, keys, rotations=True))])

    def force_rows(self, q, keys):
        """``F^T J`` of every key, stacked (sum of r x nv): the generalized force per multiplier."""
        if not keys:
            return np.zeros((0, self.nv))
        return np.vstack([self._turn(R, self.dirs(k)[2]).T @ J for k, (J, R) in zip(keys, self._linear(q, keys, rotations=True))])

    def jz(self, q, points):
        """Normal rows ``n^T J`` of the points' Jacobians (LOCAL_WORLD_ALIGNED; the vertical rows on horizontal
        ground), len(points) x nv (also for nv = 1, where Pinocchio returns the 6 x 1 Jacobian as a vector)."""
        if not points:
            return np.zeros((0, self.nv))
        return np.array([self._turn(R, self.normal(self.point_of(p))) @ J
                         for p, (J, R) in zip(points, self._linear(q, points, rotations=True))])

    def slide_velocity(self, q, v, point: str, direction) -> float:
        """The point's velocity (m/s) along a sliding ``direction`` of its surface (in the surface's axes)."""
        J, R = self._linear(q, [point], rotations=True)[0]
        return float(self._turn(R, np.asarray(direction, float)) @ (J @ np.asarray(v, float)))

    def along(self, q, point: str) -> float:
        """The point's coordinate (m) along its surface's first tangent, from the surface frame's origin."""
        self.pin.framesForwardKinematics(self.m, self.d, q)
        s = self.surfaces[point]
        t = self.d.oMf[self.fid[point]].translation
        if point in self.bid:
            B = self.d.oMf[self.bid[point]]
            return float(s.first @ (B.rotation.T @ (t - B.translation)))
        return float(s.first @ t)

    def heights(self, q, points):
        """``n . p`` of each point (its height, for horizontal ground) in m; on a body's surface ``n0 . R^T (p -
        p_B)`` (in the body's axes)."""
        pin = self.pin
        pin.framesForwardKinematics(self.m, self.d, q)
        out = []
        for p in points:
            p = self.point_of(p)
            t = self.d.oMf[self.fid[p]].translation
            n = self.normal(p)
            if p in self.bid:
                B = self.d.oMf[self.bid[p]]
                out.append(float(n @ (B.rotation.T @ (t - B.translation))))
                continue
            out.append(t[2] if p not in self.surfaces or self.surfaces[p].vertical
                       else float(n @ t) - self.surfaces[p].radius)
        return np.array(out)

    def _layout(self, contacts):
        """Index arrays and a KKT buffer for one set of active contacts (computed once per set)."""
        key = tuple(contacts)
        lay = self._layouts.get(key)
        if lay is None:
            nv, f, c = self.nv, self._fa, self._ca
            up = lambda i, j: min(i, j) * nv + max(i, j)  # flat index into Pinocchio's upper triangle
            r = sum(self.rows(k) for k in key)
            plain = all(len(k.split("|")) == 1 and (k not in self.surfaces or self.surfaces[k].vertical) for k in key)
            lay = {"fids": [self.fid[self.point_of(p)] for p in contacts], "plain": plain, "r": r,
                   "pts": [self.point_of(p) for p in contacts],
                   "C": [self.dirs(k)[1] for k in key], "F": [self.dirs(k)[2] for k in key],
                   "ff": np.array([[up(i, j) for j in f] for i in f], dtype=int).reshape(len(f), len(f)),
                   "fc": np.array([[up(i, j) for j in c] for i in f], dtype=int).reshape(len(f), len(c)),
                   "all": np.array([[up(i, j) for j in range(nv)] for i in range(nv)], dtype=int),
                   "K": np.zeros((len(f) + r, len(f) + r))}
            self._layouts[key] = lay
        return lay

    def solve(self, q, v, a_c, contacts):
        """``(a, lambda, tau)``: full accelerations, contact forces (N), joint efforts.

        One ``pin.computeAllTerms`` (mass matrix, nonlinear effects, joint Jacobians and
        the joints' accelerations at zero joint acceleration), then the contact frames'
        vertical Jacobian rows and classical accelerations ``gamma``; the KKT system of the
        free joints' rows and the contacts' rows solved by LAPACK (index arrays and the
        system's buffer are prepared once per set of contacts: NumPy's per-call overhead, not
        Pinocchio's microseconds, is the cost of one right-hand side for small models).
        """
        pin, m, d = self.pin, self.m, self.d
        q = np.asarray(q, float)
        v = np.asarray(v, float)
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise SimulationFailure("the state is not finite")
        lay = self._layout(contacts)
        pin.computeAllTerms(m, d, q, v)
        Mu, b = d.M, d.nle
        f, c = self._fa, self._ca
        nf, nc = len(f), lay["r"]
        a_c = np.asarray(a_c, float)
        u = a_c[len(c):]
        a_c = a_c[:len(c)]
        K = lay["K"]  # dgesv copies it (overwrite_a is off)
        K[:nf, :nf] = Mu.take(lay["ff"])
        rhs = np.empty(nf + nc)
        rhs[:nf] = -(Mu.take(lay["fc"]) @ a_c + b[f])
        if len(u):
            rhs[self._uf] += u
        if nc and lay["plain"]:
            pin.updateFramePlacements(m, d)
            frame = pin.LOCAL_WORLD_ALIGNED
            J = np.array([pin.getFrameJacobian(m, d, fid, frame)[2] for fid in lay["fids"]]).reshape(nc, self.nv)  # (nv = 1: a vector)
            gamma = np.array([pin.getFrameClassicalAcceleration(m, d, fid, frame).linear[2] for fid in lay["fids"]])
            Jf = J[:, f]
            K[:nf, nf:] = -Jf.T
            K[nf:, :nf] = Jf
            rhs[nf:] = -(J[:, c] @ a_c + gamma)
        elif nc:  # tilted surfaces, friction: C^T J holds, F^T J pushes (see the class docstring)
            pin.updateFramePlacements(m, d)
            frame = pin.LOCAL_WORLD_ALIGNED
            Jl, gam = [], []
            Cs, Fs = [], []
            for p, fid, C, F in zip(lay["pts"], lay["fids"], lay["C"], lay["F"]):
                if p in self.bid:
                    Jp, gp, R = self._relative(p, v)
                    C, F = R @ C, R @ F
                else:
                    acc = pin.getFrameClassicalAcceleration(m, d, fid, frame)
                    Jp, gp = self._touching(p, np.reshape(pin.getFrameJacobian(m, d, fid, frame), (6, self.nv)),
                                            np.concatenate([np.asarray(acc.linear), np.asarray(acc.angular)]))
                Jl.append(Jp)
                gam.append(gp)
                Cs.append(C)
                Fs.append(F)
            Jc = np.vstack([C.T @ Jk for C, Jk in zip(Cs, Jl)])
            J = np.vstack([F.T @ Jk for F, Jk in zip(Fs, Jl)])
            gamma = np.concatenate([C.T @ g for C, g in zip(Cs, gam)])
            K[:nf, nf:] = -J[:, f].T
            K[nf:, :nf] = Jc[:, f]
            rhs[nf:] = -(Jc[:, c] @ a_c + gamma)
        else:
            J = np.zeros((0, self.nv))
        sol, info = self._gesv(K, rhs)
        if info != 0:
            raise SimulationFailure(f"the constrained dynamics are singular (contacts {', '.join(contacts)})")
        a = np.empty(self.nv)
        a[f], a[c] = sol[:nf], a_c
        lam = sol[nf:]
        tau = Mu.take(lay["all"]) @ a + b - J.T @ lam
        return a, lam, tau

    def accelerations(self, Q, V, Ac, contacts):
        """Full accelerations (N x nv) of ``N`` states at once: positions ``Q`` and velocities ``V``
        (N x nv, SI), the controlled joints' accelerations ``Ac`` (N x len(controlled)), the active
        ``contacts`` held (vertical rows).  The same KKT system as :meth:`solve`, assembled and solved
        for all states in a few NumPy calls (Pinocchio once per state), for the one-step pass."""
        pin, m, d = self.pin, self.m, self.d
        Q, V, Ac = np.asarray(Q, float), np.asarray(V, float), np.asarray(Ac, float)
        if not (np.isfinite(Q).all() and np.isfinite(V).all()):
            raise SimulationFailure("the state is not finite")
        lay = self._layout(contacts)
        N, nv, nc = len(Q), self.nv, lay["r"]
        f, c = self._fa, self._ca
        Ac = Ac.reshape(N, -1)
        U, Ac = Ac[:, len(c):], Ac[:, :len(c)]
        nf = len(f)
        M = np.empty((N, nv, nv))
        b = np.empty((N, nv))
        J = np.zeros((N, nc, nv))  # the rows that push (F^T J)
        Jc = J if lay["plain"] else np.zeros((N, nc, nv))  # the rows that hold (C^T J)
        gamma = np.zeros((N, nc))
        fids = lay["fids"]
        frame = pin.LOCAL_WORLD_ALIGNED
        for k in range(N):
            pin.computeAllTerms(m, d, Q[k], V[k])
            M[k] = d.M
            b[k] = d.nle
            if nc:
                pin.updateFramePlacements(m, d)
                if lay["plain"]:
                    for i, fid in enumerate(fids):
                        J[k, i] = pin.getFrameJacobian(m, d, fid, frame)[2]
                        gamma[k, i] = pin.getFrameClassicalAcceleration(m, d, fid, frame).linear[2]
                else:
                    i = 0
                    for p, fid, C, F in zip(lay["pts"], fids, lay["C"], lay["F"]):
                        if p in self.bid:
                            Jl, gl, R = self._relative(p, V[k])
                            C, F = R @ C, R @ F
                        else:
                            acc = pin.getFrameClassicalAcceleration(m, d, fid, frame)
                            Jl, gl = self._touching(p, np.reshape(pin.getFrameJacobian(m, d, fid, frame), (6, nv)),
                                                    np.concatenate([np.asarray(acc.linear), np.asarray(acc.angular)]))
                        r = C.shape[1]
                        J[k, i:i + r], Jc[k, i:i + r] = F.T @ Jl, C.T @ Jl
                        gamma[k, i:i + r] = C.T @ gl
                        i += r
        M = self._symmetric(M)  # Pinocchio fills the upper triangle
        K = np.zeros((N, nf + nc, nf + nc))
        K[:, :nf, :nf] = M[:, f][:, :, f]
        K[:, :nf, nf:] = -np.swapaxes(J[:, :, f], 1, 2)
        K[:, nf:, :nf] = Jc[:, :, f]
        rhs = np.concatenate([-np.einsum("kij,kj->ki", M[:, f][:, :, c], Ac) - b[:, f],
                              -np.einsum("kij,kj->ki", Jc[:, :, c], Ac) - gamma], axis=1)
        if U.shape[1]:
            rhs[:, self._uf] += U
        try:
            sol = np.linalg.solve(K, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            raise SimulationFailure(f"the constrained dynamics are singular (contacts {', '.join(contacts)})") from None
        A = np.empty((N, nv))
        A[:, f], A[:, c] = sol[:, :nf], Ac
        return A

    def newton(self, q, v_minus, strike, stay, e, held=None):
        """``(v+, impulses)`` by Newton's law: the ``held`` motion-controlled joints (default: all) keep
        their velocity; every other row of the momentum balance holds with no actuator impulse.  ``strike``
        and ``stay`` are contact keys (their laws in the phase after): the striking point's normal velocity
        after is ``-e`` times the one before, every other row of the keys (the stays' normals, a sticking
        point's tangents) is at rest after; the impulses push along the keys' ``F`` (one per row)."""
        pts = [strike] + list(stay)
        Jc, J = self.constraint_rows(q, pts), self.force_rows(q, pts)
        M = self.mass(q)
        c = list(self.c) if held is None else list(held)
        f = [i for i in range(self.nv) if i not in c]
        nf, ni = len(f), Jc.shape[0]
        K = np.zeros((nf + ni, nf + ni))
        K[:nf, :nf] = M[np.ix_(f, f)]
        K[:nf, nf:] = -J[:, f].T
        K[nf:, :nf] = Jc[:, f]
        target = np.zeros(ni)
        target[0] = -e * (Jc[0] @ v_minus)
        rhs = np.concatenate([np.zeros(nf), target - Jc @ v_minus])
        sol = np.linalg.solve(K, rhs)
        vp = np.array(v_minus, float).copy()
        vp[f] += sol[:nf]
        return vp, sol[nf:]

    def impulses_for(self, q, v_minus, v_plus, pts):
        """Least-squares impulses of the contact keys ``pts`` (along their ``F``: vertical on horizontal
        frictionless ground) for a given jump on the free rows; ``(P, residual norm)``."""
        J = self.force_rows(q, pts)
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
    from ..model import coordinate_kinds

    return ["mm" if k == "prismatic" else "mrad" for k in coordinate_kinds(model)]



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

    def __init__(self, dyn, t, ac, contacts, rule, points, vc=None, uc=None):
        self.dyn, self.t, self.ac, self.contacts, self.rule, self.points = dyn, np.asarray(t, float), ac, list(contacts), rule, points
        self.vc = vc
        self.uc = None if uc is None or np.asarray(uc).shape[1] == 0 else np.asarray(uc, float)  # K x forced: efforts
        self.n = dyn.nv
        self.evaluations = 0

    def _accel(self, i):
        t0, t1 = float(self.t[i]), float(self.t[i + 1])
        vc = (None, None) if self.vc is None else (self.vc[i], self.vc[i + 1])
        acc = _accel_fn(self.rule, t0, t1, self.ac[i], self.ac[i + 1], *vc)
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
        together by :meth:`_Dynamics.accelerations`).  The integrator's error norm is the RMS over all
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
        (:meth:`_Dynamics.accelerations`)."""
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

    problem = as_problem(problem)
    model = problem.model
    m = model.pinocchio
    names = list(model.joint_names)
    controlled, free = problem.controlled_split()
    points = {n: p.frame for n, p in problem.contacts.items()}
    heights = {n: float(p.height) for n, p in problem.contacts.items()}
    from ..transcription.surfaces import surfaces

    forced_names = problem.force_controlled_joints
    dyn = _Dynamics(m, points, controlled, surfaces(problem), forced=[model.joint_index(j) for j in forced_names])
    n = m.nv
    T = len(traj.t)
    # the force-controlled joints' written efforts (their controls), T x len(forced)
    u_w = np.column_stack([np.asarray(traj.efforts[j], float) for j in forced_names]) if forced_names else np.zeros((T, 0))
    order = [names.index(j) for j in traj.joints]
    q_w = np.zeros((T, n))
    v_w = np.zeros((T, n))
    a_w = np.zeros((T, n))
    q_w[:, order], v_w[:, order], a_w[:, order] = traj.q, traj.v, traj.a
    Sw_all = np.hstack([q_w, v_w])
    Q, V = q_w.copy(), v_w.copy()
    forces = {p: np.zeros(T) for p in points}
    tangential = {p: np.zeros((T, dyn.surfaces[p].tangents.shape[1])) for p in points
                  if any(p in ph.friction for ph in problem.phases)}
    tau = np.zeros((T, n))
    pnames = list(points)
    phases = []
    for ph in problem.phases:
        if only is not None and ph.name not in only:
            continue
        sl = traj.phase_slice(ph.name)
        ks = np.arange(sl.start, sl.stop)
        keys = phase_keys(dyn, ph)
        sim = _PhaseSim(dyn, traj.t[ks], a_w[np.ix_(ks, controlled)], keys, traj.rule, pnames,
                        vc=v_w[np.ix_(ks, controlled)], uc=u_w[ks])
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
                _, lam, tk = dyn.solve(Q[k], V[k], np.concatenate([a_w[k, controlled], u_w[k]]), keys)
            except SimulationFailure:
                lam, tk = np.full(sum(dyn.rows(x) for x in keys), np.nan), np.full(n, np.nan)
            for p, block in dyn.blocks(lam, keys).items():
                forces[p][k] = block[0]
                if p in tangential:
                    tangential[p][k] = tangential_of(dyn, ph, p, block)
            tau[k] = tk
        res["evaluations"] = sim.evaluations
        phases.append(res)
    return dict(q=Q, v=V, q_written=q_w, v_written=v_w, a_written=a_w, u_written=u_w, forces=forces, tau=tau, phases=phases,
                points=pnames, controlled=controlled, free=free, dyn=dyn, tangential=tangential)


def phase_keys(dyn: _Dynamics, ph) -> list[str]:
    """The contact keys (:class:`_Dynamics`) of phase ``ph``'s active contacts, by their friction there."""
    return [dyn.key(c, ph.friction_of(c)) for c in ph.contacts]


def tangential_of(dyn: _Dynamics, ph, point: str, block) -> np.ndarray:
    """The tangential force (N, along the surface's kept tangents) of ``point`` in phase ``ph`` from its
    multipliers ``block``: a sticking point's own, a sliding point's ``-mu f_n T^T d``, else zero."""
    s = dyn.surfaces[point]
    fr = ph.friction_of(point)
    if fr.law == "stick":
        return np.asarray(block[1:], float)
    if fr.law == "slide":
        return -s.mu * block[0] * (np.asarray(s.tangents).T @ s.slide_direction(fr.direction))
    return np.zeros(s.tangents.shape[1])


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


