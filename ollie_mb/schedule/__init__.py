"""The declarative contact-schedule file: the YAML front end of a :class:`~ollie_mb.problem.HybridProblem`.

A schedule (YAML) names a model, the motion-controlled joints, the contact
points, the phases in order with what happens between them, the initial and
final conditions, knot constraints, the objective and the solver options.  See
docs/schedule.md for a full example and ``experiments/schedules/ollie.yaml``.

Values may be expressions ``"${...}"`` of the file's ``parameters`` and of the
model's xacro arguments (``pi`` is known too); ``overrides`` (the command line's
``--set NAME=VALUE``) replace either kind before anything is evaluated.

The schema is enforced by pydantic; every problem is reported with the file, the
path of the field (``phases[2].contacts[0]``), what was expected and what was
found.  References (frames, joints, points) are checked against the model.

- :mod:`.spec`: the schema of the problem's sections (pydantic models, discriminated unions), on
  :mod:`.base` (a finite number, a range, the strict base model);
- :mod:`.method`: the schema of the method's sections (``transcription:``, ``solver:``, ``tracking:``);
- :mod:`.expressions`: ``${...}`` expressions and ``--set`` overrides;
- :mod:`.loader`: :func:`load_schedule` and :class:`Schedule`;
- :mod:`.messages`: pydantic's errors in words;
- :mod:`.references`: checks against the model and between fields;
- :mod:`.to_problem`: :func:`to_problem`, the schedule as a HybridProblem.
"""

from .expressions import MAX_EXPRESSION, RESERVED_NAMES, parse_override  # noqa: F401
from .loader import Schedule, load_schedule  # noqa: F401
from .messages import field_path  # noqa: F401
from .references import (  # noqa: F401
    RequestRefused, check_references, check_requirements, duplicate_problems, impact_actuator_problems,
    resolve_knot, torque_limited,
)
from .base import Number, Range  # noqa: F401
from .method import Solver, Tracking, Transcription  # noqa: F401
from .spec import (  # noqa: F401
    DEFAULT_ACTUATOR, MAX_KNOTS, Boundary, DesignConstraint, DesignVar, ImpactActuator, JointSpec, KnotConstraint,
    KnotRef, Liftoff, ModelRef, Phase, PhaseKnot, Point, Quantity, ReportItem, Requirement, ScheduleSpec, Term,
    TorqueSpeed, Touchdown,
)
from .to_problem import to_problem  # noqa: F401
