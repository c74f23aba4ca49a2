"""Design variables (ollie_mb.design): the symbolic model with a design vector p against
numeric Pinocchio of the URDF regenerated at p, the refusal of dependencies no
polynomial represents, and a coarse co-design solve against re-solving at its optimum."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from ollie_mb.design import DesignVariable, model_at, parse_locator, read_urdf_number, with_design
from ollie_mb.errors import ModelError
from ollie_mb.model import load_model

TOL = 1e-10


def _robots_dir() -> Path:
    dist = importlib.metadata.distribution("example-robot-data")
    return Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))


def _compare(model_d, frames, rng, n_designs=3, n_states=3):
    """Symbolic functions bound to random designs == numeric Pinocchio of the regenerated URDF."""
    sym = model_d.symbolic(frames)
    dm = model_d.design
    worst = 0.0
    for _ in range(n_designs):
        p = rng.uniform(dm.lower, dm.upper)
        num = model_at(model_d, dict(zip(dm.names, p))).pinocchio
        sb = sym.bind(ca.DM(p))
        for _ in range(n_states):
            q = rng.uniform(-1.5, 1.5, num.nq)
            v = rng.uniform(-2, 2, num.nv)
            d = num.createData()
            M = pin.crba(num, d, q)
            M = np.triu(M) + np.triu(M, 1).T
            b = pin.nonLinearEffects(num, num.createData(), q, v)
            d = num.createData()
            pin.computeJointJacobians(num, d, q)
            pin.framesForwardKinematics(num, d, q)
            pairs = [(np.asarray(sb.M(q)), M, "M"), (np.asarray(sb.b(q, v)).ravel(), b, "b")]
            for f in frames:
                fid = num.getFrameId(f)
                pairs.append((np.asarray(sb.position(f)(q)).ravel(), d.oMf[fid].translation, f"position of {f}"))
                pairs.append((np.asarray(sb.jacobian(f)(q)), pin.getFrameJacobian(num, d, fid, pin.LOCAL_WORLD_ALIGNED),
                              f"Jacobian of {f}"))
            for got, want, what in pairs:
                scale = max(1.0, float(np.abs(want).max()))
                err = float(np.abs(got - want).max()) / scale
                worst = max(worst, err)
                assert err < TOL, f"{what} at design {dict(zip(dm.names, p))}: error {err:.3g}"
    return worst


def test_skateboard_design_matches_regenerated_urdf():
    model = load_model("skateboard.urdf.xacro")
    md = with_design(model, [DesignVariable("L", 0.35, 0.6, 0.5), DesignVariable("w", 0.10, 0.25, 0.16),
                             DesignVariable("m_b", 3.0, 8.0, 5.0), DesignVariable("H", 0.6, 1.0, 0.85)])
    # the deck inertia m_b (L + 2 w)^2 / 12 is cubic: found as such, not approximated
    assert max(md.design.degrees.values()) == 3
    _compare(md, ["tail_tip", "nose_tip", "front_axle", "back_axle", "rider"], np.random.default_rng(7))


def test_a_quantity_zero_up_to_round_off_is_no_obstacle():
    """The rider model's wheelbase moves two equal truck masses symmetrically: the board's Ixz is zero up to
    round-off (~1e-18) at every wheelbase, which no polynomial matches to 1e-12 of its own size; judged against
    the model's magnitudes it is the zero polynomial, and the symbolic model matches the regenerated URDF."""
    model = load_model("skateboard_rider.urdf.xacro")
    md = with_design(model, [DesignVariable("l_wb", 0.30, 0.55, 0.444)])
    _compare(md, ["tail_tip", "front_axle", "back_axle", "ollie_point"], np.random.default_rng(3), n_designs=2, n_states=2)


