"""The figures of a sweep (PNG, headless matplotlib), from the points' rows and folders.

- one parameter: ``family_JOINT.png`` (each plotted joint against time for
  every solved value) and ``report_NAME.png`` (each report figure of the
  schedule against the value; values not solved marked on the axis);
- two parameters on a cartesian grid: ``map_NAME.png``, a heat map of a report
  figure over the grid (first parameter across, second up); a point not
  solved is a hatched grey cell with a cross, and every cell is written with
  its value;
- more parameters, or ``--zip``: the report figures against the point's number.

Each figure names what it shows; a report figure taken at a knot (``at:
middle``, the idealisation of the peak by the middle knot) says so in its title.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from .values import format_value, is_number


def solved_trajectories(items):
    """(item, trajectory) of each point that solved, its folder readable; the legend's label in ``info``."""
    from ..trajectory import Trajectory

    trajs = []
    for it in items:
        if not it.success:
            continue
        try:
            tr = Trajectory.read(it.folder)
        except InputError:
            continue
        tr.info = dict(tr.info)
        for k, v in it.point.items():
            tr.info[k] = v
        tr.info["_point"] = it.label
        trajs.append((it, tr))
    return trajs


def figures(items, params, joints, out: Path, sch, maps, zipped=False) -> list[Path]:
    """Write the sweep's figures into ``out``; their paths."""
    paths = []
    if len(params) == 1:
        paths += _families(items, params[0], joints, out, sch)
    if len(params) == 2 and not zipped:
        for name in maps:
            p = _map(items, params, name, out, sch)
            if p is not None:
                paths.append(p)
    else:
        for name in maps:
            p = _report_line(items, params, name, out, sch)
            if p is not None:
                paths.append(p)
    return paths


def _what(sch, name: str) -> tuple[str, str]:
    """A report figure in words and its unit, as the schedule's ``figures`` declare them (else derived):
    ``("apex (y at the middle knot, which stands in for the peak)", "m")``."""
    from ..schedule_report import figures_record

    f = figures_record(sch.spec, sch.model).get(name)
    if f is None or f["kind"] != "report":
        return name, ""
    return f"{name} ({f['description']})", f["unit"]


FLAT_REL = 1e-6  # a mapped figure this close to one value everywhere is drawn flat (IPOPT's noise is not colour)


def _axis_label(sch, name: str) -> str:
    """A swept parameter's axis label with its unit: the schedule's ``figures`` declare it, else the xacro's
    ``<ollie:range unit>`` (``L (m)``); the name alone when neither says."""
    from ..model import argument_ranges, is_xacro
    from ..schedule_report import figures_record

    f = figures_record(sch.spec, sch.model).get(name) or {}
    unit = f.get("unit") or ""
    if not unit and is_xacro(sch.model.path):
        unit = (argument_ranges(sch.model.path).get(name) or {}).get("unit", "")
    return f"{name} ({unit})" if unit else name


def _value(row, name):
    v = (row or {}).get(f"report:{name}")
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def _save(fig, plt, path: Path) -> Path:
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)
    return path


