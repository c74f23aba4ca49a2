"""The verification report: a typed result (:class:`VerifyReport`), its JSON form and its text."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields


@dataclass(eq=False)
class VerifyReport(Mapping):
    """What :func:`~ollie_mb.verify.verify_trajectory` found.

    Units: errors in mm / mrad (velocities mm/s, mrad/s), forces in N, impulses in N s,
    energies in J, times in s.  ``to_json()`` is the dict written by ``ollie-mb verify
    --json`` and stored as ``solution.json``'s ``verify`` (its keys in this order);
    ``format(title)`` the text ``ollie-mb verify`` prints.  The report also reads as
    a read-only mapping of its fields (``report["verdict"]``), as the dict it replaces.
    """

    ok: bool
    verdict: str  # one line: "PASS: <summary>" or "FAIL (N problems): <the first>"
    summary: str  # one line of the judged figures
    problems: list[str] = field(default_factory=list)  # one line each
    rule: str = ""  # the trajectory's integration rule
    weight_N: float = 0.0  # total weight (N): the scale of force and impulse tolerances
    tolerances: dict = field(default_factory=dict)  # the tolerances used (keys of DEFAULT_TOLERANCES)
    phases: list[dict] = field(default_factory=list)  # per phase: re-simulation errors, forces, geometry, bounds
    impacts: list[dict] = field(default_factory=list)  # per impact: the law, impulses, energy
    transitions: list[dict] = field(default_factory=list)  # per phase change without an impact
    constraints: list[dict] = field(default_factory=list)  # knot constraints, initial and final conditions
    report: dict = field(default_factory=dict)  # the schedule's report figures, written against re-simulated

    @classmethod
    def from_json(cls, data: dict) -> VerifyReport:
        """The report of a :meth:`to_json` dict (unknown keys are refused)."""
        names = {f.name for f in fields(cls)}
        extra = set(data) - names
        if extra:
            raise ValueError(f"verify report: unknown keys {sorted(extra)}; expected {sorted(names)}")
        return cls(**data)

    def to_json(self) -> dict:
        """A JSON-able dict (the format of ``verify --json``), keys in field order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def format(self, title: str = "") -> str:
        """The multi-line text ``ollie-mb verify`` prints."""
        return format_report(self.to_json(), title)

    # the mapping view (read-only), for callers of the former dict
    def __getitem__(self, key: str):
        if key not in self._names():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    def __eq__(self, other) -> bool:
        if isinstance(other, VerifyReport):
            return self.to_json() == other.to_json()
        return NotImplemented

    @classmethod
    def _names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


def _table(header: list[str], rows: list[list[str]], indent: str = "  ") -> list[str]:
    """Left-aligned first column, right-aligned others, widths from the content."""
    cols = len(header)
    w = [max(len(str(r[i])) for r in [header] + rows) for i in range(cols)]
    out = []
    for r in [header] + rows:
        cells = [str(r[0]).ljust(w[0])] + [str(r[i]).rjust(w[i]) for i in range(1, cols)]
        out.append(indent + "  ".join(cells).rstrip())
    return out


def _g(x, fmt=".3g") -> str:
    return format(x, fmt)


def format_report(rep: dict, title: str = "") -> str:
    """A readable multi-line text of a :func:`verify_trajectory` result."""
    out = [title] if title else []
    tol = rep["tolerances"]
    out.append(f"tolerances: position {tol['position_mm']:g} mm, angle {tol['angle_mrad']:g} mrad, velocity "
               f"{tol['velocity_mm_s']:g} mm/s, {tol['angular_mrad_s']:g} mrad/s, force {100 * tol['force_rel']:g}% of the weight "
               f"({rep['weight_N']:.1f} N), penetration {tol['penetration_mm']:g} mm, bounds {tol['bounds']:g}, impact "
               f"{tol['impact_mm_s']:g} mm/s | mrad/s")
    phases = rep["phases"]
    if not phases:
        return "\n".join(out + [f"verdict: {rep['verdict']}"])
    out += _motion_tables(rep)
    out += _forces_table(phases)
    if rep["impacts"] or rep["transitions"]:
        out += ["", "transitions"] + _transition_lines(rep)
    if rep.get("report"):
        out.append("")
        for k, r in rep["report"].items():
            out.append(f"report {k} (knot {r['knot']}): written {r['written']:.6g}, re-simulated {r['resim']:.6g} "
                       f"(error {r['error']:+.3g})")
    if rep["problems"]:
        out += ["", f"problems ({len(rep['problems'])}):"]
        out += [f"  - {p}" for p in rep["problems"]]
    out += ["", f"verdict: {rep['verdict']}"]
    return "\n".join(out)


