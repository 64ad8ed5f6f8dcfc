"""Pushes on the pelvis (``perturb.*`` of ``tsloco.eval``), tested as physics: on a robot in
the air the push's impulse is the whole robot's change of linear momentum, beside gravity's."""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pytest


def _momentum(m, d, qpos, qvel) -> np.ndarray:
    """Σ m_b v_b of the whole robot (world frame) at a state."""
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    return m.body_subtreemass[0] * d.subtree_linvel[0].copy()


def test_a_push_is_the_robots_momentum_change_in_the_air():
    from tsloco.config import compose, make_env
    from tsloco.eval.perturb import STEP_DT, Push
    from tsloco.eval.rollout import rollout
    from tsloco.robot.state import heading_rotation

    env = make_env(compose("train", ["reference=standing", "env.num_envs=2", "env.workers=1"]), seed=3)
    env.reset_all()
    loop = env.loop
    for d in loop.datas:  # 2 m up: no contact for the few steps below, the controller still running
        d.qpos[2] += 2.0
        mujoco.mj_forward(loop.m, d)
    push = Push((50.0, 200.0, 30.0), time=0.02, duration=0.05)
    assert (push.first_step, push.n_steps) == (1, 2)  # whole 25 ms steps from the first starting at 0.02 s
    episodes = rollout(env, lambda obs: np.zeros((len(obs), 10)), 5, progress=False, push=push)
    m, d = loop.m, mujoco.MjData(loop.m)
    mass, g = m.body_subtreemass[0], m.opt.gravity
    a, b = push.first_step, push.first_step + push.n_steps
    for ep in episodes:
        assert ep.steps == 5 and not ep.terminated.any()
        F = ep.push[a]
        # the heading-frame force, turned into the world by the pelvis yaw at the push's start
        np.testing.assert_allclose(F, heading_rotation(ep.qpos[a, 0, 3:7]) @ push.force, atol=1e-9)
        np.testing.assert_array_equal(ep.push[b:], 0.0)
        np.testing.assert_array_equal(ep.push[:a], 0.0)
        T = push.n_steps * STEP_DT
        dP = _momentum(m, d, ep.qpos[b, 0], ep.qvel[b, 0]) - _momentum(m, d, ep.qpos[a, 0], ep.qvel[a, 0])
        np.testing.assert_allclose(dP[:2], F[:2] * T, rtol=0, atol=1e-3 * np.linalg.norm(F) * T)
        np.testing.assert_allclose(dP[2], (F[2] + mass * g[2]) * T, rtol=2e-3)
        # without the push, only gravity changes it
        before = _momentum(m, d, ep.qpos[a, 0], ep.qvel[a, 0]) - _momentum(m, d, ep.qpos[0, 0], ep.qvel[0, 0])
        np.testing.assert_allclose(before[:2], 0.0, atol=1e-2)
    for dd in loop.datas:  # the force does not outlive the rollout
        assert not dd.xfrc_applied.any()


def test_eval_push_options_columns_recording_and_errors(tmp_path):
    from rerun.chunk import RrdReader

    from tsloco.eval import EvalError, run_eval

    df, out = run_eval(policy="zero", speeds=[0.5], seconds=0.5, out_dir=str(tmp_path / "ev"),
                       overrides=["reference=standing", "phase=0.2", "perturb.push_force=[0,100,0]",
                                  "perturb.push_time=0.1", "perturb.push_duration=0.1"])
    pushed = df[df["push_y"] != 0]
    assert list(pushed["step"]) == [4, 5, 6, 7]  # from t = 0.1 s, 4 steps of 25 ms
    np.testing.assert_allclose(np.hypot(pushed["push_x"], pushed["push_y"]), 100.0)
    import yaml

    doc = yaml.safe_load(open(os.path.join(out, "eval.yaml")))
    assert doc["eval"]["perturb"]["push_force"] == [0, 100, 0]
    assert doc["eval"]["push"]["steps"] == 4 and doc["eval"]["push"]["impulse_Ns"] == pytest.approx(10.0)
    arrows = [c.to_record_batch() for c in RrdReader(os.path.join(out, "rollout.rrd")).stream().to_chunks()
              if c.entity_path == "/episodes/00_v0.50/world/forces/push"]
    assert any("Arrows3D:vectors" in b.schema.names for b in arrows)  # the push drawn on the pelvis
    df0, _ = run_eval(policy="zero", speeds=[0.5], seconds=0.2, out_dir=str(tmp_path / "none"), rerun=False,
                      overrides=["reference=standing"])
    assert (df0[["push_x", "push_y", "push_z"]] == 0).all().all()  # no push by default
    for bad, message in (("perturb.push_force=[1,2]", "perturb.push_force must be 3 finite numbers"),
                         ("perturb.push_time=-1", "perturb.push_time must be >= 0"),
                         ("perturb.push_duration=0", "perturb.push_duration must be > 0")):
        with pytest.raises(EvalError, match=message.replace(".", r"\.")):
            run_eval(policy="zero", out_dir=str(tmp_path / "x"), overrides=["reference=standing", bad])


