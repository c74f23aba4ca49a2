"""Monte Carlo robustness of a tracked plan: seeded perturbed runs, their outcome, a figure and an overlay page.

A run *completes the trick* when the simulation reaches its end (the plan's end
plus the settling time), every stage of the plan was entered by its own event in
order, no contact changed otherwise (an unscheduled lift-off means the scheduled
mode would have needed a pulling force; an unscheduled touchdown, a point below
the ground), it ends on the last phase's contacts and at rest (every joint speed
below ``REST`` m/s or rad/s).  Reported per run: the outcome and its reason, the
apex (the largest value over the run of the schedule's ``report.apex`` joint, if
any), the worst deviation per coordinate (mm / mrad, stage-synchronized: each stage on the
controller's clock): ``worst_deviation`` from the plan (its knots and their interpolation,
:meth:`~ollie_mb.track.plan.Plan.plan_reference`), ``worst_tracking_error`` from the reference
tracked (the model's motion near the knots by default; the same with ``reference="knots"``),
``worst_deviation_knots`` at the plan's knot times against the written knots only; the event
times against the planned ones.  Deviation from the plan <= the reference's distance from it
(``Plan.reference_summary``) + the tracking error.
"""

from __future__ import annotations

import numpy as np

from .simulate import Perturbation, simulate

REST = 0.05  # m/s or rad/s
HOP = 1e-3  # m: an unscheduled lift-off (or a release by another point's impact) and landing of a point that never
# rises more than this is a graze, not a failure


def _hop(plan, run, ev) -> bool:
    """``ev`` (an unscheduled lift-off, or the touchdown that ends one) is part of a hop below ``HOP``."""
    evs = run.events
    i = evs.index(ev)
    p = ev["point"]
    if ev["kind"] == "touchdown":
        # the point left the ground by its own lift-off, or was released by another point's impact
        prev = [e for e in evs[:i] if e["point"] == p or p in (e.get("released") or [])]
        if not prev:
            return False
        if prev[-1]["point"] != p:  # released by an impact: a hop from that instant to this touchdown
            X, _, _, _ = run.sample(np.linspace(prev[-1]["t"], ev["t"], 50))
            from .lqr import plan_dynamics

            dyn = plan_dynamics(plan)
            return bool(max(dyn.heights(x[: plan.n], [p])[0] - plan.heights[p] for x in X) < HOP)
        if prev[-1]["kind"] != "liftoff" or (prev[-1]["scheduled"] and not prev[-1].get("graze")):
            return False
        ev = prev[-1]
        i = evs.index(ev)
    elif ev["kind"] != "liftoff":
        return False
    nxt = next((e for e in evs[i + 1:] if e["point"] == p and e["kind"] == "touchdown"), None)
    t1 = nxt["t"] if nxt is not None else run.t_end
    from .lqr import plan_dynamics

    dyn = plan_dynamics(plan)
    X, _, _, _ = run.sample(np.linspace(ev["t"], t1, 50))
    gap = max(dyn.heights(x[: plan.n], [p])[0] - plan.heights[p] for x in X)
    return bool(gap < HOP)


def draw(plan, rng, seed, offset_position=0.0, offset_angle=0.0, vary=None, effort_noise=0.0, strike_depth=0.0):
    """One seeded perturbation: uniform offsets in [-size, size] of every position coordinate (lengths / angles,
    velocities unperturbed: the trick starts at rest), each ``vary`` xacro argument scaled by 1 + U(-f, f), effort
    noise, and the ground under the plan's first striking point lowered by U(0, strike_depth) (a delayed strike)."""
    from ..numeric import joint_units

    units = joint_units(plan.schedule.model.pinocchio)
    n = plan.n
    off = np.zeros(2 * n)
    for j, u in enumerate(units):
        size = offset_position if u == "mm" else offset_angle
        off[j] = rng.uniform(-size, size) if size > 0 else 0.0
    args = {}
    for k, f in (vary or {}).items():
        base = plan.schedule.model.args[k]
        args[k] = float(base) * (1 + rng.uniform(-f, f))
    ground = {}
    first = next((st.touchdown.touchdown for st in plan.stages if st.touchdown is not None), None)
    if strike_depth > 0 and first is not None:
        ground[first] = -rng.uniform(0, strike_depth)
    return Perturbation(offset=off, model_args=args, effort_noise=effort_noise, ground=ground, seed=seed)


