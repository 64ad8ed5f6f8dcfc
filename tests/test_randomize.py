"""Randomization in training (``randomize``): ``none`` is the paper's simulator bit for bit;
``dynamics`` gives every simulation its own masses, friction, damping and actuator delay,
drawn per episode from a seeded stream, and the controller keeps the nominal model."""

from __future__ import annotations

import os

import numpy as np
import pytest
from cli import train


@pytest.mark.parametrize("action", ["task", "joint", "task_ik"])
def test_randomize_none_replays_the_golden_trajectories(action):
    """The trajectories written before per-simulation models existed (``tests/golden.py``):
    bit for bit on the CPU that wrote them, to 1e-9 on another."""
    import golden

    want = np.load(golden.PATH)
    got = golden.trajectory(action, ["randomize=none"])
    same_cpu = str(want["cpu"]) == golden.host_cpu()
    for k, v in got.items():
        ref = want[f"{action}/{k}"]
        if same_cpu or k == "done":
            np.testing.assert_array_equal(v, ref, err_msg=f"{action} {k}")
        else:
            np.testing.assert_allclose(v, ref, rtol=1e-9, atol=1e-9, err_msg=f"{action} {k}")


def _env(overrides, n=4, seed=5):
    from tsloco.config import compose, make_env

    return make_env(compose("train", [f"env.num_envs={n}", "env.workers=1", *overrides]), seed=seed)


def test_dynamics_are_drawn_per_episode_and_simulation_from_their_own_stream():
    """``randomize=dynamics``: each simulation its own model, the draws inside their ranges and
    seeded; the episodes' own draws (speed, phase) are those of ``none``; a new episode draws anew."""
    from tsloco.env.randomize import DYNAMICS_COLUMNS, dynamics_of

    plain, env = _env(["reference=standing"]), _env(["reference=standing", "randomize=dynamics"])
    cfg, D, loop = env.dynamics.cfg, env.dynamics, env.loop
    assert plain.dynamics is None and D is not None and cfg.masses
    np.testing.assert_array_equal(plain.loop.speed, loop.speed)
    np.testing.assert_array_equal(plain.loop.phase, loop.phase)
    assert len({m._address for m in loop.models}) == 4 and loop.m not in loop.models
    m0 = loop.m
    for e, m in enumerate(loop.models):
        s = m.body_mass[1:] / m0.body_mass[1:]
        assert np.all((s >= cfg.mass_scale[0]) & (s <= cfg.mass_scale[1])) and s.std() > 0
        np.testing.assert_allclose(m.body_inertia[1:] / m0.body_inertia[1:], s[:, None] * np.ones(3))
        np.testing.assert_allclose(m.body_subtreemass[0], m.body_mass.sum())  # mj_setConst ran
        damped = m0.dof_damping > 0
        k = m.dof_damping[damped] / m0.dof_damping[damped]
        assert np.all((k >= cfg.damping_scale[0]) & (k <= cfg.damping_scale[1]))
        assert cfg.floor_friction[0] <= m.geom_friction[D.floor, 0] <= cfg.floor_friction[1]
        assert m.geom_priority[D.floor] >= 1
        assert cfg.delay_ticks[0] <= loop.lengths[e] - 1 <= cfg.delay_ticks[1]
    vals = dynamics_of(env)
    assert set(vals[0]) == set(DYNAMICS_COLUMNS) and len({v["mass_kg"] for v in vals}) == 4
    assert {v["mass_kg"] for v in dynamics_of(plain)} == {float(m0.body_mass.sum())}
    again = _env(["reference=standing", "randomize=dynamics"])
    np.testing.assert_array_equal(again.dynamics.mass_scale, D.mass_scale)  # seeded
    np.testing.assert_array_equal(again.loop.lengths, loop.lengths)
    summary = D.summary()
    assert summary["dyn_mass_kg_min"] <= summary["dyn_mass_kg_mean"] <= summary["dyn_mass_kg_max"]
    assert D.summary() == {}  # nothing drawn since
    before = D.mass_scale[1].copy()
    env._reset_envs([1])
    assert not np.array_equal(D.mass_scale[1], before)
    summary = D.summary()
    assert len(summary) == 3 * len(DYNAMICS_COLUMNS)
    assert summary["dyn_delay_ticks_mean"] == loop.lengths[1] - 1  # this episode's delay, not the last one's
    assert summary["dyn_mass_kg_mean"] == pytest.approx(loop.models[1].body_mass.sum())
    assert m0.body_mass.sum() == pytest.approx(plain.loop.m.body_mass.sum())  # the nominal model untouched


