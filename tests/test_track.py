"""Tracking: the event-triggered simulation against closed forms, the gains file, the CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest

G = 9.81
BLOCK_URDF = """<?xml version="1.0"?>
<robot name="block">
  <link name="world"/>
  <link name="slider"/>
  <joint name="z" type="prismatic">
    <parent link="world"/><child link="block"/>
    <axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="0" velocity="100"/>
  </joint>
  <link name="block">
    <inertial><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="bottom_joint" type="fixed"><parent link="block"/><child link="bottom"/><origin xyz="0 0 -0.05"/></joint>
  <link name="bottom"/>
</robot>
"""


def block_plan(tmp_path, second_phase: str, e: float, h0: float, duration: float):
    """A two-phase plan of a block dropped with its bottom at height ``h0``: free fall, then ``second_phase``
    (``rest``: the bottom lands plastically and stays; ``bounce``: it strikes with restitution ``e`` and flies)."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.track.plan import Plan
    from ollie_mb.trajectory import Trajectory

    (tmp_path / "block.urdf").write_text(BLOCK_URDF.replace('<link name="slider"/>\n', ""))
    contacts = "[bottom]" if second_phase == "rest" else "[]"
    (tmp_path / "block.yaml").write_text(f"""
name: block
model: {{path: block.urdf}}
points: {{bottom: {{frame: bottom, height: 0}}}}
phases:
  - {{name: fall, knots: 20}}
  - {{name: {second_phase}, knots: 20, contacts: {contacts}, enter: [{{touchdown: bottom, law: newton, restitution: {e}}}]}}
""")
    sch = load_schedule(tmp_path / "block.yaml")
    t1 = math.sqrt(2 * h0 / G)
    tf = np.linspace(0, t1, 20)
    zf = h0 + 0.05 - 0.5 * G * tf ** 2
    vf = -G * tf
    tr_ = np.linspace(t1, duration, 20)
    zr = np.full(20, 0.05)
    vr = np.zeros(20)
    traj = Trajectory(joints=["z"], controlled=[], t=np.concatenate([tf, tr_]), phase=["fall"] * 20 + [second_phase] * 20,
                      q=np.concatenate([zf, zr])[:, None], v=np.concatenate([vf, vr])[:, None], a=np.zeros((40, 1)),
                      forces={"bottom": np.zeros(40)})
    return Plan(traj, sch)


def test_dropped_block_bounces_as_the_closed_form(tmp_path):
    """Impact times, rebound speed e v and apex heights e^(2k) h0 from g and e alone."""
    from ollie_mb.track.simulate import simulate

    h0, e = 0.5, 0.7
    plan = block_plan(tmp_path, "bounce", e, h0, duration=1.0)
    run = simulate(plan, None, settle=0.9, rtol=1e-10, atol=1e-12)
    hits = [ev for ev in run.events if ev["kind"] == "touchdown"]
    assert len(hits) >= 3
    t_hit, v = math.sqrt(2 * h0 / G), math.sqrt(2 * G * h0)
    for k, ev in enumerate(hits[:4]):
        assert ev["t"] == pytest.approx(t_hit, abs=1e-6), k
        assert ev["approach"] == pytest.approx(-v, rel=1e-6)
        v_after = ev["impulses"]["bottom"] / 2.0 + ev["approach"]  # P = m (v+ - v-)
        assert v_after == pytest.approx(e * v, rel=1e-6)
        # apex between this impact and the next, from the dense output
        t_next = t_hit + 2 * e * v / G
        ts = np.linspace(ev["t"], min(t_next, run.t_end), 2001)
        X, _, _, _ = run.sample(ts)
        apex = X[:, 0].max() - 0.05
        if t_next < run.t_end:
            assert apex == pytest.approx(e ** (2 * (k + 1)) * h0, rel=1e-5)
        t_hit, v = t_next, e * v
    assert hits[0]["stage"] == 1 and hits[0]["scheduled"]  # the controller's stage follows the strike


