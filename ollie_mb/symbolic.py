"""The project's symbolic model: CasADi functions of a Pinocchio model.

Everything else in ollie-mb reaches rigid-body dynamics through
:class:`SymbolicModel`.  The functions are traced by Pinocchio over
``casadi.SX`` by one of two backends:

``"bridge"`` (default)
    ``ollie_mb._pinocchio_casadi``, the small C++ extension built with this
    package (PyPI's ``pin`` wheel has no ``pinocchio.casadi``).  It returns the
    functions serialized; they are deserialized here.
``"pinocchio.casadi"``
    Pinocchio's own CasADi bindings, where they exist (conda-forge builds).
    Chosen with ``OLLIE_MB_BACKEND=pinocchio.casadi``, or automatically when the
    bridge is not installed.

The bridge is checked at import against the casadi and Pinocchio of this
process: casadi 3.7.x and 3.8.x share one SONAME, so a mismatch would not be
caught by the dynamic loader, and the C++ ABI would silently differ.
"""

from __future__ import annotations

import functools
import importlib.metadata
import os
from collections.abc import Sequence

import casadi
import pinocchio  # load libpinocchio from its wheel before the bridge

from .errors import ModelError, did_you_mean

__all__ = ["SymbolicModel", "BACKEND", "BACKENDS"]

BACKENDS = ("bridge", "pinocchio.casadi")
_ENV = "OLLIE_MB_BACKEND"


def _check_bridge_versions(bridge) -> None:
    """Raise ImportError when the bridge was built against other casadi/Pinocchio versions."""
    problems = []
    if casadi.__version__ != bridge.casadi_version:
        problems.append(f"casadi {casadi.__version__} is imported (python package at {os.path.dirname(casadi.__file__)})")
    runtime = bridge.casadi_runtime_version()
    if runtime != bridge.casadi_version:
        problems.append(f"the libcasadi loaded in this process reports {runtime}")
    if pinocchio.__version__ != bridge.pinocchio_version:
        problems.append(f"pinocchio {pinocchio.__version__} is imported")
    try:
        libpin = importlib.metadata.version("libpinocchio")
    except importlib.metadata.PackageNotFoundError:
        libpin = None
    if libpin is not None and libpin != bridge.pinocchio_version:
        problems.append(f"libpinocchio {libpin} is installed")
    if problems:
        raise ImportError(
            f"ollie_mb._pinocchio_casadi was built against casadi {bridge.casadi_version} and "
            f"Pinocchio {bridge.pinocchio_version}, but " + "; ".join(problems) + ". "
            f"Install casadi=={bridge.casadi_version} pin=={bridge.pinocchio_version} "
            f"libpinocchio=={bridge.pinocchio_version}, or rebuild ollie-mb against the installed "
            f"versions (pip install --force-reinstall --no-deps --no-binary ollie-mb ollie-mb), "
            f"or set {_ENV}=pinocchio.casadi where Pinocchio has CasADi bindings."
        )


def _required_pins() -> str:
    """The casadi/Pinocchio requirements of the installed ollie-mb, e.g. 'casadi==3.8.2, pin==4.1.0'."""
    try:
        reqs = importlib.metadata.requires("ollie-mb") or []
    except importlib.metadata.PackageNotFoundError:
        return "the casadi and Pinocchio it was built against"
    names = ("casadi", "pin", "libpinocchio")
    pins = [r.split(";")[0].replace(" ", "") for r in reqs if r.split("=")[0].split("<")[0].split(">")[0].strip() in names]
    return ", ".join(pins) or "the casadi and Pinocchio it was built against"


def _import_bridge():
    try:
        from . import _pinocchio_casadi as bridge
    except ModuleNotFoundError:
        raise
    except ImportError as exc:  # e.g. an undefined casadi symbol: another casadi than built against
        raise ImportError(
            f"ollie_mb._pinocchio_casadi (the compiled Pinocchio/CasADi bridge) does not load: {exc}. "
            f"This process has casadi {casadi.__version__} and pinocchio {pinocchio.__version__}; "
            f"ollie-mb needs {_required_pins()}. Install those versions or rebuild ollie-mb."
        ) from exc
    _check_bridge_versions(bridge)
    return bridge


def _import_cpin():
    import pinocchio.casadi as cpin

    return cpin


