"""The 2 kHz substep loop, compiled: N simulations × 50 ticks per policy step.

Paper, "Task-space controller (2 kHz)": the policy's targets are held while the
controller recomputes torques every tick. Python-level work per tick is what
limits throughput here (shared facts note), so the whole loop — ``mj_step1``,
controller, actuator model, ``mj_step2`` — runs inside one numba function that
calls libmujoco through ctypes; simulations run in parallel threads (a thread pool
splitting them into contiguous shares, the compiled loop releasing the GIL) with one
``mjData`` each. The controller reads only what the robot would know
(base pose/velocity, encoders) plus the MuJoCo model quantities of the fast path
(kinematics, mass matrix: :mod:`tsloco.dynamics.mujoco_compiled`); never contacts.

Per tick and simulation:

1. ``mj_step1`` (kinematics, mass matrix, …);
2. reference at the current phase (x_ref, F_ref, φ, q_ref) from the
   :class:`~tsloco.references.table.RefTable`, advanced by dt / period(v_cmd);
3. the controller (:func:`tsloco.control.laws.controller_law`, compiled for the run's action
   space only): task space
   x_target = x_ref + residual[0:6], θ_target = θ_neutral + residual[6:10],
   τ = τ_ID + τ_orient; joint space τ = K_P (q_ref + residual − q) − K_D q̇; task residuals
   through IK (``task_ik``): joint PD to q_ref + J⁺ residual;
4. the actuator model (clip, delay line, torque–speed curve) → ``ctrl``;
5. ``mj_step2``; a non-finite state stops that simulation and flags it.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import mujoco
import numba
import numpy as np

from tsloco.control.gains import Gains
from tsloco.control.laws import JOINT, TASK, TASK_IK, ControlGains, controller_law, controller_work
from tsloco.dynamics.libmujoco import (OBJ_SITE, as_ptr, mj_comPos, mj_crb, mj_kinematics, mj_objectVelocity,
                                      mj_step1, mj_step2, profiler_timers)
from tsloco.dynamics.mujoco_compiled import LegLayout, MjArrays
from tsloco.jit import njit
from tsloco.references.library import interpolate_into
from tsloco.references.table import RefTable
from tsloco.robot.model import SimVariant, build_model
from tsloco.robot.state import RobotIndex
from tsloco.sim.actuator import ActuatorArrays, ActuatorConfig, actuate_into
from tsloco.sim.estimate import Estimate, estimate_into
from tsloco.sim.tick_sums import N_FEATURES, TickSumOptions, accumulate_features, add_grf

TICKS = 50  # controller ticks per policy step (paper: 2 kHz under a 40 Hz policy)
ACTIONS = ("task", "joint", "task_ik")  # laws.MODES: the paper's two, and task residuals through IK
FOOT_ACTIONS = ("task", "task_ik")  # action spaces whose residuals are foot positions (+ yaw, foot)


# fields of mjData the kernel reads or writes, by address (stable: not in the arena)
FIELDS = ("qpos", "qvel", "ctrl", "xpos", "xmat", "xanchor", "xaxis", "site_xpos", "subtree_com",
          "qacc", "site_xmat", "sensordata", "M")
QPOS, QVEL, CTRL, XPOS, XMAT, XANCHOR, XAXIS, SITE_XPOS, SUBTREE_COM, QACC, SITE_XMAT, SENSORDATA, MASS = \
    range(len(FIELDS))
# model sizes, in the order of SimPointers.dims
NQ, NV, NU, NBODY, NJNT, NSITE, NSENSORDATA, NM = range(8)


class SimPointers(NamedTuple):
    """Where the N simulations live: the nominal ``mjModel*`` (``model``), each
    simulation's own ``mjModel*`` (``models`` (N,): all the nominal one unless dynamics are
    randomized), one ``mjData*`` per simulation, the addresses of its :data:`FIELDS`
    (N, len(FIELDS)) and the model sizes. ``ctrl_data``/``ctrl_fields``: the ``mjData``
    the controller reads its model quantities from; the simulation's own unless
    ``own_ctrl``, where it is a second ``mjData`` of the nominal model into which every
    tick copies the estimated state (so a simulation with randomized masses does not
    tell the controller its true mass matrix, and sensor noise reaches the controller:
    :mod:`tsloco.sim.estimate`)."""

    model: int
    data: np.ndarray
    fields: np.ndarray
    dims: np.ndarray
    models: np.ndarray
    ctrl_data: np.ndarray
    ctrl_fields: np.ndarray
    own_ctrl: bool

    @classmethod
    def of(cls, m: mujoco.MjModel, datas, models=None, ctrl_datas=None) -> "SimPointers":
        """The pointers of nominal model ``m``, its ``mjData`` list ``datas``, the
        simulations' own models (default: ``m`` for all) and the controller's data
        (default: ``datas``)."""
        def addresses(ds):  # each mjData and the addresses of its FIELDS
            return (np.array([d._address for d in ds], np.intp),
                    np.array([[getattr(d, f).ctypes.data for f in FIELDS] for d in ds], np.intp))

        dims = np.array([m.nq, m.nv, m.nu, m.nbody, m.njnt, m.nsite, m.nsensordata, datas[0].M.size], np.int64)
        data, fields = addresses(datas)
        models = np.array([(mi or m)._address for mi in (models or [None] * len(datas))], np.intp)
        ctrl, ctrl_fields = (data, fields) if ctrl_datas is None else addresses(ctrl_datas)
        return cls(m._address, data, fields, dims, models, ctrl, ctrl_fields, ctrl_datas is not None)


class Commands(NamedTuple):
    """Per simulation (N,): the policy's residual (N, 10), commanded speed, gait phase
    and period, and whether it is still running (a diverged one stops)."""

    residual: np.ndarray
    speed: np.ndarray
    phase: np.ndarray
    period: np.ndarray
    alive: np.ndarray


class MotorIndex(NamedTuple):
    """qpos and qvel addresses of the 10 motors; sensordata addresses of the two feet's GRF."""

    qpos: np.ndarray
    dof: np.ndarray
    grf_adr: np.ndarray


