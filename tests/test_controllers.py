"""Task-space controller and joint PD, tested as physics (paper: "Task-space
controller (2 kHz)"): a hung robot holding and tracking setpoints, continuous
torques through stance/swing switching, commanded forces appearing at the contacts,
and the same torques from both dynamics backends and the compiled loop."""

import mujoco
import numpy as np
import pytest

from tsloco.sim.actuator import ActuatorConfig
from tsloco.control.gains import Gains, GainError
from tsloco.control.task_space import JointPDController, TaskSpaceController
from states import random_state
from tsloco.dynamics import MujocoDynamics, PinocchioDynamics
from tsloco.control.laws import TASK, ControlGains, controller_torque
from tsloco.dynamics.mujoco_compiled import LegLayout, MjArrays, leg_task_dynamics_from_data
from tsloco.sim.batch import BatchLoop
from tsloco.references.table import F_REF, N_CHANNELS, PHI, Q_MOTOR, X_REF, XD_REF, RefTable
from tsloco.robot.state import FOOT, HIP_YAW, RobotIndex, heading_rotation, read_state
from tsloco.sim.single import CassieSim


def _const_ref(m, x=None, F=None, phi=(0.0, 0.0)):
    """A constant reference: feet at x (default: where 'home' puts them), F_ref, φ."""
    ref = RefTable.standing(m)
    if x is not None:
        ref.table[:, :, X_REF] = np.asarray(x).ravel()
    ref.table[:, :, F_REF] = 0.0 if F is None else np.asarray(F).ravel()
    ref.table[:, :, PHI] = phi
    return ref


def _hung_run(residual, seconds, settle=0.5):
    """Hung robot, swing mode, target = feet after settling (+ residual): feet error log."""
    loop = BatchLoop(1, "task", "hung", threads=1)
    loop.reference = _const_ref(loop.m)  # targets = home feet while settling
    for _ in range(int(settle * 40)):
        loop.run(n_ticks=50)
    mujoco.mj_forward(loop.m, loop.datas[0])
    x0 = read_state(loop.m, loop.datas[0], loop.idx).foot_pos
    loop.reference = _const_ref(loop.m, x=x0)
    logs = [loop.run(np.r_[residual, np.zeros(4)][None], n_ticks=50, log=True) for _ in range(int(seconds * 40))]
    x = np.concatenate([lg["x"][0] for lg in logs])
    xt = np.concatenate([lg["x_target"][0] for lg in logs])
    return x - xt


def test_hung_leg_holds_its_pose_with_zero_desired_acceleration():
    """Target = current foot position: gravity compensation alone holds both legs."""
    err = _hung_run(np.zeros(6), 1.0)
    worst = np.abs(err).max(axis=0).reshape(2, 3)
    print("hold error over 1 s (mm), rows L/R, cols x/y/z:\n", np.round(worst * 1e3, 3))
    assert worst.max() < 3e-3


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_swing_setpoint_step_is_reached_and_held(axis):
    step = np.zeros(6)
    step[[axis, axis + 3]] = 0.05
    err = _hung_run(step, 2.0)
    last = np.abs(err[-1000:]).max()
    e = np.abs(err[:, [axis, axis + 3]]).max(axis=1)
    settle = (np.where(e > 0.02 * 0.05)[0].max() + 1) * 0.0005
    print(f"axis {'xyz'[axis]}: max error over the last 0.5 s {last * 1e3:.2f} mm, "
          f"settling time to 2 % (1 mm) {settle:.3f} s")
    assert last <= 0.01


