"""``ollie-mb view DIR [DIR ...]``: play solved trajectories in Meshcat, live or as one HTML page
(the library: :mod:`ollie_mb.view`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError
from ..view import FORCE_SCALE, Scene, read_trajectories, serve, write_html


def _names(dirs: list[str]) -> list[str]:
    names = [Path(d).resolve().name or str(d) for d in dirs]
    if len(set(names)) < len(names):  # same folder names in different places: use the paths as given
        names = [str(d) for d in dirs]
    return names


def cmd_view(args) -> int:
    from ..view.export import check_frames, check_speed, check_start_time

    speed = check_speed(args.speed)
    if args.at is not None and not args.html:
        raise InputError("--at: only with --html (the live viewer plays from the start)")
    trajs = read_trajectories(args.dirs)
    duration = max(tr.duration for tr in trajs)
    check_start_time(args.at, duration)
    names = _names(args.dirs)
    if args.html:
        check_frames(duration, speed)
        out = Path(args.html)
        scene = Scene(trajs, overlay=args.overlay, names=names)
        write_html(scene, out, speed=speed, start_time=args.at, loop=args.loop)
        size = out.stat().st_size
        print(f"wrote {out} ({size / 1e6:.1f} MB): {len(trajs)} trajectory(ies), {scene.duration:.3f} s "
              f"played at x{speed:g}" + (f", opens paused at t = {args.at:g} s" if args.at is not None else ""))
        return 0
    return serve(trajs, speed, loop=args.loop, overlay=args.overlay, names=names, host=args.host)


def add_command(subparsers, argv: list[str] | None = None) -> None:
    """Register ``ollie-mb view`` on the CLI's subparsers."""
    v = subparsers.add_parser(
        "view", help="show a solved trajectory in Meshcat, live or as an HTML page",
        description="Play solved trajectories in a Meshcat viewer (a local server whose URL is printed; Ctrl-C to stop), "
                    "or write one self-contained HTML page with --html. Several folders are drawn side by side "
                    "(or overlaid with --overlay), each in its own tint. Contact forces are green arrows "
                    f"({FORCE_SCALE * 1000:g} mm per N); the contact phase is written above each board. "
                    "Exit 0 done (or stopped with Ctrl-C), 2 bad input.")
    v.add_argument("dirs", nargs="+", metavar="DIR", help="trajectory folder (trajectory.csv + solution.json), e.g. out/")
    v.add_argument("--speed", type=float, default=1.0, metavar="FACTOR", help="playback speed, times real time, from "
                   "0.001 to 1000 (default 1; 0.25 = slow motion); an HTML page holds at most 36000 frames")
    v.add_argument("--html", metavar="FILE", help="write a self-contained HTML animation to FILE instead of serving a live viewer")
    v.add_argument("--loop", action=argparse.BooleanOptionalAction, default=True, help="repeat the playback (default: --loop); live --no-loop plays once after a browser connects, then keeps serving")
    v.add_argument("--overlay", action="store_true", help="draw several trajectories in one place instead of side by side")
    v.add_argument("--at", type=float, metavar="SECONDS", help="with --html: open the page paused at this trajectory time "
                                                              "(s, from 0 to the trajectory's duration)")
    v.add_argument("--host", default="127.0.0.1", metavar="ADDRESS",
                   help="the address the live viewer listens on (default 127.0.0.1: this machine only; 0.0.0.0 opens "
                        "it to the network)")
    v.set_defaults(func=cmd_view)
