"""Each row family of the transcription on a tiny problem built in Python (tests/tiny_problem.py).

The hopper (a 2 kg body on a free vertical joint ``z``, a 0.5 kg lower leg on a
motion-controlled vertical joint ``leg``, the foot at height ``z + leg``) stands,
hops and lands.  Each family is called on its own layout and constraint set; the
test counts its rows, reads their labels, and evaluates them at points whose
values follow from the physics alone (a body at rest on its leg, a motion at
constant velocity, a plastic landing's impulse ``m v``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from tiny_problem import MASS, STANCE, hop_problem, hopper_model

from ollie_mb import problem as P
from ollie_mb.transcription.constraints import design_constraint_rows, knot_constraint_rows
from ollie_mb.transcription.contacts import clearance_rows, contact_rows
from ollie_mb.transcription.costs import objective
from ollie_mb.transcription.dynamics import dynamics_rows
from ollie_mb.transcription.formulation import transcribe
from ollie_mb.transcription.impacts import IMPULSE_TIME, transition_rows
from ollie_mb.transcription.layout import lay_out
from ollie_mb.transcription.limits import limit_rows
from ollie_mb.transcription.rules import RULES, get_rule, integration_rows
from ollie_mb.transcription.variables import ConstraintSet

G0 = 9.81
N = 4  # knots per phase


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    return hopper_model(tmp_path_factory.mktemp("hopper"))


@pytest.fixture(scope="module")
def sym(model):
    return model.symbolic(["foot"])


def layout(model, sym, rule="trapezoidal", **changes):
    prob = hop_problem(model, knots=N, rule=rule, **changes)
    return lay_out(prob, sym, get_rule(rule))


def rows_at(lay, G, x):
    """The values of ``G``'s rows at the variable vector ``x`` (of ``lay``)."""
    return np.asarray(ca.Function("g", [lay.V.x], [G.g])(x)).ravel()


def standing_point(lay):
    """Every knot at rest on the ground (leg -0.3 m, body 0.3 m), the foot carrying the whole weight
    (force / W = 1), every step 0.1 s."""
    x = np.zeros(lay.V.size)
    for k in range(lay.T):
        x[lay.q_idx[k]] = [STANCE, -STANCE]
        for c, i in lay.f_idx[k].items():
            x[i] = 1.0
    for L in lay.phases:
        x[L.h_all] = 0.1
    return x


def test_layout_counts_and_shares(model, sym):
    lay = layout(model, sym)
    assert lay.T == 3 * N
    assert lay.W == pytest.approx(MASS * G0)
    # steps 3 x (N-1); q shared at the two phase boundaries; v, a everywhere; forces where the foot is down
    assert lay.V.size == 3 * (N - 1) + 2 * (3 * N - 2) + 2 * 3 * N + 2 * 3 * N + 2 * N
    assert (lay.q_idx[N] == lay.q_idx[N - 1]).all() and (lay.q_idx[2 * N] == lay.q_idx[2 * N - 1]).all()
    assert (lay.v_idx[N] != lay.v_idx[N - 1]).all()
    assert lay.controlled == [1] and lay.free == [0]
    lb, ub = lay.V.lb, lay.V.ub
    assert lb[lay.q_idx[0][1]] == ub[lay.q_idx[0][1]] == -STANCE           # initial leg position
    assert (lb[lay.v_idx[-1]] == 0).all() and (ub[lay.v_idx[-1]] == 0).all()  # final velocities
    assert (lb[lay.q_idx[5][1]], ub[lay.q_idx[5][1]]) == (-0.4, -0.1)       # the leg's position bounds
    # the smooth lift-off: the foot's force is 0 at the stand's last knot; elsewhere >= 0
    i = lay.f_idx[N - 1]["foot"]
    assert lb[i] == ub[i] == 0
    assert lb[lay.f_idx[0]["foot"]] == 0 and ub[lay.f_idx[0]["foot"]] == np.inf
    assert lay.touching_at_end == {0: set(), 1: {"foot"}}


