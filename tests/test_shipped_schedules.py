"""Every shipped schedule solves from the default guess at its own defaults, on a coarse grid, and its plan
passes verify: the schedules are the examples a user runs first (issue 29: ``ollie_motor.yaml`` once ended at
the iteration limit at its defaults).  At the defaults themselves (100 knots per phase, ~40 s in all): on
coarser grids the maximum-height plans are not accurate enough for verify's 1 mm (20 knots: ollie_max,
ollie_motor and ollie_codesign fail it), which is what verify is for."""

from __future__ import annotations

from pathlib import Path

import pytest

from ollie_mb.schedule import load_schedule
from ollie_mb.solve.solver import solve
from ollie_mb.verify import verify_trajectory

SCHEDULES = Path(__file__).resolve().parent.parent / "experiments" / "schedules"


@pytest.mark.parametrize("name", sorted(p.stem for p in SCHEDULES.glob("*.yaml")))
def test_a_shipped_schedule_solves_and_verifies_at_its_defaults(name):
    sch = load_schedule(SCHEDULES / f"{name}.yaml")
    traj = solve(sch)
    assert traj.info["success"], (traj.info["status"], traj.info.get("worst_constraint"))
    rep = verify_trajectory(traj)
    assert rep.ok, rep.verdict


def test_the_motor_schedule_takes_no_impulse_by_default():
    """Physics first: the torque-limited pole is ``free`` at every impact unless a hold is asked for."""
    sch = load_schedule(SCHEDULES / "ollie_motor.yaml", {"knots": 4})
    impacts = [ev.impact for ev in sch.to_problem().events if ev.impact is not None]
    assert impacts and all(imp.actuators["theta"].law == "free" for imp in impacts)
