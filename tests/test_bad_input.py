"""Bad input gets one clear message, exit code 2 and no traceback.

Each case feeds the command line (``ollie_mb.cli.main`` in-process, and a few
through a real subprocess, to prove no traceback reaches the terminal) or the
loaders a broken input, and checks the message names the file and the field or
value, with what was expected and what was found.  Nothing here solves: every
case must fail before the solver starts (the schedules keep 8 knots per phase
in case one does not).
"""

from __future__ import annotations

import copy
import subprocess
import tempfile
import sys
from pathlib import Path

import pytest
from conftest import run_cli
import yaml

from ollie_mb.errors import InputError, ModelError, OllieError, ScheduleError
from ollie_mb.model import load_model
from ollie_mb.resources import default_model, default_schedule
from ollie_mb.schedule import load_schedule, parse_override

BASE = yaml.safe_load(default_schedule().read_text())


def schedule(tmp_path: Path, mutate=None, name: str = "bad.yaml", knots: int = 8) -> Path:
    """The shipped ollie, mutated by ``mutate(dict)``, written to ``tmp_path/name``."""
    d = copy.deepcopy(BASE)
    d["parameters"]["knots"] = knots
    if mutate is not None:
        mutate(d)
    f = tmp_path / name
    f.write_text(yaml.safe_dump(d, sort_keys=False))
    return f


run = run_cli  # shared with the other CLI tests (conftest.py)


def assert_one_error(rc, err, *fragments):
    """Exit code 2, exactly one error message, no traceback, every fragment present."""
    assert rc == 2, err
    assert "Traceback" not in err
    assert err.count("ollie-mb: error:") + err.count("ollie-mb solve: error:") == 1, err
    for f in fragments:
        assert f in err, f"{f!r} not in the message:\n{err}"


def solve_args(sched: Path | None, tmp_path: Path, *extra) -> list[str]:
    out = ["solve", "--out", str(tmp_path / "out"), "--no-plot", "--no-verify", *extra]
    if sched is not None:
        out += ["--schedule", str(sched)]
    else:
        out += ["--set", "knots=8"]
    return out


# ----------------------------------------------------------------------------- the schedule file
def test_malformed_yaml(tmp_path, capsys):
    f = tmp_path / "broken.yaml"
    f.write_text("name: x\nphases: [\n  - {a: 1\n")
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "malformed YAML at line 3")


def test_not_a_mapping_and_empty_file(tmp_path, capsys):
    f = tmp_path / "list.yaml"
    f.write_text("- 1\n- 2\n")
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "expected a mapping of schedule fields", "found [1, 2]")
    f.write_text("")
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "found an empty file")


def test_missing_schedule_file(tmp_path, capsys):
    f = tmp_path / "nowhere.yaml"
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "schedule file not found")


@pytest.mark.parametrize("where, key, fix", [
    ((), "phses", "phases"),
    (("phases", 0), "contcts", "contacts"),
    (("solver",), "max_iters", "max_iter"),
    (("points", "front"), "frme", "frame"),
    (("phases", 2, "enter", 0), "restitutoin", "restitution"),
])
def test_misspelt_key_suggests_the_field(tmp_path, capsys, where, key, fix):
    def mutate(d):
        node = d
        for k in where:
            node = node[k]
        node[key] = node.pop(fix)

    f = schedule(tmp_path, mutate)
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    path = ".".join(str(w) for w in where).replace(".0", "[0]").replace(".2", "[2]")
    assert_one_error(rc, err, str(f), f"unknown field '{key}' (did you mean '{fix}'?)", "expected one of:")
    assert (path + "." + key if path else key) in err
    assert "required field is missing" not in err  # the misspelling is the one problem


def test_unknown_key_in_model_section(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["model"].update(arg={"m_r": 50}))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "model.arg: unknown field 'arg' (did you mean 'args'?)")