def evaluate(plan, run, samples: int = 1500) -> dict:
    """The outcome of one run (see the module docstring)."""
    from ..numeric import joint_units

    units = joint_units(plan.schedule.model.pinocchio)
    last = plan.stages[-1]
    reasons = []
    if run.status != "completed":
        reasons.append(run.status)
    if run.stage_end != last.index:
        reasons.append(f"stopped in phase {plan.stages[run.stage_end].name}")
    bad = [e for e in run.events if not e["scheduled"] and not _hop(plan, run, e)]
    if bad:
        e = bad[0]
        reasons.append(f"unscheduled {e['kind']} of {e['point']} at t = {e['t']:.4f} s ({len(bad)} in all)")
    if set(run.contacts_end) != set(last.contacts):
        reasons.append(f"ends on {list(run.contacts_end)}, not {last.contacts}")
    speed = float(np.max(np.abs(run.x_end[plan.n:])))
    if speed > REST:
        reasons.append(f"not at rest (speed {speed:.3g})")
    ts = np.linspace(plan.t_start, run.t_end, samples)
    X, C, S, TS = run.sample(ts)
    taus = [ts[i] - TS[i] + plan.stages[S[i]].t0 for i in range(len(ts))]
    err = np.array([X[i] - plan.plan_reference(S[i], taus[i])[0] for i in range(len(ts))])
    worst = {plan.names[j]: float(np.max(np.abs(err[:, j])) * 1000.0) for j in range(plan.n)}
    if plan.motion is None:
        tracking = dict(worst)
    else:
        terr = np.array([X[i] - plan.reference(S[i], taus[i])[0] for i in range(len(ts))])
        tracking = {plan.names[j]: float(np.max(np.abs(terr[:, j])) * 1000.0) for j in range(plan.n)}
    apex = None
    rep = plan.schedule.spec.report.get("apex")
    if rep is not None and rep.joint is not None:
        apex = float(np.max(X[:, plan.names.index(rep.joint)]))
    events = [{k: v for k, v in e.items() if k in ("t", "kind", "point", "scheduled", "planned_t")} for e in run.events]
    return {"success": not reasons, "reasons": reasons, "apex": apex, "worst_deviation": worst,
            "worst_tracking_error": tracking, "worst_deviation_knots": deviation_at_knots(plan, run),
            "units": dict(zip(plan.names, units)), "events": events, "t_end": run.t_end, "evaluations": run.evaluations,
            "_t": ts, "_X": X, "_S": S}


def deviation_at_knots(plan, run) -> dict:
    """Worst ``|x - x_knot|`` per joint (mm / mrad) at the plan's knots, each knot of stage ``s`` taken when the
    controller tracks ``s`` and its clock reads the knot's time (knots a run never reaches in their stage, as the
    last knot before an early impact, are skipped)."""
    n = plan.n
    worst = np.zeros(n)
    for seg in run.segments:
        if seg.sol is None:
            continue
        st = plan.stages[seg.stage]
        tt = st.t - st.t0 + seg.t_switch
        sel = (tt >= seg.t0) & (tt <= seg.t1)
        for t, x in zip(tt[sel], st.X_plan[sel]):
            worst = np.maximum(worst, np.abs(seg.sol(t)[:n] - x[:n]))
    return {plan.names[j]: float(worst[j] * 1000.0) for j in range(n)}


def monte_carlo(plan, gains, runs: int, seed: int = 0, rtol: float = 1e-7, hold="hold", progress=None, servo=False,
                jobs: int = 1, force_margin=None, **sizes) -> list:
    """``runs`` seeded perturbed runs (seeds ``seed .. seed + runs - 1``), in seed order; ``sizes`` as :func:`draw`;
    ``servo`` and ``force_margin`` as :func:`~ollie_mb.track.simulate.simulate`.  ``jobs`` > 1: that many processes (forked from this
    one, so that the plan and the gains are theirs without pickling; ended before this returns, also on an
    error or Ctrl-C).  ``progress(done, result)`` after each run, in the order they end."""
    args = (plan, gains, seed, rtol, hold, servo, sizes, force_margin)
    if jobs <= 1 or runs <= 1:
        out = []
        for i in range(runs):
            out.append(_one_run(args, i))
            if progress:
                progress(i + 1, out[-1])
        return out
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    global _SHARED_RUN
    _SHARED_RUN = args
    pool = ProcessPoolExecutor(max_workers=min(jobs, runs), mp_context=mp.get_context("fork"))
    out: list = [None] * runs
    try:
        futures = {pool.submit(_forked_run, i): i for i in range(runs)}
        for done, fut in enumerate(as_completed(futures), start=1):
            out[futures[fut]] = fut.result()
            if progress:
                progress(done, out[futures[fut]])
    except BaseException:
        for p in list(getattr(pool, "_processes", {}).values()):
            p.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        _SHARED_RUN = None
    pool.shutdown(wait=True)
    return out


