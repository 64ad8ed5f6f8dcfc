"""The spring-mass reference libraries (paper: "References").

They load each packaged library (``default``: tsloco/data/references.npz, the
effort-minimal gaits; ``bouncing``: the authors' CoM bounce and mid-stance unloading) and
check it as physics; one test optimizes a single speed on a coarse grid to prove the
optimizer works.
"""

import json
import os
import pathlib
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from tsloco.references import interpolate, interpolate_many, load_library, stance_weight
from tsloco.references.build import gait_from_library
from tsloco.references.ik import mujoco_feet
from tsloco.references.metrics import KEYS, summarize
from tsloco.references.spring_mass import (GaitOptimizer, SpringMassParams, gait_timing,
                                           simulate_cycle)

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module", params=["default", "bouncing"])
def lib_name(request):
    return request.param


@pytest.fixture(scope="module")
def lib(lib_name):
    return load_library(library=lib_name)


@pytest.fixture(scope="module")
def bw(lib):
    return lib.robot_mass * lib.gravity


def test_packaged_library_api(lib, robot):
    assert lib.speeds.shape == (21,) and np.allclose(lib.speeds, np.arange(21) / 10)
    assert isinstance(lib.hash, str) and len(lib.hash) == 16
    assert lib.table.shape == (21, len(lib.phase_grid), len(lib.channels))
    assert lib.robot_mass == pytest.approx(float(robot.body_subtreemass[1]))
    assert all(lib.meta["spring_mass"][k] is not None for k in ("stiffness", "rest_length"))
    assert np.all(lib.gaits["success"])
    # authors' timing: 0.80 s at 0, 0.795 at 1.0, 0.764 at 2.0 m/s; clipped outside [0, 2]
    assert lib.period(0.0) == pytest.approx(0.80, abs=1e-3)
    assert lib.period(1.0) == pytest.approx(0.795, abs=1e-3)
    assert lib.period(2.0) == pytest.approx(0.764, abs=1e-3)
    assert lib.period(-1.0) == lib.period(0.0) and lib.period(3.0) == lib.period(2.0)
    # vectorized evaluation with leading dims
    ref = lib.evaluate(1.0, 0.3)
    assert ref.x_ref.shape == (2, 3) and ref.phi.shape == (2,) and ref.q_motor.shape == (10,)
    assert np.ndim(ref.base_z) == 0
    v, ph = np.full((4, 5), 0.7), np.linspace(0, 1, 20).reshape(4, 5)
    ref = lib.evaluate(v, ph)
    assert ref.x_ref.shape == (4, 5, 2, 3) and ref.F_ref.shape == (4, 5, 2, 3)
    assert ref.phi.shape == (4, 5, 2) and ref.q_motor.shape == (4, 5, 10)
    assert ref.base_z.shape == ref.base_vx.shape == ref.base_vz.shape == (4, 5)
    assert lib.advance(0.95, 1.0, 0.1) == pytest.approx((0.95 + 0.1 / lib.period(1.0)) % 1.0)


@pytest.mark.parametrize("i", [0, 10, 20])
def test_gait_is_periodic(lib, i):
    """Integrating the optimized gait (adaptive ODE solver, not the optimizer's RK4) over
    one cycle returns to the start state."""
    g = gait_from_library(lib, i)
    start, end = simulate_cycle(g)
    assert np.abs(end[:3] - start[:3]).max() < 1e-4  # m
    assert np.abs(end[3:] - start[3:]).max() < 1e-3  # m/s
    # the sampled references close on themselves too (no jump at the wrap)
    row0, row_last = lib.table[i, 0], lib.table[i, -1]
    step = np.abs(np.diff(lib.table[i], axis=0)).max(axis=0)
    assert np.all(np.abs(row0 - row_last) <= 1.5 * step + 1e-9)


def test_mean_vertical_force_is_body_weight(lib, bw):
    n = 4000
    ph = np.arange(n) / n
    for v in np.linspace(0, 2, 41):  # library speeds and midpoints
        F = lib.evaluate(np.full(n, v), ph).F_ref
        assert F[..., 2].sum(-1).mean() / bw == pytest.approx(1.0, abs=0.02), v


def test_forces_push_and_respect_friction(lib, bw):
    S = lib.slices
    F = lib.table[..., S["F_ref_bw"]].reshape(21, -1, 2, 3) / bw
    assert F[..., 2].min() >= -1e-9  # never pulls
    mu = lib.meta["spring_mass"]["friction"]
    assert np.all(np.linalg.norm(F[..., :2], axis=-1) <= mu * F[..., 2] + 1e-9)
    peak = np.linalg.norm(F, axis=-1).max()
    assert 1.0 < peak < 2.0  # per-foot peaks in body weights (authors: 1.45–1.55)


