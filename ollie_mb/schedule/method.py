"""The schedule's method sections, apart from the problem they solve (as rockit splits problem, method and
solver): ``transcription:`` (the integration rule), ``solver:`` (IPOPT and the start) and ``tracking:`` (the
controller's weights)."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from .base import Number, Strict


class Transcription(Strict):
    """The integration rule between knots: ``euler`` (semi-implicit, first order), ``trapezoidal`` (second order)
    or ``hermite_simpson`` (separated form with a midpoint per interval, fourth order).

    ``contact_projection`` (``trapezoidal`` only, default false): the active contacts held at position and velocity
    level at every knot as well as at acceleration level, each interval's position and velocity update given a
    slack along the contacts' normal Jacobian (Posa, Kuindersma & Tedrake 2016), so that the knots do not drift
    off the contacts (:mod:`ollie_mb.transcription.contacts`)."""

    rule: Literal["euler", "trapezoidal", "hermite_simpson"] = "trapezoidal"
    contact_projection: bool = False

    @model_validator(mode="after")
    def _projection_needs_acceleration_level(self):
        if self.contact_projection and self.rule != "trapezoidal":
            raise ValueError(f"contact_projection: true is for the trapezoidal rule, not {self.rule}: the projection "
                             f"is made for the trapezoidal rule's two defects (euler holds contacts at position level "
                             f"already; hermite_simpson's midpoints drift at fourth order). Expected "
                             f"contact_projection: false or rule: trapezoidal")
        return self


class Solver(Strict):
    """IPOPT options; ``options`` passes any other IPOPT option through."""

    max_iter: Annotated[int, Field(gt=0, lt=2**31)] = 1000  # IPOPT's int
    tol: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 1e-8
    linear_solver: str = "mumps"
    print_level: Annotated[int, Field(ge=0, le=12)] = 0
    max_wall_time: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 300.0
    options: dict[str, Union[Number, str, int]] = {}
    # how a cold solve starts: "cold" from the default guess on the schedule's grid;
    # "coarse" from the solution (primal and multipliers) of the same schedule on a
    # grid of ``coarse_knots`` knots in its longest phase (ollie_mb.solve.coarse)
    start: Literal["cold", "coarse"] = "cold"
    coarse_knots: Annotated[int, Field(ge=3)] = 20
    coarse_max_iter: Annotated[int, Field(gt=0)] = 200  # the coarse grid's iteration limit
    # iteration budget of the fine solve when the coarse one did not succeed: a request
    # the coarse grid cannot meet ends after this many fine iterations instead of max_iter;
    # 0: no fine try (the coarse grid's verdict is the answer)
    coarse_fail_iter: Annotated[int, Field(ge=0)] = 150
    # a second, finer coarse grid (knots in the longest phase) solved when the first fails,
    # before the verdict or the fine try; 0: none
    coarse_retry_knots: Annotated[int, Field(ge=0)] = 0
    # where that retry grid starts: "first_grid" (the first grid's last iterate, resampled; primal point
    # only) or "guess" (the default guess, as the first grid)
    coarse_retry_from: Literal["first_grid", "guess"] = "first_grid"
    # with a retry grid: the first grid gives way to it at this iteration when its largest violation
    # (the NLP's units, as the progress lines) is still above coarse_retry_violation, instead of running
    # to coarse_max_iter; 0: never (the first grid runs to its verdict)
    coarse_retry_after: Annotated[int, Field(ge=0)] = 0
    coarse_retry_violation: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.5


class Tracking(Strict):
    """Weights of the tracking controller (``ollie-mb track``), as Bryson scales: the error of each kind that
    costs as much as the control ``control`` (default: the magnitude of each controlled joint's acceleration
    bound); ``terminal`` multiplies the state weight at the plan's end; ``force_margin`` (a share of the weight, or
    None) limits the feedback so that it lifts no contact the plan presses (``ollie-mb track --force-margin``)."""

    position: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.01  # m
    angle: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.02  # rad
    velocity: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.1  # m/s
    angular_velocity: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.2  # rad/s
    control: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None  # rad/s^2 or m/s^2
    terminal: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 10.0
    # the feedback correction limited so that it leaves every sensed contact the plan's command presses at least
    # this share of the weight (the correction lifts no contact); None: not limited
    force_margin: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] | None = None
