"""What the viewer draws, and where everything is at a time ``t``.

A :class:`Scene` holds, for each trajectory, the model's visual geometry (built
by Pinocchio from the same URDF text the solve used), the contact points whose
forces are drawn as arrows, and the phase labels.  :meth:`Scene.setup` sends the
static objects to a Meshcat visualizer (a live one or the recording window of
:mod:`.export`); :meth:`Scene.items` lists the poses, arrow lengths and label
visibilities at one trajectory time, for the live player and the static
animation alike.

Drawing conventions (SI units, Meshcat world = URDF world, z up):

- every link with a visual is a node whose transform is its joint's placement;
  the visuals are its children at their URDF origins, in their URDF colours;
- several trajectories are drawn in lanes side by side along x (``LANE_GAP`` m
  between their extents), or all in one place with ``overlay``; with more than
  one, each board is tinted with its own colour (``TINTS``);
- a contact force is a vertical green arrow from the contact point on the
  ground (the schedule point's frame, lowered by the point's contact height)
  upward, ``FORCE_SCALE`` metres per newton: 1000 N draws 0.5 m; forces under
  ``FORCE_MIN`` N are hidden;
- the deck casts a flat shadow straight below it (its projection on the
  ground), so that the board's height reads from any angle;
- the phase name floats above each lane as a text label (``1: flight`` with
  several trajectories);
- the whole scene is shifted so that the middle of the motion sits at the
  world origin, the point the Meshcat camera orbits (meshcat 0.3.2's viewer
  cannot move its orbit target), and the camera is placed to frame it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .shapes import (
    Y_TO_Z,
    color_hex,
    color_int,
    meshcat_geometry,
    rot_x,
    rot_z,
    text_label,
    tinted,
    translation,
)
from .sources import default_names, model_for, points_for, surfaces_for

FORCE_SCALE = 0.5e-3  # m of arrow per N of contact force (1000 N -> 0.5 m)
FORCE_MIN = 1.0  # N: smaller forces are not drawn
LANE_GAP = 0.4  # m between the x extents of side-by-side trajectories
LABEL_SPACING = 0.2  # m between stacked phase labels (--overlay)
ROOT = "ollie"  # Meshcat path of everything this module draws (under /meshcat)
ARROW_COLOR = 0x1FA31F
GROUND_COLOR = 0xC9C6BC
GROUND_OPACITY = 0.6  # the ground is translucent: what is below z = 0 shows through
GRID_COLOR = 0x8F8C84
SHADOW_COLOR = 0x3A3833
TINTS = [  # RGB in [0, 1]; trajectory i of several is tinted with TINTS[i % len]
    (1.00, 0.55, 0.00),  # orange
    (0.55, 0.25, 0.90),  # violet
    (0.00, 0.65, 0.90),  # sky blue
    (0.90, 0.20, 0.55),  # magenta
    (0.55, 0.45, 0.20),  # brown
    (0.45, 0.45, 0.45),  # grey
]
CAMERA_FOV = 40.0  # deg, vertical
CAMERA_AZIMUTH = 20.0  # deg: the camera looks from -y (the model's side), turned this much toward +x
CAMERA_ELEVATION = 6.0  # deg above the horizontal


def _segment(t: np.ndarray, time: float) -> tuple[int, float]:
    """Knot ``k`` and fraction ``s`` of ``time`` in ``[t_k, t_k+1]``; after an impact (two knots at one time) the later knot."""
    n = len(t)
    k = int(np.searchsorted(t, time, side="right") - 1)
    k = min(max(k, 0), n - 1)
    if k == n - 1:
        return k, 0.0
    h = t[k + 1] - t[k]
    return k, (0.0 if h <= 0 else float(np.clip((time - t[k]) / h, 0.0, 1.0)))


# ----------------------------------------------------------------------------- meshcat objects


@dataclass
class _Lane:
    """One trajectory as drawn: its model, geometry, points, offset, colours and labels."""

    traj: object
    model: object
    name: str
    index: int
    tint: tuple | None
    points: dict  # point -> (frame id, contact height)
    visuals: list = field(default_factory=list)  # (joint id, joint node name, GeometryObject)
    joint_nodes: dict = field(default_factory=dict)  # joint id -> node name
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    phases: list = field(default_factory=list)  # phase names in order
    phase_starts: list = field(default_factory=list)  # their start times, relative to the trajectory's first knot
    qmap: list = field(default_factory=list)  # model q index of each trajectory joint column
    # point -> (unit normal, radius m, tangents 3 x m) of a contact that is not a frictionless point on flat
    # ground: its arrow is the whole force (normal and tangential), from the point where it touches
    surfaces: dict = field(default_factory=dict)

    def __post_init__(self):
        import pinocchio as pin

        from ..resources import package_dirs

        m = self.model.pinocchio
        self.data = m.createData()
        try:
            self.geom = pin.buildGeomFromUrdfString(m, self.model.urdf, pin.GeometryType.VISUAL, package_dirs=package_dirs(self.model.path))
        except Exception as exc:  # pinocchio raises plain exceptions for unreadable visuals
            raise InputError(f"{self.model.path}: Pinocchio could not build the visual geometry: {exc}") from None
        for g in self.geom.geometryObjects:
            j = int(g.parentJoint)
            self.joint_nodes.setdefault(j, _node_name(m.names[j]) if j > 0 else "world")
            self.visuals.append((j, self.joint_nodes[j], g))
        missing = [j for j in self.traj.joints if j not in self.model.joint_names]
        if missing:
            raise InputError(f"trajectory joints {', '.join(missing)} are not joints of the model {self.model.path} "
                             f"(its joints: {', '.join(self.model.joint_names)})")
        self.qmap = [self.model.joint_index(j) for j in self.traj.joints]
        self.shadow = _deck_outline(self)
        self.phases = self.traj.phase_names
        t0 = float(self.traj.t[0])
        self.phase_starts = [self.traj.phase_start_time(p) - t0 for p in self.phases]

    @property
    def duration(self) -> float:
        return self.traj.duration

    @property
    def path(self) -> str:
        return f"{ROOT}/traj{self.index}"

    def q_at(self, t: float) -> np.ndarray:
        q, _ = self.traj.state(float(self.traj.t[0]) + t)
        full = np.zeros(self.model.nq)
        full[self.qmap] = q
        return full

    def force_at(self, point: str, t: float) -> float:
        f = self.traj.forces[point]
        k, s = _segment(self.traj.t, float(self.traj.t[0]) + t)
        return float(f[k] if s == 0.0 else (1 - s) * f[k] + s * f[k + 1])

    def force_vector_at(self, point: str, t: float, R=None) -> np.ndarray:
        """The contact's whole force (N, world): its normal force along the surface's normal plus its
        tangential force along the surface's tangents (friction.csv), interpolated as :meth:`force_at`; ``R``
        turns a body's surface directions (its axes) into the world's."""
        n, _, T, _ = self.surfaces[point]
        if R is not None:
            n, T = R @ n, R @ T
        f = n * self.force_at(point, t)
        ft = getattr(self.traj, "tangential", {}).get(point)
        if ft is not None and T.shape[1] == ft.shape[1]:
            k, s = _segment(self.traj.t, float(self.traj.t[0]) + t)
            row = ft[k] if s == 0.0 else (1 - s) * ft[k] + s * ft[k + 1]
            f = f + T @ row
        return f

    def phase_at(self, t: float) -> int:
        k, _ = _segment(self.traj.t, float(self.traj.t[0]) + t)
        return self.phases.index(self.traj.phase[k])

    def kinematics(self, t: float):
        import pinocchio as pin

        m = self.model.pinocchio
        pin.forwardKinematics(m, self.data, self.q_at(t))
        pin.updateFramePlacements(m, self.data)
        return self.data

    def color(self, rgba) -> tuple:
        rgb = tuple(float(c) for c in rgba[:3])
        return rgb if self.tint is None else tinted(rgb, self.tint)


def _node_name(name: str) -> str:
    return "".join(c if c.isalnum() or c in "_-." else "_" for c in name) or "_"


# ----------------------------------------------------------------------------- the scene
class Scene:
    """The drawing of one or several trajectories (see the module docstring for the conventions).

    ``schedule`` (a :class:`~ollie_mb.schedule.Schedule`) gives the contact
    points' frames; without it each trajectory's ``solution.json`` names the
    schedule file, which is read for them.  ``names`` label the trajectories
    (default: their requested jump heights, else their numbers).
    """

    def __init__(self, trajs, schedule=None, overlay: bool = False, names: list[str] | None = None):
        trajs = list(trajs)
        if not trajs:
            raise InputError("no trajectory to show")
        self.overlay = bool(overlay)
        multi = len(trajs) > 1
        names = list(names) if names is not None else default_names(trajs)
        models: dict = {}
        self.lanes: list[_Lane] = []
        for i, tr in enumerate(trajs):
            model = model_for(tr, schedule, models)
            points = points_for(tr, model, schedule)
            tint = TINTS[i % len(TINTS)] if multi else None
            self.lanes.append(_Lane(traj=tr, model=model, name=names[i] if i < len(names) else f"#{i + 1}",
                                    index=i, tint=tint, points=points, surfaces=surfaces_for(tr, points)))
        self.duration = max(l.duration for l in self.lanes)
        self._layout()

    # --- layout ---------------------------------------------------------------
    def _extent(self, lane: _Lane):
        """Bounding box (world, before offsets) of the lane's visuals over its motion, sampled at 30 Hz."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        n = max(2, int(math.ceil(lane.duration * 30)) + 1)
        for t in np.linspace(0.0, lane.duration, n):
            data = lane.kinematics(t)
            for j, _, g in lane.visuals:
                p = (data.oMi[j] * g.placement).translation
                lo, hi = np.minimum(lo, p), np.maximum(hi, p)
            for fid, height in lane.points.values():
                p = data.oMf[fid].translation
                lo, hi = np.minimum(lo, p), np.maximum(hi, p)
        pad = 0.15  # visuals' own size (the rider sphere, the deck's half length beyond its CoM is counted below)
        return lo - pad, hi + pad

    def _layout(self):
        exts = [self._extent(l) for l in self.lanes]
        width = max(hi[0] - lo[0] for lo, hi in exts) + 0.2  # + the nose and tail beyond their boxes' centres
        x = 0.0
        for lane, (lo, hi) in zip(self.lanes, exts):
            if self.overlay:
                lane.offset = np.zeros(3)
            else:
                lane.offset = np.array([x - lo[0], 0.0, 0.0])
                x += width + LANE_GAP
        los = np.array([lo + l.offset for l, (lo, _) in zip(self.lanes, exts)])
        his = np.array([hi + l.offset for l, (_, hi) in zip(self.lanes, exts)])
        lo, hi = los.min(axis=0), his.max(axis=0)
        lo[0] -= 0.25
        hi[0] += 0.25
        lo[2] = min(lo[2], 0.0)
        self.top = float(hi[2])  # highest point reached
        self.label_z = self.top + 0.12
        self.label_size = 1.0
        n_labels = len(self.lanes) if self.overlay else 1
        top = self.label_z + LABEL_SPACING * (n_labels - 1) + 0.12
        self.bounds = (lo, np.array([hi[0], hi[1], top]))
        self.center = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (0.0 + top) / 2])
        self.lane_x = [float(np.mean([lo_[0], hi_[0]]) + l.offset[0]) for l, (lo_, hi_) in zip(self.lanes, exts)]

    def camera_position(self, aspect: float = 4 / 3) -> np.ndarray:
        """Camera position in the world, relative to the view centre (the orbit target)."""
        lo, hi = self.bounds
        half_h = max((hi[2] - lo[2]) / 2, 0.6) * 1.12
        half_w = max((hi[0] - lo[0]) / 2, 0.8) * 1.08
        tan = math.tan(math.radians(CAMERA_FOV / 2))
        dist = max(half_h / tan, half_w / (tan * aspect)) + (hi[1] - lo[1]) / 2
        az, el = math.radians(CAMERA_AZIMUTH), math.radians(CAMERA_ELEVATION)
        return dist * np.array([math.cos(el) * math.sin(az), -math.cos(el) * math.cos(az), math.sin(el)])

    # --- static objects ---------------------------------------------------------
    def setup(self, vis) -> None:
        """Send the ground, the boards, the arrows, the labels and the camera to ``vis`` (a meshcat Visualizer)."""
        import meshcat.geometry as mg

        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        # the viewer's gradient background is a texture that software WebGL renders black: show the page instead
        vis["/Background"].set_property("visible", False)
        vis["/Cameras/default/rotated/<object>"].set_property("fov", CAMERA_FOV)
        c = self.camera_position()
        vis["/Cameras/default/rotated/<object>"].set_property("position", [float(c[0]), float(c[2]), float(-c[1])])
        root = vis[ROOT]
        root.delete()
        root.set_transform(translation(-self.center))
        self._ground(root, mg)
        for lane in self.lanes:
            node = vis[lane.path]
            node.set_transform(translation(lane.offset))
            for j, jname, g in lane.visuals:
                rgba = np.asarray(g.meshColor, float)
                col = lane.color(rgba)
                mat = mg.MeshPhongMaterial(color=color_int(col), opacity=float(rgba[3]) if len(rgba) > 3 else 1.0)
                for k, (geo, local) in enumerate(meshcat_geometry(g, mg)):
                    gnode = node[f"links/{jname}/{_node_name(g.name)}" + (f"_{k}" if k else "")]
                    gnode.set_object(geo, mat)
                    gnode.set_transform(g.placement.homogeneous @ local)
            if lane.shadow is not None:
                size = lane.shadow[1]
                node["shadow/body"].set_object(mg.Box([float(size[0]), float(size[1]), 0.001]),
                                          mg.MeshBasicMaterial(color=SHADOW_COLOR, opacity=0.45, transparent=True))
            for p in lane.points:
                arrow = node[f"force/{_node_name(p)}"]
                arrow["shaft/body"].set_object(mg.Cylinder(1.0, 0.012), mg.MeshPhongMaterial(color=ARROW_COLOR))
                arrow["shaft/body"].set_transform(translation([0, 0, 0.5]) @ Y_TO_Z)
                arrow["head/body"].set_object(mg.Cylinder(0.07, radiusTop=0.0, radiusBottom=0.032), mg.MeshPhongMaterial(color=ARROW_COLOR))
                arrow["head/body"].set_transform(translation([0, 0, 0.035]) @ Y_TO_Z)
            for k, ph in enumerate(lane.phases):
                text = f"{lane.index + 1}: {ph}" if len(self.lanes) > 1 else ph
                lab = node[f"label/{k}"]
                lab.set_object(text_label(text, self.label_size))
                z = self.label_z + (LABEL_SPACING * lane.index if self.overlay else 0.0)
                lab.set_transform(translation([self.lane_x[lane.index] - lane.offset[0], 0.0, z]) @ rot_x(math.pi / 2))

    def _ground(self, root, mg) -> None:
        lo, hi = self.bounds
        x0, x1 = lo[0] - 1.5, hi[0] + 1.5
        y0, y1 = lo[1] - 1.5, hi[1] + 1.5
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        size = 40.0 + max(x1 - x0, y1 - y0)  # reaches (nearly) the horizon
        # translucent: a model that hangs below z = 0 (a pendulum, an arm) stays visible through it
        root["ground"].set_object(mg.Box([size, size, 0.02]), mg.MeshLambertMaterial(color=GROUND_COLOR, opacity=GROUND_OPACITY,
                                                                                     transparent=True, depthWrite=False))
        root["ground"].set_transform(translation([cx, cy, -0.0115]))
        step = 0.25
        pts = []
        for x in np.arange(math.floor(x0 / step) * step, x1 + 1e-9, step):
            pts += [[x, y0, 0.0005], [x, y1, 0.0005]]
        for y in np.arange(math.floor(y0 / step) * step, y1 + 1e-9, step):
            pts += [[x0, y, 0.0005], [x1, y, 0.0005]]
        root["grid"].set_object(mg.LineSegments(mg.PointsGeometry(np.array(pts, np.float32).T),
                                                mg.LineBasicMaterial(color=GRID_COLOR)))

    # --- state at a time ----------------------------------------------------------
    def items(self, t: float) -> list[tuple[str, str, object]]:
        """What changes with time, at trajectory time ``t`` (s from each trajectory's start).

        A list of ``(path, kind, value)``: ``kind`` is ``transform`` (4x4),
        ``position`` or ``scale`` (3 floats) or ``visible`` (bool).  A trajectory
        shorter than ``t`` holds its final state.
        """
        out = []
        for lane in self.lanes:
            tt = min(max(t, 0.0), lane.duration)
            data = lane.kinematics(tt)
            for j, jname in lane.joint_nodes.items():
                out.append((f"{lane.path}/links/{jname}", "transform", data.oMi[j].homogeneous.copy()))
            for p, (fid, height) in lane.points.items():
                if p in lane.surfaces and p in lane.traj.forces:  # a tilted surface, a rolling disc, friction
                    out += _arrow_items(lane, p, fid, height, data, tt)
                    continue
                f = lane.force_at(p, tt) if p in lane.traj.forces else 0.0
                length = max(f, 0.0) * FORCE_SCALE
                base = data.oMf[fid].translation.copy()
                base[2] -= height
                path = f"{lane.path}/force/{_node_name(p)}"
                out.append((path, "position", [float(v) for v in base]))
                out.append((path, "visible", bool(f >= FORCE_MIN)))
                out.append((f"{path}/shaft", "scale", [1.0, 1.0, float(max(length, 1e-4))]))
                out.append((f"{path}/head", "position", [0.0, 0.0, float(length)]))
            if lane.shadow is not None:  # the deck's shadow straight below it: shows how high the board is
                joint, _, local = lane.shadow
                m = data.oMi[joint].homogeneous @ local
                yaw = math.atan2(m[1, 0], m[0, 0])
                out.append((f"{lane.path}/shadow", "transform", translation([m[0, 3], m[1, 3], 0.0008]) @ rot_z(yaw)))
                # the stretch goes on a child: a transform sent to the node itself resets its scale
                out.append((f"{lane.path}/shadow/body", "scale", [float(max(math.hypot(m[0, 0], m[1, 0]), 0.05)), 1.0, 1.0]))
            k = lane.phase_at(tt)
            for i in range(len(lane.phases)):
                out.append((f"{lane.path}/label/{i}", "visible", i == k))
        return out

    def phase_table(self) -> list[dict]:
        """Per trajectory: name, colour (hex), duration and ``[start time, phase]`` pairs (for the page's overlay)."""
        rows = []
        for lane in self.lanes:
            deck = _deck_rgb(lane)
            rows.append({"name": lane.name, "color": color_hex(lane.color(deck) if deck is not None else (lane.tint or (0.8, 0.16, 0.1))),
                         "duration": lane.duration,
                         "phases": [[float(s), p] for s, p in zip(lane.phase_starts, lane.phases)]})
        return rows


