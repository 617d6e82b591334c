"""The joint_trajectory_controller rtcli configures for a goal: its parameters as data
(`controller_parameters`: what `ros2 control load_controller` reads from a params file),
its PID gains and the constraints by which it judges a run, each derived from the robot
and the path, with the reason beside it.

Constraints (JTC 6.9.0's ``constraints`` block):

- ``<joint>.trajectory`` (abort the goal when |error| exceeds it while moving): the bound
  at which rtcli's own loop declares a run lost (`rtcli.core.control.replay.MAX_ERROR` of
  the coordinate the joint's state carries, referred to the joint), and for the arm no more
  than the path's least distance to the stroke's ends plus the overrun rtcli's loop allows
  (`STROKE_OVERRUN`): a carriage within the tolerance of its path then never leaves
  [stroke_min − overrun, stroke_max + overrun], where rtcli stops a run.
- ``<joint>.goal`` (the goal succeeds once every |error| is within it after the last
  point): `GOAL_COUNTS` steps of the encoder the joint's state carries (the rotation motor's
  referred to the table, or the table's own; the arm's scale). rtcli's runs end within a
  few motor counts (2.8 counts, 2.2e-6 rad at the table, for the fixed-gain 50 kg run of
  the four-wave path), and the profile's adaptation names its errors in counts of ten.
- ``goal_time`` (how long after the last point the goal may take to get there):
  `GOAL_TIME_CONSTANTS` time constants of the slowest closed-loop pole of the JTC's own PID
  (as eq. 8 sees it, `joint_loop_gains`) on the simulation model at both stroke ends, empty
  and at the rated load, the computation delay included: τ = −Ts / ln ρ.
- ``stopped_velocity_tolerance`` (the joints' velocities at the goal): the JTC's default,
  0.01 rad/s or m/s, kept: 100× the tachos' noise referred to the joints (1e-4 rad/s,
  6.4e-5 m/s for the paper's robot) and 7× a table-encoder count per sample, while any
  motion that matters is far above it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.control.margins import loop_at, operating_points, spectral_radius
from rtcli.core.control.replay import MAX_ERROR, STROKE_OVERRUN
from rtcli.core.errors import InvalidInputError
from rtcli.core.profile import Profile
from rtcli.core.ros2_control.joint_mapping import EffortUnit, JointMapping, TurntableState

CONTROLLER_TYPE = "joint_trajectory_controller/JointTrajectoryController"
"""The JTC's pluginlib class (joint_trajectory_plugin.xml)."""
DEFAULT_CONTROLLER = "rt_trajectory_controller"
"""The controller's name unless the user gives one: its topics are /<name>/…."""
COMMAND_INTERFACES = ("effort",)
"""The stored voltages are the points' efforts: the JTC adds them to its PID's output only
with an effort command interface, alone (6.9.0's rule: effort alone or with position)."""
STATE_INTERFACES = ("position", "velocity")
"""What an effort-commanding JTC needs of every joint."""
INTERPOLATION = "splines"
"""The JTC samples the goal between its points (7 ms apart) at its own update rate: with
positions, velocities and accelerations given, a quintic per segment, the effort linear."""
GOAL_COUNTS = 10
"""Encoder steps of the goal tolerance."""
GOAL_TIME_CONSTANTS = 5.0
"""Time constants of the slowest pole in ``goal_time`` (e^-5: under 1 % of an error left)."""
STOPPED_VELOCITY_TOLERANCE = 0.01
"""rad/s, m/s: the JTC's own default (see the module's docstring)."""

_NODE_NAME = "[A-Za-z_][A-Za-z0-9_]*"
"""A ROS node name (and a parameter key that needs no escaping): what a controller's name
and the joints' names must be."""


def update_rate(sample_time: float) -> int:
    """The controller_manager's ``update_rate`` (an integer, Hz) that is at least as fast as
    the controller's sample time (s): ceil(1/Ts), 143 Hz for 7 ms."""
    return math.ceil(1.0 / sample_time - 1e-9)


@dataclass(frozen=True)
class Constraints:
    """The JTC's ``constraints``: stopped_velocity_tolerance (rad/s or m/s), goal_time (s),
    and per joint (2,) [turntable rad, arm m] the trajectory and goal tolerances."""

    stopped_velocity_tolerance: float
    goal_time: float
    trajectory: Array
    goal: Array


@dataclass(frozen=True)
class JointLoop:
    """How stable the JTC's PID is on the simulation model: the largest closed-loop
    |eigenvalue| ρ of every operating point, where it is reached (x m, load kg), and the
    sample time Ts (s)."""

    radius: float
    x: float
    load: float
    sample_time: float

    @property
    def time_constant(self) -> float:
        """τ = −Ts / ln ρ, s (inf for ρ ≥ 1)."""
        return -self.sample_time / math.log(self.radius) if self.radius < 1.0 else math.inf


def joint_loop_gains(mapping: JointMapping, parameters: Array) -> Array:
    """The gains (6,) of eq. 8 (order of `GAIN_NAMES`, volts) that a JTC's per-joint PID
    amounts to: the turntable joint's p and d on the coordinate its state carries (φm/i^R:
    p/i^R on φm, or φ), nothing on the other; the arm's p and d on x. Its p and d are those
    of `JointMapping.gains` in volts, whatever the effort's unit (a current amplifier
    following the command draws what the voltage amplifier would: joint_mapping)."""
    gains = replace(mapping, effort=EffortUnit.VOLTAGE).gains(parameters)
    ratio = float(mapping.motor_per_joint[0])
    out = np.zeros(6)
    for offset, values in ((0, gains.p), (3, gains.d)):
        if mapping.turntable_state is TurntableState.MOTOR:
            out[offset] = values[0] / ratio
        else:
            out[offset + 1] = values[0]
        out[offset + 2] = values[1]
    return out


