"""ollie_mb.verify: the independent re-simulation check of a written trajectory.

A reduced ollie (40 knots per phase) is solved once per module (warm-started
from a 20-knot solve, which is what makes it fast), written to a temporary
folder, and verified as written; copies of the folder are then perturbed on
purpose (a force column scaled, a height shifted, a bound broken, the file made
unreadable, the schedule edited) and each perturbation must be caught and named.
The numeric dynamics the check relies on are compared with Pinocchio's own
constrained forward dynamics and with finite differences.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ollie_mb.cli import main
from ollie_mb.schedule import load_schedule
from ollie_mb.solve.solver import Solver, solve
from ollie_mb.trajectory import Trajectory
from ollie_mb.verify import verify_trajectory
from ollie_mb.numeric import NumericModel

KNOTS = 40


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def fine(tmp_path_factory):
    coarse = solve(load_schedule(None, {"knots": KNOTS // 2}))
    sch = load_schedule(None, {"knots": KNOTS})
    traj = Solver.create(sch).run(warm=coarse if coarse.success else None)
    assert traj.success, traj.info["status"]
    folder = tmp_path_factory.mktemp("fine")
    traj.write(folder)
    return folder, sch


@pytest.fixture(scope="module")
def fine_report(fine):
    folder, _ = fine
    traj = Trajectory.read(folder)
    return verify_trajectory(traj, traj.load_schedule())


@pytest.fixture(scope="module")
def baseline_open_loop(fine):
    """Problems of the unperturbed folder under --no-shadow (the perturbation tests use it too)."""
    folder, _ = fine
    traj = Trajectory.read(folder)
    return verify_trajectory(traj, traj.load_schedule(), shadow=False)["problems"]


@pytest.fixture(scope="module")
def dynamics():
    sch = load_schedule(None, {"knots": 5})
    spec, model = sch.spec, sch.model
    controlled = [model.joint_index(n) for n, js in spec.joints.items() if js.control == "acceleration"]
    dyn = NumericModel(model.pinocchio, {n: p.frame for n, p in spec.points.items()}, controlled)
    return dyn, model.pinocchio, sch


def _copy(folder: Path, dest: Path) -> Path:
    shutil.copytree(folder, dest)
    return dest


def _edit_csv(folder: Path, edit) -> None:
    """``edit(header, rows)`` changes the rows (lists of strings) of trajectory.csv in place."""
    path = folder / "trajectory.csv"
    rows = list(csv.reader(io.StringIO(path.read_text())))
    edit(rows[0], rows[1:])
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    path.write_text(buf.getvalue())


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main(["verify", *map(str, argv)])
    out = capsys.readouterr()
    return code, out.out, out.err


# ----------------------------------------------------------------------------- numeric dynamics
def test_constrained_dynamics_match_pinocchio(dynamics):
    """The KKT solve (controlled accelerations prescribed) agrees with pin.forwardDynamics
    driven by the effort it returns, for each contact set of the ollie."""
    dyn, m, _ = dynamics
    rng = np.random.default_rng(1)
    d = m.createData()
    for contacts in ([], ["back"], ["front"], ["front", "back"]):
        for _ in range(3):
            q = np.array([rng.normal(), 0.1 + rng.uniform(0, 0.3), rng.uniform(-0.6, 0.6), rng.uniform(0.5, 2.6)])
            v = rng.normal(size=4)
            a_c = rng.normal(size=1) * 10
            a, lam, tau = dyn.solve(q, v, a_c, contacts)
            assert np.allclose(tau[dyn.f], 0, atol=1e-9), "free joints must need no effort"
            tau_in = np.zeros(m.nv)
            tau_in[dyn.c] = tau[dyn.c]
            if contacts:
                J = dyn.jz(q, contacts)
                pin.forwardKinematics(m, d, q, v, np.zeros(m.nv))
                gamma = np.array([pin.getFrameClassicalAcceleration(m, d, dyn.fid[c], pin.LOCAL_WORLD_ALIGNED).linear[2]
                                  for c in contacts])
                a_ref = pin.forwardDynamics(m, d, q, v, tau_in, J, gamma, 0.0)
                assert np.allclose(lam, d.lambda_c, rtol=1e-8, atol=1e-8)
            else:
                a_ref = pin.aba(m, d, q, v, tau_in)
            assert np.allclose(a, a_ref, rtol=1e-8, atol=1e-8)
            assert np.allclose(a[dyn.c], a_c)


def test_contact_acceleration_by_finite_differences(dynamics):
    """Along q(t) = q + v t + a t^2 / 2 with the solved a, the contact points' heights have
    zero second derivative (independent of Pinocchio's drift convention)."""
    dyn, m, _ = dynamics
    rng = np.random.default_rng(2)
    for contacts in (["back"], ["front", "back"]):
        q = np.array([0.3, 0.15, 0.3, 1.9])
        v = rng.normal(size=4)
        a, _, _ = dyn.solve(q, v, np.array([4.0]), contacts)
        h = 1e-4
        z = [dyn.heights(q + v * t + 0.5 * a * t * t, contacts) for t in (-h, 0.0, h)]
        zdd = (z[0] - 2 * z[1] + z[2]) / h**2
        assert np.allclose(zdd, 0, atol=1e-5), zdd


def test_newton_impact_law(dynamics):
    """Newton's law: the striking point rebounds at -e times its approach speed, the staying
    contact does not move, horizontal momentum is kept (vertical impulses only), and the
    controlled joint's velocity is continuous."""
    dyn, m, _ = dynamics
    q = np.array([0.0, 0.12, 0.4, 1.8])
    vm = np.array([0.3, -0.5, 1.5, 0.7])
    for strike, stay, e in (("tail", [], 0.8), ("back", ["front"], 0.0)):
        vp, P = dyn.newton(q, vm, strike, stay, e)
        Js = dyn.jz(q, [strike])[0]
        assert Js @ vp == pytest.approx(-e * (Js @ vm), abs=1e-12)
        for c in stay:
            assert dyn.jz(q, [c])[0] @ vp == pytest.approx(0, abs=1e-12)
        M = dyn.mass(q)
        assert (M @ (vp - vm))[0] == pytest.approx(0, abs=1e-9)  # x row: no horizontal impulse
        assert vp[dyn.c] == pytest.approx(vm[dyn.c])


# ----------------------------------------------------------------------------- the fine solve
def test_fine_solve_motion_within_tolerances(fine_report):
    """Every phase's re-simulation (open-loop, or shadowed for an open-loop unstable phase)
    stays within the default tolerances; impacts follow their law; no penetration, broken
    bound or constraint.  (Forces: see test_fine_solve_passes.)"""
    rep = fine_report
    assert len(rep["phases"]) == 5
    for ph in rep["phases"]:
        assert ph["state_ok"], (ph["name"], ph["problems"])
        assert ph["penetration_mm"] <= rep["tolerances"]["penetration_mm"]
        assert ph["bound_violation_max"] == 0.0
    assert [it["touchdown"] for it in rep["impacts"]] == ["tail", "front", "back"]
    for it in rep["impacts"]:
        assert it["ok"], it["problems"]
        assert it["velocity_error_max"] < rep["tolerances"]["impact_mm_s"]
    for tr in rep["transitions"]:
        assert tr["ok"], tr["problems"]
    # the apex (middle knot) of the re-simulated flight is the requested jump height
    assert rep["report"]["apex"]["resim"] == pytest.approx(0.3, abs=1e-3)
    # the stable phases need no shadowing; the single-wheel ones are open-loop unstable
    by_name = {ph["name"]: ph for ph in rep["phases"]}
    for name in ("both_down", "flight", "both_down_end"):
        assert by_name[name]["judged_by"] == "open-loop"
    non_force = [p for p in rep["problems"] if "force" not in p]
    assert non_force == []
    json.dumps(rep.to_json())  # JSON-able


def test_fine_solve_passes(fine_report):
    assert fine_report["ok"], fine_report["verdict"]


def test_alternating_forces_are_named_a_checkerboard(fine, tmp_path):
    """Knot forces that alternate around the re-simulated ones while their interval means agree fail the
    force check, and the problem says so (the pattern the trapezoidal rule leaves nearly free)."""
    folder = _copy(fine[0], tmp_path / "f")
    traj0 = Trajectory.read(folder)
    weight = verify_trajectory(traj0, traj0.load_schedule())["weight_N"]
    sl = traj0.phase_slice("both_down")

    def alternate(header, rows):
        i = header.index("R_back")
        for k in range(sl.start, sl.stop):  # +-10 % of the weight, knot by knot: interval means unchanged
            rows[k][i] = repr(float(rows[k][i]) + (0.1 if (k - sl.start) % 2 == 0 else -0.1) * weight)

    _edit_csv(folder, alternate)
    traj = Trajectory.read(folder)
    rep = verify_trajectory(traj, traj.load_schedule())
    both = next(ph for ph in rep["phases"] if ph["name"] == "both_down")
    assert not rep["ok"]
    assert both["force_error_rel"]["back"] == pytest.approx(0.1, abs=0.01)  # the knot error is the alternation
    assert both["force_error_interval_mean_rel"]["back"] < 0.01  # the interval means still agree
    mine = [p for p in rep["problems"] if p.startswith("phase both_down: force back")]
    assert len(mine) == 1 and "checkerboard" in mine[0], rep["problems"]
    assert all(ph["ok"] for ph in rep["phases"] if ph["name"] != "both_down")  # nothing else changed


def test_cli_passes_with_loose_force_tolerance(fine, capsys):
    folder, _ = fine
    code, out, _ = _run(capsys, folder, "--tol-force-rel", "1.5")
    assert code == 0, out
    assert "verdict: PASS" in out
    for name in ("both_down", "back_only", "flight", "front_only", "both_down_end"):
        assert name in out


# ----------------------------------------------------------------------------- perturbations
def test_scaled_force_fails(fine, baseline_open_loop, tmp_path, capsys):
    folder = _copy(fine[0], tmp_path / "f")

    def scale(header, rows):
        i = header.index("R_front")
        for r in rows:
            r[i] = repr(1.5 * float(r[i]))

    _edit_csv(folder, scale)
    code, out, _ = _run(capsys, folder, "--no-shadow")
    assert code == 1
    new = [p for p in out.splitlines() if "phase both_down: force front differs" in p]
    assert new, out
    assert not any("phase both_down: force front" in p for p in baseline_open_loop)
    assert "verdict: FAIL" in out


def test_height_shift_fails(fine, baseline_open_loop, tmp_path, capsys):
    folder = _copy(fine[0], tmp_path / "h")

    def shift(header, rows):
        i = header.index("y")
        for r in rows:
            if r[1] == "both_down":
                r[i] = repr(float(r[i]) + 0.005)

    _edit_csv(folder, shift)
    code, out, _ = _run(capsys, folder, "--no-shadow")
    assert code == 1
    assert "phase both_down: active contact front is 5 mm off its height" in out
    assert "entering back_only: y jumps by -5 mm" in out
    for p in baseline_open_loop:
        assert "off its height" not in p and "jumps" not in p


def test_broken_bound_fails(fine, baseline_open_loop, tmp_path, capsys):
    folder = _copy(fine[0], tmp_path / "b")
    sch = fine[1]
    hi = sch.spec.joints["theta"].acceleration[1]

    def spike(header, rows):
        i = header.index("theta_ddot")
        rows[KNOTS // 2][i] = repr(1.2 * hi)

    _edit_csv(folder, spike)
    code, out, _ = _run(capsys, folder, "--no-shadow")
    assert code == 1
    assert f"phase both_down: bound broken: theta_ddot = {1.2 * hi:.6g} at knot {KNOTS // 2}" in out
    assert not any("bound broken" in p for p in baseline_open_loop)


def test_unreadable_input_exit_2(fine, tmp_path, capsys):
    folder = _copy(fine[0], tmp_path / "u")
    (folder / "trajectory.csv").write_text("t,phase,x\nnot,a,number\n1,2\n")
    code, out, err = _run(capsys, folder)
    assert code == 2
    assert "trajectory.csv" in err and "Traceback" not in err
    code, _, err = _run(capsys, tmp_path / "missing")
    assert code == 2 and "solution.json" in err


def test_changed_schedule_exit_2(fine, tmp_path, capsys):
    folder = _copy(fine[0], tmp_path / "s")
    info = json.loads((folder / "solution.json").read_text())
    copy = tmp_path / "ollie_copy.yaml"
    shutil.copy(info["schedule"]["path"], copy)
    info["schedule"]["path"] = str(copy)
    (folder / "solution.json").write_text(json.dumps(info))
    traj = Trajectory.read(folder)
    assert traj.load_schedule().total_knots == 5 * KNOTS  # the recorded knots, not the file's default
    copy.write_text(copy.read_text() + "\n# edited after the solve\n")
    code, _, err = _run(capsys, folder)
    assert code == 2 and str(copy) in err and "changed" in err
    copy.unlink()
    code, _, err = _run(capsys, folder)
    assert code == 2 and str(copy) in err and "missing" in err
