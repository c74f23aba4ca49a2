"""Design variables: model quantities as exact CasADi expressions of model arguments.

A *design* names model arguments that become decision variables of the NLP:
xacro arguments of a ``.urdf.xacro`` model, or single numbers of a plain URDF
(a joint's origin coordinate, a link's mass, centre of mass or inertia entry).

How the model depends on them (the approach, and why)
-----------------------------------------------------
The model is regenerated (xacro, or the URDF with the number replaced) and parsed
by Pinocchio at sample values of the design vector ``p``.  From each parse the
quantities Pinocchio's algorithms use are read off:

- each joint's placement in its parent (translation, rotation matrix), ``12 x njoints``;
- each body's *dynamic parameters* ``(m, m c, I about the joint frame)``, ``10 x njoints``;
- each frame's placement (``model.frames[f].placement``), ``12 x nframes``.

Working at Pinocchio's level, not the URDF's, means the URDF parser's own work
stays exact: links fixed to a moving body are merged into its inertia, and the
frames of fixed joints get their composed placements.  Dynamic parameters (rather
than mass, CoM and inertia about the CoM) are linear under that merging, so a
URDF whose numbers are polynomials of ``p`` yields polynomials here too (the
skateboard's deck inertia ``m_b (L + 2 w)^2 / 12`` is cubic in ``m_b, L, w``).

Each quantity that varies is fitted by the lowest-degree multivariate polynomial
(total degree <= :data:`MAX_DEGREE`) and accepted only when it reproduces fresh
random samples to :data:`REL_TOL` relative; anything else (a ``sqrt``, an angle
in an ``rpy``) is refused with a :class:`~ollie_mb.errors.ModelError` naming the
quantity, the Pinocchio element (named after its URDF joint or link) and the
arguments it depends on.  Quantities that do not vary keep their parsed values
exactly.  The result is a CasADi Function ``p -> (joints, inertias, frames)``
that the bridge evaluates on a symbol ``p``, sets into the model cast to
``casadi.SX`` and traces every function with ``p`` as an extra input.
"""

from __future__ import annotations

import ast
import functools
import itertools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from .errors import ModelError

MAX_DEGREE = 4
REL_TOL = 1e-12
_CHECKS = 4  # fresh verification points per degree tried


# ---------------------------------------------------------------------------
# URDF quantities of a plain URDF
# ---------------------------------------------------------------------------
_AXES = {"x": 0, "y": 1, "z": 2, "roll": 0, "pitch": 1, "yaw": 2}
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def parse_locator(text: str) -> tuple:
    """``"joint NAME origin x|y|z|roll|pitch|yaw"``, ``"link NAME mass"``, ``"link NAME com x|y|z"``
    or ``"link NAME inertia ixx|ixy|ixz|iyy|iyz|izz"`` -> a tuple; ValueError with the forms otherwise."""
    parts = str(text).split()
    forms = ("'joint NAME origin x|y|z|roll|pitch|yaw', 'link NAME mass', 'link NAME com x|y|z', "
             "'link NAME inertia ixx|ixy|ixz|iyy|iyz|izz'")
    ok = (
        (len(parts) == 4 and parts[0] == "joint" and parts[2] == "origin" and parts[3] in _AXES)
        or (len(parts) == 3 and parts[0] == "link" and parts[2] == "mass")
        or (len(parts) == 4 and parts[0] == "link" and parts[2] == "com" and parts[3] in ("x", "y", "z"))
        or (len(parts) == 4 and parts[0] == "link" and parts[2] == "inertia" and parts[3] in _INERTIA)
    )
    if not ok:
        raise ValueError(f"expected one of {forms}; found {text!r}")
    return tuple(parts)


def _element(root, loc: tuple, source: str):
    kind, name = loc[0], loc[1]
    el = next((e for e in root.findall(kind) if e.get("name") == name), None)
    if el is None:
        names = [e.get("name") for e in root.findall(kind)]
        raise ModelError(f"{source}: no {kind} '{name}' in the URDF; {kind}s: {', '.join(map(str, names))}")
    return el


def read_urdf_number(urdf: str, loc: tuple, source: str) -> float:
    """The current value of the URDF number at ``loc`` (see :func:`parse_locator`)."""
    root = ET.fromstring(urdf)
    return float(_set(root, loc, None, source))


