"""Load a robot model from a URDF or a xacro file (with argument overrides).

A :class:`Model` holds the compiled URDF text, the numeric Pinocchio model built
from it, the xacro argument values that produced it, and the file's hash.  The
symbolic (CasADi) functions come from :meth:`Model.symbolic`.

Units are SI.  The world frame is the URDF root, z up; Pinocchio's default
gravity (-9.81 m/s^2 along z) is used.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ModelError, did_you_mean
from .finite import non_finite
from .urdf_checks import validate_urdf

POSITION_UNIT = {"prismatic": "m", "revolute": "rad"}
EFFORT_UNIT = {"prismatic": "N", "revolute": "N m"}


def coordinate_kinds(model: pin.Model) -> list[str]:
    """``prismatic`` or ``revolute`` per velocity coordinate of a Pinocchio model (a planar or
    free-flyer joint counts as revolute for all its coordinates, as the rest of ollie-mb reports them)."""
    kinds = []
    for j in range(1, model.njoints):
        short = model.joints[j].shortname()
        prismatic = short.startswith("JointModelP") and "Planar" not in short
        kinds += ["prismatic" if prismatic else "revolute"] * model.nvs[j]
    return kinds
from .resources import find_model_file

_XACRO_NS = "http://www.ros.org/wiki/xacro"


def is_xacro(path: Path) -> bool:
    """True for ``*.xacro`` files (including ``*.urdf.xacro``)."""
    return Path(path).suffix == ".xacro"


def xacro_arguments(path: Path) -> dict[str, str]:
    """The ``<xacro:arg>`` names a xacro file declares, with their default values (text)."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except FileNotFoundError:
        raise ModelError(f"{path}: model file not found") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read the model: {exc.strerror or exc}") from None
    except ET.ParseError as exc:
        raise ModelError(f"{path}: expected a xacro model (XML), but the file does not parse as XML ({exc})") from None
    out: dict[str, str] = {}
    for inc in _included(path, root):  # an included file's arguments are the model's too (declared there first)
        out.update(xacro_arguments(inc))
    for el in root.iter(f"{{{_XACRO_NS}}}arg"):
        name = el.get("name")
        if name:
            out[name] = el.get("default", "")
    return out


def _included(path: Path, root, depth: int = 0) -> list[Path]:
    """The files a xacro file includes by a ``filename`` relative to it (``$(dirname)/...``, xacro's own way to
    name a file beside the including one) or absolute; ``$(find ...)`` packages are not followed."""
    if depth > 8:
        raise ModelError(f"{path}: xacro:include nested more than 8 deep (an include cycle?)")
    out = []
    for el in root.iter(f"{{{_XACRO_NS}}}include"):
        name = el.get("filename", "").replace("$(dirname)", str(path.parent.resolve()))
        if name and "$(" not in name:
            out.append((path.parent / name).resolve())
    return out


RANGES_NS = "https://github.com/ollie-mb/xacro-ranges"
_BOUNDS = {"gt": (lambda v, b: v > b, ">"), "ge": (lambda v, b: v >= b, ">="),
           "lt": (lambda v, b: v < b, "<"), "le": (lambda v, b: v <= b, "<=")}


def argument_ranges(path: Path) -> dict[str, dict]:
    """The ranges a xacro file declares for its arguments: ``{name: {"gt": 0.0, ..., "unit": "m"}}``.

    A model declares them in its own namespace, which xacro passes through and
    URDF readers ignore::

        <ollie:ranges xmlns:ollie="https://github.com/ollie-mb/xacro-ranges">
          <ollie:range arg="L" gt="0" unit="m"/>   <!-- also ge, lt, le -->
        </ollie:ranges>
    """
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return {}
    out: dict[str, dict] = {}
    for inc in _included(Path(path), root):
        out.update(argument_ranges(inc))
    for el in root.iter(f"{{{RANGES_NS}}}range"):
        name = el.get("arg")
        if not name:
            continue
        item: dict = {"unit": el.get("unit", "")}
        for key in _BOUNDS:
            if el.get(key) is not None:
                try:
                    item[key] = float(el.get(key))
                except ValueError:
                    raise ModelError(f"{path}: <ollie:range arg=\"{name}\">: {key}: expected a number, found {el.get(key)!r}") from None
        out[name] = item
    return out


