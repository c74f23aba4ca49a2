"""The mapped NLP (interior knots as one mapped function, derivatives assembled from the pieces') is the flat
SX graph's NLP: the same bounds and labels, and the same objective, rows, gradient, Jacobian and Hessian of
the Lagrangian at random points, for every shipped schedule and rule, a co-design and a Python-built problem."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ollie_mb.schedule import load_schedule
from ollie_mb.transcription.formulation import transcribe

SCHEDULES = Path(__file__).resolve().parents[1] / "experiments" / "schedules"


def _derivatives(nlp):
    """IPOPT's functions of ``nlp``: its own (mapped) ones, or CasADi's for the flat graph."""
    S = ca.nlpsol("probe", "ipopt", {"x": nlp.x, "f": nlp.f, "g": nlp.g},
                  {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}, **nlp.ipopt_functions()})
    return [S.get_function(n) for n in ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l")]


def _same_nlp(problem):
    flat, mapped = transcribe(problem, mapped=False), transcribe(problem)
    assert mapped.assembly is not None and isinstance(mapped.g, ca.MX) and isinstance(flat.g, ca.SX)
    assert flat.g_labels == mapped.g_labels and flat.x_labels == mapped.x_labels
    for k in ("lbx", "ubx", "lbg", "ubg"):
        assert np.array_equal(getattr(flat, k), getattr(mapped, k)), k
    fa, fb = _derivatives(flat), _derivatives(mapped)
    rng = np.random.default_rng(7)
    for _ in range(2):
        x = rng.uniform(-1, 1, flat.n_x)
        lam_f, lam_g = rng.uniform(0.5, 2), rng.normal(size=flat.n_g)
        for A, B, args in ((fa[0], fb[0], (x, [])), (fa[1], fb[1], (x, [])), (fa[2], fb[2], (x, [], lam_f, lam_g))):
            ra, rb = A(*args), B(*args)
            ra, rb = (ra, rb) if isinstance(ra, (list, tuple)) else ([ra], [rb])
            for a, b in zip(ra, rb):
                a, b = ca.DM(a), ca.DM(b)
                assert a.shape == b.shape
                assert np.allclose(np.asarray(ca.densify(a)), np.asarray(ca.densify(b)), rtol=1e-10, atol=1e-10)
    return flat, mapped


@pytest.mark.parametrize("name,over", [
    ("ollie.yaml", {"knots": 8}),
    ("ollie.yaml", {"knots": 8, "rule": "hermite_simpson"}),
    ("ollie.yaml", {"knots": 8, "rule": "euler"}),
    ("ollie.yaml", {"knots": 8, "impact_law": "guard"}),
    ("ollie_projected.yaml", {"knots": 8}),
    ("ollie_motor.yaml", {"knots": 8}),
    ("ollie_max.yaml", {"knots": 8}),
    ("ollie_peak.yaml", {"knots": 8}),
    ("ollie_codesign.yaml", {"knots": 8}),
])
def test_mapped_and_flat_nlps_are_one_function(name, over):
    _same_nlp(load_schedule(SCHEDULES / name, over).to_problem())


def test_a_python_built_problem_maps_too(hopper):
    from tiny_problem import hop_problem

    _same_nlp(hop_problem(hopper, knots=8))


def test_knots_that_differ_are_built_one_by_one():
    """A phase too short to have three knots of one kind is built knot by knot (no block), and still the same."""
    flat, mapped = _same_nlp(load_schedule(None, {"knots": 4}).to_problem())
    assert mapped.n_g == flat.n_g


def test_the_mapped_graph_does_not_grow_with_the_knots():
    """The NLP's graph (its MX nodes) is the same size at 40 and at 200 knots per phase."""
    def nodes(knots):
        nlp = transcribe(load_schedule(None, {"knots": knots}).to_problem())
        return ca.Function("g", [nlp.x], [nlp.g]).n_nodes()

    assert nodes(200) == nodes(40)


def test_the_guess_interpolant_is_scipys_pchip():
    from scipy.interpolate import PchipInterpolator

    from ollie_mb.solve.guess import _smooth

    rng = np.random.default_rng(3)
    for n in (3, 4, 6, 11):
        for _ in range(40):
            xp = np.unique(rng.uniform(0, 1, n))
            fp = rng.normal(size=len(xp))
            if rng.random() < 0.3:
                fp = np.cumsum(np.abs(fp))  # monotone
            if rng.random() < 0.3:
                fp[1] = fp[0]  # a flat piece
            x = np.linspace(xp[0], xp[-1], 41)
            assert np.allclose(_smooth(x, xp, fp), PchipInterpolator(xp, fp)(x), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("term", ["torque", "effort", "force"])
def test_a_codesign_of_a_plain_urdf_maps_every_running_term(tmp_path, term):
    """A link mass of a plain URDF as a design variable: the running terms' mapped integrands take the design too
    (the torque's inverse dynamics depends on it; before, the mapped integrand left it a free symbol)."""
    from test_design import _pendulum_schedule

    path = _pendulum_schedule(tmp_path, f"[{{term: {term}}}]",
                              'design:\n  m2: {urdf: "link link2 mass", bounds: [0.2, 2.0]}\n')
    _same_nlp(load_schedule(path, {}).to_problem())
