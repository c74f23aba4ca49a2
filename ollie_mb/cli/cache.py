"""``ollie-mb cache``: the on-disk cache of compiled NLP functions (:mod:`ollie_mb.solve.compiled`) and of
recorded verdicts (:mod:`ollie_mb.cachedir`).

``status`` lists the libraries, failed builds and builds in progress; ``clear`` removes them; ``build``
compiles the libraries of a schedule (its grid and its coarse grid) in the foreground, which a solve
otherwise starts in the background after its first run.
"""

from __future__ import annotations

import time

from .common import EXIT_CODES


def add_command(subparsers, argv: list[str] | None = None) -> None:
    """Register ``ollie-mb cache``."""
    c = subparsers.add_parser("cache", help="the on-disk cache of compiled NLP functions: status, clear, build",
                              description="IPOPT's functions of an NLP (objective, constraints, their Jacobian and "
                                          "the Hessian of the Lagrangian) compiled to a shared library, loaded by "
                                          "later solves of an NLP of the same structure in milliseconds instead of "
                                          "created from the symbolic graph (1.5-2 s for the shipped ollie). A solve "
                                          "builds a missing library in a detached background process (schedule "
                                          "field solver.cache: compiled|memory|off; solve --no-cache). The folder: "
                                          "$OLLIE_MB_CACHE (a directory, or 'off'), else $XDG_CACHE_HOME/ollie-mb, "
                                          "else ~/.cache/ollie-mb.",
                              epilog=EXIT_CODES + ".")
    c.add_argument("action", choices=["status", "clear", "build"],
                   help="status: list the libraries (size, build time), failed and running builds; clear: remove "
                        "them; build: compile the libraries of a schedule now (its grid and, with solver.start: "
                        "coarse, its coarse grid), waiting for them")
    c.add_argument("--schedule", metavar="FILE", default=None,
                   help="with build: the contact-schedule YAML (default: the shipped ollie)")
    c.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="with build: override a schedule parameter or a xacro argument (as for solve); repeatable")
    c.add_argument("--rule", choices=["euler", "trapezoidal", "hermite_simpson"],
                   help="with build: the integration rule (default: the schedule's)")
    c.set_defaults(func=cmd_cache)


def cmd_cache(args) -> int:
    from ..errors import InputError
    from ..solve import compiled

    folder = compiled.nlp_dir()
    if args.action == "status":
        st = compiled.status(folder)
        print(f"folder    {st['folder'] or '(off: OLLIE_MB_CACHE=off)'}")
        print(f"compiler  {st['compiler'] or '(none: nothing is built; solves use the symbolic graph)'}")
        for lib in st["libraries"]:
            print(f"library   {lib['key']}  {lib['nx']} variables, {lib['ng']} rows, {(lib['size'] or 0) / 1e6:.1f} MB, "
                  f"built {lib['built']} in {lib['build_s']:.1f} s")
        for f in st["failed"]:
            print(f"failed    {f['key']}: {f['why']}")
        for k in st["building"]:
            print(f"building  {k}")
        if not (st["libraries"] or st["failed"] or st["building"]):
            print("empty")
        return 0
    if folder is None:
        raise InputError("OLLIE_MB_CACHE=off: the on-disk cache is off; expected a folder (or unset for ~/.cache/ollie-mb)")
    if args.action == "clear":
        from ..cachedir import clear_verdicts

        print(f"removed {compiled.clear(folder)} files from {folder}")
        n = clear_verdicts()
        if n:
            print(f"removed {n} recorded verdicts (URDF validations) from {folder.parent / 'verdicts'}")
        return 0
    from ..schedule import load_schedule
    from ..solve import nlprecord
    from ..solve.solver import Solver
    from .common import _overrides

    sch = load_schedule(args.schedule, _overrides(args.set)).with_solver(cache="memory")  # nothing started behind
    solver = Solver.create(sch, rule=args.rule)
    grids = [g for g in (solver.coarse, solver) if g is not None]
    code = 0
    for g in grids:
        nlprecord.save(g.nlp)  # the NLP's numeric part: a solve that finds the library skips the SX build
        t0 = time.perf_counter()
        e = compiled.entry(g._key, folder)
        if e.ready():
            print(f"{g.nlp.total_knots} knots: in the cache ({e.lib})")
            continue
        print(f"{g.nlp.total_knots} knots: compiling ...", end="", flush=True)
        try:
            path = compiled.build_now(g.function(None), g._key, folder)
        except Exception as exc:  # a compiler's failure: reported, the other grid still tried
            print(f" failed: {exc} (log: {e.log})")
            code = 1
            continue
        print(f" done ({time.perf_counter() - t0:.1f} s): {path}")
    return code