def test_phi_and_force_agree(lib, bw):
    n = 2000
    ph = np.arange(n) / n
    for v in np.linspace(0, 2, 81):
        ref = lib.evaluate(np.full(n, v), ph)
        Fz, phi = ref.F_ref[..., 2] / bw, ref.phi
        assert phi.min() >= 0 and phi.max() <= 1
        assert np.all(phi[Fz > 0.01] > 0), v  # force active → stance weight on
        assert np.all(np.abs(ref.F_ref[phi == 0]) < 1e-6 * bw), v  # swing → no force
        if np.isclose(v * 10, round(v * 10)):  # at library speeds: force from touchdown on,
            # where φ = ½ (up to one phase-grid cell of linear interpolation)
            assert np.all(phi[Fz > 1e-4] >= 0.5 - 1 / len(lib.phase_grid) / lib.phi_ramp), v
    # φ's ramps: width phi_ramp, centred on touchdown / lift-off
    td, lo = 0.38, 0.0
    x = np.array([td - 0.0375, td, td + 0.0375, 0.6, 1 - 0.0375, 0.0375, 0.2])
    assert np.allclose(stance_weight(x, td, lo, 0.075), [0, 0.5, 1, 1, 1, 0, 0], atol=1e-9)


def test_interpolation_is_continuous(lib, rng):
    T, sp, pg = lib.table, lib.speeds, lib.phase_grid
    # reproduces the grid
    i, j = rng.integers(0, 21, 50), rng.integers(0, len(pg), 50)
    assert np.allclose(interpolate_many(T, sp, sp[i], pg[j]), T[i, j])
    # Lipschitz bound from the table's own neighbour differences
    dv = np.abs(np.diff(T, axis=0)).max(axis=(0, 1)) / (sp[1] - sp[0])
    dp = np.abs(np.diff(np.concatenate([T, T[:, :1]], axis=1), axis=1)).max(axis=(0, 1)) * len(pg)
    eps = 1e-7
    v, p = rng.uniform(0, 2, 500), rng.uniform(0, 1, 500)
    # include grid speeds, wrap-around and the phase-grid nodes
    v[:21], p[:21] = sp, 1.0 - eps / 2
    v[21:42], p[21:42] = sp, pg[:21] - eps / 2
    c0 = interpolate_many(T, sp, v, p)
    for dvv, dpp in ((eps, 0), (-eps, 0), (0, eps), (0, -eps)):
        c1 = interpolate_many(T, sp, np.clip(v + dvv, 0, 2), p + dpp)
        assert np.all(np.abs(c1 - c0) <= dv * abs(dvv) + dp * abs(dpp) + 1e-9)
    # the compiled rule (the kernel calls it per tick) against np.interp: periodic in phase
    # on each grid speed, then linear across the two neighbouring speeds
    for a, b in zip(np.r_[v[:40], -0.3, 2.4], np.r_[p[:40], 0.2, 1.7]):
        rows = np.array([[np.interp(b % 1.0, pg, T[i, :, c], period=1.0) for c in range(T.shape[2])]
                         for i in range(len(sp))])
        expect = np.array([np.interp(a, sp, rows[:, c]) for c in range(T.shape[2])])
        assert np.allclose(interpolate(T, sp, a, b), expect, rtol=1e-12, atol=1e-9)


def test_ik_reproduces_feet_through_mujoco(lib, robot, rng):
    """Joint references put the sole sites on x_ref within 2 mm by MuJoCo FK."""
    d = mujoco.MjData(robot)
    S = lib.slices
    i, j = rng.integers(0, 21, 60), rng.integers(0, len(lib.phase_grid), 60)
    for a, b in zip(i, j):
        x = lib.table[a, b, S["x_ref"]].reshape(2, 3)
        assert np.abs(mujoco_feet(robot, lib.table[a, b, S["q_motor"]], d) - x).max() < 2e-3
    ref = lib.evaluate(rng.uniform(0, 2, 60), rng.uniform(0, 1, 60))  # between grid points
    for q, x in zip(ref.q_motor, ref.x_ref):
        assert np.linalg.norm(mujoco_feet(robot, q, d) - x, axis=1).max() < 2e-3
    # within the motors' joint ranges
    from tsloco.robot.state import RobotIndex

    idx = RobotIndex.from_model(robot)
    lo, hi = robot.jnt_range[robot.dof_jntid[idx.motor_dof]].T
    q = lib.table[..., S["q_motor"]]
    assert np.all(q >= lo) and np.all(q <= hi)


