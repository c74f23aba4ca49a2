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
    assert "invalid choice" not in err, f"a command is missing (the case cannot pass by argparse's refusal):\n{err}"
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
    lines = f.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith(f"  {name}:"))  # the parameters: entry
    lines[first] = f"  {text}"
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


def test_sweep_output_under_proc(tmp_path, capsys):
    """``access()`` calls /proc writable for root; the sweep tries, before any solve (once exit 70 after planning)."""
    rc, out, err = run(capsys, "sweep", "--param", "jump_height", "--values", "0.28,0.3", "--set", "knots=6",
                       "--out", "/proc/nope", "--no-progress")
    assert_one_error(rc, err, "--out /proc/nope", "cannot be written")


@pytest.mark.parametrize("cmd, option", [("track", "--html"), ("verify", "--json")])
def test_an_unwritable_output_is_refused_before_the_work(tmp_path, capsys, cmd, option):
    """``track DIR --html`` once ran every simulation, replaced DIR/tracking.json, then failed on the page;
    ``verify DIR --json`` re-simulated first.  Both now refuse before reading DIR."""
    rc, out, err = run(capsys, cmd, str(tmp_path / "not-read"), option, str(tmp_path / "nowhere" / "x"))
    assert_one_error(rc, err, f"{option} {tmp_path / 'nowhere' / 'x'}", "does not exist")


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
    assert exe.exists(), "the ollie-mb console script is not installed beside this Python"
    f = schedule(tmp_path, lambda d: d["joints"]["theta"].update(acceleration=[25, -25]))
    p = subprocess.run([str(exe), "solve", "--schedule", str(f), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert str(f) in p.stderr and "joints.theta.acceleration" in p.stderr


# ----------------------------------------------------------------------------- issue 12: duplicates
def test_contact_listed_twice_in_a_phase(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["phases"][1].update(contacts=["back", "back"]))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "phases[1].contacts[1]: 'back' is listed twice", "expected each contact once")


def test_two_contacts_on_one_frame(tmp_path, capsys):
    def mutate(d):
        d["points"]["back2"] = dict(d["points"]["back"])
        d["phases"][1]["contacts"] = ["back", "back2"]
        d["phases"][2]["enter"][1:] = [{"liftoff": "back"}, {"liftoff": "back2"}]

    f = schedule(tmp_path, mutate)
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert rc == 2 and "Traceback" not in err
    assert "'back' and 'back2' are both the frame 'back_axle'" in err


def test_point_twice_in_one_transition(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["phases"][1].update(enter=[{"liftoff": "front"}, {"liftoff": "front"}]))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "phases[1].enter[1]: 'front' is listed twice")


def test_clearance_point_twice(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["phases"][2].update(clearance=["front", "front"]))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "phases[2].clearance[1]: 'front' is listed twice")


@pytest.mark.parametrize("text, line, key", [
    ("name: a\nname: b\n", 2, "name"),                                   # top level
    ("points:\n  front: {frame: x}\n  front: {frame: y}\n", 3, "front"),  # a point defined twice
    ("solver: {tol: 1.0e-8, tol: 1.0e-3}\n", 1, "tol"),                   # a flow mapping
])
def test_duplicate_yaml_key(tmp_path, capsys, text, line, key):
    f = tmp_path / "dup.yaml"
    f.write_text(text)
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, f"{f}: line {line}: the key '{key}' appears twice")


def test_duplicate_key_in_the_shipped_layout(tmp_path, capsys):
    """A real schedule with one parameter repeated: the later value used to win silently."""
    text = default_schedule().read_text().replace("  e: 0.8 ", "  e: 0.8\n  e: 0.5 ", 1)
    assert text.count("\n  e: 0.") == 2  # the parameter, twice (figures: declares e too)
    f = tmp_path / "dup.yaml"
    f.write_text(text)
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "the key 'e' appears twice")


def test_yaml_merge_keys_may_be_overridden(tmp_path):
    from ollie_mb.safe_yaml import load

    assert load("base: &b {k: 1, j: 2}\nd: {<<: *b, k: 3}\n") == {"base": {"k": 1, "j": 2}, "d": {"k": 3, "j": 2}}


# ----------------------------------------------------------------------------- issue 12: resource exhaustion
def _quick(capsys, *argv):
    import time

    t0 = time.perf_counter()
    rc, out, err = run(capsys, *argv)
    return rc, err, time.perf_counter() - t0