def test_wrong_type_knots(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["parameters"].update(knots="many"))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "phases[0].knots", "expected an integer; found 'many'", "written '${knots}'")
    assert err.count("\n") == 1  # the five phases' knots: one line


@pytest.mark.parametrize("value", [-3, 0, 1])
def test_too_few_knots(tmp_path, capsys, value):
    f = schedule(tmp_path, lambda d: d["phases"][2].update(knots=value))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "phases[2].knots: expected an integer >= 2", f"found {value}")


def test_fractional_knots_from_the_command_line(tmp_path, capsys):
    rc, _, err = run(capsys, "solve", "--set", "knots=2.5", "--out", str(tmp_path / "o"))
    assert_one_error(rc, err, "ollie.yaml", "phases[0].knots", "expected an integer (no fractional part); found 2.5",
                     "--set knots=2.5")


def test_empty_phase_list(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d.update(phases=[]))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "phases: expected a list of at least 1 item; found []")


def test_contact_frame_the_model_lacks(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["points"]["front"].update(frame="front_axel"))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "points.front.frame", "no frame 'front_axel'", "did you mean 'front_axle'?")


def test_contact_naming_an_undeclared_point(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["phases"][0].update(contacts=["frnt", "back"]))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "phases[0].contacts[0]: no point 'frnt' (did you mean 'front'?)",
                     "declared points: front, back, tail, nose")


def test_impact_at_an_undeclared_point(tmp_path, capsys):
    def mutate(d):
        d["phases"][2]["enter"][0]["touchdown"] = "tial"

    f = schedule(tmp_path, mutate)
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "phases[2].enter[0].touchdown: no point 'tial' (did you mean 'tail'?)")


def test_event_that_is_neither_touchdown_nor_liftoff(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["phases"][1].update(enter=[{"lift": "front"}]))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "phases[1].enter[0]", "expected {touchdown: POINT", "or {liftoff: POINT}",
                     "found {lift: 'front'}")


def test_bad_knot_reference(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["constraints"][0].update(at="midle"))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "constraints[0].at: expected an integer or 'start', 'middle' or 'end' or "
                                      "{phase: NAME, knot: K}; found 'midle'")


@pytest.mark.parametrize("field, value, where", [
    (("joints", "theta", "acceleration"), [25, -25], "joints.theta.acceleration"),
    (("phases", 0, "duration"), [1, 0.1], "phases[0].duration"),
    (("joints", "theta", "position"), [3, 0], "joints.theta.position"),
])
def test_lower_bound_above_upper(tmp_path, capsys, field, value, where):
    def mutate(d):
        node = d
        for k in field[:-1]:
            node = node[k]
        node[field[-1]] = value

    f = schedule(tmp_path, mutate)
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    lo, hi = value
    assert_one_error(rc, err, str(f), where, "expected [lower, upper] with lower <= upper",
                     f"found [{lo:g}, {hi:g}]")


def test_bound_that_is_not_a_pair(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["joints"]["theta"].update(position=[0]))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "joints.theta.position: expected a pair [lower, upper]; found [0]")


def test_initial_value_outside_the_joint_bounds(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["initial"]["position"].update(theta=4.0))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "initial.position.theta: 4 is outside joints.theta.position [0, 3.14159]")


@pytest.mark.parametrize("where, text", [
    ("parameters.e", "e: .nan"),
    ("parameters.jump_height", "jump_height: .inf"),
])
def test_nan_and_inf_parameters(tmp_path, capsys, where, text):
    f = schedule(tmp_path)
    name = text.split(":")[0]
    lines = [(f"  {text}" if line.strip().startswith(f"{name}:") and line.startswith("  ") else line)
             for line in f.read_text().splitlines()]
    f.write_text("\n".join(lines) + "\n")
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), where, "expected a finite number", text.split(": ")[1])


