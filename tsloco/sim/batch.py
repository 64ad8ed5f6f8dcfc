"""The 2 kHz substep loop, compiled: N simulations × 50 ticks per policy step.

Paper, "Task-space controller (2 kHz)": the policy's targets are held while the
controller recomputes torques every tick. Python-level work per tick is what
limits throughput here (shared facts note), so the whole loop — ``mj_step1``,
controller, actuator model, ``mj_step2`` — runs inside one numba function that
calls libmujoco through ctypes; simulations run in parallel threads (``prange``)
with one ``mjData`` each. The controller reads only what the robot would know
(base pose/velocity, encoders) plus the MuJoCo model quantities of the fast path
(kinematics, mass matrix: :mod:`tsloco.dynamics.mujoco_compiled`); never contacts.

Per tick and simulation:

1. ``mj_step1`` (kinematics, mass matrix, …), ``mj_fullM``;
2. reference at the current phase (x_ref, F_ref, φ, q_ref) from the
   :class:`~tsloco.references.table.RefTable`, advanced by dt / period(v_cmd);
3. task space: x_target = x_ref + residual[0:6], θ_target = θ_neutral +
   residual[6:10]; τ = τ_ID + τ_orient.  Joint space: τ = K_P (q_ref + residual −
   q) − K_D q̇;
4. the actuator model (clip, delay line, torque–speed curve) → ``ctrl``;
5. ``mj_step2``; a non-finite state stops that simulation and flags it.
"""

from __future__ import annotations

import os

import llvmlite.binding
import mujoco
import numba
import numpy as np
from numba import njit, prange
from numba.core import types
from numba.extending import intrinsic

from tsloco.sim.actuator import ActuatorConfig
from tsloco.control.gains import Gains
from tsloco.control.laws import joint_pd_torque, orientation_torque, task_space_torque
from tsloco.sim.actuator import actuate
from tsloco.dynamics.mujoco_compiled import LegLayout, heading_from_quat, leg_task_dynamics
from tsloco.robot.model import SimVariant, build_model
from tsloco.sim.tick_sums import FREF, GRF, N_FEATURES, accumulate_features
from tsloco.references.table import BASE_VX, BASE_VZ, BASE_Z, F_REF, PHI, Q_MOTOR, X_REF, RefTable, interp_ref
from tsloco.robot.state import RobotIndex

ACTIONS = ("task", "joint")


def _load_libmujoco() -> None:
    """Make libmujoco's symbols visible to numba-compiled code (by name, so cacheable)."""
    folder = os.path.dirname(mujoco.__file__)
    name = sorted(f for f in os.listdir(folder) if f.startswith("libmujoco.so"))
    if not name:
        raise RuntimeError(f"libmujoco.so not found in {folder}")
    llvmlite.binding.load_library_permanently(os.path.join(folder, name[-1]))


_load_libmujoco()
# pointers are passed as integers (same ABI as mjModel* / mjData* / mjtNum*)
_mj_step1 = types.ExternalFunction("mj_step1", types.void(types.intp, types.intp))
_mj_step2 = types.ExternalFunction("mj_step2", types.void(types.intp, types.intp))
_mj_fullM = types.ExternalFunction("mj_fullM", types.void(types.intp, types.intp, types.intp))
_mj_kinematics = types.ExternalFunction("mj_kinematics", types.void(types.intp, types.intp))
# mj_objectVelocity(m, d, objtype, objid, res[6], flg_local)
_mj_objectVelocity = types.ExternalFunction(
    "mj_objectVelocity", types.void(types.intp, types.intp, types.intc, types.intc, types.intp, types.intc))
_OBJ_SITE = int(mujoco.mjtObj.mjOBJ_SITE)