class DelayLines(NamedTuple):
    """The actuator model's state per simulation: delay buffers (N, capacity, 10), heads
    (N,), and each simulation's line length (N,): its delay + 1 ticks (the first
    ``lengths[e]`` rows of its buffer are its line)."""

    buffers: np.ndarray
    heads: np.ndarray
    lengths: np.ndarray


class TickLogs(NamedTuple):
    """Per-tick logs (N, T, ·), written when ``on`` (see :meth:`BatchLoop.run`)."""

    on: bool
    tau: np.ndarray
    x: np.ndarray
    x_target: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    grf: np.ndarray
    ref: np.ndarray


@njit
def _run_sim(e, n_ticks, sims, est, cmd, table, speeds, dt, gains, actuators, delay, motors, layout, sums, opts,
             logs, mode, phase, alive, heads):
    """Simulation ``e``'s ``n_ticks`` ticks (the loop of the module docstring). One call per
    simulation and policy step. The per-tick functions (reference, reward features, controller
    law, actuator) are compiled calls: inlining them into it (numba's ``inline="always"``)
    bought nothing measurable once the loop is compiled with numpy's error model, and cost
    a third of the compile (docs/performance.md, levers); the small helpers of the leg
    kernel stay inlined."""
    log_on, log_tau, log_x, log_x_target, log_qpos, log_qvel, log_grf, log_ref = logs
    dims = sims.dims
    nq, nv, nu, nbody, njnt, nsite = dims[NQ], dims[NV], dims[NU], dims[NBODY], dims[NJNT], dims[NSITE]
    m_ptr, d_ptr, f = sims.models[e], sims.data[e], sims.fields[e]
    nominal, c_ptr, fc = sims.model, sims.ctrl_data[e], sims.ctrl_fields[e]
    qpos = numba.carray(as_ptr(f[QPOS]), (nq,))
    qvel = numba.carray(as_ptr(f[QVEL]), (nv,))
    ctrl = numba.carray(as_ptr(f[CTRL]), (nu,))
    site_xpos = numba.carray(as_ptr(f[SITE_XPOS]), (nsite, 3))
    qacc = numba.carray(as_ptr(f[QACC]), (nv,))
    site_xmat = numba.carray(as_ptr(f[SITE_XMAT]), (nsite, 9))
    sensordata = numba.carray(as_ptr(f[SENSORDATA]), (dims[NSENSORDATA],))
    # the controller's model quantities: the simulation's own, or (own_ctrl) the nominal model's
    c_qpos = numba.carray(as_ptr(fc[QPOS]), (nq,))
    c_qvel = numba.carray(as_ptr(fc[QVEL]), (nv,))
    data = MjArrays(c_qpos, c_qvel,
                    numba.carray(as_ptr(fc[MASS]), (dims[NM],)),
                    numba.carray(as_ptr(fc[XPOS]), (nbody, 3)),
                    numba.carray(as_ptr(fc[XMAT]), (nbody, 9)),
                    numba.carray(as_ptr(fc[XANCHOR]), (njnt, 3)),
                    numba.carray(as_ptr(fc[XAXIS]), (njnt, 3)), numba.carray(as_ptr(fc[SITE_XPOS]), (nsite, 3)),
                    numba.carray(as_ptr(fc[SUBTREE_COM]), (nbody, 3)))
    line = delay.buffers[e, :delay.lengths[e]]
    vel6 = np.empty(6)
    site_vel = np.empty((2, 3))
    grf = np.empty(6)
    acc = sums[e]
    acc[:] = 0.0
    q = np.empty(10)
    qd = np.empty(10)
    omega = np.empty(10)  # the actuator model's motor speeds: the truth (physics, not the estimate)
    ref = np.empty(table.shape[2])
    applied = np.empty(10)
    work = controller_work(layout)  # everything the controller writes: no allocation per tick
    for t in range(n_ticks):
        if est.on and t == n_ticks - est.late[e]:  # what the late observation will read
            est.seen_q[e] = qpos
            est.seen_v[e] = qvel
        mj_step1(m_ptr, d_ptr)
        if sims.own_ctrl:  # the estimated state into the nominal model: kinematics, CoMs, mass matrix
            if est.on:  # with the estimator's error of this policy step (sensor noise)
                estimate_into(c_qpos, c_qvel, qpos, qvel, est.dq[e], est.dv[e], est.rot[e])
            else:
                c_qpos[:] = qpos
                c_qvel[:] = qvel
            mj_kinematics(nominal, c_ptr)
            mj_comPos(nominal, c_ptr)
            mj_crb(nominal, c_ptr)
        for i in range(10):  # the encoders, as the estimate has them; the motors' true speed
            q[i] = c_qpos[motors.qpos[i]]
            qd[i] = c_qvel[motors.dof[i]]
            omega[i] = qvel[motors.dof[i]]
        interpolate_into(table, speeds, cmd.speed[e], phase[e], ref)
        for k in range(2):
            mj_objectVelocity(m_ptr, d_ptr, OBJ_SITE, layout.foot_site[k], vel6.ctypes.data, 0)
            site_vel[k] = vel6[3:6]
        accumulate_features(acc, qpos, qvel, qacc, site_xpos, site_xmat, site_vel, layout.foot_site,
                            ref, opts)
        # only this action space's law is compiled in: ``mode`` is a compile-time constant
        controller_law(mode, q, qd, ref, cmd.residual[e], data, layout, gains, work)
        heads[e] = actuate_into(applied, work.tau, omega, actuators.tau_max, actuators.omega_max,
                                line, heads[e], actuators.speed_limit)
        for i in range(10):
            ctrl[actuators.actuator_id[i]] = applied[i] / actuators.gear[i]
        if log_on:
            log_x[e, t] = work.leg.x.ravel()
            log_x_target[e, t] = work.x_tgt.ravel()
            log_qpos[e, t] = qpos
            log_qvel[e, t] = qvel
            log_ref[e, t] = ref
            log_tau[e, t] = applied
        mj_step2(m_ptr, d_ptr)
        add_grf(acc, sensordata, motors.grf_adr, grf)  # this step's GRF
        if log_on:
            log_grf[e, t] = grf
        phase[e] = (phase[e] + dt / cmd.period[e]) % 1.0
        ok = True
        for i in range(nv):
            if not np.isfinite(qvel[i]) or abs(qvel[i]) > 1e4:
                ok = False
        if not ok:
            alive[e] = False
            break
    mj_kinematics(m_ptr, d_ptr)  # positions (sites) consistent with the final qpos


