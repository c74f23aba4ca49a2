"""The solution of an NLP as a :class:`~ollie_mb.trajectory.Trajectory`: the knots, the efforts recovered from
the dynamics, the transitions' impulses and energies, the report's figures, what the contacts and the design
came to (``info``: the fields of ``solution.json``, MODEL.md)."""

from __future__ import annotations

import numpy as np

from ..trajectory import Trajectory
from ..transcription.formulation import HybridNLP


def make_trajectory(nlp: HybridNLP, x: np.ndarray, info: dict) -> Trajectory:
    """A :class:`Trajectory` from a solution vector, with efforts, impulses and the report figures; it carries
    the problem solved (``Trajectory.problem``, not written to the files)."""
    from ..physics_report import phase_timing, report_peaks

    problem = nlp.problem
    model = problem.model
    d = nlp.unpack(x)
    names = list(model.joint_names)
    phase_names = [problem.phases[i].name for i in d["phase"]]
    sym = nlp.numeric_sym(x)  # bound to the solution's design, if any
    controlled = [names[j] for j in nlp.controlled]
    efforts = _efforts(nlp, sym, d)
    transitions = [_transition(nlp, sym, d, x, tr, imp) for tr, imp in zip(nlp.transitions, d["impulses"])]
    report = _report(nlp, sym, d, phase_names)
    params = {**problem.all_parameters(), **nlp.design_values(x)}  # a design argument: its optimal value (start: info["design"])
    info = dict(info)
    from ..schedule_report import figures_record, solution_keys

    spec = problem.origin.spec if problem.origin is not None else None  # figures are declared in a schedule file
    info.update(
        schedule_name=problem.name,
        parameters=params,
        **(solution_keys(spec, params, report) if spec is not None else {}),  # the figures the schedule declares top-level keys (MODEL.md's jump_height, apex)
        impact_law=problem.impact_law(),
        model={"path": str(model.path), "sha256": model.sha256, "args": {**model.args, **nlp.design_values(x)}},
        schedule={"path": problem.source[0], "sha256": problem.source[1]} if problem.source else None,
        report=report,
        figures=figures_record(spec, model) if spec is not None else {},
        knots=len(d["t"]),
        duration_s=float(d["t"][-1] - d["t"][0]),
        phases=[{"name": L.name, "knots": L.knots, "start_time_s": float(d["t"][L.start]), "step_s": h,
                 "contacts": L.contacts, **{k: v for k, v in tm.items() if k != "name"}}
                for L, h, tm in zip(nlp.phases, d["h"], phase_timing(nlp, d["h"]))],
        peaks=report_peaks(problem, model, sym, d["t"], phase_names, d["q"], d["v"]),
        transitions=transitions,
        peak_forces={p: float(np.max(f)) if len(f) else 0.0 for p, f in d["forces"].items()},
        **_surface_record(nlp, d),
        **({"bilateral": {p: {"min_force_N": float(np.min(d["forces"][p])) if len(d["forces"][p]) else 0.0}
                          for p, c in problem.contacts.items() if c.bilateral}}
           if any(c.bilateral for c in problem.contacts.values()) else {}),
        peak_effort={n: float(np.max(np.abs(e))) for n, e in efforts.items()},
    )
    if nlp.design_names:
        info["design"] = design_report(nlp, x)
    changed = getattr(problem.origin, "overrides", None)
    if changed:  # what the caller set (--set, a sweep's point) that differs from the schedule file's defaults
        info["overrides"] = {k: dict(v) for k, v in changed.items()}
    solved = problem if problem.rule == nlp.rule else problem.replace(rule=nlp.rule)  # the problem as solved (its rule)
    return Trajectory(joints=names, controlled=controlled, t=d["t"], phase=phase_names, q=d["q"], v=d["v"], a=d["a"],
                      forces=d["forces"], efforts=efforts, info=info, rule=nlp.rule, problem=solved,
                      tangential=d["tangential"])


def _efforts(nlp: HybridNLP, sym, d: dict) -> dict:
    """Each actuated joint's effort (N, N m) at every knot: ``M a + b - sum J^T f`` for a motion-controlled
    joint (the knots of a phase in one mapped call each), the control itself for a force-controlled one."""
    from ..symbolic import mapped

    names = list(nlp.problem.model.joint_names)
    controlled = [names[j] for j in nlp.controlled]
    efforts = {n: np.zeros(len(d["t"])) for n in controlled}
    for L in nlp.phases if controlled else ():
        sl = slice(L.start, L.start + L.knots)
        K, nv = L.knots, len(names)
        Q, V, A = d["q"][sl], d["v"][sl], d["a"][sl]
        M = np.asarray(mapped(sym.M, K)(Q.T)).reshape(nv, K, nv).transpose(1, 0, 2)
        tau = np.einsum("kij,kj->ki", M, A) + np.asarray(mapped(sym.b, K)(Q.T, V.T)).T
        for c in L.contacts:
            tau -= _contact_efforts(nlp, sym, d, sl, c, Q)
        for j, n in zip(nlp.controlled, controlled):
            efforts[n][sl] = tau[:, j]
    for i, j in enumerate(nlp.forced):  # a force-controlled joint's effort is its control
        efforts[names[j]] = np.asarray(d["applied"][:, i], float).copy()
    return efforts


