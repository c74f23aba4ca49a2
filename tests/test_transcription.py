"""The generic hybrid transcription, checked from the written files with numeric Pinocchio.

Every check here reads ``trajectory.csv`` back and recomputes with numeric
Pinocchio (``pin.crba``, ``pin.nonLinearEffects``, frame Jacobians), never with
the CasADi functions the NLP was built from.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ollie_mb.schedule import load_schedule
from ollie_mb.solve.solver import solve
from ollie_mb.trajectory import Trajectory

TOL = 1e-6


def numeric_free_accelerations(model, sch, traj):
    """Free joints' accelerations at every knot from the written q, v, controlled a and forces."""
    m = model.pinocchio
    data = m.createData()
    names = list(model.joint_names)
    ctrl = [names.index(c) for c in traj.controlled]
    free = [i for i in range(m.nv) if i not in ctrl]
    frames = {p: m.getFrameId(sch.spec.points[p].frame) for p in traj.forces}
    A = traj.a.copy()
    for k in range(len(traj.t)):
        q, v = traj.q[k], traj.v[k]
        M = pin.crba(m, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(m, data, q, v)
        pin.computeJointJacobians(m, data, q)
        pin.updateFramePlacements(m, data)
        tau_c = np.zeros(m.nv)
        for p, fid in frames.items():
            J = pin.getFrameJacobian(m, data, fid, pin.LOCAL_WORLD_ALIGNED)
            tau_c += J[2] * traj.forces[p][k]
        rhs = tau_c - b - M[:, ctrl] @ traj.a[k, ctrl]
        A[k, free] = np.linalg.solve(M[np.ix_(free, free)], rhs[free])
    return A, free


def check_rule(traj, A, free, rule):
    """Integration defects of the written knots (same phase, consecutive)."""
    worst = 0.0
    for k in range(len(traj.t) - 1):
        if traj.phase[k] != traj.phase[k + 1]:
            continue
        h = traj.t[k + 1] - traj.t[k]
        if rule == "trapezoidal":
            dq = traj.q[k + 1] - traj.q[k] - 0.5 * h * (traj.v[k] + traj.v[k + 1])
            dv = traj.v[k + 1] - traj.v[k] - 0.5 * h * (A[k] + A[k + 1])
        else:
            dq = traj.q[k + 1] - traj.q[k] - h * traj.v[k + 1]
            dv = traj.v[k + 1] - traj.v[k] - h * A[k]
        worst = max(worst, np.max(np.abs(dq)), np.max(np.abs(dv[free])))
    return worst


@pytest.fixture(scope="module", params=["trapezoidal", "euler"])
def ollie(request, tmp_path_factory):
    sch = load_schedule(None, {"knots": 12, "rule": request.param})
    traj = solve(sch)
    out = tmp_path_factory.mktemp(f"ollie_{request.param}")
    traj.write(out)
    return sch, Trajectory.read(out), traj


def test_coarse_ollie_solves(ollie):
    sch, written, traj = ollie
    assert traj.success, traj.info
    assert written.info["status"] == "Solve_Succeeded"
    assert written.info["max_violation"] <= 1e-6


def test_written_trajectory_meets_the_schedule(ollie):
    sch, tr, _ = ollie
    spec, model = sch.spec, sch.model
    p = sch.all_parameters()
    names = tr.joints
    assert tr.csv_columns() == ["t", "phase", "x", "y", "phi", "theta", "x_dot", "y_dot", "phi_dot", "theta_dot",
                                "theta_ddot", "R_front", "R_back"]
    assert tr.phase_names == [ph.name for ph in spec.phases]
    assert len(tr.t) == 5 * 12
    # initial rest, final rest
    np.testing.assert_allclose(tr.q[0], [0, p["d"], 0, math.pi / 2], atol=TOL)
    np.testing.assert_allclose(tr.v[0], 0, atol=TOL)
    assert tr.q[-1, 3] == pytest.approx(math.pi / 2, abs=TOL)
    # y_dot, phi_dot: implied by both wheels down; x_dot: by conserved horizontal
    # momentum, which the discrete rule conserves only up to its error (coarse grid)
    np.testing.assert_allclose(tr.v[-1, 1:], 0, atol=1e-6)
    assert abs(tr.v[-1, 0]) < 0.05
    # bounds
    th = tr.joint("theta")
    assert th.min() >= -TOL and th.max() <= math.pi + TOL
    assert np.max(np.abs(tr.a[:, 3])) <= p["theta_ddot_max"] + TOL
    # time steps within the phase duration bounds; time never goes back
    assert np.all(np.diff(tr.t) >= -1e-12)
    for ph in spec.phases:
        d = tr.t[tr.phase_slice(ph.name)]
        assert p["t_min"] - TOL <= d[-1] - d[0] <= p["t_max"] + TOL
    # contacts, forces and clearance, from the model's frames
    heights = {n: pt.height for n, pt in spec.points.items()}
    ftol = TOL * (p["m_r"] + p["m_b"]) * p["g"]  # forces are solved scaled by the total weight
    drift = 1e-9 if spec.transcription.rule == "euler" else 1e-2
    for k in range(len(tr.t)):
        ph = next(x for x in spec.phases if x.name == tr.phase[k])
        prev = next(x for x in spec.phases if x.name == tr.phase[k - 1]) if k else ph
        for n, pt in spec.points.items():
            z = model.frame_position(pt.frame, tr.q[k])[2] - heights[n]
            if n in ph.contacts:
                # Euler holds it exactly; trapezoidal at acceleration level drifts by O(h^2):
                # up to ~1 cm on this coarse grid (h ~ 0.08 s), sub-mm at 200 knots and more
                # (test_verify, experiments/accuracy.py)
                assert abs(z) < drift, (k, n, z)
                assert tr.forces[n][k] >= -ftol
            else:
                # a contact that has just lifted off is where its contact phase left it
                just_lifted = k > 0 and tr.phase[k - 1] != tr.phase[k] and n in prev.contacts
                assert z >= (-drift if just_lifted else -1e-6), (k, n, z)
                if n in tr.forces:
                    assert tr.forces[n][k] == 0.0
    # the middle knot is at the requested height
    T = len(tr.t)
    assert tr.q[T // 2, names.index("y")] == pytest.approx(p["jump_height"], abs=TOL)
    assert tr.info["apex"] == pytest.approx(p["jump_height"], abs=TOL)
    # the tail touches the ground at the kick-off, sharing q across the impact
    k = tr.phase_slice("flight").start
    np.testing.assert_allclose(tr.q[k], tr.q[k - 1], atol=1e-12)
    assert tr.t[k] == tr.t[k - 1]
    assert model.frame_position("tail_tip", tr.q[k])[2] == pytest.approx(0.0, abs=TOL)


def test_dynamics_residual_with_numeric_pinocchio(ollie):
    sch, tr, _ = ollie
    A, free = numeric_free_accelerations(sch.model, sch, tr)
    assert check_rule(tr, A, free, sch.spec.transcription.rule) < 1e-6


def test_horizontal_momentum_is_conserved(ollie):
    """Frictionless ground: the x row has no force; momentum stays ~0 (discretisation error only)."""
    sch, tr, _ = ollie
    m = sch.model.pinocchio
    data = m.createData()
    px = [(np.triu(pin.crba(m, data, q)) + np.triu(pin.crba(m, data, q), 1).T)[0] @ v for q, v in zip(tr.q, tr.v)]
    total = sum(i.mass for i in m.inertias)
    assert np.max(np.abs(px)) / total < 0.05  # m/s of the CoM


def test_newton_impact_law_across_kickoff(ollie):
    sch, tr, _ = ollie
    m = sch.model.pinocchio
    data = m.createData()
    k = tr.phase_slice("flight").start
    q, vm, vp = tr.q[k], tr.v[k - 1], tr.v[k]
    M = pin.crba(m, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    pin.computeJointJacobians(m, data, q)
    pin.updateFramePlacements(m, data)
    Jt = pin.getFrameJacobian(m, data, m.getFrameId("tail_tip"), pin.LOCAL_WORLD_ALIGNED)[2]
    e = sch.parameters["e"]
    # unknowns: v+ (4), tail impulse P, motor impulse; rows: momentum (4), theta continuous, restitution
    S = np.zeros(4)
    S[3] = 1
    K = np.zeros((6, 6))
    K[:4, :4] = M
    K[:4, 4] = -Jt
    K[:4, 5] = -S
    K[4, 3] = 1
    K[5, :4] = Jt
    rhs = np.concatenate([M @ vm, [vm[3]], [-e * Jt @ vm]])
    sol = np.linalg.solve(K, rhs)
    np.testing.assert_allclose(vp, sol[:4], atol=1e-6)
    assert sol[4] > 0  # the ground pushes the tail
    assert tr.info["transitions"][1]["impulses"]["tail"] == pytest.approx(sol[4], rel=1e-5)


def test_guard_law_is_one_override_away(tmp_path):
    """``impact_law=guard``: at the tail strike one row per joint velocity, ``v+ - target`` with
    ``target[phi] = -e v-[phi]`` and every other ``target[j] = v-[j]``: zero for velocities related by
    the guard, the difference otherwise (evaluated on the NLP's own rows)."""
    import casadi as ca

    from ollie_mb.transcription.formulation import build_nlp

    sch = load_schedule(None, {"knots": 6, "impact_law": "guard"})
    e_rest = sch.parameters["e"]
    nlp = build_nlp(sch)
    rows = [i for i, lab in enumerate(nlp.g_labels) if "guard law" in lab]
    names = list(sch.model.joint_names)
    assert [nlp.g_labels[i] for i in rows] == [f"entering phase flight: guard law on v[{n}]" for n in names]
    tr = next(t for t in nlp.transitions if t.touchdown is not None and t.touchdown.law == "guard")
    k = tr.knot
    g = ca.Function("g", [nlp.x], [nlp.g])
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, nlp.x.shape[0])
    vm = rng.uniform(-2, 2, len(names))
    vp = vm.copy()
    j = names.index("phi")
    vp[j] = -e_rest * vm[j]
    x[nlp.v_idx[k - 1]], x[nlp.v_idx[k]] = vm, vp
    assert np.asarray(g(x)).ravel()[rows] == pytest.approx(np.zeros(len(names)), abs=1e-12)
    dv = rng.uniform(-1, 1, len(names))
    x[nlp.v_idx[k]] = vp + dv
    assert np.asarray(g(x)).ravel()[rows] == pytest.approx(dv)
    # the only law at that strike: no momentum balance, no impulse variable
    assert not any("entering phase flight: impact momentum" in lab for lab in nlp.g_labels)
    assert len(tr.impulse_idx) == 0


# ---------------------------------------------------------------------------
# Other models through the same layer
# ---------------------------------------------------------------------------

BLOCK_URDF = """<?xml version="1.0"?>
<robot name="block">
  <link name="world"/>
  <link name="body">
    <inertial><mass value="2.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="z" type="prismatic">
    <parent link="world"/><child link="body"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/>
  </joint>
  <link name="bottom"/>
  <joint name="bottom_joint" type="fixed"><parent link="body"/><child link="bottom"/><origin xyz="0 0 -0.1"/></joint>
</robot>
"""

BLOCK_SCHEDULE = """
name: bounce
model: {path: block.urdf}
parameters: {e: 0.5, drop: 1.0, n: 15}
points:
  foot: {frame: bottom, height: 0}
phases:
  - {name: fall, knots: "${n}", duration: [0.05, 2.0]}
  - name: rise
    knots: "${n}"
    duration: [0.05, 2.0]
    enter: [{touchdown: foot, law: newton, restitution: "${e}"}]
initial: {position: {z: "${drop}"}, velocity: {z: 0}}
final: {velocity: {z: 0}}
objective: [{term: time, weight: 1.0}]
report:
  apex: {joint: z, at: end}
  impact: {phase_start: rise}
transcription: {rule: trapezoidal}
"""


def test_dropped_block_bounces_by_newton_law(tmp_path):
    """A free-falling block: impact time, rebound speed and apex follow from g and e alone."""
    (tmp_path / "block.urdf").write_text(BLOCK_URDF)
    (tmp_path / "bounce.yaml").write_text(BLOCK_SCHEDULE)
    sch = load_schedule(tmp_path / "bounce.yaml")
    traj = solve(sch)
    assert traj.success, traj.info
    g, e, fall = 9.81, 0.5, 1.0 - 0.1
    assert traj.info["report"]["impact"] == pytest.approx(math.sqrt(2 * fall / g), rel=1e-6)
    k = traj.phase_slice("rise").start
    assert traj.v[k, 0] == pytest.approx(e * math.sqrt(2 * g * fall), rel=1e-6)
    assert traj.v[k - 1, 0] == pytest.approx(-math.sqrt(2 * g * fall), rel=1e-6)
    assert traj.info["report"]["apex"] == pytest.approx(0.1 + e * e * fall, rel=1e-6)
    assert traj.csv_columns() == ["t", "phase", "z", "z_dot"]


def _pendulum_urdf() -> Path:
    import importlib.metadata as md

    base = Path(md.distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots"))
    return base / "double_pendulum_description" / "urdf" / "double_pendulum_simple.urdf"


def test_example_robot_data_pendulum_without_contacts(tmp_path):
    """A double pendulum from example-robot-data: shoulder motion-controlled, elbow free, no contacts."""
    urdf = _pendulum_urdf()
    (tmp_path / "swing.yaml").write_text(f"""
name: swing
model: {{path: {urdf}}}
joints:
  joint1: {{control: acceleration, acceleration: [-20, 20]}}
phases:
  - {{name: swing, knots: 30, duration: [0.5, 1.5]}}
initial: {{position: {{joint1: 0, joint2: 0}}, velocity: {{joint1: 0, joint2: 0}}}}
final: {{position: {{joint1: 0.6}}, velocity: {{joint1: 0}}}}
objective: [{{term: effort}}]
""")
    sch = load_schedule(tmp_path / "swing.yaml")
    traj = solve(sch)
    assert traj.success, traj.info
    assert traj.joint("joint1")[-1] == pytest.approx(0.6, abs=1e-6)
    assert traj.controlled == ["joint1"]
    traj.write(tmp_path / "out")
    written = Trajectory.read(tmp_path / "out")
    A, free = numeric_free_accelerations(sch.model, sch, written)
    assert free == [1]
    assert check_rule(written, A, free, "trapezoidal") < 1e-6
    # the elbow really is free: it moves although nothing drives it directly
    assert np.ptp(written.joint("joint2")) > 1e-3


@pytest.mark.parametrize("rule", ["euler", "trapezoidal"])
def test_initial_conditions_inconsistent_with_contacts_are_named(rule, tmp_path):
    """Both wheels down at the start, but the initial height lifts them: an input error, not a solve."""
    import yaml

    from ollie_mb.errors import ScheduleError
    from ollie_mb.resources import default_schedule
    from ollie_mb.transcription.formulation import build_nlp

    raw = yaml.safe_load(default_schedule().read_text())
    raw["initial"]["position"]["y"] = 0.12  # the model is found by name among the shipped ones
    path = tmp_path / "lifted.yaml"
    path.write_text(yaml.safe_dump(raw))
    sch = load_schedule(path, {"knots": 4, "rule": rule})
    with pytest.raises(ScheduleError, match=r"initial.position gives point '(front|back)' \+0.02 m"):
        build_nlp(sch)