def test_a_contact_that_lands_early_switches_the_controller_then(tmp_path):
    """The ground 2 cm higher: the block lands when it reaches it (earlier than planned), plastically, and the
    controller's stage switches at that moment, not at the planned time."""
    from ollie_mb.track.simulate import Perturbation, simulate

    h0, bump = 0.5, 0.02
    plan = block_plan(tmp_path, "rest", 0.0, h0, duration=0.6)
    run = simulate(plan, None, Perturbation(ground={"bottom": bump}), settle=0.1, rtol=1e-10, atol=1e-12)
    assert run.status == "completed", run.status
    (ev,) = [ev for ev in run.events if ev["kind"] == "touchdown"]
    t_land = math.sqrt(2 * (h0 - bump) / G)
    assert ev["t"] == pytest.approx(t_land, abs=1e-6)
    assert ev["t"] < ev["planned_t"] - 1e-3
    assert ev["scheduled"] and ev["stage"] == 1
    assert run.contacts_end == ("bottom",)
    assert run.x_end[0] - 0.05 == pytest.approx(bump, abs=1e-6) and abs(run.x_end[1]) < 1e-9
    X, C, S, _ = run.sample([t_land - 1e-3, t_land + 1e-3])
    assert list(S) == [0, 1] and C[1] == ("bottom",)


def test_gains_file_and_command(coarse_ollie, tmp_path, capsys):
    """gains.npz: one gain per knot, zero on the coordinates a phase's held contacts eliminate, read back unchanged;
    the command rejects an unknown model argument with exit 2."""
    from conftest import run_cli
    from ollie_mb.track.lqr import GAINS_NAME, Gains, tvlqr
    from ollie_mb.track.plan import Plan

    sch, traj = coarse_ollie
    plan = Plan(traj, sch)
    g = tvlqr(plan)
    assert g.K.shape == (len(traj.t), 1, 8) and np.all(np.isfinite(g.K))
    for st in plan.stages:
        elim = g.info["coordinates"][st.name]["eliminated"]
        cols = [plan.state_names.index(c) for c in elim]
        assert np.all(g.parts[st.index][1][:, :, cols] == 0)
        held = [c for c in st.contacts if c not in st.resting]  # a resting point (no force in the plan) is not held
        assert len(elim) == 2 * len(held)
    folder = traj.write(tmp_path / "run")
    g.write(folder)
    back = Gains.read(folder)
    assert np.array_equal(back.K, g.K) and back.phase == g.phase and back.state_names == plan.state_names
    assert sorted(back.parts) == sorted(g.parts)  # the controller's finer gain schedule, read back unchanged
    assert all(np.array_equal(back.parts[s][0], g.parts[s][0]) and np.array_equal(back.parts[s][1], g.parts[s][1])
               for s in g.parts)
    assert not [p for p in folder.iterdir() if p.name.startswith(f".{GAINS_NAME}")]
    rc, out, err = run_cli(capsys, "track", str(folder), "--vary", "nope=0.1")
    assert rc == 2 and "nope" in err and "Traceback" not in err


def test_resynchronised_impact_map_of_the_dropped_block(tmp_path):
    """The map of an error before a strike to the error after it on a clock restarted at the detected strike:
    dropped from dz higher, the block strikes later and faster, by dv = g dz / v (energy), and rebounds e dv faster,
    at the plan's height; a pure delay (an error along the flow) is no error.  The classical saltation matrix (both
    clocks running on) against its closed form DR + (f+ - DR f-) Dg / (Dg f-), DR = diag(1, -e), Dg = (1, 0)."""
    from ollie_mb.track.lqr import plan_dynamics, saltation

    h0, e = 0.5, 0.7
    plan = block_plan(tmp_path, "bounce", e, h0, duration=1.0)
    dyn = plan_dynamics(plan)
    v = math.sqrt(2 * G * h0)
    Xr = saltation(dyn, plan, 1, resync=True)
    assert Xr @ np.array([1.0, 0.0]) == pytest.approx([0.0, e * G / v], rel=1e-5, abs=1e-6)
    f_minus = np.array([-v, -G])
    assert Xr @ f_minus == pytest.approx([0.0, 0.0], abs=1e-5)
    Xc = saltation(dyn, plan, 1)
    f_plus = np.array([e * v, -G])
    closed = np.diag([1.0, -e]) + np.outer(f_plus - np.diag([1.0, -e]) @ f_minus, [1.0, 0.0]) / (-v)
    assert Xc == pytest.approx(closed, rel=1e-5, abs=1e-6)