def test_huge_integer_in_yaml(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["parameters"].update(knots="KNOTS"))
    f.write_text(f.read_text().replace("KNOTS", "1" + "0" * 5000))
    rc, err, _ = _quick(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "has 5001 digits", "below 2**63")


@pytest.mark.parametrize("value", ["1" + "0" * 5000, "9" * 30, "100000000000000000000"])
def test_huge_integer_on_the_command_line(tmp_path, capsys, value):
    rc, err, _ = _quick(capsys, "solve", "--set", f"knots={value}", "--out", str(tmp_path / "o"))
    assert_one_error(rc, err, "--set knots", "below 2**63")


def test_knots_bounded(tmp_path, capsys):
    rc, err, _ = _quick(capsys, "solve", "--set", f"knots={10**15}", "--out", str(tmp_path / "o"))
    assert_one_error(rc, err, "phases[0].knots", "<= 100000")


@pytest.mark.parametrize("expr", ["9**9**9", "99999**999999", "(10**300)*(10**300)", "2 << 10**8", "10**30",
                                  "2**4000000"])
def test_expression_too_large(tmp_path, capsys, expr):
    rc, err, dt = _quick(capsys, "solve", "--set", "jump_height=${" + expr + "}", "--out", str(tmp_path / "o"))
    assert rc == 2 and "Traceback" not in err, err
    assert "jump_height" in err and ("too large" in err or "below 2**63" in err), err
    assert dt < 10  # an answer, not minutes of CPU (the exit itself is immediate; the model load is most of it)


def test_billion_laughs(tmp_path, capsys):
    lines = ["a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for prev, cur in zip("abcdefgh", "bcdefghi"):
        lines.append(f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 10) + "]")
    f = tmp_path / "lol.yaml"
    f.write_text("\n".join(lines) + "\n")
    rc, err, dt = _quick(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "expands to", "through YAML aliases", "at most 100000")
    assert dt < 5


def test_parameter_redefining_pi(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["parameters"].update(pi=3))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "parameters.pi: 'pi' is the constant", "cannot be redefined")


# ----------------------------------------------------------------------------- issue 12: meaningless physics
@pytest.mark.parametrize("arg, value, unit", [("m_b", "0", "kg"), ("m_r", "-5", "kg"), ("L", "-0.1", "m"),
                                              ("L", "0", "m"), ("H", "0", "m"), ("r", "-0.01", "m")])
def test_non_positive_lengths_and_masses(tmp_path, capsys, arg, value, unit):
    rc, _, err = run(capsys, "solve", "--set", f"{arg}={value}", "--out", str(tmp_path / "o"))
    assert_one_error(rc, err, f"xacro argument {arg} = {float(value):g} {unit} is outside its declared range",
                     f"expected {arg} >")


def test_model_command_checks_ranges_too(tmp_path, capsys):
    rc, _, err = run(capsys, "model", "--set", "m_b=0", "--out", str(tmp_path / "m.urdf"))
    assert_one_error(rc, err, "m_b = 0 kg is outside its declared range")
    assert not (tmp_path / "m.urdf").exists()


def _urdf(tmp_path, inertia="1 0 0 1 0 1", box="0.1 0.1 0.1", name="u.urdf") -> Path:
    ixx, ixy, ixz, iyy, iyz, izz = inertia.split()
    f = tmp_path / name
    f.write_text(f"""<robot name="r"><link name="world"/>
<link name="a"><inertial><mass value="1"/><inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial>
<visual><geometry><box size="{box}"/></geometry></visual></link>
<joint name="j" type="prismatic"><parent link="world"/><child link="a"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>""")
    return f


def test_urdf_inertia_not_positive_definite(tmp_path):
    with pytest.raises(ModelError, match="link 'a': expected a positive .semi-.definite inertia"):
        load_model(_urdf(tmp_path, inertia="1 0 0 -1 0 1"))
    load_model(_urdf(tmp_path, inertia="0 0 0 0 0 0", name="point.urdf"))  # a point mass is fine


def test_urdf_negative_shape_size(tmp_path):
    with pytest.raises(ModelError, match="expected a positive box size"):
        load_model(_urdf(tmp_path, box="-0.1 0.1 0.1"))


