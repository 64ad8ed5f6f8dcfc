"""Cassie variants, sole sites, indices and the clear missing-model error."""

import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from tsloco.robot.model import FOOT_SITES, HOME_PELVIS_Z, VARIANTS, SimVariant, build_model
from tsloco.robot.state import RobotIndex


def test_variants_share_indices():
    models = {v: build_model(v) for v in VARIANTS}
    sizes = {(m.nq, m.nv, m.nu) for m in models.values()}
    assert sizes == {(35, 32, 10)}
    for v, m in models.items():
        assert m.opt.timestep == 0.0005
        idx = RobotIndex.from_model(m)
        np.testing.assert_array_equal(idx.motor_dof, [6, 7, 8, 12, 18, 19, 20, 21, 25, 31])
        np.testing.assert_array_equal(idx.passive_qpos, [15, 16, 29, 30])
        assert (m.neq == 4) == (v == "floor")


def test_torque_limits_and_speeds_from_model(robot):
    idx = RobotIndex.from_model(robot)
    np.testing.assert_allclose(idx.torque_limit, [112.5, 112.5, 195.2, 195.2, 45.0] * 2)
    # no-load speed 2900 rpm / gear 25 = 12.15 rad/s at the hip roll
    np.testing.assert_allclose(idx.max_speed[0], 2900 * 2 * np.pi / 60 / 25)


def test_sole_sites_flat_on_floor_at_home(robot):
    d = mujoco.MjData(robot)
    mujoco.mj_resetDataKeyframe(robot, d, 0)
    mujoco.mj_forward(robot, d)
    for name in FOOT_SITES:
        s = robot.site(name).id
        R = d.site_xmat[s].reshape(3, 3)
        assert abs(d.site_xpos[s][2]) < 1e-3  # on the floor (home stands on its soles)
        assert R[0, 0] > 0.999 and R[2, 2] > 0.999  # x forward, z up
    # the site sits at the midpoint of the capsule's lowest line
    foot = robot.body("left-foot").id
    geom = [g for g in range(robot.ngeom) if robot.geom_bodyid[g] == foot and robot.geom_type[g] == 3][0]
    np.testing.assert_allclose(d.site_xpos[robot.site(FOOT_SITES[0]).id],
                               d.geom_xpos[geom] - [0, 0, robot.geom_size[geom, 0]], atol=2e-4)


def test_hung_variant_feet_free_and_held_at_standing_height():
    hung, held = build_model("hung"), build_model("held")
    for m, z in ((hung, 1.5), (held, HOME_PELVIS_Z)):
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        mujoco.mj_forward(m, d)
        assert d.qpos[2] == pytest.approx(z)
    assert SimVariant("hung", weld_height=2.0).height == 2.0
    with pytest.raises(ValueError, match="floor, hung, held"):
        SimVariant("ceiling")


def test_missing_model_error_names_menagerie_root(tmp_path):
    code = "import tsloco.robot.model as t; t.build_model()"
    env = dict(os.environ, MENAGERIE_ROOT=str(tmp_path))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    assert "ModelNotFoundError" in r.stderr and "MENAGERIE_ROOT" in r.stderr
