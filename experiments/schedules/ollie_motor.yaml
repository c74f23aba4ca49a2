# The maximum-height ollie (ollie_max.yaml) with a motor model instead of a
# constant acceleration bound: the paper's future work.  The pole's motor
# effort tau (N m, whatever the motion needs, from the dynamics) is limited by
# the torque-speed line of a DC motor at the joint,
#     |tau| <= stall (1 - |theta_dot| / free_speed),
# (so |theta_dot| <= free_speed too) and the acceleration bound is widened so
# that the motor, not theta_ddot_max, is what binds.
#
#   ollie-mb solve --schedule experiments/schedules/ollie_motor.yaml --set stall=300 --set free_speed=10
#
# At the impacts the motor gives no impulse (pole_at_impact: free, the default:
# a motor's torque is finite, so over an impact that takes no time its impulse
# is zero), or holds theta_dot with an impulse bounded by stall x
# impact_duration (pole_at_impact: hold; the torque-speed line at the held
# speed times the impact's duration, an idealisation of an impact that lasts
# impact_duration).  It never takes an unbounded impulse: the loader refuses
# an unbounded hold on a torque-limited joint.  At the defaults: 0.263 m,
# verify PASS.  The bounded hold at impact_duration 0.01 s ends at the
# iteration limit; --set pole_at_impact=hold --set impact_duration=0.05 is the
# bounded hold that solves.
name: ollie_motor

model:
  path: skateboard.urdf.xacro   # looked up beside this file, then among the shipped models
  args: {}                      # xacro argument values, e.g. {m_r: 55, L: 0.45}

parameters:
  y_min: 0.2257          # a generous lower bound on the middle-knot height (m): the board CoM height at kick-off
  effort_weight: 1.0e-4  # weight of the effort term (the maximised height has weight 1 per metre)
  force_weight: 1.0e-7   # weight of the contact-force regularisation
  e: 0.8                 # coefficient of restitution at the tail strike
  theta_ddot_max: 200.0  # bound on |theta_ddot| (rad/s^2), widened: the motor line is the limit
  stall: 300.0           # motor stall torque at the joint (N m)
  free_speed: 10.0       # motor no-load speed at the joint (rad/s)
  impact_law: newton     # newton (Newton's law at the tail) or guard (paper: phi_dot+ = -e phi_dot-)
  pole_at_impact: free   # the pole motor during every impact: free (no impulsive torque: the physical law)
                         # or hold (theta_dot continuous) with its impulse bounded by stall torque x
                         # impact_duration (a torque-limited motor cannot give an unbounded impulse)
  impact_duration: 0.05  # duration of each impact (s), an idealisation: bounds the impulse of a hold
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
    torque_speed: {stall: "${stall}", free_speed: "${free_speed}"}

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
        actuators: {theta: {law: "${pole_at_impact}", duration: "${impact_duration}"}}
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
        actuators: {theta: {law: "${pole_at_impact}", duration: "${impact_duration}"}}
  - name: both_down_end
    contacts: [front, back]
    knots: "${knots}"
    duration: ["${t_min}", "${t_max}"]
    enter:
      - touchdown: back
        law: newton
        restitution: 0
        actuators: {theta: {law: "${pole_at_impact}", duration: "${impact_duration}"}}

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
  liftoff: {phase_start: back_only} # time the front wheel leaves (s)
  kickoff: {phase_start: flight}    # time of the tail strike (s)

figures:                 # how the summary, the plots and the sweep figures name the results (docs/schedule.md: figures)
  apex: {unit: m, description: "y at the middle knot, which stands in for the peak", solution_key: true}
  kickoff: {unit: s, label: kick-off, mark: true}
  liftoff: {unit: s}

transcription:
  rule: "${rule}"

solver:
  max_iter: 1000
  tol: 1.0e-8
  start: coarse          # solve a coarse grid first, then start the fine grid from it (ollie_mb/solve/coarse.py)

tracking:                # ollie-mb track's controller (docs/schedule.md: tracking)
  # the control's Bryson scale: the default ollie's 25 rad/s^2 (the default, the acceleration bound, is
  # widened to 200 here, which makes the gains 8 times larger and saturates the motor at the first offset)
  control: 25
  # the feedback never lifts a wheel the plan presses: each keeps 1 % of the weight in the controller's model
  force_margin: 0.01