def _map(items, params, name, out: Path, sch) -> Path | None:
    """Heat map of report figure ``name`` over a 2-D grid; failures hatched and crossed."""
    import numpy as np

    from ..plots import pyplot

    plt = pyplot()
    px, py = params
    xs = list(dict.fromkeys(it.point[px] for it in items))
    ys = list(dict.fromkeys(it.point[py] for it in items))
    Z = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros_like(Z, dtype=bool)
    for it in items:
        i, j = ys.index(it.point[py]), xs.index(it.point[px])
        v = _value(it.row, name)
        if it.success and v is not None:
            Z[i, j] = v
        else:
            failed[i, j] = True
    path = out / f"map_{name}.png"
    if np.all(np.isnan(Z)):
        path.unlink(missing_ok=True)
        return None
    fig, ax = plt.subplots(figsize=(1.2 * len(xs) + 3.0, 0.9 * len(ys) + 2.4))
    lo, hi = np.nanmin(Z), np.nanmax(Z)
    flat = hi - lo <= FLAT_REL * max(abs(hi), abs(lo), 1e-300)  # one value to solver precision: no colours of noise
    norm = dict(vmin=lo - 1.0, vmax=hi + 1.0) if flat else {}
    im = ax.imshow(np.ma.masked_invalid(Z), origin="lower", cmap="viridis", aspect="auto", **norm)
    what, unit = _what(sch, name)
    cb = fig.colorbar(im, ax=ax)
    cb.set_label(f"{name} ({unit})" if unit else name)
    cb.formatter.set_useOffset(False)  # values as they are, not an offset drawn over the title
    cb.update_ticks()
    for i in range(len(ys)):
        for j in range(len(xs)):
            if failed[i, j]:
                ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="#dddddd", edgecolor="#888888",
                                           hatch="///", lw=0.5))
                ax.plot(j, i, marker="x", color="#b00020", ms=12, mew=2)
            else:
                bright = (Z[i, j] - lo) / (hi - lo) > 0.6 if hi > lo else False
                ax.text(j, i, f"{Z[i, j]:.4g}", ha="center", va="center", fontsize=8,
                        color="black" if bright else "white")
    ax.set_xticks(range(len(xs)), [format_value(v) for v in xs])
    ax.set_yticks(range(len(ys)), [format_value(v) for v in ys])
    ax.set_xlabel(_axis_label(sch, px))
    ax.set_ylabel(_axis_label(sch, py))
    n_fail = int(failed.sum())
    title = f"{sch.spec.name}: {what}"
    if flat:
        title += f"\nthe same at every solved point to {FLAT_REL:g} relative: {format_value(float(lo))} {unit}".rstrip()
    if n_fail:
        title += f"\n{n_fail} of {failed.size} point(s) not solved (hatched, x)"
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, plt, path)


def _report_line(items, params, name, out: Path, sch) -> Path | None:
    """Report figure ``name`` against the value (one parameter) or the point's number; failures marked."""
    from ..plots import pyplot

    plt = pyplot()
    one = len(params) == 1 and all(is_number(it.point[params[0]]) for it in items)
    xs = [float(it.point[params[0]]) if one else it.index for it in items]
    ok = [(x, _value(it.row, name)) for x, it in zip(xs, items) if it.success and _value(it.row, name) is not None]
    bad = [x for x, it in zip(xs, items) if not it.success]
    path = out / f"report_{name}.png"
    if not ok:
        path.unlink(missing_ok=True)
        return None
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot([x for x, _ in ok], [v for _, v in ok], "o-", label="solved")
    if bad:
        lo = min(v for _, v in ok)
        ax.plot(bad, [lo] * len(bad), "x", color="#b00020", ms=9, mew=2, label="not solved")
        ax.legend()
    ax.set_xlabel(_axis_label(sch, params[0]) if one else "point (row of summary.csv)")
    what, unit = _what(sch, name)
    ax.set_ylabel(f"{name} ({unit})" if unit else name)
    ax.ticklabel_format(axis="both", useOffset=False)
    ax.set_title(f"{sch.spec.name}: {what}", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, plt, path)


def _families(items, param, joints, out: Path, sch) -> list[Path]:
    from ..plots import plot_family
    from .values import joint_unit

    solved = solved_trajectories(items)
    paths = []
    for j in joints:
        path = out / f"family_{j}.png"
        if not solved:
            path.unlink(missing_ok=True)
            continue
        unit = joint_unit(sch.model, j)
        n_fail = sum(not it.success for it in items)
        # plot_family marks the times the schedule's figures declare mark: true (a dotted line per curve)
        marked = [n for n, f in sch.spec.figures.items() if f.mark]
        title = (f"{sch.spec.name}: {j} against time for each {param} (dotted: the reported {', '.join(marked)} time)"
                 if marked and any(n in (tr.info.get("report") or {}) for _, tr in solved for n in marked)
                 else f"{sch.spec.name}: {j} against time for each {param}")
        if n_fail:
            title += f"\n{n_fail} value(s) not solved, not shown: " + ", ".join(
                format_value(it.value) for it in items if not it.success)
        tmp = out / f".family_{j}.tmp.png"
        plot_family([tr for _, tr in solved], j, tmp, unit, label_key=param, title=title)
        tmp.replace(path)
        paths.append(path)
    return paths


__all__ = ["figures", "solved_trajectories"]
