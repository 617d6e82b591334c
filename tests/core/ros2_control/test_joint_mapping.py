"""The RT robot as a joint_trajectory_controller sees it: gains, efforts, states."""

from __future__ import annotations

import numpy as np
import pytest

from rtcli.core.control.parameters import FEEDBACK_GAINS, PARAMETER_NAMES
from rtcli.core.ros2_control.joint_mapping import EffortUnit, JointMapping, TurntableState
from tests.physics import default_profile


def parameters() -> np.ndarray:
    """The profile's PD gains in θ (the model part zero)."""
    theta = np.zeros(len(PARAMETER_NAMES))
    theta[FEEDBACK_GAINS] = default_profile().controller.pd.as_array()
    return theta


def test_the_turntable_joints_gains_are_eq_8s_rigid_equivalent() -> None:
    """p = i^R kp_rm + kp_tt = 200 × 11.1 + 253 V/rad; the arm's are eq. 8's own."""
    gains = JointMapping.of(default_profile()).gains(parameters())
    assert gains.p.tolist() == pytest.approx([200 * 11.1 + 253.0, 4020.0])
    assert gains.d.tolist() == pytest.approx([200 * 0.124 + 3.92, 27.3])


@pytest.mark.parametrize("unit", [EffortUnit.CURRENT, EffortUnit.TORQUE])
def test_a_current_loop_following_the_mapped_command_draws_the_voltage_amplifiers_current(
    unit: EffortUnit,
) -> None:
    """The identity of joint_mapping's docstring: with ω_m = n (q̇_d − ė), the current
    (u − K_e ω_m) / R of the voltage command u = u_ff + p_V e + d_V ė equals the mapped
    command i_ff + p_A e + d_A ė (in A, or × n K_t in joint torque), to rounding."""
    profile = default_profile()
    volts, other = JointMapping.of(profile), JointMapping.of(profile, unit)
    rng = np.random.default_rng(3)
    e, de, dq_d, u_ff = (rng.normal(0.0, s, (50, 2)) for s in (1e-3, 1e-2, 0.5, 30.0))
    n = volts.motor_per_joint
    motor_rate_d, motor_rate = n * dq_d, n * (dq_d - de)
    gv, go = volts.gains(parameters()), other.gains(parameters())
    u = u_ff + gv.p * e + gv.d * de
    drawn = (u - volts.emf_constant * motor_rate) / volts.resistance
    command = other.efforts(u_ff, motor_rate_d) + go.p * e + go.d * de
    if unit is EffortUnit.TORQUE:
        command = command / (n * volts.torque_constant)
    assert command == pytest.approx(drawn, rel=1e-12, abs=1e-12)
    assert other.voltage(other.efforts(u, motor_rate)[7], motor_rate[7]) == pytest.approx(u[7])


def test_the_turntable_joint_carries_the_motor_encoder_referred_to_the_table_or_its_own() -> None:
    q = np.array([[200.0 * 0.1 + 0.4, 0.1, 0.25]])  # the gear train wound up by 0.4 rad
    motor = JointMapping.of(default_profile()).joint_positions(q)
    table = JointMapping.of(default_profile(), turntable_state=TurntableState.TABLE)
    assert motor[0].tolist() == pytest.approx([0.102, 0.25])
    assert table.joint_positions(q).tolist() == [[0.1, 0.25]]
