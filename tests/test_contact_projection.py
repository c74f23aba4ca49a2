"""The trapezoidal rule's contact projection (``transcription.contact_projection``): rows, slacks, the gap it
closes on a coarse ollie, bad input; and the tracking plan's resting stage at a phase's zero-force end."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from tiny_problem import STANCE, hop_problem, hopper_model

from ollie_mb.errors import ScheduleError
from ollie_mb.transcription.formulation import transcribe
from ollie_mb.transcription.layout import lay_out
from ollie_mb.transcription.rules import RULES, get_rule

N = 4  # knots per phase of the hopper


def projected_schedule(overrides):
    """The shipped ollie_projected.yaml (ollie.yaml with ``contact_projection: true``) with ``overrides``."""
    from ollie_mb.resources import folder
    from ollie_mb.schedule import load_schedule

    return load_schedule(folder("schedules") / "ollie_projected.yaml", overrides)


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    return hopper_model(tmp_path_factory.mktemp("hopper"))


@pytest.fixture(scope="module")
def sym(model):
    return model.symbolic(["foot"])


def values(nlp, x) -> dict:
    """Every row of ``nlp`` at ``x``, by label."""
    g = np.asarray(ca.Function("g", [nlp.x], [nlp.g])(x)).ravel()
    return dict(zip(nlp.g_labels, g))


def test_projection_rows_and_slacks_in_the_problems_words(model, sym):
    """Stand (foot down), fly, land (foot down, the final velocities fixed): every knot after a contact phase's first
    gets the foot on the ground and at rest along the normal (but the last knot's velocity row, which the final
    velocities fix: a check), every interval of a contact phase two slacks; none in the flight.  At rest on the
    ground every row vanishes; a position slack moves the free joint (z) only, not the motion-controlled leg."""
    plain = transcribe(hop_problem(model, knots=N), sym=sym)
    nlp = transcribe(hop_problem(model, knots=N, contact_projection=True), sym=sym)
    new_x = [lab for lab in nlp.x_labels if lab not in plain.x_labels]
    assert new_x == [f"projection of {w}[{ph}][{i}][0]" for ph in ("stand", "land") for i in range(N - 1)
                     for w in ("q", "v")]
    new_g = [lab for lab in nlp.g_labels if lab not in plain.g_labels]
    assert new_g == ([f"phase stand, knot {i}: contact foot {w} (projection)" for i in range(1, N)
                      for w in ("on the ground", "at rest along the normal")]
                     + [f"phase land, knot {i}: contact foot {w} (projection)" for i in range(1, N - 1)
                        for w in ("on the ground", "at rest along the normal")]
                     + [f"phase land, knot {N - 1}: contact foot on the ground (projection)"])
    assert [lab for lab in nlp.g_labels if lab in plain.g_labels] == plain.g_labels  # the other rows unchanged
    x = np.zeros(nlp.x.shape[0])
    for k in range(nlp.total_knots):
        x[nlp.q_idx[k]] = [STANCE, -STANCE]
        for c, i in nlp.f_idx[k].items():
            x[i] = 1.0
    for L in nlp.phases:
        x[L.h_all] = 0.1
    g = values(nlp, x)
    assert max(abs(v) for lab, v in g.items() if "projection" in lab or "integration" in lab) < 1e-12
    x[nlp.x_labels.index("projection of q[stand][0][0]")] = 0.5
    x[nlp.x_labels.index("projection of v[land][1][0]")] = -0.25
    g = values(nlp, x)
    assert g["phase stand, knots 0-1: integration of q[z]"] == pytest.approx(-0.5)
    assert g["phase stand, knots 0-1: integration of q[leg]"] == 0.0
    assert g["phase land, knots 1-2: integration of v[z]"] == pytest.approx(0.25)
    assert g["phase land, knots 1-2: integration of v[leg]"] == 0.0


def test_projection_needs_a_rule_at_acceleration_level(model, sym):
    for rule in ("euler", "hermite_simpson"):
        with pytest.raises(ScheduleError, match=f"contact_projection: true is for the trapezoidal rule, not {rule}"):
            lay_out(hop_problem(model, knots=N, rule=rule, contact_projection=True), sym, get_rule(rule))


def test_trapezoidal_interpolant_meets_both_knots_of_a_projected_interval():
    """A projected update leaves ``q1 - q0 - h (v0 + v1) / 2`` nonzero: the interpolant still starts at ``q0`` and
    ends at ``q1`` (without a projection it is the rule's own integral, as before)."""
    h, q0, v0, v1 = 0.2, np.array([0.1]), np.array([0.3]), np.array([0.5])
    q1 = q0 + 0.5 * h * (v0 + v1) + 1e-3
    rule = RULES["trapezoidal"]
    assert rule.interpolate(0.0, h, q0, v0, q1, v1)[0] == pytest.approx(q0)
    assert rule.interpolate(1.0, h, q0, v0, q1, v1)[0] == pytest.approx(q1)
    s = 0.4
    assert rule.interpolate(s, h, q0, v0, q1, v1)[0] == pytest.approx(q0 + h * (s * v0 + 0.5 * s * s * (v1 - v0))
                                                                      + s * 1e-3)


def contact_gap(sch, traj) -> float:
    """The largest distance (m) of an active contact from its height over the knots of the phases it is active in."""
    import pinocchio as pin

    m = sch.model.pinocchio
    data = m.createData()
    order = [traj.joints.index(j) for j in sch.model.joint_names]
    worst = 0.0
    for ph in sch.spec.phases:
        sl = traj.phase_slice(ph.name)
        for k in range(sl.start, sl.stop):
            pin.framesForwardKinematics(m, data, traj.q[k, order])
            for c in ph.contacts:
                pt = sch.spec.points[c]
                worst = max(worst, abs(data.oMf[m.getFrameId(pt.frame)].translation[2] - float(pt.height)))
    return worst


def test_projection_keeps_the_coarse_ollie_on_its_wheels(coarse_ollie):
    """The default ollie on 10 knots per phase: holding the wheels at acceleration level only, the knots drift off
    the ground by the rule's truncation error (O(h^2), far above IPOPT's tolerance); with the projection they stay on
    it within the solver's tolerance."""
    from ollie_mb.solve.solver import solve

    sch, traj = coarse_ollie
    psch = projected_schedule({"knots": 10})
    assert psch.to_problem().contact_projection and not sch.to_problem().contact_projection
    ptraj = solve(psch)
    assert ptraj.success, ptraj.info
    gap, pgap = contact_gap(sch, traj), contact_gap(psch, ptraj)
    assert pgap < 1e-7 and gap > 1e3 * 1e-7, (gap, pgap)


def test_bad_contact_projection_is_a_schedule_error(tmp_path, capsys):
    from conftest import run_cli
    from ollie_mb.resources import folder

    with pytest.raises(ScheduleError) as exc:
        projected_schedule({"contact_projection": "maybe"})
    msg = str(exc.value)
    assert "ollie_projected.yaml" in msg and "transcription.contact_projection" in msg and "'maybe'" in msg
    with pytest.raises(ScheduleError, match="contact_projection: true is for the trapezoidal rule, not euler"):
        projected_schedule({"rule": "euler"})
    out, path = tmp_path / "out", str(folder("schedules") / "ollie_projected.yaml")
    rc, _, err = run_cli(capsys, "solve", "--schedule", path, "--set", "contact_projection=maybe", "--out", str(out))
    assert rc == 2 and "transcription.contact_projection" in err and "Traceback" not in err and not out.exists()
    rc, _, err = run_cli(capsys, "solve", "--schedule", path, "--rule", "hermite_simpson", "--set", "knots=5",
                         "--out", str(out))
    assert rc == 2 and "contact_projection" in err and "hermite_simpson" in err and not out.exists(), err


def test_zero_force_end_of_a_phase_is_a_resting_stage(coarse_ollie):
    """A plan whose front wheel carries no force over the last three knots of both_down (the lift-off the next phase
    declares happens three knots early): the controller's plan cuts both_down there, the rest a stage with the
    front resting (held, not assumed by the gains); with only the last knot unloaded (the lift-off's own zero
    force, a bound) no cut."""
    from ollie_mb.track.lqr import tvlqr
    from ollie_mb.track.plan import Plan

    sch, traj = coarse_ollie
    sl = traj.phase_slice("both_down")
    plain = Plan(traj, sch, reference="knots")
    assert [st.name for st in plain.stages][:2] != ["both_down", "both_down (front resting)"]
    forces = {p: f.copy() for p, f in traj.forces.items()}
    forces["front"][sl.stop - 3: sl.stop] = 0.0
    plan = Plan(dataclasses.replace(traj, forces=forces), sch, reference="knots")
    first, rest = plan.stages[0], plan.stages[1]
    assert (first.name, rest.name) == ("both_down", "both_down (front resting)")
    assert list(first.knots) == list(range(sl.start, sl.stop - 2)) and list(rest.knots) == list(range(sl.stop - 3, sl.stop))
    assert rest.resting == ["front"] and sorted(rest.contacts) == ["back", "front"] and first.resting == []
    g = tvlqr(plan)
    assert g.info["coordinates"]["both_down (front resting)"]["eliminated"] == ["y", "y_dot"]  # the back wheel only
    assert len(g.info["coordinates"]["both_down"]["eliminated"]) == 4
