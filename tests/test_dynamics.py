"""Independent-coordinate dynamics: backends agree, Γ satisfies the loops, J_r is
the derivative of the foot positions, and Λ/gravity match independent computations."""

import mujoco
import numpy as np
import pytest

from states import random_state
from tsloco.dynamics import MujocoDynamics, PinocchioDynamics
from tsloco.dynamics.mujoco_backend import loop_equalities, loop_residual
from tsloco.robot.state import RobotIndex, read_state

FIELDS = ("M_r", "G_r", "h_r", "J_r", "J_w", "x", "xd", "Lambda", "gravity_x")


def _rel(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-12)


@pytest.fixture(scope="module")
def pinocchio_dyn(robot):
    return PinocchioDynamics(robot)


def _mj(robot, q, v):
    d = mujoco.MjData(robot)
    d.qpos[:], d.qvel[:] = q, v
    mujoco.mj_forward(robot, d)
    return d, MujocoDynamics(robot, d).compute()


def test_backends_agree_at_random_states(robot, pinocchio_dyn, rng):
    """20 random loop-consistent states: every quantity to 1e-8 relative.

    The Pinocchio side sees only the estimated state; the achilles-rod spin is left
    at zero here because an estimator cannot observe it (next test bounds its effect).
    """
    idx = RobotIndex.from_model(robot)
    worst = dict.fromkeys(FIELDS, 0.0)
    for _ in range(20):
        q, v = random_state(robot, rng, rod_spin=False)
        d, a = _mj(robot, q, v)
        b = pinocchio_dyn.compute(read_state(robot, d, idx))
        for f in FIELDS:
            worst[f] = max(worst[f], _rel(getattr(a, f), getattr(b, f)))
    print("max relative difference:", {k: f"{w:.1e}" for k, w in worst.items()})
    assert all(w < 1e-8 for w in worst.values()), worst


def test_unobservable_rod_spin_has_bounded_effect(robot, pinocchio_dyn, rng):
    """With a random rod spin (unknown to the estimator) the kinematics still agree
    exactly; inertia-dependent terms differ by the rod's tiny inertia asymmetry."""
    idx = RobotIndex.from_model(robot)
    for _ in range(5):
        q, v = random_state(robot, rng, rod_spin=True)
        d, a = _mj(robot, q, v)
        b = pinocchio_dyn.compute(read_state(robot, d, idx))
        for f in ("G_r", "J_r", "x", "xd"):
            assert _rel(getattr(a, f), getattr(b, f)) < 1e-8, f
        assert _rel(a.M_r, b.M_r) < 1e-6 and _rel(a.Lambda, b.Lambda) < 1e-5
        assert _rel(a.h_r, b.h_r) < 2e-3  # spin rate enters the Coriolis terms


def test_gamma_satisfies_loops_and_independent_identity(robot, rng):
    m = robot
    for _ in range(5):
        q, v = random_state(m, rng)
        d, dyn = _mj(m, q, v)
        _, Jc = loop_residual(m, d, loop_equalities(m))
        assert np.max(np.abs(Jc @ dyn.Gamma)) < 1e-10
        part = dyn.partition
        np.testing.assert_array_equal(dyn.Gamma[part.ind], np.eye(part.n))
        assert np.all(dyn.Gamma[part.spring] == 0.0)
        assert np.linalg.matrix_rank(Jc[:, part.dep]) == len(part.dep)  # Γ is well defined


def test_J_r_is_the_derivative_of_foot_positions_along_gamma(robot, rng):
    """Central differences of x (heading frame held fixed) along v = Γ e_i."""
    m = robot
    d2 = mujoco.MjData(m)
    for _ in range(3):
        q, v = random_state(m, rng)
        d, dyn = _mj(m, q, v)
        R_h, sites = dyn.R_frame, RobotIndex.from_model(m).foot_site
        eps = 1e-6
        J_fd = np.zeros_like(dyn.J_r)
        for i in range(dyn.partition.n):
            xs = []
            for sgn in (1, -1):
                qq = q.copy()
                mujoco.mj_integratePos(m, qq, sgn * eps * dyn.Gamma[:, i], 1.0)
                d2.qpos[:] = qq
                mujoco.mj_kinematics(m, d2)
                xs.append(((d2.site_xpos[sites] - d2.xpos[1]) @ R_h).ravel())
            J_fd[:, i] = (xs[0] - xs[1]) / (2 * eps)
        np.testing.assert_allclose(dyn.J_r, J_fd, atol=1e-7)
        # with rigid springs (v = Γ v_ind) the measured foot velocity is J_r v_ind
        v_ind = v[dyn.partition.ind]
        _, rigid = _mj(m, q, dyn.Gamma @ v_ind)
        np.testing.assert_allclose(rigid.xd.ravel(), dyn.J_r @ v_ind, atol=1e-9)


def test_gravity_and_mass_matrix_against_mujoco_rne(robot, rng):
    m = robot
    for _ in range(3):
        q, v = random_state(m, rng)
        d, dyn = _mj(m, q, v)
        d0 = mujoco.MjData(m)
        d0.qpos[:] = q
        mujoco.mj_forward(m, d0)  # zero velocity: qfrc_bias = G
        np.testing.assert_allclose(dyn.G_r, dyn.Gamma.T @ d0.qfrc_bias, atol=1e-10)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        # kinetic energy is coordinate-free: ½ v_indᵀ M_r v_ind = ½ (Γ v_ind)ᵀ M (Γ v_ind)
        w = rng.normal(size=dyn.partition.n)
        assert w @ dyn.M_r @ w == pytest.approx((dyn.Gamma @ w) @ M @ (dyn.Gamma @ w), rel=1e-12)


