# The motor ollie (ollie_motor.yaml: the maximum-height ollie, a DC motor's torque-speed line on the pole and no
# motor impulse at any impact) with friction at the tail strike: the tail on concrete, mu_tail = 0.5 (issue 25).
# The tail strikes and leaves sliding backwards (its tip moves along -x through the impact: Coulomb's tangential
# impulse, mu times the normal one, points along +x, against the slip; the NLP and verify hold the tip's velocity
# along the declared direction >= 0 before and after).  Declared forwards ({slide: [1, 0, 0]}) it has no solution:
# the tip does not move forwards; sticking (stick) has none either at e = 0.8 (Infeasible_Problem_Detected).
# Results beside the frictionless ollie_motor.yaml: experiments/friction/README.md.
#
#   ollie-mb solve --schedule experiments/friction/ollie_tail_friction.yaml --out runs/tail
#   ollie-mb solve --schedule experiments/friction/ollie_tail_friction.yaml --set mu_tail=0.2
name: ollie_tail_friction

model:
  path: skateboard.urdf.xacro   # looked up beside this file, then among the shipped models
  args: {}                      # xacro argument values, e.g. {m_r: 55, L: 0.45}

parameters:
  mu_tail: 0.5           # tail-ground friction (concrete)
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
  tail: {frame: tail_tip, height: 0, mu: "${mu_tail}"}   # the tail on concrete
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
        friction: {slide: [-1, 0, 0]}   # the tail's tip slides backwards through the strike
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
