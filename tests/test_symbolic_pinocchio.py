"""The symbolic model (ollie_mb.symbolic) against numeric Pinocchio.

Each model is traced once (module-scoped fixtures); every symbolic function is
evaluated at random states and compared with Pinocchio's own numeric
algorithms on the same URDF text, plus finite-difference checks of the frame
Jacobians and drifts that do not rely on Pinocchio's conventions.
"""

from __future__ import annotations

import importlib.metadata
import zlib
from pathlib import Path

import casadi
import numpy as np
import pinocchio as pin
import pytest

from ollie_mb.errors import ModelError
from ollie_mb.symbolic import SymbolicModel

N_STATES = 4
RTOL = 1e-9


def _robots_dir() -> Path:
    dist = importlib.metadata.distribution("example-robot-data")
    path = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    if not path.is_dir():  # pragma: no cover - layout of example-robot-data changed
        pytest.skip(f"example-robot-data robots not found at {path}")
    return path


# name: (file under robots/, floating base, frames: body, joint, fixed-joint frames ...)
CASES = {
    "double_pendulum": (
        "double_pendulum_description/urdf/double_pendulum.urdf",
        False,
        ("link2", "joint2", "link1", "base_link"),
    ),
    "ur5": (
        "ur_description/urdf/ur5_robot.urdf",
        False,
        ("tool0", "ee_fixed_joint", "wrist_2_link", "elbow_joint"),
    ),
    "solo12_free_flyer": (
        "solo_description/robots/solo12.urdf",
        True,
        ("FL_FOOT", "HR_ANKLE", "base_link", "FR_KFE"),
    ),
}


class Case:
    def __init__(self, name: str):
        rel, floating, frames = CASES[name]
        self.name = name
        self.xml = (_robots_dir() / rel).read_text()
        self.floating = floating
        self.frames = frames
        self.sym = SymbolicModel(self.xml, frames=frames, floating_base=floating, source=rel)
        if floating:
            self.model = pin.buildModelFromXML(self.xml, pin.JointModelFreeFlyer())
        else:
            self.model = pin.buildModelFromXML(self.xml)
        # Finite limits everywhere (absent URDF limits read as 0..0, free-flyer's as +-DBL_MAX).
        lo, hi = self.model.lowerPositionLimit.copy(), self.model.upperPositionLimit.copy()
        bad = ~np.isfinite(lo) | ~np.isfinite(hi) | (np.abs(lo) > 1e3) | (np.abs(hi) > 1e3) | (hi <= lo)
        lo[bad], hi[bad] = -1.5, 1.5
        self.model.lowerPositionLimit, self.model.upperPositionLimit = lo, hi
        rng = np.random.default_rng(zlib.crc32(name.encode()))
        pin.seed(int(rng.integers(2**31)))
        self.states = []
        for _ in range(N_STATES):
            q = pin.normalize(self.model, pin.randomConfiguration(self.model))
            v = rng.uniform(-2.0, 2.0, self.model.nv)
            a = rng.uniform(-3.0, 3.0, self.model.nv)
            self.states.append((q, v, a))


@pytest.fixture(scope="module", params=list(CASES))
def case(request) -> Case:
    return Case(request.param)


def _close(actual, expected, what: str):
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=RTOL * scale, err_msg=what)


def _ev(fn: casadi.Function, *args) -> np.ndarray:
    return np.asarray(fn(*args).full(), dtype=float)


def test_sizes_and_backend(case):
    sym = case.sym
    assert (sym.nq, sym.nv) == (case.model.nq, case.model.nv)
    assert sym.backend in ("bridge", "pinocchio.casadi")
    assert sym.frames == case.frames
    assert sym.M.size_out(0) == (sym.nv, sym.nv)
    assert sym.b.n_in() == 2 and sym.rnea.n_in() == 3
    for f in case.frames:
        assert sym.position(f).size_out(0) == (3, 1)
        assert sym.rotation(f).size_out(0) == (3, 3)
        assert sym.jacobian(f).size_out(0) == (6, sym.nv)
        assert sym.drift(f).size_out(0) == (6, 1)
        assert sym.drift(f).n_in() == 2


def test_joint_space_dynamics(case):
    model, data = case.model, case.model.createData()
    sym = case.sym
    for q, v, a in case.states:
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        Ms = _ev(sym.M, q)
        _close(Ms, M, f"{case.name}: M")
        _close(Ms, Ms.T, f"{case.name}: M symmetric")
        b = pin.nonLinearEffects(model, data, q, v).copy()
        _close(_ev(sym.b, q, v).ravel(), b, f"{case.name}: b")
        tau = pin.rnea(model, data, q, v, a).copy()
        _close(_ev(sym.rnea, q, v, a).ravel(), tau, f"{case.name}: rnea")
        # M a + b = rnea(q, v, a): the three functions are one consistent model.
        _close((Ms @ a + _ev(sym.b, q, v).ravel()), _ev(sym.rnea, q, v, a).ravel(), f"{case.name}: M a + b")


def test_frame_kinematics(case):
    model, data = case.model, case.model.createData()
    sym = case.sym
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for q, v, _ in case.states:
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        for f in case.frames:
            fid = model.getFrameId(f)
            _close(_ev(sym.position(f), q).ravel(), data.oMf[fid].translation, f"{case.name}: p {f}")
            _close(_ev(sym.rotation(f), q), data.oMf[fid].rotation, f"{case.name}: R {f}")
            J = pin.getFrameJacobian(model, data, fid, lwa)
            _close(_ev(sym.jacobian(f), q), J, f"{case.name}: J {f}")
        data_v = model.createData()
        pin.forwardKinematics(model, data_v, q, v, 0 * v)
        pin.updateFramePlacements(model, data_v)
        for f in case.frames:
            fid = model.getFrameId(f)
            acc = pin.getFrameClassicalAcceleration(model, data_v, fid, lwa).vector
            _close(_ev(sym.drift(f), q, v).ravel(), acc, f"{case.name}: drift {f}")