@njit(inline="always")
def _run_range(lo, hi, n_ticks, sims, est, cmd, table, speeds, dt, gains, actuators, delay, motors, layout, sums,
               opts, logs, mode):
    phase, alive, heads = cmd.phase, cmd.alive, delay.heads
    for e in range(lo, hi):
        if alive[e]:
            _run_sim(e, n_ticks, sims, est, cmd, table, speeds, dt, gains, actuators, delay, motors, layout, sums,
                     opts, logs, mode, phase, alive, heads)


# One entry point per action space, its mode a constant: each compiles only its own
# controller law (laws.controller_law), and only when a run first uses that space. Each
# steps the simulations lo … hi − 1 without the GIL, so that BatchLoop.run can give every
# thread its share (no parfor: its lowering cost a fifth of the compile). numpy's error
# model (no ZeroDivisionError checks), inherited by everything it calls, is what the parfor
# body had: without it the task loop is ≈ 12 % slower.
@njit(nogil=True)
def _run_task(lo, hi, n_ticks, sims, est, cmd, table, speeds, dt, gains, actuators, delay, motors, layout, sums,
              opts, logs):
    _run_range(lo, hi, n_ticks, sims, est, cmd, table, speeds, dt, gains, actuators, delay, motors, layout, sums,
               opts, logs, TASK)


