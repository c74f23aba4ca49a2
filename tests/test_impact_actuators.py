"""The actuator at an impact (hold, free, bounded hold), checked with numeric Pinocchio.

At every impact of a solved trajectory the written knots must satisfy, with
``M`` and the contact Jacobians from ``pin.crba`` and ``pin.getFrameJacobian``
(never the CasADi functions the NLP was built from):

    M (v+ - v-) = sum_i J_i^T P_i + S^T P_u,   P_i >= 0,

with ``P_u = 0`` on joints without an actuator and on ``free`` actuators,
``v+ = v-`` on ``hold`` actuators, ``|P_u| <= limit x duration`` on a bounded
hold, the striking point's normal velocity ``-e`` times the one before, and
every contact that stays down at zero normal velocity.  On the ollie and on a
second model made here: a rod with an arm on a motor, one end on the ground,
the other landing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from ollie_mb.errors import ScheduleError
from ollie_mb.schedule import Touchdown, load_schedule
from ollie_mb.solve.solver import solve

REPO = Path(__file__).resolve().parents[1]
SCHEDULES = REPO / "experiments" / "schedules"


def numeric_impact(sch, traj, phase: str) -> dict:
    """Everything the law needs at the impact entering ``phase``, from numeric Pinocchio."""
    model = sch.model
    m = model.pinocchio
    data = m.createData()
    spec = sch.spec
    i = [p.name for p in spec.phases].index(phase)
    prev, ph = spec.phases[i - 1], spec.phases[i]
    td = next(ev for ev in ph.enter if isinstance(ev, Touchdown))
    stay = [c for c in prev.contacts if c in ph.contacts]
    k = traj.phase_slice(phase).start
    q, vm, vp = traj.q[k], traj.v[k - 1], traj.v[k]
    M = pin.crba(m, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    pin.computeJointJacobians(m, data, q)
    pin.updateFramePlacements(m, data)
    pts = [td.touchdown] + stay
    J = np.array([pin.getFrameJacobian(m, data, m.getFrameId(spec.points[p].frame), pin.LOCAL_WORLD_ALIGNED)[2] for p in pts])
    rec = next(t for t in traj.info["transitions"] if t["phase"] == phase)
    P = np.array([rec["impulses"][p] for p in pts])
    names = list(model.joint_names)
    controlled = [n for n, js in spec.joints.items() if js.control == "acceleration"]
    joint_impulse = M @ (vp - vm) - J.T @ P
    return dict(td=td, stay=stay, pts=pts, q=q, vm=vm, vp=vp, M=M, J=J, P=P, rec=rec, names=names,
                controlled=controlled, joint_impulse=joint_impulse, W=float(sum(x.mass for x in m.inertias) * 9.81))


def check_law(sch, traj, phase: str, expect: dict[str, str], bound: dict[str, float] | None = None) -> dict:
    """Assert the declared law at one impact; ``expect``: joint -> hold | free; ``bound``: joint -> |P| limit."""
    d = numeric_impact(sch, traj, phase)
    names, Q, W = d["names"], d["joint_impulse"], d["W"]
    tol = 1e-6 * W  # N s: the NLP's rows are scaled by (weight x 0.1 s) and solved to 1e-7
    for j, n in enumerate(names):
        if n not in d["controlled"]:
            assert abs(Q[j]) < tol, f"{n}: momentum balance off by {Q[j]:.3g} with no actuator"
    for n, law in expect.items():
        j = names.index(n)
        got = d["rec"]["actuators"][n]
        assert got["law"] == law
        if law == "hold":
            assert d["vp"][j] == pytest.approx(d["vm"][j], abs=1e-7), f"{n} holds: its velocity is continuous"
            assert got["impulse"] == pytest.approx(Q[j], abs=tol), "the reported impulse is the one the balance needs"
            assert got["work_J"] == pytest.approx(Q[j] * d["vm"][j], abs=1e-5 * max(1.0, abs(Q[j] * d["vm"][j])))
        else:
            assert abs(Q[j]) < tol, f"{n} is free: zero impulsive effort, found {Q[j]:.3g}"
            assert abs(got["impulse"]) < tol and abs(got["work_J"]) < 1e-4
        if bound and n in bound:
            assert abs(Q[j]) <= bound[n] + tol, f"{n}: impulse {Q[j]:.4g} beyond its bound {bound[n]:.4g}"
    Js = d["J"][0]
    assert Js @ d["vp"] == pytest.approx(-d["td"].restitution * (Js @ d["vm"]), abs=1e-7)
    for i, c in enumerate(d["stay"], start=1):
        assert d["J"][i] @ d["vp"] == pytest.approx(0, abs=1e-7), f"{c} stays down: zero normal velocity"
    assert np.all(d["P"] >= -tol)  # the ground only pushes
    # Kelvin: the works of the contacts and of the actuators add up to the jump of kinetic energy
    K = lambda v: 0.5 * v @ d["M"] @ v  # noqa: E731
    mean = 0.5 * (d["vm"] + d["vp"])
    work = d["P"] @ (d["J"] @ mean) + sum(d["rec"]["actuators"][n]["work_J"] for n in d["rec"]["actuators"])
    assert K(d["vp"]) - K(d["vm"]) == pytest.approx(work, abs=1e-4 * max(1.0, K(d["vp"])))
    return d


# ----------------------------------------------------------------------------- a second model
ROD_URDF = """<?xml version="1.0"?>
<robot name="rod">
  <link name="world"/>
  <link name="slide_x"/>
  <link name="slide_z"/>
  <link name="rod">
    <inertial><mass value="2.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1667" iyz="0" izz="0.1667"/></inertial>
  </link>
  <link name="arm">
    <inertial><origin xyz="0 0 0.3"/><mass value="1.0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="x" type="prismatic"><parent link="world"/><child link="slide_x"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/></joint>
  <joint name="z" type="prismatic"><parent link="slide_x"/><child link="slide_z"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/></joint>
  <joint name="pitch" type="revolute"><parent link="slide_z"/><child link="rod"/><axis xyz="0 -1 0"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/></joint>
  <joint name="arm" type="revolute"><parent link="rod"/><child link="arm"/><axis xyz="0 -1 0"/>
    <limit lower="-10" upper="10" effort="100" velocity="100"/></joint>
  <link name="end_a"/>
  <joint name="end_a_joint" type="fixed"><parent link="rod"/><child link="end_a"/><origin xyz="-0.5 0 0"/></joint>
  <link name="end_b"/>
  <joint name="end_b_joint" type="fixed"><parent link="rod"/><child link="end_b"/><origin xyz="0.5 0 0"/></joint>
