"""Tables of the 2-D maps of experiments/README.md ("Maps") from their ``summary.csv``.

The maps themselves are made by ``ollie-mb sweep`` (the commands are in
experiments/README.md and in each map's ``report.md``); this script only turns
each ``experiments/results/maps/NAME/summary.csv`` into a grid table of a report
figure (failures named by their IPOPT status) and writes it to
``experiments/results/maps/NAME/report.md``.

    python experiments/maps.py
"""

from __future__ import annotations

import sys
from pathlib import Path

from ollie_mb.sweep import read_summary

MAPS = Path(__file__).resolve().parent / "results" / "maps"

COMMANDS = {
    "geometry": ("ollie-mb sweep --schedule experiments/schedules/ollie_max.yaml --param L --values 0.40:0.60:0.05 "
                 "--param w --values 0.10:0.22:0.03 --set knots=20 --jobs 2 --map apex "
                 "--out experiments/results/maps/geometry", "L", "w", "wheelbase L (m)", "tail length w (m)"),
    "motor": ("ollie-mb sweep --schedule experiments/schedules/ollie_motor.yaml --param stall --values 200:600:100 "
              "--param free_speed --values 6:14:2 --set knots=20 --jobs 2 --map apex "
              "--out experiments/results/maps/motor", "stall", "free_speed", "stall torque (N m)",
              "no-load speed (rad/s)"),
}

SHORT = {"Infeasible_Problem_Detected": "infeasible", "Maximum_Iterations_Exceeded": "max iter",
         "Restoration_Failed": "restoration failed", "error": "error"}


def table(rows, px, py, lx, ly, figure="apex") -> list[str]:
    xs = list(dict.fromkeys(r[px] for r in rows))
    ys = list(dict.fromkeys(r[py] for r in rows))
    by = {(r[px], r[py]): r for r in rows}
    out = [f"| {ly} \\ {lx} | " + " | ".join(xs) + " |", "|---|" + "---:|" * len(xs)]
    for y in ys[::-1]:
        cells = []
        for x in xs:
            r = by.get((x, y))
            if r is None:
                cells.append("")
            elif r["success"] == "true":
                cells.append(f"{float(r[figure]):.3f}")
            else:
                cells.append(f"*{SHORT.get(r['status'], r['status'])}*")
        out.append(f"| {y} | " + " | ".join(cells) + " |")
    return out


def main() -> int:
    for name, (cmd, px, py, lx, ly) in COMMANDS.items():
        summary = MAPS / name / "summary.csv"
        if not summary.is_file():
            print(f"{summary}: missing; run: {cmd}", file=sys.stderr)
            continue
        rows = read_summary(summary)
        ok = [r for r in rows if r["success"] == "true"]
        iters = sum(int(r["iterations"]) for r in rows if r["iterations"])
        solve = sum(float(r["total_time_s"]) for r in rows if r.get("total_time_s"))
        lines = [f"# Map: {name}", "", "```bash", cmd, "```", "",
                 f"{len(rows)} points, {len(ok)} solved; {iters} IPOPT iterations in all; "
                 f"{solve:.0f} s of solver-process time (build + solves per point, summed).", "",
                 "Maximum board CoM height at the middle knot, `apex` (m; the middle knot stands in for the peak):", ""]
        lines += table(rows, px, py, lx, ly)
        lines += ["", f"![map of apex](map_apex.png)", ""]
        text = "\n".join(lines)
        (MAPS / name / "report.md").write_text(text)
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
