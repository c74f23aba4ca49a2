"""The schedule's ``figures`` and ``aliases`` (``ollie_mb/schedule_report.py``): what the generic code prints
comes from the schedule, and a bad declaration is refused naming the file, the field and the value."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml
from conftest import run_cli

from ollie_mb.errors import ScheduleError
from ollie_mb.resources import default_schedule
from ollie_mb.schedule import load_schedule
from ollie_mb.schedule_report import figures_record, requested_values, solution_keys
from ollie_mb.solve.summary import summary_lines

BASE = yaml.safe_load(default_schedule().read_text())


def write(tmp_path: Path, mutate=None, name: str = "s.yaml") -> Path:
    d = copy.deepcopy(BASE)
    d["parameters"]["knots"] = 6
    if mutate is not None:
        mutate(d)
    f = tmp_path / name
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    return f


def _bare(d):
    d.pop("figures", None)
    d.pop("aliases", None)


class _Info:
    def __init__(self, info):
        self.info = info


# ----------------------------------------------------------------------------- what is printed
def test_the_summary_prints_the_declared_figures(coarse_ollie):
    """The shipped ollie declares jump_height a requested value (m) and the report figures' units."""
    sch, traj = coarse_ollie
    lines = summary_lines(traj)
    assert "jump height 0.3000 m requested" in lines
    apex = next(line for line in lines if line.startswith("apex "))
    assert apex.endswith(" m") and abs(float(apex.split()[1]) - 0.3) < 1e-4  # y (prismatic) at the middle knot
    assert next(line for line in lines if line.startswith("kickoff ")).endswith(" s")  # a phase start: a time
    # another declaration, another line: the words are the schedule's, not the code's
    info = copy.deepcopy(traj.info)
    info["figures"]["jump_height"].update(label="hop", unit="mm")
    info["parameters"]["jump_height"] = 300.0
    other = summary_lines(_Info(info))
    assert "hop         300.0000 mm requested" in other and not any(x.startswith("jump height") for x in other)
    # a result written without figures prints no requested line
    info.pop("figures")
    assert not any(x.endswith(" requested") for x in summary_lines(_Info(info)))


def test_undeclared_figures_get_derived_units_and_no_ollie_keys(tmp_path):
    """Without figures:, each report figure still has a unit (s for a phase start, the joint's unit, /s for a
    velocity), and solution.json gets no top-level key the schedule did not declare (no jump_height, apex)."""
    def mutate(d):
        _bare(d)
        d["report"]["pole_rate"] = {"joint": "theta", "derivative": 1, "at": "middle"}
    sch = load_schedule(write(tmp_path, mutate))
    rec = figures_record(sch.spec, sch.model)
    assert {k: v["unit"] for k, v in rec.items()} == {"apex": "m", "kickoff": "s", "liftoff": "s", "pole_rate": "rad/s"}
    assert rec["apex"]["description"] == "y at knot middle"  # no claim about a peak unless the schedule makes it
    assert solution_keys(sch.spec, sch.parameters, {"apex": 0.3}) == {}
    assert requested_values({"figures": rec, "parameters": sch.parameters}) == []


def test_shipped_schedules_declare_the_former_keys():
    """MODEL.md's solution.json keys jump_height and apex come from the shipped schedules' declarations."""
    sch = load_schedule(None, {"knots": 6})
    assert solution_keys(sch.spec, sch.parameters, {"apex": 0.31}) == {"jump_height": 0.3, "apex": 0.31}
    rec = figures_record(sch.spec, sch.model)
    assert rec["apex"]["description"] == "y at the middle knot, which stands in for the peak"
    assert rec["kickoff"]["mark"] and rec["jump_height"]["symbol"] == "h"


# ----------------------------------------------------------------------------- the alias
def test_height_is_the_shipped_schedules_alias():
    from ollie_mb.cli import build_parser
    from ollie_mb.cli.solve import _load

    argv = ["solve", "--height", "0.35"]
    args = build_parser(argv).parse_args(argv)
    assert args.aliases == {"alias_height": "jump_height"}
    sch, _ = _load(args)
    assert sch.parameters["jump_height"] == 0.35


