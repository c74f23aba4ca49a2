# ANYmal B jumps 0.3 m forwards and 0.15 m up (Crocoddyl's reference jump, examples/quadrupedal_gaits_fwddyn.py:
# jumpHeight 0.15, jumpLength 0.3), in 3-D, four feet sticking inside friction cones (mu 0.7, 8-facet inscribed
# pyramids) while it pushes off.  The model: example-robot-data's ANYmal B on a base of six one-coordinate
# joints (x, y, z, yaw, pitch, roll: xacro/anymal_euler.urdf.xacro).  The legs' twelve motors are force-
# controlled (their torques the controls, |tau| <= 80 N m, the URDF's limit): four stuck feet close loops through
# the ground, and a finite torque makes no impulse.  It stands still in ANYmal's SRDF pose "standing", pushes
# off, flies, lands on its four feet at one instant (a plastic impact, the feet sticking after), and comes to rest 0.3 m
# further on, the base level at its standing height.
#
#   ollie-mb solve --schedule experiments/quadruped/anymal_jump.yaml --out runs/anymal
name: anymal_jump

model:
  path: anymal_euler.urdf.xacro

parameters:
  mu: 0.7                # foot-ground friction (Crocoddyl's example)
  forward: 0.3           # m: how far the base and the feet move forwards
  up: 0.15               # m: the base's rise above its standing height at the middle of the flight
  z0: 0.4792             # m: the base's standing height (the SRDF's "standing")
  knots_push: 41         # knots per phase (Crocoddyl: 10 ground knots, 20 + 20 flying, dt 0.01 s)
  knots_flight: 41
  knots_land: 41
  tau_max: 80.0          # N m: each leg motor's torque limit (the URDF's effort)
  time_weight: 0.0       # objective weight of the total duration (per s)
  accel_weight: 1.0e-4   # objective weight of the legs' squared accelerations ((rad/s^2)^2 s)

joints:                  # the knees bend as in the SRDF's pose: front ones back, hind ones forwards
  LF_HAA: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  LF_HFE: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  LF_KFE: {position: [-2.5, -0.2], control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  LH_HAA: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  LH_HFE: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  LH_KFE: {position: [0.2, 2.5], control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  RF_HAA: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  RF_HFE: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  RF_KFE: {position: [-2.5, -0.2], control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  RH_HAA: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  RH_HFE: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  RH_KFE: {position: [0.2, 2.5], control: effort, effort: ["${-tau_max}", "${tau_max}"]}

points:
  LF: {frame: LF_FOOT, height: 0, mu: "${mu}"}
  LH: {frame: LH_FOOT, height: 0, mu: "${mu}"}
  RF: {frame: RF_FOOT, height: 0, mu: "${mu}"}
  RH: {frame: RH_FOOT, height: 0, mu: "${mu}"}

phases:
  - name: push           # the four feet stick while the legs push
    contacts: [LF, LH, RF, RH]
    friction: {LF: stick, LH: stick, RF: stick, RH: stick}
    knots: "${knots_push}"
    duration: [0.1, 0.2]    # Crocoddyl's: 0.1 s
  - name: flight
    knots: "${knots_flight}"
    duration: [0.3, 0.5]    # Crocoddyl's: 0.4 s
    enter: [{liftoff: LF}, {liftoff: LH}, {liftoff: RF}, {liftoff: RH}]
  - name: land           # the four feet land at one instant (plastically, Newton's law) and stick
    contacts: [LF, LH, RF, RH]
    friction: {LF: stick, LH: stick, RF: stick, RH: stick}
    knots: "${knots_land}"
    duration: [0.1, 0.3]
    enter: [{touchdown: LF}, {touchdown: LH}, {touchdown: RF}, {touchdown: RH}]

initial:                 # standing still in the SRDF's pose (the knees follow from the feet on the ground)
  position:
    x: 0
    y: 0
    z: "${z0}"
    yaw: 0
    pitch: 0
    roll: 0
    LF_HAA: -0.1
    LF_HFE: 0.7
    LH_HAA: -0.1
    LH_HFE: -0.7
    RF_HAA: 0.1
    RF_HFE: 0.7
    RH_HAA: 0.1
    RH_HFE: -0.7
  velocity: {x: 0, y: 0, z: 0, yaw: 0, pitch: 0, roll: 0}
  acceleration: {x: 0, y: 0, z: 0, yaw: 0, pitch: 0, roll: 0}
final:                   # at rest, the base level at its standing height, 0.3 m on
  position: {x: "${forward}", y: 0, z: "${z0}", yaw: 0, pitch: 0, roll: 0}
  velocity: {x: 0, y: 0, z: 0, yaw: 0, pitch: 0, roll: 0}

constraints:
  - {at: {phase: flight, knot: middle}, joint: z, min: "${z0 + up}", max: "${z0 + up}"}   # the middle of the flight

objective:
  - term: effort         # the integral of the squared torques (/ the weight)
    weight: 1.0
  - term: acceleration   # the legs' squared accelerations: without it their light motion in flight is nearly free
    weight: "${accel_weight}"
  - term: time
    weight: "${time_weight}"

solver:
  # MUMPS with the approximate-minimum-degree ordering (IPOPT's mumps_pivot_order 0) instead of its automatic
  # choice: 27 iterations and 4.0 s of IPOPT against 325 and 67.7 s, the same optimum (to 2e-11 relative; the
  # quaternion-free base, 2 cores, load 1).  Not a global default: on the rider's ollie it stops at an
  # acceptable point that misses the schedule by 1.5e-6.
  options: {mumps_pivot_order: 0}

report:
  apex_base: {joint: z, at: {phase: flight, knot: middle}}
  takeoff: {phase_start: flight}
