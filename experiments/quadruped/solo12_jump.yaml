# Solo-12 (example-robot-data, 2.5 kg) jumps as ANYmal does in anymal_jump.yaml: the same schedule, another robot,
# nothing in the layer changed.  The base of six joints: xacro/solo12_euler.urdf.xacro.  Solo's SRDF pose
# "standing" (base at 0.235 m); its feet frames are 0.0191 m above the ground there (the feet's centres), so the
# points touch at that height.  Torques within 2.7 N m (Solo's motors' peak; the URDF says 1000).
#
#   ollie-mb solve --schedule experiments/quadruped/solo12_jump.yaml --out runs/solo
name: solo12_jump

model:
  path: solo12_euler.urdf.xacro

parameters:
  mu: 0.7                # foot-ground friction (Crocoddyl's example)
  forward: 0.3           # m: how far the base and the feet move forwards
  up: 0.15               # m: the base's rise above its standing height at the middle of the flight
  z0: 0.235              # m: the base's standing height (the SRDF's "standing")
  foot_z: 0.0191         # m: the feet frames' height in that pose (the feet's centres)
  knots_push: 41         # knots per phase (Crocoddyl: 10 ground knots, 20 + 20 flying, dt 0.01 s)
  knots_flight: 41
  knots_land: 81          # the light robot's landing: on 41 knots verify finds 29 mrad (tol 1)
  tau_max: 2.7           # N m: each leg motor's torque limit (Solo's peak)
  time_weight: 0.0       # objective weight of the total duration (per s)
  accel_weight: 1.0e-4   # objective weight of the legs' squared accelerations ((rad/s^2)^2 s)

joints:                  # the knees bend as in the SRDF's pose: front ones back, hind ones forwards
  FL_HAA: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  FL_HFE: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  FL_KFE: {position: [-3.0, -0.2], control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  HL_HAA: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  HL_HFE: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  HL_KFE: {position: [0.2, 3.0], control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  FR_HAA: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  FR_HFE: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  FR_KFE: {position: [-3.0, -0.2], control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  HR_HAA: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  HR_HFE: {control: effort, effort: ["${-tau_max}", "${tau_max}"]}
  HR_KFE: {position: [0.2, 3.0], control: effort, effort: ["${-tau_max}", "${tau_max}"]}

points:
  FL: {frame: FL_FOOT, height: "${foot_z}", mu: "${mu}"}
  HL: {frame: HL_FOOT, height: "${foot_z}", mu: "${mu}"}
  FR: {frame: FR_FOOT, height: "${foot_z}", mu: "${mu}"}
  HR: {frame: HR_FOOT, height: "${foot_z}", mu: "${mu}"}

phases:
  - name: push           # the four feet stick while the legs push
    contacts: [FL, HL, FR, HR]
    friction: {FL: stick, HL: stick, FR: stick, HR: stick}
    knots: "${knots_push}"
    duration: [0.1, 0.2]    # Crocoddyl's: 0.1 s
  - name: flight
    knots: "${knots_flight}"
    duration: [0.3, 0.5]    # Crocoddyl's: 0.4 s
    enter: [{liftoff: FL}, {liftoff: HL}, {liftoff: FR}, {liftoff: HR}]
  - name: land           # the four feet land at one instant (plastically, Newton's law) and stick
    contacts: [FL, HL, FR, HR]
    friction: {FL: stick, HL: stick, FR: stick, HR: stick}
    knots: "${knots_land}"
    duration: [0.1, 0.3]
    enter: [{touchdown: FL}, {touchdown: HL}, {touchdown: FR}, {touchdown: HR}]

initial:                 # standing still in the SRDF's pose (the knees follow from the feet on the ground)
  position:
    x: 0
    y: 0
    z: "${z0}"
    yaw: 0
    pitch: 0
    roll: 0
    FL_HAA: 0.1
    FL_HFE: 0.8
    HL_HAA: 0.1
    HL_HFE: -0.8
    FR_HAA: -0.1
    FR_HFE: 0.8
    HR_HAA: -0.1
    HR_HFE: -0.8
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