def check_argument_ranges(path: Path, values: dict, declared: dict | None = None) -> None:
    """Raise :class:`ModelError` for an argument value outside the range the xacro declares for it."""
    for name, rng in argument_ranges(path).items():
        if name not in values:
            continue
        v = values[name]
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise ModelError(f"{path}: xacro argument {name}: expected a number, found {v!r}") from None
        if not math.isfinite(x):
            continue  # compile_xacro reports it
        for key, (ok, sign) in _BOUNDS.items():
            if key in rng and not ok(x, rng[key]):
                unit = f" {rng['unit']}" if rng.get("unit") else ""
                limits = " and ".join(f"{_BOUNDS[k][1]} {rng[k]:g}" for k in _BOUNDS if k in rng)
                raise ModelError(f"{path}: xacro argument {name} = {x:g}{unit} is outside its declared range: "
                                 f"expected {name} {limits}{unit} (the model's <ollie:range arg=\"{name}\">)")


def _format_arg(value) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def argument_problems(args: dict, declared: dict) -> tuple[str, str | None]:
    """``(the names of args the model does not declare, each with a did-you-mean hint; the first argument whose
    value is not a finite number or a word)``: empty and None when the arguments are fine."""
    unknown = ", ".join(f"'{k}'{did_you_mean(k, declared)}" for k in args if k not in declared)
    bad = next((k for k, v in args.items() if not isinstance(v, (int, float, str, bool)) or non_finite(v)), None)
    return unknown, bad


def compile_xacro(path: Path, args: dict | None = None) -> str:
    """Compile a xacro file to URDF text with argument overrides.

    Raises :class:`ModelError` naming the file for an argument the file does not
    declare, or when xacro fails.
    """
    from xacrodoc import XacroDoc, packages

    path = Path(path)
    declared = xacro_arguments(path)
    args = dict(args or {})
    unknown, bad = argument_problems(args, declared)
    if unknown:
        raise ModelError(f"{path}: xacro argument(s) not declared by the model: {unknown}; declared: "
                         f"{', '.join(declared) or 'none'}")
    if bad is not None:
        raise ModelError(f"{path}: xacro argument {bad}: expected a finite number (or a word); found {args[bad]!r}")
    try:
        subargs = {k: _format_arg(v) for k, v in args.items()}
        text = path.read_text(encoding="utf-8")
        if "$(find " in text:  # $(find example-robot-data): its package.xml names it example_robot_descriptions
            from .resources import example_robot_data_root

            root = example_robot_data_root()
            if root is not None:
                packages.update_package_cache({"example-robot-data": str(root)})
        if "$(dirname)" in text:  # xacrodoc compiles text with no file behind it: name this file's folder for it
            packages.walk_up_from(path)
            doc = XacroDoc.from_string(text.replace("$(dirname)", str(path.parent.resolve())), subargs=subargs,
                                       rootdir=path.parent)
        else:
            doc = XacroDoc.from_file(path, subargs=subargs)
        return doc.to_urdf_string()
    except Exception as exc:  # xacro raises many kinds
        raise ModelError(f"{path}: xacro could not compile the model: {exc}") from None


