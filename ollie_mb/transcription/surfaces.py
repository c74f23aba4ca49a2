"""Where a contact touches, and which forces it can take: its surface's normal and tangents, and the force
at the point in the world frame.

A contact's surface is the plane ``n . p = height`` (world frame, ``n`` the unit normal out of the surface;
:class:`~ollie_mb.problem.Contact`).  Along the normal the point is held by the contact rows
(:mod:`.contacts`) and pushed by a normal force ``f_n >= 0``.  Along the surface it moves along the tangents
``t_i``: an orthonormal basis of the plane, of which only those along which the model's joints can move the
point are kept (a planar model in the x-z plane on a slope keeps one; a 3-D one two), since a force along a
direction no joint moves would be an unknown no row determines.  With friction (the phase's
:class:`~ollie_mb.problem.Friction`) the force at the point (N, world frame, divided by the total weight
``W`` as the force variables are) is

    stick:         f = f_n n + T f_t         (f_t: one variable per tangent, inside the cone |f_t| <= mu f_n)
    slide:         f = f_n (n - mu d)        (d: the declared sliding direction, projected onto the surface)
    frictionless:  f = f_n n

For the horizontal ground (``n = +z``) without friction every row is the one it has always been (the z row
of the point's Jacobian), so a schedule that declares no surface and no friction gives the same NLP.

A surface fixed to a body (a contact between two bodies: a foot on a platform; the contact's ``surface_frame``
``B``, with rotation ``R`` and origin ``p_B``) is the plane ``n0 . r_B = height`` in ``B``'s axes, ``r_B =
R^T (p - p_B)`` the point's position relative to ``B``.  The rows then read ``r_B`` and its derivatives:
the normal and tangents in the world are ``R n0`` and ``R T0``; the point's velocity relative to the
plane (world components) is ``R dr_B/dt = J_rel v`` with ``J_rel = J_p - J_B + [r]x J_B,ang`` (``r = p -
p_B``; the velocity of the point less that of ``B``'s material point under it), and its acceleration
``R d2r_B/dt2 = J_rel a + g_rel``, ``g_rel = g_p - g_B + [r]x g_B,ang - 2 w x (v_p - v_B) + w x (w x r)``
(``g``: the frames' classical accelerations at zero joint acceleration, ``w`` ``B``'s angular velocity).
The force ``f`` on the point is ``-f`` on ``B`` at the same place: its generalized force ``J_rel^T f``
holds both.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

TANGENT_TOL = 1e-9  # m per unit joint velocity: a tangent the joints move the point along less than this is dropped


@dataclass(frozen=True)
class Surface:
    """A contact's plane: ``normal`` (3,), ``height`` (m), ``tangents`` (3 x m: the kept tangents, columns),
    ``vertical`` (the normal is +z), ``mu`` (None without friction) and the cone's ``facets`` (3-D)."""

    normal: np.ndarray
    height: float
    tangents: np.ndarray
    vertical: bool
    mu: float | None
    facets: int
    radius: float = 0.0
    body: str | None = None  # the frame the plane is fixed to (normal, tangents, height in its axes); None: the world
    along: tuple | None = None  # (lo, hi): where on the plane the point may touch, m along ``first`` (the contact's)
    first: np.ndarray | None = None  # the first tangent of the plane (before the model's joints pruned the tangents)

    @property
    def offset(self) -> np.ndarray:
        """From the contact's frame to the touching point (world, m): ``-radius n`` (zero for a point)."""
        return -self.radius * self.normal

    def along_normal(self, vec3):
        """``n . vec3`` of a 3-vector expression (its z entry for the horizontal ground: the same graph as
        before surfaces existed)."""
        if self.vertical:
            return vec3[2]
        return sum(float(self.normal[i]) * vec3[i] for i in range(3) if self.normal[i] != 0.0)

    def along_tangents(self, vec3) -> ca.SX:
        """``T^T vec3``: the components of a 3-vector expression along the kept tangents."""
        return ca.vertcat(*[sum(float(t[i]) * vec3[i] for i in range(3) if t[i] != 0.0) for t in self.tangents.T])

    def slide_direction(self, direction) -> np.ndarray:
        """A declared sliding direction (world) projected onto the surface, unit length."""
        d = np.asarray(direction, float)
        d = d - (d @ self.normal) * self.normal
        return d / np.linalg.norm(d)