def _select_backend():
    """(name, module) of the backend to use; ImportError when none works."""
    wanted = os.environ.get(_ENV, "").strip()
    if wanted and wanted not in BACKENDS:
        raise ImportError(f"{_ENV}={wanted!r} is not a backend; choose one of {', '.join(BACKENDS)}")
    if wanted == "pinocchio.casadi":
        try:
            return wanted, _import_cpin()
        except ImportError as exc:
            raise ImportError(
                f"{_ENV}=pinocchio.casadi, but pinocchio.casadi does not import ({exc}); "
                f"PyPI's pin wheel has no CasADi bindings: unset {_ENV} to use the compiled bridge"
            ) from exc
    try:
        return "bridge", _import_bridge()
    except ModuleNotFoundError as exc:
        if wanted == "bridge" or exc.name != f"{__package__}._pinocchio_casadi":
            raise
        try:  # no compiled bridge (e.g. a source tree on sys.path): try Pinocchio's bindings
            return "pinocchio.casadi", _import_cpin()
        except ImportError:
            raise ImportError(
                "ollie_mb._pinocchio_casadi (the compiled Pinocchio/CasADi bridge) is not built and "
                "pinocchio.casadi is not available: install ollie-mb with pip (it compiles the bridge), "
                "e.g. `pip install -e .` in the source tree"
            ) from exc


BACKEND, _backend_module = _select_backend()


# --- tracing ---------------------------------------------------------------


def _numeric_model(urdf_xml: str, floating_base: bool):
    if floating_base:
        return pinocchio.buildModelFromXML(urdf_xml, pinocchio.JointModelFreeFlyer())
    return pinocchio.buildModelFromXML(urdf_xml)


def _trace_bridge(urdf_xml: str, floating_base: bool, frames: tuple[str, ...], design: str = "") -> dict:
    if design:
        try:
            serialized = _backend_module.build(urdf_xml, floating_base, list(frames), design=design)
        except TypeError as exc:  # a bridge built before design variables existed
            raise ImportError(f"the compiled bridge ollie_mb._pinocchio_casadi takes no design ({exc}); "
                              f"rebuild ollie-mb (pip install -e .) to use design variables") from None
    else:
        serialized = _backend_module.build(urdf_xml, floating_base, list(frames))
    out = {}
    for key, text in serialized.items():  # casadi's serialization is ASCII text
        out[key] = casadi.Function.deserialize(text)
    return out


def _fname(kind: str, frame: str) -> str:
    """A valid casadi Function name (see casadi::Function::check_name)."""
    out = []
    for c in f"{kind}_{frame}":
        d = c if (c.isascii() and c.isalnum()) else "_"
        if d == "_" and out and out[-1] == "_":
            continue
        out.append(d)
    return "".join(out)


def _trace_cpin(urdf_xml: str, floating_base: bool, frames: tuple[str, ...]) -> dict:
    cpin = _backend_module
    try:
        model = _numeric_model(urdf_xml, floating_base)
    except Exception as exc:
        raise ValueError(str(exc)) from None
    for f in frames:
        if not model.existFrame(f):
            raise KeyError(f"frame '{f}' is not in the model")
    cmodel = cpin.Model(model)
    SX = casadi.SX
    q, v, a = SX.sym("q", model.nq), SX.sym("v", model.nv), SX.sym("a", model.nv)
    opts = {"cse": True}
    out = {}

    cdata = cmodel.createData()
    M = SX(cpin.crba(cmodel, cdata, q))
    M = casadi.triu(M) + casadi.triu(M, False).T  # crba fills the upper triangle only
    out["M"] = casadi.Function("M", [q], [casadi.densify(M)], ["q"], ["M"], opts)
    cdata = cmodel.createData()
    b = SX(cpin.nonLinearEffects(cmodel, cdata, q, v))
    out["b"] = casadi.Function("b", [q, v], [casadi.densify(b)], ["q", "v"], ["b"], opts)
    cdata = cmodel.createData()
    tau = SX(cpin.rnea(cmodel, cdata, q, v, a))
    out["rnea"] = casadi.Function("rnea", [q, v, a], [casadi.densify(tau)], ["q", "v", "a"], ["tau"], opts)
    if not frames:
        return out

    lwa = pinocchio.ReferenceFrame.LOCAL_WORLD_ALIGNED
    dq = cmodel.createData()
    cpin.computeJointJacobians(cmodel, dq, q)
    cpin.updateFramePlacements(cmodel, dq)
    dqv = cmodel.createData()
    cpin.forwardKinematics(cmodel, dqv, q, v, SX.zeros(model.nv))
    cpin.updateFramePlacements(cmodel, dqv)
    for f in frames:
        fid = model.getFrameId(f)
        oMf = dq.oMf[fid]
        p = casadi.densify(SX(oMf.translation))
        R = casadi.densify(SX(oMf.rotation))
        J = casadi.densify(SX(cpin.getFrameJacobian(cmodel, dq, fid, lwa)))
        acc = casadi.densify(SX(cpin.getFrameClassicalAcceleration(cmodel, dqv, fid, lwa).vector))
        out["p:" + f] = casadi.Function(_fname("p", f), [q], [p], ["q"], ["p"], opts)
        out["R:" + f] = casadi.Function(_fname("R", f), [q], [R], ["q"], ["R"], opts)
        out["J:" + f] = casadi.Function(_fname("J", f), [q], [J], ["q"], ["J"], opts)
        out["a:" + f] = casadi.Function(_fname("a", f), [q, v], [acc], ["q", "v"], ["acc"], opts)
    return out


