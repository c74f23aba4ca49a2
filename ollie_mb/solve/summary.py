"""A solve's outcome in words: the summary lines ``ollie-mb solve`` prints, why a solve failed, the
verification's rejection, and the schedule at a co-design's optimal design."""

from __future__ import annotations

import math

import numpy as np

from ..schedule_report import figures_of, requested_values


def _coarse_text(info: dict) -> str:
    """``after N on a coarse grid of K knots`` for a coarse-to-fine start, else ''."""
    start = info.get("start")
    if isinstance(start, dict) and start.get("coarse"):
        c = start["coarse"]
        f = start.get("coarse_first")
        first = ""
        if f:
            verdict = f"given up: {f['given_up']}" if f.get("given_up") else f["status"]
            first = f"; before it {f['iterations']} on the first grid, {f['knots']} knots, {verdict}"
        if start.get("fine") == "not tried":
            return f"   (on the coarse grid of {c['knots']} knots, {c['status']}{first}; the full grid not tried)"
        origin = f"; it started from {c['start']}" if f and c.get("start") else ""  # a retry grid's start
        grid = "retry grid" if f else "first grid"
        text = (f" on the fine grid ({info.get('knots')} knots), after {c['iterations']} on the {grid} "
                f"({c['knots']} knots, {c['status']}{origin}{first})")
        return text + ("; then cold" if start.get("then") == "cold" else "")
    return ""


def time_text(info: dict, timing: dict | None = None) -> str:
    """Where the time went, each part once: building the NLP, IPOPT, the rest of the solve (guess, resampling,
    the result's figures), and, given ``timing`` (s: ``load``, ``verify``, ``files``, ``total`` of a command),
    the command's start-up (imports) and loading of the schedule and model, verifying, writing the files and
    the command's total, which the parts add up to (``other``: what none of them holds)."""
    build, ipopt = info.get("build_time_s", 0.0), info.get("ipopt_time_s", 0.0)
    rest = max(info.get("solve_time_s", 0.0) - ipopt, 0.0)
    parts = [("build", build), ("IPOPT", ipopt), ("guess and result", rest)]
    if not timing:
        return f"time        IPOPT {ipopt:.3f} s; build {build:.3f} s, guess and result {rest:.3f} s"
    parts = [("start-up and load", timing["load"])] + parts + [("verify", timing.get("verify", 0.0)), ("files", timing["files"])]
    other = timing["total"] - sum(v for _, v in parts)
    parts.append(("other", max(other, 0.0)))
    return f"time        {timing['total']:.2f} s = " + " + ".join(f"{k} {v:.2f}" for k, v in parts if v >= 0.005)


def summary(traj, timing: dict | None = None) -> str:
    """The result in words, as ``ollie-mb solve`` prints it: status, iterations, times, objective, what was set,
    the schedule's figures, phase durations against their bounds, the actuators at the impacts, the
    verification's verdict; a failed solve says so on every figure it gives."""
    return "\n".join(summary_lines(traj, timing))


def summary_lines(traj, timing: dict | None = None) -> list[str]:
    """The summary ``ollie-mb solve`` prints; ``timing``: the command's own times (see :func:`time_text`)."""
    i = traj.info
    lines = [
        f"status      {i['status']}  ("
        + ("solved" if i["success"] else "solved, but REJECTED by the verification" if i.get("failure") else "NOT solved")
        + ")",
        f"iterations  {i['iterations']}" + _coarse_text(i),
        time_text(i, timing),
        f"objective   {i['objective']:.6g}",
        f"violation   {i['max_violation']:.2e}" + ("" if i["success"] else f"   worst: {i.get('worst_constraint', '')}"),
    ]
    if i.get("overrides"):  # what was solved, where it is not the schedule file's own
        lines.append("set         " + ", ".join(f"{k} = {v['value']:g}" if isinstance(v["value"], (int, float))
                                                   else f"{k} = {v['value']}" for k, v in i["overrides"].items())
                     + "  (the file's: " + ", ".join(f"{k} {v['default']}" for k, v in i["overrides"].items()) + ")")
    head = len(lines)
    for _, f, v in requested_values(i):  # the parameters the schedule declares requested values (figures:)
        lines.append(f"{f['label']:<11} {v:.4f} {f['unit']} requested".replace("  requested", " requested"))
    figures = figures_of(i)
    items = [(k, v, (figures.get(k) or {}).get("unit") or ((i.get("peaks") or {}).get(k) or {}).get("unit", ""))
             for k, v in (i.get("report") or {}).items()]
    times = sorted((it for it in items if it[2] == "s"), key=lambda it: it[1])  # times in the order they happen
    items = [times.pop(0) if it[2] == "s" else it for it in items]
    for k, v, unit in items:
        lines.append(f"{k:<11} {v:.4f} {unit}".rstrip())
    lines.append(f"duration    {i['duration_s']:.4f} s over {i['knots']} knots ({i['rule']})")
    for n, v in ((i.get("design") or {}).get("values") or {}).items():
        d = i["design"]
        lo, hi = d["bounds"][n]
        side = d.get("at_bound", {}).get(n)
        lines.append(f"design      {n} = {v:.6g}  (bounds [{lo:g}, {hi:g}], start {d['start'][n]:g}"
                     + (f"; at the {side} bound)" if side else ")"))
    lines += physics_summary_lines(i)
    if not i["success"] and not i.get("failure"):  # not solved: what follows is an iterate, not a motion
        lines[head:] = ([f"last iterate, NOT a solution (it violates the constraints by up to {i['max_violation']:.3g}):"]
                        + ["  " + x for x in lines[head:]])
    if "verify" in i:
        lines.append(f"verify      {i['verify']['verdict']}")
    return lines


