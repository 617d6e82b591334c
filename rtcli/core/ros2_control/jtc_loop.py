"""The simulated robot under ros2_control's joint_trajectory_controller (JTC) instead of
rtcli's board: what an exported goal will do before it runs on the real robot.

Each update, every `period` ns of the controller_manager's clock:

1. the hardware interface reads the encoders and the rotation motor's tacho and hands
   each joint one position and one velocity (`JointMapping`: the turntable the motor's
   encoder and tacho referred to the table, or the table's encoder; the arm its scale, its
   velocity the scale's backward difference over the period);
2. the controller samples the goal (`jtc_sampling`): the desired state at the
   trajectory's time, the feed-forward effort a period ahead, and forms per joint
   effort = effort_ff + p e + d ė (its PID with i = 0, ff_velocity_scale 0);
3. the hardware interface turns the efforts into motor voltages (`JointMapping.voltage`:
   the voltage itself, or what an ideal current amplifier applies) within the amplifiers'
   limits, and they act after the computation delay, as on the board
   (`rtcli.core.control.sample_hold`; a delay longer than the period acts one period late).

The run is recorded as rtcli's runs are (`RunResult`, at the controller's update times):
the errors e = q_d − y of [φm, φ, x] against the schedule sampled by the same splines,
the rates as the board forms them, the true errors beside. A JTC's gains are fixed: what
it learns, it learns between runs (`rtcli.core.ros2_control.learning`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rtcli.core.arrays import Array, Nanoseconds
from rtcli.core.control.closed_loop import Progress
from rtcli.core.control.replay import ReplaySettings, check_settings, loop_inputs, plant_of
from rtcli.core.control.run_result import RunResult, Stop, StopCode, divergence_of
from rtcli.core.control.sample_hold import exponential_sample, held_steps
from rtcli.core.control.schedule import Schedule
from rtcli.core.control.sensors import nearest_step
from rtcli.core.errors import InvalidInputError
from rtcli.core.profile import Profile
from rtcli.core.ros2_control.goal import Goal, goal_of
from rtcli.core.ros2_control.joint_mapping import JointGains, JointMapping, TurntableState
from rtcli.core.ros2_control.jtc_sampling import (
    NS,
    Sampled,
    period_ns,
    sample_goal,
    update_times,
)

MAX_UPDATE_RATE = 10_000
"""The fastest controller_manager rate a replay simulates, Hz."""


def default_update_rate(profile: Profile) -> int:
    """The controller_manager's rate nearest the board's, not slower: ceil(1 / Ts), Hz."""
    return math.ceil(1.0 / profile.controller.sample_time - 1e-9)


@dataclass(frozen=True)
class JtcSettings:
    """The JTC a replay runs under: the joint mapping (effort unit, turntable state) and
    the controller_manager's update rate (Hz; None: `default_update_rate`)."""

    mapping: JointMapping
    update_rate: int | None = None

    def rate(self, profile: Profile) -> int:
        """The update rate, Hz."""
        return default_update_rate(profile) if self.update_rate is None else self.update_rate


def check_jtc(profile: Profile, settings: ReplaySettings, jtc: JtcSettings) -> None:
    """Refuse what a JTC cannot do: adapt on-line, run without the feed-forward it is
    given, or run at a rate outside 1 .. MAX_UPDATE_RATE Hz."""
    if settings.adaptive:
        raise InvalidInputError(
            "--adaptive runs rtcli's own controller; a joint_trajectory_controller's gains "
            "are fixed within a run",
            hint="learn between runs instead: rtcli replay --controller jtc --generations N",
        )
    rate = jtc.rate(profile)
    if not 1 <= rate <= MAX_UPDATE_RATE:
        raise InvalidInputError(
            f"--update-rate {rate}: expected an integer from 1 to {MAX_UPDATE_RATE:,} Hz"
        )


@dataclass(frozen=True, eq=False)
class _Plan:
    """What a JTC run samples before it starts: its update times (M,) ns, the goal at
    them (`now`: the PID's desired joints) and a period on (`ahead`: the feed-forward
    effort), and the schedule's [φm, φ, x] at them (q_d, dq_d (M, 3): the run's errors
    are recorded against these, by the same splines)."""

    times: Nanoseconds
    now: Sampled
    ahead: Sampled
    q_d: Array
    dq_d: Array