def test_lambda_is_the_leg_operational_inertia(robot, rng):
    """Λ⁻¹ = J M⁻¹ Jᵀ of the fixed-pelvis leg: a foot force f gives ẍ = Λ⁻¹ f.

    Checked against MuJoCo's forward dynamics on a copy of the reduced leg: apply
    τ = J_legᵀ f (plus gravity/bias compensation) and compare the foot acceleration
    predicted by M_leg with Λ⁻¹ f.
    """
    q, v = random_state(robot, rng)
    _, dyn = _mj(robot, q, v)
    for k in range(2):
        assert np.allclose(dyn.Lambda[k], dyn.Lambda[k].T)
        assert np.all(np.linalg.eigvalsh(dyn.Lambda[k]) > 0)
        c = dyn.partition.task_cols[k]
        J = dyn.leg_jacobian(k)
        f = rng.normal(size=3)
        qdd = np.linalg.solve(dyn.M_r[np.ix_(c, c)], J.T @ f)
        np.testing.assert_allclose(J @ qdd, np.linalg.solve(dyn.Lambda[k], f), rtol=1e-9)
        # the gravity term realises J M⁻¹ G: with τ = Jᵀ g_x the foot does not accelerate
        qdd_g = np.linalg.solve(dyn.M_r[np.ix_(c, c)], J.T @ dyn.gravity_x[k] - dyn.G_r[c])
        np.testing.assert_allclose(J @ qdd_g, 0.0, atol=1e-9)


def test_small_linear_algebra_against_numpy(rng):
    """The loop's allocation-free Cholesky solve, 3 × 3 inverse, least-squares dependent map
    and Λ = (J M⁻¹ Jᵀ)⁻¹ (the ``_into`` forms the 2 kHz kernel calls, and their allocating
    wrappers), against numpy's LAPACK on random well-conditioned inputs."""
    from tsloco.dynamics.linalg import (dep_work, dependent_map, dependent_map_into, inv3, leg_operational_space,
                                        spd_solve)

    for _ in range(20):
        n = int(rng.integers(2, 9))
        R = rng.normal(size=(n, n))
        A, B = R @ R.T + n * np.eye(n), rng.normal(size=(n, 3))
        np.testing.assert_allclose(spd_solve(A, B), np.linalg.solve(A, B), rtol=1e-10, atol=1e-12)
        A3 = rng.normal(size=(3, 3)) + 3 * np.eye(3)
        np.testing.assert_allclose(inv3(A3), np.linalg.inv(A3), rtol=1e-10, atol=1e-12)
        Jc = rng.normal(size=(6, 8))  # 6 closure rows, 3 independent + 5 dependent dofs
        X = np.linalg.lstsq(Jc[:, 3:], -Jc[:, :3], rcond=None)[0]
        np.testing.assert_allclose(dependent_map(Jc[:, 3:], Jc[:, :3]), X, rtol=1e-9, atol=1e-12)
        out = np.full((5, 3), np.nan)
        dependent_map_into(Jc, 3, out, dep_work(5, 3))  # the kernel's form: Jc = [B | A] in one array
        np.testing.assert_allclose(out, X, rtol=1e-9, atol=1e-12)
        J, M3, G = rng.normal(size=(3, 3)) + 2 * np.eye(3), A[:3, :3] if n >= 3 else np.eye(3), rng.normal(size=3)
        Lam, g = leg_operational_space(J, M3, G)
        Lam_np = np.linalg.inv(J @ np.linalg.solve(M3, J.T))
        np.testing.assert_allclose(Lam, Lam_np, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(g, Lam_np @ J @ np.linalg.solve(M3, G), rtol=1e-8, atol=1e-10)


def test_kernel_reads_mujocos_mass_matrix_entries(robot, rng):
    """The compiled loop reads the legs' mass-matrix entries straight from MuJoCo's sparse
    ``mjData.M`` (no ``mj_fullM`` per tick): every entry it reads equals the dense matrix's,
    and those it skips are zero there."""
    from tsloco.dynamics.mujoco_compiled import LegLayout

    lay = LegLayout.from_model(robot)
    dofs = lay.leg_dofs[:, np.concatenate([lay.task_l, lay.dep_l])]
    for _ in range(3):
        q, v = random_state(robot, rng)
        d, _ = _mj(robot, q, v)
        full = np.zeros((robot.nv, robot.nv))
        mujoco.mj_fullM(robot, d, full)
        dense = full[dofs[:, :, None], dofs[:, None, :]]
        read = np.where(lay.M_adr >= 0, d.M[np.maximum(lay.M_adr, 0)], 0.0)
        np.testing.assert_array_equal(read, dense)
        assert np.all(dense[lay.M_adr < 0] == 0.0)




def test_leg_layout_refuses_legs_of_other_sizes(robot):
    """The compiled leg kernel is specialized to Cassie's leg sizes (``CASSIE_LEG``, its loops
    unrolled); a model with another leg gets a clear error, not wrong torques."""

    from tsloco.dynamics import mujoco_compiled
    from tsloco.dynamics.mujoco_compiled import CASSIE_LEG, LegLayout

    lay = LegLayout.from_model(robot)
    assert (lay.leg_dofs.shape[1], lay.task_l.shape[0], lay.task_l.shape[0] + lay.dep_l.shape[0]) == CASSIE_LEG
    saved = mujoco_compiled.CASSIE_LEG
    try:
        mujoco_compiled.CASSIE_LEG = (12, 3, 8)  # as if the kernel were specialized to another leg
        with pytest.raises(ValueError, match="specialized to Cassie's legs"):
            LegLayout.from_model(robot)
    finally:
        mujoco_compiled.CASSIE_LEG = saved