def test_contact_point_fixed_to_the_world(tmp_path, capsys):
    f = schedule(tmp_path, lambda d: d["points"]["tail"].update(frame="world"))
    rc, _, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "points.tail.frame: 'world' is fixed to the world")


# ----------------------------------------------------------------------------- issue 12: solver options
@pytest.mark.parametrize("solver, words", [
    ({"options": {"no_such_option": 1}}, ["solver.options.no_such_option", "IPOPT has no option"]),
    ({"options": {"tol": "tight"}}, ["solver.options", "wrong type", "tol='tight'"]),
    ({"options": {"mu_strategy": "fast"}}, ["solver.options.mu_strategy", "does not accept 'fast'", "monotone, adaptive"]),
    ({"linear_solver": "ma57"}, ["solver.linear_solver", "cannot use 'ma57'"]),
    ({"max_iter": 2**40}, ["solver.max_iter"]),
])
def test_solver_options_ipopt_rejects_keep_the_old_results(tmp_path, capsys, solver, words):
    out = tmp_path / "out"
    out.mkdir()
    (out / "solution.json").write_text('{"success": true}\n')  # an earlier run's result must survive
    (out / "trajectory.csv").write_text("t,phase\n")
    f = schedule(tmp_path, lambda d: d["solver"].update(solver))
    rc, _, err = run(capsys, "solve", "--schedule", str(f), "--out", str(out), "--no-plot")
    assert_one_error(rc, err, str(f), *words)
    assert (out / "solution.json").read_text() == '{"success": true}\n'
    assert (out / "trajectory.csv").exists()


def test_schedule_error_found_while_building_keeps_the_old_results(tmp_path, capsys, monkeypatch):
    """An error the transcription raises (here: injected) leaves --out as it was."""
    from ollie_mb.transcription import formulation

    def broken(*a, **k):
        raise ScheduleError("bad.yaml: phases[2]: found while building")

    monkeypatch.setattr(formulation, "build_nlp", broken)
    import ollie_mb.solve.solver as solve_mod

    monkeypatch.setattr(solve_mod, "build_nlp", broken)
    out = tmp_path / "out"
    out.mkdir()
    (out / "solution.json").write_text("{}\n")
    rc, _, err = run(capsys, "solve", "--set", "knots=6", "--out", str(out), "--no-plot")
    assert_one_error(rc, err, "found while building")
    assert (out / "solution.json").exists()