def _plan(goal: Goal, schedule: Schedule, period: int) -> _Plan:
    times = update_times(int(goal.time_from_start[-1]), period)
    points = goal.time_from_start
    values = (goal.positions, goal.velocities, goal.accelerations, goal.effort)
    schedule_times = np.round(schedule.t * NS).astype(np.int64)
    desired = sample_goal(times, schedule_times, schedule.q_d, schedule.dq_d, schedule.ddq_d,
                          np.zeros((schedule.samples, 1)))  # fmt: skip
    return _Plan(
        times=times,
        now=sample_goal(times, points, *values),
        ahead=sample_goal(times + period, points, *values),
        q_d=desired.positions,
        dq_d=desired.velocities,
    )


def _joint_states(
    mapping: JointMapping, y: list[float], tacho: float, previous: list[float] | None, dt: float
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The joints' (positions, velocities) the hardware interface reports from the
    encoders' readings y of [φm, φ, x] and the tacho (rad/s): the turntable's from the
    motor (referred to the table) or the table's encoder, the arm's scale; a rate without
    a tacho the backward difference over dt (0 at the first update)."""
    ratio = float(mapping.motor_per_joint[0])
    if mapping.turntable_state is TurntableState.MOTOR:
        table, table_rate = y[0] / ratio, tacho / ratio
    else:
        table = y[1]
        table_rate = 0.0 if previous is None else (y[1] - previous[1]) / dt
    arm_rate = 0.0 if previous is None else (y[2] - previous[2]) / dt
    return (table, y[2]), (table_rate, arm_rate)


def _voltages(
    mapping: JointMapping, plan: _Plan, k: int, gains: tuple[list[float], list[float]],
    joints: tuple[tuple[float, float], tuple[float, float]], motor_rates: tuple[float, float],
) -> tuple[Array, Array]:  # fmt: skip
    """(The command, its feed-forward part) in volts at update k: per joint effort =
    effort_ff + p e + d ė, turned into the voltage an ideal amplifier of the effort's kind
    applies (a current amplifier cancels the back-EMF at the motor's speed while the
    command acts, a period on: today's speed and the path's change over the period)."""
    (p, d), (position, velocity) = gains, joints
    effort_ff = plan.ahead.effort[k].tolist()
    effort = [
        effort_ff[j]
        + p[j] * (float(plan.now.positions[k, j]) - position[j])
        + d[j] * (float(plan.now.velocities[k, j]) - velocity[j])
        for j in range(2)
    ]
    change = (plan.ahead.velocities[k] - plan.now.velocities[k]) * mapping.motor_per_joint
    rates = np.array(motor_rates) + change
    return mapping.voltage(np.array(effort), rates), mapping.voltage(np.array(effort_ff), rates)


def replay_jtc(
    profile: Profile,
    schedule: Schedule,
    settings: ReplaySettings,
    jtc: JtcSettings,
    progress: Progress | None = None,
    goal: Goal | None = None,
    gains: JointGains | None = None,
) -> RunResult:
    """Replay a goal under a JTC on the chosen plant, starting at rest on the path's first
    point (`settings` as `replay` takes them: load, plant, seed, sensors, delay; not
    adaptive). The goal is the schedule's (`goal_of`) unless given, the gains the
    schedule's parameters' (`JointMapping.gains`) unless given (a controller's parameter
    file's); the errors of [φm, φ, x] are recorded against the schedule."""
    check_settings(profile, settings)
    check_jtc(profile, settings, jtc)
    plant = plant_of(profile, settings.plant, settings.load)
    inputs = loop_inputs(profile, schedule, settings, plant)
    mapping = jtc.mapping
    period = period_ns(jtc.rate(profile))
    dt = period / NS
    plan = _plan(goal_of(schedule, mapping) if goal is None else goal, schedule, period)
    M = plan.times.shape[0]
    gains = mapping.gains(schedule.parameters) if gains is None else gains
    pid = (gains.p.tolist(), gains.d.tolist())
    x = schedule.q_d[:, 2]
    x_lo = max(float(x.min()) - 0.02, float(inputs.bounds.x_min))
    x_hi = min(float(x.max()) + 0.02, float(inputs.bounds.x_max))
    delay = min(settings.delay(profile), dt)
    step = exponential_sample(plant, held_steps(plant, x_lo, x_hi, dt, delay))
    n, measured = plant.n, list(plant.measured)
    columns = [plant.model.input_matrix[:, a].tolist() for a in (0, 1)]
    resolution = inputs.sensors.resolution.tolist()
    noise = (inputs.sensors.tacho_noise[0]
             * np.random.default_rng(settings.seed).standard_normal(M)).tolist()  # fmt: skip
    limits, bounds = plant.motors.voltage_limit, inputs.bounds
    max_error = bounds.max_error.tolist()
    rows: dict[str, list[list[float]]] = {k: [] for k in (
        "q", "y", "e", "de", "dy", "e_true", "de_true", "ff", "fb", "cmd", "applied")}  # fmt: skip
    z = inputs.initial_state.astype(np.float64).copy()
    previous_u = np.zeros(2)
    previous_y: list[float] | None = None
    previous_e: list[float] | None = None
    stop = Stop(M)
    for k in range(M):
        state = z.tolist()
        q_now = [state[i] for i in measured]
        dq_now = [state[n + i] for i in measured]
        if not all(math.isfinite(v) for v in state):
            stop = Stop(k, StopCode.NON_FINITE_STATE, 0)
            break
        speeds = [sum(c * v for c, v in zip(column, state[n : 2 * n], strict=True))
                  for column in columns]  # fmt: skip
        tacho = speeds[0] + noise[k]
        y = [nearest_step(q, r) for q, r in zip(q_now, resolution, strict=True)]
        qd_k, dqd_k = plan.q_d[k].tolist(), plan.dq_d[k].tolist()
        e = [a - b for a, b in zip(qd_k, y, strict=True)]
        de = [0.0] * 3 if previous_e is None else [
            (a - b) / dt for a, b in zip(e, previous_e, strict=True)]  # fmt: skip
        de[0] = dqd_k[0] - tacho
        previous_e = e
        problem = _state_problem(k, q_now, e, bounds.x_min, bounds.x_max, max_error)
        if problem is not None:
            stop = problem
            break
        joints = _joint_states(mapping, y, tacho, previous_y, dt)
        previous_y = y
        command, feedforward = _voltages(mapping, plan, k, pid, joints, (speeds[0], speeds[1]))
        if not np.isfinite(command).all():
            stop = Stop(
                k, StopCode.NON_FINITE_VOLTAGE, int(np.flatnonzero(~np.isfinite(command))[0])
            )
            break
        applied = np.clip(command, -limits, limits)
        for name, row in (("q", q_now), ("y", y), ("e", e), ("de", de),
                          ("dy", [a - b for a, b in zip(dqd_k, de, strict=True)]),
                          ("e_true", [a - b for a, b in zip(qd_k, q_now, strict=True)]),
                          ("de_true", [a - b for a, b in zip(dqd_k, dq_now, strict=True)]),
                          ("ff", feedforward.tolist()), ("fb", (command - feedforward).tolist()),
                          ("cmd", command.tolist()), ("applied", applied.tolist())):  # fmt: skip
            rows[name].append(row)
        z = step(z, previous_u, applied)
        previous_u = applied
        if progress is not None and (k % 64 == 0 or k == M - 1):
            progress(k + 1, M)
    return _result(schedule, plan.times, stop, rows, inputs.bounds, limits, plan.q_d)


def _state_problem(
    k: int, q_now: list[float], e: list[float], x_min: float, x_max: float,
    max_error: list[float],
) -> Stop | None:  # fmt: skip
    """The stops of rtcli's loop (the carriage beyond the stroke, an error beyond its
    bound: where a JTC's trajectory tolerances, set to these bounds, abort the goal)."""
    if not x_min <= q_now[2] <= x_max:
        return Stop(k, StopCode.OUT_OF_STROKE, 2, q_now[2])
    for i in (1, 2, 0):
        if abs(e[i]) > max_error[i]:
            return Stop(k, StopCode.ERROR_BOUND, i, e[i])
    return None


def _result(
    schedule: Schedule, times: Nanoseconds, stop: Stop, rows: dict[str, list[list[float]]],
    bounds: object, limits: Array, q_d: Array,
) -> RunResult:  # fmt: skip
    from rtcli.core.control.run_result import Bounds

    assert isinstance(bounds, Bounds)
    done = len(rows["q"])
    width = {"ff": 2, "fb": 2, "cmd": 2, "applied": 2}
    o = {k: np.array(v, dtype=np.float64).reshape(done, width.get(k, 3)) for k, v in rows.items()}
    t = times.astype(np.float64) / NS
    initial = schedule.parameters.astype(np.float64)
    return RunResult(
        t=t[:done].copy(),
        q_true=o["q"],
        q_measured=o["y"],
        dq_measured=o["dy"],
        e=o["e"],
        de=o["de"],
        e_true=o["e_true"],
        de_true=o["de_true"],
        u_feedforward=o["ff"],
        u_feedback=o["fb"],
        u_command=o["cmd"],
        u_applied=o["applied"],
        saturated=o["applied"] != o["cmd"],
        update_times=np.zeros(1),
        parameter_history=initial[None, :].copy(),
        final_parameters=initial.copy(),
        schedule=schedule,
        regressors=None,
        stop=stop,
        divergence=divergence_of(stop, t, bounds, limits, None),
        q_desired=q_d[:done].copy(),
    )
