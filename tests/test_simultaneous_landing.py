"""Several points landing at one instant (a quadruped's four feet), and the ``acceleration`` objective term,
against closed forms.

The landing model: a rigid bar in the plane (joints ``x``, ``z`` prismatic from the world, ``pitch`` about +y),
mass ``M`` at its origin, two feet on it at ``-a`` and ``L - a`` along its x (so its centre of mass is ``a`` from
the left foot).  Dropped level from rest, it reaches the ground at ``v_z = -g T`` with both feet at once; a
plastic impact at both stops it entirely (two vertical constraints on ``x, z, pitch`` with no sideways motion),
so the impulses sum to ``M g T`` and, with no rotation before or after, balance about the centre of mass:
``P_l a = P_r (L - a)`` (the lever rule), ``P_l = M g T (L - a) / L``.  Independent of the bar's inertia.
"""

from __future__ import annotations

import numpy as np
import pytest

import ollie_mb as om
from ollie_mb import problem as P
from ollie_mb.errors import ScheduleError

G, M, L, A = 9.81, 3.0, 0.8, 0.2  # kg, m (between the feet), m (centre of mass from the left foot)

BAR = f"""<?xml version="1.0"?>
<robot name="bar"><link name="world"/>
  <link name="sx"/><link name="sz"/>
  <link name="bar"><inertial><mass value="{M}"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial></link>
  <link name="foot_l"/><link name="foot_r"/>
  <joint name="x" type="prismatic"><parent link="world"/><child link="sx"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/></joint>
  <joint name="z" type="prismatic"><parent link="sx"/><child link="sz"/><axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/></joint>
  <joint name="pitch" type="revolute"><parent link="sz"/><child link="bar"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="0" velocity="100"/></joint>
  <joint name="fl" type="fixed"><parent link="bar"/><child link="foot_l"/><origin xyz="{-A} 0 0"/></joint>
  <joint name="fr" type="fixed"><parent link="bar"/><child link="foot_r"/><origin xyz="{L - A} 0 0"/></joint>
</robot>
"""

SLIDER = """<?xml version="1.0"?>
<robot name="slider"><link name="world"/>
  <link name="cart"><inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="s" type="prismatic"><parent link="world"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="100"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def bar(tmp_path_factory):
    path = tmp_path_factory.mktemp("bar") / "bar.urdf"
    path.write_text(BAR)
    return om.load_model(path)


def _drop(model, T=0.3, together=("r",), restitution=0.0):
    return P.HybridProblem(
        model=model, name="drop", contacts={"l": P.Contact("foot_l", 0.0), "r": P.Contact("foot_r", 0.0)},
        phases=(P.Phase("fall", (), 11, duration=(T, T), clearance=()),
                P.Phase("land", ("l", "r"), 11, duration=(0.05, 0.05))),
        events=(P.Event("land", impact=P.Impact("l", "newton", restitution, together=together)),),
        initial=P.Boundary(position={"x": 0.0, "z": 0.5 * G * T * T, "pitch": 0.0},
                           velocity={"x": 0.0, "z": 0.0, "pitch": 0.0}),
        terms=(P.Term("force", 1e-6),))


def test_two_feet_landing_together_share_the_impulse_by_the_lever_rule(bar):
    T = 0.3
    traj = om.solve(_drop(bar, T))
    assert traj.success, traj.info["status"]
    tr = traj.info["transitions"][0]
    assert tr["touchdown"] == "l" and tr["together"] == ["r"]
    assert tr["impulses"]["l"] == pytest.approx(M * G * T * (L - A) / L, rel=1e-7)
    assert tr["impulses"]["r"] == pytest.approx(M * G * T * A / L, rel=1e-7)
    k = tr["knot"]
    assert np.abs(traj.v[k]).max() < 1e-9  # at rest after: no rotation, no bounce
    # standing after, the same lever rule splits the weight
    assert traj.forces["l"][-1] == pytest.approx(M * G * (L - A) / L, rel=1e-6)
    rep = om.verify(traj)
    assert rep.ok, rep.problems
    assert set(rep.impacts[0]["together_height_mm"]) == {"r"}


def test_a_point_that_does_not_land_with_the_striking_one_is_not_held(bar):
    """Without ``together`` the right foot is not at the impact: the bar must land on its left foot alone, which
    needs the right one to land too (it is a contact of the next phase), so the problem is refused."""
    with pytest.raises(ScheduleError):
        om.solve(_drop(bar, together=()))


def test_points_landing_together_must_land_plastically(bar):
    with pytest.raises(ScheduleError, match="restitution 0"):
        _drop(bar, restitution=0.5)


def test_a_schedule_declares_several_touchdowns_in_one_enter(tmp_path, capsys):
    (tmp_path / "bar.urdf").write_text(BAR)
    sched = tmp_path / "drop.yaml"
    body = f"""name: drop