def _set(root, loc: tuple, value, source: str):
    """Set (or, with ``value`` None, read) the number at ``loc`` in the parsed URDF ``root``."""
    el = _element(root, loc, source)
    if loc[0] == "joint":
        origin = el.find("origin")
        if origin is None:
            origin = ET.SubElement(el, "origin")
        attr = "xyz" if loc[3] in ("x", "y", "z") else "rpy"
        vals = [float(t) for t in (origin.get(attr) or "0 0 0").split()]
        i = _AXES[loc[3]]
        if value is None:
            return vals[i]
        vals[i] = value
        origin.set(attr, " ".join(repr(float(v)) for v in vals))
        return value
    inertial = el.find("inertial")
    if inertial is None:
        raise ModelError(f"{source}: link '{loc[1]}' has no <inertial> element to take a design {loc[2]} from")
    if loc[2] == "mass":
        node, attr = inertial.find("mass"), "value"
    elif loc[2] == "inertia":
        node, attr = inertial.find("inertia"), loc[3]
    else:
        node = inertial.find("origin")
        if node is None:
            node = ET.SubElement(inertial, "origin")
        vals = [float(t) for t in (node.get("xyz") or "0 0 0").split()]
        i = _AXES[loc[3]]
        if value is None:
            return vals[i]
        vals[i] = value
        node.set("xyz", " ".join(repr(float(v)) for v in vals))
        return value
    if node is None:
        raise ModelError(f"{source}: link '{loc[1]}' has no <{'mass' if loc[2] == 'mass' else 'inertia'}> element")
    if value is None:
        return float(node.get(attr) or 0.0)
    node.set(attr, repr(float(value)))
    return value


def urdf_with(urdf: str, values: dict[tuple, float], source: str) -> str:
    """The URDF text with each located number replaced by its value."""
    root = ET.fromstring(urdf)
    for loc, v in values.items():
        _set(root, loc, v, source)
    return ET.tostring(root, encoding="unicode")


# ---------------------------------------------------------------------------
# Pinocchio's quantities of a parsed model
# ---------------------------------------------------------------------------
def _placement_column(M) -> np.ndarray:
    return np.concatenate([np.asarray(M.translation), np.asarray(M.rotation).ravel(order="F")])


def model_quantities(model) -> np.ndarray:
    """The flat vector ``[joints (12 x nj), inertias (10 x nj), frames (12 x nf)]`` (each column-major)."""
    nj, nf = model.njoints, len(model.frames)
    J = np.zeros((12, nj))
    inertia = np.zeros((10, nj))
    F = np.zeros((12, nf))
    for i in range(nj):
        J[:, i] = _placement_column(model.jointPlacements[i])
        inertia[:, i] = np.asarray(model.inertias[i].toDynamicParameters())
    for f in range(nf):
        F[:, f] = _placement_column(model.frames[f].placement)
    return np.concatenate([J.ravel(order="F"), inertia.ravel(order="F"), F.ravel(order="F")])


def _quantity_names(model) -> list[str]:
    """Words for every entry of :func:`model_quantities` (URDF joint / link names)."""
    pl = ["translation x", "translation y", "translation z"] + [f"rotation R[{r}][{c}]" for c in range(3) for r in range(3)]
    dp = ["mass", "first moment m*c_x", "first moment m*c_y", "first moment m*c_z",
          "inertia Ixx about the joint", "inertia Ixy", "inertia Iyy", "inertia Ixz", "inertia Iyz", "inertia Izz"]
    names = []
    for i in range(model.njoints):
        names += [f"placement of joint '{model.names[i]}' ({w})" for w in pl]
    for i in range(model.njoints):
        links = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == i]
        names += [f"inertia of the body of joint '{model.names[i]}' (URDF links {', '.join(links) or '-'}): {w}" for w in dp]
    for f in model.frames:
        names += [f"placement of frame '{f.name}' (URDF {'link' if f.type == pin.FrameType.BODY else 'joint'} "
                  f"'{f.name}') ({w})" for w in pl]
    return names


# ---------------------------------------------------------------------------
# Polynomial fit
# ---------------------------------------------------------------------------
def _exponents(n: int, degree: int) -> list[tuple]:
    out = []
    for d in range(degree + 1):
        for combo in itertools.combinations_with_replacement(range(n), d):
            e = [0] * n
            for i in combo:
                e[i] += 1
            out.append(tuple(e))
    return out


