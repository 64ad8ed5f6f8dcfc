"""Simulation at 2 kHz: the actuator model, one simulation, and the compiled batch loop.

:mod:`~tsloco.sim.actuator` (torque–speed curve, delay line), :mod:`~tsloco.sim.single`
(:class:`CassieSim`, one simulation stepped from Python), :mod:`~tsloco.sim.batch`
(:class:`~tsloco.sim.batch.BatchLoop`, N simulations × 50 ticks in one compiled call) and
:mod:`~tsloco.sim.tick_sums` (the per-tick sums the rewards are computed from).
"""

from tsloco.sim.single import CassieSim

__all__ = ["CassieSim"]