@pytest.mark.parametrize("mutate, where, shown", [
    (lambda d: d["points"]["tail"].update(height=float("inf")), "points.tail.height", ".inf"),
    (lambda d: d["phases"][1]["guess"].update(phi=float("nan")), "phases[1].guess.phi", ".nan"),
    (lambda d: d["solver"].update(tol=float("nan")), "solver.tol", ".nan"),
    (lambda d: d["initial"]["velocity"].update(x=float("-inf")), "initial.velocity.x", "-.inf"),
    (lambda d: d["phases"][0].update(duration=[0.01, float("inf")]), "phases[0].duration[1]", ".inf"),
    (lambda d: d["model"].update(args={"m_r": float("nan")}), "model.args.m_r", ".nan"),
])
def test_nan_and_inf_anywhere_a_number_goes(tmp_path, capsys, mutate, where, shown):
    f = schedule(tmp_path, mutate)
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), where, "expected a finite number", shown)


def test_expression_that_evaluates_to_inf(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["constraints"][0].update(equals="${1e308 * 10}"))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "constraints[0].equals", "expected a finite number")


@pytest.mark.parametrize("text", ["jump_height=nan", "jump_height=.inf", "e=-inf", "m_r=NaN", "L=1e400"])
def test_nan_on_the_command_line(tmp_path, capsys, text):
    rc, _, err = run(capsys, "solve", "--set", text, "--out", str(tmp_path / "o"))
    name = text.split("=")[0]
    assert_one_error(rc, err, f"--set {name}: expected a finite number", repr(text.split("=")[1]))


@pytest.mark.parametrize("value", ["nan", "inf", "abc", "0.3m"])
def test_height_not_a_finite_number(tmp_path, capsys, value):
    rc, _, err = run(capsys, "solve", "--height", value, "--out", str(tmp_path / "o"))
    assert rc == 2 and "Traceback" not in err
    assert "argument --height" in err and f"found '{value}'" in err and "(m)" in err


def test_set_without_a_value(tmp_path, capsys):
    rc, _, err = run(capsys, "solve", "--set", "knots", "--out", str(tmp_path / "o"))
    assert_one_error(rc, err, "--set 'knots': expected NAME=VALUE")
    rc, _, err = run(capsys, "solve", "--set", "knots=", "--out", str(tmp_path / "o"))
    assert_one_error(rc, err, "--set 'knots=': expected a value", "found nothing")


# ----------------------------------------------------------------------------- the model
def test_missing_model_file(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["model"].update(path="nope.urdf"))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "model.path: model file not found: 'nope.urdf'", "looked beside the schedule")


def test_model_that_is_a_text_file(tmp_path, capsys):
    (tmp_path / "notes.urdf").write_text("just some notes\n")
    f = schedule(tmp_path, lambda d: d["model"].update(path="notes.urdf"))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), str(tmp_path / "notes.urdf"), "not a URDF",
                     "expected XML with a <robot> root element", "does not parse as XML")


def test_model_that_is_xml_without_robot(tmp_path, capsys):
    (tmp_path / "other.urdf").write_text("<?xml version='1.0'?>\n<scene><thing/></scene>\n")
    f = schedule(tmp_path, lambda d: d["model"].update(path="other.urdf"))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "other.urdf", "expected a <robot> root element, found <scene>")
    rc, _, err = run(capsys, "model", "--info", str(tmp_path / "other.urdf"))
    assert_one_error(rc, err, "other.urdf", "found <scene>")


def test_xacro_that_is_not_xml(tmp_path, capsys):
    (tmp_path / "bad.urdf.xacro").write_text("robot: yes\n")
    f = schedule(tmp_path, lambda d: d["model"].update(path="bad.urdf.xacro"))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "bad.urdf.xacro", "expected a xacro model (XML)")


def test_binary_model_file(tmp_path, capsys):
    (tmp_path / "blob.urdf").write_bytes(bytes(range(256)))
    rc, _, err = run(capsys, "model", "--info", str(tmp_path / "blob.urdf"))
    assert_one_error(rc, err, "blob.urdf", "not a URDF")


