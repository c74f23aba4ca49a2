"""Checks of a URDF's text before Pinocchio builds a model from it: its tree and its numbers.

- the tree: every link and joint named once; each joint's ``parent`` and ``child`` links exist,
  its ``type`` is one URDF knows; no link is the child of two joints; exactly one root link and
  no loop (the joints form a tree, as URDF requires);
- the numbers: masses finite and >= 0 (kg), inertias finite and positive semi-definite
  (kg m^2), origins finite (m, rad), shapes of positive size (m), joint limits with
  ``lower <= upper``.

Read with the standard library's ElementTree: what yourdfpy's ``URDF.validate`` checks of the
tree and more (a missing link, two roots, a loop, which yourdfpy lets through and Pinocchio's
parser refuses without saying where), without importing yourdfpy, whose import of trimesh and
SciPy takes 1-2 s, more than a whole solve of the shipped ollie (tests/test_model.py: every URDF
example-robot-data ships that yourdfpy validates passes these checks too).  Errors name the file (``source``), the link or joint, and the value.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from .errors import ModelError

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


def _numbers(text: str | None, n: int, where: str, what: str) -> np.ndarray | None:
    """``n`` numbers of an attribute (None when absent); ModelError when they do not read as finite numbers."""
    if text is None:
        return None
    try:
        vals = np.array([float(v) for v in text.split()], float)
    except ValueError:
        raise ModelError(f"{where}: expected {n} numbers for {what}; found '{text}'") from None
    if vals.size != n:
        raise ModelError(f"{where}: expected {n} numbers for {what}; found '{text}'")
    if not np.all(np.isfinite(vals)):
        raise ModelError(f"{where}: expected finite numbers for {what}; found '{text}'")
    return vals


def check_tree(robot: ET.Element, source: str) -> None:
    """The links and joints form one tree (see the module docstring)."""
    links = [link.get("name") for link in robot.findall("link")]
    if not links:
        raise ModelError(f"{source}: expected at least one <link>; found none")
    for kind, names in (("link", links), ("joint", [j.get("name") for j in robot.findall("joint")])):
        if any(n is None or not n.strip() for n in names):
            raise ModelError(f"{source}: every <{kind}> needs a name; one has none")
        seen = {n for n in names if names.count(n) > 1}
        if seen:
            raise ModelError(f"{source}: {kind} names must be unique; found '{sorted(seen)[0]}' more than once")
    parent_of = {}
    for j in robot.findall("joint"):
        name, kind = j.get("name"), j.get("type")
        if kind not in JOINT_TYPES:
            raise ModelError(f"{source}: joint '{name}': type '{kind}' is not a URDF joint type; expected one of "
                             f"{', '.join(JOINT_TYPES)}")
        ends = {}
        for end in ("parent", "child"):
            e = j.find(end)
            ends[end] = e.get("link") if e is not None else None
            if ends[end] not in links:
                raise ModelError(f"{source}: joint '{name}': its {end} link '{ends[end]}' is not a link of the model")
        if ends["child"] in parent_of:
            raise ModelError(f"{source}: link '{ends['child']}' is the child of two joints "
                             f"('{parent_of[ends['child']][1]}' and '{name}'); expected a tree")
        parent_of[ends["child"]] = (ends["parent"], name)
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        raise ModelError(f"{source}: expected one root link (a tree of joints); found "
                         + (f"{len(roots)}: {', '.join(roots)}" if roots else "none (the joints form a loop)"))
    for link in links:  # every link reaches the root
        seen, at = set(), link
        while at in parent_of:
            if at in seen:
                raise ModelError(f"{source}: the joints form a loop through link '{at}'; expected a tree")
            seen.add(at)
            at = parent_of[at][0]


def check_inertia(inertia: np.ndarray, where: str) -> None:
    """A rotational inertia (kg m^2) is positive semi-definite (a point mass has zero inertia).

    The triangle inequality of the principal moments is not checked: published
    URDFs (example-robot-data's PR2, Romeo, ...) break it slightly.
    """
    eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    tol = max(1e-9 * float(np.max(np.abs(eig))), 1e-15)  # relative, and a floor for a point mass's rounding
    if eig[0] < -tol:
        raise ModelError(f"{where}: expected a positive (semi-)definite inertia (kg m^2); its principal moments are "
                         f"{', '.join(f'{e:.4g}' for e in eig)}")


def _check_inertial(link: ET.Element, where: str) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    mass = inertial.find("mass")
    if mass is not None:
        m = _numbers(mass.get("value"), 1, where, "the mass (kg)")
        if m is not None and m[0] < 0:
            raise ModelError(f"{where}: expected a finite mass >= 0 kg; found {m[0]:g} kg")
    origin = inertial.find("origin")
    if origin is not None:
        for attr in ("xyz", "rpy"):
            _numbers(origin.get(attr), 3, where, f"the centre of mass's {attr} (m, rad)")
    inertia = inertial.find("inertia")
    if inertia is not None:
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        v = [_numbers(inertia.get(k, "0"), 1, where, f"the inertia's {k} (kg m^2)")[0] for k in keys]
        ixx, ixy, ixz, iyy, iyz, izz = v
        check_inertia(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]), where)


def _check_geometry(geometry: ET.Element | None, where: str) -> None:
    """Sizes of URDF shapes are positive lengths (m)."""
    if geometry is None:
        return
    sizes = []
    box, cyl, sph = geometry.find("box"), geometry.find("cylinder"), geometry.find("sphere")
    if box is not None:
        sizes = [("box size", v) for v in _numbers(box.get("size", ""), 3, where, "the box size (m)")]
    elif cyl is not None:
        sizes = [("cylinder radius", cyl.get("radius")), ("cylinder length", cyl.get("length"))]
    elif sph is not None:
        sizes = [("sphere radius", sph.get("radius"))]
    for what, v in sizes:
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise ModelError(f"{where}: expected a positive {what} (m); found {v}") from None
        if not math.isfinite(v) or v <= 0:
            raise ModelError(f"{where}: expected a positive {what} (m); found {v}")


def check_numbers(robot: ET.Element, source: str) -> None:
    """Masses, inertias, origins, shapes and joint limits (see the module docstring)."""
    for link in robot.findall("link"):
        where = f"{source}: link '{link.get('name')}'"
        _check_inertial(link, where)
        for kind in ("visual", "collision"):
            for item in link.findall(kind):
                _check_geometry(item.find("geometry"), f"{where} {kind}")
    for j in robot.findall("joint"):
        where = f"{source}: joint '{j.get('name')}'"
        origin = j.find("origin")
        if origin is not None:
            for attr in ("xyz", "rpy"):
                _numbers(origin.get(attr), 3, where, f"the origin's {attr} (m, rad)")
        lim = j.find("limit")
        if lim is not None and lim.get("lower") is not None and lim.get("upper") is not None:
            lo = _numbers(lim.get("lower"), 1, where, "the lower limit")[0]
            hi = _numbers(lim.get("upper"), 1, where, "the upper limit")[0]
            if lo > hi:
                raise ModelError(f"{where}: limit lower {lo:g} > upper {hi:g}; expected lower <= upper")


def validate_urdf(text: str, source: str) -> None:
    """Raise :class:`ModelError` naming ``source`` when the URDF ``text`` is not a tree of valid numbers."""
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: not a valid URDF: {exc}") from None
    check_tree(robot, source)
    check_numbers(robot, source)
