"""The rider who jumps (issue 26): skateboard_rider.urdf.xacro against the geometry it states (Heinen et al.'s
base board), and its schedule experiments/schedules/ollie_rider.yaml: the legs force-controlled (no impulse at any impact),
the feet on the board through contacts between bodies, Heinen et al.'s leg limits as actuator limits.

The frames' places are derived here from the stated lengths (wheelbase, flat deck, tail length and angle, truck
height, wheel radius, CoM below the deck line), independently of the xacro's expressions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import ollie_mb as om

RIDER = Path(__file__).resolve().parent.parent / "experiments" / "schedules"
L_WB, L_F, L_T, TA, D_TR, R_W, D_COM = 0.444, 0.57, 0.13, math.radians(20), 0.053, 0.0245, 0.01474


@pytest.fixture(scope="module")
def model():
    return om.load_model("xacro/skateboard_rider.urdf.xacro" if Path("xacro").is_dir() else "skateboard_rider.urdf.xacro")


def test_the_board_frames_sit_where_the_geometry_puts_them(model):
    import pinocchio as pin

    m = model.pinocchio
    d = m.createData()
    pin.framesForwardKinematics(m, d, pin.neutral(m))  # the board's CoM at the origin, level
    at = lambda f: d.oMf[m.getFrameId(f)].translation
    np.testing.assert_allclose(at("deck"), [0, 0, D_COM], atol=1e-12)
    np.testing.assert_allclose(at("tail_tip"), [-(L_F / 2 + L_T * math.cos(TA)), 0, D_COM + L_T * math.sin(TA)], atol=1e-12)
    np.testing.assert_allclose(at("nose_tip"), [L_F / 2 + L_T * math.cos(TA), 0, D_COM + L_T * math.sin(TA)], atol=1e-12)
    np.testing.assert_allclose(at("back_axle"), [-L_WB / 2, 0, D_COM - D_TR], atol=1e-12)
    np.testing.assert_allclose(at("ollie_point"), [0, 0, D_COM - D_TR - R_W], atol=1e-12)
    # the tail's plane: its normal is the tail's top, perpendicular to the pocket-to-tip line
    R = d.oMf[m.getFrameId("tail_surface")].rotation
    tip = at("tail_tip") - at("tail_surface")
    assert abs(R[:, 2] @ tip) < 1e-12 and R[2, 2] > 0
    # the whole mass: rider, two feet, the board
    assert sum(i.mass for i in m.inertias) == pytest.approx(78.0 + 2 * 1.0 + 2.3773)


def test_the_tail_strikes_where_the_geometry_says(model):
    """Pitched about its back axle (the wheel rolling, its lowest point r_w under the axle), the tail tip touches the
    ground at theta with r_w + h cos(theta) - dx sin(theta) = 0 (h = d_tr + l_t sin(a) above the axle, dx = (l_f +
    2 l_t cos(a) - l_wb) / 2 behind it): 34.49 deg.  Heinen et al.'s theta_impact, atan(2 (d_tr + l_t sin(a) +
    r_w) / (l_f + 2 l_t cos(a) - l_wb)) = 33.37 deg, turns r_w with the board; there the tail is 4 mm above
    the ground (1.1 deg early)."""
    import pinocchio as pin

    m = model.pinocchio
    d = m.createData()
    h, dx = D_TR + L_T * math.sin(TA), (L_F + 2 * L_T * math.cos(TA) - L_WB) / 2
    theta = math.acos(-R_W / math.hypot(h, dx)) - math.atan2(dx, h)
    heinen = math.atan(2 * (D_TR + L_T * math.sin(TA) + R_W) / (L_F + 2 * L_T * math.cos(TA) - L_WB))
    assert math.degrees(theta) == pytest.approx(34.49, abs=0.01) and math.degrees(heinen) == pytest.approx(33.37, abs=0.01)
    names = list(model.joint_names)

    def tail_above_ground(angle):
        q = pin.neutral(m)
        q[names.index("phi")] = angle
        pin.framesForwardKinematics(m, d, q)
        return d.oMf[m.getFrameId("tail_tip")].translation[2] - (d.oMf[m.getFrameId("back_axle")].translation[2] - R_W)

    assert tail_above_ground(theta) == pytest.approx(0.0, abs=1e-12)
    assert tail_above_ground(heinen) == pytest.approx(0.0040, abs=1e-4)


def test_the_rider_schedule_gives_no_actuator_an_impulse():
    """Every leg joint is force-controlled: the NLP holds no actuator variable at the tail strike, the legs' rows
    of the impact's momentum balance have no impulse, and the leg limits are rows of every loading knot."""
    from ollie_mb.transcription.formulation import build_nlp

    sch = om.load_schedule(RIDER / "ollie_rider.yaml", {"knots_load": 5, "knots_pop": 5, "knots_rise": 5})
    problem = sch.to_problem()
    assert sorted(problem.force_controlled_joints) == ["back_leg_l", "back_leg_x", "front_leg_l", "front_leg_x"]
    assert not problem.controlled_joints
    nlp = build_nlp(sch)
    strike = [tr for tr in nlp.transitions if tr.touchdown is not None]
    assert strike and all(not tr.actuators for tr in strike)
    labels = nlp.g_labels
    for leg in ("back_leg_l", "front_leg_l", "back_leg_x", "front_leg_x"):
        assert any(f"impact momentum of joint {leg}" in lab and "actuator" not in lab for lab in labels)
    assert sum("power of legs_loading" in lab for lab in labels) == 2 * 2 * 5  # two limits, load and pop
    assert sum("rate of effort of legs_loading" in lab for lab in labels) == 2 * 4
    assert not any("power of legs" in lab and "phase rise" in lab for lab in labels)


@pytest.mark.parametrize("l_wb, inertia", [(0.444, 0.12196), (0.35, 0.1035025)])
def test_the_board_s_inertia_follows_its_wheelbase(l_wb, inertia):
    """The trucks (0.4946 kg each) move with the axles: the board's pitch inertia about its centre of mass is
    Heinen et al.'s 0.12196 kg m^2 at 0.444 m and 0.12196 - 2 m_t ((0.444/2)^2 - (0.35/2)^2) = 0.1035 at 0.35 m
    (their segment model: 0.104); its mass 2.3773 kg and centre of mass (at the board's origin) stay."""
    import pinocchio as pin

    m = om.load_model("xacro/skateboard_rider.urdf.xacro" if Path("xacro").is_dir() else "skateboard_rider.urdf.xacro",
                      {"l_wb": l_wb}).pinocchio
    board = m.inertias[m.getJointId("phi")]
    assert board.mass == pytest.approx(2.3773, rel=1e-9)
    np.testing.assert_allclose(board.lever, 0.0, atol=1e-12)
    assert board.inertia[1, 1] == pytest.approx(inertia, rel=1e-5)