def _contact_efforts(nlp: HybridNLP, sym, d: dict, sl: slice, c: str, Q) -> np.ndarray:
    """``J^T f`` of contact ``c`` at the knots ``sl`` (K x nv): its world force (normal and tangential) through
    the touching point's Jacobian (a rolling disc's ``J_lin - [rho]x J_ang``; relative to the body of a body's
    surface, knot by knot)."""
    from ..symbolic import mapped

    s, K, nv = nlp.surfaces[c], len(Q), Q.shape[1]
    if s.body:
        from ..transcription.surfaces import numeric_touching

        out = np.zeros((K, nv))
        for i in range(K):
            Jr, R = numeric_touching(s, sym, nlp.points[c], Q[i])
            fw = R @ s.normal * d["forces"][c][sl][i]
            if c in d["tangential"]:
                fw = fw + R @ s.tangents @ d["tangential"][c][sl][i]
            out[i] = Jr.T @ fw
        return out
    J6 = np.asarray(mapped(sym.jacobian(nlp.points[c]), K)(Q.T)).reshape(6, K, nv)
    Jl = J6[:3]
    if s.radius:
        from ..transcription.surfaces import skew

        Jl = Jl - np.einsum("ij,jkn->ikn", skew(s.offset), J6[3:])
    fw = s.normal[:, None] * np.asarray(d["forces"][c][sl])[None, :]  # 3 x K: the world force
    if c in d["tangential"]:
        fw = fw + s.tangents @ d["tangential"][c][sl].T
    return np.einsum("ikj,ik->kj", Jl, fw)


def _transition(nlp: HybridNLP, sym, d: dict, x, tr, imp) -> dict:
    """The record of one transition (``solution.json``'s ``transitions[]``): at an impact its law, kinetic
    energies, impulses (N s) and the actuators' and contacts' shares (:func:`~ollie_mb.physics_report.impact_record`)."""
    from ..physics_report import impact_record, kinetic_energy

    problem, k = nlp.problem, tr.knot
    item = {"phase": problem.phases[tr.phase].name, "knot": k, "t": float(d["t"][k])}
    if tr.touchdown is not None:
        item.update(touchdown=tr.touchdown.touchdown, law=tr.touchdown.law, restitution=tr.touchdown.restitution)
        if tr.touchdown.together:
            item["together"] = list(tr.touchdown.together)  # landing at the same instant
        kin = kinetic_energy(sym, d["q"][k], d["v"][k - 1]), kinetic_energy(sym, d["q"][k], d["v"][k])
        item.update(kinetic_energy_before=kin[0], kinetic_energy_after=kin[1], energy_lost=kin[0] - kin[1])
        if imp is not None:
            item["impulses"] = {p: float(val) for p, val in zip([tr.touchdown.touchdown] + tr.stay, imp)}
        touch = _body_touching(nlp, sym, d["q"][k], [tr.touchdown.touchdown] + tr.stay)
        rec = impact_record(sym, problem.model, d["q"][k], d["v"][k - 1], d["v"][k], nlp.points, tr.touchdown.touchdown,
                            tr.stay, imp, tr.actuators, problem,
                            normals={p: s.normal for p, s in nlp.surfaces.items()},
                            offsets={p: s.offset for p, s in nlp.surfaces.items() if s.radius},
                            touching={p: (J, R @ nlp.surfaces[p].normal) for p, (J, R) in touch.items()},
                            tangential=_impact_tangential(nlp, tr, x, imp, {p: R for p, (_, R) in touch.items()}))
        item.update(actuators=rec["actuators"], contacts=rec["contacts"], unexplained_work_J=rec["unexplained_work_J"])
    if tr.liftoffs:
        item["liftoff"] = tr.liftoffs
    return item