def _basis(U: np.ndarray, exps: list[tuple]) -> np.ndarray:
    return np.column_stack([np.prod(U ** np.asarray(e, float), axis=1) for e in exps])


@dataclass(eq=False)
class DesignMap:
    """The design vector and the model's quantities as CasADi expressions of it.

    ``names, lower, upper, start`` per design variable (SI units of the argument);
    ``function``: casadi Function ``p -> (joints 12 x nj, inertias 10 x nj, frames 12 x nf)``;
    ``degrees``: for each quantity that depends on ``p``, its words -> polynomial degree;
    ``max_error``: the largest relative error seen at the verification points.
    Two maps are equal when their variables are (names, bounds, start, how each enters the model): the fitted
    function and its figures follow from them.
    """

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    start: np.ndarray
    function: ca.Function
    degrees: dict
    max_error: float
    variables: tuple = ()  # the DesignVariable of each name

    @property
    def size(self) -> int:
        return len(self.names)

    @functools.cached_property
    def serialized(self) -> str:
        return self.function.serialize()

    def _identity(self) -> tuple:
        return (tuple(self.names), tuple(map(float, self.lower)), tuple(map(float, self.upper)),
                tuple(map(float, self.start)), tuple(self.variables))

    def __eq__(self, other) -> bool:
        return isinstance(other, DesignMap) and self._identity() == other._identity()

    def __hash__(self) -> int:
        return hash(self._identity())


def fit_design(generate, names, lower, upper, start, source: str = "<model>", seed: int = 0,
               max_degree: int = MAX_DEGREE) -> DesignMap:
    """Fit the model quantities as polynomials of the design vector.

    ``generate(values: np.ndarray) -> pinocchio.Model`` builds the numeric model at
    a design vector.  Raises :class:`ModelError` (naming ``source``) for a
    quantity no polynomial of degree <= ``max_degree`` reproduces to :data:`REL_TOL`.
    """
    names = tuple(names)
    lo, hi, p0 = (np.asarray(a, float) for a in (lower, upper, start))
    c = 0.5 * (lo + hi)
    s = np.where(hi > lo, 0.5 * (hi - lo), 1.0)
    m0 = generate(p0)
    y0 = model_quantities(m0)

    def sample(U):  # the quantities at scaled design points U (rows in [-1, 1]^n)
        return np.array([model_quantities(generate(c + s * u)) for u in U])

    U_all, Y_all, moved_by = _one_at_a_time(sample, names, (p0 - c) / s, y0)
    if Y_all.shape[1] != y0.size:
        raise ModelError(f"{source}: the model's structure changes with the design arguments")
    coeffs, degrees, max_err = _fit(sample, U_all, Y_all, y0, names, _quantity_names(m0), moved_by,
                                    np.random.default_rng(seed), source, max_degree)
    p = ca.SX.sym("p", len(names))
    flat = ca.vertcat(*_polynomials(coeffs, y0, (p - c) / s))
    nj, nf = m0.njoints, len(m0.frames)
    J = ca.reshape(flat[: 12 * nj], 12, nj)
    inertia = ca.reshape(flat[12 * nj : 22 * nj], 10, nj)
    F = ca.reshape(flat[22 * nj :], 12, nf)
    fn = ca.Function("design", [p], [J, inertia, F], ["p"], ["joints", "inertias", "frames"], {"cse": True})
    return DesignMap(names, lo, hi, p0, fn, degrees, max_err)