def _deck(lane: _Lane):
    """The biggest box visual (the deck on the skateboard), or None."""
    best, size = None, -1.0
    for _, _, g in lane.visuals:
        hs = getattr(g.geometry, "halfSide", None)
        if type(g.geometry).__name__ == "Box" and hs is not None and float(np.prod(hs)) > size:
            best, size = g, float(np.prod(hs))
    return best


def _deck_outline(lane: _Lane):
    """(joint id, (length, width), 4x4 centre in the joint frame) of the deck with the boxes in line with it, or None.

    The deck is the biggest box; the unrotated boxes beside it on the same joint at its height (the skateboard's
    tail and nose) lengthen it.
    """
    deck = _deck(lane)
    if deck is None:
        return None
    j = int(deck.parentJoint)
    c = np.asarray(deck.placement.translation, float)
    hs = np.asarray(deck.geometry.halfSide, float)
    lo, hi = c[0] - hs[0], c[0] + hs[0]
    for jj, _, g in lane.visuals:
        if jj != j or type(g.geometry).__name__ != "Box" or not np.allclose(g.placement.rotation, np.eye(3)):
            continue
        p, h = np.asarray(g.placement.translation, float), np.asarray(g.geometry.halfSide, float)
        if abs(p[2] - c[2]) <= hs[2] + 1e-9 and abs(p[1] - c[1]) <= hs[1]:
            lo, hi = min(lo, p[0] - h[0]), max(hi, p[0] + h[0])
    local = deck.placement.homogeneous.copy()
    local[:3, 3] = c + np.array([(lo + hi) / 2 - c[0], 0.0, 0.0])  # along the joint's x, where the boxes were measured
    return j, (hi - lo, 2 * hs[1]), local


