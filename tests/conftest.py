"""Shared fixtures.  Tests import the *installed* ollie_mb (run `pytest` from the
repository root; the compiled bridge lives in the installed package)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def hopper(tmp_path_factory):
    """The tiny hopper model of tests/tiny_problem.py (a temporary URDF)."""
    from tiny_problem import hopper_model

    return hopper_model(tmp_path_factory.mktemp("hopper"))


@pytest.fixture(scope="session")
def coarse_ollie():
    """The default ollie solved on a coarse grid (10 knots per phase), shared by tests."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import solve

    sch = load_schedule(None, {"knots": 10})
    traj = solve(sch)
    assert traj.success, traj.info
    return sch, traj


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    """``ollie-mb ARGV`` in-process: (exit code, stdout, stderr); argparse's exits become codes."""
    from ollie_mb.cli import main

    try:
        rc = main(list(argv))
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err