SLIDER_URDF = """<?xml version="1.0"?>
<robot name="slider">
  <link name="world"/>
  <joint name="x" type="prismatic">
    <parent link="world"/><child link="rail"/>
    <axis xyz="1 0 0"/><limit lower="-10" upper="10" effort="100" velocity="100"/>
  </joint>
  <link name="rail">
    <inertial><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="y" type="prismatic">
    <parent link="rail"/><child link="cart"/>
    <axis xyz="0 1 0"/><limit lower="-10" upper="10" effort="0" velocity="100"/>
  </joint>
  <link name="cart">
    <inertial><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="top_joint" type="fixed"><parent link="cart"/><child link="top"/><origin xyz="0 0 1"/></joint>
  <link name="top"/>
</robot>
"""


def test_gain_schedule_follows_the_riccati_solution_between_knots(tmp_path):
    """A rail driven by its acceleration along x (a free cart on it, across): x and y are symmetries (no weight, no
    gain), and the rail's velocity
    obeys v' = u, whose Riccati equation -p' = q - p^2 / r, p(T) = pf has the closed form
    p(s) = a (pf + a tanh(a s / r)) / (a + pf tanh(a s / r)), a = sqrt(q r), s = T - t.  The controller's gain
    p / r must follow it between the knots, where the terminal cost decays within a few ms (20 knots over 1 s)."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.track.lqr import tvlqr
    from ollie_mb.track.plan import Plan
    from ollie_mb.track.simulate import Controller
    from ollie_mb.trajectory import Trajectory

    (tmp_path / "slider.urdf").write_text(SLIDER_URDF)
    (tmp_path / "slider.yaml").write_text("""
name: slider
model: {path: slider.urdf}
joints: {x: {control: acceleration, acceleration: [-10, 10]}}
points: {top: {frame: top, height: 0}}
phases:
  - {name: glide, knots: 20}
""")
    sch = load_schedule(tmp_path / "slider.yaml")
    T = 1.0
    t = np.linspace(0, T, 20)
    z = np.zeros((20, 2))
    traj = Trajectory(joints=["x", "y"], controlled=["x"], t=t, phase=["glide"] * 20, q=z, v=z, a=z, forces={})
    plan = Plan(traj, sch)
    q, r, pf = 1 / 0.1 ** 2, 1 / 10.0 ** 2, 10.0 / 0.1 ** 2  # velocity scale 0.1 m/s, the bound 10 m/s^2, terminal 10
    a = math.sqrt(q * r)

    def k_exact(tt):
        th = math.tanh(a * (T - tt) / r)
        return a * (pf + a * th) / (a + pf * th) / r

    ts = np.concatenate([np.linspace(0, T, 41), T - np.geomspace(1e-4, 0.1, 30)])
    g = tvlqr(plan)
    assert g.info["symmetries"] == ["x", "y"]
    ctrl = Controller(plan, g)
    vx = plan.state_names.index("x_dot")
    for tt in ts:
        K = ctrl.gain(0, tt)
        assert np.all(K[0, [0, 1]] == 0.0)
        assert K[0, vx] == pytest.approx(k_exact(tt), rel=1e-3), tt
    # the gains only at the knots, linear between them, miss it by orders of magnitude in the last interval
    lin = Controller(plan, tvlqr(plan, fine=False))
    mid = 0.5 * (t[-2] + t[-1])
    assert lin.gain(0, mid)[0, vx] > 100 * k_exact(mid)


def test_the_ollie_gains_ignore_the_horizontal_position(coarse_ollie):
    """On flat frictionless ground no internal motor moves the centre of mass horizontally: x is a symmetry of the
    ollie (found despite the round-off of the central differences), and no gain acts on it in any phase."""
    from ollie_mb.track.lqr import tvlqr
    from ollie_mb.track.plan import Plan

    sch, traj = coarse_ollie
    plan = Plan(traj, sch)
    g = tvlqr(plan)
    assert g.info["symmetries"] == ["x"]
    j = plan.state_names.index("x")
    assert g.Q[j, j] == 0.0
    assert all(np.all(K[:, :, j] == 0.0) for _, K in g.parts.values())
    assert np.any(g.K[:, :, plan.state_names.index("x_dot")] != 0.0)  # its velocity is no symmetry


def test_reference_between_knots_follows_a_motion_with_jerk(tmp_path):
    """The rail driven with a = c t (exact motion v = c t^2 / 2, q = c t^3 / 6), its knots exact: the reference from
    the knot accelerations is exact between the knots (v quadratic, q the cubic Hermite of a cubic); the transcription's
    own interpolation (velocity linear between knots) is off by h^2 c / 8 at mid-interval."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.track import plan as track_plan
    from ollie_mb.trajectory import Trajectory

    (tmp_path / "slider.urdf").write_text(SLIDER_URDF)
    (tmp_path / "slider.yaml").write_text("""
name: slider
model: {path: slider.urdf}
joints: {x: {control: acceleration, acceleration: [-10, 10]}}
points: {top: {frame: top, height: 0}}
phases:
  - {name: glide, knots: 11}
""")
    sch = load_schedule(tmp_path / "slider.yaml")
    c, T = 3.0, 1.0
    t = np.linspace(0, T, 11)
    h = t[1] - t[0]
    zero = np.zeros(11)
    traj = Trajectory(joints=["x", "y"], controlled=["x"], t=t, phase=["glide"] * 11,
                      q=np.c_[c * t ** 3 / 6, zero], v=np.c_[c * t ** 2 / 2, zero], a=np.c_[c * t, zero], forces={})
    plan = track_plan.Plan(traj, sch, reference="knots")  # the plan's own knots and their interpolation
    mids = 0.5 * (t[:-1] + t[1:])
    vx = plan.state_names.index("x_dot")
    for tau in mids:
        x, u = plan.reference(0, tau)
        assert x[0] == pytest.approx(c * tau ** 3 / 6, abs=1e-12)
        assert x[vx] == pytest.approx(c * tau ** 2 / 2, abs=1e-12)
        assert u[0] == pytest.approx(c * tau, abs=1e-12)
    old = track_plan.REFERENCE
    try:
        track_plan.REFERENCE = "rule"
        x, _ = plan.reference(0, mids[3])
        assert x[vx] - c * mids[3] ** 2 / 2 == pytest.approx(h ** 2 * c / 8, rel=1e-6)
    finally:
        track_plan.REFERENCE = old


