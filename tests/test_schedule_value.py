"""A loaded Schedule is a value: callers change a copy (``replace``, ``with_solver``), never the original."""

import dataclasses

import pytest


def test_schedule_cannot_be_patched_and_copies_leave_it_unchanged():
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.coarse import coarse_schedule

    sch = load_schedule(None, {"knots": 12})
    with pytest.raises(dataclasses.FrozenInstanceError):
        sch.spec = sch.spec
    loud = sch.with_solver(print_level=5, start="cold")
    assert loud.spec.solver.print_level == 5 and loud.spec.solver.start == "cold"
    assert sch.spec.solver.print_level == 0 and sch.spec.solver.start == "coarse"
    assert loud.model is sch.model and loud.path == sch.path
    coarse = coarse_schedule(sch, 6)  # the schedule's problem, coarsened
    assert max(p.knots for p in coarse.phases) == 6
    assert [p.knots for p in sch.spec.phases] == [12] * len(sch.spec.phases)