@njit(nogil=True)
def _run_joint(lo, hi, n_ticks, sims, est, cmd, table, speeds, dt, gains, actuators, delay, motors, layout, sums,
               opts, logs):
    _run_range(lo, hi, n_ticks, sims, est, cmd, table, speeds, dt, gains, actuators, delay, motors, layout, sums,
               opts, logs, JOINT)


@njit(nogil=True)
def _run_task_ik(lo, hi, n_ticks, sims, est, cmd, table, speeds, dt, gains, actuators, delay, motors, layout,
                 sums, opts, logs):
    _run_range(lo, hi, n_ticks, sims, est, cmd, table, speeds, dt, gains, actuators, delay, motors, layout, sums,
               opts, logs, TASK_IK)


RUN = {"task": _run_task, "joint": _run_joint, "task_ik": _run_task_ik}


@njit(nogil=True)
def _write_estimates(lo, hi, sims, est):
    """Simulations lo … hi − 1: the estimate of their current state (``est.late``: of the state
    kept that many ticks before the step's end) into the controller's ``mjData`` and its
    kinematics, for the observation (every tick rewrites it from the current state)."""
    nq, nv = sims.dims[NQ], sims.dims[NV]
    for e in range(lo, hi):
        f, fc = sims.fields[e], sims.ctrl_fields[e]
        qpos, qvel = numba.carray(as_ptr(f[QPOS]), (nq,)), numba.carray(as_ptr(f[QVEL]), (nv,))
        if est.late[e] > 0:
            qpos, qvel = est.seen_q[e], est.seen_v[e]
        estimate_into(numba.carray(as_ptr(fc[QPOS]), (nq,)), numba.carray(as_ptr(fc[QVEL]), (nv,)), qpos, qvel,
                      est.dq[e], est.dv[e], est.rot[e])
        mj_kinematics(sims.model, sims.ctrl_data[e])


