"""How the RT robot maps onto ros2_control's joint_trajectory_controller (JTC): two
joints, one position and one velocity state each, one effort command each.

The paper's PD (eq. 8) acts on three coordinates q = [φm, φ, x] with two motors:

    u_R = kp_rm e_φm + kd_rm ė_φm + kp_tt e_φ + kd_tt ė_φ        (rotation motor, V)
    u_T = kp_arm e_x + kd_arm ė_x                                 (arm motor, V)

while a JTC PID sees one state per joint. The decisions, and what they cost:

- joint ``turntable`` (revolute, rad at the table): its state interfaces carry the rotation
  motor's encoder and tacho referred to the table, φm / i^R and ω_m / i^R (i^R = 200, the
  gear train's ratio): the sensor collocated with the motor, which is what keeps a loop
  through a flexible gear train stable. Its gains are the rigid equivalent of eq. 8's two
  terms, p = i^R kp_rm + kp_tt and d = i^R kd_rm + kd_tt. What is lost is the table
  encoder's own term, kp_tt (e_φ − e_φm / i^R) + kd_tt (ė_φ − ė_φm / i^R): the feedback of
  the gear train's windup, about a tenth of the proportional gain. `TurntableState.TABLE`
  carries the table's encoder instead (the same gains on the far side of the gears).
- joint ``arm`` (prismatic, m): the linear scale's x and its rate; p = kp_arm, d = kd_arm.
  Eq. 8's arm row uses x alone, so nothing is lost.

Efforts are in the unit the hardware interface takes (`EffortUnit`): the amplifier's
voltage (the profile's amplifiers are voltage amplifiers), a current amplifier's current,
or the joint's torque (N m at the table, N on the carriage), through the motor constants
of the profile. With n the motor's radians per joint unit (i^R; the spindle's 2π/lead):

    i = (u − K_e n q̇_d) / R            τ = n K_t i

and the gains likewise: p_A = p_V / R, d_A = (d_V + K_e n) / R. The d gain takes the
back-EMF's damping K_e n / R into it, because under a current amplifier the motor no
longer brakes itself: i = (u − K_e ω_m) / R with ω_m = n (q̇_d − ė) is exactly
(u − K_e n q̇_d) / R + p_V / R e + (d_V + K_e n) / R ė, so a current loop following this
command draws the current the voltage amplifier would have. The inductance (L/R = 0.44
ms) and the arm's spindle compliance between the motor and the scale are left out.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.control.parameters import PARAMETER_NAMES
from rtcli.core.profile import Profile

JOINT_NAMES = ("turntable", "arm")
"""The joints' default names: the URDF's (`rtcli.io.urdf`)."""
TABLE_ENCODER = "table_encoder"
"""The name under which a recording's /joint_states may carry the table's own encoder (rad):
the third coordinate of eq. 8, which a JTC does not see but the law learns from."""
JOINT_UNITS = ("rad", "m")


class EffortUnit(StrEnum):
    """The unit of a joint's effort command: the amplifier's voltage (V), a current
    amplifier's current (A), or the joint's torque (N m at the table, N on the carriage)."""

    VOLTAGE = "voltage"
    CURRENT = "current"
    TORQUE = "torque"

    def symbols(self) -> tuple[str, str]:
        """The unit of each joint's effort, (turntable, arm)."""
        return {
            EffortUnit.VOLTAGE: ("V", "V"),
            EffortUnit.CURRENT: ("A", "A"),
            EffortUnit.TORQUE: ("N m", "N"),
        }[self]


class TurntableState(StrEnum):
    """Which encoder the turntable joint's state interfaces carry: the rotation motor's,
    referred to the table (collocated, the default), or the table's own."""

    MOTOR = "motor"
    TABLE = "table"


@dataclass(frozen=True)
class JointGains:
    """A JTC PID's gains per joint (2,): p in effort per joint unit, d per joint unit/s."""

    p: Array
    d: Array