_SHARED_RUN = None  # (plan, gains, seed, rtol, hold, servo, sizes, force_margin) of the running Monte Carlo, for forked workers


def _forked_run(i: int) -> dict:
    return _one_run(_SHARED_RUN, i)


def _one_run(args, i: int) -> dict:
    """Run ``i`` of a Monte Carlo (its seed ``seed + i``)."""
    plan, gains, seed, rtol, hold, servo, sizes, force_margin = args
    rng = np.random.default_rng(seed + i)
    pert = draw(plan, rng, seed + i, **sizes)
    run = simulate(plan, gains, pert, rtol=rtol, atol=rtol * 1e-2, hold=hold, servo=servo, force_margin=force_margin)
    res = evaluate(plan, run)
    res["seed"] = seed + i
    res["perturbation"] = {"offset": pert.offset.tolist(), "model_args": pert.model_args, "ground": pert.ground,
                           "effort_noise": pert.effort_noise}
    return res


def summary(results: list) -> dict:
    ok = [r for r in results if r["success"]]
    apex = [r["apex"] for r in results if r["apex"] is not None]
    worst = {}
    for r in results:
        for j, v in r["worst_deviation"].items():
            worst[j] = max(worst.get(j, 0.0), v)
    return {"runs": len(results), "completed": len(ok), "fraction": len(ok) / max(1, len(results)),
            "apex_min": min(apex) if apex else None, "apex_max": max(apex) if apex else None,
            "worst_deviation": worst,
            # None when no run completed: a deviation of runs that do not exist is not zero
            "worst_deviation_completed": {j: max(r["worst_deviation"][j] for r in ok) for j in worst} if ok else None}


def plot(plan, results: list, path, title: str = "") -> None:
    """Each joint against time (m or rad): the plan (black) and the runs (green completed, red not, drawn over
    the completed ones so that a failure is never hidden), with a legend of the counts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..numeric import joint_units

    units = ["m" if u == "mm" else "rad" for u in joint_units(plan.schedule.model.pinocchio)]
    n = plan.n
    n_ok = sum(bool(r["success"]) for r in results)
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.0 * n), sharex=True)
    for j, ax in enumerate(np.atleast_1d(axes)):
        for ok, colour, z in ((True, "tab:green", 2), (False, "tab:red", 3)):
            for r in results:
                if bool(r["success"]) == ok:
                    ax.plot(r["_t"], r["_X"][:, j], color=colour, lw=0.6, alpha=0.6, zorder=z)
        ax.plot(plan.traj.t, plan.X_plan[:, j], color="k", lw=1.5, zorder=4)
        ax.set_ylabel(f"{plan.names[j]} ({units[j]})")
    first = np.atleast_1d(axes)[0]
    from matplotlib.lines import Line2D

    first.legend([Line2D([], [], color="k", lw=1.5), Line2D([], [], color="tab:green"), Line2D([], [], color="tab:red")],
                 ["plan", f"completed ({n_ok})", f"not completed ({len(results) - n_ok})"], fontsize=7, loc="best")
    np.atleast_1d(axes)[-1].set_xlabel("t (s)")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    from pathlib import Path

    tmp = Path(path).with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def as_trajectory(plan, res, rate: float = 100.0):
    """A run as a :class:`~ollie_mb.trajectory.Trajectory` (sampled at ``rate`` Hz) for the Meshcat page."""
    from ..trajectory import Trajectory

    t = res["_t"]
    ts = np.arange(t[0], t[-1], 1.0 / rate)
    X = np.array([np.interp(ts, t, res["_X"][:, j]) for j in range(2 * plan.n)]).T
    S = np.interp(ts, t, res["_S"]).round().astype(int)
    info = dict(plan.traj.info)
    info["model"] = {**(info.get("model") or {}), "args": {**plan.schedule.model.args, **res["perturbation"]["model_args"]}}
    return Trajectory(joints=plan.names, controlled=[plan.names[j] for j in plan.controlled], t=ts,
                      phase=[plan.stages[s].name for s in S], q=X[:, :plan.n], v=X[:, plan.n:], a=np.zeros((len(ts), plan.n)),
                      forces={p: np.zeros(len(ts)) for p in plan.traj.forces}, info=info)
