"""The paper's figures and claims, checked one by one on the default ollie.

1. Sweeps the default schedule over jump heights (the same as
   ``ollie-mb sweep --param jump_height --values 0.25:0.55:0.05 --out experiments/results/heights``
   plus any ``--set NAME=VALUE`` given here, e.g. ``--set time_weight=0``; folders already solved
   there with the same settings are reused) -> ``results/heights/family_y.png`` (Fig. 5) and
   ``family_theta.png`` (Fig. 6).
2. For every solved height, from the written trajectories alone:
   - the apex: y at the middle knot against the request, the highest y of the
     whole motion and when it happens;
   - lift-off and kick-off times, and how alike y(t) is before kick-off;
   - theta_dot (and theta_ddot) just before the tail strike;
   - the control recoil on landing: peak |theta_ddot| from the middle knot to the
     front-wheel touchdown and after it, theta's excursion after the touchdown;
   - the energy at the kick-off: kinetic energy before and after, the tail
     impulse and the motor's impulse (least squares of
     M (v+ - v-) = J_tail^T P + S^T P_m), the work each does.
3. Writes ``results/paper/`` (``claims.csv``, ``report.md`` with the tables,
   ``fig5_y.png`` and ``fig6_theta.png`` with the phase changes marked,
   ``fig_theta_ddot.png``, ``claims.png``).

    python experiments/paper.py            # 500 knots (100 per phase), ~2 min on 2 cores (3 s once swept)
    python experiments/paper.py --quick    # 20 knots per phase, ~20 s
    python experiments/paper.py --set time_weight=0   # the paper's objective (ollie.yaml's default adds a time term)
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import exputil as U
from ollie_mb.schedule import parse_override
from ollie_mb.sweep import parse_values, run_sweep



def kickoff_height(traj) -> float:
    """The board CoM height y at the tail strike (the configuration is fixed by the geometry)."""
    tr = U.strike_transition(traj)
    return float(traj.q[int(tr["knot"]), traj.joints.index("y")])


def analyse(traj, ref=None) -> dict:
    info = traj.info
    J = traj.joints
    iy, iphi, ith = J.index("y"), J.index("phi"), J.index("theta")
    T = len(traj.t)
    kmid = T // 2
    y = traj.q[:, iy]
    th = traj.q[:, ith]
    thdd = traj.a[:, ith]
    lim = float(info["parameters"].get("theta_ddot_max", np.nan))
    k_kick = traj.phase_slice("flight").start
    k_front = traj.phase_slice("front_only").start
    kmax = int(np.argmax(y))
    imp = U.impact_analysis(traj)
    pk = (info.get("peaks") or {}).get("apex") or {}
    row = {
        "jump_height": info.get("jump_height"),
        "status": info["status"],
        "y_mid": float(y[kmid]),
        "y_mid_err_mm": 1e3 * (float(y[kmid]) - float(info.get("jump_height"))),
        "y_max": float(y[kmax]),
        "t_mid": float(traj.t[kmid]),
        "t_ymax": float(traj.t[kmax]),
        "true_peak": pk.get("peak", float("nan")),  # the summary's true peak (solution.json peaks.apex)
        "t_true_peak": pk.get("t_peak_s", float("nan")),
        "apex_at_mid": abs(float(y[kmax]) - float(y[kmid])) < 1e-3,
        "liftoff_s": info["report"]["liftoff"],
        "kickoff_s": info["report"]["kickoff"],
        "flight_s": float(traj.t[k_front] - traj.t[k_kick]),
        "duration_s": info["duration_s"],
        "phi_kick": float(traj.q[k_kick, iphi]),
        "theta_kick": float(th[k_kick]),
        "theta_dot_kick": float(traj.v[k_kick - 1, ith]),
        "theta_ddot_kick": float(thdd[k_kick - 1]),
        "phi_dot_before": float(traj.v[k_kick - 1, iphi]),
        "phi_dot_after": float(traj.v[k_kick, iphi]),
        "peak_thdd_descent": float(np.max(np.abs(thdd[kmid:k_front]))),
        "peak_thdd_after_landing": float(np.max(np.abs(thdd[k_front:]))),
        "theta_range_after_landing": float(np.max(th[k_front:]) - np.min(th[k_front:])),
        "theta_min": float(np.min(th)),
        "theta_max_after_landing": float(np.max(th[k_front:])),
        "at_bound_share": float(np.mean(np.abs(thdd) >= 0.99 * lim)) if math.isfinite(lim) else float("nan"),
        "theta_min_flight": float(np.min(th[k_kick:k_front])),
        "t_bound_before_kick": _time_at_bound(traj, thdd, lim, traj.phase_slice("back_only")),
        "t_bound_flight": _time_at_bound(traj, thdd, lim, traj.phase_slice("flight")),
        "t_pivot_start": _pivot_start(traj),
        "peak_effort": info["peak_effort"].get("theta"),
        "ke_before": imp.get("ke_before"), "ke_after": imp.get("ke_after"), "energy_lost": imp.get("energy_lost"),
        "P_tail": imp.get("impulse"), "P_motor": imp.get("motor_impulse"), "work_tail": imp.get("work_point"),
        "work_motor": None if imp.get("work_motor") is None else float(imp["work_motor"]), "impulse_residual": imp.get("residual"),
        "ke_lost_front_landing": _transition(traj, "front_only").get("energy_lost"),
        "ke_lost_back_landing": _transition(traj, "both_down_end").get("energy_lost"),
    }
    if ref is not None:
        # how alike the motion is before kick-off: y against time on the first two phases (same durations)
        n = min(k_kick, ref.phase_slice("flight").start)
        row["dy_before_kick_mm"] = 1e3 * float(np.max(np.abs(y[:n] - ref.q[:n, iy]))) if n else float("nan")
        row["dtheta_before_kick"] = float(np.max(np.abs(th[:n] - ref.q[:n, ith]))) if n else float("nan")
    return row


def _time_at_bound(traj, thdd, lim, sl) -> float:
    """Time (s) within the slice's knots spent with |theta_ddot| at its bound (knot spacing x knots at the bound)."""
    if not math.isfinite(lim):
        return float("nan")
    t = traj.t[sl]
    h = (t[-1] - t[0]) / max(len(t) - 1, 1)
    return float(h * np.sum(np.abs(thdd[sl]) >= 0.99 * lim))