def _same_state(src, dst) -> None:
    import mujoco

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(src.m, spec))
    for e in range(src.n):
        mujoco.mj_getState(src.m, src.datas[e], state, spec)
        mujoco.mj_setState(dst.m, dst.datas[e], state, spec)
        mujoco.mj_forward(dst.models[e], dst.datas[e])
    dst.speed[:], dst.phase[:], dst.period[:] = src.speed, src.phase, src.period


@pytest.mark.parametrize("action", ["task", "joint"])
def test_the_controller_keeps_the_nominal_model_when_the_masses_change(action):
    """Same state, heavier simulation (a swing leg in the reference): the controller's torques
    are those of the nominal robot (it reads the nominal model fed the estimated state), unless
    it is handed the simulation's own mass matrix, which changes them in task space (joint
    space uses no model); the simulation itself moves otherwise."""
    import mujoco

    from tsloco.config import compose, reference_table
    from tsloco.sim.batch import BatchLoop

    ref = reference_table(compose("train", []))
    loops = {k: BatchLoop(2, action, threads=1, reference=ref) for k in ("source", "nominal", "heavy", "leaky")}
    loops["heavy"].own_models(controller_nominal=True)
    loops["leaky"].own_models(controller_nominal=False)
    for k in ("heavy", "leaky"):
        for m in loops[k].models:
            m.body_mass[1:] *= 1.3
            m.body_inertia[1:] *= 1.3
            mujoco.mj_setConst(m, mujoco.MjData(m))
    source = loops.pop("source")
    source.restart([0, 1], [1.0, 1.0], [0.1, 0.6])  # one leg in swing at each phase
    residual = np.random.default_rng(2).uniform(-0.3, 0.3, (2, 10))
    out = {}
    for k, lp in loops.items():
        lp.set_delays([0, 1], [0, 0])  # applied = commanded
        lp.restart([0, 1], [1.0, 1.0], [0.1, 0.6])
        _same_state(source, lp)
        out[k] = lp.run(residual, 20, log=True)
    tau = {k: v["tau"][:, 0] for k, v in out.items()}
    np.testing.assert_allclose(tau["heavy"], tau["nominal"], rtol=1e-9, atol=1e-9)
    if action == "task":  # the true mass matrix would show in the task-space controller's torques
        assert np.abs(tau["leaky"] - tau["nominal"]).max() > 1.0  # N·m
    assert np.abs(out["heavy"]["qvel"][:, -1] - out["nominal"]["qvel"][:, -1]).max() > 1e-3


def test_a_drawn_delay_is_the_actuator_models_delay():
    """A simulation's own delay (``set_delays``) runs exactly as the actuator model built with
    that delay (``sim.actuator.delay_ticks``), whatever the buffers' capacity."""
    from tsloco.sim.actuator import ActuatorConfig
    from tsloco.sim.batch import BatchLoop

    residual = np.random.default_rng(4).uniform(-0.3, 0.3, (2, 10))
    runs = {}
    for name, delay, own in (("3", 3, None), ("own3", 6, 3), ("12", 12, None), ("own12", 6, 12)):
        lp = BatchLoop(2, "task", threads=1, actuator=ActuatorConfig(delay_ticks=delay))
        if own is not None:
            lp.set_delays([0, 1], [12, 12])  # capacity first, then the delay
            lp.set_delays([0, 1], [own, own])
        lp.restart([0, 1], [0.0, 0.0], [0.2, 0.7])
        runs[name] = lp.run(residual, 40, log=True)["qpos"]
    np.testing.assert_array_equal(runs["own3"], runs["3"])
    np.testing.assert_array_equal(runs["own12"], runs["12"])
    assert np.abs(runs["3"] - runs["12"]).max() > 0
    with pytest.raises(ValueError, match="delays must be >= 0"):
        BatchLoop(1, "task", threads=1).set_delays([0], [-1])