def test_frame_derivatives_by_finite_differences(case):
    """J and drift from differentiating the symbolic p(q) and R(q) numerically.

    Along q(t) = integrate(q0, t v) the joint acceleration is zero, so
    d2p/dt2 = linear drift and d(omega)/dt = angular drift (world axes).
    """
    model, sym = case.model, case.sym
    h = 1e-4
    for q, v, _ in case.states[:2]:
        qt = lambda t: pin.integrate(model, q, t * v)  # noqa: E731
        for f in case.frames:
            p, R, J, drift = sym.position(f), sym.rotation(f), sym.jacobian(f), sym.drift(f)
            Jq = _ev(J, q)
            # linear rows: dp/dt = J_lin v; angular rows: skew(omega) = dR/dt R^T
            dp = (_ev(p, qt(h)) - _ev(p, qt(-h))).ravel() / (2 * h)
            np.testing.assert_allclose(Jq[:3] @ v, dp, rtol=1e-6, atol=1e-6, err_msg=f"{case.name}: J_lin {f}")
            W = (_ev(R, qt(h)) - _ev(R, qt(-h))) / (2 * h) @ _ev(R, q).T
            omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
            np.testing.assert_allclose(Jq[3:] @ v, omega, rtol=1e-6, atol=1e-6, err_msg=f"{case.name}: J_ang {f}")
            # drift: second derivative of p, first derivative of omega = J_ang(q(t)) v
            d2p = (_ev(p, qt(h)) - 2 * _ev(p, q) + _ev(p, qt(-h))).ravel() / h**2
            dw = (_ev(J, qt(h))[3:] @ v - _ev(J, qt(-h))[3:] @ v) / (2 * h)
            a = _ev(drift, q, v).ravel()
            np.testing.assert_allclose(a[:3], d2p, rtol=1e-4, atol=1e-4, err_msg=f"{case.name}: drift_lin {f}")
            np.testing.assert_allclose(a[3:], dw, rtol=1e-6, atol=1e-6, err_msg=f"{case.name}: drift_ang {f}")


def test_frames_traced_on_request_and_cached(case):
    sym = case.sym
    other = SymbolicModel(case.xml, frames=case.frames, floating_base=case.floating, source="again")
    assert other.M is sym.M  # same (urdf, frames, floating_base): traced once per process
    fresh = SymbolicModel(case.xml, floating_base=case.floating)
    assert fresh.frames == ()
    frame = case.frames[0]
    q, v, _ = case.states[0]
    _close(_ev(fresh.jacobian(frame), q), _ev(sym.jacobian(frame), q), f"{case.name}: J on request")
    _close(_ev(fresh.drift(frame), q, v), _ev(sym.drift(frame), q, v), f"{case.name}: drift on request")
    assert fresh.frames == (frame,)


def test_unknown_frame_raises_model_error_naming_frame(case):
    with pytest.raises(ModelError) as err:
        SymbolicModel(case.xml, frames=(case.frames[0], "no_such_frame"), floating_base=case.floating, source="robot.urdf")
    msg = str(err.value)
    assert "no_such_frame" in msg and "robot.urdf" in msg
    with pytest.raises(ModelError, match="no_such_frame"):
        case.sym.jacobian("no_such_frame")


def test_unknown_frame_suggests_close_name():
    xml = (_robots_dir() / CASES["ur5"][0]).read_text()
    with pytest.raises(ModelError, match=r"did you mean 'tool0'"):
        SymbolicModel(xml, frames=("tool_0",), source="ur5.urdf")


@pytest.mark.parametrize(
    "text",
    ["", "<robot", "not xml at all", '<robot name="r"><link name="a"/><joint name="j" type="revolute"><parent link="a"/><child link="missing"/></joint></robot>'],
)
def test_unparsable_urdf_raises_model_error_naming_source(text):
    with pytest.raises(ModelError) as err:
        SymbolicModel(text, source="broken/model.urdf")
    assert "broken/model.urdf" in str(err.value)


def test_bridge_built_against_running_versions():
    from ollie_mb import symbolic

    if symbolic.BACKEND != "bridge":
        pytest.skip("the pinocchio.casadi backend is in use")
    from ollie_mb import _pinocchio_casadi as bridge

    assert bridge.casadi_version == casadi.__version__
    assert bridge.casadi_runtime_version() == casadi.__version__
    assert bridge.pinocchio_version == pin.__version__


def test_version_mismatch_is_an_import_error():
    from types import SimpleNamespace

    from ollie_mb.symbolic import _check_bridge_versions

    ok = SimpleNamespace(
        casadi_version=casadi.__version__,
        pinocchio_version=pin.__version__,
        casadi_runtime_version=lambda: casadi.__version__,
    )
    _check_bridge_versions(ok)
    stale = SimpleNamespace(
        casadi_version="3.7.0",
        pinocchio_version=pin.__version__,
        casadi_runtime_version=lambda: casadi.__version__,
    )
    with pytest.raises(ImportError, match=r"built against casadi 3\.7\.0"):
        _check_bridge_versions(stale)
    old_pin = SimpleNamespace(
        casadi_version=casadi.__version__,
        pinocchio_version="3.0.0",
        casadi_runtime_version=lambda: casadi.__version__,
    )
    with pytest.raises(ImportError, match=r"Pinocchio 3\.0\.0"):
        _check_bridge_versions(old_pin)