def test_torque_is_continuous_through_stance_swing_ramps():
    """φ ramps 0 → 1 → 0 over 20 ms: tick-to-tick torque changes stay within what the
    ramp implies, |Δφ|·|τ(φ=1) − τ(φ=0)|, plus the state's own evolution."""
    sim = CassieSim("hung", ActuatorConfig(delay_ticks=0, speed_limit=False))
    dyn, ctl = MujocoDynamics(sim.m, sim.d), TaskSpaceController()
    mujoco.mj_forward(sim.m, sim.d)
    x0 = dyn.compute().x.copy()
    F = np.array([[0, 0, 30.0], [0, 0, 30.0]])  # moderate: the hung feet push into the air
    ticks = 400
    phi_t = np.clip(np.minimum(np.arange(ticks) - 100, 300 - np.arange(ticks)) / 40.0, 0, 1)
    prev, worst_excess, worst_jump = None, 0.0, 0.0
    for t in range(ticks):
        r, est = dyn.compute(), sim.state()
        phi = np.array([phi_t[t], phi_t[t]])
        tau = ctl.torque(r, est, x0, F, phi)
        if prev is not None:
            span = np.abs(ctl.torque(r, est, x0, F, np.ones(2)) - ctl.torque(r, est, x0, F, np.zeros(2)))
            implied = abs(phi_t[t] - phi_t[t - 1]) * span
            jump = np.abs(tau - prev)
            worst_jump = max(worst_jump, jump.max())
            worst_excess = max(worst_excess, (jump - implied).max())
        prev = tau
        sim.step(tau)
        mujoco.mj_forward(sim.m, sim.d)
    print(f"max tick-to-tick torque change {worst_jump:.3f} N m; beyond the ramp's share {worst_excess:.3f} N m;"
          f" a hard switch would jump {np.abs(span).max():.2f} N m")
    assert worst_excess < 0.25  # what the state itself changes in one 0.5 ms tick
    # a hard switch (no ramp) would jump by the full span in one tick
    assert worst_jump < 0.2 * np.abs(span).max()


@pytest.mark.parametrize("F_cmd", [[0.0, 0.0, 120.0], [30.0, 0.0, 100.0], [0.0, -25.0, 100.0]])
def test_commanded_stance_force_appears_at_the_contacts(F_cmd):
    """Held pelvis, both feet in stance on the floor, x_target = measured x: the
    measured GRF changes by F_ref between F_ref = 0 and F_ref = F_cmd."""
    F_cmd = np.array(F_cmd)
    grf = []
    for F in (np.zeros(3), F_cmd):
        sim = CassieSim("held")
        dyn, ctl = MujocoDynamics(sim.m, sim.d), TaskSpaceController()
        mujoco.mj_forward(sim.m, sim.d)
        x_tgt = dyn.compute().x.copy()
        acc = []
        for t in range(1600):
            r, est = dyn.compute(), sim.state()
            sim.step(ctl.torque(r, est, x_tgt, np.stack([F, F]), np.ones(2)))
            mujoco.mj_forward(sim.m, sim.d)
            if t >= 1200:
                acc.append(sim.grf())
        grf.append(np.mean(acc, axis=0))
    delta = grf[1] - grf[0]
    print(f"F_ref {F_cmd} N per foot: measured ΔGRF L {np.round(delta[0], 1)}, R {np.round(delta[1], 1)}")
    for k in range(2):
        assert np.linalg.norm(delta[k] - F_cmd) <= 0.10 * np.linalg.norm(F_cmd)


@pytest.mark.parametrize("frame, w, orient", [("heading", 0.0, "neutral"), ("pelvis", 0.0, "neutral"),
                                               ("pelvis", 1.0, "neutral"), ("pelvis", 0.0, "reference")])
def test_backends_and_compiled_loop_give_the_same_torques(robot, rng, frame, w, orient):
    idx = RobotIndex.from_model(robot)
    layout = LegLayout.from_model(robot, frame)
    pin_dyn = PinocchioDynamics(robot)
    g = Gains(xd_ref_swing=[w], orient_target=orient)
    ctl = TaskSpaceController(g)
    for _ in range(10):
        q, v = random_state(robot, rng, rod_spin=False)
        d = mujoco.MjData(robot)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(robot, d)
        est = read_state(robot, d, idx)
        x_tgt = est.foot_pos + rng.normal(scale=0.05, size=(2, 3))
        F = rng.normal(scale=100.0, size=(2, 3))
        phi = rng.uniform(0, 1, 2)
        q_motor = est.motor_pos + rng.normal(scale=0.2, size=10)  # the reference's IK angles
        theta = g.theta_ref(q_motor) + rng.normal(scale=0.1, size=4)
        xd_ref = rng.normal(scale=1.0, size=(2, 3))
        t_mj = ctl.torque(MujocoDynamics(robot, d).compute(frame=frame), est, x_tgt, F, phi, theta, xd_ref)
        t_pin = ctl.torque(pin_dyn.compute(est, frame=frame), est, x_tgt, F, phi, theta, xd_ref)
        ref = np.zeros(N_CHANNELS)
        ref[F_REF], ref[PHI], ref[XD_REF], ref[Q_MOTOR] = F.ravel(), phi, xd_ref.ravel(), q_motor
        residual = np.r_[(x_tgt - 0.0).ravel(), theta - g.theta_ref(q_motor)]
        t_kernel, _, _ = controller_torque(TASK, est.motor_pos, est.motor_vel, ref, residual,
                                           MjArrays.of(d), layout, ControlGains.from_gains(g))
        scale = np.abs(t_mj).max()
        assert np.abs(t_pin - t_mj).max() <= 1e-6 * scale
        assert np.abs(t_kernel - t_mj).max() <= 1e-9 * scale