def test_a_drawn_floor_friction_is_the_contacts_friction():
    """Every contact with the floor takes the simulation's drawn friction (the floor has priority)."""
    env = _env(["reference=standing", "randomize=dynamics"], n=3)
    for _ in range(4):
        env.step_numpy(np.zeros((3, 10)))
    D = env.dynamics
    for e, d in enumerate(env.loop.datas):
        floor = [c for c in d.contact[:d.ncon] if D.floor in (c.geom1, c.geom2)] if d.ncon else []
        assert floor, "the feet touch the floor"
        for c in floor:
            assert c.friction[0] == pytest.approx(D.friction[e], rel=1e-12)


def test_randomize_ranges_are_checked():
    from tsloco.env.randomize import RandomizeConfig

    for bad, msg in (({"mass_scale": (1.2, 0.8)}, "mass_scale must be"), ({"delay_ticks": (0, 2.5)}, "whole ticks"),
                     ({"floor_friction": (0.0, 1.0)}, "floor_friction must be"), ({"name": "wind"}, "valid: none")):
        with pytest.raises(ValueError, match=msg):
            RandomizeConfig(**bad)


def test_training_and_evaluation_record_the_draws(tmp_path):
    """``randomize=dynamics_push`` in training: pushes and the ``dyn_*`` summaries in metrics.csv;
    an evaluation runs nominal unless it asks for ``randomize=dynamics`` (seeded draws, one
    per episode in eval.yaml); random pushes are refused there."""
    import csv

    import yaml

    run = tmp_path / "run"
    train(["env.num_envs=2", "env.workers=1", "ppo.samples_per_iteration=40", "ppo.minibatch_size=20",
           "train.iterations=1", "reference=standing", "randomize=dynamics_push", "randomize.push_time=[0,0.1]",
           f"hydra.run.dir={run}"], tmp_path)
    row = list(csv.DictReader(open(run / "metrics.csv")))[0]
    assert int(row["pushes"]) >= 2  # every env's first episode is pushed within its first 5 steps
    assert 0.85 * 33 < float(row["dyn_mass_kg_mean"]) < 1.15 * 34 and 0 <= float(row["dyn_delay_ticks_max"]) <= 12
    assert yaml.safe_load(open(run / ".hydra" / "config.yaml"))["randomize"]["name"] == "dynamics_push"
    from tsloco.eval import EvalError, run_eval

    df, out = run_eval(checkpoint=run, speeds=[0.5], seconds=0.5, rerun=False, out_dir=str(tmp_path / "ev"))
    assert (df[["push_x", "push_y", "push_z"]] == 0).all().all()  # an evaluation pushes only with perturb.*
    doc = yaml.safe_load(open(os.path.join(out, "eval.yaml")))
    assert doc["config"]["randomize"]["name"] == "none"
    nominal = doc["episodes"][0]["dynamics"]
    assert nominal["damping_scale"] == 1.0 and nominal["delay_ticks"] == 6 and nominal["floor_friction"] == 1.0
    args = dict(checkpoint=run, speeds=[0.5, 1.0], seconds=0.25, rerun=False)
    _, out = run_eval(**args, out_dir=str(tmp_path / "ev2"), overrides=["randomize=dynamics"])
    drawn = [ep["dynamics"] for ep in yaml.safe_load(open(os.path.join(out, "eval.yaml")))["episodes"]]
    assert len({d["mass_kg"] for d in drawn}) == 2 and all(d["mass_kg"] != nominal["mass_kg"] for d in drawn)
    _, out = run_eval(**args, out_dir=str(tmp_path / "ev3"), overrides=["randomize=dynamics"])
    assert [ep["dynamics"] for ep in yaml.safe_load(open(os.path.join(out, "eval.yaml")))["episodes"]] == drawn
    with pytest.raises(EvalError, match="perturb.push_force"):
        run_eval(**args, out_dir=str(tmp_path / "ev4"), overrides=["randomize=push"])
