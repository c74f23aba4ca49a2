"""Where the model files and schedules that ship with ollie-mb live.

In a source checkout (or an editable install) they are the top-level folders
``xacro/``, ``urdf/`` and ``experiments/schedules/``; in an installed wheel the
build copies them to ``ollie_mb/_data/{xacro,urdf,schedules}``.  Everything else
asks this module, so both layouts work.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_INSTALLED = _PACKAGE / "_data"
_SOURCE = _PACKAGE.parent

_SOURCE_LAYOUT = {"xacro": "xacro", "urdf": "urdf", "schedules": "experiments/schedules"}


def folder(kind: str) -> Path:
    """The folder holding the shipped files of ``kind`` (``xacro``, ``urdf`` or ``schedules``)."""
    if kind not in _SOURCE_LAYOUT:
        raise KeyError(kind)
    installed = _INSTALLED / kind
    if installed.is_dir():
        return installed
    return _SOURCE / _SOURCE_LAYOUT[kind]


def default_model() -> Path:
    """The skateboard model source (xacro)."""
    return folder("xacro") / "skateboard.urdf.xacro"


def default_urdf() -> Path:
    """The committed, compiled skateboard URDF."""
    return folder("urdf") / "skateboard.urdf"


def installed() -> bool:
    """True when the shipped files live inside the installed package (a wheel), not in a source checkout."""
    return (_INSTALLED / "urdf").is_dir()


def default_model_output() -> Path:
    """Where ``ollie-mb model`` writes the compiled skateboard without ``--out``.

    In a source checkout: the checkout's ``urdf/skateboard.urdf`` (the file the
    README names).  In an installed package: ``urdf/skateboard.urdf`` under the
    working directory — never into the installed package itself.
    """
    if installed():
        return Path.cwd() / "urdf" / "skateboard.urdf"
    return default_urdf()


def default_schedule() -> Path:
    """The paper's ollie schedule."""
    return folder("schedules") / "ollie.yaml"


def find_model_file(name: str | Path, relative_to: Path | None = None) -> Path | None:
    """Resolve a model file named in a schedule or on the command line.

    Tried in order: an absolute path; a path relative to ``relative_to`` (the
    folder of the schedule that names it); a path relative to the working
    directory; a bare file name among the shipped ``xacro/`` and ``urdf/``
    folders.  Returns ``None`` when nothing exists.
    """
    p = Path(name)
    candidates = [p] if p.is_absolute() else []
    if not p.is_absolute():
        if relative_to is not None:
            candidates.append(Path(relative_to) / p)
        candidates.append(Path.cwd() / p)
        candidates += [folder("xacro") / p.name, folder("urdf") / p.name]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    return None


def package_dirs(model_path: str | Path) -> list[str]:
    """Folders that ``package://NAME/...`` in a URDF's mesh paths are resolved against, in order.

    The model's own folder and its ancestors (a URDF in ``NAME/urdf/`` finds
    ``package://NAME/meshes/...``), ``ROS_PACKAGE_PATH``, and the robots folder
    of example-robot-data (``example_robot_data.getModelPath`` when its Python
    module exists, else the data the example-robot-data wheel installs).
    """
    import os

    p = Path(model_path).resolve()
    out = [str(a) for a in p.parents]
    out += [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    out += _example_robot_data_dirs()
    return list(dict.fromkeys(out))


def example_robot_data_root() -> Path | None:
    """The ``example-robot-data`` package folder (holding ``robots/``), what ``$(find example-robot-data)`` names
    in a xacro; None when it is not installed."""
    for d in _example_robot_data_dirs():
        if (Path(d) / "example-robot-data").is_dir():
            return Path(d) / "example-robot-data"
    return None


def _example_robot_data_dirs() -> list[str]:
    """Folders holding ``example-robot-data/robots/...`` (its URDFs say ``package://example-robot-data/robots/...``)."""
    out = []
    try:
        import example_robot_data  # the ROS/conda package's module

        robots = Path(example_robot_data.getModelPath("double_pendulum_description/urdf/double_pendulum.urdf"))
        out += [str(robots), str(robots.parent), str(robots.parent.parent)]
    except Exception:  # noqa: BLE001 - absent, or another layout
        pass
    try:
        from importlib.metadata import distribution

        share = Path(distribution("example-robot-data").locate_file("cmeel.prefix/share"))
        if (share / "example-robot-data").is_dir():
            out.append(str(share))
    except Exception:  # noqa: BLE001 - not installed
        pass
    return out
