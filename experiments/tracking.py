"""Tracking experiment: success rate against perturbation size, closed loop against open loop.

    ollie-mb solve --out /tmp/trk_out            # the default ollie (500 knots)
    python experiments/tracking.py /tmp/trk_out --runs 10 --sizes 0.1,0.3,1.0 --chain event

For each size factor s, initial offsets uniform in +-s x (1 cm, 20 mrad) on every
position coordinate (projected onto the first phase's contacts), seeded runs
0..N-1, closed loop (time-varying LQR) and open loop (the plan's controls on the
same event-synchronized clock).  Writes experiments/results/tracking/summary.json
and success.png.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("folder")
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--sizes", default="0.25,0.5,1.0")
    ap.add_argument("--control", type=float, default=None)
    ap.add_argument("--rtol", type=float, default=1e-7)
    ap.add_argument("--chain", default="event", choices=("none", "saltation", "event"))
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "tracking"))
    a = ap.parse_args()
    from ollie_mb.track import robustness as rb
    from ollie_mb.track.lqr import tvlqr
    from ollie_mb.track.plan import Plan
    from ollie_mb.trajectory import Trajectory
    from ollie_mb.verify import schedule_of

    traj = Trajectory.read(a.folder)
    plan = Plan(traj, schedule_of(traj))
    gains = tvlqr(plan, overrides={"control": a.control}, chain=a.chain)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for s in [float(x) for x in a.sizes.split(",")]:
        for name, g in (("closed loop", gains), ("open loop", None)):
            res = rb.monte_carlo(plan, g, a.runs, rtol=a.rtol, offset_position=0.01 * s, offset_angle=0.02 * s)
            sm = rb.summary(res)
            rows.append({"size": s, "mode": name, **{k: v for k, v in sm.items()},
                         "reasons": [r["reasons"][:1] for r in res if not r["success"]]})
            print(f"size {s:g} x (1 cm, 20 mrad), {name}: {sm['completed']} / {sm['runs']} complete", flush=True)
    (out / "summary.json").write_text(json.dumps(rows, indent=2, default=float) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    for name, mk in (("closed loop", "o-"), ("open loop", "s--")):
        r = [x for x in rows if x["mode"] == name]
        ax.plot([x["size"] for x in r], [100 * x["fraction"] for x in r], mk, label=name)
    ax.set_xlabel("offset size (x 1 cm / 20 mrad)")
    ax.set_ylabel("runs completing the trick [%]")
    ax.set_ylim(-5, 105)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "success.png", dpi=110)


if __name__ == "__main__":
    main()