def test_reference_before_an_early_entered_stage_is_the_motion_of_the_stage_before(coarse_ollie):
    """A stage entered by a lift-off before its planned start (the clock running on): the reference state there is
    the stage before's motion at that time (the plan's state), not the new stage's first knot, with the new stage's
    first control; a stage entered by an impact restarts its clock and keeps its first knot."""
    from ollie_mb.track.plan import Plan

    sch, traj = coarse_ollie
    plan = Plan(traj, sch, reference="knots")
    lifted = [st for st in plan.stages[1:] if st.touchdown is None]
    assert lifted
    for st in lifted:
        prev = plan.stages[st.index - 1]
        tau = st.t0 - 0.3 * (prev.t[-1] - prev.t[-2])
        x, u = plan.reference(st.index, tau)
        assert np.allclose(x, plan.reference(prev.index, tau)[0], atol=1e-12)
        assert not np.allclose(x, st.X[0], atol=1e-9)
        assert np.array_equal(u, st.U[0])
    struck = next(st for st in plan.stages if st.touchdown is not None)
    x, _ = plan.reference(struck.index, struck.t0 - 0.01)
    assert np.allclose(x, struck.X[0], atol=1e-12)


def test_consistent_reference_is_a_motion_of_the_model_near_the_knots(coarse_ollie, tmp_path, capsys):
    """The default reference (verify's re-simulation of each phase) obeys the model's constrained dynamics between
    the knots -- its velocity's rate equals the acceleration Pinocchio gives for its state and control, far closer
    than the plan's own interpolation on this coarse grid -- and stays within verify's tolerances of the knots;
    ``reference="knots"`` keeps the knots; the command records which reference it tracked."""
    import json

    from conftest import run_cli
    from ollie_mb.track.lqr import Gains, plan_dynamics
    from ollie_mb.track.plan import Plan
    from ollie_mb.track.reference import verify_weights

    sch, traj = coarse_ollie
    plan = Plan(traj, sch)
    raw = Plan(traj, sch, reference="knots")
    assert raw.motion is None and np.array_equal(raw.X, raw.X_plan) and np.array_equal(plan.X_plan, raw.X_plan)
    ref = plan.reference_summary
    assert ref["kind"] == "consistent"
    moved = [r for r in ref["phases"] if r["judged_by"] != "knots"]
    assert moved
    w = verify_weights(sch.model)
    for r in moved:
        ks = plan.motion.phases[r["phase"]]["knots"]
        assert np.max(np.abs((plan.X[ks] - plan.X_plan[ks]) * w)) <= 1.0 + 1e-9, r
    dyn = plan_dynamics(plan)
    contacts = {ph.name: list(ph.contacts) for ph in sch.spec.phases}
    n, d = plan.n, 1e-5
    free = [j for j in range(n) if j not in plan.controlled]
    res_c, res_k = [], []
    for st in plan.stages:
        if plan.motion.phases[st.phase]["judged_by"] == "knots":
            continue
        for k in range(len(st.t) - 1):
            tau = 0.5 * (st.t[k] + st.t[k + 1])
            for which, out in ((plan, res_c), (raw, res_k)):
                x, u = which.reference(st.index, tau)
                vdot = (which.reference(st.index, tau + d)[0][n:] - which.reference(st.index, tau - d)[0][n:]) / (2 * d)
                a = dyn.solve(x[:n], x[n:], u, contacts[st.phase])[0]
                out.append(np.max(np.abs(vdot - a)[free]))
    assert res_c and max(res_c) < 1e-3 and max(res_c) < 1e-2 * max(res_k), (max(res_c), max(res_k))
    folder = traj.write(tmp_path / "run")
    rc, out, err = run_cli(capsys, "track", str(folder))
    assert rc == 0, err
    rep = json.loads((folder / "tracking.json").read_text())
    assert rep["reference"]["kind"] == "consistent" and "reference" in out
    assert set(rep["nominal"]["closed loop"]) >= {"worst_deviation", "worst_tracking_error", "worst_deviation_knots"}
    g = Gains.read(folder)
    assert g.info["reference"]["kind"] == "consistent" and np.array_equal(g.x_plan, plan.X_plan)
    assert np.allclose(g.x_ref, plan.X)
    rc, out, err = run_cli(capsys, "track", str(folder), "--reference", "knots")
    assert rc == 0, err
    g = Gains.read(folder)
    assert g.info["reference"]["kind"] == "knots" and np.array_equal(g.x_ref, g.x_plan)


