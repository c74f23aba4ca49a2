# A rider who jumps (issue 26): the ollie of Heinen, Brockie, ten Broek, van der Kruk & Moore (Sports
# Engineering 2024) on the model skateboard_rider.urdf.xacro: an 80 kg rider, a point mass at the hip with two
# legs, Cartesian actuators from the hip to two feet of 1 kg that stand on the board: the back foot on the
# tail, the front foot on the deck (contacts between bodies, mu 0.8 as theirs).  The legs are force-controlled:
# no actuator takes an impulse at any impact (reported: 0 at the tail strike), the feet's contacts carry what
# the impact needs.  The legs' limits are Heinen et al.'s, from countermovement jumps (per kg of rider): the sum
# of the vertical leg forces within +-32.61 m N, its rate within [-41.8, 196.41] m N/s, and the legs'
# vertical powers |P_back| + |P_front| <= 54.62 m W while the rider loads and pops the board (their code's
# limits; 66.55 m W is in their text); each leg's horizontal force within +-200 N; the legs 0.466-1.13 m long,
# 0.92-1.13 m while loading and popping.
#
#   ollie-mb solve --schedule experiments/schedules/ollie_rider.yaml --out runs/rider
#
# The objective is theirs: the ollie height, the height above the ground of the middle of the wheels' contact
# points (the frame ollie_point) at the apex, the board level and still vertically there.  The feet, as
# declared below: the back foot sticks on the tail throughout; the front foot sticks while the rider loads,
# slides freely (frictionless) while the tail goes down, and slides to the nose with friction while the board
# rises (the drag of the grip tape).  What this gives against Heinen et al.'s 0.876 m, and why it differs,
# measured: experiments/rider/README.md.
name: ollie_rider

model:
  path: skateboard_rider.urdf.xacro
  args: {m_h: "${m_rider - 2 * m_foot}", m_f: "${m_foot}"}   # the hip carries the rider less the feet

parameters:
  m_rider: 80.0          # the rider's mass (kg): Heinen et al.'s m_h
  m_foot: 1.0            # one foot's mass (kg; a foot is 1.4 % of the body, Dempster), part of the rider's
  mu_foot: 0.8           # foot-board friction (grip tape), static and sliding (Heinen et al.)
  e: 0.8                 # restitution of the tail strike
  knots_load: 100        # knots per phase: the loading is long and slow,
  knots_pop: 40          # the pop short (~0.05 s),
  knots_rise: 150        # the rise fast: with 100 knots verify finds 1.2 mrad (tol 1) in its pitch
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
  back_leg_l: {control: effort, position: ["${l_min}", "${l_max}"], effort: ["${-F_max_per_kg * m_rider}", "${F_max_per_kg * m_rider}"]}
  front_leg_l: {control: effort, position: ["${l_min}", "${l_max}"], effort: ["${-F_max_per_kg * m_rider}", "${F_max_per_kg * m_rider}"]}

actuator_limits:
  legs:                  # both legs' vertical pushes together
    joints: [back_leg_l, front_leg_l]
    effort: ["${-F_max_per_kg * m_rider}", "${F_max_per_kg * m_rider}"]
  legs_loading:          # while the rider loads and pops: the force's rate, the legs' power together ...
    joints: [back_leg_l, front_leg_l]
    rate: ["${rate_min_per_kg * m_rider}", "${rate_max_per_kg * m_rider}"]
    power: ["${-P_max_per_kg * m_rider}", "${P_max_per_kg * m_rider}"]
    phases: [load, pop]
  legs_loading_apart:    # ... and apart (|P_back - P_front| too: together |P_back| + |P_front| <= P_max)
    joints: [back_leg_l, front_leg_l]
    weights: [1, -1]
    power: ["${-P_max_per_kg * m_rider}", "${P_max_per_kg * m_rider}"]
    phases: [load, pop]

points:
  front: {frame: front_axle, height: "${r_w}"}     # the wheels' lowest points (frictionless, as Heinen's)
  back: {frame: back_axle, height: "${r_w}"}
  tail: {frame: tail_tip}
  nose: {frame: nose_tip}
  # the feet on the board, each on its own patch: the back foot on the tail's top (from its pocket, x = 0 in
  # tail_surface's axes, to its tip), the front foot on the flat deck (between the pockets)
  back_foot: {frame: back_foot, surface_frame: tail_surface, mu: "${mu_foot}", along: ["${-l_t}", 0]}
  front_foot: {frame: front_foot, surface_frame: deck, mu: "${mu_foot}", along: ["${-l_f / 2}", "${l_f / 2}"]}

phases:
  - name: load           # standing on the board, both wheels down: the rider crouches and pushes
    contacts: [front, back, back_foot, front_foot]
    friction: {back_foot: stick, front_foot: stick}
    position: {back_leg_l: ["${l_crouch}", "${l_max}"], front_leg_l: ["${l_crouch}", "${l_max}"]}
    knots: "${knots_load}"
    duration: [0.1, 1.2]
    guess: {rider_z: 1.0, rider_x: -0.05, back_leg_x: -0.29, front_leg_x: 0.2}   # hints for the default guess at
                                                          # the phase's end: crouched, the feet on their patches
  - name: pop            # the front wheel leaves: the board pitches about the back wheel
    contacts: [back, back_foot, front_foot]
    friction: {back_foot: stick}           # the front foot slides freely while the tail goes down
    position: {back_leg_l: ["${l_crouch}", "${l_max}"], front_leg_l: ["${l_crouch}", "${l_max}"]}
    knots: "${knots_pop}"
    duration: [0.01, 0.1]    # the pop is short; longer, the front foot sliding freely is open-loop unstable (README)
    enter:
      - liftoff: front
    guess: {phi: 0.55, rider_z: 1.2}   # the tail down, the legs extended
  - name: rise           # the tail strikes; the board and the rider rise to the apex
    contacts: [back_foot, front_foot]
    friction: {back_foot: stick, front_foot: {slide: [1, 0, 0]}}   # the front foot drags to the nose
    position: {phi: ["${-pi/2}", "${pi/4}"]}   # the board's pitch on the way up (Heinen et al.'s bound)
    knots: "${knots_rise}"
    duration: [0.01, 1.0]
    enter:
      - touchdown: tail
        law: newton
        restitution: "${e}"
      - liftoff: back
    guess: {phi: 0, z: 0.7, rider_z: 1.5}   # the apex

initial:                 # standing still on the board, level on its wheels
  position: {x: 0, z: "${r_w + d_tr - d_com}", phi: 0}   # where the rider stands and the feet are: optimised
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
  start: coarse          # a coarse grid first (20 knots in the longest phase), the fine grid from its solution:
  coarse_knots: 20       # cold, the fine grid runs out of time (2477 iterations in 300 s, no convergence).  The
                         # coarse grid picks the basin: 20 and 30 (and 24) reach 0.8484 m, 16 and 40 a 0.8300 m
                         # optimum (experiments/rider/README.md); 20 is the fastest of the first
  coarse_max_iter: 3000
  # MUMPS with the quasi-dense approximate minimum degree ordering (IPOPT's mumps_pivot_order 6) instead of its
  # automatic choice: on 30 coarse knots the fine grid took 85 iterations to Solve_Succeeded (objective
  # -0.848229), IPOPT 20.0 s, against 307 iterations stopping at Solved_To_Acceptable_Level (-0.848157), 49.0 s
  # (2 cores, alone; experiments/rider/README.md)
  options: {mumps_pivot_order: 6}
