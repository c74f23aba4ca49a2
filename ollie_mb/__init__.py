"""ollie-mb: optimal hybrid trajectories from a URDF model and a contact schedule.

The Python API in a dozen lines (the same path the ``ollie-mb`` command takes)::

    import ollie_mb as om

    schedule = om.load_schedule()                      # the shipped ollie; or a path, overrides={"jump_height": 0.35}
    traj = om.solve(schedule)                          # build the NLP, run IPOPT; a failure is a result
    # om.solve(schedule, verbose=True, progress=print, ipopt={"tol": 1e-10}, max_iter=200): IPOPT's log and options
    print(traj.success, traj.info["status"], traj.info["objective"])
    report = om.verify(traj)                           # independent re-simulation against traj.problem (numeric Pinocchio, SciPy)
    print(report.verdict)                              # report.format(): the text; report.to_json(): verify.json
    print(om.summary(traj))                            # what ollie-mb solve prints; om.plot(traj, "t.png"): its figure
    traj.state(1.2)["theta"], traj.info["history"]     # named state at t = 1.2 s; IPOPT's iterations
    traj.write("out")                                  # trajectory.csv, solution.json, effort.csv (MODEL.md)
    om.write_html([traj], "ollie.html", schedule=schedule)   # a self-contained Meshcat page

A problem can also be built in Python, without a schedule file:
``om.problem.HybridProblem(model=om.load_model(path), phases=(...), ...)`` (or
``schedule.to_problem()`` and ``.replace(...)``); ``om.solve`` takes either.
``load_model`` loads a URDF or xacro (with argument overrides) on its own;
``Trajectory.read(folder)`` reads a written result back.  Names are imported on
first use, so ``import ollie_mb`` stays cheap (the compiled Pinocchio/CasADi
bridge loads only when a symbolic model is needed).
"""

from __future__ import annotations

import importlib

__all__ = ["load_model", "load_schedule", "solve", "Solver", "verify", "summary", "plot", "Trajectory", "write_html",
           "InputError",
           "ScheduleError", "ModelError", "HybridProblem", "problem"]

# public name -> (module, attribute)
_EXPORTS = {
    "load_model": ("ollie_mb.model", "load_model"),
    "load_schedule": ("ollie_mb.schedule", "load_schedule"),
    "solve": ("ollie_mb.solve", "solve"),
    "Solver": ("ollie_mb.solve", "Solver"),
    "verify": ("ollie_mb.verify", "verify_trajectory"),
    "summary": ("ollie_mb.solve.summary", "summary"),
    "plot": ("ollie_mb.plots", "plot_trajectory"),
    "Trajectory": ("ollie_mb.trajectory", "Trajectory"),
    "write_html": ("ollie_mb.view.export", "write_html"),
    "InputError": ("ollie_mb.errors", "InputError"),
    "ScheduleError": ("ollie_mb.errors", "ScheduleError"),
    "ModelError": ("ollie_mb.errors", "ModelError"),
    "HybridProblem": ("ollie_mb.problem", "HybridProblem"),
    "problem": ("ollie_mb.problem", None),  # the module: Phase, Contact, Event, Impact, Term, ... (a problem in Python)
}


def __getattr__(name: str):
    try:
        module, attr = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'ollie_mb' has no attribute {name!r}") from None
    value = importlib.import_module(module)
    value = value if attr is None else getattr(value, attr)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