</robot>
"""


def rod_schedule(tmp_path: Path, actuator, effort=None, law: str = "newton", n: int = 10) -> Path:
    """One end of the rod on the ground; it tips over and the other end lands plastically while the first stays."""
    (tmp_path / "rod.urdf").write_text(ROD_URDF)
    arm = {"control": "acceleration", "acceleration": [-40, 40]}
    if effort is not None:
        arm["effort"] = [-effort, effort]
    td = {"touchdown": "b", "law": law, "restitution": 0}
    if law == "guard":
        td["joint"] = "pitch"
    if actuator is not None:
        td["actuators"] = {"arm": actuator}
    spec = {
        "name": "rod",
        "model": {"path": "rod.urdf"},
        "joints": {"arm": arm},
        "points": {"a": {"frame": "end_a"}, "b": {"frame": "end_b"}},
        "phases": [
            {"name": "tip", "contacts": ["a"], "knots": n, "duration": [0.05, 2.0]},
            {"name": "flat", "contacts": ["a", "b"], "knots": n, "duration": [0.05, 0.5], "enter": [td]},
        ],
        "initial": {"position": {"x": 0, "pitch": 0.5, "arm": 0}, "velocity": {"x": 0, "z": 0, "pitch": 0, "arm": 0}},
        "final": {"velocity": {"arm": 0}},
        "objective": [{"term": "effort"}],
    }
    path = tmp_path / "rod.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


@pytest.fixture(scope="module")
def rod_hold(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rod_hold")
    sch = load_schedule(rod_schedule(tmp, "hold"))
    traj = solve(sch)
    assert traj.success, traj.info
    return sch, traj


def test_rod_hold_keeps_the_arm_velocity_and_reports_its_impulse(rod_hold):
    sch, traj = rod_hold
    d = check_law(sch, traj, "flat", {"arm": "hold"})
    assert abs(d["joint_impulse"][d["names"].index("arm")]) > 1e-3  # a real impulse: the test can fail


def test_rod_free_takes_no_impulse(tmp_path):
    sch = load_schedule(rod_schedule(tmp_path, "free"))
    traj = solve(sch)
    assert traj.success, traj.info
    d = check_law(sch, traj, "flat", {"arm": "free"})
    j = d["names"].index("arm")
    assert abs(d["vp"][j] - d["vm"][j]) > 1e-4  # free: the impact changes the arm's velocity


def test_rod_bounded_hold_stays_within_effort_times_duration(tmp_path, rod_hold):
    _, held = rod_hold
    need = abs(next(t for t in held.info["transitions"] if t["phase"] == "flat")["actuators"]["arm"]["impulse"])
    effort, duration = 20.0, 0.5 * need / 20.0  # half the impulse the unbounded hold took
    sch = load_schedule(rod_schedule(tmp_path, {"law": "hold", "duration": duration}, effort=effort))
    traj = solve(sch)
    assert traj.success, traj.info
    check_law(sch, traj, "flat", {"arm": "hold"}, bound={"arm": effort * duration})
    a = next(t for t in traj.info["transitions"] if t["phase"] == "flat")["actuators"]["arm"]
    assert a["impulse_bounds"] == pytest.approx([-effort * duration, effort * duration])


def test_rod_guard_with_a_staying_contact_is_refused(tmp_path):
    """The guard keeps every velocity but one, so it cannot hold the staying end at rest: an input error."""
    with pytest.raises(ScheduleError, match=r"guard changes only v\[pitch\].*cannot keep a .*at rest"):
        load_schedule(rod_schedule(tmp_path, None, law="guard"))


# ----------------------------------------------------------------------------- the ollie
@pytest.mark.parametrize("strike,landing,sets", [
    ("hold", "hold", {}),                                          # the paper's reproduction at 0.3 m
    ("free", "hold", {"jump_height": 0.24}),                       # no impulsive torque at the tail strike
    ("free", "free", {"jump_height": 0.26, "theta_ddot_max": 50}),  # none anywhere (25 rad/s^2 cannot absorb the landing)
])
def test_ollie_impacts_follow_the_declared_law(strike, landing, sets):
    sch = load_schedule(None, {"knots": 10, "pole_at_impact": strike, "pole_at_landing": landing, **sets})
    traj = solve(sch)
    assert traj.success, traj.info
    check_law(sch, traj, "flight", {"theta": strike})
    for phase in ("front_only", "both_down_end"):
        check_law(sch, traj, phase, {"theta": landing})


def test_ollie_bounded_hold(tmp_path):
    """An effort limit of 600 N m on the pole: 0.025 s at the tail strike bounds its impulse to 15 N m s
    (the unbounded hold takes about 17 at 0.25 m); the landings get 0.1 s (60 N m s)."""
    raw = yaml.safe_load((SCHEDULES / "ollie.yaml").read_text())
    raw["joints"]["theta"]["effort"] = [-600, 600]
    durations = {"tail": 0.025, "front": 0.1, "back": 0.1}
    for ph in raw["phases"]:
        for ev in ph.get("enter", []):
            if "touchdown" in ev:
                ev["actuators"] = {"theta": {"law": "hold", "duration": durations[ev["touchdown"]]}}
    path = tmp_path / "bounded.yaml"
    path.write_text(yaml.safe_dump(raw))
    sch = load_schedule(path, {"knots": 10, "jump_height": 0.25})
    traj = solve(sch)
    assert traj.success, traj.info
    d = check_law(sch, traj, "flight", {"theta": "hold"}, bound={"theta": 600 * 0.025})
    for phase in ("front_only", "both_down_end"):
        check_law(sch, traj, phase, {"theta": "hold"}, bound={"theta": 600 * 0.1})
    unbounded = solve(load_schedule(None, {"knots": 10, "jump_height": 0.25}))
    need = next(t for t in unbounded.info["transitions"] if t["phase"] == "flight")["actuators"]["theta"]["impulse"]
    assert abs(need) > 600 * 0.025  # the bound is active: without it the hold takes more


# ----------------------------------------------------------------------------- torque-limited schedules
def test_torque_limited_joint_cannot_hold_without_a_bound(tmp_path):
    raw = yaml.safe_load((SCHEDULES / "ollie_motor.yaml").read_text())
    raw["phases"][2]["enter"][0]["actuators"] = {"theta": "hold"}
    path = tmp_path / "unbounded.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ScheduleError, match=r"torque-limited, so it cannot take an unbounded impulse"):
        load_schedule(path)
    del raw["phases"][2]["enter"][0]["actuators"]  # undeclared: the default hold is unbounded, so refused too
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ScheduleError, match=r"found nothing"):
        load_schedule(path)


@pytest.mark.parametrize("name", sorted(p.name for p in SCHEDULES.glob("*.yaml")))
@pytest.mark.parametrize("law", ["hold", "free"])
def test_no_shipped_schedule_gives_a_torque_limited_joint_an_unbounded_impulse(name, law):
    """Every impact of every shipped schedule: a torque-limited joint is free or its impulse has finite bounds in the NLP."""
    from ollie_mb.transcription.formulation import build_nlp
    from ollie_mb.transcription.impacts import impulse_bounds

    params = yaml.safe_load((SCHEDULES / name).read_text()).get("parameters") or {}
    wanted = {"knots": 4, "pole_at_impact": law, "knots_load": 4, "knots_pop": 4, "knots_rise": 4}
    sch = load_schedule(SCHEDULES / name, {k: v for k, v in wanted.items() if k in params})  # (what it has)
    nlp = build_nlp(sch)
    limited = [n for n, js in sch.spec.joints.items()
               if js.control == "acceleration" and (js.effort is not None or js.torque_speed is not None)]
    forced = [n for n, js in sch.spec.joints.items() if js.control == "effort"]  # no impulse variable at all
    assert not any(f"actuator holds v[{n}]" in lab or f"impulse of {n} within" in lab for n in forced for lab in nlp.g_labels)
    for tr in nlp.transitions:
        if tr.touchdown is None:
            continue
        for n in limited:
            act, _ = tr.actuators[n]
            lo, hi = impulse_bounds(sch.spec.joints[n], act, 0.0)
            assert np.isfinite(lo) and np.isfinite(hi), f"{name}: {n} at {tr.touchdown.touchdown}: unbounded impulse"
            if act.law == "hold":
                rows = [lab for lab in nlp.g_labels if f"impulse of {n} within" in lab and
                        lab.startswith(f"entering phase {sch.spec.phases[tr.phase].name}:")]
                assert rows, f"{name}: no bound row on {n}'s impulse"


def test_reproduction_declares_hold_and_says_so():
    raw = yaml.safe_load((SCHEDULES / "ollie.yaml").read_text())
    assert raw["parameters"]["pole_at_impact"] == "hold"
    sch = load_schedule(None, {"knots": 4})
    for ph in sch.spec.phases:
        for ev in ph.enter:
            if isinstance(ev, Touchdown):
                act, declared = ev.actuator("theta")
                assert act.law == "hold" and declared


# ----------------------------------------------------------------------------- verify checks the declared law
def test_verify_judges_the_declared_law(tmp_path, rod_hold):
    """A held solution checked against a schedule that declares the arm free (or bounded) fails at the impact."""
    from ollie_mb.verify import verify_trajectory

    sch_hold, held = rod_hold
    ok = verify_trajectory(held, sch_hold)
    assert not [p for p in ok["problems"] if "entering flat" in p and ("law" in p or "impulse" in p)], ok["problems"]
    (tmp_path / "free").mkdir()
    sch_free = load_schedule(rod_schedule(tmp_path / "free", "free"))
    rep = verify_trajectory(held, sch_free)
    assert any("arm is free at the impact but takes an impulse" in p for p in rep["problems"]), rep["problems"]
    assert any("arm_dot after the impact differs from the newton law" in p for p in rep["problems"])
    (tmp_path / "bounded").mkdir()
    need = abs(next(t for t in held.info["transitions"] if t["phase"] == "flat")["actuators"]["arm"]["impulse"])
    sch_b = load_schedule(rod_schedule(tmp_path / "bounded", {"law": "hold", "duration": 0.5 * need / 20.0}, effort=20.0))
    rep = verify_trajectory(held, sch_b)
    assert any("arm's impulse" in p and "outside its declared bound" in p for p in rep["problems"]), rep["problems"]


# ----------------------------------------------------------------------------- the true apex and the timing
def _trapezoidal_peak(traj, joint):
    """The highest value of a joint over the trajectory: in each interval the trapezoidal rule's q is the
    quadratic q_k + v_k s + (v_k1 - v_k) s^2 / (2 h); its vertex is where the linear v crosses zero."""
    j = traj.joints.index(joint)
    best, tb = -np.inf, None
    for k in range(len(traj.t) - 1):
        if traj.phase[k] != traj.phase[k + 1]:
            continue
        h = traj.t[k + 1] - traj.t[k]
        q0, v0, v1 = traj.q[k, j], traj.v[k, j], traj.v[k + 1, j]
        cands = [(q0, 0.0), (traj.q[k + 1, j], h)]
        if v0 > 0 > v1:
            s = h * v0 / (v0 - v1)
            cands.append((q0 + v0 * s + (v1 - v0) * s * s / (2 * h), s))
        for val, s in cands:
            if val > best:
                best, tb = val, traj.t[k] + s
    return best, tb


def test_true_peak_of_the_middle_knot_schedule_and_of_the_peak_schedule():
    mid = solve(load_schedule(None, {"knots": 10}))
    peak = solve(load_schedule(SCHEDULES / "ollie_peak.yaml", {"knots": 10}))
    assert mid.success and peak.success
    pm, pp = mid.info["peaks"]["apex"], peak.info["peaks"]["apex"]
    best, tb = _trapezoidal_peak(mid, "y")
    assert pm["requested"] == pytest.approx(0.3) and pm["value_at_knot"] == pytest.approx(0.3, abs=1e-7)
    assert pm["peak"] == pytest.approx(best, abs=1e-9) and pm["t_peak_s"] == pytest.approx(tb, abs=1e-9)
    assert pm["peak"] > 0.3 + 1e-3  # the middle knot is not the highest point
    assert pm["unit"] == "m"
    # the peak schedule: the highest point is the knot between rising and falling, at the requested height
    assert pp["peak"] == pytest.approx(0.3, abs=1e-7)
    assert pp["t_peak_s"] == pytest.approx(peak.info["report"]["peak_time"], abs=1e-9)
    assert _trapezoidal_peak(peak, "y")[0] == pytest.approx(0.3, abs=1e-7)


def test_durations_on_a_bound_are_named(tmp_path):
    traj = solve(load_schedule(None, {"knots": 8, "time_weight": 0.0}))
    assert traj.success
    for ph in traj.info["phases"]:
        lo, hi = ph["bounds_s"]
        on = ph["duration_s"] >= hi * (1 - 1e-5)
        assert (ph["at_bound"] == "max") == on, ph
    assert sum(ph["at_bound"] == "max" for ph in traj.info["phases"]) >= 3  # the paper's objective waits at t_max