@functools.lru_cache(maxsize=64)
def _trace(urdf_xml: str, floating_base: bool, frames: tuple[str, ...], design: str = "") -> dict:
    """Traced functions, keyed as the bridge keys them; once per process per argument tuple.

    ``design``: a serialized design Function (see :mod:`ollie_mb.design`); then every
    function takes the design vector ``p`` as its last input.
    Raises KeyError (unknown frame) or ValueError (URDF does not parse).
    """
    if BACKEND == "bridge":
        return _trace_bridge(urdf_xml, floating_base, frames, design)
    if design:
        raise ModelError("design variables need the compiled bridge (OLLIE_MB_BACKEND=bridge); "
                         "the pinocchio.casadi backend does not support them")
    return _trace_cpin(urdf_xml, floating_base, frames)


class _Bound:
    """A traced function with its last input (the design vector ``p``) fixed: called like the
    function without ``p``.  ``p`` may be numeric or a CasADi symbol."""

    def __init__(self, fn: casadi.Function, p):
        self.fn, self.p = fn, p

    def __call__(self, *args):
        return self.fn(*args, self.p)

    def __repr__(self) -> str:
        return f"{self.fn.name()} with p bound"


def mapped(fn, n: int):
    """``fn`` (a traced function, or one with its design vector bound) evaluated on ``n`` columns in one call
    (CasADi's ``map``; an input given as one column is the same for all): per-knot numeric work without a
    Python call per knot."""
    if isinstance(fn, _Bound):  # map the function, keep its design vector (one column, broadcast)
        m = fn.fn.map(n)
        return lambda *args: m(*args, fn.p)
    return fn.map(n)


# --- the model ---------------------------------------------------------------