def surfaces(problem) -> dict[str, Surface]:
    """The :class:`Surface` of every contact of ``problem`` (tangents kept by the model's Jacobians)."""
    out = {}
    model = problem.model
    for name, c in problem.contacts.items():
        n = np.asarray(c.normal, float)
        T = _tangent_basis(n)
        if c.mu is not None:  # only a contact that can take friction needs its tangents
            T = T[:, _moving(model, c.frame, T, -float(c.radius) * n, c.surface_frame)]
        out[name] = Surface(n, float(c.height), T, c.vertical, c.mu, c.facets, float(c.radius), c.surface_frame,
                            c.along, _tangent_basis(n)[:, 0])
    return out


def _tangent_basis(n: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the plane normal to ``n`` (3 x 2): the first from world x (or y if x is along
    ``n``), the second ``n x t1``."""
    for e in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        t = e - (e @ n) * n
        if np.linalg.norm(t) > 1e-6:
            t1 = t / np.linalg.norm(t)
            t2 = np.cross(n, t1)
            return np.stack([t1, t2 / np.linalg.norm(t2)], axis=1)
    raise ValueError(f"no tangent basis for the normal {n}")


def _moving(model, frame: str, T: np.ndarray, offset=np.zeros(3), body: str | None = None) -> list[int]:
    """Columns of ``T`` along which the joints move the point ``offset`` (world) from the origin of ``frame``
    (a rolling disc's material point at the contact), relative to ``body``'s plane when the surface is fixed to
    a body (``T`` then in its axes), at three random configurations."""
    import pinocchio as pin

    m = model.pinocchio
    d = m.createData()
    fid = m.getFrameId(frame)
    bid = None if body is None else m.getFrameId(body)
    rng = np.random.default_rng(0)
    keep = set()
    for _ in range(3):
        q = pin.integrate(m, pin.neutral(m), rng.uniform(-1.0, 1.0, m.nv))
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        J6 = np.reshape(pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED), (6, m.nv))
        J = J6[:3] - skew(offset) @ J6[3:]
        Tw = T
        if bid is not None:
            JB = np.reshape(pin.getFrameJacobian(m, d, bid, pin.LOCAL_WORLD_ALIGNED), (6, m.nv))
            r = d.oMf[fid].translation - d.oMf[bid].translation
            J = J - JB[:3] + skew(r) @ JB[3:]
            Tw = d.oMf[bid].rotation @ T
        keep |= {i for i in range(T.shape[1]) if np.linalg.norm(Tw[:, i] @ J) > TANGENT_TOL}
    return sorted(keep)


def skew(r) -> np.ndarray:
    """The matrix of ``r x`` (3 x 3)."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def point_jacobian(s: Surface, J6):
    """The touching point's linear Jacobian (3 x nv) from its frame's ``J6`` (LOCAL_WORLD_ALIGNED, linear rows
    first): the frame's for a point; for a rolling disc (a contact with a radius), ``J_lin - [rho]x J_ang``
    (``rho = -radius n``: the velocity of the disc's material point at the contact, ``v_c + omega x rho``,
    zero when it rolls)."""
    if s.radius == 0:
        return J6[:3, :]
    return J6[:3, :] - ca.DM(skew(s.offset)) @ J6[3:, :]


def point_drift(s: Surface, d6):
    """The touching point's acceleration at zero joint acceleration (3): ``a_c + alpha x rho`` at zero ``a``
    (``rho`` is constant in the world while the disc rolls on a plane, so its derivative adds nothing)."""
    if s.radius == 0:
        return d6[:3]
    return d6[:3] - ca.DM(skew(s.offset)) @ d6[3:]


def force_world(s: Surface, friction, f_n, f_t=None, R=None):
    """The force at the point (world 3-vector, in the force variables' units) of normal force ``f_n``, with
    ``friction`` (a :class:`~ollie_mb.problem.Friction`) and, for ``stick``, the tangential forces ``f_t``;
    ``R``: the rotation of the surface's body (its directions are in its axes), None for a world surface."""
    rot = (lambda x: x) if R is None else (lambda x: R @ x)
    n = rot(ca.DM(s.normal))
    if friction.law == "stick" and f_t is not None and s.tangents.shape[1]:  # (no tangent the point moves along: none)
        return n * f_n + rot(ca.DM(s.tangents)) @ f_t
    if friction.law == "slide":
        return (n - s.mu * rot(ca.DM(s.slide_direction(friction.direction)))) * f_n
    return n * f_n


def local_position(s: Surface, sym, frame: str, q):
    """The point's position in its surface's axes: ``R^T (p - p_B)`` from the origin of the surface's body
    (``s.body``, rotation ``R``), or ``p`` in the world for a world surface (CasADi expressions)."""
    p = sym.position(frame)(q)
    if not s.body:
        return p
    return sym.rotation(s.body)(q).T @ (p - sym.position(s.body)(q))


def relative_kinematics(s: Surface, sym, frame: str, q, v=None):
    """For a surface fixed to a body (``s.body``): ``(J_rel, g_rel)``, the Jacobian (3 x nv) of the point's
    velocity relative to the body's material point under it and, with ``v``, that velocity's derivative at zero
    joint acceleration (the module docstring; None without ``v``), as CasADi expressions."""
    JA, JB = sym.jacobian(frame)(q), sym.jacobian(s.body)(q)
    r = sym.position(frame)(q) - sym.position(s.body)(q)
    J = JA[:3, :] - JB[:3, :] + ca.skew(r) @ JB[3:, :]
    if v is None:
        return J, None
    gA, gB = sym.drift(frame)(q, v), sym.drift(s.body)(q, v)
    w = JB[3:, :] @ v
    dv = (JA[:3, :] - JB[:3, :]) @ v
    g = gA[:3] - gB[:3] + ca.skew(r) @ gB[3:] - 2 * ca.cross(w, dv) + ca.cross(w, ca.cross(w, r))
    return J, g


def cone_rows(s: Surface, f_n, f_t) -> tuple[ca.SX, int]:
    """Rows ``<= 0`` keeping ``f_t`` inside the friction cone of normal force ``f_n``: in the plane (one
    tangent) ``+-f_t - mu f_n``; in 3-D the inscribed pyramid of ``facets`` faces,
    ``u_j . f_t - mu cos(pi / facets) f_n`` (``u_j`` at angles ``2 pi j / facets``).  Returns (rows, count)."""
    m = s.tangents.shape[1]
    if m == 0:
        return ca.SX(0, 1), 0
    if m == 1:
        return ca.vertcat(f_t[0] - s.mu * f_n, -f_t[0] - s.mu * f_n), 2
    k = s.facets
    c = np.cos(np.pi / k)
    rows = [np.cos(2 * np.pi * j / k) * f_t[0] + np.sin(2 * np.pi * j / k) * f_t[1] - s.mu * c * f_n for j in range(k)]
    return ca.vertcat(*rows), k


def numeric_touching(s: Surface, sym, frame: str, q) -> tuple[np.ndarray, np.ndarray]:
    """``(J, R)`` at a numeric configuration: the touching point's linear Jacobian (3 x nv, relative to the
    surface's body for a contact between bodies) and the rotation taking the surface's directions to the world
    (the identity for a world surface)."""
    q = ca.DM(np.asarray(q, float))
    if s.body:
        J, _ = relative_kinematics(s, sym, frame, q)
        return np.asarray(ca.DM(J), float), np.asarray(ca.DM(sym.rotation(s.body)(q)), float)
    J = np.asarray(ca.DM(point_jacobian(s, ca.DM(sym.jacobian(frame)(q)))), float).reshape(3, -1)
    return J, np.eye(3)
