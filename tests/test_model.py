"""The skateboard model from xacro/URDF against an independent closed-form derivation.

The closed form below is MODEL.md's system written by hand: a rigid board (mass
m_b, thin-rod inertia about its CoM) whose CoM is at (x, y) with pitch phi, and a
point mass m_r at the end of a massless pole of length H at angle theta from the
board's nose direction.  The library never uses these equations; Pinocchio does
the dynamics from the URDF.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from ollie_mb.errors import ModelError
from ollie_mb.model import compile_xacro, load_model, solve_configuration
from ollie_mb.resources import default_model

G = 9.81
TABLE1 = dict(m_r=65.0, m_b=5.0, L=0.50, w=0.16, H=0.85, d=0.10, r=0.0275)
OTHER = dict(m_r=55.0, m_b=3.2, L=0.45, w=0.12, H=0.95, d=0.11, r=0.03)


def closed_form(p, q, v):
    x, y, phi, th = q
    m_r, m_b, L, w, H, d, r = (p[k] for k in ("m_r", "m_b", "L", "w", "H", "d", "r"))
    Ib = m_b * (L + 2 * w) ** 2 / 12
    m = m_r + m_b
    psi, psid = phi + th, v[2] + v[3]
    s, c = math.sin(psi), math.cos(psi)
    M = np.array([
        [m, 0, -m_r * H * s, -m_r * H * s],
        [0, m, m_r * H * c, m_r * H * c],
        [-m_r * H * s, m_r * H * c, Ib + m_r * H * H, m_r * H * H],
        [-m_r * H * s, m_r * H * c, m_r * H * H, m_r * H * H],
    ])
    b = np.array([-m_r * H * c * psid**2, m * G - m_r * H * s * psid**2, m_r * G * H * c, m_r * G * H * c])
    R = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    pts = {
        "front_axle": (L / 2, -(d - r)),
        "back_axle": (-L / 2, -(d - r)),
        "tail_tip": (-(L / 2 + w), 0.0),
        "nose_tip": (L / 2 + w, 0.0),
    }
    frames = {k: np.array([x, y]) + R @ np.array(b_) for k, b_ in pts.items()}
    frames["rider"] = np.array([x + H * c, y + H * s])
    return M, b, frames


FRAMES = ["front_axle", "back_axle", "tail_tip", "nose_tip", "rider"]


@pytest.mark.parametrize("params", [TABLE1, OTHER], ids=["table1", "other"])
def test_symbolic_model_matches_closed_form(params):
    model = load_model(default_model(), params)
    sym = model.symbolic(FRAMES)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = np.array([rng.uniform(-1, 1), rng.uniform(0, 1), rng.uniform(-1, 1), rng.uniform(0, math.pi)])
        v = rng.normal(size=4) * 3
        M, b, frames = closed_form(params, q, v)
        np.testing.assert_allclose(np.asarray(sym.M(q)), M, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(np.asarray(sym.b(q, v)).ravel(), b, rtol=1e-12, atol=1e-9)
        for f in FRAMES:
            p = np.asarray(sym.position(f)(q)).ravel()
            np.testing.assert_allclose(p[[0, 2]], frames[f], atol=1e-12)
            assert abs(p[1]) < 1e-12  # the motion stays in the x-z plane


def test_parameter_change_changes_model_as_closed_form_says():
    base = load_model(default_model(), {})
    heavier = load_model(default_model(), {"m_r": 80.0, "L": 0.6, "H": 0.7})
    q = np.array([0.0, 0.2, 0.3, 1.2])
    v = np.array([0.1, -0.2, 0.5, 1.0])
    M0, b0, _ = closed_form(TABLE1, q, v)
    M1, b1, f1 = closed_form({**TABLE1, "m_r": 80.0, "L": 0.6, "H": 0.7}, q, v)
    s0, s1 = base.symbolic(["front_axle"]), heavier.symbolic(["front_axle"])
    np.testing.assert_allclose(np.asarray(s1.M(q)) - np.asarray(s0.M(q)), M1 - M0, atol=1e-10)
    np.testing.assert_allclose(np.asarray(s1.b(q, v)).ravel() - np.asarray(s0.b(q, v)).ravel(), b1 - b0, atol=1e-9)
    np.testing.assert_allclose(np.asarray(s1.position("front_axle")(q)).ravel()[[0, 2]], f1["front_axle"], atol=1e-12)
    assert heavier.args["m_r"] == 80.0 and heavier.args["w"] == TABLE1["w"]


def test_kickoff_angle_from_urdf_frames():
    """Tail tip on the ground while the back axle is at height r: Eq. 6, about 0.583 rad."""
    model = load_model(default_model(), {})
    q = solve_configuration(model, [0, 0.1, 0.4, math.pi / 2], {"back_axle": TABLE1["r"], "tail_tip": 0.0}, ["y", "phi"])
    p = TABLE1
    eq6 = brentq(lambda phi: p["r"] + (p["d"] - p["r"]) * math.cos(phi) - p["w"] * math.sin(phi), 0.1, 1.4)
    assert q[2] == pytest.approx(eq6, abs=1e-9)
    assert round(q[2], 3) == 0.583
    # Eq. 5: the CoM height while pivoting on the back wheel
    assert q[1] == pytest.approx(p["r"] + (p["d"] - p["r"]) * math.cos(q[2]) + p["L"] / 2 * math.sin(q[2]), abs=1e-9)


def test_committed_urdf_is_a_fresh_compile(repo):
    committed = (repo / "urdf" / "skateboard.urdf").read_text()
    assert committed == compile_xacro(repo / "xacro" / "skateboard.urdf.xacro", {})


def test_plain_urdf_loads_and_rest_height(repo):
    model = load_model(repo / "urdf" / "skateboard.urdf")
    assert model.joint_names == ("x", "y", "phi", "theta")
    q = np.array([0.0, TABLE1["d"], 0.0, math.pi / 2])
    for f in ("front_axle", "back_axle"):
        assert model.frame_position(f, q)[2] == pytest.approx(TABLE1["r"], abs=1e-12)


def test_missing_frame_is_named():
    model = load_model(default_model(), {})
    with pytest.raises(ModelError, match="no frame 'tail_tipp'.*did you mean 'tail_tip'"):
        model.symbolic(["tail_tipp"])


def test_unparsable_urdf_names_the_file(tmp_path):
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(ModelError, match="broken.urdf"):
        load_model(bad)


def test_undeclared_xacro_argument_is_named():
    with pytest.raises(ModelError, match="'mr'.*did you mean 'm_r'"):
        load_model(default_model(), {"mr": 50})


def _robot(body: str) -> str:
    return f'<robot name="r">{body}</robot>'


_LINK = '<link name="{}"/>'
_JOINT = '<joint name="{}" type="fixed"><parent link="{}"/><child link="{}"/></joint>'
BROKEN_TREES = {
    "a joint's missing child link": _robot(_LINK.format("a") + _JOINT.format("j", "a", "b")),
    "two links of one name": _robot(_LINK.format("a") * 2),
    "two roots": _robot(_LINK.format("a") + _LINK.format("b")),
    "a loop": _robot(_LINK.format("a") + _LINK.format("b") + _LINK.format("c") + _JOINT.format("j1", "a", "b")
                     + _JOINT.format("j2", "b", "c") + _JOINT.format("j3", "c", "b")),
    "an unknown joint type": _robot(_LINK.format("a") + _LINK.format("b")
                                    + '<joint name="j" type="hinge"><parent link="a"/><child link="b"/></joint>'),
}


@pytest.mark.parametrize("what", sorted(BROKEN_TREES))
def test_a_urdf_that_is_no_tree_is_refused_in_words(what):
    """The URDF checks (ollie_mb/urdf_checks.py) refuse, naming the file and the link or joint, what Pinocchio's
    URDF parser (urdfdom) refuses with "does not contain a valid URDF model" (yourdfpy's validation lets these
    through)."""
    import pinocchio

    from ollie_mb.urdf_checks import validate_urdf

    text = BROKEN_TREES[what]
    with pytest.raises(Exception):
        pinocchio.buildModelFromXML(text)
    with pytest.raises(ModelError, match=r"x\.urdf: .*(link|joint|tree|root)"):
        validate_urdf(text, "x.urdf")


def _not_positive_semidefinite(text: str, link: str) -> bool:
    """Whether the named link's inertia has no Cholesky factor even with a 1e-9 relative shift (an independent
    test of an indefinite matrix: the checks use eigenvalues)."""
    import xml.etree.ElementTree as ET

    el = next(x for x in ET.fromstring(text).findall("link") if x.get("name") == link).find("inertial/inertia")
    v = {k: float(el.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    try:
        np.linalg.cholesky(inertia + 1e-9 * np.abs(inertia).max() * np.eye(3))
        return False
    except np.linalg.LinAlgError:
        return True


def test_the_urdf_checks_accept_what_yourdfpy_accepts():
    """Every URDF example-robot-data ships that yourdfpy validates passes the checks too (and the skateboard),
    but for a physically impossible inertia (not positive semi-definite), which yourdfpy does not check:
    each such refusal names the link, and its inertia indeed has no Cholesky factor."""
    import glob
    import logging
    import re
    from importlib.metadata import distribution

    import yourdfpy

    from ollie_mb.urdf_checks import validate_urdf

    logging.getLogger("yourdfpy").setLevel(logging.CRITICAL)
    root = Path(distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots"))
    files = sorted(glob.glob(str(root / "**" / "*.urdf"), recursive=True))
    assert len(files) > 20
    checked, impossible = 0, []
    for f in files:
        text = Path(f).read_text(errors="replace")
        try:
            ok = yourdfpy.URDF.load(io.BytesIO(text.encode()), load_meshes=False, build_scene_graph=False).validate()
        except Exception:  # noqa: BLE001
            ok = False
        if not ok:
            continue
        checked += 1
        try:
            validate_urdf(text, f)
        except ModelError as exc:
            found = re.search(r"link '([^']+)': expected a positive \(semi-\)definite inertia", str(exc))
            assert found and str(exc).startswith(f), str(exc)
            assert _not_positive_semidefinite(text, found.group(1)), str(exc)
            impossible.append(Path(f).name)
    assert checked > 20 and len(impossible) < checked / 10, impossible
    validate_urdf(load_model(default_model(), {}).urdf, "skateboard")


def test_a_xacro_named_by_a_relative_path_finds_its_includes(repo, monkeypatch):
    """``$(dirname)/...`` includes resolve beside the including file whatever the working directory (a relative
    path once looked for xacro/xacro/skateboard.urdf.xacro); the quadrupeds' bases come from one shared macro."""
    monkeypatch.chdir(repo)
    wheels = compile_xacro(Path("xacro/skateboard_wheels.urdf.xacro"))
    assert wheels == compile_xacro((repo / "xacro" / "skateboard_wheels.urdf.xacro").resolve())
    for name, root in (("anymal_euler", "base"), ("solo12_euler", "base_link")):
        text = compile_xacro(Path(f"xacro/{name}.urdf.xacro"))
        assert text.count('type="prismatic"') >= 3 and f'<child link="{root}"/>' in text
