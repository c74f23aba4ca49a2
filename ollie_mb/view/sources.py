"""What a trajectory says about what to draw: the model it was solved on, its contact points' frames and
heights, their surfaces, the names of several trajectories side by side."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..errors import InputError, OllieError


def default_names(trajs) -> list[str]:
    """``h = 0.3 m`` by the first requested figure of each (its ``symbol`` from the schedule's ``figures``),
    when that tells the trajectories apart; else ``#1, #2, ...``."""
    from ..schedule_report import requested_values

    firsts = [next(iter(requested_values(tr.info)), None) for tr in trajs]
    if all(f is not None for f in firsts) and len({(n, v) for n, _, v in firsts}) == len(firsts):
        return [f"{f.get('symbol') or n} = {v:g} {f['unit']}".rstrip() for n, f, v in firsts]
    return [f"#{i + 1}" for i in range(len(trajs))]


def model_for(traj, schedule, cache: dict):
    """The model a trajectory was solved on: the schedule's, else the one named in its solution.json."""
    from ..model import load_model
    from ..resources import find_model_file

    info = traj.info.get("model") or {}
    if schedule is not None and (not info.get("path") or Path(info["path"]) == Path(schedule.model.path)):
        return schedule.model
    path = info.get("path")
    if not path:
        raise InputError("solution.json has no model.path: cannot tell which model to draw")
    args = {k: v for k, v in (info.get("args") or {}).items()}
    found = find_model_file(path) or find_model_file(Path(path).name)
    if found is None:
        raise InputError(f"the model file the trajectory was solved on is gone: {path}")
    key = (str(found), repr(sorted(args.items())))
    if key not in cache:
        from ..model import is_xacro

        design = (traj.info.get("design") or {}).get("values")
        if design and not is_xacro(found):
            # a plain URDF's design variables are numbers in the file, not arguments: the model as the schedule
            # that solved it loads it, at the solution's design (as verify and track do)
            from ..design import model_at

            cache[key] = model_at(traj.load_schedule().model, design)
        else:
            cache[key] = load_model(found, args)
    return cache[key]


def surfaces_for(traj, points: dict) -> dict:
    """``{point: (normal, radius, tangents, surface frame or None)}`` of the contacts ``solution.json`` records under ``surfaces`` (a
    tilted surface, a rolling disc or friction); the others are drawn as vertical arrows."""
    out = {}
    for p, rec in ((traj.info or {}).get("surfaces") or {}).items():
        if p in points:
            n = np.asarray(rec.get("normal", (0.0, 0.0, 1.0)), float)
            T = np.asarray(rec.get("tangents") or np.zeros((0, 3)), float).reshape(-1, 3).T
            # (a contact between bodies: its directions are in its surface frame's axes, and turn with it)
            out[p] = (n / np.linalg.norm(n), float(rec.get("radius", 0.0) or 0.0), T, rec.get("surface_frame"))
    return out


def points_for(traj, model, schedule) -> dict:
    """Contact point -> (frame id, contact height) for the trajectory's force columns, from the schedule."""
    spec_points = None
    if schedule is not None:
        spec_points = schedule.spec.points
    else:
        path = (traj.info.get("schedule") or {}).get("path")
        if path and Path(path).is_file():
            from ..schedule import load_schedule

            over = {k: v for k, v in model.args.items()}
            try:
                spec_points = load_schedule(path, over).spec.points
            except OllieError as exc:
                print(f"ollie-mb view: warning: cannot read the schedule {path} for the contact frames: "
                      f"{str(exc).splitlines()[0]}", file=sys.stderr)
    m = model.pinocchio
    out = {}
    for p in traj.forces:
        frame, height = (None, 0.0)
        recorded = ((traj.info or {}).get("surfaces") or {}).get(p) or {}
        if spec_points is not None and p in spec_points:
            frame, height = spec_points[p].frame, float(spec_points[p].height)
        elif recorded.get("frame"):  # a problem built in Python: solution.json names its frame and surface
            frame, height = recorded["frame"], float(recorded.get("height", 0.0))
        elif m.existFrame(p):
            frame = p
        if frame is None or not m.existFrame(frame):
            print(f"ollie-mb view: warning: no frame for the force of point '{p}'; its arrow is not drawn", file=sys.stderr)
            continue
        out[p] = (m.getFrameId(frame), height)
    return out
