"""Contacts with friction on any plane, against closed forms (issue 25): a block on a slope, a block dropped
with a sideways velocity, a point in 3-D.

The model: a 2 kg block on two prismatic joints from the world, ``x`` (along world x) and ``z`` (world z), and,
for the 3-D case, ``y`` as well; the contact is the block's origin.  Gravity 9.81 m/s^2 along -z.  Each problem
has one phase of fixed duration (and a flight before it for the impacts), no controlled joint and a tiny force
term as its objective: the motion is the one the dynamics and the contact law give, so IPOPT's solution is the
physics, and the closed forms below are independent derivations (Newton's second law on an inclined plane;
Coulomb's law over an impact).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import ollie_mb as om
from ollie_mb import problem as P
from ollie_mb.errors import ScheduleError

G, M = 9.81, 2.0


def _block_urdf(axes: str) -> str:
    joints, parent = [], "world"
    for i, a in enumerate(axes):
        child = "body" if i == len(axes) - 1 else f"s{i}"
        vec = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[a]
        mass = M if child == "body" else 0.0
        inertia = 0.01 if child == "body" else 0.0
        joints.append(f'''  <link name="{child}"><inertial><mass value="{mass}"/><inertia ixx="{inertia}" ixy="0" ixz="0"
    iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial></link>
  <joint name="{a}" type="prismatic"><parent link="{parent}"/><child link="{child}"/><axis xyz="{vec}"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/></joint>''')
        parent = child
    return '<?xml version="1.0"?>\n<robot name="block">\n  <link name="world"/>\n' + "\n".join(joints) + "\n</robot>\n"


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    path = tmp_path_factory.mktemp("block") / "block.urdf"
    path.write_text(_block_urdf("xz"))
    return om.load_model(path)


@pytest.fixture(scope="module")
def spatial(tmp_path_factory):
    path = tmp_path_factory.mktemp("block3") / "block3.urdf"
    path.write_text(_block_urdf("xyz"))
    return om.load_model(path)


def _slope(theta):
    """The normal of a slope rising along +x at angle theta, and the direction down it."""
    return (-math.sin(theta), 0.0, math.cos(theta)), (-math.cos(theta), 0.0, -math.sin(theta))


def _on_slope(model, theta, mu, friction, duration=1.0, knots=21):
    n, _ = _slope(theta)
    return P.HybridProblem(
        model=model, name="block", contacts={"c": P.Contact("body", 0.0, n, mu)},
        phases=(P.Phase("on", ("c",), knots, duration=(duration, duration), friction={"c": friction}),),
        initial=P.Boundary(position={j: 0.0 for j in model.joint_names}, velocity={j: 0.0 for j in model.joint_names}),
        terms=(P.Term("force", 1e-6),))


# ------------------------------------------------------------------------------------------- a block on a slope
@pytest.mark.parametrize("theta, mu", [(0.3, 0.5), (0.46, 0.5), (0.2, 0.21)])
def test_a_block_sticks_on_a_slope_no_steeper_than_its_friction_angle(planar, theta, mu):
    """tan(theta) <= mu: it stays, held by f_t = m g sin(theta) along the slope and f_n = m g cos(theta)."""
    assert math.tan(theta) <= mu
    traj = om.solve(_on_slope(planar, theta, mu, "stick"))
    assert traj.success, traj.info["status"]
    assert np.abs(traj.q).max() < 1e-9 and np.abs(traj.v).max() < 1e-9
    k = len(traj.t) // 2
    assert traj.forces["c"][k] == pytest.approx(M * G * math.cos(theta), rel=1e-6)
    # the kept tangent points up the slope (from world x): the force holds the block against gravity
    assert traj.tangential["c"][k, 0] == pytest.approx(M * G * math.sin(theta), rel=1e-6)
    assert traj.info["friction"]["c"]["max_cone_use"] == pytest.approx(math.tan(theta) / mu, rel=1e-5)


@pytest.mark.parametrize("theta, mu", [(0.6, 0.5), (0.3, 0.2)])
def test_a_block_cannot_stick_on_a_slope_steeper_than_its_friction_angle(planar, theta, mu):
    assert math.tan(theta) > mu
    traj = om.solve(_on_slope(planar, theta, mu, "stick"))
    assert not traj.success and traj.info["status"] in ("Infeasible_Problem_Detected", "Restoration_Failed")


@pytest.mark.parametrize("theta, mu", [(0.6, 0.5), (0.5, 0.1), (0.4, 0.0)])
def test_a_block_slides_down_a_slope_at_g_sin_minus_mu_cos(planar, theta, mu):
    """a = g (sin(theta) - mu cos(theta)) down the slope: after T s it has gone a T^2 / 2 (the trapezoidal rule
    integrates a constant acceleration exactly)."""
    _, down = _slope(theta)
    T = 1.0
    traj = om.solve(_on_slope(planar, theta, mu, P.Friction("slide", down), duration=T))
    assert traj.success, traj.info["status"]
    x, z = traj.q[-1]
    a = G * (math.sin(theta) - mu * math.cos(theta))
    assert x * down[0] + z * down[2] == pytest.approx(0.5 * a * T * T, rel=1e-7)
    assert x * math.sin(theta) - z * math.cos(theta) == pytest.approx(0.0, abs=1e-9)  # on the plane
    k = len(traj.t) // 2
    assert traj.forces["c"][k] == pytest.approx(M * G * math.cos(theta), rel=1e-7)
    assert traj.tangential["c"][k, 0] == pytest.approx(mu * M * G * math.cos(theta), rel=1e-7)  # up the slope


def test_a_frictionless_slope_is_the_slide_with_mu_zero(planar):
    """A tilted surface without friction: the force is normal, a = g sin(theta)."""
    theta = 0.35
    traj = om.solve(_on_slope(planar, theta, None, "frictionless"))
    _, down = _slope(theta)
    x, z = traj.q[-1]
    assert traj.success and x * down[0] + z * down[2] == pytest.approx(0.5 * G * math.sin(theta), rel=1e-7)
    assert not traj.tangential


def test_the_friction_forces_are_written_and_read_back(planar, tmp_path):
    traj = om.solve(_on_slope(planar, 0.3, 0.5, "stick"))
    back = om.Trajectory.read(traj.write(tmp_path / "o"))
    assert (tmp_path / "o" / "friction.csv").read_text().splitlines()[0] == "t,phase,Rt_c"
    assert np.allclose(back.tangential["c"], traj.tangential["c"])
    assert back.info["surfaces"]["c"]["mu"] == 0.5 and len(back.info["surfaces"]["c"]["tangents"]) == 1


# ---------------------------------------------------------------------------------------- impacts with friction
def _drop(model, mu, friction, vx0, T=0.3, after=0.05):
    """Falls T s from rest along z with vx0 along x onto the ground z = 0 (touching at t = T with
    v_z = -g T), a plastic impact (Newton, e = 0) into a phase with ``friction``."""
    return P.HybridProblem(
        model=model, name="drop", contacts={"c": P.Contact("body", 0.0, (0.0, 0.0, 1.0), mu)},
        phases=(P.Phase("fall", (), 11, duration=(T, T), clearance=()),
                P.Phase("land", ("c",), 11, duration=(after, after), friction={"c": friction})),
        events=(P.Event("land", impact=P.Impact("c", "newton", 0.0)),),
        initial=P.Boundary(position={"x": 0.0, "z": 0.5 * G * T * T}, velocity={"x": vx0, "z": 0.0}),
        terms=(P.Term("force", 1e-6),))


def test_a_sliding_impact_takes_the_cones_edge_tangential_impulse(planar):
    """Coulomb over the impact: normal impulse m g T stops the fall; the tangential one, mu times it against the
    sliding, takes mu g T off the sideways velocity."""
    mu, vx0, T = 0.5, 3.0, 0.3
    traj = om.solve(_drop(planar, mu, P.Friction("slide", (1.0, 0.0, 0.0)), vx0, T))
    assert traj.success, traj.info["status"]
    tr = traj.info["transitions"][0]
    k = tr["knot"]
    assert tr["impulses"]["c"] == pytest.approx(M * G * T, rel=1e-7)
    assert traj.v[k, 0] == pytest.approx(vx0 - mu * G * T, rel=1e-7) and abs(traj.v[k, 1]) < 1e-9


@pytest.mark.parametrize("vx0, sticks", [(1.0, True), (1.4, True), (1.5, False), (2.0, False)])
def test_an_impact_that_ends_in_sticking_needs_its_impulse_inside_the_cone(planar, vx0, sticks):
    """Sticking after the impact takes a tangential impulse m vx0; the cone allows mu m g T (1.4715 N s / m)."""
    mu, T = 0.5, 0.3
    traj = om.solve(_drop(planar, mu, "stick", vx0, T))
    assert traj.success == sticks, (vx0, traj.info["status"])
    if sticks:
        k = traj.info["transitions"][0]["knot"]
        assert np.abs(traj.v[k]).max() < 1e-9


# ---------------------------------------------------------------------------------------------------- in 3-D
def test_a_point_in_3d_sticks_inside_the_pyramid_and_its_tangents_are_both_kept(spatial):
    """On a slope in 3-D the point can move along two tangents: both are kept, and the 8-face inscribed pyramid
    holds the block where tan(theta) <= mu cos(pi / 8) and not far beyond the cone."""
    prob = _on_slope(spatial, 0.3, 0.5, "stick")
    from ollie_mb.transcription.formulation import build_nlp

    nlp = build_nlp(prob)
    assert nlp.surfaces["c"].tangents.shape == (3, 2)
    assert om.solve(prob).success
    assert math.tan(0.455) > 0.5 * math.cos(math.pi / 8)  # outside the pyramid (inside the cone): not held
    assert not om.solve(_on_slope(spatial, 0.455, 0.5, "stick")).success
    with pytest.raises(ScheduleError, match="slide is transcribed where the point moves along one direction"):
        om.solve(_on_slope(spatial, 0.6, 0.5, P.Friction("slide", (-1.0, 0.0, 0.0))))


# --------------------------------------------------------------------------- what it changes, and what it does not
def test_the_general_surface_rows_reduce_to_the_horizontal_grounds(monkeypatch):
    """The shipped ollie transcribed through the tilted-surface code with its normal +z (forced, not the
    shortcut for horizontal ground) is the same function: the general rows are the old rows for n = +z."""
    from nlp_compare import same_function

    from ollie_mb.transcription.formulation import build_nlp
    from ollie_mb.transcription.surfaces import Surface

    sch = om.load_schedule(None, {"knots": 6})
    plain = build_nlp(sch)
    monkeypatch.setattr(Surface, "__post_init__", lambda self: object.__setattr__(self, "vertical", False), raising=False)
    general = build_nlp(sch)
    assert any("contact" in lab for lab in general.g_labels) and same_function(plain, general, rtol=1e-12)


def test_bad_contact_declarations_are_refused(planar):
    with pytest.raises(ScheduleError, match=r"mu: expected a friction coefficient >= 0; found -0.1"):
        P.Contact("body", 0.0, (0, 0, 1), -0.1)
    with pytest.raises(ScheduleError, match=r"normal: expected a non-zero 3-vector; found \(0, 0, 0\)"):
        P.Contact("body", 0.0, (0, 0, 0))
    with pytest.raises(ScheduleError, match="slide: expected a direction"):
        P.Friction("slide")
    with pytest.raises(ScheduleError, match="stick needs the contact's friction coefficient"):
        _on_slope(planar, 0.3, None, "stick")
    with pytest.raises(ScheduleError, match="is along the surface's normal"):
        _on_slope(planar, 0.0, 0.5, P.Friction("slide", (0.0, 0.0, 1.0)))
    with pytest.raises(ScheduleError, match="friction is transcribed for the trapezoidal rule"):
        _on_slope(planar, 0.3, 0.5, "stick").replace(rule="euler")


BLOCK_YAML = """
name: block
model: {{path: block.urdf}}
points:
  c: {{frame: body, normal: {normal}, mu: {mu}}}