def joint_loop(profile: Profile, mapping: JointMapping, parameters: Array) -> JointLoop:
    """The JTC's PID (`joint_loop_gains`) on the sampled simulation model, computation
    delay included, at both stroke ends, empty and at the rated load: the worst point."""
    gains = joint_loop_gains(mapping, parameters)
    worst = JointLoop(0.0, 0.0, 0.0, profile.controller.sample_time)
    for x, load in operating_points(profile):
        radius = spectral_radius(loop_at(profile, x, load), gains)
        if radius > worst.radius:
            worst = replace(worst, radius=radius, x=x, load=load)
    return worst


def constraints_of(
    profile: Profile, mapping: JointMapping, positions: Array, loop: JointLoop
) -> Constraints:
    """The constraints (see the module's docstring) for a goal's joint positions (K, 2)
    under a stable joint loop (ρ < 1; InvalidInputError otherwise)."""
    if loop.radius >= 1.0:
        raise InvalidInputError(
            f"the controller's PID is unstable on this robot: closed-loop |z| = "
            f"{loop.radius:.4f} at x = {loop.x:+.3f} m, {loop.load:g} kg (the turntable "
            f"joint's state: {mapping.turntable_state.value})",
            hint=(
                "use the rotation motor's encoder (turntable state 'motor'): feedback "
                "through the flexible gear train from the table's side alone does not hold"
                if mapping.turntable_state is TurntableState.TABLE
                else "export voltages whose gains are stable (a run that did not diverge)"
            ),
        )
    ratio = float(mapping.motor_per_joint[0])
    arm = profile.arm
    if mapping.turntable_state is TurntableState.MOTOR:
        table_bound = float(MAX_ERROR[0]) / ratio
        table_count = profile.rotation.motor.encoder_resolution / ratio
    else:
        table_bound = float(MAX_ERROR[1])
        table_count = profile.rotation.encoder_resolution
    x = np.asarray(positions, dtype=np.float64)[:, 1]
    room = min(
        float(x.min()) - (arm.stroke_min - STROKE_OVERRUN),
        (arm.stroke_max + STROKE_OVERRUN) - float(x.max()),
    )
    arm_bound = min(float(MAX_ERROR[2]), math.floor(room * 1e4 + 1e-9) / 1e4)  # 0.1 mm down
    if not arm_bound > 0.0:
        raise InvalidInputError(
            f"the path leaves the stroke [{arm.stroke_min:+.3f}, {arm.stroke_max:+.3f}] m "
            f"by more than {STROKE_OVERRUN:g} m"
        )
    goal_time = math.ceil(GOAL_TIME_CONSTANTS * loop.time_constant * 1000.0) / 1000.0
    return Constraints(
        stopped_velocity_tolerance=STOPPED_VELOCITY_TOLERANCE,
        goal_time=goal_time,
        trajectory=np.array([table_bound, arm_bound]),
        goal=GOAL_COUNTS * np.array([table_count, arm.encoder_resolution]),
    )


def check_name(what: str, name: str) -> str:
    """A controller's or joint's name as ROS needs it (a node name, a parameter key);
    InvalidInputError otherwise."""
    if not re.fullmatch(_NODE_NAME, name):
        raise InvalidInputError(
            f"{what} {name[:40]!r}: expected letters, digits and '_', not starting with a "
            "digit (a ROS node name and parameter key)"
        )
    return name


def controller_parameters(
    controller: str,
    mapping: JointMapping,
    parameters: Array,
    constraints: Constraints,
    rate: int,
) -> dict[str, Any]:
    """The params file's content (nested, in the file's order): the controller_manager's
    update_rate and the controller's type, then the controller's parameters: joints,
    interfaces, interpolation, the last point's velocity rule, PID gains per joint
    (`JointMapping.gains` of θ (P,) `parameters`, in the effort's unit; no integral, no
    velocity feed-forward: the stored voltages already hold the model's velocity terms) and
    the constraints."""
    gains = mapping.gains(parameters)
    joints = list(mapping.joint_names)
    return {
        "controller_manager": {
            "ros__parameters": {"update_rate": int(rate), controller: {"type": CONTROLLER_TYPE}}
        },
        controller: {
            "ros__parameters": {
                "joints": joints,
                "command_interfaces": list(COMMAND_INTERFACES),
                "state_interfaces": list(STATE_INTERFACES),
                "interpolation_method": INTERPOLATION,
                "allow_partial_joints_goal": False,
                "allow_nonzero_velocity_at_trajectory_end": False,
                "gains": {
                    joint: {
                        "p": float(gains.p[j]),
                        "i": 0.0,
                        "d": float(gains.d[j]),
                        "ff_velocity_scale": 0.0,
                    }
                    for j, joint in enumerate(joints)
                },
                "constraints": {
                    "stopped_velocity_tolerance": constraints.stopped_velocity_tolerance,
                    "goal_time": constraints.goal_time,
                    **{
                        joint: {
                            "trajectory": float(constraints.trajectory[j]),
                            "goal": float(constraints.goal[j]),
                        }
                        for j, joint in enumerate(joints)
                    },
                },
            }
        },
    }
