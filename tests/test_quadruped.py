"""The 3-D quadruped jump (issue 25): example-robot-data's ANYmal B on a six-joint base
(``xacro/anymal_euler.urdf.xacro``), ``experiments/quadruped/anymal_jump.yaml`` on a coarse grid (11 knots per
phase: the shipped 41 are what verify's 1 mm needs; solve time is in experiments/quadruped/README.md, not here).

Checked against what the plan must obey whatever the solver did, with numeric Pinocchio:
- the vertical momentum: over the push, the ground's normal forces less the weight change the centre of mass's
  vertical momentum, ``sum_feet int f_n dt - M g T_push = M v_com,z(takeoff)`` (trapezoidal quadrature, the
  rule's own; from rest);
- each sticking foot's force inside the exact cone ``|f_t| <= mu f_n`` (the NLP holds an inscribed 8-facet
  pyramid, so the cone itself must hold);
- the landing: all four feet at the ground at one instant, non-negative impulses, each foot at rest after;
- the requested rise of the base and the final pose.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ollie_mb.schedule import load_schedule
from ollie_mb.solve.solver import solve

ROOT = Path(__file__).resolve().parent.parent
SCHEDULE = ROOT / "experiments" / "quadruped" / "anymal_jump.yaml"
FEET = ("LF", "LH", "RF", "RH")


@pytest.fixture(scope="module")
def jump():
    sch = load_schedule(SCHEDULE, {"knots_push": 11, "knots_flight": 11, "knots_land": 11})
    traj = solve(sch)
    assert traj.info["success"], (traj.info["status"], traj.info.get("worst_constraint"))
    return sch, traj


def test_the_model_is_anymal_on_a_six_joint_base(jump):
    sch, _ = jump
    m = sch.model.pinocchio
    assert m.nq == m.nv == 18
    assert list(sch.model.joint_names[:6]) == ["x", "y", "z", "yaw", "pitch", "roll"]
    assert sum(i.mass for i in m.inertias) == pytest.approx(30.4754, abs=1e-3)  # ANYmal B's URDF


def test_the_push_changes_the_vertical_momentum_by_the_ground_impulse(jump):
    import pinocchio as pin

    sch, traj = jump
    m = sch.model.pinocchio
    d = m.createData()
    mass = sum(i.mass for i in m.inertias)
    sl = traj.phase_slice("push")
    t = traj.t[sl]
    fn = sum(traj.forces[c][sl] for c in FEET)
    k = sl.stop - 1
    pin.centerOfMass(m, d, traj.q[k], traj.v[k])
    lhs = np.trapezoid(fn, t) - mass * 9.81 * (t[-1] - t[0])
    assert lhs == pytest.approx(mass * d.vcom[0][2], rel=0.02)
    assert d.vcom[0][2] > 0.5  # it leaves upward


def test_every_sticking_foot_stays_inside_its_exact_friction_cone(jump):
    sch, traj = jump
    mu = sch.to_problem().contacts["LF"].mu
    for ph in ("push", "land"):
        sl = traj.phase_slice(ph)
        for c in FEET:
            ft = np.linalg.norm(traj.tangential[c][sl], axis=1)
            fn = traj.forces[c][sl]
            assert np.all(ft <= mu * fn + 1e-6 * 9.81 * 30.5), (ph, c)


def test_the_four_feet_land_together_and_stop(jump):
    import pinocchio as pin

    sch, traj = jump
    tr = next(t for t in traj.info["transitions"] if t["phase"] == "land")
    assert [tr["touchdown"]] + tr["together"] == list(FEET)
    assert all(tr["impulses"][c] >= -1e-9 for c in FEET) and sum(tr["impulses"].values()) > 1.0
    m = sch.model.pinocchio
    d = m.createData()
    k = tr["knot"]
    pin.computeJointJacobians(m, d, traj.q[k])
    pin.framesForwardKinematics(m, d, traj.q[k])
    for c in FEET:
        fid = m.getFrameId(f"{c}_FOOT")
        assert abs(d.oMf[fid].translation[2]) < 1e-7
        J = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        assert np.abs(J @ traj.v[k]).max() < 1e-7  # at rest after (it sticks)


def test_the_base_rises_as_asked_and_ends_where_asked(jump):
    sch, traj = jump
    p = sch.parameters
    z = traj.q[:, 2]
    sl = traj.phase_slice("flight")
    mid = sl.start + (sl.stop - sl.start) // 2
    assert z[mid] == pytest.approx(p["z0"] + p["up"], abs=1e-7)
    assert traj.q[-1, 0] == pytest.approx(p["forward"], abs=1e-7) and abs(traj.q[-1, 1]) < 1e-7
    assert np.abs(traj.v[-1, :6]).max() < 1e-7


def test_the_page_draws_anymals_collada_meshes_as_stl(jump, tmp_path):
    """meshcat 0.3.2's Collada loader stops the page's script on ANYmal's .dae files (three.js cannot merge their
    geometries, and nothing after is drawn): the viewer sends their geometry as STL.  Every mesh of the URDF's
    visuals is on the page, none as Collada."""
    from test_view import page_commands

    from ollie_mb.view import write_html

    sch, traj = jump
    text = write_html([traj], tmp_path / "a.html", schedule=sch).read_text()
    meshes = [g for c in page_commands(text) if c["type"] == "set_object"
              for g in c["object"].get("geometries", []) if g.get("type") == "_meshfile"]
    import re

    included = Path(re.search(r'filename="\$\(find example-robot-data\)/([^"]+)"',
                              (ROOT / "xacro" / "anymal_euler.urdf.xacro").read_text()).group(1))
    from ollie_mb.resources import _example_robot_data_dirs

    source = next(Path(d) / "example-robot-data" / included for d in _example_robot_data_dirs()
                  if (Path(d) / "example-robot-data" / included).is_file())
    visual_meshes = len(re.findall(r"<visual>(?:(?!</visual>).)*<mesh ", source.read_text(), re.DOTALL))
    assert visual_meshes == 17 and len(meshes) == visual_meshes  # the base, and each leg's hip, thigh, shank and foot
    assert {g["format"] for g in meshes} == {"stl"}


def test_the_same_schedule_jumps_another_robot():
    """solo12_jump.yaml: the schedule for Solo-12 (2.5 kg, another URDF of example-robot-data, another joint and
    frame naming) solves on a coarse grid with its four feet landing together, the base at its asked rise."""
    sch = load_schedule(ROOT / "experiments" / "quadruped" / "solo12_jump.yaml",
                        {"knots_push": 11, "knots_flight": 11, "knots_land": 11})
    assert sum(i.mass for i in sch.model.pinocchio.inertias) == pytest.approx(2.5, abs=1e-4)
    traj = solve(sch)
    assert traj.info["success"], (traj.info["status"], traj.info.get("worst_constraint"))
    tr = next(t for t in traj.info["transitions"] if t["phase"] == "land")
    assert [tr["touchdown"]] + tr["together"] == ["FL", "HL", "FR", "HR"]
    sl = traj.phase_slice("flight")
    assert traj.q[sl.start + (sl.stop - sl.start) // 2, 2] == pytest.approx(0.235 + 0.15, abs=1e-7)