@intrinsic
def _as_ptr(typingctx, addr):
    """int address → float64* (for numba.carray over mjData's own memory)."""
    sig = types.CPointer(types.float64)(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen


@njit(cache=True)
def controller_torque(task, q, qd, ref, residual, theta_ref, qpos, qvel, M, xpos, xmat, xanchor,
                      xaxis, site_xpos, subtree_com, kp_sw, kd_sw, kp_st, kd_st, kp_o, kd_o, kp_j,
                      kd_j, leg_dofs, dep_l, task_l, kind, jnt, body, sub, anc, subtree_mass,
                      loop_body, loop_anchor, foot_site, foot_body, pelvis, pelvis_frame):
    """Commanded motor torques (10,) of one tick, plus feet x and targets (2, 3).

    ``ref`` is the reference row at the current phase (x_ref, F_ref, φ, q_ref);
    ``residual`` the policy's (10,) in the action order of conventions.md.
    """
    if task:
        J, Lam, grav, x, xd = leg_task_dynamics(
            qpos, qvel, M, xpos, xmat, xanchor, xaxis, site_xpos, subtree_com, leg_dofs, dep_l,
            task_l, kind, jnt, body, sub, anc, subtree_mass, loop_body, loop_anchor, foot_site,
            foot_body, pelvis, pelvis_frame)
        x_tgt = (ref[X_REF] + residual[0:6]).reshape(2, 3)
        F_ref = ref[F_REF].copy().reshape(2, 3)
        tau = task_space_torque(J, Lam, grav, x, xd, x_tgt, F_ref, ref[PHI].copy(),
                                kp_sw, kd_sw, kp_st, kd_st)
        tau += orientation_torque(q, qd, theta_ref + residual[6:10], kp_o, kd_o)
        return tau, x, x_tgt
    tau = joint_pd_torque(q, qd, ref[Q_MOTOR] + residual, kp_j, kd_j)
    return tau, np.zeros((2, 3)), np.zeros((2, 3))


# fields of mjData the kernel reads or writes, by address (stable: not in the arena)
FIELDS = ("qpos", "qvel", "ctrl", "xpos", "xmat", "xanchor", "xaxis", "site_xpos", "subtree_com",
          "qacc", "site_xmat", "sensordata")


@njit(parallel=True, cache=True)
def _run(n_ticks, m_ptr, d_ptr, f_ptr, dims, M_buf, task, residual, theta_ref, speed, phase, period,
         table, speeds, dt, kp_sw, kd_sw, kp_st, kd_st, kp_o, kd_o, kp_j, kd_j,
         tau_max, omega_max, gear, act_id, speed_limit, buffers, heads, motor_q, motor_d,
         leg_dofs, dep_l, task_l, kind, jnt, body, sub, anc, subtree_mass, loop_body,
         loop_anchor, foot_site, foot_body, pelvis, pelvis_frame, alive, log_tau, log_x, log_xtgt, log_on,
         feat, swing_height, swing_vel_weight, grf_adr, log_qpos, log_qvel, log_grf, log_ref):
    nq, nv, nu, nbody, njnt, nsite = dims[0], dims[1], dims[2], dims[3], dims[4], dims[5]
    for e in prange(d_ptr.shape[0]):
        if not alive[e]:
            continue
        qpos = numba.carray(_as_ptr(f_ptr[e, 0]), (nq,))
        qvel = numba.carray(_as_ptr(f_ptr[e, 1]), (nv,))
        ctrl = numba.carray(_as_ptr(f_ptr[e, 2]), (nu,))
        xpos = numba.carray(_as_ptr(f_ptr[e, 3]), (nbody, 3))
        xmat = numba.carray(_as_ptr(f_ptr[e, 4]), (nbody, 9))
        xanchor = numba.carray(_as_ptr(f_ptr[e, 5]), (njnt, 3))
        xaxis = numba.carray(_as_ptr(f_ptr[e, 6]), (njnt, 3))
        site_xpos = numba.carray(_as_ptr(f_ptr[e, 7]), (nsite, 3))
        subtree_com = numba.carray(_as_ptr(f_ptr[e, 8]), (nbody, 3))
        qacc = numba.carray(_as_ptr(f_ptr[e, 9]), (nv,))
        site_xmat = numba.carray(_as_ptr(f_ptr[e, 10]), (nsite, 9))
        sensordata = numba.carray(_as_ptr(f_ptr[e, 11]), (dims[6],))
        M = M_buf[e]
        vel6 = np.empty(6)
        site_vel = np.empty((2, 3))
        feat[e] = 0.0
        q = np.empty(10)
        qd = np.empty(10)
        for t in range(n_ticks):
            _mj_step1(m_ptr, d_ptr[e])
            for i in range(10):
                q[i] = qpos[motor_q[i]]
                qd[i] = qvel[motor_d[i]]
            ref = interp_ref(table, speeds, speed[e], phase[e])
            for k in range(2):
                _mj_objectVelocity(m_ptr, d_ptr[e], _OBJ_SITE, foot_site[k], vel6.ctypes.data, 0)
                site_vel[k] = vel6[3:6]
            accumulate_features(feat[e], qpos, qvel, qacc, site_xpos, site_xmat, site_vel, foot_site,
                                ref[PHI], ref[BASE_Z], ref[BASE_VX], ref[BASE_VZ], swing_height,
                                swing_vel_weight)
            for c in range(6):
                feat[e, FREF + c] += ref[F_REF][c]
            if task:
                _mj_fullM(m_ptr, d_ptr[e], M.ctypes.data)
            tau, x, x_tgt = controller_torque(
                task, q, qd, ref, residual[e], theta_ref, qpos, qvel, M, xpos, xmat, xanchor, xaxis,
                site_xpos, subtree_com, kp_sw, kd_sw, kp_st, kd_st, kp_o, kd_o, kp_j, kd_j,
                leg_dofs, dep_l, task_l, kind, jnt, body, sub, anc, subtree_mass, loop_body,
                loop_anchor, foot_site, foot_body, pelvis, pelvis_frame)
            if log_on:
                log_x[e, t] = x.ravel()
                log_xtgt[e, t] = x_tgt.ravel()
                log_qpos[e, t] = qpos
                log_qvel[e, t] = qvel
                log_ref[e, t] = ref
            applied, heads[e] = actuate(tau, qd, tau_max, omega_max, buffers[e], heads[e], speed_limit)
            for i in range(10):
                ctrl[act_id[i]] = applied[i] / gear[i]
            if log_on:
                log_tau[e, t] = applied
            _mj_step2(m_ptr, d_ptr[e])
            for k in range(2):  # this step's GRF (world, on the foot) from the contact sensors
                for c in range(3):
                    feat[e, GRF + 3 * k + c] += sensordata[grf_adr[k] + c]
                    if log_on:
                        log_grf[e, t, 3 * k + c] = sensordata[grf_adr[k] + c]
            phase[e] = (phase[e] + dt / period[e]) % 1.0
            ok = True
            for i in range(nv):
                if not np.isfinite(qvel[i]) or abs(qvel[i]) > 1e4:
                    ok = False
            if not ok:
                alive[e] = False
                break
        _mj_kinematics(m_ptr, d_ptr[e])  # positions (sites) consistent with the final qpos


@njit(cache=True)
def _observe(obs, f_ptr, dims, speed, phase, motor_q, motor_d, passive_q, passive_d, foot_site, pelvis):
    """The policy's observation of every simulation, compiled (layout: tsloco.env.cassie_env):
    v_cmd, base linear/angular velocity, quaternion, motor and passive encoders, feet relative
    to the pelvis in the heading frame, sin/cos of 2π·phase."""
    nq, nv, nbody, nsite = dims[0], dims[1], dims[3], dims[5]
    for e in range(obs.shape[0]):
        qpos = numba.carray(_as_ptr(f_ptr[e, 0]), (nq,))
        qvel = numba.carray(_as_ptr(f_ptr[e, 1]), (nv,))
        xpos = numba.carray(_as_ptr(f_ptr[e, 3]), (nbody, 3))
        site_xpos = numba.carray(_as_ptr(f_ptr[e, 7]), (nsite, 3))
        o = obs[e]
        o[0] = speed[e]
        for i in range(6):
            o[1 + i] = qvel[i]
        for i in range(4):
            o[7 + i] = qpos[3 + i]
        for i in range(10):
            o[11 + i] = qpos[motor_q[i]]
            o[21 + i] = qvel[motor_d[i]]
        for i in range(4):
            o[31 + i] = qpos[passive_q[i]]
            o[35 + i] = qvel[passive_d[i]]
        R = heading_from_quat(qpos[3:7])
        for k in range(2):
            for r in range(3):
                acc = 0.0
                for c in range(3):
                    acc += (site_xpos[foot_site[k], c] - xpos[pelvis, c]) * R[c, r]
                o[39 + 3 * k + r] = acc
        ph = 2.0 * np.pi * phase[e]
        o[45], o[46] = np.sin(ph), np.cos(ph)


class BatchLoop:
    """N Cassie simulations stepped by the compiled 2 kHz loop.

    ``action``: ``task`` (the paper's task-space controller) or ``joint`` (PD
    baseline). ``threads``: numba threads (default: all cores). ``run(residual,
    n_ticks)`` advances every simulation ``n_ticks`` with the residual (N, 10) held.
    """

    def __init__(self, n_envs: int, action: str = "task", variant: SimVariant | str = "floor",
                 gains: Gains | None = None, actuator: ActuatorConfig | None = None,
                 reference: RefTable | None = None, threads: int | None = None,
                 frame: str = "heading"):
        if action not in ACTIONS:
            raise ValueError(f"unknown action space {action!r}; valid: {', '.join(ACTIONS)}")
        if n_envs < 1:
            raise ValueError("n_envs must be >= 1")
        self.action = action
        self.variant = SimVariant(variant) if isinstance(variant, str) else variant
        self.m = build_model(self.variant)
        self.datas = [mujoco.MjData(self.m) for _ in range(n_envs)]
        self.n = n_envs
        self.idx = RobotIndex.from_model(self.m)
        self.frame = frame
        self.layout = LegLayout.from_model(self.m, frame)
        self.gains = gains or Gains()
        self.act_cfg = actuator or ActuatorConfig()
        self.reference = reference or RefTable.standing(self.m)
        self.dt = float(self.m.opt.timestep)
        self.threads = threads or numba.config.NUMBA_NUM_THREADS
        m = self.m
        self.dims = np.array([m.nq, m.nv, m.nu, m.nbody, m.njnt, m.nsite, m.nsensordata], np.int64)
        self.d_ptr = np.array([d._address for d in self.datas], np.intp)
        self.f_ptr = np.array([[getattr(d, f).ctypes.data for f in FIELDS] for d in self.datas], np.intp)
        self.M_buf = np.zeros((n_envs, m.nv, m.nv))
        self.buffers = np.zeros((n_envs, self.act_cfg.delay_ticks + 1, 10))
        self.heads = np.zeros(n_envs, np.int64)
        self.speed = np.zeros(n_envs)
        self.phase = np.zeros(n_envs)
        self.period = np.full(n_envs, self.reference.period(0.0))
        self.alive = np.ones(n_envs, np.bool_)
        self.residual = np.zeros((n_envs, 10))
        self.features = np.zeros((n_envs, N_FEATURES))
        for e in range(n_envs):
            self.reset(e)

    def observe(self, out: np.ndarray | None = None) -> np.ndarray:
        """(N, 47) observations of all simulations at their current state (compiled; the
        layout of :mod:`tsloco.env.cassie_env`)."""
        out = np.empty((self.n, 47)) if out is None else out
        idx = self.idx
        _observe(out, self.f_ptr, self.dims, self.speed, self.phase, idx.motor_qpos.astype(np.int64),
                 idx.motor_dof.astype(np.int64), idx.passive_qpos.astype(np.int64),
                 idx.passive_dof.astype(np.int64), idx.foot_site.astype(np.int64), int(idx.pelvis_body))
        return out

    def reset(self, e: int, qpos=None, qvel=None, speed: float = 0.0, phase: float = 0.0) -> None:
        d = self.datas[e]
        mujoco.mj_resetDataKeyframe(self.m, d, 0)
        if qpos is not None:
            d.qpos[:] = qpos
        if qvel is not None:
            d.qvel[:] = qvel
        mujoco.mj_forward(self.m, d)
        self.buffers[e] = 0.0
        self.heads[e] = 0
        self.speed[e], self.phase[e] = speed, phase % 1.0
        self.period[e] = self.reference.period(speed)
        self.alive[e] = True

    def run(self, residual: np.ndarray | None = None, n_ticks: int = 50, log: bool = False,
            swing_height: float = 0.15, swing_vel_weight: bool = False):
        """Advance all live simulations ``n_ticks`` with the residual held.

        Afterwards ``self.features`` (N, N_FEATURES) holds the ticks' summed reward
        features (:mod:`tsloco.sim.tick_sums`), measured GRF sums included.
        With ``log`` returns per-tick arrays (N, n_ticks, ·): ``tau`` (applied motor
        torques), ``x`` and ``x_target`` (feet in the task-space frame; task space only),
        ``qpos``/``qvel`` and ``ref`` (the reference row, :mod:`tsloco.references.table`
        channels) at the start of each tick, and ``grf`` (the tick's measured GRF,
        world frame, L xyz R xyz).
        """
        if residual is not None:
            self.residual[:] = residual
        g, a = self.gains, self.act_cfg
        T = n_ticks if log else 1
        m = self.m
        log_tau = np.zeros((self.n, T, 10))
        log_x = np.zeros((self.n, T, 6))
        log_xt = np.zeros((self.n, T, 6))
        log_q, log_v = np.zeros((self.n, T, m.nq)), np.zeros((self.n, T, m.nv))
        log_grf, log_ref = np.zeros((self.n, T, 6)), np.zeros((self.n, T, self.reference.table.shape[2]))
        numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
        ref = self.reference
        _run(n_ticks, self.m._address, self.d_ptr, self.f_ptr, self.dims, self.M_buf,
             self.action == "task", self.residual, g.theta_ref(), self.speed, self.phase, self.period,
             ref.table, ref.speeds, self.dt, g.kp_swing, g.kd_swing, g.kp_stance, g.kd_stance,
             g.kp_orient, g.kd_orient, g.kp_joint10, g.kd_joint10, self.idx.torque_limit,
             self.idx.max_speed, self.idx.gear, self.idx.actuator.astype(np.int64), a.speed_limit,
             self.buffers, self.heads, self.idx.motor_qpos.astype(np.int64),
             self.idx.motor_dof.astype(np.int64), *self.layout.args(), self.alive,
             log_tau, log_x, log_xt, log, self.features, swing_height, swing_vel_weight,
             self.idx.grf_sensor_adr.astype(np.int64), log_q, log_v, log_grf, log_ref)
        if log:
            return {"tau": log_tau, "x": log_x, "x_target": log_xt, "qpos": log_q, "qvel": log_v,
                    "grf": log_grf, "ref": log_ref}
        return None
