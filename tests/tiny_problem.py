"""A tiny hybrid problem built in Python (no YAML), for the row-family and problem tests.

The model (a hopper): a body (2 kg) on a vertical prismatic joint ``z`` (m) from the
world, and a lower leg (0.5 kg) on a vertical prismatic joint ``leg`` (m) below it;
the frame ``foot`` is the lower leg's origin, at height ``z + leg``.  The leg is
motion-controlled (its acceleration a control, its force bounded); ``z`` is free.

The problem: standing on the foot, a hop (the foot lifts off smoothly, the body
reaches 0.35 m at the end of the flight), and a plastic landing (Newton's law, the
leg held through the impact, its impulse bounded by its force limit x 0.02 s).
"""

from __future__ import annotations

from pathlib import Path

HOPPER_URDF = """<?xml version="1.0"?>
<robot name="hopper">
  <link name="world"/>
  <link name="body">
    <inertial><mass value="2.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="z" type="prismatic">
    <parent link="world"/><child link="body"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/>
  </joint>
  <link name="lower">
    <inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="leg" type="prismatic">
    <parent link="body"/><child link="lower"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="0" effort="100" velocity="100"/>
  </joint>
  <link name="foot"/>
  <joint name="foot_joint" type="fixed"><parent link="lower"/><child link="foot"/></joint>
</robot>
"""

MASS = 2.5  # kg, body and lower leg
STANCE = 0.3  # m, the foot below the body at the start


def hopper_model(folder: Path):
    """The hopper's :class:`~ollie_mb.model.Model` (its URDF written into ``folder``)."""
    from ollie_mb.model import load_model

    path = Path(folder) / "hopper.urdf"
    path.write_text(HOPPER_URDF)
    return load_model(path)


def hop_problem(model, knots: int = 4, rule: str = "trapezoidal", **changes):
    """Stand, hop, land: the :class:`~ollie_mb.problem.HybridProblem` of the hopper, in Python."""
    from ollie_mb import problem as P

    prob = P.HybridProblem(
        model=model,
        name="hop",
        joints={"leg": P.JointLimits(control="acceleration", position=(-0.4, -0.1), acceleration=(-200.0, 200.0),
                                     effort=(-150.0, 150.0), torque_speed=P.TorqueSpeed(stall=200.0, free_speed=20.0))},
        contacts={"foot": P.Contact("foot", 0.0)},
        phases=(P.Phase("stand", ("foot",), knots, duration=(0.05, 1.0)),
                P.Phase("fly", (), knots, duration=(0.05, 1.0)),
                P.Phase("land", ("foot",), knots, duration=(0.05, 1.0))),
        events=(P.Event("fly", liftoffs=("foot",)),
                P.Event("land", impact=P.Impact("foot", "newton", 0.0, actuators={"leg": P.ImpactActuator("hold", 0.02)}))),
        initial=P.Boundary(position={"leg": -STANCE}, velocity={"z": 0.0, "leg": 0.0}),
        final=P.Boundary(velocity={"z": 0.0, "leg": 0.0}),
        constraints=(P.KnotBound(P.Quantity(joint="z"), P.Knot("end", "fly"), 0.35, 0.35),),
        terms=(P.Term("effort"), P.Term("time", 1.0)),
        rule=rule,
    )
    return prob.replace(**changes) if changes else prob


HOP_YAML = """
name: hop
model: {{path: hopper.urdf}}
joints:
  leg: {{control: acceleration, position: [-0.4, -0.1], acceleration: [-200, 200], effort: [-150, 150], torque_speed: {{stall: 200, free_speed: 20}}}}
points:
  foot: {{frame: foot, height: 0}}
phases:
  - {{name: stand, contacts: [foot], knots: {knots}, duration: [0.05, 1.0]}}
  - {{name: fly, knots: {knots}, duration: [0.05, 1.0], enter: [{{liftoff: foot}}]}}
  - name: land
    contacts: [foot]
    knots: {knots}
    duration: [0.05, 1.0]
    enter: [{{touchdown: foot, law: newton, restitution: 0, actuators: {{leg: {{law: hold, duration: 0.02}}}}}}]
initial: {{position: {{leg: -0.3}}, velocity: {{z: 0, leg: 0}}}}
final: {{velocity: {{z: 0, leg: 0}}}}
constraints:
  - {{joint: z, at: {{phase: fly, knot: end}}, equals: 0.35}}
objective: [{{term: effort}}, {{term: time, weight: 1.0}}]
transcription: {{rule: {rule}}}
"""
