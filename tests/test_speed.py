"""The fast solve path: coarse-to-fine start, solver reuse, refused requests, progress lines.

All on coarse grids (a few knots per phase); speed itself is shown by
experiments/benchmark.py, not asserted here.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import run_cli


def _schedule(knots=12, start="cold", coarse_knots=6, **over):
    from ollie_mb.schedule import load_schedule

    sch = load_schedule(None, {"knots": knots, **over})
    return sch.with_solver(start=start, coarse_knots=coarse_knots)


def test_coarse_start_reaches_the_cold_optimum():
    from ollie_mb.solve.solver import Solver

    cold = Solver.create(_schedule(start="cold")).run()
    fast = Solver.create(_schedule(start="coarse")).run()
    assert cold.success and fast.success, (cold.info["status"], fast.info["status"])
    assert fast.info["start"]["mode"] == "coarse" and fast.info["start"]["coarse"]["knots"] == 30
    assert cold.info["start"] == "cold"
    assert fast.info["objective"] == pytest.approx(cold.info["objective"], rel=1e-6)
    assert np.max(np.abs(fast.q - cold.q)) < 1e-4  # the same motion, knot by knot


def test_coarse_multipliers_map_by_label_and_time_step():
    """Mapped multipliers are those of the same row on the coarse grid, scaled by the step ratio."""
    from ollie_mb.solve.coarse import coarse_schedule, map_point
    from ollie_mb.transcription.formulation import build_nlp

    sch = _schedule(knots=12)
    fine, coarse = build_nlp(sch), build_nlp(coarse_schedule(sch, 6))
    lam_g_c = np.arange(1.0, len(coarse.g_labels) + 1)
    lam_x, lam_g = map_point(fine, coarse, np.zeros(len(coarse.x_labels)), np.zeros(len(coarse.x_labels)),
                             lam_g_c, np.zeros(len(fine.x_labels)))
    lab_c = {lab: i for i, lab in enumerate(coarse.g_labels)}
    # a transition row exists once on both grids: taken as is
    row = next(lab for lab in fine.g_labels if lab.startswith("entering phase flight") and "touches" in lab)
    assert lam_g[fine.g_labels.index(row)] == lam_g_c[lab_c[row]]
    # the last knot of a phase maps to the last coarse knot, times (6-1)/(12-1)
    row = "phase flight, knot 11: dynamics of joint x"
    assert lam_g[fine.g_labels.index(row)] == pytest.approx(lam_g_c[lab_c["phase flight, knot 5: dynamics of joint x"]] * 5 / 11)
    assert np.all(lam_g != 0)  # every fine row found its coarse row


def test_kickoff_height_of_the_requirement_is_the_geometry():
    """The shipped requirement's minimum is the CoM height with back wheel and tail on the ground,
    found here numerically from the URDF's frames (not from the schedule's formula)."""
    from ollie_mb.model import solve_configuration
    from ollie_mb.schedule import load_schedule

    sch = load_schedule(None, {"knots": 4})
    model, spec = sch.model, sch.spec
    q = np.array([0.0, 0.2, 0.5, np.pi / 2])
    sol = solve_configuration(model, q, {"back_axle": spec.points["back"].height, "tail_tip": 0.0}, ["y", "phi"],
                              fixed={"x": 0.0, "theta": np.pi / 2})
    (req,) = spec.requires
    assert req.min == pytest.approx(sol[model.joint_index("y")], abs=1e-9)
    assert req.min == pytest.approx(0.2256, abs=1e-4)  # Table 1's geometry, as the issue states


def test_height_below_kickoff_is_refused_before_solving(capsys, tmp_path):
    rc, out, err = run_cli(capsys, "solve", "--height", "0.2", "--out", str(tmp_path / "o"), "--no-plot")
    assert rc == 2
    assert "requires[0]" in err and "kick-off" in err and "0.2256" in err and "Traceback" not in err
    assert "building the NLP" not in out
    assert not (tmp_path / "o" / "solution.json").exists()


def test_progress_quiet_in_a_pipe_and_on_request(capsys, tmp_path):
    args = ("solve", "--set", "knots=8", "--no-plot", "--no-verify")
    rc, out, err = run_cli(capsys, *args, "--out", str(tmp_path / "a"))  # capsys: not a terminal
    assert rc == 0 and "iteration" not in err
    rc, out, err = run_cli(capsys, *args, "--out", str(tmp_path / "b"), "--progress")
    assert rc == 0
    lines = [ln for ln in err.splitlines() if "iteration" in ln]
    assert lines and "objective" in lines[0] and "violation" in lines[0]


def test_failed_coarse_solve_is_the_answer_without_a_fine_try():
    """coarse_fail_iter 0: a request the coarse grid cannot meet ends there (its result, marked failed,
    saying the fine grid was not tried), and the fine grid's IPOPT is never compiled."""
    from ollie_mb.solve.solver import Solver

    sch = _schedule(jump_height=2.0)
    sch = sch.with_solver(**{"start": "coarse", "coarse_max_iter": 15, "coarse_fail_iter": 0})
    solver = Solver.create(sch)
    assert solver._nlp is None  # the coarse grid's only: the fine one waits until needed
    traj = solver.run()
    i = traj.info
    assert not traj.success
    assert i["start"]["fine"] == "not tried" and "coarse_fail_iter = 0" in i["start"]["fine_not_tried"]
    assert i["grid"] == "coarse" and i["knots"] == 30 and i["requested_knots"] == 60
    assert i["iterations"] == i["start"]["coarse"]["iterations"] == 15
    assert i["max_violation"] > 1e-3 and i["worst_constraint"]
    assert solver._nlp is None  # not transcribed: the fine grid's NLP is made when first needed
    assert solver.nlp.total_knots == 60  # ... and then it is there

    # a second coarse grid, tried when the first fails, built only then; its verdict is the answer
    sch = sch.with_solver(**{"coarse_retry_knots": 9})
    solver = Solver.create(sch)
    two = solver.run()
    j = two.info
    assert not two.success and j["start"]["fine"] == "not tried"
    assert j["start"]["coarse_first"]["knots"] == 30 and j["start"]["coarse"]["knots"] == j["knots"] == 45
    assert j["ipopt_time_s"] > j["start"]["coarse_first"]["ipopt_time_s"]  # both grids' IPOPT time
    assert solver._nlp is None  # the two coarse grids only; the fine one still not built
    sch = sch.with_solver(**{"coarse_retry_knots": 0})

    # with a budget the fine grid is tried, within it
    sch = sch.with_solver(**{"coarse_fail_iter": 4})
    solver = Solver.create(sch)
    tried = solver.run()
    assert not tried.success and "fine" not in tried.info["start"]
    assert tried.info["knots"] == 60 and tried.info["iterations"] <= 4
    assert solver._nlp is not None and tried.info["build_time_s"] > solver.coarse.build_time_s  # its build counted