def _motion_tables(rep: dict) -> list[str]:
    """The state, velocity and one-step errors per phase and joint, and the shadowing of sensitive phases."""
    phases = rep["phases"]
    units = phases[0]["units"]
    joints = list(units)
    out = ["", f"re-simulation from each phase's first knot ({rep['rule']} rule): error at the phase's end (max over the phase)"]
    rows = []
    for p in phases:
        judged = p["judged_by"]
        if p.get("shadow"):
            judged += f" (amplification {p['shadow']['amplification']:.2g})"
        rows.append([p["name"], str(p["knots"]), f"{p['duration_s']:.4f}"]
                    + [f"{p['state_error_end'][j]:+.3g} ({p['state_error_max'][j]:.3g})" for j in joints]
                    + [judged, "ok" if p["ok"] else "FAIL"])
    out += _table(["phase", "knots", "dur [s]"] + [f"{j} [{units[j]}]" for j in joints] + ["judged by", ""], rows)
    out += ["", "velocity error at the phase's end (max over the phase)"]
    rows = [[p["name"]] + [f"{p['velocity_error_end'][j]:+.3g} ({p['velocity_error_max'][j]:.3g})" for j in joints] for p in phases]
    out += _table(["phase"] + [f"{j}_dot [{units[j]}/s]" for j in joints], rows)
    out += ["", "one-step error: each interval re-simulated from its written first knot (max over the phase)"]
    rows = [[p["name"]] + [_g(p["one_step_error_max"][j]) for j in joints] + [_g(p["one_step_velocity_error_max"][j]) for j in joints]
            for p in phases]
    out += _table(["phase"] + [f"{j} [{units[j]}]" for j in joints] + [f"{j}_dot [{units[j]}/s]" for j in joints], rows)
    sh_rows = []
    for p in phases:
        sh = p.get("shadow")
        if not sh:
            continue
        corr = ", ".join(f"{j} {sh['correction'][j]:+.2g}" for j in joints if sh["correction"][j] != 0)
        sh_rows.append([p["name"], f"{sh['amplification']:.3g}", corr or "-", f"{sh['normalized_error']:.3g}",
                        "within tolerances" if p["judged_by"] == "shadowed" else "no"])
    if sh_rows:
        out += ["", "open-loop sensitive phases: the start within the tolerances that keeps the re-simulation closest (shadowing)"]
        out += _table(["phase", "amplification", f"start correction [{'/'.join(sorted(set(units.values())))}]",
                       "max error / tol", "shadowed"], sh_rows)
    return out


def _forces_table(phases: list) -> list[str]:
    """Per phase: the force errors, the smallest forces needed, the contact gaps, clearances and bounds."""
    rows = []
    for p in phases:
        fe = ", ".join(f"{c} {p['force_error_max_N'][c]:.3g} N ({100 * p['force_error_rel'][c]:.2g}%)" for c in p["force_error_max_N"]) or "-"
        fm = ", ".join(f"{c} {v:.4g}" for c, v in p["force_min_resim_N"].items()) or "-"
        gp = ", ".join(f"{c} {max(p['contact_gap_written_mm'][c], p['contact_gap_resim_mm'][c]):.2g}" for c in p["contact_gap_written_mm"]) or "-"
        cl = ", ".join(f"{c} {v:.3g}" for c, v in p["clearance_min_mm"].items()) or "-"
        rows.append([p["name"], fe, fm, gp, cl, f"{p['bound_violation_max']:.2g}"])
    return ["", "contact forces (re-simulated against written), geometry and bounds"] + _table(
        ["phase", "force error max (% weight)", "min force needed [N]", "contact gap [mm]", "min clearance [mm]", "bounds"], rows)


def _transition_lines(rep: dict) -> list[str]:
    """One line per smooth transition; three per impact (the strike, the law and impulses, the energy)."""
    out = []
    for it in rep["transitions"]:
        mxj = max(abs(v) for v in it["velocity_jump"].values())
        lo = ", ".join(f"{c} force {d['force_written_N']:.3g} N (the written state needs {d['force_needed_N']:.3g} N)"
                       for c, d in it.get("liftoff", {}).items())
        out.append(f"  entering {it['phase']} (knot {it['knot']}, t = {it['t']:.4f} s), no impact: velocity jump "
                   f"{mxj:.3g} mm/s|mrad/s; lift-off: {lo or '-'}")
    for it in rep["impacts"]:
        imp = ", ".join(f"{p} {v:.4g}" for p, v in it["impulses_Ns"].items())
        wr = it.get("impulses_written_Ns")
        wrs = (" (written " + ", ".join(f"{p} {v:.4g}" for p, v in wr.items()) + ")") if wr else ""
        extra = f", unproducible momentum {it['unproducible_momentum_Ns']:.3g} N s" if "unproducible_momentum_Ns" in it else ""
        out.append(f"  entering {it['phase']} (knot {it['knot']}, t = {it['t']:.4f} s): {it['touchdown']} strikes "
                   f"({it['law']}, e = {it['restitution']:g}) at {it['strike_height_mm']:+.2g} mm, approaching at "
                   f"{it['approach_velocity']:+.3f} m/s")
        lo = ", ".join(f"{c} (force before {d['force_written_N']:.3g} N, the written state needs {d['force_needed_N']:.3g} N; "
                       f"leaves at {d.get('velocity_after', float('nan')):+.3f} m/s)" for c, d in it.get("liftoff", {}).items())
        out.append(f"      v+ against the law: max {it['velocity_error_max']:.3g} mm/s|mrad/s; impulse needed [N s] "
                   f"{imp}{wrs}{extra}" + (f"; lift-off: {lo}" if lo else ""))
        out.append(f"      kinetic energy {it['kinetic_energy_before']:.4g} -> {it['kinetic_energy_after']:.4g} J "
                   f"(ground work {it['contact_work']:+.4g} J, motor work {it['motor_work']:+.4g} J)")
    return out
