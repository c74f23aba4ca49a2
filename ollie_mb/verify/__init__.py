"""Trust the result: check a written trajectory by independent re-simulation.

``ollie-mb verify DIR`` (and :func:`verify_trajectory`) never calls the optimizer
nor the project's CasADi functions.  It checks the trajectory against its
:class:`~ollie_mb.problem.HybridProblem` (:meth:`Trajectory.load_problem
<ollie_mb.trajectory.Trajectory.load_problem>`: the one the solver attached to the trajectory, or, for a
folder, the schedule that produced it, converted with ``to_problem()``) and, with numeric Pinocchio and SciPy only:

1. **Re-simulates every phase** from the phase's first written knot with
   ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12), interval by
   interval.  The motion-controlled joints follow the written accelerations as the
   transcription's rule defines their motion between two knots (:func:`controlled_acceleration`:
   ``trapezoidal`` the interval's mean ``(a_k + a_{k+1}) / 2``; ``hermite_simpson``
   the quadratic through ``a_k``, the midpoint acceleration Simpson's defect gives,
   and ``a_{k+1}``; ``euler`` the linear acceleration that meets both of its
   defects), so that a correct solve's controlled joints are reproduced exactly and
   only the free joints' motion is under test; the free joints' accelerations
   ``a_f`` and the contact forces ``lambda`` of the phase's active contacts solve
   the constrained dynamics

       [ M_ff   -J_f^T ] [ a_f    ]   [ -(M_fc a_c + b_f)  ]
       [ J_f     0     ] [ lambda ] = [ -(J_c a_c + gamma) ]

   (``M``, ``b`` and the joint Jacobians from one ``pin.computeAllTerms``, ``J`` the
   vertical rows of ``pin.getFrameJacobian(LOCAL_WORLD_ALIGNED)``, ``gamma`` the
   vertical ``pin.getFrameClassicalAcceleration`` at zero acceleration: the contact
   points' normal accelerations are zero, their forces vertical, frictionless).  On a
   tilted surface the rows are along its normal; with friction a sticking point's rows
   also hold its tangential acceleration at zero (its tangential forces multipliers
   too) and a sliding point is pushed along ``n - mu d`` (``ollie_mb.numeric.NumericModel``);
   a stuck point's re-simulated force must stay in the cone, a sliding point's velocity
   along its direction >= 0, an impact into sticking needs its tangential impulse inside
   the cone of its normal one.
   Reported per phase: the state error (re-simulated minus written) at the phase's
   end and its maximum over the phase's knots, in mm / mrad (velocities mm/s,
   mrad/s); the *one-step* error (each interval re-simulated from its own written
   first knot: the transcription's local error, free of any amplification); the
   re-simulated contact forces against the written ones.

   *Open-loop unstable phases.*  Balancing on one wheel is violently unstable
   (the state-transition matrix of the ollie's single-wheel phases amplifies a
   perturbation 1e4-1e5 times), so a re-simulation from the written first knot
   leaves any tolerance from local errors of micrometres.  When the plain
   re-simulation leaves the tolerances, verify looks for a *shadowing* start: a
   correction of the first knot's free coordinates (tangent to the active
   contacts, linearized about the written knots by finite differences of one
   Runge-Kutta step per interval, then refined on the real re-simulation, stopping
   at the first start whose re-simulation meets the tolerances) that keeps the
   re-simulation closest to the written knots.  If
   that start is within the tolerances of the written first knot and the
   re-simulation from it stays within them at every knot, the phase is judged
   "shadowed": an exact motion of the model follows the written one within the
   tolerances.  ``--no-shadow`` judges the open-loop re-simulation only.  When
   neither stays within the tolerances, the forces are compared with those the
   *written* knot states need (the diverged re-simulation says nothing more).
2. **Geometry**: every point's height above its touching height, at the written
   knots and along the re-simulation (4 samples per interval): penetration (below
   its height), active contacts off their height, the clearance.
3. **Bounds**: the schedule's joint position / velocity / acceleration bounds,
   forces >= 0 (written and re-simulated), phase durations, knot constraints,
   initial and final conditions.
4. **Transitions**: positions continuous (shared knot); without an impact, the
   velocities continuous and the force the lifting contact's last written state
   needs near 0 (an impact may lift a loaded contact: there, its velocity after the
   impact must point up); at an impact, ``v+``
   recomputed from ``v-`` by the declared law (Newton: ``M (v+ - v-) = J^T P`` on
   the free joints with the controlled joints' velocities continuous, the striking
   point's normal velocity reversed by ``-e``, the staying contacts' zero; guard:
   one joint's velocity times ``-e``), the difference with the written ``v+``, the
   impulses the jump needs (negative: the ground would have to pull; for the guard
   also the part of the momentum jump no vertical ground impulse can give), and
   the energy balance (the motor's impulsive work included).

Tolerances (:data:`DEFAULT_TOLERANCES`, the ``--tol-*`` options):

==================  =======  ==============================================
key                 default  meaning
==================  =======  ==============================================
position_mm         1.0      re-simulated length error (mm), position jumps
angle_mrad          1.0      re-simulated angle error (mrad), angle jumps
velocity_mm_s       20.0     re-simulated linear-velocity error (mm/s)
angular_mrad_s      20.0     re-simulated angular-velocity error (mrad/s)
force_rel           0.05     force error, as a fraction of the total weight
penetration_mm      1.0      depth below a point's height; active contact gap
bounds              1e-6     bound / constraint violation (SI; forces x weight,
                             impulses x weight x 0.1 s)
impact_mm_s         1.0      post-impact velocity against the law (mm/s, mrad/s)
==================  =======  ==============================================

The package: ``simulate.py`` (re-simulation on :class:`~ollie_mb.numeric.NumericModel`, shadowing), the
checks (``motion.py``, ``forces.py``, ``geometry.py``, ``bounds.py``, ``impacts.py``, ``conditions.py``, each
reading an ``Evidence``, ``evidence.py``), ``checks.py`` (:func:`verify_trajectory`: the checks in order, the
verdict), ``tolerances.py`` (:class:`Tolerances`), ``report.py`` (:class:`VerifyReport`: ``to_json()``,
``format()``); the command ``ollie-mb verify`` is
:mod:`ollie_mb.cli.verify`.  ``ollie_mb.verify(traj)`` (or ``ollie_mb.verify(traj, problem)``) is
:func:`verify_trajectory` (this package's module calls it, see :mod:`ollie_mb._callable`).
"""

from __future__ import annotations

from .._callable import make_callable
from ..numeric import SimulationFailure
from .checks import verify_trajectory
from .report import VerifyReport, format_report
from .simulate import resimulate
from .tolerances import DEFAULT_TOLERANCES, Tolerances

__all__ = ["verify_trajectory", "VerifyReport", "format_report", "resimulate",
           "SimulationFailure", "DEFAULT_TOLERANCES", "Tolerances"]

make_callable(__name__, "verify_trajectory")
