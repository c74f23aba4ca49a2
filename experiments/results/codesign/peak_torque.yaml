# The paper's ollie (Burgess, "Hybrid Trajectory Optimization of Simple
# Skateboarding Tricks through Contact"), as a contact schedule.
#
# Five contact modes: both wheels down -> back wheel only (pivot nose-up) ->
# tail strike and flight -> front wheel only (nose-first landing) -> both wheels
# down, at rest.  Values written "${...}" are expressions of the parameters
# below and of the model's xacro arguments (m_r, m_b, L, w, H, d, r, ...);
# `ollie-mb solve --set NAME=VALUE` overrides either kind.
name: peak_torque_H

model:
  path: skateboard.urdf.xacro   # looked up beside this file, then among the shipped models
  args: {}                      # xacro argument values, e.g. {m_r: 55, L: 0.45}

parameters:
  jump_height: 0.3       # board CoM height at the middle knot (m)
  e: 0.8                 # coefficient of restitution at the tail strike
  theta_ddot_max: 25.0   # bound on |theta_ddot| (rad/s^2)
  impact_law: newton     # newton (Newton's law at the tail) or guard (paper: phi_dot+ = -e phi_dot-)
  pole_at_impact: hold   # the pole motor during the tail strike: hold (the paper's assumption: theta_dot
                         # continuous, by an unbounded impulsive torque, reported) or free (no impulsive torque)
  pole_at_landing: hold  # the same at the two landings (front wheel, then back wheel)
  knots: 100             # knots per phase: 5 x 100 = the paper's T = 500
  t_min: 0.01           # bounds on each phase's duration (s)
  t_max: 1.0
  time_weight: 10.0      # weight of the total duration in the objective (per s), an idealisation not in the
                         # paper: without it every phase but the flight stretches to t_max (1 s); 10 gives
                         # about 1 s from the front wheel's lift-off to the landing, as in a real ollie
                         # (Heinen, Kooijman & Moore 2024: landing 1.10 s after the pre-pop).  0: the paper's objective
  rule: trapezoidal      # integration rule: euler or trapezoidal
  landing_gap: 0.02      # nose first: the back axle's clearance when the front wheel lands (m)

joints:
  # The pole is motion-controlled: its acceleration is the control, its motor
  # torque is whatever the motion needs.  x, y and phi are free.
  theta:
    control: acceleration
    position: [0, "${pi}"]
    acceleration: ["${-theta_ddot_max}", "${theta_ddot_max}"]

points:
  # Named frames of the model and the height (m) at which each touches flat ground.
  front: {frame: front_axle, height: "${r}"}
  back: {frame: back_axle, height: "${r}"}
  tail: {frame: tail_tip, height: 0}
  nose: {frame: nose_tip, height: 0}

phases:
  - name: both_down
    contacts: [front, back]
    knots: "${knots}"
    duration: ["${t_min}", "${t_max}"]
  - name: back_only
    contacts: [back]
    knots: "${knots}"
    duration: ["${t_min}", "${t_max}"]
    enter:
      - liftoff: front
    guess: {phi: 0.5}     # initial-guess hint for the pitch at this phase's end (rad)
  - name: flight
    contacts: []
    knots: "${knots}"
    duration: ["${t_min}", "${t_max}"]
    enter:
      - touchdown: tail           # kick-off: the tail strikes the ground and rebounds
        law: "${impact_law}"
        restitution: "${e}"
        joint: phi                # the velocity the guard law reverses
        actuators: {theta: "${pole_at_impact}"}
      - liftoff: back
    guess: {phi: -0.3}    # hint: nose-down pitch at the landing (rad)
  - name: front_only
    contacts: [front]
    knots: "${knots}"
    duration: ["${t_min}", "${t_max}"]
    enter:
      - touchdown: front          # nose-first landing, plastic
        law: newton
        restitution: 0
        actuators: {theta: "${pole_at_landing}"}
  - name: both_down_end
    contacts: [front, back]
    knots: "${knots}"
    duration: ["${t_min}", "${t_max}"]
    enter:
      - touchdown: back
        law: newton
        restitution: 0
        actuators: {theta: "${pole_at_landing}"}