def test_dynamics_rows_hold_at_rest_on_the_foot(model, sym):
    """The free joint's row is (M a + b - J^T f)_z / W: 0 when the foot carries the weight, 1 without it."""
    lay = layout(model, sym)
    G = ConstraintSet()
    L = lay.phases[0]
    for k in range(L.start, L.end + 1):
        dynamics_rows(lay, G, L, k)
    assert G.labels == [f"phase stand, knot {i}: dynamics of joint z" for i in range(N)]
    x = standing_point(lay)
    assert np.allclose(rows_at(lay, G, x), 0, atol=1e-12)
    x[[lay.f_idx[k]["foot"] for k in range(N)]] = 0.0
    assert np.allclose(rows_at(lay, G, x), 1.0)


def test_contact_rows(model, sym):
    """Trapezoidal: zero normal acceleration at every knot of a contact phase; at the first knot also
    on the ground (the initial conditions leave z free) -- not at rest: v is fixed, so that is a check."""
    lay = layout(model, sym)
    G = ConstraintSet()
    for L in lay.phases:
        for k in range(L.start, L.end + 1):
            contact_rows(lay, G, L, k)
    acc = [lab for lab in G.labels if "does not accelerate" in lab]
    assert len(acc) == 2 * N and len(G.labels) == 2 * N + 1
    assert "phase stand, knot 0: contact foot on the ground" in G.labels
    x = standing_point(lay)
    assert np.allclose(rows_at(lay, G, x), 0, atol=1e-12)
    x[lay.a_idx[1]] = [1.0, 0.5]  # the foot accelerates at a_z + a_leg
    x[lay.q_idx[0][0]] = STANCE + 0.02  # the body 2 cm high: the foot above the ground
    g = dict(zip(G.labels, rows_at(lay, G, x)))
    assert g["phase stand, knot 1: contact foot does not accelerate off the ground"] == pytest.approx(1.5)
    assert g["phase stand, knot 0: contact foot on the ground"] == pytest.approx(0.02)


def test_euler_holds_contacts_at_position_level(model, sym):
    lay = layout(model, sym, rule="euler")
    G = ConstraintSet()
    L = lay.phases[0]
    for k in range(L.start, L.end + 1):
        contact_rows(lay, G, L, k)
    assert G.labels == ["phase stand, knot 0: contact foot on the ground"] + [
        f"phase stand, knot {i}: contact foot on the ground" for i in range(1, N)]  # last knot: smooth lift-off, force 0


def test_clearance_rows(model, sym):
    """In the flight the foot stays at or above the ground, except at the shared first knot and at the last
    (where the landing's touchdown row holds it)."""
    lay = layout(model, sym)
    G = ConstraintSet()
    for L in lay.phases:
        for k in range(L.start, L.end + 1):
            clearance_rows(lay, G, L, k)
    assert G.labels == [f"phase fly, knot {i}: clearance of foot" for i in (1, 2)]
    assert (G.lb == 0).all() and (G.ub == np.inf).all()
    x = standing_point(lay)
    x[lay.q_idx[N + 1][0]] = STANCE + 0.05
    assert rows_at(lay, G, x) == pytest.approx([0.05, 0.0])


def test_limit_rows_read_the_leg_force(model, sym):
    """At rest the leg carries the body's weight: its force is -m_body g (the lower leg pushes down); the
    torque-speed line at v = 0 reads +-force; the peak-torque epigraph appears only when a term asks for it."""
    lay = layout(model, sym)
    G = ConstraintSet()
    L = lay.phases[0]
    tau = dynamics_rows(lay, ConstraintSet(), L, 1)
    limit_rows(lay, G, L, 1, tau)
    assert G.labels == ["phase stand, knot 1: effort of leg"] + ["phase stand, knot 1: torque-speed limit of leg"] * 4
    assert (G.lb[0], G.ub[0]) == (-150, 150) and (G.ub[1:] == 200).all()
    g = rows_at(lay, G, standing_point(lay))
    assert g[0] == pytest.approx(-2.0 * G0)
    assert g[1:] == pytest.approx([-2.0 * G0, -2.0 * G0, 2.0 * G0, 2.0 * G0])
    peak = layout(model, sym, terms=(P.Term("peak_torque"),))
    G = ConstraintSet()
    limit_rows(peak, G, peak.phases[0], 1, dynamics_rows(peak, ConstraintSet(), peak.phases[0], 1))
    assert sum("peak torque bounds" in lab for lab in G.labels) == 2


