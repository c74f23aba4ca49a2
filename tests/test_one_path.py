"""One path from a problem to a trajectory: no cache on disk, no child process, the NLP shared in a process
only between problems that differ in bounds (``ollie_mb.solve.solver.SHARED``)."""

from __future__ import annotations

import os

import pytest


def test_a_yaml_text_is_parsed_once_and_each_caller_gets_its_own_copy():
    from ollie_mb import safe_yaml

    text = "a: [1, 2]\nb: {c: 3}\n"
    first = safe_yaml.load(text, "x.yaml")
    first["a"].append(99)
    first["b"]["c"] = 0
    again = safe_yaml.load(text, "x.yaml")
    assert again == {"a": [1, 2], "b": {"c": 3}}
    with pytest.raises(safe_yaml.YAMLInputError):
        safe_yaml.load("n: " + "9" * 30, "big.yaml")
    with pytest.raises(safe_yaml.YAMLInputError):  # an error is not remembered as a value
        safe_yaml.load("n: " + "9" * 30, "big.yaml")


def _schedule(**over):
    from ollie_mb.schedule import load_schedule

    return load_schedule(None, {"knots": 8, **over})


def test_an_nlp_is_shared_for_a_height_and_built_anew_for_structure():
    """Two problems that differ only in a knot constraint's limits share one NLP (retargeted: the rows' bounds
    the new problem's) and one IPOPT function; another constant inside a row, or another grid, gets its own."""
    from ollie_mb.problem import as_problem
    from ollie_mb.solve.solver import SHARED, Solver

    SHARED.items.clear()
    first = Solver.create(_schedule())
    high = Solver.create(_schedule(jump_height=0.4))
    assert high.nlp.assembly is first.nlp.assembly and high.solver is first.solver
    row = high.nlp.constraint_rows[0]
    assert high.nlp.lbg[row] == high.nlp.ubg[row] == 0.4 and first.nlp.lbg[row] == 0.3
    assert high.nlp.problem == as_problem(_schedule(jump_height=0.4))
    for other in ({"knots": 9}, {"e": 0.7}, {"impact_law": "guard"}):
        assert Solver.create(_schedule(**other)).nlp.assembly is not first.nlp.assembly, other
    a, b = first.run(), high.run()
    SHARED.items.clear()
    fresh = Solver.create(_schedule(jump_height=0.4)).run()
    assert a.success and b.success and fresh.success
    assert b.info["apex"] == pytest.approx(0.4, abs=1e-8)  # the shared solver took the new bound
    assert b.info["objective"] == pytest.approx(fresh.info["objective"], rel=1e-8)
    assert b.info["objective"] != pytest.approx(a.info["objective"], rel=1e-3)


def test_solve_runs_in_its_own_process_and_leaves_no_child(tmp_path, capsys):
    """``ollie-mb solve`` verifies and draws in its own process: its figure and files are written, and it has
    no child process when it returns (nothing it started outlives it)."""
    import psutil
    from conftest import run_cli

    out = tmp_path / "run"
    before = {p.pid for p in psutil.Process(os.getpid()).children(recursive=True)}
    code, _, err = run_cli(capsys, "solve", "--set", "knots=10", "--out", str(out))
    assert code in (0, 1, 3), err
    assert (out / "trajectory.png").stat().st_size > 0 and (out / "solution.json").is_file()
    assert {p.pid for p in psutil.Process(os.getpid()).children(recursive=True)} <= before
