"""Independent-coordinate dynamics of Cassie with two interchangeable backends.

``MujocoDynamics(m, d).compute()`` reads a live simulation (fast path);
``PinocchioDynamics(robot_model).compute(estimated_state)`` uses the estimated
state alone (hardware path). Both return :class:`ReducedDynamics`; see
:mod:`tsloco.dynamics.core` for the formulation.
"""

from tsloco.dynamics.core import Partition, ReducedDynamics, reduce, velocity_map
from tsloco.dynamics.mujoco_backend import MujocoDynamics

BACKENDS = ("mujoco", "pinocchio")


def __getattr__(name):  # Pinocchio is imported lazily (it is large)
    if name == "PinocchioDynamics":
        from tsloco.dynamics.pinocchio_backend import PinocchioDynamics

        return PinocchioDynamics
    raise AttributeError(name)


__all__ = ["BACKENDS", "MujocoDynamics", "Partition", "PinocchioDynamics", "ReducedDynamics",
           "reduce", "velocity_map"]