@pytest.mark.parametrize("frame", ["heading", "pelvis"])
def test_task_frame_feet_and_velocities_against_finite_differences(robot, rng, frame):
    """x = R_Fᵀ (p_foot − p_pelvis) with R_F the heading or pelvis rotation; ẋ its time
    derivative in the pelvis frame, R_Hᵀ d/dt (p_foot − p_pelvis) in the heading frame (the
    heading's own turning not differentiated, as documented)."""
    layout = LegLayout.from_model(robot, frame)
    idx = RobotIndex.from_model(robot)
    d = mujoco.MjData(robot)
    h = 1e-6
    for _ in range(5):
        q, v = random_state(robot, rng, rod_spin=False)
        x, dp = [], []
        for t in (-h, h):
            d.qpos[:] = q
            mujoco.mj_integratePos(robot, d.qpos, v, t)
            d.qvel[:] = v
            mujoco.mj_forward(robot, d)
            x.append(leg_task_dynamics_from_data(d, layout)[3])
            dp.append(d.site_xpos[idx.foot_site] - d.xpos[idx.pelvis_body])
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(robot, d)
        _, _, _, x0, xd = leg_task_dynamics_from_data(d, layout)
        R = d.xmat[idx.pelvis_body].reshape(3, 3) if frame == "pelvis" else heading_rotation(q[3:7])
        assert np.allclose(x0, (d.site_xpos[idx.foot_site] - d.xpos[idx.pelvis_body]) @ R, atol=1e-12)
        fd = (x[1] - x[0]) / (2 * h) if frame == "pelvis" else (dp[1] - dp[0]) / (2 * h) @ R
        assert np.abs(xd - fd).max() <= 1e-5 * max(1.0, np.abs(fd).max()), (xd, fd)


def test_compiled_loop_reproduces_the_python_loop():
    """Same model, actuator (6-tick delay, speed limit) and controller: same trajectory."""
    ref_loop = BatchLoop(1, "task", "floor", threads=1)
    sim = CassieSim("floor")
    dyn, ctl = MujocoDynamics(sim.m, sim.d), TaskSpaceController()
    row = ref_loop.reference.evaluate(0.0, 0.0)
    res = np.array([0.02, 0, 0.03, -0.01, 0.01, 0, 0.05, 0, 0, -0.05])
    ref_loop.run(res[None], n_ticks=200)
    for _ in range(200):
        mujoco.mj_forward(sim.m, sim.d)
        est = sim.state()
        tau = ctl.torque(dyn.compute(), est, row[X_REF].reshape(2, 3) + res[:6].reshape(2, 3),
                         row[F_REF].reshape(2, 3), row[PHI], ctl.gains.theta_ref() + res[6:])
        sim.step(tau)
    np.testing.assert_allclose(ref_loop.datas[0].qpos, sim.d.qpos, atol=1e-8)


def test_the_loop_turns_mujocos_stage_timers_off_and_they_can_come_back():
    """The bindings' profiler clock costs 5–10 % of a step and nothing reads it: the loop
    switches it off for the process; ``profiler_timers(True)`` brings it back."""
    from tsloco.dynamics.libmujoco import profiler_timers

    loop = BatchLoop(1, "joint", threads=1)
    d = loop.datas[0]
    loop.run(n_ticks=20)
    assert d.timer.number.sum() > 0 and d.timer.duration.sum() == 0.0  # stages counted, not timed
    profiler_timers(True)
    try:
        for _ in range(20):
            mujoco.mj_step(loop.m, d)
        assert d.timer.duration.sum() > 0.0
    finally:
        profiler_timers(False)