def _pivot_start(traj) -> float:
    """When the board starts to rise on its back wheel: the first time y exceeds its resting value by 1 mm."""
    y = traj.joint("y")
    k = int(np.argmax(y > y[0] + 1e-3))
    return float(traj.t[k])


def _transition(traj, phase: str) -> dict:
    for tr in traj.info.get("transitions", []):
        if tr.get("phase") == phase:
            return tr
    return {}


def claims_figure(rows, path, lim):
    plt = U.mpl()
    h = [r["jump_height"] for r in rows]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    ax = axes[0, 0]
    ax.plot(h, [r["theta_dot_kick"] for r in rows], "o-", label="theta_dot just before the strike")
    ax.plot(h, [r["phi_dot_before"] for r in rows], "s--", label="phi_dot just before the strike")
    ax.set_ylabel("angular velocity (rad/s)")
    ax.set_title("kick-off: how fast the rider swings (steeper theta)", fontsize=9)
    ax.legend(fontsize=8)
    ax = axes[0, 1]
    ax.plot(h, [r["peak_thdd_descent"] for r in rows], "o-", label="peak |theta_ddot|, middle knot to landing")
    ax.plot(h, [r["peak_thdd_after_landing"] for r in rows], "s-", label="peak |theta_ddot| after the front touchdown")
    ax.axhline(lim, color="r", lw=0.8, ls="--", label=f"bound {lim:g} rad/s^2")
    ax.set_ylabel("rad/s^2")
    ax.set_ylim(0, lim * 1.15)
    ax.set_title("control recoil on landing", fontsize=9)
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    ax.plot(h, [r["theta_range_after_landing"] for r in rows], "o-", label="theta excursion after the front touchdown")
    ax.plot(h, [r["theta_max_after_landing"] - math.pi / 2 for r in rows], "s--", label="theta overshoot above pi/2 after it")
    ax.set_ylabel("rad")
    ax.set_title("control recoil on landing (angle)", fontsize=9)
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(h, [r["ke_before"] for r in rows], "o-", label="kinetic energy before the strike")
    ax.plot(h, [r["ke_after"] for r in rows], "s-", label="kinetic energy after the strike")
    ax.plot(h, [r["work_motor"] for r in rows], "^--", label="work of the motor's impulse")
    ax.plot(h, [r["work_tail"] for r in rows], "v--", label="work of the tail impulse")
    ax.set_ylabel("J")
    ax.set_title("energy at the kick-off", fontsize=9)
    ax.legend(fontsize=8)
    for a in axes.flat:
        a.set_xlabel("requested jump height (m)")
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="20 knots per phase instead of 100")
    ap.add_argument("--jobs", type=int, default=2, help="solver processes (default 2)")
    ap.add_argument("--values", default="0.25:0.55:0.05", help="jump heights (m), start:stop:step or a list")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="passed to the sweep (as ollie-mb sweep --set), e.g. --set time_weight=0 for the "
                         "paper's objective; repeatable")
    args = ap.parse_args(argv)
    rec = U.Record("paper", args.quick, argv)
    sets = {"knots": 20} if args.quick else {}
    sets.update(parse_override(s) for s in args.set)
    sweep_dir = U.RESULTS / ("heights_quick" if args.quick else "heights")
    res = run_sweep(None, "jump_height", parse_values(args.values), sets, jobs=args.jobs, out=sweep_dir, log=print, progress=False)
    rec.add(f"Sweep: `ollie-mb sweep --param jump_height --values {args.values}"
            + "".join(f" --set {k}={v}" for k, v in sets.items()) + f" --out experiments/{U.rel(sweep_dir)}` "
            f"({res.wall_time_s:.0f} s in this run; values already solved there are reused).")
    rows_sweep = res.rows
    for r in rows_sweep:  # every row's plan checked by verify (an unconverged iterate fails it, as it must)
        r["verify"] = U.verdict(r.get("folder"))
    rec.add(U.md_table(rows_sweep, [("value", "jump height (m)"), ("status", "IPOPT status"), ("start", "start"),
                                    ("iterations", "iterations", "d"), ("total_time_s", "time (s)", ".1f"),
                                    ("report:apex", "apex y(T/2) (m)", ".4f"), ("report:kickoff", "kick-off (s)", ".3f"),
                                    ("duration_s", "duration (s)", ".3f"), ("peak_force_back_N", "peak R_back (N)", ".0f"),
                                    ("peak_force_front_N", "peak R_front (N)", ".0f"),
                                    ("peak_effort_theta", "peak motor effort (N m)", ".0f"), ("verify", "verify")]))
    failed = [r for r in rows_sweep if not r.get("success")]
    for r in failed:
        rec.add(f"- {r['value']} m not solved: {r['why']}")

    trajs = [U.read_folder(r["folder"]) for r in rows_sweep if r.get("success")]
    if not trajs:
        rec.add("No height solved.")
        rec.write()
        return 1
    ref = next((t for t in trajs if abs(t.info["jump_height"] - 0.3) < 1e-9), trajs[0])
    rows = [analyse(t, ref) for t in trajs]
    out = rec.dir
    U.write_csv(out / "claims.csv", rows)
    y_kick = kickoff_height(trajs[0])
    lim = float(trajs[0].info["parameters"]["theta_ddot_max"])
    labels = [f"{t.info['jump_height']:g} m" for t in trajs]
    U.family_with_phases(trajs, labels, "y", "m", out / "fig5_y.png",
                         "Fig. 5: board CoM height y(t) for each requested jump height (markers: phase changes)",
                         hline=(y_kick, f"board CoM at the tail strike, {y_kick:.4f} m"))
    U.family_with_phases(trajs, labels, "theta", "rad", out / "fig6_theta.png",
                         "Fig. 6: pole angle theta(t) (the control) for each jump height (markers: phase changes)",
                         hline=(math.pi / 2, "pi/2 (upright)"))
    U.family_with_phases(trajs, labels, "theta", "rad/s^2", out / "fig_theta_ddot.png",
                         f"theta_ddot(t) (the control's acceleration, bound +-{lim:g} rad/s^2)", derivative=2)
    claims_figure(rows, out / "claims.png", lim)

    rec.add("The tables below analyse the solved heights' plans, each verified (the column verify above).")
    rec.add("Apex at the middle knot, lift-off and kick-off:")
    rec.add(U.md_table(rows, [("jump_height", "requested (m)", ".2f"), ("y_mid", "y(T/2) (m)", ".5f"),
                              ("y_mid_err_mm", "error (mm)", ".1e"), ("y_max", "max y over the knots (m)", ".4f"),
                              ("true_peak", "true peak (m)", ".4f"),
                              ("t_mid", "t(T/2) (s)", ".3f"), ("t_ymax", "t(max y) (s)", ".3f"),
                              ("t_true_peak", "t(true peak) (s)", ".3f"),
                              ("liftoff_s", "lift-off (s)", ".3f"), ("t_pivot_start", "y rises 1 mm (s)", ".3f"),
                              ("kickoff_s", "kick-off (s)", ".3f"),
                              ("flight_s", "flight (s)", ".3f"), ("dy_before_kick_mm", "max abs(y - y_0.3 m) before kick-off (mm)", ".1f"),
                              ("dtheta_before_kick", "max abs(theta - theta_0.3 m) before kick-off (rad)", ".3f")]))
    rec.add("Kick-off and landing:")
    rec.add(U.md_table(rows, [("jump_height", "requested (m)", ".2f"), ("phi_kick", "phi at strike (rad)", ".4f"),
                              ("theta_kick", "theta at strike (rad)", ".3f"),
                              ("theta_dot_kick", "theta_dot before (rad/s)", ".3f"),
                              ("theta_ddot_kick", "theta_ddot before (rad/s^2)", ".1f"),
                              ("phi_dot_before", "phi_dot before (rad/s)", ".3f"), ("phi_dot_after", "phi_dot after (rad/s)", ".3f"),
                              ("peak_thdd_descent", "peak abs theta_ddot, T/2 to landing", ".1f"),
                              ("peak_thdd_after_landing", "peak abs theta_ddot after landing", ".1f"),
                              ("theta_range_after_landing", "theta excursion after landing (rad)", ".3f"),
                              ("theta_min_flight", "min theta in flight (rad)", ".3f"),
                              ("t_bound_before_kick", "time at bound before kick (s)", ".3f"),
                              ("t_bound_flight", "time at bound in flight (s)", ".3f")]))
    rec.add("Energy at the kick-off (tail strike, Newton's law, e = 0.8; the motor keeps theta_dot):")
    rec.add(U.md_table(rows, [("jump_height", "requested (m)", ".2f"), ("ke_before", "KE before (J)", ".1f"),
                              ("ke_after", "KE after (J)", ".1f"), ("energy_lost", "KE lost (J)", ".1f"),
                              ("P_tail", "tail impulse P (N s)", ".2f"), ("P_motor", "motor impulse (N m s)", ".2f"),
                              ("work_tail", "work of P (J)", ".1f"), ("work_motor", "work of the motor impulse (J)", ".1f"),
                              ("impulse_residual", "residual (N s)", ".1e"),
                              ("ke_lost_front_landing", "KE lost, front landing (J)", ".1f"),
                              ("ke_lost_back_landing", "KE lost, back landing (J)", ".1f")]))
    hs = [r["jump_height"] for r in rows]
    rec.add(f"Solved heights: {', '.join(f'{h:g}' for h in hs)} m; not solved: "
            f"{', '.join(str(r['value']) for r in failed) or 'none'}. Board CoM at the tail strike: {y_kick:.4f} m.")
    rec.add(f"Figures: {', '.join(U.rel(out / n) for n in ('fig5_y.png', 'fig6_theta.png', 'fig_theta_ddot.png', 'claims.png'))}, "
            f"{U.rel(sweep_dir / 'family_y.png')}, {U.rel(sweep_dir / 'family_theta.png')}.")
    rec.write({"solved": hs, "failed": [r["value"] for r in failed]})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