def _deck_rgb(lane: _Lane):
    """The colour of the deck, to label the trajectory with."""
    g = _deck(lane)
    return None if g is None else np.asarray(g.meshColor, float)


def _arrow_items(lane, p, fid, height, data, tt) -> list:
    """The arrow of contact ``p``'s whole force: from where the point touches (its frame less a rolling disc's
    radius along the normal, then lowered by its surface's height along the normal, as the vertical arrows
    are by theirs) along the force, ``FORCE_SCALE`` m per N."""
    n, radius, _, body = lane.surfaces[p]
    R = None
    if body is not None:  # on a body's plane: the point itself touches it; its directions turn with the body
        R = data.oMf[lane.model.pinocchio.getFrameId(body)].rotation
        n, height = R @ n, 0.0
    f = lane.force_vector_at(p, tt, R)
    size = float(np.linalg.norm(f))
    base = data.oMf[fid].translation.copy() - (radius + height) * n
    import pinocchio as pin

    # the rotation taking the arrow's own z axis to the force
    R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), f / size if size > 0 else n).matrix()
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, base
    length = size * FORCE_SCALE
    path = f"{lane.path}/force/{_node_name(p)}"
    return [(path, "transform", M), (path, "visible", bool(size >= FORCE_MIN)),
            (f"{path}/shaft", "scale", [1.0, 1.0, float(max(length, 1e-4))]),
            (f"{path}/head", "position", [0.0, 0.0, float(length)])]
