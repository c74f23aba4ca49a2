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
