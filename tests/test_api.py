"""The public Python API of ``ollie_mb`` (README: "Python API")."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest


def test_import_is_cheap_and_lazy():
    """``import ollie_mb`` loads neither CasADi nor the compiled bridge (they load on first use)."""
    code = "import sys, ollie_mb; print('casadi' in sys.modules, 'ollie_mb._pinocchio_casadi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


def test_every_public_name_resolves():
    import ollie_mb as om

    for name in om.__all__:
        assert getattr(om, name) is not None, name
    with pytest.raises(AttributeError):
        om.no_such_name  # noqa: B018


def test_ten_line_path(tmp_path):
    """load -> solve -> verify -> write -> read back, on a coarse grid, through the public names only."""
    import ollie_mb as om

    schedule = om.load_schedule(None, {"knots": 10})
    traj = om.solve(schedule)
    assert traj.success, traj.info
    # the requested height holds at the middle knot, read from the written file (not the solver's own report)
    folder = traj.write(tmp_path / "out")
    back = om.Trajectory.read(folder)
    k = len(back.t) // 2
    assert back.q[k, back.joints.index("y")] == pytest.approx(schedule.parameters["jump_height"], abs=1e-6)
    assert np.allclose(back.q, traj.q)
    report = om.verify(back, schedule)
    assert "verdict" in report and isinstance(report["ok"], bool)
    page = om.write_html([back], tmp_path / "page.html", schedule=schedule)
    assert page.stat().st_size > 10_000


def test_bad_input_is_a_public_error(tmp_path):
    import ollie_mb as om

    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n")
    with pytest.raises(om.InputError):
        om.load_schedule(bad)


def test_every_subcommand_is_registered():
    """The CLI registers its subcommands explicitly: none disappears silently (an import error is an error)."""
    import argparse

    from ollie_mb.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == {"model", "solve", "schedule", "sweep", "view", "verify", "track"}


# ---------------------------------------------------------------- what a Drake or Crocoddyl user expects (issue 29)
@pytest.fixture(scope="module")
def coarse():
    import ollie_mb as om

    return om.load_schedule(None, {"knots": 10})


def test_solve_takes_ipopt_options_an_iteration_limit_and_a_progress_callback(coarse):
    import ollie_mb as om

    seen = []
    traj = om.solve(coarse, progress=seen.append, max_iter=4)
    assert not traj.success and traj.info["status"] == "Maximum_Iterations_Exceeded" and traj.info["iterations"] == 4
    assert seen and {"stage", "iteration", "objective", "violation"} <= set(seen[-1]) and seen[-1]["iteration"] <= 4
    # an IPOPT option by IPOPT's name reaches IPOPT: a looser tolerance ends sooner than the default's
    tight, loose = om.solve(coarse), om.solve(coarse, ipopt={"tol": 1e-2, "constr_viol_tol": 1e-2,
                                                               "acceptable_tol": 1e-2})
    assert tight.success and loose.info["iterations"] < tight.info["iterations"]
    with pytest.raises(om.InputError, match=r"solve\(ipopt=...\): solver.options.no_such_option"):
        om.solve(coarse, ipopt={"no_such_option": 1})
    for bad in ({"verbose": "loud"}, {"max_iter": -1}, {"progress": 3}, {"ipopt": [("tol", 1)]}):
        with pytest.raises(om.InputError, match=f"solve\\({next(iter(bad))}="):
            om.solve(coarse, **bad)


def test_verbose_shows_ipopts_own_log(coarse, capfd):
    import ollie_mb as om

    om.solve(coarse, max_iter=2)
    assert "iter    objective" not in capfd.readouterr().out
    om.solve(coarse, verbose=True, max_iter=2)
    assert "iter    objective" in capfd.readouterr().out


def test_the_result_holds_ipopts_iteration_history(coarse, tmp_path):
    """One record per IPOPT run (a coarse-to-fine start: the coarse grid's, then the fine grid's), iteration 0
    the start; the last objective is the result's; written to and read back from solution.json."""
    import ollie_mb as om

    traj = om.solve(coarse)
    (h,) = traj.info["history"]
    assert h["stage"] == "solve" and len(h["objective"]) == traj.info["iterations"] + 1
    assert h["objective"][-1] == pytest.approx(traj.info["objective"], rel=1e-9)
    assert len(h["primal_infeasibility"]) == len(h["dual_infeasibility"]) == len(h["barrier"]) == len(h["objective"])
    staged = om.solve(om.load_schedule(None, {"knots": 30}).with_solver(start="coarse", coarse_knots=8))
    stages = [r["stage"] for r in staged.info["history"]]
    assert stages[0] == "first grid" and stages[-1] == "fine grid", stages
    assert staged.info["history"][0]["knots"] < staged.info["history"][-1]["knots"] == staged.info["knots"]
    back = om.Trajectory.read(traj.write(tmp_path / "o"))
    assert back.info["history"] == traj.info["history"]


def test_the_state_reads_by_joint_name(coarse):
    import ollie_mb as om

    traj = om.solve(coarse)
    st = traj.state(1.0)
    q, v = st  # still the (q, v) pair
    j = traj.joints.index("theta")
    assert st["theta"] == q[j] and st["theta_dot"] == v[j] and st.t == 1.0
    assert st.as_dict()["y_dot"] == v[traj.joints.index("y")]
    with pytest.raises(KeyError, match="the joints are x, y, phi, theta"):
        st["psi"]


def test_summary_and_plot_are_public(coarse, tmp_path):
    import ollie_mb as om
    from ollie_mb.solve.summary import summary_lines

    traj = om.solve(coarse)
    assert om.summary(traj) == "\n".join(summary_lines(traj)) and om.summary(traj).startswith("status ")
    png = om.plot(traj, tmp_path / "t.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("call, words", [
    (lambda om: om.solve(42), "a schedule file's path; found int 42"),
    (lambda om: om.verify(42), "verify: expected a Trajectory"),
    (lambda om: om.Trajectory.read(42), "Trajectory.read: expected a result folder's path"),
    (lambda om: om.load_schedule(42), "load_schedule: expected a schedule file's path"),
    (lambda om: om.load_schedule(None, [("knots", 3)]), "load_schedule: overrides: expected a dict"),
    (lambda om: om.load_model(None), "load_model: expected a URDF or xacro file's path"),
    (lambda om: om.write_html([1], "x.html"), "write_html: expected a Trajectory or a non-empty list of them; found list of int"),
])
def test_a_wrong_type_gets_a_message_naming_the_function_and_what_it_takes(call, words):
    """Not ``'int' object has no attribute 'info'`` (issue 29)."""
    import ollie_mb as om

    with pytest.raises(TypeError) as exc:
        call(om)
    assert words in str(exc.value)


def test_a_path_is_taken_where_a_schedule_or_a_result_goes(tmp_path):
    import ollie_mb as om
    from ollie_mb.resources import default_schedule

    traj = om.solve(str(default_schedule()), max_iter=0)  # a schedule file's path, as load_schedule would read it
    assert traj.info["iterations"] == 0 and traj.info["schedule_name"] == "ollie"
    folder = om.solve(om.load_schedule(None, {"knots": 10})).write(tmp_path / "o")
    assert om.verify(folder).verdict == om.verify(str(folder)).verdict == om.verify(om.Trajectory.read(folder)).verdict
