# The paper's ollie with the jump height left free and maximised: the highest
# board CoM height at the middle knot that the model, the bounds and the contact
# sequence allow.  A copy of ollie.yaml (same phases, bounds and events) whose
# constraint y_{T/2} = jump_height is replaced by the objective term
# "maximize y at the middle knot", with a small effort term for regularity (its
# weight, 1e-4 per (rad/s^2)^2 s against 1 per metre, lowers the optimum by about
# 2 mm at 100 knots per phase: experiments/README.md, "Maximum jump height").
#
#   ollie-mb solve --schedule experiments/schedules/ollie_max.yaml --set theta_ddot_max=25
name: codesign_w

model:
  path: skateboard.urdf.xacro   # looked up beside this file, then among the shipped models
  args: {}                      # xacro argument values, e.g. {m_r: 55, L: 0.45}

parameters:
  y_min: 0.2257          # a generous lower bound on the middle-knot height (m): the board CoM height at kick-off
  effort_weight: 1.0e-4  # weight of the effort term (the maximised height has weight 1 per metre)
  force_weight: 1.0e-7   # weight of the contact-force regularisation
  e: 0.8                 # coefficient of restitution at the tail strike
  theta_ddot_max: 25.0   # bound on |theta_ddot| (rad/s^2)
  impact_law: newton     # newton (Newton's law at the tail) or guard (paper: phi_dot+ = -e phi_dot-)
  pole_at_impact: hold   # the pole motor during the tail strike: hold (the paper's assumption: theta_dot
                         # continuous, by an unbounded impulsive torque, reported) or free (no impulsive torque)
  pole_at_landing: hold  # the same at the two landings (front wheel, then back wheel)
  knots: 100             # knots per phase: 5 x 100 = the paper's T = 500
  t_min: 0.01           # bounds on each phase's duration (s)
  t_max: 1.0
  time_weight: 0.0       # weight of the total duration in the objective (per s); 0: the paper's objective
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
  # The middle-knot height is maximised (objective); a generous lower bound only
  # keeps the iterates in the flight the schedule means.
  - at: middle
    joint: y
    min: "${y_min}"
  # Nose first: when the front wheel touches down, the back wheel is still in the
  # air (without this the optimum lands both wheels at once).
  - at: {phase: flight, knot: end}
    frame: back_axle
    axis: z
    min: "${r + landing_gap}"

objective:
  # Maximise the board CoM height at the middle knot (weight 1 per metre); a small
  # integral of theta_ddot^2 dt and of the normalised wheel forces keep the
  # otherwise indifferent parts of the motion regular.
  - term: maximize
    joint: y
    at: middle
    weight: 1.0
  - term: effort
    weight: "${effort_weight}"
  - term: time           # the total duration (s): an idealisation that stands in for the rider's wish
    weight: "${time_weight}"   # to get the trick done (without it the phases stretch to t_max)
  - term: force
    weight: "${force_weight}"

report:
  apex: {joint: y, at: middle}      # achieved board CoM height at the middle knot (m)
  kickoff: {phase_start: flight}    # time of the tail strike (s)
  liftoff: {phase_start: back_only} # time the front wheel leaves (s)

figures:                 # how the summary, the plots and the sweep figures name the results (README: figures)
  apex: {unit: m, description: "y at the middle knot, which stands in for the peak", solution_key: true}
  kickoff: {unit: s, label: kick-off, mark: true}
  liftoff: {unit: s}

transcription:
  rule: "${rule}"

solver:
  max_iter: 1000
  tol: 1.0e-8
  start: coarse          # solve a coarse grid first, then start the fine grid from it (ollie_mb/solve/coarse.py)
  coarse_knots: 30       # per phase: 20 lands in a lower local maximum (0.4689 m against 0.4702 m, benchmark)

design:
  w: {bounds: [0.10, 0.25], start: 0.16}