phases:
  - {{name: rest, contacts: [c], knots: 11, duration: [1, 1], friction: {{{friction}}}}}
initial: {{position: {{x: 0, z: 0}}, velocity: {{x: 0, z: 0}}}}
objective: [{{term: force, weight: 1.0e-6}}]
"""


@pytest.mark.parametrize("fields, words", [
    ({"mu": -0.2}, ["points.c.mu", "expected a number >= 0", "found -0.2"]),
    ({"normal": "[0, 0, 0]"}, ["points.c.normal", "non-zero length"]),
    ({"friction": "d: stick"}, ["phases[0].friction.d", "'d' is not a contact of the phase"]),
    ({"mu": "null", "friction": "c: stick"}, ["phases[0].friction.c", "stick needs a friction coefficient", "points.c.mu"]),
    ({"friction": "c: {slide: [0, 0, 0]}"}, ["phases[0].friction.c", "non-zero length"]),
    ({"friction": "c: roll"}, ["phases[0].friction.c", "roll"]),
])
def test_a_bad_friction_declaration_in_a_schedule_names_the_file_and_the_field(tmp_path, capsys, fields, words):
    from conftest import run_cli

    (tmp_path / "block.urdf").write_text(_block_urdf("xz"))
    values = {"normal": "[-0.3, 0, 1]", "mu": 0.5, "friction": "c: stick", **fields}
    f = tmp_path / "block.yaml"
    f.write_text(BLOCK_YAML.format(**values))
    rc, out, err = run_cli(capsys, "solve", "--schedule", str(f), "--out", str(tmp_path / "o"), "--no-plot")
    assert rc == 2 and "Traceback" not in err and str(f) in err, err
    for w in words:
        assert w in err, (w, err)
    assert not (tmp_path / "o").exists()


def test_a_schedule_with_friction_solves_and_passes_verify(tmp_path, capsys):
    """From a file, through the CLI: the block sticks on a slope of tan = 0.3 < mu, and the re-simulation with
    the same law (its force in the cone) agrees."""
    from conftest import run_cli

    (tmp_path / "block.urdf").write_text(_block_urdf("xz"))
    f = tmp_path / "block.yaml"
    f.write_text(BLOCK_YAML.format(normal="[-0.3, 0, 1]", mu=0.5, friction="c: stick"))
    rc, out, err = run_cli(capsys, "solve", "--schedule", str(f), "--out", str(tmp_path / "o"), "--no-plot")
    assert rc == 0 and "verify      PASS" in out, out + err
    back = om.Trajectory.read(tmp_path / "o")
    assert back.info["verify"]["ok"] and back.tangential["c"].shape == (11, 1)
    assert om.verify(back).ok  # from the folder too


# ------------------------------------------------------------------------------------------ verify's judgement
@pytest.mark.parametrize("case", ["stick", "stick in 3-D", "slide", "tilted frictionless", "impact, slide after",
                                  "impact, stick after"])
def test_verify_re_simulates_friction_and_tilted_surfaces_with_the_same_law(planar, spatial, case):
    prob = {
        "stick": lambda: _on_slope(planar, 0.3, 0.5, "stick"),
        "stick in 3-D": lambda: _on_slope(spatial, 0.3, 0.5, "stick"),
        "slide": lambda: _on_slope(planar, 0.6, 0.5, P.Friction("slide", _slope(0.6)[1])),
        "tilted frictionless": lambda: _on_slope(planar, 0.35, None, "frictionless"),
        "impact, slide after": lambda: _drop(planar, 0.5, P.Friction("slide", (1.0, 0.0, 0.0)), 3.0),
        "impact, stick after": lambda: _drop(planar, 0.5, "stick", 1.0),
    }[case]()
    traj = om.solve(prob)
    rep = om.verify(traj)
    assert traj.success and rep.ok, rep.verdict


def test_verify_fails_a_stuck_point_whose_force_leaves_the_cone(planar):
    """The plan of a block held on a slope of tan 0.309 with mu 0.5, judged with mu 0.25: it would slide."""
    prob = _on_slope(planar, 0.3, 0.5, "stick")
    traj = om.solve(prob)
    weaker = prob.replace(contacts={"c": P.Contact("body", 0.0, _slope(0.3)[0], 0.25)})
    rep = om.verify(traj, weaker)
    assert not rep.ok and "sticks with a force outside its friction cone" in rep.verdict and "it would slide" in rep.verdict


def test_verify_fails_an_impact_whose_sticking_needs_more_than_the_cone(planar):
    """A drop that sticks at vx0 = 1 m/s (mu 0.5: the cone allows 1.47 m/s), judged with mu 0.3 (0.88 m/s)."""
    prob = _drop(planar, 0.5, "stick", 1.0)
    traj = om.solve(prob)
    weaker = prob.replace(contacts={"c": P.Contact("body", 0.0, (0.0, 0.0, 1.0), 0.3)})
    rep = om.verify(traj, weaker)
    assert not rep.ok and "outside its friction cone (mu x normal" in rep.verdict


# ------------------------------------------------------------------------------------------ the forward hopper
HOPPER = Path(__file__).resolve().parent.parent / "experiments" / "friction" / "hopper_forward.yaml"


def test_the_forward_hopper_needs_friction_to_jump_forwards():
    """experiments/friction/hopper_forward.yaml: the foot lands 0.3 m on with mu = 0.8 (verify PASS, the motors
    giving no impulse at the landing); with mu = 0 nothing can push it forwards (horizontal momentum is
    conserved from rest), so there is no solution."""
    traj = om.solve(om.load_schedule(HOPPER, {"knots": 12}))
    assert traj.success and om.verify(traj).ok
    landing = traj.info["transitions"][-1]
    assert all(abs(a["impulse"]) < 1e-6 for a in landing["actuators"].values())  # free: no motor impulse
    assert landing["contacts"]["foot"]["tangential_impulse_Ns"]  # the ground stops the foot's sliding
    assert not om.solve(om.load_schedule(HOPPER, {"knots": 12, "mu": 0.0})).success


# ------------------------------------------------------------------------------------------- a rolling wheel
DISC_M, DISC_I, DISC_R = 2.0, 0.01, 0.1  # kg, kg m^2 (about its axle), m: I / (m r^2) = 1/2, a uniform disc


@pytest.fixture(scope="module")
def disc(tmp_path_factory):
    """A disc free in x and z with a revolute axle ``spin`` about y; its frame is its centre, on its link."""
    zero = '<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>'
    limit = '<limit lower="-1000" upper="1000" effort="0" velocity="1000"/>'
    urdf = f"""<?xml version="1.0"?>
