"""The numeric twin of a model: its constrained dynamics with point contacts, evaluated by Pinocchio
(``crba``, ``computeAllTerms``, frame Jacobians and classical accelerations) and LAPACK, for the programs
that integrate a plan rather than transcribe it (verify's re-simulation, track's plant and gains).

Units: SI throughout (m, rad, s, N, N m); positions and directions in the world frame unless a contact's
surface is fixed to a body (then in that body's axes, see :class:`NumericModel`).
"""

from __future__ import annotations

import numpy as np


class SimulationFailure(Exception):
    """The re-simulation cannot go on (singular contact constraints, blow-up, stiffness)."""


class NumericModel:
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
        from .transcription.surfaces import skew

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
        from .transcription.surfaces import skew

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


def nanmax(x, axis=None):
    """``max`` ignoring NaN (NaN when nothing is finite); 0 for an empty array."""
    import warnings

    x = np.asarray(x, float)
    if x.size == 0:
        return 0.0 if axis is None else np.zeros(x.shape[1 - axis] if x.ndim == 2 else 0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmax(x, axis=axis)


def nanmin(x, axis=None):
    return -nanmax(-np.asarray(x, float), axis=axis)


def joint_units(model) -> list[str]:
    """``mm`` for a prismatic joint, ``mrad`` otherwise (revolute), per coordinate of a Pinocchio model."""
    from .model import coordinate_kinds

    return ["mm" if k == "prismatic" else "mrad" for k in coordinate_kinds(model)]
