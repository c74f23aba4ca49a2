"""Solve a transcribed schedule with IPOPT (through CasADi, exact second derivatives).

The formulation (:mod:`ollie_mb.transcription`) and its resolution are separate:
:func:`solve` takes a schedule, builds the NLP (or takes one already built),
picks the initial point (the schedule's default guess, or a warm start from an
earlier :class:`~ollie_mb.trajectory.Trajectory`), runs IPOPT, and returns a
Trajectory whose ``info`` says how it went.  A failed solve is a result (status,
iterations, the largest violated constraint named in words), never an exception.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .guess import initial_guess
from .schedule import Schedule, resolve_knot
from .trajectory import Trajectory
from .transcription.formulation import HybridNLP, build_nlp

FEASIBILITY_TOL = 1e-6  # largest constraint violation accepted as "meets the schedule"


@dataclass
class Solver:
    """A compiled IPOPT solver for one NLP, reusable for several initial points."""

    nlp: HybridNLP
    solver: ca.Function
    build_time_s: float

    @classmethod
    def create(cls, schedule: Schedule, rule: str | None = None, nlp: HybridNLP | None = None) -> "Solver":
        t0 = time.perf_counter()
        nlp = nlp or build_nlp(schedule, rule=rule)
        ipopt = ipopt_options(schedule.spec.solver)
        problem = {"x": nlp.x, "f": nlp.f, "g": nlp.g}
        solver = ca.nlpsol("hybrid", "ipopt", problem, {"ipopt": ipopt, "print_time": False, "error_on_fail": False})
        return cls(nlp, solver, time.perf_counter() - t0)

    def run(self, x0: np.ndarray | None = None, warm: Trajectory | None = None) -> Trajectory:
        nlp = self.nlp
        t0 = time.perf_counter()
        if x0 is None:
            x0 = warm_start_point(nlp, warm) if warm is not None else initial_guess(nlp)
        res = self.solver(x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        wall = time.perf_counter() - t0
        stats = self.solver.stats()
        x = np.asarray(res["x"]).ravel()
        g = np.asarray(res["g"]).ravel()
        viol_g = np.maximum(nlp.lbg - g, g - nlp.ubg)
        viol_x = np.maximum(nlp.lbx - x, x - nlp.ubx)
        worst_g = int(np.argmax(viol_g)) if viol_g.size else -1
        worst_x = int(np.argmax(viol_x)) if viol_x.size else -1
        max_g = float(viol_g[worst_g]) if worst_g >= 0 else 0.0
        max_x = float(viol_x[worst_x]) if worst_x >= 0 else 0.0
        if max_g >= max_x:
            max_viol, worst = max(max_g, 0.0), (nlp.g_labels[worst_g] if worst_g >= 0 else "")
        else:
            max_viol, worst = max(max_x, 0.0), f"bound of {nlp.x_labels[worst_x]}"
        status = str(stats.get("return_status", "unknown"))
        ok = bool(stats.get("success", False)) and max_viol <= FEASIBILITY_TOL and bool(np.all(np.isfinite(x)))
        info = {
            "success": ok,
            "status": status,
            "iterations": int(stats.get("iter_count", -1)),
            "solve_time_s": wall,
            "build_time_s": self.build_time_s,
            "objective": float(res["f"]),
            "max_violation": max_viol,
            "worst_constraint": worst,
            "rule": nlp.rule,
            "warm_start": warm is not None,
        }
        return make_trajectory(nlp, x, info)


def ipopt_options(opts) -> dict:
    """IPOPT's options for the schedule's ``solver`` section (``opts``): ours, then ``solver.options``."""
    ipopt = {
        "max_iter": opts.max_iter,
        "tol": opts.tol,
        "constr_viol_tol": min(FEASIBILITY_TOL / 10, 1e-7),
        "linear_solver": opts.linear_solver,
        "print_level": opts.print_level,
        "max_wall_time": opts.max_wall_time,
        "sb": "yes",
        "hessian_approximation": "exact",
        "mu_strategy": "adaptive",
    }
    if opts.linear_solver == "mumps":
        # Measured on the default 500-knot schedule (experiments/benchmark.py): MUMPS's default
        # pivot tolerance (1e-6) delays pivots on these KKT systems until it
        # reallocates its workspace (up to 40x) at every factorization; 1e-8 keeps
        # the factorizations lean (5-20x faster here) without losing convergence.
        ipopt.update({"mumps_pivtol": 1e-8, "mumps_mem_percent": 20})
    ipopt.update(opts.options)
    return ipopt


def check_ipopt_options(opts, source: str = "solver") -> None:
    """Raise :class:`~ollie_mb.errors.InputError` when IPOPT here rejects the schedule's solver options.

    IPOPT checks option names, types and values, and loads its linear solver,
    only when a problem is solved; so this solves a one-variable problem with
    the same options (milliseconds) and reports what IPOPT said, naming the
    schedule field (``solver.linear_solver``, ``solver.options.NAME``, ...).
    """
    import contextlib
    import io
    import os
    import re
    import sys
    import tempfile

    from .errors import InputError

    ipopt = ipopt_options(opts)
    py_out = io.StringIO()
    ipopt["print_level"] = 0
    x = ca.SX.sym("x")
    problem = {"x": x, "f": (x - 1) ** 2}
    error = None
    status = ""
    with tempfile.TemporaryFile(mode="w+b") as log:  # IPOPT writes its complaints to the C-level stdout
        sys.stdout.flush()
        try:
            saved = os.dup(1)
        except OSError:  # no standard output at all: nothing to capture
            saved = None
        try:
            if saved is not None:
                os.dup2(log.fileno(), 1)
            try:
                with contextlib.redirect_stdout(io.StringIO()) as py_out:  # CasADi prints through Python's stdout
                    probe = ca.nlpsol("options_probe", "ipopt", problem,
                                      {"ipopt": ipopt, "print_time": False, "error_on_fail": False})
                    probe(x0=0.0)
                status = str(probe.stats().get("return_status", ""))
            except RuntimeError as exc:
                error = str(exc)
        finally:
            if saved is not None:
                os.dup2(saved, 1)
                os.close(saved)
        log.seek(0)
        said = log.read().decode("utf-8", "replace") + py_out.getvalue()
    if error is None and status != "Invalid_Option":
        return

    def field(name: str) -> str:
        if name in opts.options:
            return f"solver.options.{name}"
        return f"solver.{name}" if name in type(opts).model_fields else f"solver (IPOPT option {name})"

    text = error or ""
    m = re.search(r"No such IPOPT option: (\S+)", text)
    if m:
        name = m.group(1)
        raise InputError(f"{source}: {field(name)}: IPOPT has no option '{name}'; expected one of IPOPT's options "
                         f"(https://coin-or.github.io/Ipopt/OPTIONS.html)")
    m = re.search(r'Setting: "([^"]*)" is not a valid setting for Option: (\S+?)\. ', said)
    if m:
        value, name = m.groups()
        rest = [line.strip() for line in said[m.end():].splitlines() if line.strip()]
        rest = rest[: next((i for i, line in enumerate(rest[1:], 1) if line.startswith("Setting:")), len(rest))]
        if "Valid Settings:" in rest:
            i = rest.index("Valid Settings:")
            hint = "expected one of: " + ", ".join(line.split(" ")[0] for line in rest[i + 1:] if not line.startswith("Default"))
        else:
            ranges = [line for line in rest if "<=" in line or "<" in line]
            hint = f"expected {ranges[0]} (the default in parentheses)" if ranges else ""
        raise InputError(f"{source}: {field(name)}: IPOPT does not accept {value!r}" + (f"; {hint}" if hint else ""))
    if "type mismatch" in text:
        given = ", ".join(f"{k}={v!r}" for k, v in opts.options.items())
        raise InputError(f"{source}: solver.options: an option has the wrong type for IPOPT ({given}); expected a "
                         f"number for IPOPT's numeric options and a word for its string options")
    if status == "Invalid_Option":
        why = " ".join(said.split())[:300]
        raise InputError(f"{source}: solver.linear_solver: IPOPT cannot use '{ipopt.get('linear_solver')}' here"
                         + (f" ({why})" if why else "") + "; expected a linear solver this IPOPT has, e.g. mumps")
    raise InputError(f"{source}: solver: IPOPT rejects the options: {' '.join(text.split())[-300:]}")


def solve(schedule: Schedule, rule: str | None = None, warm: Trajectory | None = None) -> Trajectory:
    """Build and solve ``schedule``; warm-start from ``warm`` when given."""
    return Solver.create(schedule, rule=rule).run(warm=warm)


def make_trajectory(nlp: HybridNLP, x: np.ndarray, info: dict) -> Trajectory:
    """A :class:`Trajectory` from a solution vector, with efforts, impulses and the report figures."""
    sch = nlp.schedule
    spec, model = sch.spec, sch.model
    d = nlp.unpack(x)
    names = list(model.joint_names)
    phase_names = [spec.phases[i].name for i in d["phase"]]
    sym = nlp.sym
    controlled = [names[j] for j in nlp.controlled]
    efforts = {n: np.zeros(len(d["t"])) for n in controlled}
    for L in nlp.phases:
        for k in range(L.start, L.start + L.knots):
            qk, vk, ak = d["q"][k], d["v"][k], d["a"][k]
            tau = np.asarray(sym.M(qk)) @ ak + np.asarray(sym.b(qk, vk)).ravel()
            for c in L.contacts:
                tau -= np.asarray(sym.jacobian(nlp.points[c])(qk))[2, :] * d["forces"][c][k]
            for j, n in zip(nlp.controlled, controlled):
                efforts[n][k] = tau[j]
    transitions = []
    for tr, imp in zip(nlp.transitions, d["impulses"]):
        k = tr.knot
        item = {"phase": spec.phases[tr.phase].name, "knot": k, "t": float(d["t"][k])}
        if tr.touchdown is not None:
            item.update(touchdown=tr.touchdown.touchdown, law=tr.touchdown.law, restitution=tr.touchdown.restitution)
            kin = kinetic_energy(sym, d["q"][k], d["v"][k - 1]), kinetic_energy(sym, d["q"][k], d["v"][k])
            item.update(kinetic_energy_before=kin[0], kinetic_energy_after=kin[1], energy_lost=kin[0] - kin[1])
            if imp is not None:
                item["impulses"] = {p: float(val) for p, val in zip([tr.touchdown.touchdown] + tr.stay, imp)}
        if tr.liftoffs:
            item["liftoff"] = tr.liftoffs
        transitions.append(item)
    report = {}
    for name, r in spec.report.items():
        if r.phase_start is not None:
            report[name] = float(d["t"][[i for i, p in enumerate(phase_names) if p == r.phase_start][0]])
        else:
            k = resolve_knot(spec, r.at)
            if r.joint is not None:
                arr = d["v"] if r.derivative else d["q"]
                report[name] = float(arr[k][names.index(r.joint)])
            else:
                ax = "xyz".index(r.axis)
                report[name] = float(np.asarray(sym.position(r.frame)(d["q"][k])).ravel()[ax])
    params = sch.all_parameters()
    info = dict(info)
    # MODEL.md's ollie keys, where the schedule defines them (a generic model's solution.json has neither)
    ollie_keys = {}
    if "jump_height" in sch.parameters:
        ollie_keys["jump_height"] = params.get("jump_height")
    if "apex" in spec.report:
        ollie_keys["apex"] = report.get("apex")
    info.update(
        schedule_name=spec.name,
        parameters=params,
        **ollie_keys,
        impact_law=_impact_law(spec),
        model={"path": str(model.path), "sha256": model.sha256, "args": model.args},
        schedule={"path": str(sch.path), "sha256": sch.sha256},
        report=report,
        knots=len(d["t"]),
        duration_s=float(d["t"][-1] - d["t"][0]),
        phases=[{"name": L.name, "knots": L.knots, "start_time_s": float(d["t"][L.start]), "step_s": h,
                 "contacts": L.contacts} for L, h in zip(nlp.phases, d["h"])],
        transitions=transitions,
        peak_forces={p: float(np.max(f)) if len(f) else 0.0 for p, f in d["forces"].items()},
        peak_effort={n: float(np.max(np.abs(e))) for n, e in efforts.items()},
    )
    return Trajectory(joints=names, controlled=controlled, t=d["t"], phase=phase_names, q=d["q"], v=d["v"], a=d["a"],
                      forces=d["forces"], efforts=efforts, info=info, rule=nlp.rule)


def kinetic_energy(sym, q, v) -> float:
    """``v^T M(q) v / 2`` (J)."""
    v = np.asarray(v, float)
    return float(0.5 * v @ np.asarray(sym.M(q)) @ v)


def _impact_law(spec) -> str | None:
    from .schedule import Touchdown

    laws = [ev.law for ph in spec.phases for ev in ph.enter if isinstance(ev, Touchdown) and ev.restitution > 0]
    return laws[0] if laws else None


def warm_start_point(nlp: HybridNLP, warm: Trajectory) -> np.ndarray:
    """Resample ``warm`` onto ``nlp``'s knots, phase by phase (by fraction of the phase's duration)."""
    T = nlp.total_knots
    nv = len(warm.joints)
    Q, V, A = np.zeros((T, nv)), np.zeros((T, nv)), np.zeros((T, nv))
    forces = {p: np.zeros(T) for p in nlp.contact_points}
    h = []
    for L in nlp.phases:
        if L.name not in warm.phase:
            return initial_guess(nlp)
        sl = warm.phase_slice(L.name)
        tw = warm.t[sl]
        dur = tw[-1] - tw[0]
        s_old = (tw - tw[0]) / dur if dur > 0 else np.linspace(0, 1, len(tw))
        s_new = np.linspace(0, 1, L.knots)
        for j in range(nv):
            Q[L.start : L.start + L.knots, j] = np.interp(s_new, s_old, warm.q[sl, j])
            V[L.start : L.start + L.knots, j] = np.interp(s_new, s_old, warm.v[sl, j])
            A[L.start : L.start + L.knots, j] = np.interp(s_new, s_old, warm.a[sl, j])
        for p in forces:
            if p in warm.forces:
                forces[p][L.start : L.start + L.knots] = np.interp(s_new, s_old, warm.forces[p][sl])
        h.append(dur / (L.knots - 1) if dur > 0 else nlp.lbx[L.h_idx])
    # free joints' accelerations are not in the CSV: recover them by differencing the velocities
    for L, hv in zip(nlp.phases, h):
        sl = slice(L.start, L.start + L.knots)
        if hv > 0:
            acc = np.gradient(V[sl], hv, axis=0)
            A[sl][:, nlp.free] = acc[:, nlp.free]
    return nlp.pack(Q, V, A, forces, h)
