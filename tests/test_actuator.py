"""The authors' actuator model: torque–speed curve and torque delay, known numbers."""

import numpy as np
import pytest

from tsloco.sim.actuator import ActuatorConfig, ActuatorModel, torque_speed_limit
from tsloco.sim.single import CassieSim


def test_torque_speed_curve_known_numbers():
    tau_max, w_max = np.array([112.5]), np.array([12.0])
    big = np.array([1000.0])
    for w, expect in [(0.0, 112.5), (6.0, 112.5), (9.0, 56.25), (-9.0, 56.25), (12.0, 0.0), (20.0, 0.0)]:
        assert torque_speed_limit(big, np.array([w]), tau_max, w_max)[0] == pytest.approx(expect)
        assert torque_speed_limit(-big, np.array([w]), tau_max, w_max)[0] == pytest.approx(-expect)
    assert torque_speed_limit(np.array([10.0]), np.array([9.0]), tau_max, w_max)[0] == 10.0


@pytest.mark.parametrize("delay", [0, 1, 6])
def test_delay_line_is_exactly_n_ticks(delay):
    actuator = ActuatorModel([10.0, 10.0], [1e9, 1e9], [1.0, 1.0], ActuatorConfig(delay_ticks=delay))
    out = [actuator(np.array([0.5 * (t + 1), 50.0]), np.zeros(2)) for t in range(12)]
    for t, o in enumerate(out):
        assert o[0] == (0.0 if t < delay else 0.5 * (t + 1 - delay))
        assert o[1] == (0.0 if t < delay else 10.0)  # clipped to ±τmax before the delay


def test_bad_delay_is_rejected():
    with pytest.raises(ValueError, match="delay_ticks"):
        ActuatorConfig(delay_ticks=-1)


def test_delay_in_simulation():
    """A knee torque step on the hung robot moves the knee only after 6 ticks."""
    sim = CassieSim("hung", ActuatorConfig(delay_ticks=6, speed_limit=True))
    knee = sim.idx.motor_dof[3]
    tau = np.zeros(10)
    tau[3] = 100.0
    ref = CassieSim("hung", ActuatorConfig(delay_ticks=6))
    acc = []
    for _ in range(9):
        sim.step(tau)
        ref.step(np.zeros(10))
        acc.append(sim.d.qacc[knee] - ref.d.qacc[knee])
    assert np.all(np.abs(acc[:6]) < 1e-6)
    assert abs(acc[6]) > 10.0
    np.testing.assert_allclose(sim.d.ctrl[sim.idx.actuator[3]] * sim.idx.gear[3], 100.0)