def _one_at_a_time(sample, names, u0, y0):
    """The start (scaled ``u0``) and each argument at either end of its range, the others at the start:
    ``(U, Y, moved_by)``, ``moved_by[k]`` the arguments that move quantity ``k`` (for the error messages)."""
    n = len(names)
    U_oat, moved_by = [], [set() for _ in y0]
    for i in range(n):
        for side in (-1.0, 1.0):
            u = u0.copy()
            u[i] = side
            U_oat.append(u)
    Y_oat = sample(U_oat) if n else np.zeros((0, len(y0)))
    for r in range(len(U_oat)):
        for k in np.nonzero(Y_oat[r] != y0)[0]:
            moved_by[k].add(names[r // 2])
    return (np.vstack([u0[None, :], np.array(U_oat).reshape(-1, n)]), np.vstack([y0[None, :], Y_oat]), moved_by)


def _fit(sample, U_all, Y_all, y0, names, words, moved_by, rng, source: str, max_degree: int):
    """Each varying quantity's polynomial of the lowest degree that reproduces fresh random points to
    :data:`REL_TOL`: ``(coeffs {k: (exponents, coefficients)}, degrees {quantity name: degree}, max error)``."""
    n = len(names)
    varying = [k for k in range(len(y0)) if np.any(Y_all[:, k] != y0[k])]
    noise_floor = 1e-6 * float(np.max(np.abs(Y_all))) if Y_all.size else 0.0
    coeffs: dict[int, tuple[list, np.ndarray]] = {}
    degrees: dict[str, int] = {}
    pending, max_err = list(varying), 0.0
    for deg in range(1, max_degree + 1):
        if not pending:
            break
        exps = _exponents(n, deg)
        need = len(exps) + 3  # least squares over a few more points than unknowns; fresh points check it
        if len(U_all) < need:
            U_new = rng.uniform(-1, 1, (need - len(U_all), n))
            U_all = np.vstack([U_all, U_new])
            Y_all = np.vstack([Y_all, sample(U_new)])
        # quantities that vary only at points not seen yet still count as varying
        pending = sorted(set(pending) | {k for k in range(len(y0)) if np.any(Y_all[:, k] != y0[k])} - set(coeffs))
        U_chk = rng.uniform(-1, 1, (_CHECKS, n))
        Y_chk = sample(U_chk)
        pending = sorted(set(pending) | {k for k in range(len(y0)) if np.any(Y_chk[:, k] != y0[k])} - set(coeffs))
        B, Bc = _basis(U_all, exps), _basis(U_chk, exps)
        C = np.linalg.lstsq(B, Y_all[:, pending], rcond=None)[0]
        still = []
        for j, k in enumerate(pending):
            scale = max(np.max(np.abs(Y_all[:, k])), np.max(np.abs(Y_chk[:, k])), 1e-300)
            ck = C[:, j].copy()
            ck[np.abs(ck) < 1e-14 * scale] = 0.0  # round-off coefficients: keep expressions small
            support = np.nonzero(ck)[0]
            if len(support):
                ck[support] = np.linalg.lstsq(B[:, support], Y_all[:, k], rcond=None)[0]
            # judged against the model's own magnitudes too: a quantity that is zero up to round-off (the Ixz of
            # two equal masses placed symmetrically) has a relative error of order one against itself
            err = np.max(np.abs(Bc @ ck - Y_chk[:, k])) / max(scale, noise_floor)
            if err <= REL_TOL:
                coeffs[k] = ([exps[i] for i in support], ck[support])
                degrees[words[k]] = deg
                max_err = max(max_err, err)
            else:
                still.append((k, err))
        pending = [k for k, _ in still]
        U_all, Y_all = np.vstack([U_all, U_chk]), np.vstack([Y_all, Y_chk])
        if deg == max_degree and still:
            k, err = max(still, key=lambda t: t[1])
            args = ", ".join(sorted(moved_by[k])) or ", ".join(names)
            raise ModelError(
                f"{source}: the {words[k]} depends on the design argument(s) {args} in a way no polynomial of "
                f"degree <= {max_degree} represents exactly (relative error {err:.2g} > {REL_TOL:g}); "
                f"design variables must enter the model's numbers polynomially (lengths, masses, inertias)"
            )
    return coeffs, degrees, max_err


def _polynomials(coeffs: dict, y0, u) -> list:
    """Each quantity as a CasADi expression of the scaled design ``u``: its polynomial, or its constant."""
    out = []
    for k in range(len(y0)):
        if k not in coeffs:
            out.append(ca.SX(float(y0[k])))
            continue
        exps, ck = coeffs[k]
        expr = ca.SX(0)
        for e, a in zip(exps, ck):
            term = ca.SX(float(a))
            for i, ei in enumerate(e):
                if ei:
                    term = term * u[i] ** ei if ei > 1 else term * u[i]
            expr = expr + term
        out.append(expr)
    return out


# ---------------------------------------------------------------------------
# Design expressions (objective terms and constraints): arithmetic of design names
# ---------------------------------------------------------------------------
_BIN = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
        ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a ** b}
_FUNCS = {"sqrt": ca.sqrt, "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "exp": ca.exp, "log": ca.log}


def design_expression(text: str, symbols: dict):
    """Evaluate ``text`` (``+ - * / **``, numbers, ``pi``, sqrt/sin/cos/tan/exp/log and the names in
    ``symbols``) on ``symbols``; ValueError naming the unknown name or construct."""

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id in symbols:
                return symbols[node.id]
            if node.id == "pi":
                return math.pi
            raise ValueError(f"unknown name '{node.id}' (design variables: {', '.join(symbols) or 'none'})")
        if isinstance(node, ast.BinOp) and type(node.op) in _BIN:
            return _BIN[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS and len(node.args) == 1 and not node.keywords:
            return _FUNCS[node.func.id](ev(node.args[0]))
        raise ValueError(f"unsupported expression {ast.unparse(node)!r} (use + - * / **, numbers, design names)")

    try:
        tree = ast.parse(str(text), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"not an expression: {text!r} ({exc.msg})") from None
    return ev(tree)


# ---------------------------------------------------------------------------
# Models with a design
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class DesignVariable:
    """One design variable: bounds and start (units of the argument) and, for a plain URDF, the number it sets."""

    name: str
    lower: float
    upper: float
    start: float
    locator: tuple | None = None  # None: a xacro argument of that name


def _urdf_text(model, variables: tuple[DesignVariable, ...], values) -> str:
    from .model import compile_xacro, is_xacro

    vals = {v.name: float(x) for v, x in zip(variables, values)}
    if is_xacro(model.path):
        return compile_xacro(model.path, {**model.args, **vals})
    return urdf_with(model.urdf, {v.locator: vals[v.name] for v in variables}, str(model.path))


def model_at(model, values: dict):
    """``model`` (with a design) regenerated at design ``values`` (name -> value): a fixed Model."""
    from .model import Model

    d = model.design
    if d is None:
        raise ModelError(f"{model.path}: the model has no design variables")
    unknown = [k for k in values if k not in d.names]
    if unknown:
        raise ModelError(f"{model.path}: no design variable {', '.join(unknown)}; design: {', '.join(d.names)}")
    full = [float(values.get(n, s)) for n, s in zip(d.names, d.start)]
    text = _urdf_text(model, d.variables, full)
    return Model(path=model.path, args={**model.args, **dict(zip(d.names, full))}, urdf=text)


def _fit_cached(model, variables: tuple[DesignVariable, ...]) -> DesignMap:
    return _fit_key(str(model.path), tuple(sorted(model.args.items())), model.urdf, variables)


@functools.lru_cache(maxsize=16)
def _fit_key(path: str, args: tuple, urdf: str, variables: tuple[DesignVariable, ...]) -> DesignMap:
    from .model import Model

    model = Model(path=__import__("pathlib").Path(path), args=dict(args), urdf=urdf)

    def generate(values):
        return pin.buildModelFromXML(_urdf_text(model, variables, values))

    dm = fit_design(generate, [v.name for v in variables], [v.lower for v in variables],
                    [v.upper for v in variables], [v.start for v in variables], source=str(model.path))
    dm.variables = variables
    return dm


def with_design(model, variables: list[DesignVariable]):
    """``model`` at the design's start values, carrying the fitted :class:`DesignMap` (``model.design``).

    For a xacro model each variable names a declared argument; for a plain URDF each
    has a ``locator`` (see :func:`parse_locator`).
    """
    from .model import Model, is_xacro

    variables = tuple(variables)
    if not variables:
        return model
    if is_xacro(model.path):
        start_args = {**model.args, **{v.name: v.start for v in variables}}
        base = Model(path=model.path, args=start_args, urdf="")
    else:
        for v in variables:
            if v.locator is None:
                raise ModelError(f"{model.path}: design variable '{v.name}' of a plain URDF needs urdf: "
                                 f"'joint NAME origin x' (or 'link NAME mass', ...)")
        base = Model(path=model.path, args=dict(model.args), urdf=model.urdf)
    dm = _fit_cached(base, variables)
    text = _urdf_text(base, variables, [v.start for v in variables])
    return Model(path=model.path, args={**model.args, **{v.name: v.start for v in variables}}, urdf=text, design=dm)