def test_the_retry_grid_starts_from_the_first_grids_last_iterate(monkeypatch):
    """solver.coarse_retry_from: first_grid (the default) starts the retry grid from the failed first
    grid's last iterate, resampled (its phases' end knots are that iterate's); guess from the default guess."""
    import ollie_mb.solve.solver as S
    from ollie_mb.solve.guess import default_guess

    calls = []
    call = S.Solver._call

    def recording(self, fn, stage="", **kw):
        res, st = call(self, fn, stage=stage, **kw)
        calls.append((self, stage, np.array(kw["x0"], float).ravel(), np.array(res["x"], float).ravel(), st))
        return res, st

    monkeypatch.setattr(S.Solver, "_call", recording)
    sch = _schedule().with_solver(start="coarse", coarse_max_iter=3, coarse_retry_knots=9)
    one = S.Solver.create(sch).run()
    (first, _, _, x_last, st1), (retry, stage, x0, _, _) = calls[:2]
    assert not st1["success"] and stage == "retry grid" and retry.nlp.total_knots > first.nlp.total_knots
    assert one.info["start"]["coarse"]["start"] == "the first grid's last iterate"
    q_last, q0 = x_last[first.nlp.q_idx], x0[retry.nlp.q_idx]
    for a, b in zip(first.nlp.phases, retry.nlp.phases):  # each phase's first and last knot: the same positions
        for ka, kb in ((a.start, b.start), (a.start + a.knots - 1, b.start + b.knots - 1)):
            assert np.allclose(q0[kb], q_last[ka], atol=1e-12)
    assert np.max(np.abs(x0 - default_guess(retry.nlp))) > 1e-3  # not the guess

    calls.clear()
    two = S.Solver.create(sch.with_solver(coarse_retry_from="guess")).run()
    assert two.info["start"]["coarse"]["start"] == "the default guess"
    retry, _, x0, _, _ = calls[1]
    assert np.array_equal(x0, np.asarray(default_guess(retry.nlp), float).ravel())