def optimal_design_schedule(sch, traj):
    """``sch`` with its model at the solution's design (a fixed model), or ``sch`` itself without a design."""
    values = (traj.info.get("design") or {}).get("values")
    if not values:
        return sch
    from ..design import model_at

    model = model_at(sch.model, values)
    return sch.replace(model_args=model.args, model=model)


def physics_summary_lines(i: dict) -> list[str]:
    """The idealisations of a result: true peaks, durations on a bound, actuator impulses and work at impacts."""
    lines = []
    for k, p in (i.get("peaks") or {}).items():
        req = f"requested {p['requested']:.4f} {p['unit']}, " if p.get("requested") is not None else ""
        lines.append(f"peak        {k}: {req}{p['value_at_knot']:.4f} {p['unit']} at knot {p['knot']} (t = {p['t_knot_s']:.3f} s); "
                     f"true peak {p['peak']:.4f} {p['unit']} at t = {p['t_peak_s']:.3f} s ({p['phase_peak']})")
    for ph in i.get("phases") or []:
        if "duration_s" not in ph:
            continue
        lo, hi = ph["bounds_s"]
        on = f"  ON ITS {ph['at_bound'].upper()} BOUND" if ph.get("at_bound") else ""
        if ph.get("bound_source") == "default":
            on += " (the default step bound, which the schedule does not declare: give the phase a step bound or more knots)"
        lines.append(f"phase       {ph['name']:<14} {ph['duration_s']:.4f} s in [{lo:.4g}, {hi:.4g}] s{on}")
    for p, b in (i.get("bilateral") or {}).items():
        lines.append(f"contact     {p}: BILATERAL (an idealisation: the surface may pull it); least normal force "
                     f"{b['min_force_N']:.4g} N" + ("  (it pulls)" if b["min_force_N"] < 0 else ""))
    for p, f in (i.get("friction") or {}).items():
        mu = ((i.get("surfaces") or {}).get(p) or {}).get("mu")
        lines.append(f"friction    {p}: mu {mu:g}, its force uses at most {100 * f['max_cone_use']:.1f} % of the cone "
                     f"(at t = {f['t']:.3f} s)" + ("  ON THE CONE'S EDGE" if f["max_cone_use"] >= 1 - 1e-3 else ""))
    for tr in i.get("transitions") or []:
        landing = ", ".join([tr.get("touchdown") or ""] + list(tr.get("together") or []))
        for p, c in (tr.get("contacts") or {}).items():
            if c.get("tangential_impulse_Ns") is not None:
                mu = ((i.get("surfaces") or {}).get(p) or {}).get("mu") or 0.0
                t_imp = float(np.linalg.norm(c["tangential_impulse_Ns"]))
                edge = mu and t_imp >= mu * c["impulse_Ns"] * (1 - 1e-3)
                lines.append(f"impact      {landing} -> {tr['phase']} (t = {tr['t']:.3f} s): {p} normal impulse "
                             f"{c['impulse_Ns']:.4g} N s, tangential {t_imp:.4g} N s"
                             + (" (on the cone's edge)" if edge else ""))
        for n, a in (tr.get("actuators") or {}).items():
            law = a["law"] + (f" (bound {a['duration_s']:g} s x effort limit)" if a.get("duration_s") and a["law"] == "hold" else "")
            law += "" if a.get("declared", True) else " (default)"
            lines.append(f"impact      {landing} -> {tr['phase']} (t = {tr['t']:.3f} s): {n} {law}: impulse "
                         f"{a['impulse']:+.4g} {a['impulse_unit']}, work {a['work_J']:+.4g} J")
    return lines