def test_references_are_consistent(lib):
    """Stance feet stand still in the world, base velocity averages to the speed,
    swing feet reach the apex height, lateral placement ±0.10 m."""
    n = 400
    ph = np.arange(n) / n
    for v in (0.0, 1.0, 2.0):
        r = lib.evaluate(np.full(n, v), ph)
        assert r.base_vx.mean() == pytest.approx(v, abs=2e-3)
        stance = r.phi == 1
        world_vel = r.xd_ref + np.stack([r.base_vx, r.base_vy, r.base_vz], -1)[:, None, :]
        assert np.abs(world_vel[stance]).max() < 1e-6
        foot_z = r.x_ref[..., 2] + r.base_z[:, None]
        assert foot_z[stance].max() < 1e-6 and foot_z.max() == pytest.approx(0.15, abs=2e-3)
        foot_y = r.x_ref[..., 1] + r.base_y[:, None]
        assert np.allclose(foot_y[:, 0], 0.10) and np.allclose(foot_y[:, 1], -0.10)
        # xd_ref is the time derivative of x_ref (central differences over the cycle)
        dt = lib.period(v) / n
        fd = (np.roll(r.x_ref, -1, 0) - np.roll(r.x_ref, 1, 0)) / (2 * dt)
        assert np.abs(fd - r.xd_ref).max() < 0.05 * max(1.0, np.abs(r.xd_ref).max())


def test_optimizer_coarse_grid():
    """One speed on a coarse grid from a cold start: converges, periodic, weight balanced."""
    p = SpringMassParams(n_single=16, n_double=6)
    g = GaitOptimizer(p).solve(1.0)
    assert g.success
    start, end = simulate_cycle(g)
    assert np.abs(end - start).max() < 5e-3  # RK4 at 19 ms steps vs an adaptive solver
    T, _ = gait_timing(1.0, p)
    ph = np.arange(400) / 400
    Fz = np.array([g.sample(x)["force"][:, 2].sum() for x in ph])
    assert Fz.mean() / (p.mass * p.gravity) == pytest.approx(1.0, abs=0.02)
    assert Fz.min() >= -1e-9 and g.step_length == pytest.approx(T / 2)


def test_show_json_has_the_issue_keys(lib, lib_name):
    s = summarize(lib)
    assert list(s) == [f"{v:.1f}" for v in lib.speeds]
    for row in s.values():
        assert tuple(row) == KEYS and len(row["stance_force_profile"]) == 21
        assert row["mean_vertical_force_bw"] == pytest.approx(1.0, abs=0.02)
    out = subprocess.run([sys.executable, "-m", "tsloco.references", "show", "--json", "--library", lib_name],
                         capture_output=True, text=True, check=True, cwd=ROOT,
                         env={**os.environ})
    shown = json.loads(out.stdout)
    assert list(shown) == list(s)
    for vs, row in s.items():
        assert tuple(shown[vs]) == KEYS
        for k in KEYS:
            assert np.allclose(shown[vs][k], row[k]), (vs, k)


def test_hash_detects_a_changed_file(tmp_path):
    from tsloco.references.library import PACKAGED

    with np.load(PACKAGED) as f:
        data = {k: f[k] for k in f.files}
    data["table"] = data["table"].copy()
    data["table"][3, 4, 5] += 0.01
    np.savez(tmp_path / "bad.npz", **data)
    with pytest.raises(ValueError, match="hash"):
        load_library(str(tmp_path / "bad.npz"))


def test_config_group_loads_and_overrides(lib, lib_name):
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "reference" / f"{lib_name}.yaml"))
    assert cfg["library"] == lib_name
    assert cfg["phi_ramp"] == 0.075 and cfg["swing_height"] == 0.15
    assert load_library(**cfg).hash == lib.hash
    wide = load_library(**{**cfg, "phi_ramp": 0.15, "robot_mass": 30.0})
    assert wide.robot_mass == 30.0
    r0, r1 = lib.evaluate(1.0, lib.events[10, 0] - 0.05), wide.evaluate(1.0, lib.events[10, 0] - 0.05)
    assert r0.phi[0] == 0 and r1.phi[0] > 0  # wider ramp starts earlier
    assert np.allclose(r1.F_ref * lib.robot_mass, r0.F_ref * 30.0)


