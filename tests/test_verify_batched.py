"""The re-simulation's dynamics and its one-step pass, batched: the same numbers as one state / one
interval at a time, and the physics checked against Pinocchio's own terms computed separately."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest


def _dyn_and_phase(coarse_ollie):
    from ollie_mb.numeric import NumericModel

    sch, traj = coarse_ollie
    prob = traj.load_problem()
    controlled, _ = prob.controlled_split()
    dyn = NumericModel(prob.model.pinocchio, {p: c.frame for p, c in prob.contacts.items()}, controlled)
    return prob, traj, dyn, controlled


def _phase(prob, traj, dyn, controlled, ph):
    """The re-simulation of phase ``ph`` and its written knot states (K x 2n), in the model's joint order."""
    from ollie_mb.verify.simulate import PhaseSimulation

    names = list(prob.model.joint_names)
    order = [names.index(j) for j in traj.joints]
    q = np.zeros((len(traj.t), dyn.nv))
    v = np.zeros_like(q)
    a = np.zeros_like(q)
    q[:, order], v[:, order], a[:, order] = traj.q, traj.v, traj.a
    sl = traj.phase_slice(ph.name)
    ks = np.arange(sl.start, sl.stop)
    sim = PhaseSimulation(dyn, traj.t[ks], a[np.ix_(ks, controlled)], ph.contacts, traj.rule, list(prob.contacts),
                    vc=v[np.ix_(ks, controlled)])
    return sim, np.hstack([q[ks], v[ks]])


@pytest.mark.parametrize("contacts", [[], ["back"], ["back", "front"], ["tail"], ["nose", "front"]])
def test_constrained_accelerations_meet_the_equations_of_motion(coarse_ollie, contacts):
    """``solve`` and ``accelerations``: M a + b = S^T tau + J^T lambda with no effort on the free joints,
    and the contacts' vertical accelerations J a + Jdot v are zero (Pinocchio's terms, computed apart)."""
    prob, traj, dyn, controlled = _dyn_and_phase(coarse_ollie)
    m = dyn.m
    d = m.createData()
    rng = np.random.default_rng(7)
    Q = np.asarray(traj.q, float)[::7] + 0.05 * rng.standard_normal((len(traj.q[::7]), m.nv))
    V = rng.standard_normal(Q.shape)
    Ac = rng.standard_normal((len(Q), len(controlled)))
    A = dyn.accelerations(Q, V, Ac, contacts)
    for k in range(len(Q)):
        a, lam, tau = dyn.solve(Q[k], V[k], Ac[k], contacts)
        assert np.allclose(a, A[k], rtol=1e-12, atol=1e-9)
        M = pin.crba(m, d, Q[k])
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(m, d, Q[k], V[k])
        pin.forwardKinematics(m, d, Q[k], V[k], a)
        pin.computeJointJacobians(m, d, Q[k])
        pin.updateFramePlacements(m, d)
        J = np.array([pin.getFrameJacobian(m, d, m.getFrameId(prob.contacts[c].frame), pin.LOCAL_WORLD_ALIGNED)[2]
                      for c in contacts]).reshape(len(contacts), m.nv)
        acc = [pin.getFrameClassicalAcceleration(m, d, m.getFrameId(prob.contacts[c].frame), pin.LOCAL_WORLD_ALIGNED).linear[2]
               for c in contacts]
        residual = M @ a + b - J.T @ lam - tau
        assert np.max(np.abs(residual)) < 1e-8 * (1 + np.max(np.abs(b)))
        assert np.max(np.abs(tau[dyn.f]), initial=0.0) < 1e-8 * (1 + np.max(np.abs(b)))
        assert np.max(np.abs(acc), initial=0.0) < 1e-8
        assert np.allclose(a[dyn.c], Ac[k])


def test_the_stacked_one_step_pass_is_the_interval_by_interval_one(coarse_ollie):
    prob, traj, dyn, controlled = _dyn_and_phase(coarse_ollie)
    checked = 0
    for ph in prob.phases:
        sim, Sw = _phase(prob, traj, dyn, controlled, ph)
        if len(Sw) < 3:
            continue
        stacked = sim.one_step(Sw)
        single = np.array([sim.interval(i, Sw[i])[0] for i in range(len(Sw) - 1)])
        scale = 1.0 + np.abs(single)
        assert np.max(np.abs(stacked - single) / scale) < 1e-9, ph.name
        checked += 1
    assert checked >= 3


def test_a_failing_stacked_pass_falls_back_to_single_intervals(coarse_ollie, monkeypatch):
    from ollie_mb.verify import simulate as S

    prob, traj, dyn, controlled = _dyn_and_phase(coarse_ollie)
    sim, Sw = _phase(prob, traj, dyn, controlled, prob.phases[0])
    expected = np.array([sim.interval(i, Sw[i])[0] for i in range(len(Sw) - 1)])

    def broken(*args, **kwargs):
        raise S.SimulationFailure("singular somewhere")

    monkeypatch.setattr(dyn, "accelerations", broken)
    assert np.array_equal(sim.one_step(Sw), expected)


def test_the_batched_transition_matrices_are_the_step_by_step_finite_differences(coarse_ollie):
    prob, traj, dyn, controlled = _dyn_and_phase(coarse_ollie)
    sim, Sw = _phase(prob, traj, dyn, controlled, next(p for p in prob.phases if p.contacts))
    A = sim.jacobians(Sw)
    m = Sw.shape[1]
    for i in range(len(Sw) - 1):
        end = sim.rk4(i, Sw[i])
        for j in range(m):
            x = Sw[i].copy()
            x[j] += 1e-6
            assert np.allclose(A[i, :, j], (sim.rk4(i, x) - end) / 1e-6, rtol=1e-6, atol=1e-6)
    assert np.abs(A).max() > 0.5  # not a zero matrix passing by accident
