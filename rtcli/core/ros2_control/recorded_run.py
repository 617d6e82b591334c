"""A recording of a goal's run on a robot under a joint_trajectory_controller, as a run:
where on the path each sample was, and the errors of [φm, φ, x] the board would have read.

The path's time of a /joint_states sample is its stamp less the goal's start: the
controller's own account where its states were recorded (a state's stamp less its
reference's time_from_start), else the first joint state at or after the goal arrived
(the controller starts a goal stamped 0 at its next update). The desired path there is
the goal's, sampled by the controller's splines (`jtc_sampling`); the errors are those of
the coordinates the joints carry (`JointMapping`): the rotation motor's from the
turntable joint (its motor encoder, referred back), the table's from the recorded table
encoder, or, without it, the rotation motor's referred to the table (rigid: the gear
train's windup not seen), the arm's from its scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.control.schedule import Schedule
from rtcli.core.errors import InvalidInputError
from rtcli.core.ros2_control.goal import Recording
from rtcli.core.ros2_control.joint_mapping import JointMapping, TurntableState
from rtcli.core.ros2_control.jtc_sampling import NS, sample_goal

MIN_SAMPLES = 10
"""A recording of fewer joint states on the path than this is no run."""


@dataclass(frozen=True, eq=False)
class RecordedRun:
    """A recording on its path: t (K,) s from the goal's start; q_desired, q_measured,
    dq_measured, e, de (K, 3) of [φm, φ, x]; u_applied (K, 2) V (the recorded efforts as
    the voltages an ideal amplifier of their kind applied; NaN where none were recorded);
    table_encoder: whether the table's own encoder was recorded (else φ is the motor's,
    referred to the table)."""

    t: Array
    q_desired: Array
    q_measured: Array
    dq_measured: Array
    e: Array
    de: Array
    u_applied: Array
    table_encoder: bool


def goal_start(recording: Recording) -> int:
    """The stamp (ns) at which the goal started."""
    states = recording.controller_states
    if states is not None and states.stamps.shape[0] > 0:
        return int(states.stamps[0] - states.reference_time[0])
    if recording.goal_time is not None:
        after = np.flatnonzero(recording.stamps >= recording.goal_time)
        if after.size:
            return int(recording.stamps[after[0]])
    raise InvalidInputError(
        "the recording holds neither the controller's state nor the goal it was sent: "
        "rtcli cannot tell when the path started",
        hint="record /<controller>/controller_state or /<controller>/joint_trajectory too "
        "(export.txt lists the topics)",
    )


def recorded_run(recording: Recording, schedule: Schedule, mapping: JointMapping) -> RecordedRun:
    """The recording of `schedule`'s goal as a run (the joints in the mapping's order)."""
    start = goal_start(recording)
    end = round(float(schedule.t[-1]) * NS)
    offset = recording.stamps - start
    on_path = np.flatnonzero((offset >= 0) & (offset <= end))
    if on_path.size < MIN_SAMPLES:
        raise InvalidInputError(
            f"the recording has {on_path.size} joint states within the goal's "
            f"{schedule.t[-1]:.3g} s (at least {MIN_SAMPLES} needed)"
        )
    times = offset[on_path]
    point_times = np.round(schedule.t * NS).astype(np.int64)
    zeros = np.zeros((schedule.samples, 1))
    desired = sample_goal(times, point_times, schedule.q_d, schedule.dq_d, schedule.ddq_d, zeros)
    q_d, dq_d = desired.positions, desired.velocities
    n = mapping.motor_per_joint
    position, velocity = recording.position[on_path], recording.velocity[on_path]
    if mapping.turntable_state is TurntableState.MOTOR:
        motor = position[:, 0] * n[0]
        motor_rate = velocity[:, 0] * n[0]
        table = motor / n[0]
    else:
        table = position[:, 0]
        motor, motor_rate = table * n[0], velocity[:, 0] * n[0]
    encoder = recording.table_encoder
    if encoder is not None:
        table = encoder[on_path]
    q = np.column_stack([motor, table, position[:, 1]])
    e = q_d - q
    t = times / NS
    de = np.zeros_like(e)
    de[1:] = np.diff(e, axis=0) / np.diff(t)[:, None]
    de[:, 0] = dq_d[:, 0] - motor_rate
    rates = np.column_stack([motor_rate, velocity[:, 1] * n[1]])
    effort = recording.effort[on_path]
    u = np.full_like(effort, np.nan)
    known = np.isfinite(effort).all(axis=1)
    pairs = zip(effort[known], rates[known], strict=True)
    u[known] = np.array([mapping.voltage(f, r) for f, r in pairs]).reshape(-1, 2)
    return RecordedRun(
        t=t,
        q_desired=q_d,
        q_measured=q,
        dq_measured=dq_d - de,
        e=e,
        de=de,
        u_applied=u,
        table_encoder=encoder is not None,
    )
