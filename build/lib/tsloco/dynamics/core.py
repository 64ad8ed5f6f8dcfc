"""Dynamics in independent coordinates: the algebra both backends share.

Paper: "Robot model for control" — springs rigid for control, closed loops
eliminated with the loop-closure constraints, leaving independent coordinates.

Independent velocities (n = 18): base (6: MuJoCo's free joint, world linear and
pelvis-frame angular velocity), the 10 motors, and the 2 achilles-rod spins (the
rod's rotation about its own axis, which no constraint fixes). Per leg the
dependent velocities are the rod's two other rotations, tarsus, foot crank and
plantar rod; the springs (shin, heel spring) have zero velocity (rigid).

With the loop Jacobian Jc (12 × nv, rank 10), A = Jc[:, dep], B = Jc[:, ind]:

    v = Γ v_ind,   Γ[ind] = I,   Γ[dep] = −(AᵀA)⁻¹ Aᵀ B,   Γ[springs] = 0
    M_r = Γᵀ M Γ,  G_r = Γᵀ G,  h_r = Γᵀ (h − τ_passive),  J_r = J Γ

Motors are independent coordinates, so a motor torque τ_m enters the reduced
equations as itself: the motor rows of a reduced generalized force are torques.

Task-space quantities are in the heading frame H (conventions.md):
``J_r`` (6 × 18) maps v_ind to the feet velocities *relative to the pelvis
origin*, expressed in H (the heading frame held at the current state);
``J_w`` (6 × 18) is the world-frame floating-base feet Jacobian, also in H.

Λ and the swing gravity term follow the "leg as a manipulator on a fixed pelvis"
formulation (conventions.md, Jacobian pitfall). The manipulator's joints are the
three that place the foot point, hip roll, hip pitch and knee (``task_cols``);
hip yaw and foot pitch are the orientation joints, driven by the paper's joint PD
τ_orient, and are held (locked) in this model. Per leg, c = task_cols:

    Λ = (J_leg M_leg⁻¹ J_legᵀ)⁻¹,   J_leg = J_r[leg, c] (3 × 3),  M_leg = M_r[c, c]
    gravity term g_x = Λ J_leg M_leg⁻¹ G_r[c]      (a foot-space force)

so τ = J_legᵀ g_x = G_r[c] holds a hung leg against gravity exactly. Two rejected
alternatives, measured on the hung robot with ẍ_des = 0: with all six leg columns
(5 motors + rod spin) in J the gravity in J's null space is left to the PD and the
foot sags 3–5 mm; on the floating-base M with the pelvis-relative J the term is
identically zero (pelvis and foot fall together) and a swing leg would sag
≈ g / K_P,z ≈ 2.5 cm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tsloco.dynamics.linalg import dependent_map, leg_operational_space
from tsloco.robot.state import TASK_MOTORS

LEGS = 2


@dataclass(frozen=True)
class Partition:
    """Index sets of the full velocity vector (MuJoCo dof order, nv = 32).

    ``ind``: independent dofs in reduced order (base 6, motors 10, rod spins 2);
    ``dep``: loop-dependent dofs under rigid springs; ``spring``: shin, heel spring.
    ``est_known`` / ``est_unknown``: the estimator's split (measured: base, motors,
    rod spins, shin, tarsus; solved from the loops: rod wy/wz, heel spring, crank,
    plantar rod). ``leg_cols[k]``: leg k's columns in the reduced vector (its 5
    motors, then its rod spin); ``task_cols[k]``: its hip roll, hip pitch and knee,
    the task-space controller's joints.
    """

    nv: int
    ind: np.ndarray
    dep: np.ndarray
    spring: np.ndarray
    est_known: np.ndarray
    est_unknown: np.ndarray
    motor_cols: np.ndarray
    leg_cols: np.ndarray
    task_cols: np.ndarray

    @property
    def n(self) -> int:
        return len(self.ind)

    @classmethod
    def from_model(cls, m) -> "Partition":
        def dof(name):
            return int(m.joint(name).dofadr[0])

        ind, dep, spring, unknown = list(range(6)), [], [], []
        motors = []
        for side in ("left", "right"):
            rod = dof(f"{side}-achilles-rod")  # ball: wx (spin about the rod), wy, wz
            for j in ("hip-roll", "hip-yaw", "hip-pitch", "knee", "foot"):
                motors.append(dof(f"{side}-{j}"))
            dep += [rod + 1, rod + 2, dof(f"{side}-tarsus"), dof(f"{side}-foot-crank"),
                    dof(f"{side}-plantar-rod")]
            spring += [dof(f"{side}-shin"), dof(f"{side}-heel-spring")]
            unknown += [rod + 1, rod + 2, dof(f"{side}-heel-spring"), dof(f"{side}-foot-crank"),
                        dof(f"{side}-plantar-rod")]
        spins = [dof("left-achilles-rod"), dof("right-achilles-rod")]
        ind = ind + motors + spins
        known = sorted(set(range(m.nv)) - set(unknown))
        col = {j: i for i, j in enumerate(ind)}  # dof → column of the reduced vector
        motor_cols = np.array([col[j] for j in motors])
        n_motors = len(motors) // LEGS
        leg_cols = np.array([[col[j] for j in motors[n_motors * k:n_motors * (k + 1)]] + [col[spins[k]]]
                             for k in range(LEGS)])
        return cls(nv=m.nv, ind=np.array(ind), dep=np.array(dep), spring=np.array(spring),
                   est_known=np.array(known), est_unknown=np.array(unknown),
                   motor_cols=motor_cols, leg_cols=leg_cols, task_cols=leg_cols[:, TASK_MOTORS])


def velocity_map(Jc: np.ndarray, known: np.ndarray, unknown: np.ndarray, nv: int) -> np.ndarray:
    """P (nv × |known|) with v = P v_known satisfying Jc v = 0 in the least-squares sense.

    P[known] = I, P[unknown] = −(AᵀA)⁻¹AᵀB (A = Jc[:, unknown], B = Jc[:, known]); the
    pseudo-inverse absorbs Jc's redundant rows. Dofs in neither set get zero rows.
    """
    P = np.zeros((nv, len(known)))
    P[known, np.arange(len(known))] = 1.0
    P[unknown] = dependent_map(np.ascontiguousarray(Jc[:, unknown]), np.ascontiguousarray(Jc[:, known]))
    return P


@dataclass
class ReducedDynamics:
    """Independent-coordinate dynamics of Cassie at one estimated state.

    Shapes (n = 18): Gamma (nv × n), M_r (n × n), G_r, h_r (n), J_r, J_w (6 × n,
    left foot rows 0–2, right 3–5), x, xd (2 × 3: feet relative to the pelvis origin),
    Lambda (2 × 3 × 3), gravity_x (2 × 3: Λ J M⁻¹ G per leg, fixed-pelvis leg on its task
    joints), R_frame (3 × 3, W <- F). Task-space quantities are in the frame F the backend
    was asked for (``tsloco.robot.TASK_FRAMES``: heading by default, or pelvis).
    """

    Gamma: np.ndarray
    M_r: np.ndarray
    G_r: np.ndarray
    h_r: np.ndarray
    J_r: np.ndarray
    J_w: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    Lambda: np.ndarray
    gravity_x: np.ndarray
    R_frame: np.ndarray
    partition: Partition

    def leg_jacobian(self, leg: int) -> np.ndarray:
        """J_leg (3 × 3): foot-relative-to-pelvis Jacobian on the leg's task joints."""
        return self.J_r[3 * leg:3 * leg + 3][:, self.partition.task_cols[leg]]