@pytest.mark.parametrize("rule", sorted(RULES))
def test_integration_rows_vanish_on_a_constant_velocity(model, sym, rule):
    """Every rule is exact for q = q0 + v t, a = 0 (Hermite-Simpson with its midpoint); a wrong
    position at one knot shows in that interval's position defect, divided by the nominal step."""
    lay = layout(model, sym, rule=rule)
    G = ConstraintSet()
    L = lay.phases[1]
    for k in range(L.start, L.end + 1):
        integration_rows(lay, G, L, k)
    per = 4 if lay.rule.midpoint else 2  # defect blocks per interval, nv rows each
    # a midpoint's own rows: dynamics of z, the foot's clearance, the leg's effort and torque-speed line
    own = 7 if lay.rule.midpoint else 0
    assert len(G.labels) == (N - 1) * (per * 2 + own) + (N - 2)
    assert sum("equal time steps" in lab for lab in G.labels) == N - 2
    defect = [i for i, lab in enumerate(G.labels) if "integration" in lab or ": midpoint " in lab or "equal" in lab]
    assert len(defect) == (N - 1) * per * 2 + (N - 2)
    h, v = 0.1, np.array([0.4, -0.2])
    x = np.zeros(lay.V.size)
    x[L.h_all] = h
    for k in range(L.start, L.end + 1):
        x[lay.q_idx[k]] = [0.3, -0.3] + v * h * (k - L.start)
        x[lay.v_idx[k]] = v
        m = lay.mids[k]
        if m is not None:
            x[m.q_idx] = [0.3, -0.3] + v * h * (k - L.start + 0.5)
            x[m.v_idx] = v
    assert np.allclose(rows_at(lay, G, x)[defect], 0, atol=1e-12)
    x[lay.q_idx[L.start + 2][0]] += 0.01
    g = dict(zip(G.labels, rows_at(lay, G, x)))
    hn = lay.h_nominal[L.index]
    assert g["phase fly, knots 1-2: integration of q[z]"] == pytest.approx(0.01 / hn)


def test_rules_interpolate_what_their_defects_integrate():
    """Trapezoidal: exact for a constant acceleration; Hermite-Simpson: exact for a cubic; Euler: linear."""
    h = 0.5
    q0, v0, a = np.array([0.1]), np.array([0.3]), 2.0
    q1, v1 = q0 + v0 * h + 0.5 * a * h * h, v0 + a * h
    q, v = RULES["trapezoidal"].interpolate(0.3, h, q0, v0, q1, v1)
    t = 0.3 * h
    assert q == pytest.approx(q0 + v0 * t + 0.5 * a * t * t) and v == pytest.approx(v0 + a * t)
    cubic = lambda t: 1 - t + 2 * t**2 - 3 * t**3  # noqa: E731
    dcubic = lambda t: -1 + 4 * t - 9 * t**2  # noqa: E731
    q, v = RULES["hermite_simpson"].interpolate(0.7, h, cubic(0), dcubic(0), cubic(h), dcubic(h))
    assert q == pytest.approx(cubic(0.7 * h)) and v == pytest.approx(dcubic(0.7 * h))
    q, v = RULES["euler"].interpolate(0.25, h, 0.0, 5.0, 1.0, 2.0)
    assert (q, v) == (0.25, 2.0)


