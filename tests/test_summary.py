"""What the summary says (issue 29's first hour): what was set, reported times in order, and a phase's duration
"on its bound" (``physics_report.phase_timing``, also in ``solution.json``): one rule for every run, and a bound the schedule never wrote named as the default (issue 29: 0.99998 s of a 1 s
bound was flagged in one run and not in another; ``ON ITS MAX BOUND`` at the undeclared 0.1 s step bound)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from ollie_mb.physics_report import AT_BOUND_REL, phase_timing
from ollie_mb.problem import DEFAULT_STEP, Phase


def _timing(phase: Phase, duration: float) -> dict:
    nlp = SimpleNamespace(phases=[SimpleNamespace(index=0, knots=phase.knots, name=phase.name)],
                          problem=SimpleNamespace(phases=[phase]))
    return phase_timing(nlp, [duration / (phase.knots - 1)])[0]


@pytest.mark.parametrize("duration", [0.99998, 0.9998, 1.0])
def test_a_duration_a_few_1e4_below_its_bound_sits_on_it(duration):
    """IPOPT leaves an active duration bound up to a few 1e-4 of it away (ollie_max.yaml: 0.9998 s of 1 s)."""
    rec = _timing(Phase("p", knots=11, duration=(0.01, 1.0)), duration)
    assert rec["at_bound"] == "max" and rec["bound_source"] == "declared"


def test_a_duration_clear_of_its_bounds_is_not_flagged():
    rec = _timing(Phase("p", knots=11, duration=(0.01, 1.0)), 1.0 * (1 - 3 * AT_BOUND_REL))
    assert rec["at_bound"] is None and "bound_source" not in rec
    assert _timing(Phase("p", knots=11, duration=(0.01, 1.0)), 0.5)["at_bound"] is None


def test_the_min_bound_too():
    assert _timing(Phase("p", knots=11, duration=(0.01, 1.0)), 0.01 * (1 + AT_BOUND_REL / 2))["at_bound"] == "min"


def test_the_default_step_bound_is_named_as_such():
    """No step and no duration declared: the default step bounds (0.1 ms to 0.1 s per step) hold it."""
    ph = Phase("p", knots=11)
    rec = _timing(ph, DEFAULT_STEP[1] * 10)
    assert rec["at_bound"] == "max" and rec["bound_source"] == "default"
    # a duration bound looser than the default's: the default still binds; a tighter one is the phase's own
    assert _timing(Phase("p", knots=11, duration=(0.0, 5.0)), DEFAULT_STEP[1] * 10)["bound_source"] == "default"
    assert _timing(Phase("p", knots=11, duration=(0.0, 0.5)), 0.5)["bound_source"] == "declared"


def test_the_summary_says_which_bound():
    from ollie_mb.solve.summary import physics_summary_lines

    info = {"phases": [{"name": "p", "duration_s": 1.0, "bounds_s": [0.001, 1.0], "at_bound": "max",
                        "bound_source": "default"}]}
    line = physics_summary_lines(info)[0]
    assert "ON ITS MAX BOUND" in line and "the default step bound" in line


def test_the_summary_echoes_what_the_caller_set():
    """``--set m_r=55 --set L=0.45``: the summary says what was solved where it is not the file's (issue 29: it
    showed nowhere but solution.json); a value equal to the file's is not an override."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.summary import summary_lines

    sch = load_schedule(None, {"m_r": 55, "L": 0.45, "knots": 100, "jump_height": 0.28})
    assert sch.overrides == {"m_r": {"value": 55, "default": "65.0"}, "L": {"value": 0.45, "default": "0.50"},
                             "jump_height": {"value": 0.28, "default": 0.3}}
    info = {"status": "Solve_Succeeded", "success": True, "iterations": 3, "objective": 1.0, "max_violation": 0.0,
            "solve_time_s": 0.1, "ipopt_time_s": 0.1, "duration_s": 1.0, "knots": 10, "rule": "trapezoidal",
            "overrides": sch.overrides}
    line = next(x for x in summary_lines(SimpleNamespace(info=info)) if x.startswith("set "))
    assert "m_r = 55" in line and "L = 0.45" in line and "jump_height = 0.28" in line and "m_r 65.0" in line
    assert "knots" not in line


def test_the_summary_gives_reported_times_in_the_order_they_happen():
    """``kickoff`` (the tail strike) is declared before ``liftoff`` (the front wheel leaving) in ollie.yaml but
    happens after it: times print in time order, in the places the schedule's times take; others as declared."""
    from ollie_mb.solve.summary import summary_lines

    info = {"status": "Solve_Succeeded", "success": True, "iterations": 3, "objective": 1.0, "max_violation": 0.0,
            "solve_time_s": 0.1, "ipopt_time_s": 0.1, "duration_s": 2.0, "knots": 10, "rule": "trapezoidal",
            "report": {"apex": 0.3, "kickoff": 1.2, "liftoff": 0.7, "height2": 0.1},
            "figures": {"kickoff": {"unit": "s"}, "liftoff": {"unit": "s"}, "apex": {"unit": "m"}, "height2": {"unit": "m"}}}
    names = [x.split()[0] for x in summary_lines(SimpleNamespace(info=info))]
    assert [n for n in names if n in info["report"]] == ["apex", "liftoff", "kickoff", "height2"]


def test_phase_names_that_would_overlap_are_raised_a_line():
    """trajectory.png named each phase at its span's centre on one line: a 0.01 s phase beside a long name
    overlapped it (issue 29)."""
    import numpy as np

    from ollie_mb.plots import pyplot, shade_phases

    plt = pyplot()
    # the default ollie's phases (s): both_down 0.70, back_only 0.53, flight 0.37, front_only 0.36, both_down_end 0.01
    spans = {"both_down": 0.70, "back_only": 0.53, "flight": 0.37, "front_only": 0.36, "both_down_end": 0.01}
    names, t, t0 = [], [], 0.0
    for n, d in spans.items():
        names += [n] * 20
        t = np.concatenate([t, np.linspace(t0, t0 + d, 20)])
        t0 += d
    traj = SimpleNamespace(t=t, phase_names=list(dict.fromkeys(names)),
                           phase_slice=lambda n: slice(names.index(n), len(names) - names[::-1].index(n)))
    fig, ax = plt.subplots(figsize=(8, 2))
    shade_phases(ax, traj, label=True)
    ys = {txt.get_text(): txt.get_position()[1] for txt in ax.texts}
    plt.close(fig)
    assert ys["both_down"] == ys["back_only"] == ys["flight"] == ys["front_only"]  # apart: one line
    assert ys["both_down_end"] > ys["front_only"]  # 0.01 s beside front_only's name: raised
