"""Actuator limits taken together (issue 26): the sum of efforts, its rate of change and the power, against
closed forms on a 2 kg cart pushed along x by one motion-controlled prismatic joint (no gravity along x).

- power: from rest with |F| <= F_max and F v <= P, the fastest cart after T s pushes F_max until v = P / F_max
  (t1 = m P / F_max^2), then at constant power: v(T)^2 = v1^2 + 2 P (T - t1) / m;
- rate: rest to rest over a distance D in least time with |F| <= F_max and |dF/dt| <= R: F_max for t1, a ramp
  to -F_max over 2 F_max / R, -F_max for t1 (jerk-limited bang-bang, symmetric in time), so
  D = F t1^2 / m + 2 F^2 t1 / (m R) + 2 F^3 / (3 m R^2) and T = 2 t1 + 2 F / R.
"""

from __future__ import annotations

import numpy as np
import pytest

import ollie_mb as om
from ollie_mb import problem as P
from ollie_mb.errors import ScheduleError

M = 2.0
URDF = """<?xml version="1.0"?>
<robot name="cart"><link name="world"/>
  <link name="cart"><inertial><mass value="2"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="x" type="prismatic"><parent link="world"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="100"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("cart") / "cart.urdf"
    path.write_text(URDF)
    return om.load_model(path)


def _cart(model, limit, terms, duration, final=None, knots=201):
    return P.HybridProblem(
        model=model, name="cart", joints={"x": P.JointLimits(control="acceleration", acceleration=(-100.0, 100.0))},
        phases=(P.Phase("push", (), knots, duration=duration),), actuator_limits=(limit,),
        initial=P.Boundary(position={"x": 0.0}, velocity={"x": 0.0}), final=final or P.Boundary(), terms=terms)


def test_a_power_limited_cart_accelerates_at_constant_power(model):
    F, Pw, T = 10.0, 20.0, 1.0
    limit = P.ActuatorLimit("drive", ("x",), effort=(-F, F), power=(-Pw, Pw))
    traj = om.solve(_cart(model, limit, (P.Term("maximize", 1.0, P.Quantity(joint="x", derivative=1), P.Knot(-1)),),
                          (T, T)))
    assert traj.success, traj.info["status"]
    v1, t1 = Pw / F, M * Pw / F**2
    assert traj.v[-1, 0] == pytest.approx(np.sqrt(v1**2 + 2 * Pw * (T - t1) / M), rel=2e-3)
    power = traj.efforts["x"] * traj.v[:, 0]
    assert power.max() <= Pw * (1 + 1e-6) and np.abs(traj.efforts["x"]).max() <= F * (1 + 1e-6)


def test_a_rate_limited_cart_ramps_its_force_between_the_bangs(model):
    F, R, t1 = 10.0, 50.0, 0.3
    D = F * t1**2 / M + 2 * F**2 * t1 / (M * R) + 2 * F**3 / (3 * M * R**2)
    limit = P.ActuatorLimit("drive", ("x",), effort=(-F, F), rate=(-R, R))
    traj = om.solve(_cart(model, limit, (P.Term("time", 1.0),), (0.1, 3.0),
                          final=P.Boundary(position={"x": D}, velocity={"x": 0.0})))
    assert traj.success, traj.info["status"]
    assert traj.t[-1] == pytest.approx(2 * t1 + 2 * F / R, rel=5e-3)
    rate = np.diff(traj.efforts["x"]) / np.diff(traj.t)
    assert np.abs(rate).max() <= R * (1 + 1e-6)
    assert traj.efforts["x"][0] == pytest.approx(F, rel=1e-6)  # the bang at the start
    # without the rate limit it is bang-bang: T = 2 sqrt(m D / F)
    free = om.solve(_cart(model, P.ActuatorLimit("drive", ("x",), effort=(-F, F)), (P.Term("time", 1.0),), (0.1, 3.0),
                          final=P.Boundary(position={"x": D}, velocity={"x": 0.0})))
    assert free.t[-1] == pytest.approx(2 * np.sqrt(M * D / F), rel=5e-3) and free.t[-1] < traj.t[-1] - 0.02


def test_an_actuator_limit_names_a_joint_without_an_actuator(model):
    with pytest.raises(ScheduleError, match="actuator limit 'drive': joint 'x' has no actuator"):
        P.HybridProblem(model=model, phases=(P.Phase("push", (), 5),),
                        actuator_limits=(P.ActuatorLimit("drive", ("x",), power=(0, 1)),))
    with pytest.raises(ScheduleError, match="rate: expected"):
        P.ActuatorLimit("drive", ("x",), rate=(1.0, -1.0))