def test_joint_pd_loop_matches_python_and_tracks_on_hung_robot():
    loop = BatchLoop(1, "joint", "hung", threads=1)
    q_ref = loop.reference.table[0, 0, Q_MOTOR]
    res = np.array([0.05, 0.0, 0.1, -0.1, 0.1] * 2)
    for _ in range(40):
        loop.run(res[None], n_ticks=50)
    sim = CassieSim("hung")
    pd = JointPDController()
    for _ in range(2000):
        sim.step(pd.torque(sim.state(), q_ref + res))
    np.testing.assert_allclose(loop.datas[0].qpos, sim.d.qpos, atol=1e-8)
    err = np.abs(sim.state().motor_pos - (q_ref + res))
    assert err.max() < 0.1  # PD with gravity sag, no integral action


def test_gains_are_validated():
    with pytest.raises(GainError, match="kp_swing must have 3 entries"):
        Gains(kp_swing=[1, 2])
    with pytest.raises(GainError, match="non-negative"):
        Gains(kd_stance=[1, -2, 3])
    with pytest.raises(GainError, match="unknown gains"):
        Gains.from_config({"kp_swingg": [1, 2, 3]})
    with pytest.raises(GainError, match="orient_target must be one of neutral, reference, got 'ik'"):
        Gains.from_config({"orient_target": "ik"})
    assert Gains.from_config({"orient_target": "reference"}).orient_target == "reference"
    with pytest.raises(ValueError, match="needs the reference's q_motor"):
        Gains(orient_target="reference").theta_ref()
    assert Gains.from_config({"kp_swing": [1, 2, 3]}).kp_swing.tolist() == [1, 2, 3]


def test_unknown_action_space_lists_choices():
    with pytest.raises(ValueError, match="task, joint"):
        BatchLoop(1, "torque")


def test_swing_damping_toward_the_reference_velocity_tracks_a_moving_target():
    """Hung robot, both feet in swing following x_ref(t) = x0 + A sin(ωt) forward with
    ẋ_ref = Aω cos(ωt). Swing is ẍ = K_P (x_ref − x) + K_D (w ẋ_ref − ẋ) (Λ makes the leg
    a unit mass), so the error e = x_ref − x has |E/X_ref| = |−ω² + jω K_D (1 − w)| /
    |K_P − ω² + jω K_D| (linear theory, an independent computation): damping toward
    ẋ_ref (``gains.xd_ref_swing`` = 1) removes the K_D term's share of the lag."""
    A, omega, seconds = 0.08, 2 * np.pi * 1.5, 2.0
    g = Gains()
    kp, kd = g.kp_swing[0], g.kd_swing[0]
    for w in (0.0, 1.0):
        sim = CassieSim("hung", ActuatorConfig(delay_ticks=0, speed_limit=False))
        dyn, ctl = MujocoDynamics(sim.m, sim.d), TaskSpaceController(Gains(xd_ref_swing=[w]))
        mujoco.mj_forward(sim.m, sim.d)
        x0 = dyn.compute().x.copy()
        err = []
        for t in range(int(seconds / sim.m.opt.timestep)):
            s = t * sim.m.opt.timestep
            x_ref, xd_ref = x0.copy(), np.zeros((2, 3))
            x_ref[:, 0] += A * np.sin(omega * s)
            xd_ref[:, 0] = A * omega * np.cos(omega * s)
            r = dyn.compute()
            if s > 0.5:
                err.append(x_ref[:, 0] - r.x[:, 0])
            sim.step(ctl.torque(r, sim.state(), x_ref, np.zeros((2, 3)), np.zeros(2), xd_ref=xd_ref))
            mujoco.mj_forward(sim.m, sim.d)
        rms = float(np.sqrt(np.mean(np.square(err))))
        theory = A * abs(-omega ** 2 + 1j * omega * kd * (1 - w)) / abs(kp - omega ** 2 + 1j * omega * kd) / np.sqrt(2)
        print(f"w = {w}: forward tracking error rms {rms * 1e3:.1f} mm, linear theory {theory * 1e3:.1f} mm")
        assert rms == pytest.approx(theory, rel=0.1)


