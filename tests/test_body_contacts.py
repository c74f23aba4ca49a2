"""Contacts between bodies (issue 25): a point on a plane fixed to another body, against closed forms.

The model: a 5 kg platform (the frame ``deck``: its top, normal +z in its axes) moved by three motion-controlled
joints from the world, ``px``, ``pz`` (prismatic, world x and z) and ``tilt`` (revolute about y at the deck's
origin), and a 2 kg block on two free prismatic joints from the world, ``bx`` and ``bz``; the contact is the
block's origin on the deck's plane (``surface_frame: deck``).  Gravity 9.81 m/s^2 along -z.  The platform's
motion is prescribed (its accelerations fixed by their bounds), so IPOPT's solution is the physics: the closed
forms below are Newton's second law in the platform's accelerating or rotating frame, derived independently.
"""

from __future__ import annotations

import numpy as np
import pytest

import ollie_mb as om
from ollie_mb import problem as P
from ollie_mb.errors import ScheduleError

G, M = 9.81, 2.0

URDF = """<?xml version="1.0"?>
<robot name="platform_block">
  <link name="world"/>
  <link name="p0"/><link name="p1"/>
  <link name="deck"><inertial><mass value="5"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="px" type="prismatic"><parent link="world"/><child link="p0"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="100"/></joint>
  <joint name="pz" type="prismatic"><parent link="p0"/><child link="p1"/><axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="1000" velocity="100"/></joint>
  <joint name="tilt" type="revolute"><parent link="p1"/><child link="deck"/><axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="1000" velocity="100"/></joint>
  <link name="b0"/>
  <link name="block"><inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="bx" type="prismatic"><parent link="world"/><child link="b0"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/></joint>
  <joint name="bz" type="prismatic"><parent link="b0"/><child link="block"/><axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("platform") / "platform_block.urdf"
    path.write_text(URDF)
    return om.load_model(path)


def _problem(model, acc, friction, mu=0.5, duration=0.5, knots=41, block_x=0.0, tilt_rate=0.0):
    """The platform with fixed accelerations ``acc`` (px, pz, tilt) from rest (its tilt turning at ``tilt_rate``),
    the block on the deck at ``block_x`` along it, at rest on it."""
    joints = {j: P.JointLimits(control="acceleration", acceleration=(a, a)) for j, a in zip(("px", "pz", "tilt"), acc)}
    v0 = {"px": 0.0, "pz": 0.0, "tilt": tilt_rate, "bx": 0.0, "bz": -tilt_rate * block_x}
    return P.HybridProblem(
        model=model, name="platform", joints=joints,
        contacts={"c": P.Contact("block", 0.0, (0.0, 0.0, 1.0), mu, surface_frame="deck")},
        phases=(P.Phase("on", ("c",), knots, duration=(duration, duration), friction={"c": friction}),),
        initial=P.Boundary(position={"px": 0.0, "pz": 0.0, "tilt": 0.0, "bx": block_x, "bz": 0.0}, velocity=v0),
        terms=(P.Term("force", 1e-6),))


def test_a_block_sticks_to_an_accelerating_platform(model):
    """The platform accelerates at (a_x, a_z) = (1, 2) m/s^2: the stuck block's force is m (a_z + g) normal and
    m a_x along the deck, and it moves with the platform."""
    traj = om.solve(_problem(model, (1.0, 2.0, 0.0), "stick"))
    assert traj.success, traj.info["status"]
    j = traj.joints
    k = len(traj.t) // 2
    assert traj.forces["c"][k] == pytest.approx(M * (G + 2.0), rel=1e-7)
    assert traj.tangential["c"][k, 0] == pytest.approx(M * 1.0, rel=1e-7)
    T = traj.t[-1]  # 0.5 s, within IPOPT's relaxation of the duration's bounds
    assert traj.q[-1, j.index("bx")] == pytest.approx(0.5 * 1.0 * T * T, rel=1e-7)
    assert traj.q[-1, j.index("bz")] == pytest.approx(0.5 * 2.0 * T * T, rel=1e-7)
    # the platform feels the reaction: its controlled joints' efforts carry the block's force
    assert traj.efforts["pz"][k] == pytest.approx((5.0 + M) * (G + 2.0), rel=1e-6)
    assert traj.efforts["px"][k] == pytest.approx((5.0 + M) * 1.0, rel=1e-6)
    rep = om.verify(traj)
    assert rep.ok, rep.verdict


def test_a_block_cannot_stick_where_the_platform_accelerates_beyond_mu_g(model):
    """a_x = 6 m/s^2 > mu g = 4.9 m/s^2: sticking needs more friction than the cone holds."""
    traj = om.solve(_problem(model, (6.0, 0.0, 0.0), "stick"))
    assert not traj.success


def test_a_block_slides_on_an_accelerating_platform_at_mu_g(model):
    """a_x = 6 m/s^2, sliding back along the deck: the block's own acceleration is mu g forwards, its motion
    relative to the deck (a_x - mu g) t^2 / 2 backwards."""
    mu, T = 0.5, 0.5
    traj = om.solve(_problem(model, (6.0, 0.0, 0.0), P.Friction("slide", (-1.0, 0.0, 0.0)), mu=mu, duration=T))
    assert traj.success, traj.info["status"]
    j = traj.joints
    T = traj.t[-1]  # (within IPOPT's relaxation of the duration's bounds)
    assert traj.q[-1, j.index("bx")] == pytest.approx(0.5 * mu * G * T * T, rel=1e-7)
    rel = traj.q[-1, j.index("bx")] - traj.q[-1, j.index("px")]
    assert rel == pytest.approx(-0.5 * (6.0 - mu * G) * T * T, rel=1e-7)
    rep = om.verify(traj)
    assert rep.ok, rep.verdict


def test_a_block_stuck_on_a_turning_deck_feels_the_centripetal_force(model):
    """The deck turns at a constant rate w about y through its origin; a block stuck at L along it moves on a
    circle: its force is m (g z - w^2 r), normal m g cos(w t), along the deck -m (w^2 L + g sin(w t))."""
    w, L, T = 2.0, 0.3, 0.4
    traj = om.solve(_problem(model, (0.0, 0.0, 0.0), "stick", mu=5.0, duration=T, block_x=L, tilt_rate=w))
    assert traj.success, traj.info["status"]
    t = traj.t
    np.testing.assert_allclose(traj.forces["c"], M * G * np.cos(w * t), rtol=2e-3)
    np.testing.assert_allclose(traj.tangential["c"][:, 0], -M * (w * w * L + G * np.sin(w * t)), rtol=2e-3)
    rep = om.verify(traj)
    assert rep.ok, rep.verdict


def test_a_bead_slides_frictionless_along_a_turning_deck(model):
    """A frictionless block on a deck turning at w about y (a bead on a rotating rod in a vertical plane; the
    deck's +x end goes down): along the deck x'' = w^2 x + g sin(w t), from L at rest on it: x = L cosh(w t) +
    g / (2 w^2) (sinh(w t) - sin(w t)); the Coriolis force -2 m w x y x t lifts it off the deck: f_n = m (g cos(w
    t) - 2 w x')."""
    w, L, T = 2.0, 0.3, 0.3
    traj = om.solve(_problem(model, (0.0, 0.0, 0.0), "frictionless", mu=None, duration=T, knots=61, block_x=L,
                             tilt_rate=w))
    assert traj.success, traj.info["status"]
    t, j = traj.t, traj.joints
    x = L * np.cosh(w * t) + G / (2 * w * w) * (np.sinh(w * t) - np.sin(w * t))
    xd = L * w * np.sinh(w * t) + G / (2 * w) * (np.cosh(w * t) - np.cos(w * t))
    th = w * t
    bx, bz = traj.q[:, j.index("bx")], traj.q[:, j.index("bz")]
    along = bx * np.cos(th) - bz * np.sin(th)  # the block's coordinate along the deck (its axis x)
    np.testing.assert_allclose(along, x, atol=2e-4)
    # on the deck's plane up to the trapezoidal rule's drift of an acceleration-level contact, O(h^2) (h = 5 ms)
    np.testing.assert_allclose(bx * np.sin(th) + bz * np.cos(th), 0.0, atol=5e-5)
    np.testing.assert_allclose(traj.forces["c"], M * (G * np.cos(th) - 2 * w * xd), rtol=3e-3)
    rep = om.verify(traj)
    assert rep.ok, rep.verdict


def test_the_bead_cannot_stay_on_the_deck_once_coriolis_beats_gravity(model):
    """The same bead over 0.5 s: 2 w x' passes g cos(w t) before the end (x' = 3.2 m/s at 0.5 s), so a phase that
    keeps it on the deck (normal force >= 0) has no solution."""
    traj = om.solve(_problem(model, (0.0, 0.0, 0.0), "frictionless", mu=None, duration=0.5, knots=41, block_x=0.3,
                             tilt_rate=2.0))
    assert not traj.success


def _drop_on_rising_deck(model, e, u=1.0, T=0.3, after=()):
    """The block falls from rest for T s onto the deck rising at u m/s (the platform's accelerations zero, its
    motion held through the impact), meeting it at T; then 0.05 s with ``after`` as contacts."""
    joints = {j: P.JointLimits(control="acceleration", acceleration=(0.0, 0.0)) for j in ("px", "pz", "tilt")}
    h0 = u * T + 0.5 * G * T * T
    return P.HybridProblem(
        model=model, name="drop", joints=joints,
        contacts={"c": P.Contact("block", 0.0, (0.0, 0.0, 1.0), surface_frame="deck")},
        phases=(P.Phase("fall", (), 11, duration=(T, T), clearance=()),
                P.Phase("after", tuple(after), 11, duration=(0.05, 0.05), clearance=())),
        events=(P.Event("after", impact=P.Impact("c", "newton", e)),),
        initial=P.Boundary(position={"px": 0.0, "pz": 0.0, "tilt": 0.0, "bx": 0.0, "bz": h0},
                           velocity={"px": 0.0, "pz": u, "tilt": 0.0, "bx": 0.0, "bz": 0.0}),
        terms=(P.Term("force", 1e-6),))


@pytest.mark.parametrize("e, after", [(0.5, ()), (0.0, ("c",))])
def test_a_block_dropped_on_a_rising_deck_rebounds_relative_to_it(model, e, after):
    """Newton's law on the relative normal velocity: v+ - u = -e (v- - u), v- = -g T; with e = 0 the block
    lands and rides the deck (v+ = u); the impulse is m (v+ - v-)."""
    u, T = 1.0, 0.3
    traj = om.solve(_drop_on_rising_deck(model, e, u, T, after))
    assert traj.success, traj.info["status"]
    k = traj.info["transitions"][0]["knot"]
    vm = -G * T
    vp = u - e * (vm - u)
    assert traj.v[k, traj.joints.index("bz")] == pytest.approx(vp, rel=1e-7)
    assert traj.info["transitions"][0]["impulses"]["c"] == pytest.approx(M * (vp - vm), rel=1e-6)
    rep = om.verify(traj)
    assert rep.ok, rep.verdict


def test_a_surface_frame_on_the_points_own_body_is_refused(model):
    with pytest.raises(ScheduleError, match="surface_frame"):
        P.Contact("block", 0.0, (0.0, 0.0, 1.0), surface_frame="block")
    with pytest.raises(ScheduleError, match="radius"):
        P.Contact("block", 0.0, (0.0, 0.0, 1.0), radius=0.1, surface_frame="deck")


# ------------------------------------------------------------------------------------------ from a schedule file
PLATFORM_YAML = """
name: platform
model: {{path: platform_block.urdf}}
joints:
  px: {{control: acceleration, acceleration: [1, 1]}}
  pz: {{control: {pz_control}, {pz_bound}}}
  tilt: {{control: acceleration, acceleration: [0, 0]}}
actuator_limits:
  lift: {{joints: [{lift_joint}], power: [-1000, 1000]}}
points:
  c: {{frame: block, surface_frame: {surface}, mu: 0.5}}
phases:
  - {{name: ride, contacts: [c], knots: 11, duration: [0.5, 0.5], friction: {{c: stick}}, position: {{pz: [-1, 1]}}}}
initial:
  position: {{px: 0, pz: 0, tilt: 0, bx: 0, bz: 0}}
  velocity: {{px: 0, pz: 0, tilt: 0, bx: 0, bz: 0}}
  acceleration: {{pz: 2}}
objective: [{{term: force, weight: 1.0e-6}}]
"""


def _platform_yaml(tmp_path, **fields):
    (tmp_path / "platform_block.urdf").write_text(URDF)
    values = {"pz_control": "acceleration", "pz_bound": "acceleration: [2, 2]", "lift_joint": "pz", "surface": "deck",
              **fields}
    f = tmp_path / "platform.yaml"
    f.write_text(PLATFORM_YAML.format(**values))
    return f


def test_a_schedule_with_a_contact_between_bodies_solves_and_passes_verify(tmp_path, capsys):
    """From a file, through the CLI: the block stuck on the deck accelerating at (1, 2) m/s^2; the written
    friction has the deck's axes, solution.json names the surface's frame."""
    import json

    from conftest import run_cli

    f = _platform_yaml(tmp_path)
    rc, out, err = run_cli(capsys, "solve", "--schedule", str(f), "--out", str(tmp_path / "o"), "--no-plot")
    assert rc == 0 and "verify      PASS" in out, out + err
    sol = json.loads((tmp_path / "o" / "solution.json").read_text())
    assert sol["surfaces"]["c"]["surface_frame"] == "deck"
    back = om.Trajectory.read(tmp_path / "o")
    assert back.forces["c"][5] == pytest.approx(M * (G + 2.0), rel=1e-6)
    assert back.tangential["c"][5, 0] == pytest.approx(M * 1.0, rel=1e-6)


def test_a_force_controlled_joint_is_driven_by_its_effort(tmp_path, capsys):
    """pz force-controlled with its effort fixed at (5 + 2) (g + 2) N: the platform and the block rise at 2 m/s^2
    (the motion follows from the effort), and the power limit holds at every knot (|F v| <= 1000 W)."""
    from conftest import run_cli

    F = (5.0 + M) * (G + 2.0)
    f = _platform_yaml(tmp_path, pz_control="effort", pz_bound=f"effort: [{F!r}, {F!r}]")
    f.write_text(f.read_text().replace("  acceleration: {pz: 2}\n", ""))
    rc, out, err = run_cli(capsys, "solve", "--schedule", str(f), "--out", str(tmp_path / "o"), "--no-plot")
    assert rc == 0 and "verify      PASS" in out, out + err
    back = om.Trajectory.read(tmp_path / "o")
    j = back.joints.index("pz")
    assert back.q[-1, j] == pytest.approx(0.5 * 2.0 * back.t[-1] ** 2, rel=1e-7)
    assert back.efforts["pz"] == pytest.approx(np.full(len(back.t), F), rel=1e-8)  # (IPOPT relaxes bounds by 1e-8)


@pytest.mark.parametrize("fields, words", [
    ({"surface": "dek"}, ["points.c.surface_frame", "no frame 'dek'", "deck"]),
    ({"surface": "block"}, ["points.c.surface_frame", "'block' is on the same body as 'block'"]),
    ({"lift_joint": "bx"}, ["actuator_limits.lift.joints[0]", "joint 'bx' has no actuator"]),
    ({"pz_bound": "acceleration: [2, 2], effort: [3, 1]"}, ["joints.pz.effort", "lower <= upper"]),
    ({"pz_control": "effort", "pz_bound": "acceleration: [2, 2]"}, ["joints.pz", "control: effort", "acceleration"]),
])
def test_a_bad_declaration_in_a_schedule_names_the_file_and_the_field(tmp_path, capsys, fields, words):
    from conftest import run_cli

    f = _platform_yaml(tmp_path, **fields)
    rc, out, err = run_cli(capsys, "solve", "--schedule", str(f), "--out", str(tmp_path / "o"), "--no-plot")
    assert rc == 2 and "Traceback" not in err, out + err
    assert str(f.name) in err and all(w in err for w in words), err
    assert not (tmp_path / "o").exists()


def test_a_bilateral_contact_pulls_where_a_unilateral_one_cannot(model):
    """The deck drops at 15 m/s^2 > g: a block resting on it would leave it (no solution that keeps it there); held
    bilaterally (declared: the surface may pull), it is pulled down by m (a - g) = 10.38 N, reported."""
    def drop(bilateral):
        prob = _problem(model, (0.0, -15.0, 0.0), "frictionless", mu=None, duration=0.3, knots=11)
        return prob.replace(contacts={"c": P.Contact("block", 0.0, (0.0, 0.0, 1.0), surface_frame="deck",
                                                     bilateral=bilateral)})

    assert not om.solve(drop(False)).success
    traj = om.solve(drop(True))
    assert traj.success, traj.info["status"]
    np.testing.assert_allclose(traj.forces["c"], M * (G - 15.0), rtol=1e-7)
    assert traj.info["bilateral"]["c"]["min_force_N"] == pytest.approx(M * (G - 15.0), rel=1e-7)
    rep = om.verify(traj)
    assert rep.ok, rep.verdict
    with pytest.raises(ScheduleError, match="bilateral"):
        P.Contact("block", 0.0, (0.0, 0.0, 1.0), mu=0.5, bilateral=True)


@pytest.mark.parametrize("patch, ok", [((-0.2, 0.05), True), ((-0.1, 0.05), False)])
def test_a_point_touches_only_its_patch_of_the_surface(model, patch, ok):
    """The block sliding back along the accelerating deck (as above) goes (a_x - mu g) T^2 / 2 = 0.137 m back: a
    patch reaching 0.2 m back holds it, one of 0.1 m cannot (no motion keeps it on the patch)."""
    prob = _problem(model, (6.0, 0.0, 0.0), P.Friction("slide", (-1.0, 0.0, 0.0)), mu=0.5, duration=0.5)
    prob = prob.replace(contacts={"c": P.Contact("block", 0.0, (0.0, 0.0, 1.0), 0.5, surface_frame="deck", along=patch)})
    traj = om.solve(prob)
    assert traj.success == ok, traj.info["status"]
    if ok:
        j = traj.joints
        assert traj.q[-1, j.index("bx")] - traj.q[-1, j.index("px")] == pytest.approx(-0.5 * (6.0 - 0.5 * G) * traj.t[-1] ** 2, rel=1e-6)
        rep = om.verify(traj)
        assert rep.ok, rep.verdict