def test_riccati_after_a_huge_terminal_cost_keeps_its_accuracy(tmp_path):
    """The rail of the test above with a terminal cost 1e8 times the running one (pf = 1e10; a grazing touchdown's
    mapped cost-to-go reached 7.65e15 on the Hermite-Simpson ollie): P falls to the running cost's level within
    microseconds, and the gains must still follow the closed form over the rest of the phase.  An absolute tolerance
    scaled by the terminal cost (1e-8 x pf = 100, where p is about 1) left them no accuracy."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.track import lqr
    from ollie_mb.track.plan import Plan
    from ollie_mb.track.simulate import Controller
    from ollie_mb.trajectory import Trajectory

    (tmp_path / "slider.urdf").write_text(SLIDER_URDF)
    (tmp_path / "slider.yaml").write_text("""
name: slider
model: {path: slider.urdf}
joints: {x: {control: acceleration, acceleration: [-10, 10]}}
points: {top: {frame: top, height: 0}}
phases:
  - {name: glide, knots: 20}
tracking: {terminal: 1.0e+8}
""")
    sch = load_schedule(tmp_path / "slider.yaml")
    T = 1.0
    t = np.linspace(0, T, 20)
    z = np.zeros((20, 2))
    plan = Plan(Trajectory(joints=["x", "y"], controlled=["x"], t=t, phase=["glide"] * 20, q=z, v=z, a=z, forces={}),
                sch)
    q, r = 1 / 0.1 ** 2, 1 / 10.0 ** 2
    pf = 1e8 * q
    a = math.sqrt(q * r)

    def k_exact(tt):
        th = math.tanh(a * (T - tt) / r)
        return a * (pf + a * th) / (a + pf * th) / r

    g = lqr.tvlqr(plan)
    assert g.info["riccati_method"] == {"glide": "RK45"}
    ctrl = Controller(plan, g)
    vx = plan.state_names.index("x_dot")
    for tt in np.linspace(0, T - 0.06, 30):
        assert ctrl.gain(0, tt)[0, vx] == pytest.approx(k_exact(tt), rel=1e-4), tt
    assert lqr.riccati_atol(np.diag([q, 0.0]), 1e-8) == pytest.approx(1e-8 * q)  # the running weight's, not pf's


def test_a_riccati_equation_that_cannot_be_integrated_is_a_reported_failure(coarse_ollie, tmp_path, capsys, monkeypatch):
    """p' = -p^2 backwards from p(1) = 1 is p = 1 / t, which blows up at t = 0, inside [-1, 1]: every method stops, and the error names
    the phase, where it stopped and why (exit code 1, a result); the command prints it without a traceback and writes
    no gains."""
    from types import SimpleNamespace

    from conftest import run_cli
    from ollie_mb.track import lqr

    st = SimpleNamespace(name="balance", t0=-1.0, t1=1.0)
    with pytest.raises(lqr.RiccatiError) as exc:
        lqr.integrate_riccati(lambda t, p: -p ** 2, st, np.ones((1, 1)), 1e-8, 1e-8)
    msg = str(exc.value)
    assert exc.value.exit_code == 1
    assert "phase 'balance'" in msg and "RK45 stopped at t = " in msg and "Radau stopped at t = " in msg

    sch, traj = coarse_ollie
    folder = traj.write(tmp_path / "run")

    real = lqr.integrate_riccati

    def fail(rhs, st, PT, rtol, atol, methods=lqr.RICCATI_METHODS):  # the last phase's equation replaced by one that blows up
        return real(lambda t, p: -p ** 2 * 1e6, SimpleNamespace(name=st.name, t0=-1.0, t1=1.0),
                                     np.ones((1, 1)), rtol, atol, methods)

    monkeypatch.setattr(lqr, "integrate_riccati", fail)
    rc, out, err = run_cli(capsys, "track", str(folder))
    assert rc == 1 and "Traceback" not in err and "the Riccati equation of phase 'both_down_end'" in err, err
    assert not (folder / lqr.GAINS_NAME).exists()


def test_a_point_that_starts_below_the_touch_tolerance_still_touches_down(tmp_path):
    """The block's bottom starts 0.2 µm below the ground (deeper than the touch tolerance, as a held contact that
    drifted there and is then released), falling at 0.1 m/s: it touches down at once (within the time to fall the
    margin) and rests there (a plastic landing), instead of falling through the ground unseen."""
    from ollie_mb.track.simulate import TOUCH_MARGIN, TOUCH_TOL, simulate

    plan = block_plan(tmp_path, "rest", 0.0, 0.5, duration=0.6)
    depth = 2 * TOUCH_TOL
    run = simulate(plan, None, settle=0.0, rtol=1e-10, atol=1e-12, x0=np.array([0.05 - depth, -0.1]))
    hits = [ev for ev in run.events if ev["kind"] == "touchdown"]
    assert hits and hits[0]["t"] == pytest.approx(TOUCH_MARGIN / 0.1, rel=0.05), hits[:1]
    assert hits[0]["approach"] == pytest.approx(-0.1, rel=1e-3)
    assert run.contacts_end == ("bottom",)
    assert run.x_end[0] - 0.05 == pytest.approx(-depth - TOUCH_MARGIN, abs=1e-11) and abs(run.x_end[1]) < 1e-9


def test_monte_carlo_in_processes_is_the_same_as_in_one(coarse_ollie, tmp_path, capsys):
    """track --runs N --jobs 2: the same runs (seeds, outcomes, deviations) as one process, in seed order; a
    report that says when no run completed instead of a deviation of 0; tracking.png with units and the failed
    runs drawn (issue 27)."""
    import json

    from conftest import run_cli
    from ollie_mb.track import robustness as rb
    from ollie_mb.track.lqr import tvlqr
    from ollie_mb.track.plan import Plan

    sch, traj = coarse_ollie
    plan = Plan(traj, sch)
    g = tvlqr(plan)
    seen = []
    one = rb.monte_carlo(plan, g, 3, seed=5, offset_position=0.01, offset_angle=0.02)
    two = rb.monte_carlo(plan, g, 3, seed=5, jobs=2, progress=lambda done, r: seen.append(done),
                         offset_position=0.01, offset_angle=0.02)
    assert [r["seed"] for r in two] == [5, 6, 7] and sorted(seen) == [1, 2, 3]
    assert [r["success"] for r in one] == [r["success"] for r in two]
    assert all(a["worst_deviation"] == pytest.approx(b["worst_deviation"], rel=1e-9) for a, b in zip(one, two))
    failed = [dict(r, success=False) for r in one]
    assert rb.summary(failed)["worst_deviation_completed"] is None
    folder = traj.write(tmp_path / "run")
    rc, out, err = run_cli(capsys, "track", str(folder), "--runs", "2", "--jobs", "2", "--offset-position", "0.01",
                           "--no-progress")
    assert rc == 0, out + err
    rep = json.loads((folder / "tracking.json").read_text())
    assert rep["monte_carlo"]["closed loop"]["summary"]["jobs"] == 2 and "2 process(es)" in out


def test_the_plant_is_physical_by_default(tmp_path):
    """track's simulated actuators give no impulse in an impact that takes no time unless the plan bounds it
    (effort limit x declared duration); ``--plant ideal`` is the plan's own law (issue 27)."""
    from ollie_mb.cli.track import plant_law
    from ollie_mb.schedule import load_schedule
    from tiny_problem import hop_problem, hopper_model

    ollie = load_schedule(None, {"knots": 4}).to_problem()  # holds by an unbounded impulse at every impact
    assert plant_law(ollie, "physical")[0] == "free" and plant_law(ollie, "ideal")[0] == "hold"
    assert "no actuator impulse" in plant_law(ollie, "physical")[1]
    free = load_schedule(None, {"knots": 4, "pole_at_impact": "free", "pole_at_landing": "free"}).to_problem()
    assert plant_law(free, "ideal")[0] == "free"
    hop = hop_problem(hopper_model(tmp_path))  # its landing: the leg holds within 150 N x 0.02 s
    mode, words = plant_law(hop, "physical")
    assert mode == pytest.approx(150 * 0.02) and "within 3 (N m s, or N s" in words
    assert plant_law(hop, "ideal")[0] == pytest.approx(3.0)