def mark_rejected(info: dict, verdict: str) -> None:
    """A solve the verification rejects: ``success`` false, the solver's own verdict kept, the reason given."""
    info["solver_success"] = bool(info.get("success"))
    info["success"] = False
    info["failure"] = f"verification failed: {verdict}"


_STATUS_WORDS = {  # what IPOPT did, after "IPOPT"
    "Infeasible_Problem_Detected": "found no motion that meets every constraint near where it ended (the problem "
                                   "is locally infeasible)",
    "Restoration_Failed": "could not restore feasibility (the problem is likely infeasible)",
    "Maximum_Iterations_Exceeded": "did not converge within {max_iter} iterations",
    "Maximum_WallTime_Exceeded": "did not converge within its time limit ({max_wall_time:g} s)",
    "Maximum_CpuTime_Exceeded": "did not converge within the CPU-time limit",
    "Search_Direction_Becomes_Too_Small": "did not converge: its steps became too small",
    "Not_Enough_Degrees_Of_Freedom": "found more equality constraints than unknowns (contradictory or redundant "
                                     "conditions?)",
    "Diverging_Iterates": "did not converge: the iterates diverged",
    "Invalid_Number_Detected": "met a NaN or an infinite value in the model's functions",
    "Error_In_Step_Computation": "could not compute a step",
    "User_Requested_Stop": "was stopped on request",
    "NonIpopt_Exception_Thrown": "was stopped by an exception during the solve",
}


def failure_text(info: dict, opts=None) -> str:
    """Why a solve is not a success, in words, with the largest violated constraint."""
    status = str(info.get("status", "unknown"))
    fields = {"max_iter": getattr(opts, "max_iter", "?"), "max_wall_time": getattr(opts, "max_wall_time", float("nan"))}
    if info.get("failure"):
        return f"{info['failure']}. The files are written, marked success: false."
    start = info.get("start") if isinstance(info.get("start"), dict) else {}
    coarse = start.get("coarse") or {}
    if status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        why = f"IPOPT stopped ({status}) at a point that does not meet the schedule"
    elif coarse and coarse.get("status") not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        cwhy = _status_words(coarse.get("status"), min(getattr(opts, "max_iter", 0) or 0,
                                                       getattr(opts, "coarse_max_iter", 0) or 0) or "?", opts)
        why = f"no solution found: on a coarse grid ({coarse.get('knots')} knots) IPOPT {cwhy}; "
        if start.get("fine") == "not tried":
            why += f"the full grid ({info.get('requested_knots')} knots) was not tried: {start.get('fine_not_tried')}"
        else:
            why += (f"the full grid, started from there, ended after {info.get('iterations')} iterations "
                    f"({_status_words(status, info.get('iterations'), opts)})")
    else:
        why = "no solution found: IPOPT " + _status_words(status, fields["max_iter"], opts)
    viol = info.get("max_violation")
    worst = info.get("worst_constraint") or "?"
    if isinstance(viol, (int, float)) and math.isfinite(viol) and viol > 0:
        why += f"; the largest violation is {viol:.3g} (SI units), at: {worst}"
    else:
        why += f"; worst constraint: {worst}"
    return why + "." + _what_to_change(info, status, opts) + " The files are written, marked success: false."


def _status_words(status, max_iter, opts) -> str:
    """IPOPT's ending ``status`` as what it did, in words (``did not converge within 200 iterations``)."""
    words = _STATUS_WORDS.get(status, f"did not converge (IPOPT status {status})")
    return words.format(max_iter=max_iter, max_wall_time=getattr(opts, "max_wall_time", float("nan")))


def _what_to_change(info: dict, status: str, opts) -> str:
    """What a user can change, in the schedule's words: the declared limits the last iterate presses on, the
    request, and (last) the iteration limits."""
    pressing = [f"phase {p['name']}'s {'longest' if p['at_bound'] == 'max' else 'shortest'} duration "
                f"({p['bounds_s'][1 if p['at_bound'] == 'max' else 0]:.4g} s)"
                for p in info.get("phases") or [] if p.get("at_bound")]
    text = (" The last iterate presses on " + ", ".join(pressing) + ": wider limits there, or a request the model"
            " can reach, may solve." if pressing else
            " A request the model can reach (a smaller one, or wider limits in the schedule) may solve.")
    if "Iterations" in status or "Maximum_Iterations" in str((info.get("start") or {}).get("coarse", {}).get("status")
                                                             if isinstance(info.get("start"), dict) else ""):
        text += (" If it was still converging, more iterations may (the schedule's solver: max_iter, "
                 "coarse_max_iter, coarse_fail_iter).")
    return text