# ----------------------------------------------------------------------------- issue 12: result readers
@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A coarse solve written to a folder (not verified)."""
    from ollie_mb.schedule import load_schedule
    from ollie_mb.solve.solver import solve

    traj = solve(load_schedule(None, {"knots": 6}))
    return traj.write(tmp_path_factory.mktemp("written") / "run")


def _broken_copy(written, tmp_path, name, text):
    import shutil

    d = tmp_path / "broken"
    shutil.copytree(written, d)
    (d / name).write_text(text(d / name) if callable(text) else text)
    return d


READER_CASES = [
    ("solution.json", "[1, 2]\n", "expected a JSON object"),
    ("solution.json", '"a string"\n', "expected a JSON object"),
    ("solution.json", "null\n", "expected a JSON object"),
    ("solution.json", '{"success": true, "schedule": "x.yaml"}\n', "schedule: expected a JSON object"),
    ("solution.json", "{\"success\": tr", "not valid JSON"),
    ("effort.csv", "", "effort.csv: empty"),
    ("effort.csv", lambda p: p.read_text()[: len(p.read_text()) // 2], "effort.csv"),
    ("trajectory.csv", "", "trajectory.csv: empty"),
    ("trajectory.csv", lambda p: p.read_text()[: len(p.read_text()) // 2 + 7], "(a truncated file?)"),
    ("trajectory.csv", lambda p: "\n".join(p.read_text().splitlines()[:10]) + "\n", "a truncated file?"),
]


@pytest.mark.parametrize("name, text, words", READER_CASES)
@pytest.mark.parametrize("command", ["verify", "view", "warm"])
def test_malformed_result_files(written, tmp_path, capsys, command, name, text, words):
    d = _broken_copy(written, tmp_path, name, text)
    argv = {"verify": ["verify", str(d)], "view": ["view", str(d), "--html", str(tmp_path / "p.html")],
            "warm": ["solve", "--set", "knots=6", "--warm", str(d), "--out", str(tmp_path / "o"), "--no-plot"]}[command]
    rc, _, err = run(capsys, *argv)
    assert_one_error(rc, err, str(d / name), words)
    assert not (tmp_path / "o" / "solution.json").exists()


# ----------------------------------------------------------------------------- issue 12: viewer arguments
@pytest.mark.parametrize("extra, words", [
    (["--speed", "1e-300"], ["--speed", "0.001"]),
    (["--speed", "1e300"], ["--speed"]),
    (["--speed", "0.002"], ["the page would hold", "frames"]),
    (["--at", "nan"], ["--at", "expected a time from 0"]),
    (["--at", "-1"], ["--at"]),
    (["--at", "1e9"], ["--at"]),
])
def test_viewer_arguments_bounded(written, tmp_path, capsys, extra, words):
    import time

    t0 = time.perf_counter()
    rc, _, err = run(capsys, "view", str(written), "--html", str(tmp_path / "p.html"), *extra)
    assert_one_error(rc, err, *words)
    assert time.perf_counter() - t0 < 20
    assert not (tmp_path / "p.html").exists()


@pytest.mark.parametrize("values, words", [
    ("0:1e999999999:1", "magnitude between"),
    ("0:1:1e-999999", "magnitude between"),
    ("0:1e12:1", "more than 10000 values"),
])
def test_sweep_values_bounded(tmp_path, capsys, values, words):
    rc, err, dt = _quick(capsys, "sweep", "--param", "knots", "--values", values, "--out", str(tmp_path / "s"))
    assert_one_error(rc, err, "--values", words)
    assert dt < 10


def test_library_overrides_refuse_huge_integers():
    with pytest.raises(ScheduleError, match="override knots: an integer of about 31 digits"):
        load_schedule(None, {"knots": 10**30})


# ----------------------------------------------------------------------------- an internal error: one line, exit 70
def test_internal_error_is_one_line_with_its_own_exit_code(capsys, monkeypatch):
    """An exception no check anticipated (a bug) is not bad input: exit 70, one line naming it and where, no
    traceback; OLLIE_MB_TRACEBACK=1 re-raises it."""
    from ollie_mb.cli import common

    def broken(args):
        raise RuntimeError("the Riccati equation of phase p failed")

    monkeypatch.delenv("OLLIE_MB_TRACEBACK", raising=False)
    rc = common.run(broken, None)
    err = capsys.readouterr().err
    assert rc == common.EXIT_INTERNAL == 70
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "internal error" in err and "RuntimeError: the Riccati equation of phase p failed" in err
    assert "test_bad_input.py" not in err  # where: the last ollie_mb frame, not the test's
    assert "(in common.py:" in err  # the innermost frame of the package
    monkeypatch.setenv("OLLIE_MB_TRACEBACK", "1")
    with pytest.raises(RuntimeError):
        common.run(broken, None)


@pytest.mark.parametrize("bounds, side", [("[0.0, 0.6]", "lower bound 0"), ("[-0.2, 0.6]", "lower bound -0.2")])
def test_design_bounds_outside_the_xacros_declared_range(tmp_path, capsys, bounds, side):
    """A design variable's bounds within the argument's <ollie:range> (L > 0): the optimum may sit on a bound,
    and a zero wheelbase is no model (once accepted silently)."""
    text = (default_schedule().parent / "ollie_codesign.yaml").read_text()
    f = tmp_path / "cd.yaml"
    f.write_text(text.replace("L: {bounds: [0.35, 0.6], start: 0.5}", f"L: {{bounds: {bounds}, start: 0.5}}"))
    rc, out, err = run(capsys, *solve_args(f, tmp_path))
    assert_one_error(rc, err, str(f), "design.L.bounds", f"the {side} is outside the range", "expected L > 0 m")


@pytest.mark.parametrize("args, shown", [(["--runs", "-5"], "expected 0 to 10000 runs, found -5"),
                                         (["--runs", str(10**12)], f"found {10**12}"),
                                         (["--runs", "2.5"], "expected a whole number of runs"),
                                         (["--seed", "-1"], "--seed: expected 0 to")])
def test_track_counts_that_are_negative_or_would_run_for_ever(tmp_path, capsys, args, shown):
    """``--runs -5`` once ran nothing and exited 0; ``--runs 1e12`` ran for ever."""
    rc, out, err = run(capsys, "track", str(tmp_path / "not-read"), *args)
    assert rc == 2 and shown in err and "Traceback" not in err
