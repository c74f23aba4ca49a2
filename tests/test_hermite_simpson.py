"""The Hermite-Simpson rule, checked from the written files with numeric Pinocchio.

- its defects recomputed from ``trajectory.csv`` alone (knots only: the midpoint
  state is the rule's Hermite midpoint of the knots, the midpoint acceleration of
  the controlled joint follows from Simpson's velocity defect, the free joints'
  from the constrained dynamics there, solved here with numeric Pinocchio);
- its order of accuracy on a smooth case: a free double pendulum (example-robot-data)
  hanging below its pivot (joint1 = pi is straight down), over a fixed duration, against SciPy's integration of Pinocchio's ABA;
- ``ollie-mb verify`` passes on a Hermite-Simpson solve of the ollie.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from test_transcription import _pendulum_urdf, numeric_free_accelerations

from ollie_mb.schedule import load_schedule
from ollie_mb.solve.solver import Solver, solve
from ollie_mb.trajectory import Trajectory
from ollie_mb.verify import verify_trajectory


@pytest.fixture(scope="module")
def hs_ollie(tmp_path_factory):
    sch = load_schedule(None, {"knots": 12, "rule": "hermite_simpson"})
    traj = solve(sch)
    out = tmp_path_factory.mktemp("ollie_hs")
    traj.write(out)
    return sch, Trajectory.read(out), traj


def _constrained_free_accelerations(m, data, q, v, ctrl, a_c, frames):
    """Free joints' accelerations and contact forces with the contact points' vertical
    acceleration zero (numeric Pinocchio, KKT solved here)."""
    nv = m.nv
    free = [i for i in range(nv) if i not in ctrl]
    M = pin.crba(m, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    b = pin.nonLinearEffects(m, data, q, v)
    pin.forwardKinematics(m, data, q, v, np.zeros(nv))
    pin.computeJointJacobians(m, data, q)
    pin.updateFramePlacements(m, data)
    J = np.array([pin.getFrameJacobian(m, data, f, pin.LOCAL_WORLD_ALIGNED)[2] for f in frames]).reshape(len(frames), nv)
    gamma = np.array([pin.getFrameClassicalAcceleration(m, data, f, pin.LOCAL_WORLD_ALIGNED).linear[2] for f in frames])
    nf, nc = len(free), len(frames)
    K = np.zeros((nf + nc, nf + nc))
    K[:nf, :nf] = M[np.ix_(free, free)]
    K[:nf, nf:] = -J[:, free].T
    K[nf:, :nf] = J[:, free]
    rhs = np.concatenate([-(M[np.ix_(free, ctrl)] @ a_c + b[free]), -(J[:, ctrl] @ a_c + gamma)])
    sol = np.linalg.solve(K, rhs)
    return sol[:nf], sol[nf:]


def test_hs_ollie_solves(hs_ollie):
    sch, written, traj = hs_ollie
    assert traj.success, traj.info
    assert written.rule == "hermite_simpson"
    assert written.csv_columns() == ["t", "phase", "x", "y", "phi", "theta", "x_dot", "y_dot", "phi_dot", "theta_dot",
                                     "theta_ddot", "R_front", "R_back"]
    assert len(written.t) == 5 * 12


def test_hs_defects_with_numeric_pinocchio(hs_ollie):
    """Every interval of the written CSV obeys Hermite-Simpson: the knots' q-defect
    ``q1 - q0 = h (v0 + v1)/2 + h^2 (a0 - a1)/12`` (all joints), and Simpson's v-defect
    ``v1 - v0 = h (a0 + 4 a_m + a1)/6`` on the free joints with ``a_m`` from the dynamics at the
    Hermite midpoint; the controlled joint's recovered ``a_m`` is within its bounds, the
    contacts push at the midpoints."""
    sch, tr, _ = hs_ollie
    model = sch.model
    m = model.pinocchio
    data = m.createData()
    A, free = numeric_free_accelerations(model, sch, tr)
    ctrl = [tr.joints.index(c) for c in tr.controlled]
    lo, hi = sch.spec.joints["theta"].acceleration
    W = sum(i.mass for i in m.inertias) * model.gravity
    worst_q = worst_v = 0.0
    checked = 0
    for k in range(len(tr.t) - 1):
        if tr.phase[k] != tr.phase[k + 1]:
            continue
        ph = next(p for p in sch.spec.phases if p.name == tr.phase[k])
        h = tr.t[k + 1] - tr.t[k]
        q0, q1, v0, v1, a0, a1 = tr.q[k], tr.q[k + 1], tr.v[k], tr.v[k + 1], A[k], A[k + 1]
        dq = q1 - q0 - 0.5 * h * (v0 + v1) - h * h * (a0 - a1) / 12
        worst_q = max(worst_q, np.max(np.abs(dq)))
        qm = 0.5 * (q0 + q1) + h * (v0 - v1) / 8
        vm = 0.5 * (v0 + v1) + h * (a0 - a1) / 8
        am_c = (6 * (v1[ctrl] - v0[ctrl]) / h - a0[ctrl] - a1[ctrl]) / 4
        assert np.all(am_c >= lo - 1e-6) and np.all(am_c <= hi + 1e-6), (k, am_c)
        frames = [m.getFrameId(sch.spec.points[c].frame) for c in ph.contacts]
        am_f, lam = _constrained_free_accelerations(m, data, qm, vm, ctrl, am_c, frames)
        assert np.all(lam >= -1e-5 * W), (k, lam)
        dv = v1[free] - v0[free] - h * (a0[free] + 4 * am_f + a1[free]) / 6
        worst_v = max(worst_v, np.max(np.abs(dv)))
        checked += 1
    assert checked == 5 * 11
    assert worst_q < 1e-6, worst_q
    assert worst_v < 1e-6, worst_v


def test_hs_interpolant_is_the_rules_own(hs_ollie):
    """``Trajectory.state`` at an interval's midpoint gives the rule's Hermite midpoint:
    ``q_m = (q0+q1)/2 + h (v0-v1)/8`` and ``v_m = (v0+v1)/2 + h (a0-a1)/8`` (the solved
    trajectory in memory holds every joint's accelerations)."""
    _, _, tr = hs_ollie
    for k in (3, 20, 40):
        h = tr.t[k + 1] - tr.t[k]
        q, v = tr.state(tr.t[k] + h / 2)
        np.testing.assert_allclose(q, 0.5 * (tr.q[k] + tr.q[k + 1]) + h * (tr.v[k] - tr.v[k + 1]) / 8, atol=1e-12)
        np.testing.assert_allclose(v, 0.5 * (tr.v[k] + tr.v[k + 1]) + h * (tr.a[k] - tr.a[k + 1]) / 8, atol=1e-6)
        np.testing.assert_allclose(tr.state(tr.t[k] + 1e-12 * h)[0], tr.q[k], atol=1e-9)


# --------------------------------------------------------------------------- order of accuracy
SWING = """
name: free_swing
model: {{path: {urdf}}}
phases:
  - {{name: swing, knots: {knots}, step: [0.001, 0.5], duration: [{T}, {T}]}}
initial: {{position: {{joint1: 3.0, joint2: 0.1}}, velocity: {{joint1: 0, joint2: 0}}}}
objective: [{{term: effort}}]
transcription: {{rule: {rule}}}
solver: {{tol: 1.0e-12, options: {{constr_viol_tol: 1.0e-12}}}}
"""
T_SWING = 0.5


@pytest.fixture(scope="module")
def swing_reference():
    """The free double pendulum's state at T_SWING, by SciPy (DOP853, rtol 1e-12) on Pinocchio's ABA."""
    from ollie_mb.model import load_model

    m = load_model(_pendulum_urdf()).pinocchio
    d = m.createData()
    n = m.nv

    def f(t, x):
        return np.concatenate([x[n:], pin.aba(m, d, x[:n], x[n:], np.zeros(n))])

    sol = solve_ivp(f, (0, T_SWING), [3.0, 0.1, 0.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-13)
    return sol.y[:, -1]


def _end_error(tmp_path, rule, knots, ref):
    path = tmp_path / f"swing_{rule}_{knots}.yaml"
    path.write_text(SWING.format(urdf=_pendulum_urdf(), knots=knots, T=T_SWING, rule=rule))
    traj = solve(load_schedule(path))
    assert traj.success, traj.info
    assert traj.t[-1] == pytest.approx(T_SWING)
    return float(np.max(np.abs(np.concatenate([traj.q[-1], traj.v[-1]]) - ref)))


@pytest.mark.parametrize("rule, lo, hi", [("hermite_simpson", 3.0, 5.0), ("trapezoidal", 1.5, 2.5)])
def test_observed_order_on_a_free_pendulum(rule, lo, hi, tmp_path, swing_reference):
    """End-state error against the reference at h, h/2, h/4: Hermite-Simpson's falls as h^4
    (observed 3-5), the trapezoidal rule's as h^2 (the same check tells them apart)."""
    knots = [11, 21, 41]
    errs = [_end_error(tmp_path, rule, n, swing_reference) for n in knots]
    p = -np.polyfit(np.log(np.array(knots) - 1.0), np.log(errs), 1)[0]
    assert lo <= p <= hi, (rule, errs, p)


# --------------------------------------------------------------------------- verify on an HS solve
def test_verify_passes_on_a_hermite_simpson_solve(tmp_path):
    coarse = solve(load_schedule(None, {"knots": 10, "rule": "hermite_simpson"}))
    sch = load_schedule(None, {"knots": 20, "rule": "hermite_simpson"})
    traj = Solver.create(sch).run(warm=coarse if coarse.success else None)
    assert traj.success, traj.info
    traj.write(tmp_path / "hs")
    written = Trajectory.read(tmp_path / "hs")
    rep = verify_trajectory(written, written.load_schedule())
    assert rep["ok"], rep["verdict"]
    assert rep["rule"] == "hermite_simpson"
    assert [it["touchdown"] for it in rep["impacts"]] == ["tail", "front", "back"]
