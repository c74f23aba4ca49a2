# A planar hopper jumps forwards with friction (issue 25's forward hopper): it stands on its foot, pushes
# off with the leg (a hip motor and a prismatic knee), flies, and its foot lands 0.3 m further on, sticking
# on the ground (Coulomb friction, mu) throughout both stances.  With mu = 0 the ground can push only
# upwards, so nothing moves the hopper forwards: no solution (ollie-mb solve ... --set mu=0).
#
#   ollie-mb solve --schedule experiments/friction/hopper_forward.yaml --out runs/hop
name: hopper_forward

model:
  path: hopper_planar.urdf      # beside this file

parameters:
  mu: 0.8                # friction coefficient foot-ground
  forward: 0.3           # m: where the foot lands (it starts at x = 0), and the body ends above it
  knots: 20              # knots per phase
  leg_force: 150.0       # N: the knee motor's force limit (the hopper weighs 23.5 N)
  hip_torque: 30.0       # N m: the hip motor's torque limit
  time_weight: 1.0       # objective weight of the total duration (per s)

joints:
  hip:
    control: acceleration
    position: [-1.0, 1.0]
    acceleration: [-300, 300]
    effort: ["${-hip_torque}", "${hip_torque}"]
  knee:
    control: acceleration
    position: [-0.45, -0.15]
    acceleration: [-300, 300]
    effort: ["${-leg_force}", "${leg_force}"]

points:
  foot: {frame: foot, height: 0, mu: "${mu}"}

phases:
  - name: push
    contacts: [foot]
    knots: "${knots}"
    duration: [0.1, 1.0]
    friction: {foot: stick}
  - name: flight
    knots: "${knots}"
    duration: [0.05, 1.0]
    enter: [{liftoff: foot}]
  - name: land
    contacts: [foot]
    knots: "${knots}"
    duration: [0.1, 1.0]
    friction: {foot: stick}
    enter:
      - touchdown: foot
        law: newton
        restitution: 0
        actuators: {hip: free, knee: free}   # no motor impulse: the leg's motors are force-limited

initial:
  position: {x: 0, z: 0.3, hip: 0, knee: -0.3}
  velocity: {x: 0, z: 0, hip: 0, knee: 0}
final:
  velocity: {x: 0, z: 0, hip: 0, knee: 0}

constraints:
  - {frame: foot, axis: x, at: {phase: land, knot: start}, equals: "${forward}"}   # the foot lands 0.3 m on
  - {joint: x, at: end, equals: "${forward}"}                                       # the body above it, at rest
  - {joint: z, at: end, equals: 0.3}

objective:
  - {term: effort, weight: 1.0e-3}
  - {term: time, weight: "${time_weight}"}

report:
  push_off: {phase_start: flight}
  landing: {phase_start: land}
