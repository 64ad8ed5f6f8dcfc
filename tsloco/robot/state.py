"""Cassie's named indices, the state-estimator read-out, and measured GRFs.

Paper: "Robot model for control" and "RL problem" (what is measurable on hardware).
The controller and the policy see only :class:`EstimatedState` (what Cassie's state
estimator provides); :func:`measured_grf` is simulator-side ground truth used by
tests, rewards-free analysis and logging, never by a controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from tsloco.jit import njit
from tsloco.robot.model import FOOT_SITES, PELVIS, SIDES

MOTOR_JOINTS = ("hip-roll", "hip-yaw", "hip-pitch", "knee", "foot")
HIP_YAW, FOOT = MOTOR_JOINTS.index("hip-yaw"), MOTOR_JOINTS.index("foot")  # held by joint PD (θ)
# the task-space joints of a leg: they place the foot point (see dynamics/core.py)
TASK_MOTORS = tuple(MOTOR_JOINTS.index(j) for j in ("hip-roll", "hip-pitch", "knee"))
PASSIVE_JOINTS = ("shin", "tarsus")  # measured passive joints (encoders), per leg
SPRING_JOINTS = ("shin", "heel-spring")


@njit
def yaw_wxyz(w, x, y, z):
    """Heading angle (rad) of quaternions w, x, y, z (scalars or equal-shape arrays)."""
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def heading_yaw(quat) -> np.ndarray:
    """Heading angle of quaternions (..., 4) in w, x, y, z order."""
    q = np.asarray(quat, dtype=float)
    return yaw_wxyz(q[..., 0], q[..., 1], q[..., 2], q[..., 3])


def heading_rotation(quat) -> np.ndarray:
    """Rotation W<-H of the heading frame, the pelvis yaw only (conventions.md):
    (3, 3) for one quaternion, (..., 3, 3) for (..., 4)."""
    yaw = heading_yaw(quat)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros(np.shape(yaw) + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


# Frames of the task-space controller (conventions.md, "Frames and points"): "heading"
# rotates from the world by the pelvis yaw only; "pelvis" is the pelvis body's own frame,
# where x = FK(q) of the joint coordinates lives and the stance impedance also resists
# pelvis pitch and roll.
TASK_FRAMES = ("heading", "pelvis")


def check_frame(frame: str) -> str:
    if frame not in TASK_FRAMES:
        raise ValueError(f"unknown task-space frame {frame!r}; valid: {', '.join(TASK_FRAMES)}")
    return frame


def task_frame_rotation(quat, frame: str = "heading") -> np.ndarray:
    """Rotation W<-F (3, 3) of the task-space frame F of one pelvis quaternion (w, x, y, z)."""
    if check_frame(frame) == "heading":
        return heading_rotation(quat)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return R.reshape(3, 3)


def pelvis_tilt_deg(quat) -> np.ndarray:
    """Tilt (deg) of the body z axis from the vertical for quaternions (..., 4) in w, x, y, z:
    cos = 1 − 2(x² + y²)."""
    q = np.asarray(quat, dtype=float)
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[..., 1] ** 2 + q[..., 2] ** 2), -1.0, 1.0)))


def quat_matrices(quat) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) in w, x, y, z order (unit)."""
    q = np.asarray(quat, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def frame_to_heading(quat, vectors, frame: str) -> np.ndarray:
    """Vectors (..., k·3) given in task frame ``frame`` at pelvis orientations ``quat`` (..., 4),
    expressed in the heading frame instead (unchanged for ``heading``)."""
    v = np.asarray(vectors, dtype=float)
    if check_frame(frame) == "heading":
        return v.copy()
    M = np.swapaxes(heading_rotation(quat), -1, -2) @ quat_matrices(quat)  # H <- P
    vv = v.reshape(v.shape[:-1] + (-1, 3))
    return np.einsum("...ij,...kj->...ki", M, vv).reshape(v.shape)


def task_frame_velocity(R: np.ndarray, v_rel: np.ndarray, dp: np.ndarray, w_world: np.ndarray,
                        frame: str) -> np.ndarray:
    """ẋ in frame F of a point at ``dp`` (world) from the pelvis origin moving with world velocity
    ``v_rel`` relative to it. Pelvis frame: x = Rᵀ dp, so ẋ = Rᵀ (v_rel − ω × dp); heading
    frame: Rᵀ v_rel (the heading's own yaw rate is not differentiated)."""
    if check_frame(frame) == "pelvis":
        v_rel = v_rel - np.cross(w_world, dp)
    return R.T @ v_rel


def _ids(values) -> np.ndarray:
    """Model indices as int64, the type the compiled kernels take (MuJoCo's are int32)."""
    return np.array(values, dtype=np.int64)


@dataclass(frozen=True)
class RobotIndex:
    """qpos / dof / actuator indices by name, resolved from a compiled model.

    Order of the 10 motors: left hip roll, hip yaw, hip pitch, knee, foot, then right
    (the joint action order of conventions.md). Passive order: left shin, left tarsus,
    right shin, right tarsus.
    """

    motor_qpos: np.ndarray
    motor_dof: np.ndarray
    passive_qpos: np.ndarray
    passive_dof: np.ndarray
    spring_dof: np.ndarray
    actuator: np.ndarray
    gear: np.ndarray
    torque_limit: np.ndarray  # joint-side N·m = gear × ctrlrange
    max_speed: np.ndarray  # joint-side rad/s = no-load motor speed / gear
    foot_site: np.ndarray
    foot_body: np.ndarray
    pelvis_body: int
    grf_sensor_adr: np.ndarray  # sensordata address of each foot's net contact force (3)
    motor_names: tuple[str, ...] = field(default=())

    @classmethod
    def from_model(cls, m: mujoco.MjModel) -> "RobotIndex":
        def jnt(name):
            return m.joint(name)

        motors = [f"{s}-{j}" for s in SIDES for j in MOTOR_JOINTS]
        passive = [f"{s}-{j}" for s in SIDES for j in PASSIVE_JOINTS]
        springs = [f"{s}-{j}" for s in SIDES for j in SPRING_JOINTS]
        actuator_id = _ids([m.actuator(n).id for n in motors])
        if not all(m.actuator_trnid[a, 0] == jnt(n).id for a, n in zip(actuator_id, motors)):
            raise ValueError("actuator transmission does not match the motor joint names")
        gear = m.actuator_gear[actuator_id, 0].copy()
        ctrl_max = np.abs(m.actuator_ctrlrange[actuator_id]).max(axis=1)
        rpm = m.actuator_user[actuator_id, 0].copy()  # Menagerie: max no-load motor RPM
        return cls(
            motor_qpos=_ids([jnt(n).qposadr[0] for n in motors]),
            motor_dof=_ids([jnt(n).dofadr[0] for n in motors]),
            passive_qpos=_ids([jnt(n).qposadr[0] for n in passive]),
            passive_dof=_ids([jnt(n).dofadr[0] for n in passive]),
            spring_dof=_ids([jnt(n).dofadr[0] for n in springs]),
            actuator=actuator_id,
            gear=gear,
            torque_limit=gear * ctrl_max,
            max_speed=rpm * 2.0 * np.pi / 60.0 / gear,
            foot_site=_ids([m.site(n).id for n in FOOT_SITES]),
            foot_body=_ids([m.body(f"{s}-foot").id for s in SIDES]),
            pelvis_body=m.body(PELVIS).id,
            grf_sensor_adr=_ids([m.sensor_adr[m.sensor(f"{s}-foot-grf").id] for s in SIDES]),
            motor_names=tuple(motors),
        )


@dataclass
class EstimatedState:
    """What Cassie's state estimator provides (paper: observation, 47 values).

    base_linvel is in the world frame, base_angvel in the pelvis frame (gyro), as in
    MuJoCo's free joint. foot_pos / foot_quat: the sole sites relative to the pelvis
    origin, expressed in the heading frame (left row first); foot_quat is w, x, y, z.
    """

    base_pos: np.ndarray
    base_quat: np.ndarray
    base_linvel: np.ndarray
    base_angvel: np.ndarray
    motor_pos: np.ndarray
    motor_vel: np.ndarray
    passive_pos: np.ndarray
    passive_vel: np.ndarray
    foot_pos: np.ndarray
    foot_quat: np.ndarray

    @property
    def heading(self) -> np.ndarray:
        return heading_rotation(self.base_quat)


def read_state(m: mujoco.MjModel, d: mujoco.MjData, idx: RobotIndex) -> EstimatedState:
    """Read the estimator's quantities from a simulation (kinematics must be current)."""
    quat = d.qpos[3:7].copy()
    R_h = heading_rotation(quat)
    pelvis = d.xpos[idx.pelvis_body]
    foot_pos = (d.site_xpos[idx.foot_site] - pelvis) @ R_h
    foot_quat = np.empty((2, 4))
    for i, s in enumerate(idx.foot_site):
        mujoco.mju_mat2Quat(foot_quat[i], (R_h.T @ d.site_xmat[s].reshape(3, 3)).ravel())
    return EstimatedState(
        base_pos=d.qpos[0:3].copy(), base_quat=quat,
        base_linvel=d.qvel[0:3].copy(), base_angvel=d.qvel[3:6].copy(),
        motor_pos=d.qpos[idx.motor_qpos].copy(), motor_vel=d.qvel[idx.motor_dof].copy(),
        passive_pos=d.qpos[idx.passive_qpos].copy(), passive_vel=d.qvel[idx.passive_dof].copy(),
        foot_pos=foot_pos, foot_quat=foot_quat)


def measured_grf(m: mujoco.MjModel, d: mujoco.MjData, idx: RobotIndex) -> np.ndarray:
    """Ground reaction force per foot (2 × 3, world frame, acting on the robot, +z up).

    Sum over active contacts between a foot body's geoms and any non-robot geom
    (the floor). Simulator side only: a controller must never read this.
    """
    grf = np.zeros((2, 3))
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
        for k, fb in enumerate(idx.foot_body):
            if fb not in (b1, b2):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            f_world = c.frame.reshape(3, 3).T @ f6[:3]  # force of geom1 on geom2
            grf[k] += f_world if fb == b2 else -f_world
    return grf