# Preconditions checked before anything is built (exit 2 when one fails).  The board
# CoM is already this high at the kick-off, when the back wheel and the tail touch
# the ground together (geometry alone: w sin(phi) - (d - r) cos(phi) = r, and
# y = (L/2 + w) sin(phi); 0.2256 m for Table 1), and it can only rise from there
# to the middle knot of the flight: a lower jump height is no ollie.
requires:
  - value: "${jump_height}"
    min: "${(L/2 + w) * sin(atan2(d - r, w) + asin(r / sqrt(w**2 + (d - r)**2)))}"
    message: "jump_height (m) is below the board CoM height at the kick-off (back wheel and tail on the ground), which follows from the geometry (L, w, d, r) alone; no ollie reaches a lower middle-knot height"

initial:
  position: {x: 0, y: "${d}", phi: 0, theta: "${pi/2}"}
  velocity: {x: 0, y: 0, phi: 0, theta: 0}

final:
  # At rest on both wheels.  Give only what the contacts do not already imply:
  # both wheels down fix y = d, phi = 0 and their velocities, and horizontal
  # momentum (zero from the start, conserved on frictionless ground) then makes
  # x_dot = 0 too.  Imposing an implied condition again makes the NLP degenerate.
  position: {theta: "${pi/2}"}
  velocity: {theta: 0}

constraints:
  # y_{T/2} = jump_height: the board CoM height at the trajectory's middle knot.
  - at: middle
    joint: y
    equals: "${jump_height}"
  # Nose first: when the front wheel touches down, the back wheel is still in the
  # air (without this the optimum lands both wheels at once).
  - at: {phase: flight, knot: end}
    frame: back_axle
    axis: z
    min: "${r + landing_gap}"

objective:
  # Integral of theta_ddot^2 dt, plus a small regularisation of the wheel forces
  # (normalised by the weight of the system).
  - term: peak_torque
    weight: 1.0
  - term: effort
    weight: 1.0e-6
  - term: time           # the total duration (s): an idealisation that stands in for the rider's wish
    weight: "${time_weight}"   # to get the trick done (without it the phases stretch to t_max)
  - term: force
    weight: 1.0e-3

report:
  apex: {joint: y, at: middle}      # achieved board CoM height at the middle knot (m)
  kickoff: {phase_start: flight}    # time of the tail strike (s)
  liftoff: {phase_start: back_only} # time the front wheel leaves (s)

figures:                 # how the summary, the plots and the sweep figures name the results (README: figures)
  jump_height: {unit: m, label: jump height, symbol: h, requested: true, solution_key: true}
  apex: {unit: m, description: "y at the middle knot, which stands in for the peak", solution_key: true}
  kickoff: {unit: s, label: kick-off, mark: true}
  liftoff: {unit: s}
  e: {unit: "restitution, 0..1"}       # (the units of the parameters, for ollie-mb solve --help)
  theta_ddot_max: {unit: rad/s^2}
  impact_law: {unit: newton|guard}
  knots: {unit: knots per phase}
  t_min: {unit: s}
  t_max: {unit: s}
  rule: {unit: euler|trapezoidal|hermite_simpson}
aliases:                 # options of ollie-mb solve that set a parameter
  height: {parameter: jump_height, unit: m, metavar: METRES, help: requested board CoM height at the middle knot}

transcription:
  rule: "${rule}"

solver:
  max_iter: 1000
  tol: 1.0e-8
  start: coarse          # solve a coarse grid first, then start the fine grid from it (ollie_mb/solve/coarse.py)
  coarse_knots: 20       # per phase, first: cold solves of feasible heights 0.25-0.45 m take 23-50 iterations
  coarse_retry_knots: 40 # per phase, when 20 fail: 40 reach 0.5 m (20 cannot), started from the 20-knot grid's
                         # last iterate (coarse_retry_from: first_grid, the default): 23-30 iterations (38-43 from the guess)
  coarse_max_iter: 100   # per coarse grid; cold solves of feasible heights 0.25-0.5 m take 23-53 iterations
  coarse_retry_after: 40 # the 20-knot grid gives way to the 40-knot one at its iteration 40 when its largest
  coarse_retry_violation: 0.5  # violation is still above 0.5: feasible heights 0.23-0.49 m are solved by then or
                         # within 0.02 of it; at 0.5-0.51 m it stalls at 2.5-11 (experiments/README.md, "Speed, round 7")
  coarse_fail_iter: 0    # a failed coarse solve is the answer (no fine try): 40 knots per phase reach within
                         # ~2 mm of the fine grid's maximum height, and fine tries of 60-200 iterations from a
                         # failed 40-knot solve found nothing at 0.502, 0.55 or 2 m (experiments/README.md,
                         # "Speed, round 2")
