"""A stand-in for the real robot under ros2_control, so that the whole loop of export →
run → record → learn runs here: the exported goal played on rtcli's plant by the
simulated joint_trajectory_controller (`jtc_loop`), recorded as `ros2 bag record` would
record the robot (`Recording`): /joint_states as its hardware interface reports them (the
joints' state interfaces and the efforts applied), the table's own encoder beside them,
the controller's states, the goal as it arrived.

And the way back: which of a schedule's goals a recording ran (`mapping_of`), and what
the law learns from it (`learn_from_recording`).
"""

from __future__ import annotations

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.control.closed_loop import Progress
from rtcli.core.control.replay import ReplaySettings
from rtcli.core.control.run_result import RunResult
from rtcli.core.control.schedule import Schedule
from rtcli.core.errors import InvalidInputError
from rtcli.core.profile import Profile
from rtcli.core.ros2_control.goal import ControllerStates, Goal, Recording, goal_of
from rtcli.core.ros2_control.joint_mapping import (
    EffortUnit,
    JointGains,
    JointMapping,
    TurntableState,
)
from rtcli.core.ros2_control.jtc_loop import JtcSettings, replay_jtc
from rtcli.core.ros2_control.jtc_sampling import NS, sample_goal
from rtcli.core.ros2_control.learning import Lesson, learn
from rtcli.core.ros2_control.recorded_run import recorded_run

START = 1_766_000_000 * NS
"""The stand-in's clock at the goal's first update (ns since the epoch: a fixed instant,
so that the same run records the same bytes)."""
ARRIVAL = 2_000_000
"""How long before the first update the goal arrives, ns."""


def recording_of(
    run: RunResult, goal: Goal, mapping: JointMapping, period: int, start: int = START
) -> Recording:
    """What `ros2 bag record` keeps of a JTC run (`replay_jtc`'s result at period ns a
    tick): joint states, the table's encoder, the controller's states, the goal."""
    y, dy = run.q_measured, run.dq_measured
    n = mapping.motor_per_joint
    dt = period / NS
    times = np.arange(run.samples, dtype=np.int64) * period
    arm_rate = np.concatenate([[0.0], np.diff(y[:, 2]) / dt])
    if mapping.turntable_state is TurntableState.MOTOR:
        table, table_rate = y[:, 0] / n[0], dy[:, 0] / n[0]
    else:
        table = y[:, 1]
        table_rate = np.concatenate([[0.0], np.diff(y[:, 1]) / dt])
    position = np.column_stack([table, y[:, 2]])
    velocity = np.column_stack([table_rate, arm_rate])
    motor_rates = velocity * n
    effort = mapping.efforts(run.u_applied, motor_rates)
    reference = sample_goal(times, goal.time_from_start, goal.positions, goal.velocities,
                            goal.accelerations, goal.effort)  # fmt: skip
    stamps = start + times
    states = ControllerStates(
        stamps=stamps.copy(),
        reference_time=times.copy(),
        reference=reference.positions,
        feedback=position.copy(),
        error=reference.positions - position,
        output=mapping.efforts(run.u_command, motor_rates),
    )
    return Recording(
        joint_names=goal.joint_names,
        stamps=stamps,
        position=position,
        velocity=velocity,
        effort=effort,
        table_encoder=y[:, 1].copy(),
        goal=goal,
        goal_time=start - ARRIVAL,
        controller_states=states,
        custom_data={"rtcli.goal": goal.identifier()},
    )


def play(
    profile: Profile,
    schedule: Schedule,
    settings: ReplaySettings,
    jtc: JtcSettings,
    goal: Goal,
    gains: JointGains,
    progress: Progress | None = None,
) -> tuple[RunResult, Recording]:
    """The stand-in robot plays an exported goal with its controller's gains; `schedule`
    places the robot on the path's first point and keeps the run's books (the goal's own
    schedule, or one made of the goal, `schedule_of_goal`)."""
    run = replay_jtc(profile, schedule, settings, jtc, progress, goal=goal, gains=gains)
    from rtcli.core.ros2_control.jtc_sampling import period_ns

    return run, recording_of(run, goal, jtc.mapping, period_ns(jtc.rate(profile)))


def schedule_of_goal(goal: Goal, mapping: JointMapping, parameters: Array) -> Schedule:
    """A schedule that places the robot where a goal starts and keeps the books of its run:
    [φm, φ, x] of the goal's joints (the table at the turntable joint's angle, rigid), the
    efforts as voltages at the path's motor rates."""
    n = mapping.motor_per_joint
    t = goal.time_from_start / NS

    def coordinates(joints: Array) -> Array:
        table = joints[:, 0]
        return np.column_stack([table * n[0], table, joints[:, 1]])

    rates = goal.velocities * n
    voltage = np.array([mapping.voltage(f, r) for f, r in zip(goal.effort, rates, strict=True)])
    return Schedule(
        t=t,
        q_d=coordinates(goal.positions),
        dq_d=coordinates(goal.velocities),
        ddq_d=coordinates(goal.accelerations),
        u_stored=voltage.reshape(-1, 2),
        parameters=parameters,
    )


def mapping_of(
    profile: Profile, schedule: Schedule, identifier: str, joint_names: tuple[str, str]
) -> JointMapping:
    """The joint mapping whose goal of `schedule` has `identifier`: the recording ran this
    schedule's goal exported so (effort unit, turntable state), or InvalidInputError."""
    for effort in EffortUnit:
        for state in TurntableState:
            mapping = JointMapping.of(profile, effort, state, joint_names)
            if goal_of(schedule, mapping).identifier() == identifier:
                return mapping
    raise InvalidInputError(
        f"the recording ran goal {identifier}, which is none of this file's (its goals, "
        "exported with any effort unit and turntable state, have other identifiers)",
        hint="give the voltages or run file that rtcli export was given for this goal",
    )


def learn_from_recording(
    profile: Profile,
    schedule: Schedule,
    recording: Recording,
    mapping: JointMapping,
    settings: ReplaySettings,
) -> Lesson:
    """What the law learns from a recording of `schedule`'s goal (`learning.learn`)."""
    run = recorded_run(recording, schedule, mapping)
    return learn(profile, schedule, run.t, run.e, run.de, settings)