def test_a_schedule_declares_its_own_options(tmp_path, capsys):
    from ollie_mb.cli import build_parser
    from ollie_mb.cli.solve import _load

    def mutate(d):
        d["aliases"] = {"hop-height": {"parameter": "jump_height", "unit": "m", "help": "how high"}}
    f = write(tmp_path, mutate)
    argv = ["solve", "--schedule", str(f), "--hop-height", "0.4"]
    args = build_parser(argv).parse_args(argv)
    assert _load(args)[0].parameters["jump_height"] == 0.4
    with pytest.raises(SystemExit):
        build_parser(["solve", "--schedule", str(f)]).parse_args(["solve", "--schedule", str(f), "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--hop-height HOP-HEIGHT how high, m (sets the parameter jump_height; default: the schedule's, 0.3 m)" in text
    assert "--height" not in text
    # a schedule without the alias has no such option: exit 2, naming the schedule's own options
    g = write(tmp_path, _bare, "bare.yaml")
    rc, _, err = run_cli(capsys, "solve", "--schedule", str(g), "--height", "0.3", "--out", str(tmp_path / "o"))
    assert rc == 2 and "unrecognized arguments: --height 0.3" in err and "aliases: section: none" in err
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- bad declarations
def _set(path, value):
    def mutate(d):
        node = d
        for k in path[:-1]:
            node = node.setdefault(k, {})
        node[path[-1]] = value
    return mutate


BAD = [
    (_set(["figures", "apexx"], {"unit": "m"}), ["figures.apexx", "'apexx' is neither a report figure nor a parameter",
                                                 "did you mean 'apex'"]),
    (_set(["figures", "liftoff", "requested"], True), ["figures.liftoff.requested", "'liftoff' is a report figure"]),
    (_set(["figures", "e"], {"mark": True}), ["figures.e.mark", "'e' is not a report figure with phase_start"]),
    (_set(["figures", "apex", "unit"], 3), ["figures.apex.unit", "3"]),
    (_set(["figures", "apex", "colour"], "red"), ["figures.apex.colour", "unknown field 'colour'"]),
    (_set(["figures", "impact_law"], {"requested": True}), ["figures.impact_law.requested", "'newton'",
                                                            "a requested value is a number"]),
    (_set(["aliases", "height", "parameter"], "jump_hieght"), ["aliases.height.parameter", "'jump_hieght'",
                                                               "did you mean 'jump_height'"]),
    (_set(["aliases", "height", "foo"], 1), ["aliases.height.foo", "unknown field 'foo'"]),
    (_set(["aliases", "Tall!"], {"parameter": "jump_height"}), ["aliases.Tall!", "is not an option name"]),
    (_set(["aliases", "out"], {"parameter": "jump_height"}), ["aliases.out", "'--out' is already an option"]),
]


@pytest.mark.parametrize("mutate, fragments", BAD)
def test_a_bad_declaration_is_exit_2_naming_file_field_value(tmp_path, capsys, mutate, fragments):
    f = write(tmp_path, mutate)
    out = tmp_path / "out"
    rc, stdout, err = run_cli(capsys, "solve", "--schedule", str(f), "--out", str(out), "--no-plot", "--no-verify")
    assert rc == 2, (stdout, err)
    assert "Traceback" not in err and err.count("error:") == 1, err
    assert str(f) in err
    for frag in fragments:
        assert frag in err, f"{frag!r} not in {err}"
    assert not out.exists() and "running IPOPT" not in stdout


@pytest.mark.parametrize("mutate, fragments", [b for b in BAD if "already an option" not in b[1][1]])
def test_the_loader_refuses_them_too(tmp_path, mutate, fragments):
    """The same declarations through the Python API: a ScheduleError naming the file and the field."""
    f = write(tmp_path, mutate)
    with pytest.raises(ScheduleError) as exc:
        load_schedule(f)
    assert str(f) in str(exc.value) and fragments[0] in str(exc.value)


# ----------------------------------------------------------------------------- no ollie words in the generic code
# (the CLI's help texts describe the shipped defaults, the skateboard and its ollie, by name: not listed)
GENERIC = ["plots.py", "sweep/figures.py", "view/scene.py", "solve/solver.py", "solve/summary.py",
           "schedule_report.py", "physics_report.py"]
OLLIE_WORDS = ("jump_height", "jump height", "apex", "kickoff", "kick-off", "skateboard")


def _code_words(path: Path) -> list[str]:
    """Names and string constants of a module's code (docstrings and comments aside)."""
    import ast

    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docs.add(id(first.value))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            out.append(node.id)
        elif isinstance(node, ast.Attribute):
            out.append(node.attr)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            out.append(node.value)
    return out


@pytest.mark.parametrize("rel", GENERIC)
def test_generic_code_names_no_figure_of_the_ollie(rel):
    """The figures these modules print come from the schedule (figures:), not from words in the code."""
    import ollie_mb

    words = _code_words(Path(ollie_mb.__file__).parent / rel)
    found = sorted({w for w in words for o in OLLIE_WORDS if o in w.lower()})
    assert found == [], f"{rel}: {found}"