class BatchLoop:
    """N Cassie simulations stepped by the compiled 2 kHz loop.

    ``action``: ``task`` (the paper's task-space controller), ``joint`` (PD
    baseline) or ``task_ik`` (task residuals into the joint PD through differential IK). ``threads``: threads stepping the simulations (default: all cores). ``run(residual,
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
        profiler_timers(False)  # MuJoCo's stage timers cost 5–10 % of a step; nothing reads them
        self.variant = SimVariant(variant) if isinstance(variant, str) else variant
        self.m = build_model(self.variant)
        self.datas = [mujoco.MjData(self.m) for _ in range(n_envs)]
        self.n = n_envs
        self.idx = RobotIndex.from_model(self.m)
        self.frame = frame
        self.layout = LegLayout.from_model(self.m, frame)
        self.gains = gains or Gains()  # a property: replacing it refreshes the compiled copy
        self.act_cfg = actuator or ActuatorConfig()
        self.reference = reference or RefTable.standing(self.m)
        self.dt = float(self.m.opt.timestep)
        self.threads = int(threads or os.cpu_count() or 1)
        self._pool, self._pool_pid = None, None  # in_threads' worker threads, made on first use
        self.sims = SimPointers.of(self.m, self.datas)
        self.cmd = Commands(np.zeros((n_envs, 10)), np.zeros(n_envs), np.zeros(n_envs),
                            np.full(n_envs, self.reference.period(0.0)), np.ones(n_envs, np.bool_))
        # the same arrays under their own names
        self.residual, self.speed, self.phase, self.period, self.alive = self.cmd
        self.models = [self.m] * n_envs  # each simulation's model: the nominal one (own_models: copies)
        self.ctrl_datas = None  # own_models(controller_nominal=True): the controller's nominal mjData
        self.est = Estimate.zeros(n_envs, self.m.nq, self.m.nv)  # the estimator's error (use_estimate: read)
        self.delay = DelayLines(np.zeros((n_envs, self.act_cfg.delay_ticks + 1, 10)), np.zeros(n_envs, np.int64),
                                np.full(n_envs, self.act_cfg.delay_ticks + 1, np.int64))
        self.buffers, self.heads, self.lengths = self.delay
        self.actuators = ActuatorArrays.for_robot(self.idx, self.act_cfg)
        self.motors = MotorIndex(self.idx.motor_qpos.astype(np.int64), self.idx.motor_dof.astype(np.int64),
                                 self.idx.grf_sensor_adr.astype(np.int64))
        self.features = np.zeros((n_envs, N_FEATURES))
        self._no_logs = self._logs(1, on=False)  # never written: reused by every run without logs
        for e in range(n_envs):
            self.reset(e)

    @property
    def gains(self) -> Gains:
        """The controller gains. To change them assign a new :class:`Gains`: the compiled
        loop's :class:`ControlGains` copy is made on assignment, not every step, so a field
        changed in place is not seen."""
        return self._gains

    @gains.setter
    def gains(self, gains: Gains) -> None:
        self._gains = gains
        self._control_gains = ControlGains.from_gains(gains)

    def own_models(self, controller_nominal: bool = True) -> None:
        """Give every simulation its own copy of the model (randomized dynamics write into
        ``models[e]``). ``controller_nominal``: the controller then reads its mass matrix
        and centres of mass from a second ``mjData`` of the nominal model, the estimated
        state copied into it every tick (masses differ: the simulation's own would tell
        the controller the truth); without it, from the simulation's (enough when only
        friction, damping or delay differ: none of them is in what the controller reads)."""
        import copy

        self.models = [copy.copy(self.m) for _ in range(self.n)]
        if controller_nominal:
            self._controller_datas()
        self.sims = SimPointers.of(self.m, self.datas, self.models, self.ctrl_datas)

    def _controller_datas(self) -> None:
        """The controller's own ``mjData`` of the nominal model, one per simulation (made once,
        holding the simulation's state and kinematics until the loop writes it every tick)."""
        if self.ctrl_datas is None:
            self.ctrl_datas = [mujoco.MjData(self.m) for _ in range(self.n)]
            for c, d in zip(self.ctrl_datas, self.datas):
                c.qpos[:], c.qvel[:] = d.qpos, d.qvel
                mujoco.mj_kinematics(self.m, c)

    def use_estimate(self) -> Estimate:
        """Let the controller and the observation read an estimate of the state (sensor noise and
        latency, :mod:`tsloco.sim.estimate`):
        it gets its own ``mjData`` of the nominal model (as with :meth:`own_models`); returns
        :attr:`est`, whose arrays the caller fills every policy step."""
        self._controller_datas()
        self.sims = SimPointers.of(self.m, self.datas, self.models, self.ctrl_datas)
        self.est = self.est._replace(on=True)
        return self.est

    def write_estimates(self) -> None:
        """The estimate (:attr:`est`) of every simulation's current state into the controller's
        ``mjData``, with its kinematics: the policy's observation reads it there."""
        if not self.est.on:
            raise RuntimeError("write_estimates needs use_estimate() first")
        self.in_threads(_write_estimates, self.n, self.sims, self.est)

    def set_delays(self, envs, ticks) -> None:
        """The actuator delay (2 kHz ticks) of the simulations ``envs`` from their next
        :meth:`restart` on; the buffers grow to the longest line asked for."""
        envs, ticks = np.asarray(envs, np.int64), np.asarray(ticks, np.int64)
        if np.any(ticks < 0):
            raise ValueError(f"actuator delays must be >= 0 ticks, got {ticks.min()}")
        need = int(ticks.max(initial=0)) + 1
        if need > self.buffers.shape[1]:
            grown = np.zeros((self.n, need, 10))
            grown[:, :self.buffers.shape[1]] = self.buffers
            self.delay = self.delay._replace(buffers=grown)
            self.buffers = grown
        self.lengths[envs] = ticks + 1

    def reset(self, e: int, qpos=None, qvel=None, speed: float = 0.0, phase: float = 0.0) -> None:
        d, m = self.datas[e], self.models[e]
        mujoco.mj_resetDataKeyframe(m, d, 0)
        if qpos is not None:
            d.qpos[:] = qpos
        if qvel is not None:
            d.qvel[:] = qvel
        mujoco.mj_forward(m, d)
        self.restart([e], [speed], [phase])

    def restart(self, envs, speeds, phases) -> None:
        """The loop's per-episode state of the simulations ``envs`` (their mjData already
        in its initial state): empty delay lines, commanded speed, gait phase and period,
        running again."""
        envs, speeds = np.asarray(envs, np.int64), np.asarray(speeds, float)
        self.delay.buffers[envs] = 0.0
        self.delay.heads[envs] = 0
        self.speed[envs], self.phase[envs] = speeds, np.asarray(phases, float) % 1.0
        self.period[envs] = self.reference.period(speeds)
        self.alive[envs] = True

    def in_threads(self, kernel, n: int, *args) -> None:
        """``kernel(lo, hi, *args)`` (a compiled function that releases the GIL) over 0 … n − 1
        in ``threads`` contiguous shares, the last on the calling thread."""
        k = max(1, min(self.threads, n))
        if k == 1:
            kernel(0, n, *args)
            return
        if self._pool is None or self._pool_pid != os.getpid():  # a forked worker makes its own
            self._pool, self._pool_pid = ThreadPoolExecutor(self.threads - 1, "tsloco-sim"), os.getpid()
        cut = [n * i // k for i in range(k + 1)]
        futures = [self._pool.submit(kernel, cut[i], cut[i + 1], *args) for i in range(k - 1)]
        kernel(cut[k - 1], n, *args)
        for f in futures:
            f.result()

    def _logs(self, T: int, on: bool = True) -> TickLogs:
        m, n = self.m, self.n
        return TickLogs(on, np.zeros((n, T, 10)), np.zeros((n, T, 6)), np.zeros((n, T, 6)),
                        np.zeros((n, T, m.nq)), np.zeros((n, T, m.nv)), np.zeros((n, T, 6)),
                        np.zeros((n, T, self.reference.table.shape[2])))

    def run(self, residual: np.ndarray | None = None, n_ticks: int = TICKS, log: bool = False,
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
        logs = self._logs(n_ticks) if log else self._no_logs
        self.in_threads(RUN[self.action], self.n, n_ticks, self.sims, self.est, self.cmd, self.reference.table,
                        self.reference.speeds, self.dt, self._control_gains, self.actuators, self.delay, self.motors,
                        self.layout, self.features, TickSumOptions(float(swing_height), bool(swing_vel_weight)), logs)
        if log:
            return {"tau": logs.tau, "x": logs.x, "x_target": logs.x_target, "qpos": logs.qpos,
                    "qvel": logs.qvel, "grf": logs.grf, "ref": logs.ref}
        return None