def test_transition_rows_liftoff_and_plastic_landing(model, sym):
    """Entering the flight smoothly: velocities continuous (the foot's force is 0 before, a bound).  The landing (plastic, the
    leg held): the foot on the ground, the body's momentum balance, the leg's velocity held, the
    restitution; falling at 1 m/s the impulse that stops it is m v = 2.5 N s."""
    lay = layout(model, sym)
    G = ConstraintSet()
    trs = transition_rows(lay, G)
    assert [tr.phase for tr in trs] == [1, 2]
    assert trs[0].touchdown is None and trs[0].liftoffs == ["foot"]
    assert trs[1].touchdown.touchdown == "foot" and trs[1].stay == []
    assert G.labels == [
        "entering phase fly: velocity of z continuous", "entering phase fly: velocity of leg continuous",
        "entering phase land: foot touches the ground",
        "entering phase land: impact momentum of joint z",
        "entering phase land: actuator holds v[leg]",
        "entering phase land: restitution at foot",
        "entering phase land: impulse of leg within its effort limit x impact duration",
    ] + ["entering phase land: impulse of leg within its effort limit x impact duration (torque-speed line)"] * 4
    assert len(trs[1].impulse_idx) == 1 and trs[1].actuators["leg"] == (P.ImpactActuator("hold", 0.02), True)
    x = np.zeros(lay.V.size)
    e, s = 2 * N - 1, 2 * N
    x[lay.q_idx[e]] = [STANCE, -STANCE]
    x[lay.v_idx[e]] = [-1.0, 0.0]
    x[lay.v_idx[s]] = [0.0, 0.0]
    x[trs[1].impulse_idx] = MASS * 1.0 / (lay.W * IMPULSE_TIME)
    g = rows_at(lay, G, x)
    assert g[2:6] == pytest.approx([0, 0, 0, 0], abs=1e-12)
    # the leg's impulse stops the body: -m_body x 1 m/s = -2 N s, within 150 N x 0.02 s
    scale = lay.W * IMPULSE_TIME
    assert g[6] * scale == pytest.approx(-2.0) and G.lb[6] * scale == pytest.approx(-3.0)
    x[trs[1].impulse_idx] *= 0.5  # half the impulse leaves half the momentum (over W x 0.1 s)
    g = dict(zip(G.labels, rows_at(lay, G, x)))
    assert g["entering phase land: impact momentum of joint z"] == pytest.approx(0.5 * MASS / (lay.W * IMPULSE_TIME))


def test_guard_rows_in_a_python_problem(model, sym):
    """The guard at the landing: v+[z] = -e v-[z], v+[leg] = v-[leg]; the foot approaching."""
    guard = P.Event("land", impact=P.Impact("foot", "guard", 0.5, joint="z"))
    free_leg = P.JointLimits(control="acceleration", acceleration=(-200.0, 200.0))  # the guard holds it unbounded
    lay = layout(model, sym, events=(P.Event("fly", liftoffs=("foot",)), guard), joints={"leg": free_leg})
    G = ConstraintSet()
    transition_rows(lay, G)
    rows = [i for i, lab in enumerate(G.labels) if "guard law" in lab]
    assert [G.labels[i] for i in rows] == ["entering phase land: guard law on v[z]", "entering phase land: guard law on v[leg]"]
    x = np.zeros(lay.V.size)
    x[lay.v_idx[2 * N - 1]] = [-1.0, 0.2]
    x[lay.v_idx[2 * N]] = [0.5, 0.2]
    assert rows_at(lay, G, x)[rows] == pytest.approx([0, 0], abs=1e-12)
    x[lay.v_idx[2 * N]] = [0.7, 0.1]
    assert rows_at(lay, G, x)[rows] == pytest.approx([0.2, -0.1])


def test_knot_and_design_constraint_rows(model, sym):
    lay = layout(model, sym)
    G = ConstraintSet()
    knot_constraint_rows(lay, G)
    design_constraint_rows(lay, G)  # the hopper has no design: no rows
    assert G.labels == [f"constraints[0]: z at knot {2 * N - 1}"]
    assert (G.lb[0], G.ub[0]) == (0.35, 0.35)
    x = np.zeros(lay.V.size)
    x[lay.q_idx[2 * N - 1][0]] = 0.42
    assert rows_at(lay, G, x) == pytest.approx([0.42])