def test_floor_friction_bounds_the_contact_forces(tmp_path):
    """``sim.floor_friction=μ``: a push makes the feet slide, and every foot's measured GRF stays
    in the friction cone |F_t| ≤ μ F_n (reached while sliding); the MJCF's μ = 1 allows more."""
    from tsloco.eval import run_eval

    ratio = {}
    for mu in (0.2, None):
        ov = ["reference=standing", "phase=0.2", "perturb.push_force=[300,0,0]", "perturb.push_time=0.05",
              "perturb.push_duration=0.2", *([f"sim.floor_friction={mu}"] if mu else [])]
        df, _ = run_eval(policy="zero", speeds=[0.0], seconds=0.4, rate="control", rerun=False,
                         out_dir=str(tmp_path / f"mu{mu}"), overrides=ov)
        r = []
        for s in "lr":
            fz = df[f"grf_{s}_z"].to_numpy()
            ft = np.hypot(df[f"grf_{s}_x"], df[f"grf_{s}_y"]).to_numpy()
            r.append(ft[fz > 30] / fz[fz > 30])
        ratio[mu] = np.concatenate(r)
        assert len(ratio[mu]) > 100
    assert ratio[0.2].max() <= 0.2 * (1 + 1e-6) and ratio[0.2].max() > 0.19  # on the cone: sliding
    assert ratio[None].max() > 0.5
    from tsloco.robot.model import SimVariant

    with pytest.raises(ValueError, match="sim.floor_friction must be > 0"):
        SimVariant("floor", floor_friction=0.0)


def _env(overrides, seed=5):
    from tsloco.config import compose, make_env

    return make_env(compose("train", ["reference=standing", "env.num_envs=4", "env.workers=1", *overrides]),
                    seed=seed)


def _run(env, steps):
    qpos = []
    for _ in range(steps):
        env.step_numpy(np.zeros((env.num_envs, 10)))
        qpos.append(np.array([d.qpos.copy() for d in env.loop.datas]))
    return np.array(qpos)


def test_randomize_none_is_the_environment_without_it():
    """``randomize=none`` draws nothing: the same trajectories as an environment built with no
    randomization at all (bit for bit), and no push column in the stats."""
    from tsloco.config import build, compose

    cfg = compose("train", ["reference=standing", "env.num_envs=4", "env.workers=1"])
    parts = build(cfg)
    assert parts.randomize.name == "none" and not parts.randomize.pushes
    a = parts.make_env(seed=5)
    parts.randomize = None
    b = parts.make_env(seed=5)
    assert a.pushes is None and "pushes" not in a.stats
    np.testing.assert_array_equal(_run(a, 12), _run(b, 12))


def test_randomize_push_pushes_each_episode_once_from_its_own_stream():
    """``randomize=push``: the episodes' own draws are those of ``none`` (the trajectories are
    bitwise the same until a push begins), each simulation is pushed once per episode, within
    the window and the magnitude bound, horizontally, for the push's whole steps."""
    window = ["randomize=push", "randomize.push_time=[0.05,0.2]", "randomize.push_force_max=150"]
    plain, pushed = _env([]), _env(window)
    P = pushed.pushes
    assert P is not None and P.n_steps == 4 and P.first == (2, 8)
    start = P.start.copy()
    assert np.all((start >= 2) & (start <= 8))
    mags = np.linalg.norm(P.force_heading, axis=1)
    assert np.all(mags <= 150) and np.all(P.force_heading[:, 2] == 0)
    np.testing.assert_array_equal(plain.loop.speed, pushed.loop.speed)  # the episode draws are unchanged
    a, b = _run(plain, 14), _run(pushed, 14)
    for e in range(4):
        k = start[e]  # qpos after step k-1 is the state before the push
        np.testing.assert_array_equal(a[:k, e], b[:k, e])
        assert np.abs(a[k:, e] - b[k:, e]).max() > 0
    assert pushed.stats["pushes"] == 4
    again = _env(window)
    np.testing.assert_array_equal(again.pushes.start, start)  # seeded
    np.testing.assert_array_equal(again.pushes.force_heading, P.force_heading)
    for d in pushed.loop.datas:  # after the pushes: nothing applied
        assert not d.xfrc_applied.any()


def test_push_interval_pushes_again_every_interval_with_a_new_force():
    """``randomize.push_interval``: after the first push (its start drawn in ``push_time``)
    another begins every interval, each a whole ``push_duration`` long, constant while it
    lasts, with its own magnitude and direction; between pushes the pelvis is free."""
    from tsloco.env.randomize import pelvis_body

    env = _env(["randomize=push", "randomize.push_time=[0.05,0.1]", "randomize.push_force_max=60",
                "randomize.push_interval=0.25"])
    P, body = env.pushes, pelvis_body(env.loop)
    assert P.interval == 10 and P.n_steps == 4
    first = P.start.copy()
    seen, run = [], env.loop.run

    def recording_run(*a, **k):
        seen.append(np.array([d.xfrc_applied[body, :3].copy() for d in env.loop.datas]))
        return run(*a, **k)

    env.loop.run = recording_run
    for _ in range(30):  # first start in steps 2..4: three pushes, the fourth after step 30
        _, _, term, tout, _ = env.step_numpy(np.zeros((env.num_envs, 10)))
        assert not term.any() and not tout.any()
    f = np.array(seen)  # (step, sim, 3)
    assert env.stats["pushes"] == 12
    for e in range(env.num_envs):
        on = np.flatnonzero(np.linalg.norm(f[:, e], axis=1) > 0)
        starts = first[e] + np.array([0, 10, 20])
        np.testing.assert_array_equal(on, (starts[:, None] + np.arange(4)).ravel())
        pushes = [f[s:s + 4, e] for s in starts]
        for p in pushes:
            np.testing.assert_array_equal(p, np.repeat(p[:1], 4, axis=0))
            assert np.linalg.norm(p[0]) <= 60 + 1e-9 and abs(p[0, 2]) < 1e-9
        assert len({tuple(np.round(p[0], 9)) for p in pushes}) == 3  # each push drawn anew
    with pytest.raises(ValueError, match="push_interval"):
        _env(["randomize=push", "randomize.push_interval=0.05"])  # shorter than the push itself
