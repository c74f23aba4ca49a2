# The paper's ollie with its jump height at the board's TRUE highest point,
# not at the trajectory's middle knot (ollie.yaml, the paper's reproduction,
# puts y_{T/2} = jump_height, and the board's real peak is a few mm higher and
# earlier).  The flight is split into two phases with no contact change and no
# event between them: `rising` and `falling`.  At their shared knot the board
# CoM height equals jump_height and its vertical velocity y_dot is zero, so that
# knot is a stationary point of the board's height; the summary's "true peak"
# (from the trajectory's interpolant, every interval) confirms it is the
# highest point.  Everything else is ollie.yaml's.
#
#   ollie-mb solve --schedule experiments/schedules/ollie_peak.yaml --set jump_height=0.3
name: ollie_peak

model:
  path: skateboard.urdf.xacro   # looked up beside this file, then among the shipped models
  args: {}                      # xacro argument values, e.g. {m_r: 55, L: 0.45}

parameters:
  jump_height: 0.3       # board CoM height at its highest point (m): the knot between rising and falling
  e: 0.8                 # coefficient of restitution at the tail strike
  theta_ddot_max: 25.0   # bound on |theta_ddot| (rad/s^2)
  impact_law: newton     # newton (Newton's law at the tail) or guard (paper: phi_dot+ = -e phi_dot-)
  pole_at_impact: hold   # the pole motor during the tail strike: hold (the paper's assumption: theta_dot
                         # continuous, by an unbounded impulsive torque, reported) or free (no impulsive torque)
  pole_at_landing: hold  # the same at the two landings (front wheel, then back wheel)
  knots: 100             # knots per phase; the flight's two halves have knots/2 each (T = 500)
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
  - name: rising                  # flight, up to the peak
    contacts: []
    knots: "${knots // 2}"
    duration: ["${t_min}", "${t_max}"]
    enter:
      - touchdown: tail           # kick-off: the tail strikes the ground and rebounds
        law: "${impact_law}"
        restitution: "${e}"
        joint: phi                # the velocity the guard law reverses
        actuators: {theta: "${pole_at_impact}"}
      - liftoff: back
  - name: falling                 # flight, from the peak: no contact change, no event
    contacts: []
    knots: "${knots // 2}"
    duration: ["${t_min}", "${t_max}"]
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
  # The peak: at the knot between rising and falling the board CoM is at
  # jump_height and not moving vertically.
  - at: {phase: falling, knot: start}
    joint: y
    equals: "${jump_height}"
  - at: {phase: falling, knot: start}
    joint: y
    derivative: 1
    equals: 0
  # Nose first: when the front wheel touches down, the back wheel is still in the
  # air (without this the optimum lands both wheels at once).
  - at: {phase: falling, knot: end}
    frame: back_axle
    axis: z
    min: "${r + landing_gap}"

objective:
  # Integral of theta_ddot^2 dt, plus a small regularisation of the wheel forces
  # (normalised by the weight of the system).
  - term: effort
    weight: 1.0
  - term: time           # the total duration (s): an idealisation that stands in for the rider's wish
    weight: "${time_weight}"   # to get the trick done (without it the phases stretch to t_max)
  - term: force
    weight: 1.0e-3

report:
  apex: {joint: y, at: {phase: falling, knot: start}}  # board CoM height at the peak knot (m)
  kickoff: {phase_start: rising}    # time of the tail strike (s)
  peak_time: {phase_start: falling} # time of the peak (s)
  liftoff: {phase_start: back_only} # time the front wheel leaves (s)

figures:                 # how the summary, the plots and the sweep figures name the results (README: figures)
  jump_height: {unit: m, label: jump height, symbol: h, requested: true, solution_key: true}
  apex: {unit: m, solution_key: true}
  kickoff: {unit: s, label: kick-off, mark: true}
  peak_time: {unit: s}
  liftoff: {unit: s}
aliases:                 # options of ollie-mb solve that set a parameter
  height: {parameter: jump_height, unit: m, metavar: METRES, help: requested board CoM height at the board's highest point (the knot between rising and falling)}

transcription:
  rule: "${rule}"

solver:
  max_iter: 1000
  tol: 1.0e-8