def test_design_changes_the_model():
    """Not a vacuous comparison: the mass matrix moves with the design."""
    model = load_model("skateboard.urdf.xacro")
    md = with_design(model, [DesignVariable("w", 0.10, 0.25, 0.16)])
    sym = md.symbolic(["tail_tip"])
    q = np.array([0.0, 0.1, 0.2, 1.5])
    M1 = np.asarray(sym.bind(ca.DM([0.10])).M(q))
    M2 = np.asarray(sym.bind(ca.DM([0.25])).M(q))
    assert abs(M1[2, 2] - M2[2, 2]) > 0.05
    # start-bound functions equal the fixed model's
    np.testing.assert_allclose(np.asarray(sym.M(q)), np.asarray(model.symbolic().M(q)), atol=1e-12)


def test_example_robot_data_ur5_length_and_mass():
    """UR5 (plain URDF): the upper-arm length (elbow joint origin z) and the forearm mass free."""
    path = _robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"
    model = load_model(path)
    locs = {"upper_arm": parse_locator("joint elbow_joint origin z"), "forearm_mass": parse_locator("link forearm_link mass")}
    start = {k: read_urdf_number(model.urdf, loc, str(path)) for k, loc in locs.items()}
    md = with_design(model, [DesignVariable("upper_arm", 0.3, 0.55, start["upper_arm"], locs["upper_arm"]),
                             DesignVariable("forearm_mass", 1.0, 4.0, start["forearm_mass"], locs["forearm_mass"])])
    _compare(md, ["tool0", "wrist_2_link", "elbow_joint"], np.random.default_rng(3))


def test_non_polynomial_dependency_is_refused(tmp_path):
    """An angle in an rpy enters the rotation through cos/sin: refused, naming the element and argument."""
    xacro = tmp_path / "tilt.urdf.xacro"
    xacro.write_text("""<?xml version="1.0"?>
<robot name="tilt" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="tilt" default="0.3"/>
  <link name="base"/>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="arm"/><origin xyz="0 0 0.5" rpy="0 $(arg tilt) 0"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
</robot>
""")
    model = load_model(xacro)
    with pytest.raises(ModelError) as err:
        with_design(model, [DesignVariable("tilt", 0.0, 1.0, 0.3)])
    msg = str(err.value)
    assert "joint 'hinge'" in msg and "rotation" in msg and "tilt" in msg and str(xacro) in msg


def _codesign_schedule(tmp_path, repo, design: str, knots: int, extra: str = "") -> Path:
    text = (repo / "experiments" / "schedules" / "ollie_max.yaml").read_text()
    text = text.replace("knots: 100 ", f"knots: {knots} ")
    path = tmp_path / "codesign.yaml"
    path.write_text(text + "\ndesign:\n" + design + extra)
    return path


def test_coarse_codesign_interior_optimum_and_fixed_resolve(tmp_path, repo):
    """w free in [0.10, 0.25]: an interior optimum; the fixed-w solve at it reproduces the objective.

    (20 knots per phase: on 10 the problem has several local optima per w, and a cold
    re-solve may land in another one.)"""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import Solver

    path = _codesign_schedule(tmp_path, repo, "  w: {bounds: [0.10, 0.25], start: 0.16}\n", 20)
    sch = load_schedule(path)
    traj = Solver.create(sch).run()
    assert traj.success, traj.info
    w = traj.info["design"]["values"]["w"]
    assert 0.10 + 1e-3 < w < 0.25 - 1e-3 and not traj.info["design"]["at_bound"]
    assert traj.info["model"]["args"]["w"] == w and traj.info["parameters"]["w"] == w
    # the co-design starts from the start design's optimum and cannot end worse than it
    starts = traj.info["codesign_starts"]
    assert starts["fixed_design_stage"]["used"]
    assert traj.info["objective"] <= starts["fixed_design_stage"]["objective"] + 1e-9
    assert traj.info["objective"] == min(v["objective"] for k, v in starts.items() if k in ("direct", "fixed_first"))
    # IPOPT's time is all three runs' (it was the chosen one's alone: the others showed as 'guess and result')
    runs = [starts["direct"], starts["fixed_design_stage"]] + ([starts["fixed_first"]] if "fixed_first" in starts else [])
    assert all(r["ipopt_time_s"] > 0 for r in runs)
    assert traj.info["ipopt_time_s"] == pytest.approx(sum(r["ipopt_time_s"] for r in runs), rel=1e-12)
    assert traj.info["solve_time_s"] - traj.info["ipopt_time_s"] < 0.5 * traj.info["ipopt_time_s"]
    # ollie_max.yaml with w fixed at the optimum (no design): the same objective and height
    fixed = load_schedule(repo / "experiments" / "schedules" / "ollie_max.yaml", {"knots": 20, "w": w})
    assert fixed.model.design is None
    again = Solver.create(fixed).run()  # from the default guess
    assert again.success, again.info
    assert abs(again.info["objective"] - traj.info["objective"]) < 1e-7
    assert abs(again.info["apex"] - traj.info["apex"]) < 1e-6