def _check_robot_xml(text: str, source: str) -> None:
    """The text must be XML whose root element is ``<robot>``."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: not a URDF: expected XML with a <robot> root element, "
                         f"but the file does not parse as XML ({exc})") from None
    tag = root.tag.split("}")[-1]
    if tag != "robot":
        raise ModelError(f"{source}: not a URDF: expected a <robot> root element, found <{tag}>")


@dataclass(frozen=True)
class Model:
    """A model ready for the numeric and symbolic tools.

    Attributes
    ----------
    path : the model source file (``.urdf`` or ``.urdf.xacro``)
    args : xacro argument values used (all declared arguments, defaults filled in;
           numbers as floats); empty for a plain URDF
    urdf : the URDF text
    design : the design variables (:class:`ollie_mb.design.DesignMap`) or None; then
             ``urdf`` and ``args`` are at the design's start values
    """

    path: Path
    args: dict
    urdf: str = field(repr=False)
    design: object = field(default=None, repr=False)  # a model with design variables is another model

    @cached_property
    def pinocchio(self) -> pin.Model:
        """The numeric Pinocchio model (fixed base: the URDF's joints only)."""
        try:
            return pin.buildModelFromXML(self.urdf)
        except Exception as exc:
            raise ModelError(f"{self.path}: Pinocchio could not parse the URDF: {exc}") from None

    @cached_property
    def sha256(self) -> str:
        """SHA-256 of the model source file's bytes."""
        return hashlib.sha256(Path(self.path).read_bytes()).hexdigest()

    @property
    def nq(self) -> int:
        return self.pinocchio.nq

    @property
    def nv(self) -> int:
        return self.pinocchio.nv

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the moving joints, in the order of ``q`` (one coordinate each)."""
        m = self.pinocchio
        return tuple(m.names[j] for j in range(1, m.njoints))

    @cached_property
    def frame_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.pinocchio.frames)

    @property
    def gravity(self) -> float:
        """Magnitude of gravity (m/s^2)."""
        return float(np.linalg.norm(self.pinocchio.gravity.linear))

    def joint_kind(self, name: str) -> str:
        """``prismatic`` or ``revolute`` (see :func:`coordinate_kinds`) of a one-coordinate joint."""
        m = self.pinocchio
        if not m.existJointName(name):
            raise ModelError(f"{self.path}: no joint '{name}'{did_you_mean(name, self.joint_names)}")
        return coordinate_kinds(m)[m.idx_vs[m.getJointId(name)]]

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` in ``q`` and ``v`` (requires one coordinate per joint)."""
        m = self.pinocchio
        if not m.existJointName(name) or name == "universe":
            raise ModelError(
                f"{self.path}: no joint '{name}'{did_you_mean(name, self.joint_names)}; "
                f"joints: {', '.join(self.joint_names)}"
            )
        j = m.getJointId(name)
        if m.nqs[j] != 1 or m.nvs[j] != 1:
            raise ModelError(f"{self.path}: joint '{name}' has {m.nqs[j]} coordinates; only 1-DoF joints are supported here")
        return m.idx_qs[j]

    def require_frame(self, name: str) -> None:
        """Raise :class:`ModelError` naming ``name`` when the model has no such frame."""
        if name not in self.frame_names:
            raise ModelError(
                f"{self.path}: no frame '{name}'{did_you_mean(name, self.frame_names)}; "
                f"frames: {', '.join(n for n in self.frame_names if n != 'universe')}"
            )

    def symbolic(self, frames=()):
        """The CasADi functions of this model (see :class:`ollie_mb.symbolic.SymbolicModel`)."""
        from .symbolic import SymbolicModel

        for f in frames:
            self.require_frame(f)
        return SymbolicModel(self.urdf, frames=tuple(frames), source=str(self.path), design=self.design)

    # --- numeric helpers -------------------------------------------------
    def frame_position(self, frame: str, q) -> np.ndarray:
        """World position (m) of ``frame`` at configuration ``q``."""
        self.require_frame(frame)
        m = self.pinocchio
        data = m.createData()
        pin.framesForwardKinematics(m, data, np.asarray(q, float))
        return data.oMf[m.getFrameId(frame)].translation.copy()

    def _yourdfpy(self):
        """The URDF read by yourdfpy (no meshes, no scene graph), for the tables of links and joints."""
        import logging

        import yourdfpy

        logging.getLogger("yourdfpy").setLevel(logging.CRITICAL)
        return yourdfpy.URDF.load(io.BytesIO(self.urdf.encode()), load_meshes=False, build_scene_graph=False)

    def bodies(self) -> list[dict]:
        """Links with their mass (kg), CoM (m, link frame) and inertia (kg m^2), via yourdfpy."""
        def row(link):
            i = link.inertial
            has = (lambda name: i is not None and getattr(i, name) is not None)
            return {"name": link.name, "mass": float(i.mass) if has("mass") else 0.0,
                    "com": list(map(float, i.origin[:3, 3])) if has("origin") else [0.0, 0.0, 0.0],
                    "inertia": np.asarray(i.inertia).tolist() if has("inertia") else None, "visuals": len(link.visuals)}

        return [row(link) for link in self._yourdfpy().robot.links]

    def joints(self) -> list[dict]:
        """Joints with type, parent, child, axis and limits, via yourdfpy."""
        return [{"name": j.name, "type": j.type, "parent": j.parent, "child": j.child,
                 "axis": None if j.axis is None else list(map(float, j.axis)),
                 "limits": None if j.limit is None or j.limit.lower is None else [float(j.limit.lower), float(j.limit.upper)]}
                for j in self._yourdfpy().robot.joints]


def _parse_value(text: str):
    try:
        v = float(text)
    except ValueError:
        return text
    return v


def total_weight(model: Model) -> float:
    """The model's total weight (N; 1 for a massless model): the scale of forces, efforts and impulses
    (the NLP's and the verification's)."""
    m = model.pinocchio
    W = float(sum(m.inertias[i].mass for i in range(m.njoints)) * model.gravity)
    return W if W > 0 else 1.0


def load_model(path: str | Path, args: dict | None = None, relative_to: Path | None = None) -> Model:
    """Load a ``.urdf`` or ``.urdf.xacro`` model.

    ``args`` overrides xacro arguments (names must be declared by the file); a
    plain URDF accepts none.  ``relative_to`` is the folder a relative ``path``
    is looked up from first (the schedule's folder).
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"load_model: expected a URDF or xacro file's path (str or Path); found {type(path).__name__}")
    if args is not None and not isinstance(args, dict):
        raise TypeError(f"load_model: args: expected a dict of xacro argument names to values; found {type(args).__name__}")
    found = find_model_file(path, relative_to)
    if found is None:
        from .resources import folder

        where = ([f"beside {relative_to}"] if relative_to is not None else []) + ["in the working directory",
                 f"among the shipped models in {folder('xacro')} and {folder('urdf')}"]
        raise ModelError(f"{path}: model file not found (looked {', '.join(where)})")
    args = dict(args or {})
    if is_xacro(found):
        declared = xacro_arguments(found)
        values = {k: _parse_value(str(args.get(k, v))) for k, v in declared.items()}
        unknown = [k for k in args if k not in declared]
        if not unknown:
            check_argument_ranges(found, values)
        text = compile_xacro(found, args)
    else:
        if args:
            raise ModelError(f"{found}: a plain URDF takes no arguments, got: {', '.join(args)}")
        try:
            text = found.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            raise ModelError(f"{found}: not a URDF: expected an XML text file, found binary data") from None
        except OSError as exc:
            raise ModelError(f"{found}: cannot read the model: {exc.strerror or exc}") from None
        values = {}
    _check_robot_xml(text, str(found))
    validate_urdf(text, str(found))
    model = Model(path=found, args=values, urdf=text)
    model.pinocchio  # parse now so errors surface at load time
    return model


def solve_configuration(
    model: Model,
    q0,
    heights: dict[str, float],
    free: list[str],
    fixed: dict[str, float] | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
) -> np.ndarray:
    """A configuration near ``q0`` at which each frame in ``heights`` is at that z (m).

    Only the joints named in ``free`` move (Gauss-Newton, minimum-norm steps);
    ``fixed`` sets joint values first.  Raises :class:`ModelError` when no
    solution is found.  Used to find contact configurations (for example the
    pitch at which a second point touches the ground) and initial guesses.
    """
    m = model.pinocchio
    data = m.createData()
    q = np.array(q0, dtype=float)
    for name, val in (fixed or {}).items():
        q[model.joint_index(name)] = val
    idx = [model.joint_index(n) for n in free]
    fids = []
    for f in heights:
        model.require_frame(f)
        fids.append(m.getFrameId(f))
    target = np.array(list(heights.values()), float)
    for _ in range(max_iter):
        pin.computeJointJacobians(m, data, q)
        pin.framesForwardKinematics(m, data, q)
        z = np.array([data.oMf[f].translation[2] for f in fids])
        r = z - target
        if np.max(np.abs(r), initial=0.0) < tol:
            return q
        J = np.array([np.reshape(pin.getFrameJacobian(m, data, f, pin.LOCAL_WORLD_ALIGNED), (6, m.nv))[2, idx] for f in fids])
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        q[idx] += step
    if np.max(np.abs(r), initial=0.0) < 1e-8:
        return q
    raise ModelError(
        f"{model.path}: no configuration puts {', '.join(f'{f} at z={h:g}' for f, h in heights.items())} "
        f"by moving {', '.join(free)} (residual {np.max(np.abs(r)):.3g} m)"
    )


def wrap_angle(a: float) -> float:
    """Angle in (-pi, pi]."""
    return (a + math.pi) % (2 * math.pi) - math.pi