def test_model_command_missing_source(tmp_path, capsys):
    rc, _, err = run(capsys, "model", str(tmp_path / "gone.urdf.xacro"))
    assert_one_error(rc, err, "gone.urdf.xacro", "model file not found")


def test_undeclared_xacro_argument_on_the_command_line(tmp_path, capsys):
    rc, _, err = run(capsys, "solve", "--set", "mr=50", "--out", str(tmp_path / "o"))
    assert_one_error(rc, err, "ollie.yaml", "--set: unknown name(s) 'mr' (did you mean 'm_r'?)",
                     "model arguments: m_r")
    rc, _, err = run(capsys, "model", "--info", "--set", "mr=50")
    assert_one_error(rc, err, "skateboard.urdf.xacro", "'mr' (did you mean 'm_r'?)")


def test_undeclared_xacro_argument_in_the_schedule(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["model"].update(args={"mr": 50}))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "model.args", "no xacro argument 'mr' (did you mean 'm_r'?)", "it declares: m_r")


def test_negative_mass(tmp_path, capsys):
    rc, _, err = run(capsys, "solve", "--set", "m_r=-5", "--out", str(tmp_path / "o"))
    assert_one_error(rc, err, "ollie.yaml", "m_r = -5 kg is outside its declared range", "expected m_r > 0 kg")


# ----------------------------------------------------------------------------- the output
def test_output_under_a_regular_file(tmp_path, capsys):
    blocker = tmp_path / "somefile.txt"
    blocker.write_text("x")
    rc, out, err = run(capsys, "solve", "--set", "knots=8", "--out", str(blocker / "sub"))
    assert_one_error(rc, err, str(blocker / "sub"), f"{blocker} is a file, not a folder")
    assert "running IPOPT" not in out  # refused before solving


def test_output_that_is_a_file(tmp_path, capsys):
    blocker = tmp_path / "somefile.txt"
    blocker.write_text("x")
    rc, out, err = run(capsys, "solve", "--set", "knots=8", "--out", str(blocker))
    assert_one_error(rc, err, str(blocker), "expected an output folder, found a file")


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs /proc")
def test_output_under_proc(tmp_path, capsys):
    rc, out, err = run(capsys, "solve", "--set", "knots=8", "--out", "/proc/x")
    assert_one_error(rc, err, "/proc/x", "cannot be")
    assert "running IPOPT" not in out


def test_html_into_a_missing_folder(tmp_path, capsys):
    rc, out, err = run(capsys, "solve", "--set", "knots=8", "--out", str(tmp_path / "o"),
                       "--html", str(tmp_path / "nowhere" / "page.html"))
    assert_one_error(rc, err, "--html", "does not exist")
    assert "running IPOPT" not in out


def test_model_out_under_a_file(tmp_path, capsys):
    blocker = tmp_path / "f.txt"
    blocker.write_text("x")
    rc, _, err = run(capsys, "model", "--out", str(blocker / "m.urdf"))
    assert_one_error(rc, err, "--out", "does not exist")


# ----------------------------------------------------------------------------- other commands
@pytest.mark.parametrize("command", ["verify", "view"])
def test_missing_trajectory_folder(tmp_path, capsys, command):
    from ollie_mb.cli import _optional_command

    if _optional_command(command) is None:
        pytest.skip(f"no '{command}' command in this build")
    rc, _, err = run(capsys, command, str(tmp_path / "no_such_run"))
    assert rc == 2 and "Traceback" not in err and "no_such_run" in err


def test_unknown_command(capsys):
    rc, _, err = run(capsys, "slove")
    assert rc == 2 and "invalid choice: 'slove'" in err


# ----------------------------------------------------------------------------- the loaders
def test_loader_raises_schedule_error(tmp_path):
    f = schedule(tmp_path, lambda d: d["phases"][0].update(contcts=d["phases"][0].pop("contacts")))
    with pytest.raises(ScheduleError, match=r"contcts.*did you mean 'contacts'"):
        load_schedule(f)