def test_design_field_using_a_design_variable_is_refused(tmp_path, repo):
    from ollie_mb.errors import ScheduleError
    from ollie_mb.schedule import load_schedule

    path = _codesign_schedule(tmp_path, repo, "  r: {bounds: [0.02, 0.04]}\n", 10)
    with pytest.raises(ScheduleError, match=r"points\.front\.height.*design variable\(s\) r"):
        load_schedule(path)


def test_design_constraint_and_unknown_name(tmp_path, repo):
    from ollie_mb.schedule import load_schedule
    from ollie_mb.errors import ScheduleError
    from ollie_mb.transcription.formulation import build_nlp

    design = "  L: {bounds: [0.35, 0.6]}\n  w: {bounds: [0.10, 0.25]}\n"
    path = _codesign_schedule(tmp_path, repo, design, 4, "design_constraints:\n  - {expr: 'L + 2*w', max: 0.8}\n")
    nlp = build_nlp(load_schedule(path))
    assert nlp.design_names == ("L", "w")
    assert nlp.g_labels[-1] == "design_constraints[0]: L + 2*w" and nlp.ubg[-1] == 0.8
    bad = _codesign_schedule(tmp_path, repo, design, 4, "design_constraints:\n  - {expr: 'L + 2*ww', max: 0.8}\n")
    with pytest.raises(ScheduleError, match=r"design_constraints\[0\]\.expr: unknown name 'ww'"):
        load_schedule(bad)


def test_bad_design_sections_are_clear_errors(tmp_path, repo, capsys):
    from conftest import run_cli
    from ollie_mb.errors import ScheduleError
    from ollie_mb.schedule import load_schedule

    bad = _codesign_schedule(tmp_path, repo, "  LL: {bounds: [0.35, 0.6]}\n", 4)
    with pytest.raises(ScheduleError, match=r"design\.LL: the model declares no xacro argument 'LL'"):
        load_schedule(bad)
    bad.write_text(bad.read_text().replace("LL: {bounds: [0.35, 0.6]}", "L: {bounds: [0.35, 0.6], start: 0.7}"))
    with pytest.raises(ScheduleError, match=r"design\.L: the start value 0\.7 is outside the bounds \[0\.35, 0\.6\]"):
        load_schedule(bad)
    rc, out, err = run_cli(capsys, "solve", "--schedule", str(bad), "--out", str(tmp_path / "o"))
    assert rc == 2 and "design.L" in err and "Traceback" not in err
    # a plain URDF: the number must be named in a known form
    urdf = _robots_dir() / "ur_description" / "urdf" / "ur5_robot.urdf"
    plain = tmp_path / "plain.yaml"
    plain.write_text(f"""
model: {{path: {urdf}}}
phases: [{{name: p, knots: 3, duration: [0.5, 1]}}]
design:
  arm: {{bounds: [0.3, 0.5], urdf: "joint elbow_joint length"}}
""")
    with pytest.raises(ScheduleError, match=r"design\.arm\.urdf: expected one of"):
        load_schedule(plain)


def _pendulum_schedule(tmp_path, objective: str, design: str = "") -> Path:
    urdf = _robots_dir() / "double_pendulum_description" / "urdf" / "double_pendulum_simple.urdf"
    path = tmp_path / "swing.yaml"
    path.write_text(f"""
name: swing
model: {{path: {urdf}}}
joints:
  joint1: {{control: acceleration, acceleration: [-20, 20]}}
phases:
  - {{name: swing, knots: 20, duration: [0.5, 1.5]}}
initial: {{position: {{joint1: 0, joint2: 0}}, velocity: {{joint1: 0, joint2: 0}}}}
final: {{position: {{joint1: 0.6}}, velocity: {{joint1: 0}}}}
objective: {objective}
""" + design)
    return path


