"""Property-based tests of the schedule loader (Hypothesis).

Mutations of the shipped ollie schedule (a key dropped, a value of another type,
a random key inserted, a number replaced by a random float / inf / nan / negative
/ text, phases shuffled or removed, a referenced point renamed) must either load
or raise an :class:`~ollie_mb.errors.OllieError` whose message names the schedule
file — never another exception.  Nothing is solved; every example compiles the
xacro once (~0.2 s), so the example counts stay modest.
"""

from __future__ import annotations

import copy
import math
import uuid

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from ollie_mb.errors import OllieError  # noqa: E402
from ollie_mb.resources import default_schedule  # noqa: E402
from ollie_mb.schedule import Schedule, load_schedule  # noqa: E402

BASE = yaml.safe_load(default_schedule().read_text())
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                            HealthCheck.too_slow])


def _paths(node, prefix=()):
    """Every path (tuple of keys / indices) into a YAML tree, the root excluded."""
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return
    for k, v in items:
        yield prefix + (k,)
        yield from _paths(v, prefix + (k,))


def _leaf_paths(node):
    out = []
    for p in _paths(node):
        v = _get(node, p)
        if not isinstance(v, (dict, list)):
            out.append(p)
    return out


def _get(node, path):
    for k in path:
        node = node[k]
    return node


def _container_paths(node):
    return [()] + [p for p in _paths(node) if isinstance(_get(node, p), (dict, list))]


ALL_PATHS = list(_paths(BASE))
LEAVES = _leaf_paths(BASE)
NUMBER_LEAVES = [p for p in LEAVES if isinstance(_get(BASE, p), (int, float)) and not isinstance(_get(BASE, p), bool)]
EXPR_LEAVES = [p for p in LEAVES if isinstance(_get(BASE, p), str) and _get(BASE, p).startswith("${")]
CONTAINERS = _container_paths(BASE)

weird = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.just(math.nan), st.just(math.inf), st.just(-math.inf),
    st.integers(min_value=-10**6, max_value=10**6),
    st.text(max_size=12),
    st.booleans(),
    st.none(),
    st.lists(st.integers(min_value=-5, max_value=5), max_size=3),
    st.dictionaries(st.text(min_size=1, max_size=6), st.integers(min_value=-3, max_value=3), max_size=2),
    st.sampled_from(["${", "${nope}", "${1/0}", "${knots * 1.5}", "${-knots}", "nan", ".inf", "-1e400", "front_axel"]),
)


@st.composite
def mutation(draw):
    """One mutated copy of the shipped schedule, with a description of what was done."""
    d = copy.deepcopy(BASE)
    kind = draw(st.sampled_from(["drop", "retype", "insert", "number", "expression", "phases", "rename_point",
                                 "parameter"]))
    if kind == "drop":
        path = draw(st.sampled_from(ALL_PATHS))
        parent = _get(d, path[:-1])
        del parent[path[-1]]
    elif kind == "retype":
        path = draw(st.sampled_from(ALL_PATHS))
        _get(d, path[:-1])[path[-1]] = draw(weird)
    elif kind == "insert":
        path = draw(st.sampled_from(CONTAINERS))
        where = _get(d, path)
        key = draw(st.sampled_from(["phses", "contcts", "knot", "nmae", "extra", "x", "frames", "Phases"]))
        value = draw(weird)
        if isinstance(where, dict):
            where[key] = value
        else:
            where.insert(draw(st.integers(0, len(where))), value)
    elif kind == "number":
        path = draw(st.sampled_from(NUMBER_LEAVES))
        _get(d, path[:-1])[path[-1]] = draw(st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                                                       st.integers(-10**4, 0), st.text(max_size=6)))
    elif kind == "expression":
        path = draw(st.sampled_from(EXPR_LEAVES))
        _get(d, path[:-1])[path[-1]] = draw(weird)
    elif kind == "phases":
        phases = d["phases"]
        how = draw(st.sampled_from(["shuffle", "remove", "empty", "duplicate"]))
        if how == "shuffle":
            d["phases"] = draw(st.permutations(phases))
        elif how == "remove":
            del phases[draw(st.integers(0, len(phases) - 1))]
        elif how == "empty":
            d["phases"] = []
        else:
            phases.append(copy.deepcopy(phases[draw(st.integers(0, len(phases) - 1))]))
    elif kind == "rename_point":
        old = draw(st.sampled_from(sorted(d["points"])))
        new = draw(st.sampled_from(["frnt", "wheel", "Back", "tail_", old + "x"]))
        d["points"][new] = d["points"].pop(old)
    else:  # a parameter replaced by a random value
        name = draw(st.sampled_from(sorted(d["parameters"])))
        d["parameters"][name] = draw(weird)
    return d


def _load(tmp_path, data):
    f = tmp_path / f"fuzz-{uuid.uuid4().hex[:8]}.yaml"
    f.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    return f


def _check(f):
    try:
        sch = load_schedule(f)
    except OllieError as exc:
        msg = str(exc)
        assert str(f) in msg, f"the message does not name the file: {msg}"
        assert "Traceback" not in msg
        return None
    assert isinstance(sch, Schedule)
    return sch


@SETTINGS
@given(data=mutation())
def test_mutated_schedule_loads_or_says_why(tmp_path, data):
    _check(_load(tmp_path, data))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.one_of(st.text(max_size=80), st.binary(max_size=40).map(lambda b: b.decode("latin-1"))))
def test_arbitrary_text_is_rejected_cleanly(tmp_path, text):
    f = tmp_path / f"text-{uuid.uuid4().hex[:8]}.yaml"
    f.write_text(text, encoding="utf-8")
    _check(f)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8), st.integers(-50, 50)),
       name=st.sampled_from(["knots", "jump_height", "e", "m_r", "L", "impact_law", "t_min"]))
def test_overrides_load_or_say_why(value, name):
    """``--set NAME=VALUE`` with a random value: loads, or an OllieError naming the file or the option."""
    from ollie_mb.schedule import parse_override

    try:
        k, v = parse_override(f"{name}={value}")
        load_schedule(None, {k: v})
    except OllieError as exc:
        assert str(default_schedule()) in str(exc) or "--set" in str(exc), str(exc)


def test_the_unmutated_schedule_loads(tmp_path):
    sch = _check(_load(tmp_path, copy.deepcopy(BASE)))
    assert sch is not None and len(sch.spec.phases) == 5