@dataclass(frozen=True)
class JointMapping:
    """The RT robot as a JTC sees it. motor_per_joint n (2,): motor radians per joint unit
    (i^R rad/rad, i^T rad/m); resistance (Ω), torque_constant (N m/A), emf_constant
    (V s/rad), voltage_limit (V), each (2,) of [rotation motor, arm motor]."""

    joint_names: tuple[str, str]
    effort: EffortUnit
    turntable_state: TurntableState
    motor_per_joint: Array
    resistance: Array
    torque_constant: Array
    emf_constant: Array
    voltage_limit: Array

    @staticmethod
    def of(
        profile: Profile,
        effort: EffortUnit = EffortUnit.VOLTAGE,
        turntable_state: TurntableState = TurntableState.MOTOR,
        joint_names: tuple[str, str] = JOINT_NAMES,
    ) -> JointMapping:
        """The mapping of a profile's robot."""
        motors = (profile.rotation.motor, profile.translation.motor)
        return JointMapping(
            joint_names=joint_names,
            effort=effort,
            turntable_state=turntable_state,
            motor_per_joint=np.array(
                [profile.rotation.gear_ratio, profile.translation.spindle.ratio]
            ),
            resistance=np.array([m.resistance for m in motors]),
            torque_constant=np.array([m.torque_constant for m in motors]),
            emf_constant=np.array([m.emf_constant for m in motors]),
            voltage_limit=np.array([m.voltage_limit for m in motors]),
        )

    def _per_volt(self) -> Array:
        """(2,) effort per volt of PD output: 1, 1/R or n K_t / R."""
        if self.effort is EffortUnit.VOLTAGE:
            return np.ones(2)
        per_ampere = (
            1.0
            if self.effort is EffortUnit.CURRENT
            else self.motor_per_joint * (self.torque_constant)
        )
        return np.asarray(per_ampere / self.resistance, dtype=np.float64)

    def gains(self, parameters: Array) -> JointGains:
        """The joints' PID gains from a parameter set θ (P,) (`PARAMETER_NAMES`: the
        profile's PD or a learned one), in the effort's unit."""
        g = {name: float(parameters[PARAMETER_NAMES.index(name)]) for name in _GAINS}
        ratio = float(self.motor_per_joint[0])
        p_volts = np.array([ratio * g["kp_rotation_motor"] + g["kp_turntable"], g["kp_arm"]])
        d_volts = np.array([ratio * g["kd_rotation_motor"] + g["kd_turntable"], g["kd_arm"]])
        if self.effort is not EffortUnit.VOLTAGE:
            d_volts = d_volts + self.emf_constant * self.motor_per_joint
        scale = self._per_volt()
        return JointGains(p=p_volts * scale, d=d_volts * scale)

    def efforts(self, voltage: Array, motor_rate: Array) -> Array:
        """The joints' efforts (N, 2) of motor voltages (N, 2) at the desired motor rates
        ω_m (N, 2; rad/s) that go with them."""
        u = np.asarray(voltage, dtype=np.float64)
        if self.effort is EffortUnit.VOLTAGE:
            return u.copy()
        current = (u - self.emf_constant * np.asarray(motor_rate)) / self.resistance
        if self.effort is EffortUnit.CURRENT:
            return np.asarray(current, dtype=np.float64)
        return np.asarray(current * self.torque_constant * self.motor_per_joint, dtype=np.float64)

    def voltage(self, effort: Array, motor_rate: Array) -> Array:
        """The motors' voltages (2,) an ideal amplifier of the effort's kind applies for the
        commanded efforts (2,) at the motors' true rates ω_m (2,; rad/s), before its
        limits: the inverse of `efforts`."""
        e = np.asarray(effort, dtype=np.float64)
        if self.effort is EffortUnit.VOLTAGE:
            return e.copy()
        current = (
            e
            if self.effort is EffortUnit.CURRENT
            else e / (self.torque_constant * self.motor_per_joint)
        )
        return np.asarray(
            self.resistance * current + self.emf_constant * np.asarray(motor_rate),
            dtype=np.float64,
        )

    def joint_positions(self, q: Array) -> Array:
        """The joints' positions (N, 2) of coordinates [φm, φ, x] (N, 3): the turntable
        joint's state (φm / i^R, or φ) and x; of their rates and accelerations alike."""
        q = np.asarray(q, dtype=np.float64)
        table = q[:, 0] / self.motor_per_joint[0]
        if self.turntable_state is TurntableState.TABLE:
            table = q[:, 1]
        return np.column_stack([table, q[:, 2]])

    def motor_rates(self, dq: Array) -> Array:
        """The motors' rates ω_m (N, 2; rad/s) of coordinate rates [φ̇m, φ̇, ẋ] (N, 3): the
        rotation motor's own, and the arm motor's rigid n ẋ."""
        dq = np.asarray(dq, dtype=np.float64)
        return np.column_stack([dq[:, 0], self.motor_per_joint[1] * dq[:, 2]])


_GAINS = (
    "kp_rotation_motor",
    "kp_turntable",
    "kp_arm",
    "kd_rotation_motor",
    "kd_turntable",
    "kd_arm",
)