def _report(nlp: HybridNLP, sym, d: dict, phase_names: list) -> dict:
    """Each report item: a phase's start time (s), or its quantity at its knot (as the knot constraints read it)."""
    from ..transcription.constraints import quantity

    problem, report = nlp.problem, {}
    for name, item in problem.report.items():
        if item.phase_start is not None:
            report[name] = float(d["t"][[i for i, p in enumerate(phase_names) if p == item.phase_start][0]])
        else:
            k = problem.knot(item.at)
            report[name] = float(quantity(sym, problem.model, item.quantity, d["q"][k], d["v"][k]))
    return report


def _body_touching(nlp: HybridNLP, sym, q, pts) -> dict:
    """``{point: (J_rel, R)}`` of the points among ``pts`` whose surface is fixed to a body: the relative
    Jacobian and the rotation of the surface's body at ``q``."""
    from ..transcription.surfaces import numeric_touching

    return {p: numeric_touching(nlp.surfaces[p], sym, nlp.points[p], q) for p in pts if nlp.surfaces[p].body}


def _impact_tangential(nlp: HybridNLP, tr, x, imp, rotations: dict) -> dict:
    """The world tangential impulse (N s) friction gives each point at the impact ``tr``: a point sticking after
    its impulse variables along the surface's tangents, a sliding one ``-mu P_n d`` (``rotations``: point ->
    the rotation of its surface's body, for a surface fixed to one)."""
    from ..transcription.impacts import IMPULSE_TIME

    if imp is None:
        return {}
    from ..problem import impact_friction_of

    out = {}
    phase = nlp.problem.phases[tr.phase]
    for i, p in enumerate([tr.touchdown.touchdown] + list(tr.stay)):
        s, fr = nlp.surfaces[p], impact_friction_of(phase, tr.touchdown, p)
        R = rotations.get(p, np.eye(3))
        if fr.law == "stick" and p in tr.tangential_idx:
            out[p] = R @ s.tangents @ (np.asarray(x)[tr.tangential_idx[p]] * nlp.force_scale * IMPULSE_TIME)
        elif fr.law == "slide":
            out[p] = -s.mu * float(imp[i]) * (R @ s.slide_direction(fr.direction))
    return out


def _surface_record(nlp: HybridNLP, d: dict) -> dict:
    """``surfaces`` (each contact whose surface is tilted or that has friction: ``normal``, ``height`` m,
    ``tangents`` (the columns of friction.csv), ``mu``) and ``friction`` (each contact with friction: the
    largest share of the cone its force uses, ``max |f_t| / (mu f_n)``, 1 on the cone's edge, and where):
    what the result says about its contacts beside the flat frictionless ground."""
    out = {}
    keep = [p for p in nlp.points if not nlp.surfaces[p].vertical or p in d["tangential"]]
    if keep:
        out["surfaces"] = {p: {"frame": nlp.points[p], "normal": nlp.surfaces[p].normal.tolist(),
                               "height": nlp.surfaces[p].height,
                               "tangents": nlp.surfaces[p].tangents.T.tolist(), "mu": nlp.surfaces[p].mu,
                               "radius": nlp.surfaces[p].radius,
                               **({"surface_frame": nlp.surfaces[p].body} if nlp.surfaces[p].body else {})}
                           for p in keep}
    if d["tangential"]:
        rec = {}
        for p, ft in d["tangential"].items():
            fn = np.asarray(d["forces"][p])
            mu = nlp.surfaces[p].mu
            # (a force below the solver's tolerance, 1e-6 of the weight, has no meaningful share of its cone)
            use = (np.where(fn > 1e-6 * nlp.force_scale, np.linalg.norm(ft, axis=1) / np.maximum(mu * fn, 1e-300), 0.0)
                   if mu else 0 * fn)
            k = int(np.argmax(use)) if len(use) else 0
            rec[p] = {"max_cone_use": float(use[k]) if len(use) else 0.0, "knot": k, "t": float(d["t"][k])}
        out["friction"] = rec
    return out


def design_report(nlp: HybridNLP, x: np.ndarray) -> dict:
    """The optimal design: ``values`` (name -> value), ``start``, ``bounds`` and the variables
    ``at_bound`` (within 1e-6 of the bound's width), in the arguments' units."""
    dm = nlp.sym.design
    values = nlp.design_values(x)
    at_bound = {}
    for n, lo, hi in zip(dm.names, dm.lower, dm.upper):
        tol = 1e-6 * max(hi - lo, 1e-12)
        if values[n] <= lo + tol:
            at_bound[n] = "lower"
        elif values[n] >= hi - tol:
            at_bound[n] = "upper"
    return {
        "values": values,
        "start": dict(zip(dm.names, map(float, dm.start))),
        "bounds": {n: [float(lo), float(hi)] for n, lo, hi in zip(dm.names, dm.lower, dm.upper)},
        "at_bound": at_bound,
        "fit_max_relative_error": float(dm.max_error),
    }
