"""One Cassie simulation: model variant + data + actuator model, at 2 kHz.

The controller side of the loop gets :meth:`CassieSim.state` (the estimator's
read-out) and hands back joint torques; :meth:`CassieSim.step` pushes them through
the actuator model into ``mj_step``. GRFs (:meth:`grf`) are simulator truth.
"""

from __future__ import annotations

import mujoco
import numpy as np

from tsloco.sim.actuator import ActuatorConfig, ActuatorModel
from tsloco.robot.model import SimVariant, build_model
from tsloco.robot.state import EstimatedState, RobotIndex, measured_grf, read_state


class CassieSim:
    def __init__(self, variant: SimVariant | str = "floor", actuator: ActuatorConfig | None = None):
        self.variant = SimVariant(variant) if isinstance(variant, str) else variant
        self.m = build_model(self.variant)
        self.d = mujoco.MjData(self.m)
        self.idx = RobotIndex.from_model(self.m)
        self.actuator = ActuatorModel.for_robot(self.idx, actuator)
        self.dt = float(self.m.opt.timestep)
        self.reset()

    @property
    def weld_id(self) -> int | None:
        ids = [i for i in range(self.m.neq) if self.m.eq_type[i] == mujoco.mjtEq.mjEQ_WELD]
        return ids[0] if ids else None

    def reset(self, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None) -> None:
        """Reset to ``home`` (or the given loop-consistent state) and compute kinematics."""
        mujoco.mj_resetDataKeyframe(self.m, self.d, 0)
        if qpos is not None:
            self.d.qpos[:] = qpos
        if qvel is not None:
            self.d.qvel[:] = qvel
        self.actuator.reset()
        mujoco.mj_forward(self.m, self.d)

    def state(self) -> EstimatedState:
        return read_state(self.m, self.d, self.idx)

    def step(self, tau_cmd: np.ndarray) -> np.ndarray:
        """Advance one tick with commanded joint torques; returns the applied torques."""
        omega = self.d.qvel[self.idx.motor_dof]
        tau = self.actuator(np.asarray(tau_cmd, float), omega)
        self.d.ctrl[self.idx.actuator] = tau / self.idx.gear
        mujoco.mj_step(self.m, self.d)
        return tau

    def grf(self) -> np.ndarray:
        """Measured GRF per foot (2 × 3, world, on the robot). Contacts of the last step."""
        return measured_grf(self.m, self.d, self.idx)

    def grf_sensor(self) -> np.ndarray:
        """The same from the model's contact sensors (what the compiled loop reads)."""
        a = self.idx.grf_sensor_adr
        return np.stack([self.d.sensordata[i:i + 3] for i in a])

    def weld_force(self) -> np.ndarray:
        """World-frame force (3,) the pelvis weld applies to the robot (hung/held)."""
        e = self.weld_id
        if e is None:
            return np.zeros(3)
        d = self.d
        rows = np.where((d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == e))[0]
        J = d.efc_J.reshape(d.nefc, self.m.nv)[rows] if d.nefc else np.zeros((0, self.m.nv))
        return (J.T @ d.efc_force[rows])[:3]

    @property
    def robot_weight(self) -> float:
        return float(self.m.body_subtreemass[self.idx.pelvis_body] * -self.m.opt.gravity[2])