def test_plain_urdf_codesign_through_the_cli(tmp_path, capsys):
    """A link mass of a plain URDF free: summary, solution.json design, model.urdf at the optimum, verify runs."""
    import json

    from conftest import run_cli

    sched = _pendulum_schedule(tmp_path, "[{term: torque}]",
                               'design:\n  m2: {urdf: "link link2 mass", bounds: [0.2, 2.0]}\n')
    out = tmp_path / "o"
    rc, stdout, err = run_cli(capsys, "solve", "--schedule", str(sched), "--out", str(out), "--no-plot")
    # 3: solved, but the coarse swing-up's open-loop re-simulation is rejected (the verdict is what is asked here)
    assert rc in (0, 1, 3) and "Traceback" not in err, err
    info = json.loads((out / "solution.json").read_text())
    m2 = info["design"]["values"]["m2"]
    assert "design      m2 = " in stdout and info["model"]["args"]["m2"] == m2
    # less mass to swing, less torque: the optimum is on the lower bound
    assert info["design"]["at_bound"] == {"m2": "lower"}
    assert "verdict" in info["verify"]
    urdf = (out / "model.urdf").read_text()
    assert read_urdf_number(urdf, parse_locator("link link2 mass"), "model.urdf") == pytest.approx(m2, abs=1e-12)


def test_peak_torque_term_bounds_every_knot(tmp_path):
    """objective peak_torque: its variable is the largest |effort| / W over the knots at the optimum."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import Solver

    sch = load_schedule(_pendulum_schedule(tmp_path, "[{term: peak_torque}]"))
    solver = Solver.create(sch)
    assert "peak_torque[0]" in solver.nlp.x_labels
    traj = solver.run()
    assert traj.success, traj.info
    W = solver.nlp.force_scale
    peak = traj.info["peak_effort"]["joint1"]  # recomputed from the dynamics at every knot
    assert traj.info["objective"] == pytest.approx(peak / W, rel=1e-6)
    # and it is lower than the peak of the minimum-effort motion
    effort = Solver.create(load_schedule(_pendulum_schedule(tmp_path, "[{term: effort}]"))).run()
    assert peak < effort.info["peak_effort"]["joint1"]


def test_a_co_design_problem_never_shares_the_nlp_of_its_fixed_model(tmp_path):
    """The process's shared NLPs (solve.solver.SHARED) key a problem without its bounds; a Model compared without
    its design, so a co-design solved after the same problem with a fixed model got the fixed model's NLP and
    silently optimized nothing (found by experiments/codesign.py): a model with design variables is another model."""
    from ollie_mb.resources import folder
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import _Shared
    from ollie_mb.transcription.formulation import bounds_only_key

    base = folder("schedules") / "ollie_max.yaml"
    cd = tmp_path / "w.yaml"
    cd.write_text(base.read_text() + "\ndesign:\n  w: {bounds: [0.10, 0.25], start: 0.16}\n")
    fixed = load_schedule(base, {"knots": 6}).to_problem()
    free = load_schedule(cd, {"knots": 6}).to_problem()
    assert fixed.model.urdf == free.model.urdf and fixed.model.args == free.model.args  # the design's start
    assert fixed.model != free.model and free.model == load_schedule(cd, {"knots": 6}).model
    assert bounds_only_key(fixed, "trapezoidal") != bounds_only_key(free, "trapezoidal")
    shared = _Shared()
    assert shared.nlp(fixed, "trapezoidal").design_names == ()
    assert shared.nlp(free, "trapezoidal").design_names == ("w",) and shared.misses == 2
    again = load_schedule(cd, {"knots": 6, "jump_height": 0.3} if "jump_height" in free.parameters else {"knots": 6})
    assert shared.nlp(again.to_problem(), "trapezoidal").design_names == ("w",) and shared.hits == 1