# ------------------------------------------------------------------ what the plant cannot simulate is refused
SHIPPED = __import__("pathlib").Path(__file__).resolve().parent.parent / "experiments"


@pytest.mark.parametrize("path, words", [
    ("schedules/ollie.yaml", []),
    ("schedules/ollie_motor.yaml", []),
    ("schedules/ollie_rider.yaml", ["force-controlled joints (back_leg_x", "another body's surface (back_foot, front_foot)",
                                    "friction (back_foot, front_foot)"]),
    ("friction/hopper_forward.yaml", ["friction (foot)"]),
    ("friction/ollie_wheels.yaml", ["rolling discs (front, back)"]),
    ("quadruped/anymal_jump.yaml", ["force-controlled joints (LF_HAA", "friction (LF, LH, RF, RH)",
                                    "landing together into phase 'land' (LF, LH, RF, RH)"]),
])
def test_the_plant_names_what_a_schedule_uses_that_it_does_not_simulate(path, words):
    """The tracking plant holds motion-controlled actuators and frictionless contacts on the horizontal world
    ground: a plan with force-controlled legs (the rider's legs would get zero effort), friction, a body's
    surface, a rolling disc or a simultaneous landing would be simulated wrongly, so it is named and refused."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.track.plan import plant_limits

    found = plant_limits(load_schedule(SHIPPED / path).spec)
    assert bool(found) == bool(words), found
    for w in words:
        assert any(w in f for f in found), (w, found)


def test_track_refuses_a_plan_with_friction_by_name(tmp_path, capsys):
    from ollie_mb.cli import main

    out = tmp_path / "hop"
    assert main(["solve", "--schedule", str(SHIPPED / "friction" / "hopper_forward.yaml"), "--set", "knots=8",
                 "--no-verify", "--no-plot", "--out", str(out)]) == 0
    capsys.readouterr()
    rc = main(["track", str(out), "--runs", "0"])
    err = capsys.readouterr().err
    assert rc == 2 and "friction (foot)" in err and "Traceback" not in err, err
    assert not (out / "tracking.json").exists() and not (out / "gains.npz").exists()


def test_the_force_safe_correction_lifts_no_wheel(coarse_ollie):
    """``force_safe_command`` scales a feedback correction that would pull a wheel so that the wheel keeps the
    margin (the forces are affine in the controls: exact), and passes a harmless correction unchanged."""
    from ollie_mb.track.lqr import plan_dynamics
    from ollie_mb.track.plan import Plan
    from ollie_mb.track.simulate import force_safe_command

    sch, traj = coarse_ollie
    plan = Plan(traj, sch)
    dyn = plan_dynamics(plan)
    n = plan.n
    st = plan.stages[0]
    x, C, u_ff = st.X[0], list(st.contacts), st.U[0]
    assert np.all(dyn.solve(x[:n], x[n:], u_ff, C)[1] > 5.0)
    for du in (1e3, -1e3):  # a pole acceleration that lifts one wheel or the other
        u = u_ff + du
        assert np.min(dyn.solve(x[:n], x[n:], u, C)[1]) < 0
        us = force_safe_command(dyn, x[:n], x[n:], C, u_ff, u, margin=5.0)
        lam = dyn.solve(x[:n], x[n:], us, C)[1]
        assert np.min(lam) == pytest.approx(5.0, abs=1e-6)
        assert 0.0 < float((us - u_ff)[0] / du) < 1.0
    u = u_ff + 1e-3
    assert force_safe_command(dyn, x[:n], x[n:], C, u_ff, u, margin=5.0) is u
    assert force_safe_command(dyn, x[:n], x[n:], [], u_ff, u + 1e3) is not None


def test_the_reference_jump_at_an_impact_is_measured_through_the_plan_s_own_actuator_law():
    """The reference's transitions take each impact through the plan's law of the motion-controlled joints (a free
    pole at ollie_motor's impacts; a hold on the default ollie), not always through a hold."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.track.reference import _plan_law

    ollie = load_schedule(None, {"knots": 4}).to_problem()
    free = load_schedule(None, {"knots": 4, "pole_at_impact": "free", "pole_at_landing": "free"}).to_problem()
    impacts = [i for i in range(1, len(ollie.phases)) if ollie.event(i).impact is not None]
    assert impacts
    assert all(_plan_law(ollie, ollie.event(i)) == "hold" for i in impacts)
    assert all(_plan_law(free, free.event(i)) == "free" for i in impacts)
    assert _plan_law(ollie, ollie.event(1) if ollie.event(1).impact is None else ollie.event(0)) == "hold"


def test_the_schedule_s_tracking_section_sets_the_weights_and_the_force_margin(tmp_path, capsys):
    """ollie_motor.yaml's ``tracking:`` (control 25 rad/s^2, force_margin 0.01) is what ``ollie-mb track`` uses when
    no option is given (tracking.json records the margin); a margin outside [0, 1] is refused naming the field."""
    import json

    from conftest import run_cli
    from ollie_mb.errors import ScheduleError
    from ollie_mb.schedule import load_schedule
    from ollie_mb.track.lqr import weights
    from ollie_mb.track.plan import Plan

    motor = SHIPPED / "schedules" / "ollie_motor.yaml"
    sch = load_schedule(motor, {"knots": 12})
    assert sch.spec.tracking.control == 25 and sch.spec.tracking.force_margin == 0.01
    folder = tmp_path / "plan"
    rc, _, err = run_cli(capsys, "solve", "--schedule", str(motor), "--set", "knots=12", "--no-verify", "--no-plot",
                         "--out", str(folder))
    assert rc == 0, err
    from ollie_mb.trajectory import Trajectory

    _, R, _, sc = weights(Plan(Trajectory.read(folder), sch))
    assert sc["control"] == 25 and R[0, 0] == pytest.approx(1 / 25 ** 2) and "force_margin" not in sc
    rc, out, err = run_cli(capsys, "track", str(folder))
    assert rc == 0, err
    assert json.loads((folder / "tracking.json").read_text())["force_margin"] == 0.01
    bad = tmp_path / "bad.yaml"
    bad.write_text(motor.read_text().replace("force_margin: 0.01", "force_margin: 2"))
    with pytest.raises(ScheduleError, match=r"tracking\.force_margin"):
        load_schedule(bad)
