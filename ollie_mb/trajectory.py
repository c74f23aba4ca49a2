"""The result of a solve: knots, phases, forces, metadata, and an interpolant.

A :class:`Trajectory` carries what it solved (the schedule's paths, hashes and
parameters), how (the integration rule, the solver's status), and the knot data;
:meth:`Trajectory.state` interpolates consistently with the rule.  It writes and
reads the folder format of ``MODEL.md``: ``trajectory.csv`` (one row per knot)
and ``solution.json`` (what was solved and how it went), each written to a
temporary file and renamed so that nothing half-written is left behind.

Units: SI (s, m, rad, m/s, rad/s, N).  Positions are the model's joint
coordinates; forces are the vertical ground forces at the contact points.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import stat
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError

CSV_NAME = "trajectory.csv"
JSON_NAME = "solution.json"


def _file_mode(path: Path) -> int:
    """The permissions ``path`` should get: an existing file's own, else a new file's (0o666 less the umask, 0o644 usually)."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        umask = os.umask(0o022)
        os.umask(umask)
        return 0o666 & ~umask


def atomic_write(path: Path, text: str | bytes) -> None:
    """Write ``text`` (or bytes) to ``path`` through a temporary file in the same folder, then rename.

    The file gets the permissions an ordinary write would give it (those of the
    file it replaces, or 0o666 less the umask), not ``mkstemp``'s private 0o600.
    A reader sees the old file or the new one, never a part; an interruption
    leaves no temporary file behind.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, _file_mode(path))
        binary = isinstance(text, bytes)
        with (os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", newline="", encoding="utf-8")) as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


class State(tuple):
    """A state ``(q, v)`` at time ``t`` (s): unpacks as the pair of arrays (joint coordinates in m or rad, their
    velocities per s, in the model's joint order ``joints``) and reads by name: ``state["theta"]`` the joint's
    coordinate, ``state["theta_dot"]`` its velocity (``KeyError`` naming the joints otherwise);
    ``state.as_dict()`` every name at once."""

    def __new__(cls, q, v, joints, t: float):
        self = super().__new__(cls, (np.asarray(q), np.asarray(v)))
        self.joints, self.t = list(joints), float(t)
        return self

    @property
    def q(self) -> np.ndarray:
        return self[0]

    @property
    def v(self) -> np.ndarray:
        return self[1]

    def __getitem__(self, key):
        if not isinstance(key, str):
            return super().__getitem__(key)
        name, dot = (key[:-4], True) if key.endswith("_dot") and key[:-4] in self.joints else (key, False)
        if name not in self.joints:
            raise KeyError(f"{key!r}: the joints are {', '.join(self.joints)} (and NAME_dot for a velocity)")
        return float((self[1] if dot else self[0])[self.joints.index(name)])

    def as_dict(self) -> dict[str, float]:
        out = {n: float(x) for n, x in zip(self.joints, self[0])}
        out.update({f"{n}_dot": float(x) for n, x in zip(self.joints, self[1])})
        return out


@dataclass
class Trajectory:
    """Knot data of a hybrid trajectory and what produced it.

    Arrays (T knots): ``t`` (s), ``phase`` (phase name per knot), ``q``, ``v``,
    ``a`` (T x n, joint order ``joints``), ``forces`` (point -> T, N; 0 where not
    in contact), ``efforts`` (controlled joint -> T, N m or N), ``tangential`` (a contact with friction ->
    T x m, N: its force along its surface's tangents, ``info["surfaces"]``; written to ``friction.csv``).
    ``controlled`` names the motion-controlled joints.  ``info`` is the content of
    ``solution.json``.  ``problem``: the :class:`~ollie_mb.problem.HybridProblem` the
    solver solved (attached by the solver; never written to the files nor pickled,
    so a trajectory read from a folder has None and :meth:`load_problem` rebuilds it from the schedule
    ``solution.json`` records).
    """

    joints: list[str]
    controlled: list[str]
    t: np.ndarray
    phase: list[str]
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    forces: dict[str, np.ndarray]
    efforts: dict[str, np.ndarray] = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    rule: str = "trapezoidal"
    problem: object = field(default=None, compare=False, repr=False)
    tangential: dict[str, np.ndarray] = field(default_factory=dict)  # point -> T x m tangential force (N), friction

    def load_schedule(self, path: str | Path | None = None):
        """The :class:`~ollie_mb.schedule.Schedule` that produced this trajectory: ``solution.json``'s
        ``schedule.path`` (or ``path``), its sha256 checked against the recorded one, loaded with the recorded
        values of the schedule's parameters and the model's arguments.  Raises
        :class:`~ollie_mb.errors.InputError` naming the file when it is missing, has changed since the solve, or
        the model file has."""
        from .schedule.recorded import recorded_schedule

        return recorded_schedule(self, path)

    def load_problem(self, path: str | Path | None = None):
        """The :class:`~ollie_mb.problem.HybridProblem` this trajectory solves: :attr:`problem` (attached by the
        solver) when there is one and no ``path`` is given, its model at the solution's design
        (``info["design"]["values"]``) when it has design variables; otherwise :meth:`load_schedule`'s, converted
        with ``to_problem()`` (its model already at the recorded design)."""
        if self.problem is None or path is not None:
            return self.load_schedule(path).to_problem()
        values = (self.info.get("design") or {}).get("values")
        if not values or getattr(self.problem.model, "design", None) is None:
            return self.problem
        from .design import model_at

        return self.problem.replace(model=model_at(self.problem.model, values))

    def __getstate__(self) -> dict:
        """Pickled (a sweep's worker returns its result) without ``problem``: it is this process's object (its
        model holds compiled functions), as it is not written to the files either."""
        state = dict(self.__dict__)
        state["problem"] = None
        return state

    # --- derived -------------------------------------------------------------
    @property
    def success(self) -> bool:
        return bool(self.info.get("success", False))

    @property
    def phase_names(self) -> list[str]:
        return list(dict.fromkeys(self.phase))

    def phase_slice(self, name: str) -> slice:
        idx = [i for i, p in enumerate(self.phase) if p == name]
        return slice(idx[0], idx[-1] + 1)

    def phase_start_time(self, name: str) -> float:
        return float(self.t[self.phase_slice(name).start])

    def joint(self, name: str) -> np.ndarray:
        return self.q[:, self.joints.index(name)]

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def state(self, time: float) -> "State":
        """The state at ``time`` (s): a :class:`State`, which unpacks as ``(q, v)`` and reads by name
        (``["theta"]`` a joint's coordinate, ``["theta_dot"]`` its velocity); interpolated within the phase
        consistently with the rule.

        Trapezoidal: velocities linear, positions their integral (cubic Hermite with
        the knot velocities); Hermite-Simpson: positions the cubic Hermite of the knots'
        ``q, v``, velocities its derivative (quadratic; at the midpoint it is the rule's
        ``v_m``); Euler: piecewise linear (:meth:`ollie_mb.transcription.rules.Rule.interpolate`).
        At an impact the state after it is returned.
        """
        time = float(np.clip(time, self.t[0], self.t[-1]))
        k = int(np.searchsorted(self.t, time, side="right") - 1)
        k = min(max(k, 0), len(self.t) - 2)
        while k + 1 < len(self.t) - 1 and self.t[k + 1] <= time and self.t[k + 1] == self.t[k + 2]:
            k += 1
        if self.t[k + 1] == self.t[k]:
            return State(self.q[k + 1].copy(), self.v[k + 1].copy(), self.joints, time)
        h = self.t[k + 1] - self.t[k]
        s = (time - self.t[k]) / h
        from .transcription.rules import RULES  # each rule carries its interpolant

        rule = RULES.get(self.rule, RULES["euler"])
        q, v = rule.interpolate(s, h, self.q[k], self.v[k], self.q[k + 1], self.v[k + 1])
        return State(q, v, self.joints, time)

    # --- files ------------------------------------------------------------------
    def csv_columns(self) -> list[str]:
        cols = ["t", "phase"] + list(self.joints) + [f"{j}_dot" for j in self.joints]
        cols += [f"{j}_ddot" for j in self.controlled] + [f"R_{p}" for p in self.forces]
        return cols

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.csv_columns())
        ci = [self.joints.index(j) for j in self.controlled]
        for k in range(len(self.t)):
            row = [repr(float(self.t[k])), self.phase[k]]
            row += [repr(float(x)) for x in self.q[k]] + [repr(float(x)) for x in self.v[k]]
            row += [repr(float(self.a[k, j])) for j in ci] + [repr(float(self.forces[p][k])) for p in self.forces]
            w.writerow(row)
        return buf.getvalue()

    def write(self, folder: str | Path) -> Path:
        """Write ``trajectory.csv``, ``effort.csv`` and ``solution.json`` into ``folder`` (created)."""
        folder = Path(folder)
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{folder}: cannot create the output folder: {exc.strerror or exc}") from None
        if not os.access(folder, os.W_OK):
            raise InputError(f"{folder}: the output folder is not writable")
        try:
            self._write_files(folder)
        except OSError as exc:
            where = exc.filename or folder
            raise InputError(f"{where}: cannot write the trajectory: {exc.strerror or exc}") from None
        return folder

    def _write_files(self, folder: Path) -> None:
        # solution.json last: its presence marks a complete folder.  An earlier
        # run's solution.json goes first, so that an interruption between the
        # files below never leaves it describing this run's new CSV.
        (folder / JSON_NAME).unlink(missing_ok=True)
        atomic_write(folder / CSV_NAME, self.to_csv())
        if self.efforts:
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            w.writerow(["t", "phase"] + [f"tau_{j}" for j in self.efforts])
            for k in range(len(self.t)):
                w.writerow([repr(float(self.t[k])), self.phase[k]] + [repr(float(self.efforts[j][k])) for j in self.efforts])
            atomic_write(folder / "effort.csv", buf.getvalue())
        else:
            (folder / "effort.csv").unlink(missing_ok=True)  # an earlier run's, not this one's
        if self.tangential:
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            cols = [(p, i) for p, arr in self.tangential.items() for i in range(np.shape(arr)[1])]
            w.writerow(["t", "phase"] + [_tangential_column(p, i, np.shape(self.tangential[p])[1]) for p, i in cols])
            for k in range(len(self.t)):
                w.writerow([repr(float(self.t[k])), self.phase[k]] + [repr(float(self.tangential[p][k, i])) for p, i in cols])
            atomic_write(folder / FRICTION_NAME, buf.getvalue())
        else:
            (folder / FRICTION_NAME).unlink(missing_ok=True)
        atomic_write(folder / JSON_NAME, json.dumps(jsonable(self.info), indent=2) + "\n")

    @classmethod
    def read(cls, folder: str | Path) -> "Trajectory":
        """Read a folder written by :meth:`write` (or by another program in MODEL.md's format).

        Raises :class:`~ollie_mb.errors.InputError` naming the file for anything
        malformed: a ``solution.json`` that is not a JSON object (or whose
        ``model``, ``schedule``, ``parameters`` are not objects), a truncated, empty
        or ragged ``trajectory.csv`` or ``effort.csv``.
        """
        if not isinstance(folder, (str, os.PathLike)):
            raise TypeError(f"Trajectory.read: expected a result folder's path (str or Path); found {type(folder).__name__}")
        folder = Path(folder)
        csv_path, json_path = folder / CSV_NAME, folder / JSON_NAME
        if not folder.is_dir():
            raise InputError(f"{folder}: no such folder (expected a trajectory folder holding {CSV_NAME} and {JSON_NAME})")
        info = _read_info(json_path)
        header, rows = _read_table(csv_path, "'t, phase, <joint>..., <joint>_dot..., <controlled>_ddot..., R_<point>...'")
        if len(rows) < 2 or len(header) < 3 or header[:2] != ["t", "phase"]:
            raise InputError(f"{csv_path}: expected a header 't, phase, ...' and at least two knots")
        joints = [c for c in header[2:] if not c.endswith(("_dot", "_ddot")) and not c.startswith("R_")]
        controlled = [c[: -len("_ddot")] for c in header if c.endswith("_ddot")]
        points = [c[2:] for c in header if c.startswith("R_")]
        expected = ["t", "phase"] + joints + [f"{j}_dot" for j in joints] + [f"{j}_ddot" for j in controlled] + [f"R_{p}" for p in points]
        if header != expected:
            raise InputError(f"{csv_path}: columns {header} are not in the order {expected}")
        if not joints or any(j not in joints for j in controlled):
            raise InputError(f"{csv_path}: expected joint columns before their _dot columns, and a <joint>_ddot only "
                             f"for a joint of the file; found {header}")
        knots = info.get("knots")
        if isinstance(knots, int) and not isinstance(knots, bool) and knots != len(rows):
            raise InputError(f"{csv_path}: {len(rows)} knots, but {JSON_NAME} records {knots} (a truncated file?); "
                             f"expected one row per knot")
        data = _numbers(csv_path, [[x for i, x in enumerate(r) if i != 1] for r in rows], skip_column=1)
        n = len(joints)
        t = data[:, 0]
        if np.any(np.diff(t) < 0):
            raise InputError(f"{csv_path}: the times (column t) decrease at row {int(np.argmax(np.diff(t) < 0)) + 3}; "
                             f"expected non-decreasing times")
        q = data[:, 1 : 1 + n]
        v = data[:, 1 + n : 1 + 2 * n]
        a = np.zeros_like(q)
        for i, j in enumerate(controlled):
            a[:, joints.index(j)] = data[:, 1 + 2 * n + i]
        forces = {p: data[:, 1 + 2 * n + len(controlled) + i] for i, p in enumerate(points)}
        efforts = {}
        eff = folder / "effort.csv"
        if eff.exists():
            eh, erows = _read_table(eff, "'t, phase, tau_<controlled>...'")
            if len(eh) < 2 or eh[:2] != ["t", "phase"] or not all(c.startswith("tau_") for c in eh[2:]):
                raise InputError(f"{eff}: expected a header 't, phase, tau_<joint>, ...'; found {eh}")
            if len(erows) != len(rows):
                raise InputError(f"{eff}: {len(erows)} rows of efforts for {len(rows)} knots in {CSV_NAME}; "
                                 f"expected one row per knot")
            edata = _numbers(eff, [[x for i, x in enumerate(r) if i != 1] for r in erows], skip_column=1)
            for i, c in enumerate(eh[2:]):
                efforts[c[4:]] = edata[:, 1 + i]
        tangential = _read_tangential(folder / FRICTION_NAME, len(rows))
        rule = info.get("rule", "trapezoidal")
        from .transcription.dynamics import RULES

        if rule not in RULES:
            raise InputError(f"{json_path}: rule: expected one of {', '.join(map(repr, RULES))}; found {rule!r}")
        return cls(joints=joints, controlled=controlled, t=t, phase=[r[1] for r in rows], q=q, v=v, a=a,
                   forces=forces, efforts=efforts, info=info, rule=rule, tangential=tangential)


FRICTION_NAME = "friction.csv"  # the tangential forces of contacts with friction (absent without friction)


def _tangential_column(point: str, i: int, m: int) -> str:
    """``Rt_<point>`` (one tangent) or ``Rt1_<point>``, ``Rt2_<point>``: the tangential force along tangent i."""
    return f"Rt_{point}" if m == 1 else f"Rt{i + 1}_{point}"


def _read_tangential(path: Path, knots: int) -> dict:
    """``friction.csv`` back as ``{point: T x m}`` (empty when the file is absent)."""
    if not path.exists():
        return {}
    header, rows = _read_table(path, "'t, phase, Rt_<point>... (or Rt1_<point>, Rt2_<point>...)'")
    if len(header) < 3 or header[:2] != ["t", "phase"] or not all(re.fullmatch(r"Rt\d?_.+", c) for c in header[2:]):
        raise InputError(f"{path}: expected a header 't, phase, Rt_<point>, ...'; found {header}")
    if len(rows) != knots:
        raise InputError(f"{path}: {len(rows)} rows for {knots} knots in {CSV_NAME}; expected one row per knot")
    data = _numbers(path, [[x for i, x in enumerate(r) if i != 1] for r in rows], skip_column=1)
    out: dict = {}
    for j, c in enumerate(header[2:]):
        point = c.split("_", 1)[1]
        out.setdefault(point, []).append(data[:, 1 + j])
    return {p: np.stack(cols, axis=1) for p, cols in out.items()}


def _read_text(path: Path, kind: str, missing: str) -> str:
    """The UTF-8 text of ``path``; an InputError naming it when it is missing (``missing`` says what was
    expected), binary, a folder or unreadable."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: missing ({missing})") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: expected {kind} text, found binary data") from None
    except IsADirectoryError:
        raise InputError(f"{path}: expected a file, found a folder") from None
    except OSError as exc:
        raise InputError(f"{path}: unreadable: {exc.strerror or exc}") from None


def _read_info(json_path: Path) -> dict:
    """``solution.json`` as a dict, its nested records checked for type."""
    text = _read_text(json_path, "JSON", "not a trajectory folder, or an incomplete one?")
    try:
        info = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise InputError(f"{json_path}: not valid JSON: {str(exc)[:200]}") from None
    if not isinstance(info, dict):
        raise InputError(f"{json_path}: expected a JSON object {{\"success\": ..., \"status\": ...}}, "
                         f"found a JSON {type(info).__name__.replace('dict', 'object').replace('NoneType', 'null')}")
    for key in ("model", "schedule", "parameters", "report"):
        if key in info and info[key] is not None and not isinstance(info[key], dict):
            raise InputError(f"{json_path}: {key}: expected a JSON object, found {json.dumps(info[key])[:60]}")
    for key in ("model", "schedule"):
        rec = info.get(key) or {}
        for sub in ("path", "sha256"):
            if rec.get(sub) is not None and not isinstance(rec[sub], str):
                raise InputError(f"{json_path}: {key}.{sub}: expected a string, found {json.dumps(rec[sub])[:60]}")
    if (info.get("model") or {}).get("args") is not None and not isinstance(info["model"]["args"], dict):
        raise InputError(f"{json_path}: model.args: expected a JSON object")
    return info


def _read_table(path: Path, layout: str) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a CSV file; every row as long as the header."""
    text = _read_text(path, "CSV", f"expected a CSV file {layout}")
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as exc:
        raise InputError(f"{path}: not a CSV file: {exc}") from None
    rows = [r for r in rows if r]  # blank lines
    if not rows:
        raise InputError(f"{path}: empty; expected a header {layout} and one row per knot")
    header = [c.strip() for c in rows[0]]
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise InputError(f"{path}: line {i} has {len(r)} values for {len(header)} columns (a truncated file?); "
                             f"expected one value per column")
    return header, rows[1:]


def _numbers(path: Path, rows: list[list[str]], skip_column: int) -> np.ndarray:
    """The rows as a float array; a clear error for a value that is not a finite number."""
    out = np.empty((len(rows), len(rows[0]) if rows else 0))
    for i, r in enumerate(rows):
        for j, x in enumerate(r):
            try:
                out[i, j] = float(x)
            except ValueError:
                raise InputError(f"{path}: line {i + 2}, column {j + 1 + (j >= skip_column)}: expected a number, "
                                 f"found {x[:40]!r}") from None
    if not np.all(np.isfinite(out)):
        i, j = np.argwhere(~np.isfinite(out))[0]
        raise InputError(f"{path}: line {i + 2}: contains NaN or infinite values; expected finite numbers")
    return out


def jsonable(x):
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating,)):
        x = float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, float) and not np.isfinite(x):
        return None
    if isinstance(x, Path):
        return str(x)
    return x