def test_swing_height_override_keeps_ik_consistent(lib, lib_name, robot, rng):
    """A different swing height raises the swing curves and re-solves the joint references."""
    low = load_library(swing_height=0.10, library=lib_name)
    n = 400
    ph = np.arange(n) / n
    r0, r1 = lib.evaluate(np.full(n, 1.0), ph), low.evaluate(np.full(n, 1.0), ph)
    assert (r1.x_ref[..., 2] + r1.base_z[:, None]).max() == pytest.approx(0.10, abs=2e-3)
    stance = r0.phi == 1
    assert np.allclose(r0.x_ref[stance], r1.x_ref[stance]) and np.allclose(r0.F_ref, r1.F_ref)
    d = mujoco.MjData(robot)
    for k in rng.integers(0, n, 20):
        assert np.abs(mujoco_feet(robot, r1.q_motor[k], d) - r1.x_ref[k]).max() < 2e-3


def test_reference_robot_mass_reaches_the_library_through_the_config():
    """conf/reference/default.yaml's robot_mass scales F_ref (it used to be dropped)."""
    from tsloco.config import compose, reference_table
    from tsloco.references.table import F_REF
    from tsloco.robot.model import robot_mass, robot_model

    t0, t1 = [reference_table(compose("train", ov)) for ov in ([], ["reference.robot_mass=30.0"])]
    m0 = robot_mass(robot_model())  # the default: the MuJoCo model's mass
    assert abs(m0 - 30.0) > 1.0
    np.testing.assert_allclose(t1.table[:, :, F_REF] * m0, t0.table[:, :, F_REF] * 30.0, rtol=1e-12)


# the authors' library (cassie-facts.md): CoM height range per speed, per-foot peak force
AUTHORS_COM_Z = {0.0: (0.84, 0.92), 1.0: (0.82, 0.90), 2.0: (0.80, 0.85)}


def _stance_profile(lib, v: float, n: int = 2000):
    """The left foot's |F| (body weights) over the cycle and its single-stance mask."""
    ph = np.arange(n) / n
    r = lib.evaluate(np.full(n, v), ph)
    F = np.linalg.norm(r.F_ref[:, 0], axis=-1) / (lib.robot_mass * lib.gravity)
    i = int(round(v * 10))
    td_l, lo_l, td_r, lo_r = lib.events[i]
    right_swing = (ph > lo_r + 0.01) & (ph < td_r - 0.01)  # the left foot alone on the ground
    return F, right_swing, r


def test_bouncing_library_has_the_authors_force_shape_and_bounce():
    """reference=bouncing: at 0–2 m/s the per-foot peak is within 15 % of the authors'
    1.45–1.55 body weights, the force falls below 10 % of the peak in mid single stance at
    every speed ≤ 1.5 m/s, and the CoM height range is the authors' within 2 cm."""
    lib = load_library(library="bouncing")
    for v in (0.0, 0.5, 1.0, 1.5, 2.0):
        F, single, r = _stance_profile(lib, v)
        peak = F.max()
        assert 1.45 * 0.85 <= peak <= 1.55 * 1.15, (v, peak)
        if v <= 1.5:
            assert F[single].min() < 0.10 * peak, (v, F[single].min(), peak)
        com_z = r.base_z + lib.meta["library"]["com_offset"][2]
        if v in AUTHORS_COM_Z:
            lo, hi = AUTHORS_COM_Z[v]
            assert abs(com_z.min() - lo) <= 0.02 and abs(com_z.max() - hi) <= 0.02, (v, com_z.min(), com_z.max())
    # the effort-minimal default has no such trough at 1 m/s (why this library exists)
    F, single, _ = _stance_profile(load_library(), 1.0)
    assert F[single].min() > 0.5 * F.max()


def test_bouncing_keeps_the_timing_steps_and_mean_force():
    """Timing and step lengths are set per speed (the authors'), the same in both libraries;
    the cycle-mean vertical force is the body weight (a periodic gait)."""
    a, b = load_library(), load_library(library="bouncing")
    np.testing.assert_allclose(a.periods, b.periods)
    np.testing.assert_allclose(a.ds_fractions, b.ds_fractions)
    np.testing.assert_allclose(a.events, b.events)
    np.testing.assert_allclose(a.gaits["feet"][:, 1, 0] - a.gaits["feet"][:, 0, 0],
                               b.gaits["feet"][:, 1, 0] - b.gaits["feet"][:, 0, 0], atol=1e-9)  # step
    assert b.meta["spring_mass"]["trough_force"] == 0.05 and "trough_force" not in a.meta["spring_mass"]
    # stance legs within Cassie's reach at every optimizer node
    p = SpringMassParams.from_dict(b.meta["spring_mass"])
    G = b.gaits
    for i in range(len(b.speeds)):
        com = G["state"][i][:, :3]
        reach = np.linalg.norm(com - G["feet"][i][0], axis=1)  # the right leg stands all half cycle
        assert reach.max() <= p.max_leg_length + 1e-6
