"""Grids of ``ollie-mb sweep``: points, scaled distances, the warm-start order, bad input (no solves here)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ollie_mb.errors import InputError
from ollie_mb.sweep import Item, distance, make_points, pick, scaled_coords, seeds
from conftest import run_cli


def _items(points):
    return [Item(i, p, c, dict(p), Path(f"/nowhere/{i}")) for i, (p, c) in enumerate(zip(points, scaled_coords(points)))]


def test_cartesian_and_zip_points():
    pts = make_points(["L", "w"], [[0.5, 0.4], [0.12, 0.10, 0.14]])
    assert len(pts) == 6 and pts[0] == {"L": 0.4, "w": 0.10} and pts[-1] == {"L": 0.5, "w": 0.14}
    assert [p["w"] for p in pts[:3]] == [0.10, 0.12, 0.14]  # the last axis varies fastest, each axis sorted
    z = make_points(["stall", "free_speed"], [[300, 200], [10, 12]], zipped=True)
    assert z == [{"stall": 200, "free_speed": 12}, {"stall": 300, "free_speed": 10}]  # pairs kept together
    with pytest.raises(InputError, match="different lengths"):
        make_points(["a", "b"], [[1, 2], [1]], zipped=True)
    with pytest.raises(InputError, match="more than once"):
        make_points(["a", "a"], [[1], [2]])
    with pytest.raises(InputError, match="more than once"):
        make_points(["a"], [[1, 1.0]])


def test_scaled_distance_weighs_axes_by_their_span():
    # L spans 0.2 m, w spans 0.04 m: one step along either axis (a quarter and a half of its span) ...
    items = _items(make_points(["L", "w"], [[0.4, 0.45, 0.5, 0.55, 0.6], [0.12, 0.14, 0.16]]))
    at = {(it.point["L"], it.point["w"]): it for it in items}
    c = at[(0.5, 0.14)]
    assert distance(c, at[(0.55, 0.14)]) == pytest.approx(0.25)
    assert distance(c, at[(0.5, 0.16)]) == pytest.approx(0.5)
    assert distance(c, at[(0.6, 0.16)]) == pytest.approx(math.hypot(0.5, 0.5))
    # ... so the point nearest a solved centre is the next L, not the next w, whatever the units
    c.state, c.success = "done", True
    nxt, nb = pick(items, warm=True)
    assert nb is c and nxt.point["w"] == 0.14 and nxt.point["L"] in (0.45, 0.55)
    assert pick(items, warm=False)[1] is None  # --cold: no neighbour


def test_seeds_start_nearest_the_schedule_values_and_spread():
    items = _items(make_points(["L", "w"], [[0.4, 0.5, 0.6], [0.10, 0.16, 0.22]]))
    first = seeds(items, jobs=2, anchor={"L": 0.5, "w": 0.16})
    assert [it.point for it in first] == [{"L": 0.5, "w": 0.16}]
    four = seeds(items, jobs=8, anchor={"L": 0.41, "w": 0.10})
    assert four[0].point == {"L": 0.4, "w": 0.10} and four[1].point == {"L": 0.6, "w": 0.22}  # the farthest next
    assert len({id(it) for it in four}) == 4
    # a point whose nearer neighbour is still running waits behind one whose solved neighbour is nearest
    items[4].state, items[4].success = "done", True  # the centre solved
    items[1].state = "running"  # (0.4, 0.16)
    nxt, nb = pick(items, warm=True)
    assert nb is items[4] and nxt is not items[0]


@pytest.mark.parametrize("argv, words", [
    (["--param", "L", "--values", "0.4,0.5", "--param", "w"], "--values"),
    (["--param", "L", "--values", "0.4,0.5", "--param", "w", "--values", "0.1", "--zip"], "different lengths"),
    (["--param", "L", "--values", "0.4", "--param", "L", "--values", "0.5"], "more than once"),
    (["--param", "L", "--values", "0.4", "--param", "w", "--values", "0.16", "--map", "apx"], "did you mean 'apex'"),
    (["--param", "L", "--values", "0.4", "--param", "w_tail", "--values", "0.16"], "w_tail"),
])
def test_grid_bad_input_exit_2(tmp_path, capsys, argv, words):
    rc, out, err = run_cli(capsys, "sweep", *argv, "--set", "knots=6", "--out", str(tmp_path / "s"), "--no-progress")
    assert rc == 2, (out, err)
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "s").exists()


def test_worker_reuses_a_compiled_solver_only_for_the_same_structure():
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import SHARED, Solver
    from ollie_mb.sweep import worker

    SHARED.items.clear()
    a, reused_a = worker.cached_solver(load_schedule(None, {"knots": 6, "jump_height": 0.3}))
    b_sch = load_schedule(None, {"knots": 6, "jump_height": 0.32})  # a bound of one row: the same structure
    b, reused_b = worker.cached_solver(b_sch)
    c, reused_c = worker.cached_solver(load_schedule(None, {"knots": 6, "jump_height": 0.3, "L": 0.45}))  # the model
    assert (reused_a, reused_b, reused_c) == (False, True, False)
    assert b.solver is a.solver and c.solver is not a.solver
    # the reused solver answers the new bounds exactly as a solver built for them
    got, fresh = b.run(), Solver.create(b_sch).run()
    assert got.success and fresh.success
    assert got.info["iterations"] == fresh.info["iterations"]
    assert got.info["report"]["apex"] == pytest.approx(0.32, abs=1e-9)
    assert got.info["objective"] == pytest.approx(fresh.info["objective"], rel=1e-10)


def test_unreachable_scheduler_is_bad_input(tmp_path, capsys, monkeypatch):
    import socket

    from ollie_mb.sweep import executors

    monkeypatch.setattr(executors, "CONNECT_TIMEOUT_S", 2.0)
    with socket.socket() as s:  # a free port on which nothing listens
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    rc, out, err = run_cli(capsys, "sweep", "--param", "jump_height", "--values", "0.3", "--set", "knots=6",
                           "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(tmp_path / "s"), "--no-progress")
    assert rc == 2 and "cannot reach a Dask scheduler" in err and "Traceback" not in err
    assert not (tmp_path / "s").exists()


def test_a_map_of_a_figure_on_its_bound_is_flat_and_its_axes_carry_units(tmp_path, monkeypatch):
    """Issue 29: a map of a figure that is one value to solver precision (3e-7 s of IPOPT's noise) was drawn in
    the full colour range with matplotlib's offset over the title, and its axes had no units."""
    from types import SimpleNamespace

    from ollie_mb.schedule import load_schedule
    from ollie_mb.sweep import figures as F

    sch = load_schedule(None, {"knots": 4})
    items = [SimpleNamespace(point={"L": L, "w": w}, success=True,
                             row={"report:kickoff": 1.0 + 3e-7 * ((i + j) % 2)})
             for i, L in enumerate((0.45, 0.5)) for j, w in enumerate((0.14, 0.16))]
    saved = {}
    monkeypatch.setattr(F, "_save", lambda fig, plt, path: saved.setdefault("fig", fig) and path)
    F._map(items, ["L", "w"], "kickoff", tmp_path, sch)
    ax, cax = saved["fig"].axes[:2]
    im = ax.images[0]
    assert im.norm.vmax - im.norm.vmin >= 2.0  # the 3e-7 s spread is a sliver of the colour range
    assert "the same at every solved point" in ax.get_title()
    assert ax.get_xlabel() == "L (m)" and ax.get_ylabel() == "w (m)"
    assert cax.yaxis.get_offset_text().get_text() == ""
