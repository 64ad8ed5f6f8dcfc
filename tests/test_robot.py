"""State-estimator read-out and measured GRFs against MuJoCo's own quantities."""

import mujoco
import numpy as np

from states import random_state
from tsloco.robot.state import RobotIndex, heading_rotation, read_state
from tsloco.sim.single import CassieSim


def test_read_state_matches_mujoco(robot, rng):
    idx = RobotIndex.from_model(robot)
    d = mujoco.MjData(robot)
    for _ in range(5):
        d.qpos[:], d.qvel[:] = random_state(robot, rng)
        mujoco.mj_forward(robot, d)
        s = read_state(robot, d, idx)
        yaw = np.arctan2(s.heading[1, 0], s.heading[0, 0])
        R_h = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
        for k, side in enumerate(("left", "right")):
            site = d.site_xpos[robot.site(f"{side}-foot-sole").id]
            np.testing.assert_allclose(R_h @ s.foot_pos[k] + d.xpos[1], site, atol=1e-12)
            R = np.zeros(9)
            mujoco.mju_quat2Mat(R, s.foot_quat[k])
            np.testing.assert_allclose(R_h @ R.reshape(3, 3), d.site_xmat[robot.site(f"{side}-foot-sole").id].reshape(3, 3), atol=1e-12)
        np.testing.assert_allclose(s.motor_pos, d.qpos[idx.motor_qpos])
        np.testing.assert_allclose(s.passive_vel, d.qvel[[13, 14, 26, 27]])
        # the heading frame keeps only yaw: its z axis is world z, its x axis the pelvis x projected
        x_pelvis = d.xmat[1].reshape(3, 3)[:, 0]
        proj = np.array([x_pelvis[0], x_pelvis[1], 0.0]) / np.hypot(x_pelvis[0], x_pelvis[1])
        np.testing.assert_allclose(heading_rotation(d.qpos[3:7])[:, 0], proj, atol=1e-12)


def _hold_pose(sim, seconds, extra=np.zeros(10)):
    q0 = sim.m.key_qpos[0][sim.idx.motor_qpos]
    for _ in range(int(seconds / sim.dt)):
        s = sim.state()
        sim.step(300 * (q0 - s.motor_pos) - 10 * s.motor_vel + extra)
    mujoco.mj_forward(sim.m, sim.d)


def test_held_grf_plus_weld_equals_weight():
    """Feet on the floor, pelvis welded: GRF_L + GRF_R + weld force = m g (statics)."""
    sim = CassieSim("held")
    for knee_push in (0.0, 40.0):
        sim.reset()
        _hold_pose(sim, 1.5, np.array([0, 0, 0, knee_push, 0] * 2))
        grf, weld = sim.grf(), sim.weld_force()
        total = grf[:, 2].sum() + weld[2]
        print(f"knee push {knee_push}: GRF L+R = {grf[:, 2].sum():.2f} N, weld = {weld[2]:.2f} N, "
              f"sum = {total:.2f} N, m g = {sim.robot_weight:.2f} N")
        assert abs(total - sim.robot_weight) < 0.005 * sim.robot_weight
        assert np.all(grf[:, 2] > 5.0)  # both feet carry load
        assert abs(grf[0, 2] - grf[1, 2]) < 0.05 * grf[:, 2].sum()  # symmetric
    assert grf[:, 2].sum() > 0.5 * sim.robot_weight  # pushing down moves weight onto the feet


def test_hung_and_held_pelvis_fixed_under_arbitrary_torques(rng):
    for variant in ("hung", "held"):
        sim = CassieSim(variant)
        p0, q0 = sim.d.qpos[:3].copy(), sim.d.qpos[3:7].copy()
        worst_p, worst_r = 0.0, 0.0
        for t in range(2000):  # 1 s of random full-range torques, changing every 50 ms
            if t % 100 == 0:
                tau = rng.uniform(-1, 1, 10) * sim.idx.torque_limit
            sim.step(tau)
            worst_p = max(worst_p, np.linalg.norm(sim.d.qpos[:3] - p0))
            worst_r = max(worst_r, 2 * np.arccos(min(1.0, abs(np.dot(sim.d.qpos[3:7], q0)))))
        print(f"{variant}: max pelvis displacement {worst_p * 1e3:.3f} mm, rotation {np.degrees(worst_r):.3f} deg")
        assert worst_p < 2e-3 and worst_r < np.radians(0.5)


def _com_velocity(sim):
    mujoco.mj_subtreeVel(sim.m, sim.d)
    return sim.d.subtree_linvel[sim.idx.pelvis_body].copy()


def test_floor_grf_is_the_momentum_change():
    """On the floor: ∑ (GRF_L + GRF_R + m g) dt = m Δv_com over a landing-and-standing run.

    An independent check of the contact read-out (sign, frame, which geoms): the only
    external forces on the robot are gravity and the feet's contacts.
    """
    sim = CassieSim("floor")
    sim.reset()
    sim.d.qpos[2] += 0.02  # drop from 2 cm
    mujoco.mj_forward(sim.m, sim.d)
    q0 = sim.m.key_qpos[0][sim.idx.motor_qpos]
    mujoco.mj_forward(sim.m, sim.d)
    v0 = _com_velocity(sim)
    impulse = np.zeros(3)
    mass = sim.robot_weight / 9.81
    for _ in range(1000):
        s = sim.state()
        sim.step(300 * (q0 - s.motor_pos) - 10 * s.motor_vel)
        feet = {b for b in sim.idx.foot_body}
        others = [c for c in sim.d.contact[:sim.d.ncon]
                  if sim.m.geom_bodyid[c.geom1] not in feet and sim.m.geom_bodyid[c.geom2] not in feet]
        assert not others, "only the feet should touch the floor"
        impulse += (sim.grf().sum(axis=0) + mass * sim.m.opt.gravity) * sim.dt
    mujoco.mj_forward(sim.m, sim.d)
    dv = _com_velocity(sim) - v0
    print(f"impulse {impulse} N s, m dv {mass * dv} N s, mean GRF_z {impulse[2] / 0.5 + sim.robot_weight:.1f} N")
    np.testing.assert_allclose(impulse, mass * dv, atol=0.02 * sim.robot_weight * 0.5)
    assert impulse[2] / 0.5 + sim.robot_weight > 0.5 * sim.robot_weight  # the feet carry the robot
