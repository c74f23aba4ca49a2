"""``ollie-mb verify`` on models other than the skateboard.

- A contact-free model (example-robot-data's double pendulum, no points in the
  schedule): ``ollie-mb solve`` verifies it like any other (it used to crash
  reshaping an empty array of point heights).
- A motion-controlled joint that does not affect the others (a wheel spinning about
  the vertical axis of a falling slider, its centre of mass on the axis): the
  re-simulation integrates the controlled joint the way the transcription's rule
  defines it, so a correct solve of every rule reproduces the wheel's written angle
  (a linear interpolation of the written accelerations, integrated, is off by
  ``h^2 (a_0 - a_k) / 12`` under the trapezoidal rule: 10+ mrad here).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import run_cli
from test_transcription import _pendulum_urdf

from ollie_mb.schedule import load_schedule
from ollie_mb.solve.solver import solve
from ollie_mb.trajectory import Trajectory
from ollie_mb.verify import verify_trajectory
from ollie_mb.verify.simulate import controlled_acceleration

SWING_UP = """
name: swing
model: {{path: {urdf}}}
joints:
  joint1: {{control: acceleration, acceleration: [-20, 20]}}
phases:
  - {{name: swing, knots: 30, duration: [0.5, 1.5]}}
initial: {{position: {{joint1: 0, joint2: 0}}, velocity: {{joint1: 0, joint2: 0}}}}
final: {{position: {{joint1: 0.6}}, velocity: {{joint1: 0}}}}
objective: [{{term: effort}}]
transcription: {{rule: {rule}}}
"""


def test_solve_verifies_a_contact_free_model(tmp_path, capsys):
    """No points, no contacts: solve runs verify (no --no-verify needed) and it passes
    (Hermite-Simpson at 30 knots; the trapezoidal rule's error on this grid is seen below)."""
    sch = tmp_path / "swing.yaml"
    sch.write_text(SWING_UP.format(urdf=_pendulum_urdf(), rule="hermite_simpson"))
    code, out, err = run_cli(capsys, "solve", "--schedule", str(sch), "--out", str(tmp_path / "out"), "--no-plot")
    assert code == 0, (out, err)
    assert "Traceback" not in err
    info = json.loads((tmp_path / "out" / "solution.json").read_text())
    assert info["verify"]["ok"], info["verify"]["verdict"]
    assert info["verify"]["phases"][0]["penetration_mm"] == 0.0
    code, out, err = run_cli(capsys, "verify", str(tmp_path / "out"))
    assert code == 0, (out, err)
    assert "verdict: PASS" in out


def test_verify_sees_the_trapezoidal_error_on_a_contact_free_model(tmp_path):
    """The same swing-up with the trapezoidal rule at 30 knots: the free elbow's re-simulation
    leaves the tolerance by the rule's own error (tens of mrad), and verify says so."""
    (tmp_path / "swing.yaml").write_text(SWING_UP.format(urdf=_pendulum_urdf(), rule="trapezoidal"))
    sch = load_schedule(tmp_path / "swing.yaml")
    traj = solve(sch)
    assert traj.success, traj.info
    rep = verify_trajectory(traj, sch)
    assert not rep["ok"]
    assert "deviates: joint2 by" in rep["verdict"], rep["verdict"]
    assert rep["phases"][0]["state_error_max"]["joint1"] < 1e-3  # the controlled shoulder follows its knots


SLIDER_WHEEL_URDF = """<?xml version="1.0"?>
<robot name="slider_wheel">
  <link name="world"/>
  <link name="carriage">
    <inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="z" type="prismatic">
    <parent link="world"/><child link="carriage"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/>
  </joint>
  <link name="wheel">
    <inertial><mass value="0.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.004"/></inertial>
  </link>
  <joint name="wheel" type="revolute">
    <parent link="carriage"/><child link="wheel"/><axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="0" velocity="1000"/>
  </joint>
</robot>
"""

SPIN = """
name: spin
model: {{path: slider_wheel.urdf}}
joints:
  wheel: {{control: acceleration, acceleration: [-50, 50]}}
phases:
  - {{name: fall, knots: 12, step: [0.001, 0.5], duration: [0.5, 0.5]}}
initial: {{position: {{z: 1.0, wheel: 0}}, velocity: {{z: 0, wheel: 0}}}}
final: {{position: {{wheel: 3.0}}, velocity: {{wheel: 0}}}}
objective: [{{term: effort}}]
transcription: {{rule: {rule}}}
"""


@pytest.mark.parametrize("rule", ["euler", "trapezoidal", "hermite_simpson"])
def test_uncoupled_controlled_joint_is_resimulated_as_the_rule_defines_it(rule, tmp_path):
    (tmp_path / "slider_wheel.urdf").write_text(SLIDER_WHEEL_URDF)
    (tmp_path / "spin.yaml").write_text(SPIN.format(rule=rule))
    traj = solve(load_schedule(tmp_path / "spin.yaml"))
    assert traj.success, traj.info
    traj.write(tmp_path / "out")
    written = Trajectory.read(tmp_path / "out")
    # the wheel really is driven hard on this coarse grid (the accelerations vary by ~100 rad/s^2)
    assert np.ptp(written.a[:, written.joints.index("wheel")]) > 50
    rep = verify_trajectory(written, written.load_schedule())
    ph = rep["phases"][0]
    assert ph["state_error_max"]["wheel"] < 1e-3, ph["state_error_max"]  # mrad
    assert ph["velocity_error_max"]["wheel"] < 1e-3, ph["velocity_error_max"]  # mrad/s
    if rule != "euler":
        # the free fall is a quadratic in time, which both second- and fourth-order rules integrate exactly
        assert rep["ok"], rep["verdict"]
    else:
        # semi-implicit Euler's own first-order error in the free fall, which verify must still see
        assert not rep["ok"] and "z by" in rep["verdict"], rep["verdict"]


@pytest.mark.parametrize("rule", ["euler", "trapezoidal", "hermite_simpson"])
def test_controlled_interpolants_meet_the_rules_defects(rule):
    """Integrating each rule's controlled-joint acceleration over one interval (Simpson on a
    fine grid, independent of the re-simulation) gives the knot the rule's defects give."""
    rng = np.random.default_rng(3)
    h, q0, v0, a0, a1 = 0.07, 0.3, -1.2, rng.normal() * 10, rng.normal() * 10
    if rule == "euler":
        v1 = v0 + h * a0
        q1 = q0 + h * v1
    elif rule == "trapezoidal":
        v1 = v0 + h * (a0 + a1) / 2
        q1 = q0 + h * (v0 + v1) / 2
    else:
        am = rng.normal() * 10
        v1 = v0 + h * (a0 + 4 * am + a1) / 6
        q1 = q0 + h * (v0 + v1) / 2 + h * h * (a0 - a1) / 12
    acc = controlled_acceleration(rule, 1.0, 1.0 + h, np.array([a0]), np.array([a1]), np.array([v0]), np.array([v1]))
    s = np.linspace(0.0, h, 2001)
    a = np.array([acc(1.0 + x)[0] for x in s])
    w = np.ones_like(s)
    w[1:-1:2], w[2:-1:2] = 4, 2
    w *= (s[1] - s[0]) / 3
    assert v0 + w @ a == pytest.approx(v1, abs=1e-10)
    assert q0 + h * v0 + w @ ((h - s) * a) == pytest.approx(q1, abs=1e-10)
