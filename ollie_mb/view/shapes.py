"""Meshcat's side of the model's geometry: Pinocchio's visual shapes as Meshcat geometry (meshes, a Collada
mesh as STL), the ground plane, text labels, colours and the transforms the scene uses (4 x 4, m)."""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np

TINT_WEIGHT = 0.55  # share of the tint in a tinted colour


def rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    m = np.eye(4)
    m[1:3, 1:3] = [[c, -s], [s, c]]
    return m


def rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    return m


def translation(p) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = p
    return m


Y_TO_Z = rot_x(math.pi / 2)  # three.js cylinders run along y; URDF/coal ones along z


def color_int(rgb) -> int:
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) | (g << 8) | b


def color_hex(rgb) -> str:
    return f"#{color_int(rgb):06x}"


def tinted(rgb, tint, weight: float = TINT_WEIGHT):
    return tuple((1 - weight) * float(c) + weight * float(t) for c, t in zip(rgb[:3], tint))


def meshcat_geometry(gobj, mg):
    """(list of (meshcat geometry, local 4x4 transform)) for a Pinocchio visual, or [] with a warning."""
    geom = gobj.geometry
    kind = type(geom).__name__
    scale = np.diag(list(np.asarray(gobj.meshScale, float)) + [1.0])
    if kind == "Box":
        return [(mg.Box(list(2.0 * np.asarray(geom.halfSide, float))), np.eye(4))]
    if kind == "Sphere":
        return [(mg.Sphere(float(geom.radius)), np.eye(4))]
    if kind == "Ellipsoid":
        return [(mg.Ellipsoid(list(np.asarray(geom.radii, float))), np.eye(4))]
    if kind == "Cylinder":
        return [(mg.Cylinder(2.0 * float(geom.halfLength), float(geom.radius)), Y_TO_Z)]
    if kind == "Cone":
        return [(mg.Cylinder(2.0 * float(geom.halfLength), radiusTop=0.0, radiusBottom=float(geom.radius)), Y_TO_Z)]
    if kind == "Capsule":
        hl, r = float(geom.halfLength), float(geom.radius)
        return [(mg.Cylinder(2.0 * hl, r), Y_TO_Z), (mg.Sphere(r), translation([0, 0, hl])), (mg.Sphere(r), translation([0, 0, -hl]))]
    path = getattr(gobj, "meshPath", "") or ""
    suffix = Path(path).suffix.lower()
    loaders = {".obj": mg.ObjMeshGeometry, ".stl": mg.StlMeshGeometry, ".dae": mg.DaeMeshGeometry}
    if path and suffix == ".dae" and Path(path).is_file():
        stl = _collada_as_stl(path)  # meshcat 0.3.2's Collada loader stops the page on some (ANYmal's): its geometry
        if stl is not None:
            return [(mg.StlMeshGeometry.from_stream(stl), scale)]
    if path and suffix in loaders and Path(path).is_file():
        return [(loaders[suffix].from_file(path), scale)]
    print(f"ollie-mb view: warning: visual '{gobj.name}' ({kind} {path}) cannot be drawn; skipped", file=sys.stderr)
    return []


def _collada_as_stl(path: str):
    """A Collada mesh's geometry as binary STL (a stream), its scene's transforms and unit applied (trimesh, which
    yourdfpy brings); None where trimesh cannot read it.  Colour comes from the URDF's material, as for every mesh:
    the file's textures are not drawn."""
    import io

    data = _collada_stl_bytes(str(Path(path).resolve()))
    return None if data is None else io.BytesIO(data)


@functools.lru_cache(maxsize=32)
def _collada_stl_bytes(path: str) -> bytes | None:
    """The conversion of :func:`_collada_as_stl`, once per file (a robot's legs share their meshes: ANYmal's 17
    visuals are 7 files, its base 125,000 faces)."""
    try:
        import trimesh

        return trimesh.load(path, force="mesh").export(file_type="stl")
    except Exception:  # noqa: BLE001 - the Collada loader's own way is the fallback
        return None


class PlaneGeometry:
    """A three.js PlaneGeometry (meshcat 0.3.2 has no plane); built lazily so that importing needs no meshcat."""

    @staticmethod
    def make(width: float, height: float):
        import meshcat.geometry as mg

        class Plane(mg.Geometry):
            def __init__(self, w, h):
                super().__init__()
                self.w, self.h = w, h

            def lower(self, object_data):
                return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.w, "height": self.h,
                        "widthSegments": 1, "heightSegments": 1}

        return Plane(width, height)


def text_label(text: str, size: float, font_size: int = 36):
    """A square plane of ``size`` m showing ``text`` (the viewer's ``_text`` canvas texture, black on clear)."""
    import meshcat.geometry as mg

    tex = mg.GenericTexture({"type": "_text", "text": text, "font_size": font_size, "font_face": "sans-serif"})
    mat = mg.MeshBasicMaterial(color=0xFFFFFF, map=tex, transparent=True, alphaTest=0.3)
    return mg.Mesh(PlaneGeometry.make(size, size), mat)


# ----------------------------------------------------------------------------- one trajectory