def reduce(part: Partition, M, h, G, tau_passive, Jc, J_feet, J_pelvis, R_frame,
           x, xd) -> ReducedDynamics:
    """Project full-coordinate quantities (MuJoCo velocity convention) to independent ones.

    ``J_feet`` (6 × nv): world translational Jacobians of the sole sites (left, right);
    ``J_pelvis`` (3 × nv): of the pelvis origin. ``x``/``xd`` are passed through.
    """
    Gam = velocity_map(Jc, part.ind, part.dep, part.nv)
    Gam[part.spring] = 0.0
    M_r = Gam.T @ M @ Gam
    G_r = Gam.T @ G
    h_r = Gam.T @ (h - tau_passive)
    Rt = R_frame.T
    J_rel = np.vstack([Rt @ (J_feet[3 * k:3 * k + 3] - J_pelvis) for k in range(LEGS)]) @ Gam
    J_w = np.vstack([Rt @ J_feet[3 * k:3 * k + 3] for k in range(LEGS)]) @ Gam
    Lam = np.empty((LEGS, 3, 3))
    grav = np.empty((LEGS, 3))
    for k in range(LEGS):
        c = part.task_cols[k]
        Lam[k], grav[k] = leg_operational_space(np.ascontiguousarray(J_rel[3 * k:3 * k + 3][:, c]),
                                                np.ascontiguousarray(M_r[np.ix_(c, c)]),
                                                np.ascontiguousarray(G_r[c]))
    return ReducedDynamics(Gamma=Gam, M_r=M_r, G_r=G_r, h_r=h_r, J_r=J_rel, J_w=J_w, x=x, xd=xd,
                           Lambda=Lam, gravity_x=grav, R_frame=R_frame, partition=part)