def test_the_first_grid_gives_way_to_the_retry_grid_at_its_checkpoint(monkeypatch):
    """solver.coarse_retry_after / coarse_retry_violation: the first coarse grid is stopped at that iteration
    when its largest violation is above the limit, and the retry grid starts from that iterate; below the
    limit, or without a retry grid, the first grid runs to its own verdict."""
    import ollie_mb.solve.solver as S
    from ollie_mb.solve.progress import PROGRESS

    calls = []
    call = S.Solver._call

    def recording(self, fn, stage="", **kw):
        res, st = call(self, fn, stage=stage, **kw)
        calls.append((self, kw.get("checkpoint"), st, PROGRESS.stopped))
        return res, st

    monkeypatch.setattr(S.Solver, "_call", recording)
    base = _schedule(knots=30, start="coarse", coarse_knots=6).with_solver(coarse_retry_knots=12, coarse_max_iter=200)
    # a limit no iterate of iteration 2 meets: given up there, the retry grid solved instead
    traj = S.Solver.create(base.with_solver(coarse_retry_after=2, coarse_retry_violation=1e-12)).run()
    (first, check, st1, stopped), (retry, check2, _, _) = calls[:2]
    assert check == (2, 1e-12) and check2 is None
    assert st1["return_status"] == "User_Requested_Stop" and st1["iter_count"] == 2 and stopped > 1e-12
    assert retry.nlp.total_knots > first.nlp.total_knots
    f = traj.info["start"]["coarse_first"]
    assert f["iterations"] == 2 and "after 2 iterations above solver.coarse_retry_violation = 1e-12" in f["given_up"]
    assert traj.success and traj.info["start"]["coarse"]["knots"] == retry.nlp.total_knots
    from ollie_mb.solve.summary import summary_lines

    assert f"before it 2 on the first grid, {first.nlp.total_knots} knots, given up: its largest violation" in summary_lines(traj)[1]
    # a limit every iterate meets: the first grid runs on to its optimum, no retry
    calls.clear()
    traj = S.Solver.create(base.with_solver(coarse_retry_after=2, coarse_retry_violation=1e9)).run()
    assert calls[0][2]["success"] and calls[0][3] is None and "coarse_first" not in traj.info["start"]
    # no checkpoint without a retry grid finer than the first (nor with coarse_retry_after 0)
    for over in ({"coarse_retry_knots": 0}, {"coarse_retry_knots": 40}, {"coarse_retry_after": 0}):
        calls.clear()
        sch = base.with_solver(**{"coarse_retry_after": 2, "coarse_retry_violation": 1e-12, **over})
        assert S.retry_checkpoint(sch.to_problem()) is None
        S.Solver.create(sch).run()
        assert calls[0][1] is None and calls[0][2]["iter_count"] > 2