@pytest.mark.parametrize("rule", ["trapezoidal", "hermite_simpson"])
def test_costs(model, sym, rule):
    """time: the total duration; effort: the integral of a_leg^2 (exact for a constant a_leg), with the
    rule's quadrature (Simpson's midpoint included)."""
    lay = layout(model, sym, rule=rule, terms=(P.Term("time", 2.0), P.Term("effort", 0.5)))
    f = ca.Function("f", [lay.V.x], [objective(lay)])
    x = np.zeros(lay.V.size)
    steps = [0.1, 0.2, 0.05]
    for L, h in zip(lay.phases, steps):
        x[L.h_all] = h
    duration = sum(h * (N - 1) for h in steps)
    assert float(f(x)) == pytest.approx(2.0 * duration)
    for k in range(lay.T):
        x[lay.a_idx[k][1]] = 3.0
        if lay.mids[k] is not None:
            x[lay.mids[k].a_idx[1]] = 3.0
    assert float(f(x)) == pytest.approx(2.0 * duration + 0.5 * 9.0 * duration)


def test_transcribe_walks_every_family(model, sym):
    """The whole NLP is the families' rows together, in knot order, then transitions and constraints."""
    nlp = transcribe(hop_problem(model, knots=N), sym=sym)
    fams = {"entering": 0, "dynamics": 0, "contact": 0, "clearance": 0, "effort": 0, "torque-speed": 0, "integration": 0,
            "equal time steps": 0, "constraints[": 0}
    for lab in nlp.g_labels:
        for k in fams:
            if k in lab:
                fams[k] += 1
                break
    assert fams == {"dynamics": 3 * N, "contact": 2 * N + 1, "clearance": 2, "effort": 3 * N, "torque-speed": 4 * 3 * N,
                    "integration": 3 * (N - 1) * 4, "equal time steps": 3 * (N - 2), "entering": 11, "constraints[": 1}
    assert len(nlp.g_labels) == sum(fams.values())
    assert nlp.g_labels[-1].startswith("constraints[0]")


def test_pack_unpack_round_trip(model, sym):
    nlp = transcribe(hop_problem(model, knots=N), sym=sym)
    rng = np.random.default_rng(3)
    T = nlp.total_knots
    q = np.column_stack([rng.uniform(0.2, 0.4, T), rng.uniform(-0.35, -0.15, T)])
    q[N], q[2 * N] = q[N - 1], q[2 * N - 1]  # shared at the phase boundaries
    q[0, 1] = -STANCE
    v, a = rng.uniform(-1, 1, (T, 2)), rng.uniform(-5, 5, (T, 2))
    v[0], v[-1] = 0, 0
    v[0, 0] = 0
    force = rng.uniform(1, 30, T)
    force[N:2 * N] = 0  # in the air
    force[N - 1] = 0    # the smooth lift-off
    h = [0.08, 0.07, 0.09]
    imp = [None, np.array([3.3])]
    x = nlp.pack(q, v, a, {"foot": force}, h, impulses=imp)
    assert (x >= nlp.lbx).all() and (x <= nlp.ubx).all()
    d = nlp.unpack(x)
    assert np.allclose(d["q"], q) and np.allclose(d["v"], v) and np.allclose(d["a"], a)
    assert np.allclose(d["forces"]["foot"], force) and d["h"] == pytest.approx(h)
    assert d["impulses"][0] is None and d["impulses"][1] == pytest.approx([3.3])
    assert d["t"][N] == d["t"][N - 1] == pytest.approx(3 * 0.08)  # the transition takes no time
    assert list(d["phase"]) == [0] * N + [1] * N + [2] * N
    assert np.allclose(nlp.pack(**{k: d[k] for k in ("q", "v", "a", "forces", "h", "impulses")}), x)