model: {{path: bar.urdf}}
points:
  l: {{frame: foot_l, height: 0}}
  r: {{frame: foot_r, height: 0}}
phases:
  - {{name: fall, knots: 11, duration: [0.3, 0.3], clearance: []}}
  - name: land
    contacts: [l, r]
    knots: 11
    duration: [0.05, 0.05]
    enter: [{{touchdown: l}}, {{touchdown: r, restitution: RESTITUTION}}]
initial:
  position: {{x: 0, z: {0.5 * G * 0.09}, pitch: 0}}
  velocity: {{x: 0, z: 0, pitch: 0}}
objective: [{{term: force, weight: 1.0e-6}}]
"""
    sched.write_text(body.replace("RESTITUTION", "0"))
    from ollie_mb.cli import main

    rc = main(["solve", "--schedule", str(sched), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "verify      PASS" in out, out
    import json

    tr = json.loads((tmp_path / "out" / "solution.json").read_text())["transitions"][0]
    assert tr["touchdown"] == "l" and tr["together"] == ["r"]
    assert tr["impulses"]["r"] == pytest.approx(M * G * 0.3 * A / L, rel=1e-7)
    sched.write_text(body.replace("RESTITUTION", "0.5"))
    rc = main(["solve", "--schedule", str(sched), "--out", str(tmp_path / "bad")])
    err = capsys.readouterr().err
    assert rc == 2 and "phases[1].enter[1]" in err and "restitution 0.5" in err and "Traceback" not in err, err
    assert not (tmp_path / "bad").exists()


# ----------------------------------------------------------------------------------- the acceleration term
def test_the_acceleration_term_gives_the_minimum_jerk_free_cubic(tmp_path):
    """A 2 kg slider, force-controlled, rest to rest over D in T with only the ``acceleration`` term: the
    minimizer of the integral of a^2 is the cubic x = D (3 s^2 - 2 s^3), a = D / T^2 (6 - 12 s), whose integral is
    12 D^2 / T^3 (the trapezoidal rule's knots meet it to O(h^2))."""
    path = tmp_path / "slider.urdf"
    path.write_text(SLIDER)
    model = om.load_model(path)
    D, T = 0.5, 1.0
    prob = P.HybridProblem(
        model=model, name="slide", joints={"s": P.JointLimits(control="effort", effort=(-1000.0, 1000.0))},
        phases=(P.Phase("move", (), 81, duration=(T, T)),),
        initial=P.Boundary(position={"s": 0.0}, velocity={"s": 0.0}),
        final=P.Boundary(position={"s": D}, velocity={"s": 0.0}), terms=(P.Term("acceleration", 1.0),))
    traj = om.solve(prob)
    assert traj.success, traj.info["status"]
    assert traj.info["objective"] == pytest.approx(12 * D**2 / T**3, rel=2e-3)
    s = traj.t / T
    assert np.abs(traj.q[:, 0] - D * (3 * s**2 - 2 * s**3)).max() < 2e-3 * D
    assert np.abs(traj.efforts["s"] - 2.0 * D / T**2 * (6 - 12 * s)).max() < 0.02 * 6 * 2.0 * D / T**2
