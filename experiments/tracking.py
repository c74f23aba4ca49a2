"""Tracking experiment: seeded Monte Carlo of the tracked plan, closed loop against open loop, per perturbation case.

    ollie-mb solve --out /tmp/t4plan             # the default ollie (500 knots, time_weight 10)
    python experiments/tracking.py /tmp/t4plan --runs 100 --cases nominal --procs 1 --out /tmp/t4mc
    python experiments/tracking.py /tmp/trk3_plan --runs 20 --cases sizes,model,noise,strike --append \
        --reference dynamics --out experiments/results/tracking/closed_loop   # the third round's figures

Cases (``--cases``, comma-separated groups):

- ``nominal``: initial offsets U(+-1 cm, +-20 mrad) on every position coordinate (velocities zero; projected onto the
  first phase's contacts), the issue's case;
- ``sizes``: the same at 0.3, 0.5, 1.5, 2 times that size;
- ``large``: 3 and 5 times;
- ``model``: the nominal offsets plus rider mass ``m_r`` x (1 + U(-0.1, 0.1)), or pole length ``H`` x (1 + U(-0.05,
  0.05)) (the plant's URDF from those xacro arguments; the controller keeps the plan's model);
- ``servo``: the same two with the pole motor an acceleration servo (its effort what the *plant* needs for the
  commanded acceleration) instead of computed torque from the plan's model;
- ``noise``: the nominal offsets plus Gaussian effort noise (std 5 and 10 N m, 100 Hz samples);
- ``strike``: the nominal offsets plus the ground under the tail lowered by U(0, 5 mm) and U(0, 10 mm) (a delayed
  tail strike).

Seeds 0..N-1 in each case, closed loop (the default time-varying LQR of ``ollie-mb track``) and open loop (the plan's
controls on the same event-synchronised clock), ``--procs`` worker processes (default 2).  ``--reference``: the
reference tracked, ``consistent`` (default, ``ollie-mb track``'s: the model's own motion near the knots) or the plan's
knots with ``dynamics`` (the third round's) or ``rule`` interpolation; the deviations reported are from the plan.  Writes ``OUT/summary.json``
(one row per case and mode: fraction, apex range, worst deviations, the failures' first reasons), ``OUT/success.png``
(success against the offset size) and ``OUT/cases.png`` (every case), and with ``nominal`` ``OUT/runs_nominal.png``
(the closed-loop runs around the plan).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

NOMINAL = {"offset_position": 0.01, "offset_angle": 0.02}
GROUPS = {
    "nominal": [("nominal", {})],
    "sizes": [(f"size {s:g}", {"offset_position": 0.01 * s, "offset_angle": 0.02 * s}) for s in (0.3, 0.5, 1.5, 2.0)],
    "large": [(f"size {s:g}", {"offset_position": 0.01 * s, "offset_angle": 0.02 * s}) for s in (3.0, 5.0)],
    "model": [("rider mass +-10 %", {"vary": {"m_r": 0.10}}), ("pole length +-5 %", {"vary": {"H": 0.05}})],
    "servo": [("rider mass +-10 %, acceleration servo", {"vary": {"m_r": 0.10}, "servo": True}),
              ("pole length +-5 %, acceleration servo", {"vary": {"H": 0.05}, "servo": True})],
    "noise": [("effort noise 5 N m", {"effort_noise": 5.0}), ("effort noise 10 N m", {"effort_noise": 10.0})],
    "strike": [("tail strike delayed, ground -U(0, 5 mm)", {"strike_depth": 0.005}),
               ("tail strike delayed, ground -U(0, 10 mm)", {"strike_depth": 0.01})],
}

_W = {}


def _init(folder, kw, reference="consistent", strict_graze=False):
    from ollie_mb.track import plan as track_plan
    from ollie_mb.track import simulate as track_simulate
    from ollie_mb.track.lqr import tvlqr
    from ollie_mb.track.plan import Plan
    from ollie_mb.trajectory import Trajectory

    track_plan.REFERENCE = "dynamics" if reference == "consistent" else reference
    track_simulate.GRAZE_INTO_RESTING = not strict_graze
    traj = Trajectory.read(folder)
    _W["plan"] = plan = Plan(traj, traj.load_schedule(), reference="consistent" if reference == "consistent" else "knots")
    _W["gains"] = tvlqr(plan, **kw)


def _one(job):
    from ollie_mb.track import robustness as rb

    mode, seed, sizes, keep = job
    g = _W["gains"] if mode == "closed loop" else None
    t0 = time.perf_counter()
    r = rb.monte_carlo(_W["plan"], g, 1, seed=seed, **sizes)[0]
    r["wall_s"] = time.perf_counter() - t0
    if not keep:
        r = {k: v for k, v in r.items() if not k.startswith("_")}
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folder")
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--cases", default="nominal,sizes,model,noise,strike")
    ap.add_argument("--procs", type=int, default=2)
    ap.add_argument("--terminal-at-liftoff", action="store_true", help="the controller of before (see ollie-mb track)")
    ap.add_argument("--reference", default="consistent", choices=("consistent", "dynamics", "rule"),
                    help="the reference tracked: consistent (default: the model's motion near the knots, ollie-mb "
                         "track's default) or the plan's knots with the interpolation between them "
                         "(ollie_mb.track.plan.REFERENCE: dynamics, the previous default, or rule)")
    ap.add_argument("--strict-graze", action="store_true",
                    help="an early lift-off into a resting stage is no graze (the evaluation before this change)")
    ap.add_argument("--append", action="store_true", help="keep OUT/summary.json's other cases")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "tracking" / "closed_loop"))
    a = ap.parse_args()
    from multiprocessing import Pool

    if a.procs < 1:
        ap.error("--procs: expected >= 1")

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = [c for grp in a.cases.split(",") for c in GROUPS[grp.strip()]]
    kw = {"liftoff_chain": not a.terminal_at_liftoff}
    old = json.loads((out / "summary.json").read_text()) if a.append and (out / "summary.json").exists() else []
    names = {c for c, _ in cases}
    rows = [r for r in old if r["case"] not in names]
    from ollie_mb.track import robustness as rb

    with Pool(a.procs, initializer=_init, initargs=(a.folder, kw, a.reference, a.strict_graze)) as pool:
        for case, extra in cases:
            sizes = {**NOMINAL, **extra}
            sizes.setdefault("servo", False)
            for mode in ("closed loop", "open loop"):
                t0 = time.perf_counter()
                keep = case == "nominal" and mode == "closed loop"
                res = pool.map(_one, [(mode, s, sizes, keep) for s in range(a.runs)], chunksize=1)
                sm = rb.summary(res)
                rows.append({"case": case, "mode": mode, "sizes": sizes, "reference": a.reference,
                             "strict_graze": a.strict_graze, **sm, "wall_s": time.perf_counter() - t0,
                             "median_run_s": float(np.median([r["wall_s"] for r in res])),
                             "failures": {str(r["seed"]): r["reasons"][:2] for r in res if not r["success"]}})
                print(f"{case}, {mode}: {sm['completed']} / {sm['runs']} complete ({100 * sm['fraction']:.0f} %) "
                      f"[{rows[-1]['wall_s']:.0f} s]", flush=True)
                if keep:
                    _init(a.folder, kw, a.reference, a.strict_graze)
                    rb.plot(_W["plan"], res, out / "runs_nominal.png",
                            title=f"{len(res)} runs, U(+-1 cm, +-20 mrad): plan (black), completed (green), not (red)")
                (out / "summary.json").write_text(json.dumps(rows, indent=2, default=float) + "\n")
    _figures(rows, out)


def _figures(rows, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def frac(case, mode):
        r = next((x for x in rows if x["case"] == case and x["mode"] == mode), None)
        return None if r is None else 100 * r["fraction"]

    sized = sorted({(x["sizes"]["offset_angle"] / 0.02, x["case"]) for x in rows
                    if x["case"] == "nominal" or x["case"].startswith("size ")})
    fig, ax = plt.subplots(figsize=(5, 3.2))
    for mode, mk in (("closed loop", "o-"), ("open loop", "s--")):
        pts = [(s, frac(c, mode)) for s, c in sized if frac(c, mode) is not None]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], mk, label=mode)
    ax.set_xlabel("offset size (x 1 cm / 20 mrad)")
    ax.set_ylabel("runs completing the trick [%]")
    ax.set_ylim(-5, 105)
    ax.axhline(95, color="grey", lw=0.5, ls=":")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "success.png", dpi=110)
    plt.close(fig)
    cases = [x["case"] for x in rows if x["mode"] == "closed loop"]
    fig, ax = plt.subplots(figsize=(7, 0.45 * len(cases) + 1.2))
    y = np.arange(len(cases))
    ax.barh(y + 0.2, [frac(c, "closed loop") for c in cases], 0.4, label="closed loop")
    ax.barh(y - 0.2, [frac(c, "open loop") or 0 for c in cases], 0.4, label="open loop")
    ax.set_yticks(y, [f"{c} ({next(x['runs'] for x in rows if x['case'] == c)} runs)" for c in cases], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("runs completing the trick [%]")
    ax.set_title("offsets U(+-1 cm, +-20 mrad) (x size where sized), plus the case's perturbation", fontsize=8)
    ax.set_xlim(0, 105)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "cases.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