def test_orientation_targets_from_the_reference_follow_its_ik_angles():
    """``gains.orient_target``: hung robot, zero residuals, the library's gait at 1 m/s for
    two cycles. The foot motors' PD τ = K_P (θ_ref − θ) − K_D θ̇ on a light foot is a
    first-order lag of time constant K_D / K_P (0.1 s): with ``reference`` each foot motor
    follows that lag of the library's IK foot angle (q_motor, which sweeps ~0.66 rad per
    stride; an independent integration of dθ/dt = (θ_ref − θ) K_P / K_D); with the
    paper's ``neutral`` it stays at the constant angle whatever the reference does."""
    from tsloco.references import load_library

    table = RefTable.from_library(load_library())
    g = Gains()
    lag = g.kd_orient[1] / g.kp_orient[1]
    motors = [HIP_YAW, FOOT, 5 + HIP_YAW, 5 + FOOT]
    for orient in ("neutral", "reference"):
        loop = BatchLoop(1, "task", "hung", gains=Gains(orient_target=orient), reference=table, threads=1,
                         frame="pelvis")
        loop.restart([0], [1.0], [0.0])
        log = loop.run(np.zeros((1, 10)), n_ticks=2 * int(table.period(1.0) / loop.dt), log=True)
        q = log["qpos"][0][:, loop.idx.motor_qpos][:, motors]
        q_ref = log["ref"][0][:, Q_MOTOR][:, motors]
        late = slice(len(q) // 2, None)  # the second cycle
        if orient == "neutral":
            err = np.abs(q - np.tile(g.orient_neutral, 2))[late].max(0)
            print(f"neutral: max |θ − θ_neutral| {np.round(err, 3)} rad")
            assert err.max() < 0.05
            continue
        lagged = np.empty_like(q_ref)
        lagged[0] = q[0]
        for t in range(1, len(q)):
            lagged[t] = lagged[t - 1] + loop.dt / lag * (q_ref[t - 1] - lagged[t - 1])
        err = np.abs(q - lagged)[late].max(0)
        sweep = np.ptp(q_ref[late], axis=0)
        print(f"reference: IK angle sweep {np.round(sweep, 3)} rad, max |θ − lag(θ_ref)| {np.round(err, 3)} rad, "
              f"max |θ − θ_ref| {np.round(np.abs(q - q_ref)[late].max(0), 3)} rad")
        assert sweep[[1, 3]].min() > 0.3  # the IK foot angle really moves through the stride
        assert err.max() < 0.08


def test_task_residuals_through_ik_move_the_feet_by_the_residual_under_joint_pd():
    """``action=task_ik``: joint PD to q_ref + J⁺ x^δ. With zero residuals it is the joint
    baseline, bit for bit. On a hung robot without gravity (so that the PD settles at its
    target and no spring is loaded) a foot residual x^δ moves that foot, measured from
    MuJoCo's site and pelvis poses (x = Rᵀ (p_foot − p_pelvis)), by x^δ up to the IK's
    second-order error, and leaves the other foot where it was."""
    def feet(loop):
        d = loop.datas[0]
        mujoco.mj_forward(loop.m, d)
        R = d.xmat[loop.idx.pelvis_body].reshape(3, 3)
        return (d.site_xpos[loop.idx.foot_site] - d.xpos[loop.idx.pelvis_body]) @ R

    def settle(action, residual):
        loop = BatchLoop(1, action, "hung", threads=1, frame="pelvis")
        loop.m.opt.gravity[:] = 0.0
        for _ in range(80):  # 2 s
            loop.run(np.asarray(residual, float)[None], n_ticks=50)
        return loop

    zero = np.zeros(10)
    joint, ik0 = settle("joint", zero), settle("task_ik", zero)
    assert np.array_equal(joint.datas[0].qpos, ik0.datas[0].qpos)
    x0 = feet(ik0)
    for dx in ([0.04, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.04], [-0.03, 0.0, -0.03]):
        moved = feet(settle("task_ik", np.r_[dx, zero[3:]])) - x0
        print(f"residual {dx} m: left foot moved {np.round(moved[0], 4)} m, right {np.round(moved[1], 4)} m")
        assert np.abs(moved[0] - dx).max() <= 0.1 * np.abs(dx).max()  # second order in |x^δ|
        assert np.abs(moved[1]).max() <= 1e-4