def test_loader_raises_model_error_for_a_bad_model(tmp_path):
    (tmp_path / "x.urdf").write_text("<nope/>")
    f = schedule(tmp_path, lambda d: d["model"].update(path="x.urdf"))
    with pytest.raises(ModelError) as err:
        load_schedule(f)
    assert str(f) in str(err.value) and "found <nope>" in str(err.value)
    with pytest.raises(ModelError, match="found <nope>"):
        load_model(tmp_path / "x.urdf")
    with pytest.raises(ModelError, match="model file not found"):
        load_model(tmp_path / "missing.urdf")


def test_load_model_rejects_non_finite_arguments():
    with pytest.raises(ModelError, match="m_r: expected a finite number"):
        load_model(default_model(), {"m_r": float("nan")})
    with pytest.raises(ModelError, match="m_r: expected a finite number"):
        load_model(default_model(), {"m_r": "inf"})


def test_parse_override():
    assert parse_override("knots=12") == ("knots", 12)
    assert parse_override("impact_law=guard") == ("impact_law", "guard")
    for bad in ("knots", "=3", "x=nan", "x=.inf", "x=-Infinity", "x="):
        with pytest.raises(ScheduleError):
            parse_override(bad)


def test_every_input_error_is_an_ollie_error():
    assert issubclass(ScheduleError, InputError) and issubclass(ModelError, InputError)
    assert issubclass(InputError, OllieError) and InputError.exit_code == 2


# ----------------------------------------------------------------------------- no traceback, for real
def _cli(*argv, cwd=None) -> subprocess.CompletedProcess:
    # outside the source tree: `python -m` puts the working directory first on sys.path
    return subprocess.run([sys.executable, "-m", "ollie_mb.cli", *argv], capture_output=True, text=True,
                          timeout=120, cwd=cwd or tempfile.gettempdir())


def test_subprocess_bad_inputs_exit_2_without_traceback(tmp_path):
    bad_yaml = tmp_path / "broken.yaml"
    bad_yaml.write_text("phases: [\n")
    axel = schedule(tmp_path, lambda d: d["points"]["front"].update(frame="front_axel"), name="axel.yaml")
    blocker = tmp_path / "somefile.txt"
    blocker.write_text("x")
    cases = [
        (["solve", "--schedule", str(bad_yaml)], [str(bad_yaml), "malformed YAML"]),
        (["solve", "--schedule", str(axel)], [str(axel), "did you mean 'front_axle'?"]),
        (["solve", "--set", "mr=50"], ["did you mean 'm_r'?"]),
        (["solve", "--set", "jump_height=nan"], ["--set jump_height: expected a finite number"]),
        (["solve", "--height", "high"], ["argument --height"]),
        (["solve", "--set", "knots=8", "--out", str(blocker / "sub")], ["is a file, not a folder"]),
    ]
    for argv, fragments in cases:
        p = _cli(*argv, "--out", str(tmp_path / "o")) if "--out" not in argv else _cli(*argv)
        assert p.returncode == 2, (argv, p.stderr)
        assert "Traceback" not in p.stderr, (argv, p.stderr)
        assert p.stderr.count(": error:") == 1, (argv, p.stderr)
        for f in fragments:
            assert f in p.stderr, (argv, p.stderr)
    assert not (tmp_path / "o" / "solution.json").exists()


def test_console_script_reports_without_traceback(tmp_path):
    exe = Path(sys.executable).with_name("ollie-mb")
    if not exe.exists():
        pytest.skip("the ollie-mb console script is not installed beside this Python")
    f = schedule(tmp_path, lambda d: d["joints"]["theta"].update(acceleration=[25, -25]))
    p = subprocess.run([str(exe), "solve", "--schedule", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert str(f) in p.stderr and "joints.theta.acceleration" in p.stderr
