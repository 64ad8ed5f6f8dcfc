"""The RL environment: observation layout, reward table against an independent
per-tick computation, bad actions, the Gymnasium registration."""

import mujoco
import numpy as np
import pytest

from tsloco.control.task_space import TaskSpaceController
from tsloco.dynamics import MujocoDynamics
from tsloco.env.cassie_env import OBS_DIM, OBS_LAYOUT, CassieVecEnv, EnvConfig
from tsloco.env.rewards import TERMS, RewardConfig
from tsloco.robot.model import robot_model
from tsloco.references.table import BASE_VX, BASE_VZ, BASE_Z, F_REF, PHI, X_REF, RefTable
from tsloco.sim.single import CassieSim


@pytest.fixture(scope="module")
def standing():
    return RefTable.standing(robot_model())


def test_observation_layout_and_values_at_reset(standing):
    env = CassieVecEnv("task", standing, EnvConfig(num_envs=4, workers=1, speed_range=(0.3, 1.7)), seed=1)
    obs = env.observation_array()
    assert obs.shape == (4, OBS_DIM) and sum(n for _, n in OBS_LAYOUT) == 47
    o = {}
    i = 0
    for name, n in OBS_LAYOUT:
        o[name] = obs[:, i:i + n]
        i += n
    assert np.all((o["cmd_vx"] >= 0.3) & (o["cmd_vx"] <= 1.7))
    np.testing.assert_allclose(np.linalg.norm(o["base_quat"], axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(o["phase_sin_cos"][:, 0] ** 2 + o["phase_sin_cos"][:, 1] ** 2, 1.0)
    feet = o["feet_pos"].reshape(4, 2, 3)
    assert np.all(feet[:, :, 2] < -0.8) and np.all(feet[:, 0, 1] > 0) and np.all(feet[:, 1, 1] < 0)  # below, L left
    for e, d in enumerate(env.loop.datas):
        np.testing.assert_allclose(o["motor_pos"][e], d.qpos[env.loop.idx.motor_qpos])
        np.testing.assert_allclose(o["passive_pos"][e], d.qpos[[15, 16, 29, 30]])
        np.testing.assert_allclose(o["base_linvel"][e], d.qvel[0:3])
        assert abs(d.site_xpos[env.loop.idx.foot_site, 2].min()) < 1e-6  # lower sole on the floor
    # the base velocity is the reference's plus a disturbance (not all equal)
    assert np.std(o["base_linvel"][:, 0]) > 0


def _independent_step(env, action, standing):
    """Replay one policy step with the Python controller and compute the reward
    terms from MuJoCo quantities directly (Jacobian-based foot velocity, rotation
    matrices → quaternions), independently of the compiled loop's features."""
    lp = env.loop
    m, d0 = lp.m, lp.datas[0]
    sim = CassieSim("floor")
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d0, state, spec)
    mujoco.mj_setState(sim.m, sim.d, state, spec)
    sim.d.qacc[:] = d0.qacc
    sim.actuator.buffer[:] = lp.buffers[0]
    sim.actuator.head = int(lp.heads[0])
    phase, speed, period = float(lp.phase[0]), float(lp.speed[0]), float(lp.period[0])
    dyn, ctl = MujocoDynamics(sim.m, sim.d), TaskSpaceController()
    jac = np.zeros((3, m.nv))
    f = {k: [] for k in ("st_l", "st_r", "sw_l", "sw_r", "phi_l", "phi_r", "dvx", "dvz", "dz", "ori", "y", "vy",
                         "foot_ori", "acc", "w")}
    for _ in range(50):
        mujoco.mj_fwdPosition(sim.m, sim.d)
        mujoco.mj_fwdVelocity(sim.m, sim.d)
        row = standing.evaluate(speed, phase)
        d = sim.d
        for k, side in enumerate("lr"):
            s = sim.idx.foot_site[k]
            mujoco.mj_jacSite(sim.m, d, jac, None, s)
            z, v = d.site_xpos[s, 2], np.linalg.norm(jac @ d.qvel)
            f[f"st_{side}"].append(z ** 2 + v)
            f[f"sw_{side}"].append((0.15 - z) ** 2)
            f[f"phi_{side}"].append(row[PHI][k])
        quats = []
        for s in sim.idx.foot_site:
            qq = np.zeros(4)
            mujoco.mju_mat2Quat(qq, d.site_xmat[s])
            quats.append(abs(qq[0]))
        f["foot_ori"].append(1 - np.mean(quats))
        f["dvx"].append(abs(d.qvel[0] - row[BASE_VX]))
        f["dvz"].append(abs(d.qvel[2] - row[BASE_VZ]))
        f["dz"].append(abs(d.qpos[2] - row[BASE_Z]))
        f["ori"].append(1 - abs(d.qpos[3]))
        f["y"].append(abs(d.qpos[1]))
        f["vy"].append(abs(d.qvel[1]))
        f["acc"].append(np.linalg.norm(d.qacc[:3]))
        f["w"].append(np.linalg.norm(d.qvel[3:6]))
        tau = ctl.torque(dyn.compute(), sim.state(), row[X_REF].reshape(2, 3) + action[:6].reshape(2, 3),
                         row[F_REF].reshape(2, 3), row[PHI], ctl.gains.theta_ref() + action[6:])
        sim.step(tau)
        phase = (phase + sim.dt / period) % 1.0
    mf = {k: np.mean(v) for k, v in f.items()}
    foot = {side: mf[f"phi_{side}"] * np.exp(-mf[f"st_{side}"]) + (1 - mf[f"phi_{side}"]) * np.exp(-40 * mf[f"sw_{side}"])
            for side in "lr"}
    return {"lfoot": foot["l"], "rfoot": foot["r"], "base_xvel": np.exp(-3 * mf["dvx"]),
            "base_zvel": np.exp(-3 * mf["dvz"]), "base_zpos": np.exp(-3 * mf["dz"]),
            "base_orientation": np.exp(-50 * mf["ori"]), "base_straight": np.exp(-(5 * mf["y"] + 3 * mf["vy"])),
            "foot_orientation": np.exp(-30 * mf["foot_ori"]), "base_linear_accel": np.exp(-mf["acc"]),
            "base_angular_vel": np.exp(-mf["w"])}, sim


def test_reward_terms_match_an_independent_computation(standing):
    env = CassieVecEnv("task", standing, EnvConfig(num_envs=1, workers=1, speed_range=(0.0, 0.0)), seed=4)
    rng = np.random.default_rng(0)
    for k in range(3):
        a = rng.uniform(-0.05, 0.05, 10)
        prev = env.prev_action[0].copy()
        expect, sim = _independent_step(env, a, standing)
        _, reward, _, _, info = env.step_numpy(a[None])
        np.testing.assert_allclose(env.loop.datas[0].qpos, sim.d.qpos, atol=1e-8)
        for term, value in expect.items():
            got = info["terms"][term][0]
            assert 0 < got <= 1
            assert got == pytest.approx(value, rel=1e-6, abs=1e-9), term
        smooth = np.exp(-3 * np.linalg.norm(a - prev))
        assert info["terms"]["action_smooth"][0] == pytest.approx(smooth)
        w = RewardConfig().weights
        assert reward[0] == pytest.approx(sum(w[t] * info["terms"][t][0] for t in TERMS))


def test_nan_action_ends_the_episode_with_a_flag(standing):
    env = CassieVecEnv("joint", standing, EnvConfig(num_envs=3, workers=1), seed=0)
    a = np.zeros((3, 10))
    a[1, 4] = np.nan
    obs, reward, terminated, time_out, info = env.step_numpy(a)
    assert terminated.tolist() == [False, True, False] and info["nan_action"].tolist() == [False, True, False]
    assert env.stats["nan_actions"] == 1 and reward[1] == 0.0 and np.all(np.isfinite(obs))
    assert int(env.episode_length_buf[1]) == 0  # reset for a new episode


def test_timeout_after_the_horizon(standing):
    env = CassieVecEnv("task", standing, EnvConfig(num_envs=1, workers=1, episode_steps=3, speed_range=(0, 0)))
    outs = [env.step_numpy(np.zeros((1, 10))) for _ in range(3)]
    assert [o[3][0] for o in outs] == [False, False, True]  # time_out on the 3rd step
    assert not any(o[2][0] for o in outs)


def test_tilt_termination_ends_the_episode_with_a_flag(standing):
    """env.max_tilt_deg (a named deviation): the pelvis tilt, acos(1 − 2(x² + y²)) of its
    quaternion, past the limit ends the episode; the height rule still applies."""
    env = CassieVecEnv("task", standing, EnvConfig(num_envs=2, workers=1, speed_range=(0, 0), max_tilt_deg=20.0))
    d = env.loop.datas[1]
    d.qpos[3:7] = [np.cos(np.radians(12.5)), np.sin(np.radians(12.5)), 0.0, 0.0]  # 25 deg roll
    d.qvel[:] = 0.0
    tilt = env.tilt_deg()
    assert tilt[1] == pytest.approx(25.0) and tilt[0] < 5.0
    _, _, terminated, _, info = env.step_numpy(np.zeros((2, 10)))
    assert info["tilted"].tolist() == [False, True] and terminated.tolist() == [False, True]
    assert env.stats["tilted"] == 1 and env.stats["terminated"] == 1


def test_gymnasium_registration():
    import gymnasium as gym

    env = gym.make("tsloco.env:tsloco/Cassie-v0", action="task", reference="standing")
    obs, info = env.reset(seed=0, options={"speed": 0.0, "phase": 0.25})
    assert obs.shape == (47,) and info["cmd_vx"] == 0.0
    obs, r, term, trunc, info = env.step(np.zeros(10, np.float32))
    assert 0 < r <= 1 and {f"r_{t}" for t in TERMS} <= set(info)


def test_env_config_is_validated():
    with pytest.raises(ValueError, match="num_envs"):
        EnvConfig(num_envs=0)
    with pytest.raises(ValueError, match="speed_range"):
        EnvConfig(speed_range=(1.0, 0.5))
    with pytest.raises(ValueError, match="action scale"):
        EnvConfig(action_scale=[1.0, 2.0])
    with pytest.raises(ValueError, match="max_tilt_deg"):
        EnvConfig(max_tilt_deg=-1.0)
    with pytest.raises(ValueError, match="unknown task-space frame 'world'; valid: heading, pelvis"):
        EnvConfig(task_frame="world")


def test_compiled_observation_is_the_estimated_state(standing):
    """The compiled observation against tsloco.robot.read_state (the estimator read-out)."""
    from tsloco.robot.state import read_state

    env = CassieVecEnv("task", standing, EnvConfig(num_envs=3, workers=1, speed_range=(0.2, 1.8)), seed=2)
    rng = np.random.default_rng(1)
    env.step_numpy(rng.uniform(-0.2, 0.2, (3, 10)))
    obs = env.observation_array()
    for e, d in enumerate(env.loop.datas):
        est = read_state(env.loop.m, d, env.loop.idx)
        ph = 2 * np.pi * env.loop.phase[e]
        expect = np.concatenate([[env.loop.speed[e]], d.qvel[0:6], d.qpos[3:7], est.motor_pos, est.motor_vel,
                                 est.passive_pos, est.passive_vel, est.foot_pos.ravel(), [np.sin(ph), np.cos(ph)]])
        np.testing.assert_allclose(obs[e], expect, rtol=0, atol=1e-12)


@pytest.mark.parametrize("mode", ["reference", "zero"])
def test_initial_states_start_the_stance_foot_at_rest_only_with_reference_joint_velocities(robot, mode):
    """Physics of the initial state: with the reference's joint velocities the foot on
    the ground is (nearly) at rest and the loops stay closed to first order (Jc v = 0);
    with joints at rest that foot moves with the pelvis at the base speed."""
    from tsloco.config import compose, reference_table
    from tsloco.dynamics.mujoco_backend import loop_equalities, loop_residual
    from tsloco.env.init_state import InitialStates
    from tsloco.robot.state import RobotIndex

    table = reference_table(compose("train"))
    init = InitialStates(robot, table, [0.0] * 6, joint_vel=mode)
    idx, d = RobotIndex.from_model(robot), mujoco.MjData(robot)
    rng, J = np.random.default_rng(0), np.zeros((3, robot.nv))
    checked = 0
    for speed in (0.0, 1.0, 2.0):
        for phase in np.linspace(0.0, 1.0, 8, endpoint=False):
            q, v = init.sample(speed, phase, rng)
            d.qpos[:], d.qvel[:] = q, v
            mujoco.mj_forward(robot, d)
            _, Jc = loop_residual(robot, d, loop_equalities(robot))
            assert np.abs(Jc @ v).max() < 1e-6
            phi = table.evaluate(speed, phase)[PHI]  # the feet in full stance, on the ground
            stance = [s for k, s in enumerate(idx.foot_site) if phi[k] == 1.0 and d.site_xpos[s, 2] < 1e-3]
            checked += len(stance)
            for s in stance:
                mujoco.mj_jacSite(robot, d, J, None, s)
                foot = np.linalg.norm(J @ v)
                if mode == "reference":
                    assert foot < 0.15, (speed, phase, foot)
                else:
                    assert abs(foot - np.linalg.norm(v[:3])) < 0.2 * max(speed, 0.1) + 0.02, (speed, phase, foot)
    assert checked >= 20


def test_compiled_loop_closure_matches_the_python_closure(robot):
    """The initial states' compiled closure (Gauss–Newton per leg, mj_integratePos)
    reaches the configuration the generic Python ``close_loops`` reaches, and its
    dependent velocities are ``velocity_map``'s (Jc v = 0); far from feasible it raises."""
    from tsloco.dynamics.closure import LoopClosureError
    from tsloco.dynamics.core import Partition, velocity_map
    from tsloco.dynamics.mujoco_backend import close_loops_mujoco, loop_equalities, loop_residual
    from tsloco.dynamics.mujoco_closure import LoopCloser
    from tsloco.robot.state import RobotIndex

    part, idx, eqs = Partition.from_model(robot), RobotIndex.from_model(robot), loop_equalities(robot)
    known = np.setdiff1d(np.arange(robot.nv), part.dep)
    closer, d, rng = LoopCloser(robot), mujoco.MjData(robot), np.random.default_rng(3)
    for _ in range(8):
        q = robot.key_qpos[0].copy()
        q[idx.motor_qpos] += rng.uniform(-0.25, 0.25, 10)  # motor angles away from home
        expect = close_loops_mujoco(robot, q, part.dep, tol=1e-12)
        got = closer.close(q)
        np.testing.assert_allclose(got, expect, rtol=0, atol=1e-9)
        d.qpos[:] = got
        mujoco.mj_kinematics(robot, d)
        mujoco.mj_comPos(robot, d)
        c, Jc = loop_residual(robot, d, eqs)
        assert np.abs(c).max() < 1e-10
        v = rng.normal(size=robot.nv)
        expect_v = v.copy()
        expect_v[part.dep] = (velocity_map(Jc, known, part.dep, robot.nv) @ v[known])[part.dep]
        np.testing.assert_allclose(closer.dependent_velocity(v), expect_v, rtol=0, atol=1e-9)
    with pytest.raises(LoopClosureError, match="loop residual"):
        LoopCloser(robot, tol=1e-30).close(q)


def test_parallel_resets_write_the_sampled_initial_states():
    """The environment's resets (all simulations at once, in parallel, then mj_forward)
    put each simulation exactly in the state InitialStates.sample gives for its draws."""
    from tsloco.config import compose, make_env

    env = make_env(compose("train", ["action=joint", "env.num_envs=5", "env.workers=2"]), seed=4)
    speeds, phases = [0.0, 0.4, 1.1, 1.7, 2.0], [0.05, 0.3, 0.55, 0.8, 0.99]
    rng_state = env.rng.bit_generator.state
    env.reset_all(speeds, phases)
    replay = np.random.default_rng()
    replay.bit_generator.state = rng_state
    d = mujoco.MjData(env.loop.m)
    for e in range(5):
        q, v = env.init.sample(speeds[e], phases[e], replay)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(env.loop.m, d)
        got = env.loop.datas[e]
        assert np.array_equal(got.qpos, q) and np.array_equal(got.qvel, v)
        assert np.array_equal(got.qacc, d.qacc) and np.array_equal(got.site_xpos, d.site_xpos)
        assert env.loop.speed[e] == speeds[e] and env.loop.phase[e] == phases[e]
        assert env.loop.period[e] == env.reference.period(speeds[e])
    assert int(env.episode_length_buf.sum()) == 0


def test_runs_saved_before_init_joint_vel_keep_joints_at_rest():
    from omegaconf import OmegaConf

    from tsloco.config import compose, env_config

    cfg = compose("train")
    assert env_config(cfg).init_joint_vel == "reference"
    old = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    del old.env["init_joint_vel"]
    assert env_config(old).init_joint_vel == "zero"
    with pytest.raises(ValueError, match="unknown env.init_joint_vel 'random'; valid: reference, zero"):
        EnvConfig(init_joint_vel="random")