class SymbolicModel:
    """CasADi functions of a Pinocchio model. Units SI; frames: world is the URDF root, z up; Jacobians/drifts LOCAL_WORLD_ALIGNED, linear rows first.

    Parameters
    ----------
    urdf_xml : the URDF text
    frames : frames whose kinematics to trace now (others are traced on first request)
    floating_base : add a free-flyer root joint; then ``q = [x, y, z, qx, qy, qz, qw, joints...]``
        (unit quaternion) and ``v = [linear, angular (base frame), joints...]`` (nq = nv + 1)
    source : name of the model file, used in error messages

    Attributes
    ----------
    backend : ``"bridge"`` or ``"pinocchio.casadi"``
    nq, nv : sizes of the configuration and velocity vectors
    M : (q) -> nv x nv joint-space inertia matrix (symmetric)
    b : (q, v) -> nv nonlinear effects (Coriolis/centrifugal + gravity): ``M a + b = tau + J^T f``
    rnea : (q, v, a) -> nv inverse dynamics torques
    frames : the frames traced so far
    design : the :class:`ollie_mb.design.DesignMap` or None.  With a design every
        traced function takes the design vector ``p`` last; the attributes and
        methods above present them with ``p`` bound (to the design's start values,
        or to what :meth:`bind` was given), so callers use one interface either way.
    """

    def __init__(
        self,
        urdf_xml: str,
        frames: Sequence[str] = (),
        floating_base: bool = False,
        source: str = "<string>",
        design=None,
    ):
        if isinstance(frames, str):
            frames = (frames,)
        self._urdf = urdf_xml
        self._floating_base = bool(floating_base)
        self.source = str(source)
        self.backend = BACKEND
        self.design = design
        self._design_text = design.serialized if design is not None else ""
        self._p = None if design is None else casadi.DM(design.start)
        wanted = tuple(dict.fromkeys(str(f) for f in frames))  # unique, in order
        self._fns = dict(self._traced(wanted))
        self.nq: int = int(self._fns["M"].size1_in(0))
        self.nv: int = int(self._fns["M"].size1_out(0))
        self.frames: tuple[str, ...] = wanted
        self._bind_public()

    def _public(self, fn):
        return fn if self.design is None else _Bound(fn, self._p)

    def _bind_public(self) -> None:
        self.M = self._public(self._fns["M"])
        self.b = self._public(self._fns["b"])
        self.rnea = self._public(self._fns["rnea"])

    @property
    def design_size(self) -> int:
        """Number of design variables (0 without a design)."""
        return 0 if self.design is None else self.design.size

    def bind(self, p) -> "SymbolicModel":
        """This model with the design vector bound to ``p`` (numbers, or a CasADi column of design variables)."""
        if self.design is None:
            if p is not None and casadi.SX(p).numel() > 0:
                raise ModelError(f"{self.source}: the model has no design variables to bind")
            return self
        import copy

        out = copy.copy(self)  # shares the traced functions
        out._p = p
        out._bind_public()
        return out

    def _traced(self, frames: tuple[str, ...]) -> dict:
        try:
            return _trace(self._urdf, self._floating_base, frames, self._design_text)
        except KeyError:
            raise self._frame_error(frames) from None
        except ValueError as exc:
            raise ModelError(f"{self.source}: Pinocchio could not parse the URDF: {exc}") from None

    def _frame_error(self, frames: tuple[str, ...]) -> ModelError:
        try:
            names = [f.name for f in _numeric_model(self._urdf, self._floating_base).frames]
        except Exception:  # pragma: no cover - the bridge parsed it
            names = []
        missing = [f for f in frames if f not in names] or list(frames)
        name = missing[0]
        listed = ", ".join(n for n in names if n != "universe")
        return ModelError(f"{self.source}: no frame '{name}'{did_you_mean(name, names)}; frames: {listed}")

    def _frame_fn(self, kind: str, frame: str) -> casadi.Function:
        key = f"{kind}:{frame}"
        fn = self._fns.get(key)
        if fn is None:  # not traced at construction: trace it now (cached per process)
            traced = self._traced((frame,))
            self._fns.update({k: f for k, f in traced.items() if ":" in k})
            self.frames = self.frames + (frame,)
            fn = self._fns[key]
        return self._public(fn)

    def position(self, frame: str) -> casadi.Function:
        """(q) -> 3: world position (m) of ``frame``."""
        return self._frame_fn("p", frame)

    def rotation(self, frame: str) -> casadi.Function:
        """(q) -> 3x3: rotation matrix of ``frame`` in the world (columns: frame axes)."""
        return self._frame_fn("R", frame)

    def jacobian(self, frame: str) -> casadi.Function:
        """(q) -> 6 x nv: Jacobian of ``frame``, LOCAL_WORLD_ALIGNED, linear rows first."""
        return self._frame_fn("J", frame)

    def drift(self, frame: str) -> casadi.Function:
        """(q, v) -> 6: classical acceleration of ``frame`` at zero joint acceleration (``Jdot v``),
        LOCAL_WORLD_ALIGNED, linear first; the frame acceleration is ``J a + drift``."""
        return self._frame_fn("a", frame)

    def __repr__(self) -> str:
        return (
            f"SymbolicModel(source={self.source!r}, nq={self.nq}, nv={self.nv}, "
            f"floating_base={self._floating_base}, frames={self.frames!r}, backend={self.backend!r}"
            + (f", design={self.design.names!r})" if self.design is not None else ")")
        )