<robot name="disc">
  <link name="world"/><link name="s0">{zero}</link><link name="s1">{zero}</link>
  <joint name="x" type="prismatic"><parent link="world"/><child link="s0"/><axis xyz="1 0 0"/>{limit}</joint>
  <joint name="z" type="prismatic"><parent link="s0"/><child link="s1"/><axis xyz="0 0 1"/>{limit}</joint>
  <link name="wheel"><inertial><mass value="{DISC_M}"/><inertia ixx="{DISC_I}" ixy="0" ixz="0" iyy="{DISC_I}" iyz="0"
    izz="{DISC_I}"/></inertial></link>
  <joint name="spin" type="revolute"><parent link="s1"/><child link="wheel"/><axis xyz="0 1 0"/>{limit}</joint>
</robot>"""
    path = tmp_path_factory.mktemp("disc") / "disc.urdf"
    path.write_text(urdf)
    return om.load_model(path)


def _disc_on_slope(model, theta, mu, friction):
    n, _ = _slope(theta)
    return P.HybridProblem(
        model=model, name="disc", contacts={"c": P.Contact("wheel", 0.0, n, mu, radius=DISC_R)},
        phases=(P.Phase("roll", ("c",), 21, duration=(1.0, 1.0), friction={"c": friction}),),
        initial=P.Boundary(position={"x": DISC_R * n[0], "z": DISC_R * n[2], "spin": 0.0},
                           velocity={"x": 0.0, "z": 0.0, "spin": 0.0}),
        terms=(P.Term("force", 1e-6),))


def _down_slope(traj, theta):
    n, down = _slope(theta)
    x, z, _ = traj.q[-1]
    return (x - DISC_R * n[0]) * down[0] + (z - DISC_R * n[2]) * down[2]


def test_a_disc_rolls_down_a_slope_at_g_sin_over_one_plus_i_over_m_r2(disc):
    """Rolling without slipping (stick at the wheel's lowest point): a = g sin(theta) / (1 + I / (m r^2)), its
    angle turning by the distance over r; verify re-simulates the rolling."""
    theta = 0.3
    traj = om.solve(_disc_on_slope(disc, theta, 0.8, "stick"))
    assert traj.success and om.verify(traj).ok
    s = _down_slope(traj, theta)
    assert s == pytest.approx(0.5 * G * math.sin(theta) / (1 + DISC_I / (DISC_M * DISC_R ** 2)), rel=1e-7)
    assert abs(traj.q[-1, 2]) == pytest.approx(s / DISC_R, rel=1e-7)


def test_a_disc_slips_where_friction_cannot_make_it_roll(disc):
    """It rolls iff tan(theta) <= mu (1 + m r^2 / I) (= 3 mu here); beyond, sliding: the centre accelerates at
    g (sin - mu cos) and the friction torque mu m g cos(theta) r spins it up at that over I."""
    theta, mu = 0.6, 0.1
    assert math.tan(theta) > mu * (1 + DISC_M * DISC_R ** 2 / DISC_I)
    assert not om.solve(_disc_on_slope(disc, theta, mu, "stick")).success
    traj = om.solve(_disc_on_slope(disc, theta, mu, P.Friction("slide", _slope(theta)[1])))
    assert traj.success and om.verify(traj).ok
    assert _down_slope(traj, theta) == pytest.approx(0.5 * G * (math.sin(theta) - mu * math.cos(theta)), rel=1e-7)
    assert abs(traj.q[-1, 2]) == pytest.approx(0.5 * mu * DISC_M * G * math.cos(theta) * DISC_R / DISC_I, rel=1e-7)


def test_a_negative_radius_is_refused():
    with pytest.raises(ScheduleError, match=r"radius: expected a wheel radius >= 0 m; found -0.1"):
        P.Contact("wheel", 0.0, radius=-0.1)


def test_the_ollie_on_massless_rolling_wheels_is_the_papers_ollie():
    """experiments/friction/ollie_wheels.yaml: the skateboard with its wheels as bodies (skateboard_wheels.urdf.xacro,
    which includes the paper's xacro unchanged) rolling without slipping; with wheels of 1e-6 kg the optimum is
    ollie.yaml's within 1e-5 (the limit of rolling wheels without mass is the paper's sliding point wheels).
    20 knots per phase (at 10 the two land in different local optima, 165.4 and 185.6; from 20 on they agree)."""
    from ollie_mb.resources import default_schedule

    wheels = om.solve(om.load_schedule(HOPPER.parent / "ollie_wheels.yaml", {"knots": 20}))
    plain = om.solve(om.load_schedule(default_schedule(), {"knots": 20}))
    assert wheels.success and plain.success
    assert wheels.joints == ["x", "y", "phi", "theta", "wheel_back", "wheel_front"]
    assert wheels.info["objective"] == pytest.approx(plain.info["objective"], rel=1e-5)
    assert wheels.info["report"]["kickoff"] == pytest.approx(plain.info["report"]["kickoff"], rel=1e-5)


def test_the_viewer_draws_the_whole_contact_force(planar, tmp_path):
    """Meshcat's arrow of a contact with friction on a slope is the whole force, normal and tangential: for the
    block held on the slope it points straight up (it balances gravity), from the point on the slope."""
    from ollie_mb.view import Scene

    traj = om.solve(_on_slope(planar, 0.3, 0.5, "stick"))
    back = om.Trajectory.read(traj.write(tmp_path / "o"))
    scene = Scene([back])
    items = {(p, k): v for p, k, v in scene.items(0.5)}
    M = next(v for (p, k), v in items.items() if p.endswith("/force/c") and k == "transform")
    z = np.asarray(M)[:3, 2]  # the arrow's axis
    assert z == pytest.approx([0.0, 0.0, 1.0], abs=1e-6)
    length = next(v for (p, k), v in items.items() if p.endswith("/force/c/shaft") and k == "scale")[2]
    from ollie_mb.view.scene import FORCE_SCALE

    assert length == pytest.approx(M_ := 2.0 * 9.81 * FORCE_SCALE, rel=1e-6)


def _bounce(model, mu, friction, vx0, e=0.5, T=0.3):
    """Dropped as in :func:`_drop`, but it bounces (restitution e) into a flight: the impact's own friction."""
    return P.HybridProblem(
        model=model, name="bounce", contacts={"c": P.Contact("body", 0.0, (0.0, 0.0, 1.0), mu)},
        phases=(P.Phase("fall", (), 11, duration=(T, T), clearance=()),
                P.Phase("up", (), 11, duration=(0.05, 0.05), clearance=())),
        events=(P.Event("up", impact=P.Impact("c", "newton", e, friction=friction)),),
        initial=P.Boundary(position={"x": 0.0, "z": 0.5 * G * T * T}, velocity={"x": vx0, "z": 0.0}),
        terms=(P.Term("force", 1e-6),))


def test_a_bouncing_impact_takes_its_declared_friction(planar):
    """A point that strikes and leaves (restitution 0.5): sliding through the impact, its sideways velocity
    drops by mu (1 + e) g T; sticking, it stops sideways where m vx0 <= mu (1 + e) m g T, and not beyond."""
    mu, e, T = 0.5, 0.5, 0.3
    traj = om.solve(_bounce(planar, mu, P.Friction("slide", (1.0, 0.0, 0.0)), 3.0, e, T))
    k = traj.info["transitions"][0]["knot"]
    assert traj.success and om.verify(traj).ok
    assert traj.v[k, 0] == pytest.approx(3.0 - mu * (1 + e) * G * T, rel=1e-7)
    assert traj.v[k, 1] == pytest.approx(e * G * T, rel=1e-7)
    assert mu * (1 + e) * G * T == pytest.approx(2.207, abs=1e-3)
    stuck = om.solve(_bounce(planar, mu, "stick", 2.0, e, T))
    assert stuck.success and om.verify(stuck).ok and abs(stuck.v[k, 0]) < 1e-9
    assert not om.solve(_bounce(planar, mu, "stick", 2.4, e, T)).success


def test_a_sliding_impact_cannot_push_the_point_along_its_slip(planar):
    """Coulomb's impulse opposes the slip: a block moving along +x that is declared to slide along -x through
    its bounce would have its friction impulse push it on, to vx0 + mu (1 + e) g T (this solved, and verify passed
    it, on the ollie's tail: a tail sliding backwards declared sliding forwards).  The striking point's velocity
    along d must be >= 0 before the impact and after it (it leaves): no solution; and verify flags a plan whose
    declared direction is against the point's motion."""
    mu, e, T = 0.5, 0.5, 0.3
    wrong = om.solve(_bounce(planar, mu, P.Friction("slide", (-1.0, 0.0, 0.0)), 3.0, e, T))
    assert not wrong.success
    right = om.solve(_bounce(planar, mu, P.Friction("slide", (1.0, 0.0, 0.0)), 3.0, e, T))
    assert right.success
    rep = om.verify(right)
    assert rep.ok and rep.impacts[0]["sliding_velocity_m_s"]["before"] == pytest.approx(3.0, rel=1e-9)
    flipped = _bounce(planar, mu, P.Friction("slide", (-1.0, 0.0, 0.0)), 3.0, e, T)
    from ollie_mb.verify import verify_trajectory

    bad = verify_trajectory(right, problem=flipped)
    assert not bad.ok
    assert any("slides against its declared direction [-1.0, 0.0, 0.0] before the impact (-3 m/s)" in p
               for p in bad.problems), bad.problems


def test_a_cart_on_two_rolling_wheels_coasts(tmp_path):
    """A 5 kg board free in x, z and pitch on two wheels (0.1 kg, r = 0.0275 m, turning on the board's axles)
    rolling at 1 m/s: nothing pushes it, so it coasts (x = 1 m after 1 s), its wheels turning at -v / r about
    their axles (about -y), with no friction force; verify re-simulates it."""
    r, mw = 0.0275, 0.1
    Iw = mw * r * r / 2
    zero = '<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>'
    lim = '<limit lower="-1000" upper="1000" effort="0" velocity="1000"/>'
    wheel = lambda n, x: (f'<link name="{n}"><inertial><mass value="{mw}"/><inertia ixx="{Iw}" ixy="0" ixz="0" '
                          f'iyy="{Iw}" iyz="0" izz="{Iw}"/></inertial></link><joint name="spin_{n}" type="revolute">'
                          f'<parent link="board"/><child link="{n}"/><origin xyz="{x} 0 0"/><axis xyz="0 -1 0"/>{lim}</joint>')
    urdf = (f'<?xml version="1.0"?><robot name="cart"><link name="world"/><link name="s0">{zero}</link>'
            f'<joint name="x" type="prismatic"><parent link="world"/><child link="s0"/><axis xyz="1 0 0"/>{lim}</joint>'
            f'<link name="s1">{zero}</link><joint name="z" type="prismatic"><parent link="s0"/><child link="s1"/>'
            f'<axis xyz="0 0 1"/>{lim}</joint><link name="board"><inertial><mass value="5"/><inertia ixx="0.1" ixy="0" '
            f'ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link><joint name="phi" type="revolute"><parent '
            f'link="s1"/><child link="board"/><axis xyz="0 -1 0"/>{lim}</joint>{wheel("back", -0.25)}'
            f'{wheel("front", 0.25)}</robot>')
    (tmp_path / "cart.urdf").write_text(urdf)
    model = om.load_model(tmp_path / "cart.urdf")
    prob = P.HybridProblem(
        model=model, name="cart",
        contacts={c: P.Contact(c, 0.0, (0.0, 0.0, 1.0), 0.8, radius=r) for c in ("back", "front")},
        phases=(P.Phase("roll", ("back", "front"), 21, duration=(1.0, 1.0), friction={"back": "stick", "front": "stick"}),),
        initial=P.Boundary(position={"x": 0.0, "z": r, "phi": 0.0, "spin_back": 0.0, "spin_front": 0.0},
                           velocity={"x": 1.0, "z": 0.0, "phi": 0.0, "spin_back": -1.0 / r, "spin_front": -1.0 / r}),
        terms=(P.Term("force", 1e-6),))
    traj = om.solve(prob)
    assert traj.success and om.verify(traj).ok
    assert traj.q[-1, 0] == pytest.approx(1.0, rel=1e-9) and traj.v[-1, 0] == pytest.approx(1.0, rel=1e-9)
    assert traj.v[-1, 3] == pytest.approx(-1.0 / r, rel=1e-9)
    assert np.abs(traj.tangential["back"]).max() < 1e-9 and np.abs(traj.tangential["front"]).max() < 1e-9
    # with the wrong spin the start is not rolling: refused, naming the point
    bad = prob.replace(initial=P.Boundary(position=prob.initial.position,
                                          velocity={**prob.initial.velocity, "spin_back": 1.0 / r}))
    with pytest.raises(ScheduleError, match="gives point 'back' \\+2 m/s where phase 'roll' holds it at rest along the surface"):
        om.solve(bad)


def test_the_motor_ollie_with_friction_at_the_tail_strike():
    """experiments/friction/ollie_tail_friction.yaml at its defaults (the tail on concrete, mu 0.5, sliding
    backwards through the strike; no motor impulse): solved and verified, the tail's tangential impulse on the
    cone's edge (mu times the normal one, along +x against the slip), and the tip moving along -x before and
    after the strike."""
    from pathlib import Path

    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import solve
    from ollie_mb.verify import verify_trajectory

    sch = load_schedule(Path(__file__).resolve().parent.parent / "experiments" / "friction" / "ollie_tail_friction.yaml")
    traj = solve(sch)
    assert traj.info["success"], traj.info["status"]
    rep = verify_trajectory(traj)
    assert rep.ok, rep.verdict
    tr = next(t for t in traj.info["transitions"] if t.get("touchdown") == "tail")
    pn = tr["impulses"]["tail"]
    pt = np.asarray(tr["contacts"]["tail"]["tangential_impulse_Ns"])
    assert pn > 0 and np.linalg.norm(pt) == pytest.approx(0.5 * pn, rel=1e-6)
    imp = next(i for i in rep.impacts if i["phase"] == "flight")
    assert imp["sliding_velocity_m_s"]["before"] >= 0 and imp["sliding_velocity_m_s"]["after"] > 0
    assert all(abs(a["impulse"]) < 1e-9 for t in traj.info["transitions"] for a in (t.get("actuators") or {}).values())
