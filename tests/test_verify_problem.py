"""verify works from the problem (ollie_mb.problem.HybridProblem), not from a schedule file.

- a problem built in Python (the hopper of tests/tiny_problem.py) is solved and verified in
  memory; the Trajectory the solver returns carries that problem, and ``ollie_mb.verify(traj)``
  uses it;
- verify never reads a schedule's YAML spec: with the schedule package made unimportable the
  Python problem still solves and verifies, and a changed problem (same schedule) changes the
  verdict;
- the problem is not written to the files: a trajectory read back has none, and verifying it
  (through the schedule recorded in solution.json, converted to a problem) gives the same report
  as verifying in memory.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
from tiny_problem import HOP_YAML, hop_problem, hopper_model

from ollie_mb import problem as P
from ollie_mb.trajectory import Trajectory

KNOTS = 6


@pytest.fixture(scope="module")
def hop(tmp_path_factory):
    from ollie_mb.solve.solver import solve

    folder = tmp_path_factory.mktemp("hopv")
    report = {"foot_vz": P.ReportItem(P.Quantity(frame="foot", derivative=1, axis="z"), P.Knot("middle", "fly")),
              "body_z": P.ReportItem(P.Quantity(joint="z"), P.Knot("end", "fly"))}
    prob = hop_problem(hopper_model(folder), knots=KNOTS, report=report)
    traj = solve(prob)
    assert traj.success, traj.info
    return folder, prob, traj


def test_the_solver_attaches_its_problem_and_verify_uses_it(hop):
    import ollie_mb as om

    _, prob, traj = hop
    assert traj.problem == prob and traj.problem.origin is None
    rep = om.verify(traj)  # no schedule anywhere: the attached problem
    assert rep.ok, rep.problems
    assert rep.to_json() == om.verify(traj, prob).to_json()
    import pickle

    assert pickle.loads(pickle.dumps(traj)).problem is None and traj.problem is not None  # a worker's result pickles
    bare = dataclasses.replace(traj, problem=None)
    with pytest.raises(om.InputError, match="schedule"):  # nothing to verify against: it says so
        om.verify(bare)


def test_report_quantities_read_as_the_constraints_and_verify_read_them(hop):
    """The solver's report figures are the quantities the knot constraints use: a frame's velocity is a
    velocity (the foot's vertical velocity is z_dot + leg_dot: the foot sits at z + leg), the same number
    verify's numeric Pinocchio gives."""
    import ollie_mb as om

    _, prob, traj = hop
    k = prob.knot(P.Knot("middle", "fly"))
    assert traj.info["report"]["foot_vz"] == pytest.approx(traj.v[k, 0] + traj.v[k, 1], abs=1e-12)
    assert abs(traj.info["report"]["foot_vz"]) > 0.01  # not zero ...
    assert abs(traj.info["report"]["foot_vz"] - (traj.q[k, 0] + traj.q[k, 1])) > 0.01  # ... nor the foot's height
    assert traj.info["report"]["body_z"] == pytest.approx(0.35, abs=1e-7)
    rep = om.verify(traj)["report"]
    assert rep["foot_vz"]["written"] == pytest.approx(traj.info["report"]["foot_vz"], abs=1e-9)


def test_verify_reads_the_problem_not_a_spec(hop):
    """The same trajectory against a problem whose knot constraint says 0.30 m (the solve's: 0.35 m) fails there."""
    from ollie_mb.verify import verify_trajectory

    _, prob, traj = hop
    moved = prob.replace(constraints=(P.KnotBound(P.Quantity(joint="z"), P.Knot("end", "fly"), 0.30, 0.30),))
    rep = verify_trajectory(traj, moved)
    assert not rep.ok
    assert any(p.startswith("constraints[0]: z = 0.35") for p in rep.problems), rep.problems
    assert rep["constraints"][0]["min"] == 0.30


def test_verify_without_the_schedule_package(tmp_path):
    """Solve and verify the Python hopper with ``ollie_mb.schedule`` unimportable: fails if verify (or the
    solver, or the report of the result) reaches for a schedule's spec."""
    tests = Path(__file__).parent
    code = (
        "import sys; sys.modules['ollie_mb.schedule'] = None\n"  # any import of it raises ImportError
        f"sys.path.insert(0, {str(tests)!r})\n"
        "from pathlib import Path\n"
        "from tiny_problem import hop_problem, hopper_model\n"
        "import ollie_mb as om\n"
        f"traj = om.solve(hop_problem(hopper_model(Path({str(tmp_path)!r})), knots=4))\n"
        "rep = om.verify(traj)\n"
        "print(traj.success, rep.ok, any(m.startswith('ollie_mb.schedule.') for m in sys.modules))\n"
    )
    # cwd: not the checkout, so the installed package (with its compiled bridge) is the one imported
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["True", "True", "False"]


def test_a_folder_is_verified_through_its_recorded_schedule(hop, tmp_path):
    """Solved from the hopper's schedule file: in memory the attached problem (origin: the schedule), from the
    folder the recorded schedule converted with to_problem(): the same report.  The files do not change with
    the problem attached."""
    import ollie_mb as om
    from ollie_mb.schedule import load_schedule

    folder, _, _ = hop
    (folder / "hop.yaml").write_text(HOP_YAML.format(knots=KNOTS, rule="trapezoidal"))
    sch = load_schedule(folder / "hop.yaml")
    traj = om.solve(sch)
    assert traj.success and traj.problem.origin is sch
    back = Trajectory.read(traj.write(tmp_path / "with"))
    assert back.problem is None
    dataclasses.replace(traj, problem=None).write(tmp_path / "without")
    for name in ("trajectory.csv", "solution.json", "effort.csv"):
        assert (tmp_path / "with" / name).read_bytes() == (tmp_path / "without" / name).read_bytes(), name
    mem, disk = om.verify(traj), om.verify(back)
    assert mem.ok, mem.problems
    assert disk.to_json() == mem.to_json()


def test_a_duration_on_its_bound_is_judged_by_the_sum_of_its_steps_tolerances(tmp_path):
    """Each of a phase's K - 1 steps may exceed its bound by the bounds' tolerance (1e-6 s); their sum, the
    duration, by K - 1 times that: a correct optimum over 150 knots was rejected by a 1e-6 s duration check."""
    import dataclasses

    import ollie_mb as om
    from tiny_problem import hop_problem, hopper_model

    prob = hop_problem(hopper_model(tmp_path), knots=6)
    traj = om.solve(prob)
    assert traj.success and om.verify(traj).ok
    sl = traj.phase_slice("stand")
    K = sl.stop - sl.start
    dur = float(traj.t[sl.stop - 1] - traj.t[sl.start])
    # the same plan judged against a bound its duration exceeds by 0.5 (then 2) x 1e-6 s per step
    for per_step, ok in ((0.5e-6, True), (2e-6, False)):
        tight = dur - per_step * (K - 1)
        phases = tuple(dataclasses.replace(ph, duration=(0.0, tight)) if ph.name == "stand" else ph for ph in prob.phases)
        rep = om.verify(traj, prob.replace(phases=phases))
        assert ("duration" not in rep.verdict) == ok, rep.verdict