def test_the_fine_stage_options_unless_the_schedule_chooses(monkeypatch):
    """The fine stage of a coarse-to-fine start gets IPOPT's fast step computation, MUMPS's AMD ordering
    (mumps_pivot_order 0) and its start pushed 1e-4 inside the bounds; a schedule's own solver.options of
    those names are kept there, and the coarse grid keeps IPOPT's and MUMPS's defaults."""
    import ollie_mb.solve.solver as S

    seen = []
    function = S.Solver.function

    def recording(self, extra):
        seen.append(dict(self.ipopt, **(extra or {})))
        return function(self, extra)

    monkeypatch.setattr(S.Solver, "function", recording)
    traj = S.Solver.create(_schedule(start="coarse")).run()
    assert traj.success
    fine = seen[-1]
    assert fine["warm_start_init_point"] == "yes"  # the fine stage
    assert fine["mumps_pivot_order"] == 0 and fine["fast_step_computation"] == "yes"
    pushes = ("warm_start_bound_push", "warm_start_bound_frac", "warm_start_slack_bound_push", "warm_start_slack_bound_frac")
    assert all(fine[k] == 1e-4 for k in pushes) and fine["warm_start_mult_bound_push"] == 1e-9
    assert all("mumps_pivot_order" not in o and "fast_step_computation" not in o for o in seen[:-1])  # coarse
    assert S.WARM_START_OPTIONS["warm_start_bound_push"] == 1e-9  # other warm starts (a co-design's) unchanged
    seen.clear()
    sch = _schedule(start="coarse").with_solver(options={"mumps_pivot_order": 5, "fast_step_computation": "no",
                                                         "warm_start_bound_push": 1e-6})
    assert S.Solver.create(sch).run().success
    assert {(o["mumps_pivot_order"], o["fast_step_computation"]) for o in seen} == {(5, "no")}
    assert {o["warm_start_bound_push"] for o in seen} == {1e-6} and seen[-1]["warm_start_bound_frac"] == 1e-4


def test_coarse_infeasibility_verdict_skips_the_fine_try():
    from ollie_mb.solve.solver import fine_skip_reason

    assert "infeasible" in fine_skip_reason("Infeasible_Problem_Detected", 150)
    assert fine_skip_reason("Maximum_Iterations_Exceeded", 150) == ""
    assert "coarse_fail_iter = 0" in fine_skip_reason("Maximum_Iterations_Exceeded", 0)


def test_cli_says_the_full_grid_was_not_tried(capsys, tmp_path):
    from ollie_mb.resources import default_schedule

    text = default_schedule().read_text()
    shipped = ("coarse_knots: 20", "coarse_retry_knots: 40", "coarse_max_iter: 100", "coarse_fail_iter: 0")
    assert all(f in text for f in shipped)  # the shipped choice this test scales down
    text = (text.replace("coarse_knots: 20", "coarse_knots: 3").replace("coarse_retry_knots: 40", "coarse_retry_knots: 4")
            .replace("coarse_max_iter: 100", "coarse_max_iter: 10"))
    path = tmp_path / "ollie.yaml"
    path.write_text(text)
    rc, out, err = run_cli(capsys, "solve", "--schedule", str(path), "--set", "knots=8", "--height", "2",
                           "--out", str(tmp_path / "o"), "--no-plot")
    assert rc == 1 and "Traceback" not in err
    # the first coarse grid (15 knots) failed, then the second (20 knots): its verdict is the answer
    assert "on a coarse grid (20 knots) IPOPT did not converge within 10 iterations" in err and "the full grid (40 knots) was not tried" in err
    assert "largest violation" in err
    import json

    info = json.loads((tmp_path / "o" / "solution.json").read_text())
    assert info["success"] is False and info["knots"] == 20


def test_sweeps_of_a_coarse_start_go_cold_by_default():
    from ollie_mb.sweep.core import warm_by_default

    assert warm_by_default(_schedule(knots=12, start="cold"))
    assert not warm_by_default(_schedule(knots=12, start="coarse", coarse_knots=6))
    assert warm_by_default(_schedule(knots=6, start="coarse", coarse_knots=6))  # nothing to coarsen
