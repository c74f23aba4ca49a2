"""From plan to execution (the command: :mod:`ollie_mb.cli.track`).

Modules: :mod:`.plan` (the solved trajectory as stages), :mod:`.reference` (the reference tracked by default: the
model's own motion near the knots, verify's re-simulation per phase), :mod:`.lqr` (time-varying
LQR on each phase's constrained dynamics, ``gains.npz``), :mod:`.dynamics`
(effort-driven constrained dynamics, the impact map with the motor's ``hold`` mode
as a parameter), :mod:`.simulate` (event-triggered closed-loop simulation),
:mod:`.robustness` (Monte Carlo runs, figure, Meshcat overlay).

``ollie-mb track DIR`` computes the gains and writes ``DIR/gains.npz``, simulates
the plan unperturbed in closed loop and open loop, optionally ``--runs N`` seeded
perturbed runs (each in closed loop, and with ``--open-loop`` also open loop), and
writes ``DIR/tracking.json`` (every run's outcome) and ``DIR/tracking.png``.
"""
