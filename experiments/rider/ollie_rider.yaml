# A rider who jumps (issue 26): the ollie of Heinen, Brockie, ten Broek, van der Kruk & Moore (Sports
# Engineering 2024) on the model skateboard_rider.urdf.xacro: an 80 kg rider (a point mass at the hip) with two
# legs, Cartesian actuators from the hip to two feet of 0.1 kg that stand on the board: the back foot on the
# tail, the front foot on the deck (contacts between bodies, with friction: mu 0.8, as theirs).  No actuator
# takes an impulse at any impact (every leg joint free at the tail strike): the feet's contacts carry what the
# impact needs.  The legs' limits are Heinen et al.'s, from countermovement jumps (per kg of rider): the sum
# of the vertical leg forces within +-32.61 m_h N, its rate within [-41.8, 196.41] m_h N/s and the sum of the
# legs' vertical powers within +-54.62 m_h W while the rider loads and pops the board (their code's limits;
# 66.55 m_h W is in their text), each leg's horizontal force within +-200 N, the legs 0.466-1.13 m long.
#
#   ollie-mb solve --schedule experiments/rider/ollie_rider.yaml --out runs/rider
#
# Their objective: the ollie height, the height above the ground of the middle of the wheels' contact points
# (the frame ollie_point) at the apex, the board level and still vertically there.
name: ollie_rider

model:
  path: skateboard_rider.urdf.xacro
  args: {m_h: "${m_h}"}

parameters:
  m_h: 80.0              # rider mass (kg)
  mu_foot: 0.8           # foot-board friction (grip tape), static and sliding (Heinen et al.)
  e: 0.8                 # restitution of the tail strike
  knots: 30              # knots per phase
  F_max_per_kg: 32.61    # the legs' vertical force (N per kg of rider)
  rate_min_per_kg: -41.8 # its rate of change (N/s per kg)
  rate_max_per_kg: 196.41
  P_max_per_kg: 54.62    # the legs' vertical power (W per kg)
  F_x_max: 200.0         # each leg's horizontal force (N)
  l_min: 0.466           # leg length, hip to foot, vertically (m)
  l_max: 1.13
  l_crouch: 0.92         # the shortest leg while loading and popping: 1.13 m less Heinen et al.'s 0.21 m push
  effort_weight: 1.0e-4  # a small integral of the legs' squared efforts (/ the weight): keeps the indifferent motion regular

joints:
  # The legs are force-controlled: their efforts (N) are the controls, finite at every instant (no impulse at
  # any impact); their motion is what the dynamics make of it.  Everything else is free.
  back_leg_x: {control: effort, position: [-0.6, 0.6], effort: ["${-F_x_max}", "${F_x_max}"]}
  front_leg_x: {control: effort, position: [-0.6, 0.6], effort: ["${-F_x_max}", "${F_x_max}"]}
  back_leg_l: {control: effort, position: ["${l_min}", "${l_max}"], effort: ["${-F_max_per_kg * m_h}", "${F_max_per_kg * m_h}"]}
  front_leg_l: {control: effort, position: ["${l_min}", "${l_max}"], effort: ["${-F_max_per_kg * m_h}", "${F_max_per_kg * m_h}"]}

actuator_limits:
  legs:                  # both legs' vertical pushes together
    joints: [back_leg_l, front_leg_l]
    effort: ["${-F_max_per_kg * m_h}", "${F_max_per_kg * m_h}"]
  legs_loading:          # while the rider loads and pops: the force's rate, the legs' power together ...
    joints: [back_leg_l, front_leg_l]
    rate: ["${rate_min_per_kg * m_h}", "${rate_max_per_kg * m_h}"]
    power: ["${-P_max_per_kg * m_h}", "${P_max_per_kg * m_h}"]
    phases: [load, pop]
  legs_loading_apart:    # ... and apart (|P_back - P_front| too: together |P_back| + |P_front| <= P_max)
    joints: [back_leg_l, front_leg_l]
    weights: [1, -1]
    power: ["${-P_max_per_kg * m_h}", "${P_max_per_kg * m_h}"]
    phases: [load, pop]

points:
  front: {frame: front_axle, height: "${r_w}"}     # the wheels' lowest points (frictionless, as Heinen's)
  back: {frame: back_axle, height: "${r_w}"}
  tail: {frame: tail_tip}
  nose: {frame: nose_tip}
  back_foot: {frame: back_foot, surface_frame: tail_surface, mu: "${mu_foot}"}   # on the tail's top
  front_foot: {frame: front_foot, surface_frame: deck, mu: "${mu_foot}"}         # on the deck

phases:
  - name: load           # standing on the board, both wheels down: the rider crouches and pushes
    contacts: [front, back, back_foot, front_foot]
    friction: {back_foot: stick, front_foot: stick}
    position: {back_leg_l: ["${l_crouch}", "${l_max}"], front_leg_l: ["${l_crouch}", "${l_max}"]}
    knots: "${knots}"
    duration: [0.1, 1.2]
    guess: {rider_z: 1.0}      # hints for the default guess at the phase's end: crouched
  - name: pop            # the front wheel leaves: the board pitches about the back wheel
    contacts: [back, back_foot, front_foot]
    friction: {back_foot: stick, front_foot: stick}
    position: {back_leg_l: ["${l_crouch}", "${l_max}"], front_leg_l: ["${l_crouch}", "${l_max}"]}
    knots: "${knots}"
    duration: [0.01, 0.6]
    enter:
      - liftoff: front
    guess: {phi: 0.55, rider_z: 1.2}   # the tail down, the legs extended
  - name: rise           # the tail strikes; the board and the rider rise to the apex
    contacts: [back_foot, front_foot]
    friction: {back_foot: stick, front_foot: stick}
    position: {phi: ["${-pi/2}", "${pi/4}"]}   # the board's pitch on the way up (Heinen et al.'s bound)
    knots: "${knots}"
    duration: [0.01, 1.0]
    enter:
      - touchdown: tail
        law: newton
        restitution: "${e}"
      - liftoff: back
    guess: {phi: 0, z: 0.7, rider_z: 1.5}   # the apex

initial:                 # standing still on the board, level on its wheels
  position: {x: 0, z: "${r_w + d_tr - d_com}", phi: 0, rider_x: -0.05, back_leg_x: -0.29, front_leg_x: 0.2}
  velocity: {x: 0, z: 0, phi: 0, rider_x: 0, rider_z: 0, back_leg_x: 0, back_leg_l: 0, front_leg_x: 0, front_leg_l: 0}
  acceleration: {x: 0, z: 0, phi: 0, rider_x: 0, rider_z: 0, back_leg_x: 0, back_leg_l: 0, front_leg_x: 0, front_leg_l: 0}

constraints:
  - at: {phase: rise, knot: end}    # the apex: the board level, still vertically
    joint: phi
    min: 0
    max: 0
  - at: {phase: rise, knot: end}
    joint: z
    derivative: 1
    min: 0
    max: 0

objective:
  - term: maximize
    frame: ollie_point
    axis: z
    at: {phase: rise, knot: end}
    weight: 1.0
  - term: effort
    weight: "${effort_weight}"

report:
  ollie_height: {frame: ollie_point, axis: z, at: {phase: rise, knot: end}}
  pop: {phase_start: rise}

figures:
  ollie_height: {unit: m, description: "the middle of the wheels' contact points above the ground at the apex (Heinen et al.'s ollie height)", solution_key: true}
  pop: {unit: s, label: tail strike, mark: true}

transcription:
  rule: trapezoidal

solver:
  max_iter: 3000
  tol: 1.0e-8
  start: cold
