"""The problem object (ollie_mb.problem): built in Python, solved, warm-started; the YAML route gives the same.

- the hopper of tests/tiny_problem.py built in Python and written as a schedule file
  transcribe to the same NLP (values of every row at random points, bounds, labels) and
  solve to the same optimum in the same number of iterations;
- the transcription, the guess and the solver never import the schedule package;
- a solved point warm-starts the same problem: the start is the solution, the end the same optimum;
- :meth:`Trajectory.state` follows the rule's interpolant between knots.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from tiny_problem import HOP_YAML, STANCE, hop_problem, hopper_model

from ollie_mb import problem as P
from ollie_mb.errors import ScheduleError
from nlp_compare import same_function
from ollie_mb.schedule import load_schedule
from ollie_mb.solve.guess import warm_start_point
from ollie_mb.solve.solver import Solver, solve
from ollie_mb.trajectory import Trajectory
from ollie_mb.transcription.formulation import build_nlp, transcribe

KNOTS = 8


@pytest.fixture(scope="module")
def hop(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hop")
    model = hopper_model(folder)
    (folder / "hop.yaml").write_text(HOP_YAML.format(knots=KNOTS, rule="trapezoidal"))
    prob = hop_problem(model, knots=KNOTS)
    traj = solve(prob)
    assert traj.success, traj.info
    return folder, model, prob, traj


def test_python_and_yaml_give_the_same_nlp_and_optimum(hop):
    folder, model, prob, traj = hop
    sch = load_schedule(folder / "hop.yaml")
    from_yaml = sch.to_problem()
    assert from_yaml.origin is sch and prob.origin is None
    a, b = transcribe(prob), build_nlp(sch)
    assert same_function(a, b)
    for k in ("lbx", "ubx", "lbg", "ubg"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert a.g_labels == b.g_labels and a.x_labels == b.x_labels
    other = solve(sch)
    assert other.success
    assert other.info["objective"] == traj.info["objective"]
    assert other.info["iterations"] == traj.info["iterations"]
    assert np.array_equal(other.q, traj.q)


def test_the_python_problem_solves_the_physics(hop):
    """The hop meets its knot constraint, lands plastically, and its solution names no schedule file."""
    _, _, prob, traj = hop
    k = prob.knot(P.Knot("end", "fly"))
    assert k == 2 * KNOTS - 1
    assert traj.q[k, 0] == pytest.approx(0.35, abs=1e-7)
    s = traj.phase_slice("land").start
    assert traj.v[s, 0] + traj.v[s, 1] == pytest.approx(0, abs=1e-7)  # the foot stops at the landing
    assert traj.v[s, 1] == pytest.approx(traj.v[s - 1, 1], abs=1e-7)  # the leg held through it
    assert traj.info["schedule"] is None and traj.info["schedule_name"] == "hop"
    assert traj.q[0, 0] + traj.q[0, 1] == pytest.approx(0, abs=1e-9) and traj.q[0, 1] == -STANCE


def test_written_python_result_reads_back(hop, tmp_path):
    _, _, _, traj = hop
    back = Trajectory.read(traj.write(tmp_path / "out"))
    assert np.allclose(back.q, traj.q) and back.info["schedule"] is None


@pytest.fixture(scope="module")
def ollie10():
    prob = load_schedule(None, {"knots": 10}).to_problem()
    solver = Solver.create(prob)
    traj = solver.run()
    assert traj.success, traj.info
    return solver, traj


def test_warm_start_from_the_solution(ollie10, tmp_path):
    """A solved trajectory warm-starts the same problem: on the same grid the start point is the
    solution's knots (positions, velocities, the controlled accelerations, forces and steps: the
    free joints' accelerations are differenced from the velocities, as for a file, and the impulses
    start at 0), and IPOPT returns to the same optimum, from memory and from the written files.

    (It does not converge in a few iterations: a primal-only start with IPOPT's default barrier
    parameter re-solves most of the way; see the report of this change.)"""
    solver, traj = ollie10
    x0 = warm_start_point(solver.nlp, traj)
    d = solver.nlp.unpack(x0)
    ctrl = solver.nlp.controlled
    assert np.allclose(d["q"], traj.q) and np.allclose(d["v"], traj.v) and np.allclose(d["a"][:, ctrl], traj.a[:, ctrl])
    assert all(np.allclose(d["forces"][p], traj.forces[p]) for p in traj.forces)
    assert d["h"] == pytest.approx([ph["step_s"] for ph in traj.info["phases"]])
    for start in (traj, Trajectory.read(traj.write(tmp_path / "out"))):
        again = solver.run(warm=start)
        assert again.success and again.info["warm_start"] is True and again.info["start"] == "warm"
        assert again.info["objective"] == pytest.approx(traj.info["objective"], rel=1e-8)
        assert np.allclose(again.q, traj.q, atol=1e-6)


def test_coarse_to_fine_on_a_python_problem(hop):
    """solver.start = coarse works on a problem without a schedule: the coarse grid has 4 knots per phase."""
    _, _, prob, traj = hop
    fine = prob.replace(solver=P.SolverOptions(start="coarse", coarse_knots=4))
    assert [p.knots for p in prob.coarsened(4).phases] == [4, 4, 4]
    assert prob.coarsened(KNOTS) is None
    out = solve(fine)
    assert out.success, out.info
    assert out.info["start"]["mode"] == "coarse" and out.info["start"]["coarse"]["knots"] == 12
    assert out.q[prob.knot(P.Knot("end", "fly")), 0] == pytest.approx(0.35, abs=1e-7)


def test_coarsened_keeps_the_allowed_durations():
    ph = P.Phase("a", (), 21, step=(0.01, 0.05))
    prob = P.HybridProblem(model=None, phases=(ph,))
    c = prob.coarsened(6).phases[0]
    assert c.knots == 6
    assert np.allclose(np.array(c.step) * (c.knots - 1), np.array(ph.step) * (ph.knots - 1))


def test_problem_refuses_names_it_does_not_declare():
    with pytest.raises(ScheduleError, match="no contact 'foot'"):
        P.HybridProblem(model=None, phases=(P.Phase("a", ("foot",), 3),))
    with pytest.raises(ScheduleError, match="no phase 'b'"):
        P.HybridProblem(model=None, phases=(P.Phase("a", (), 3),), events=(P.Event("b"),))
    with pytest.raises(ScheduleError, match="first phase"):
        P.HybridProblem(model=None, phases=(P.Phase("a", (), 3),), events=(P.Event("a"),))


def test_knot_references():
    prob = P.HybridProblem(model=None, phases=(P.Phase("a", (), 4), P.Phase("b", (), 5)))
    assert [prob.knot(P.Knot(i)) for i in ("start", "middle", "end", -1, 3)] == [0, 4, 8, 8, 3]
    assert [prob.knot(P.Knot(i, "b")) for i in ("start", "middle", "end", -2)] == [4, 6, 8, 7]
    with pytest.raises(ValueError, match="outside"):
        prob.knot(P.Knot(9))


def test_transcription_guess_and_solver_do_not_import_the_schedule():
    code = ("import sys, ollie_mb.transcription.formulation, ollie_mb.solve.guess, ollie_mb.solve.solver, ollie_mb.problem; "
            "print(any(m.startswith('ollie_mb.schedule') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"


@pytest.mark.parametrize("rule", ["trapezoidal", "hermite_simpson", "euler"])
def test_trajectory_state_follows_the_rule(rule):
    """Between two knots of a constant-acceleration motion the trapezoidal interpolant is exact; on a cubic
    the Hermite one is; Euler's is linear; at an impact (two knots at one time) the state after it."""
    a = 2.0
    t = np.array([0.0, 0.5, 1.0, 1.0, 1.5])
    if rule == "hermite_simpson":
        q = t**3
        v = 3 * t**2
        exact = lambda s: (s**3, 3 * s**2)  # noqa: E731
    else:
        q = 0.5 * a * t**2
        v = a * t
        exact = lambda s: (0.5 * a * s**2, a * s)  # noqa: E731
    v = v.copy()
    v[3] = -1.0  # the impact's velocity after
    traj = Trajectory(joints=["x"], controlled=[], t=t, phase=["p"] * 3 + ["r"] * 2, q=q[:, None], v=v[:, None],
                      a=np.zeros((5, 1)), forces={}, rule=rule)
    qs, vs = traj.state(0.8)
    if rule == "euler":
        assert qs[0] == pytest.approx(q[1] + 0.6 * (q[2] - q[1])) and vs[0] == pytest.approx(v[2])
    else:
        assert (qs[0], vs[0]) == pytest.approx(exact(0.8))
    assert traj.state(1.0)[1][0] == pytest.approx(-1.0)
