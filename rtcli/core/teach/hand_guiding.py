"""Teach mode: an operator leads the arm by its force sensor; the robot follows by admittance.

One sample (Ts) of the session, in this order:

1. The hand. It holds the handle like a spring and damper (stiffness K_h, damping B_h)
   between where the handle is, P(q), and where the hand means it to be, P(p_h): a
   horizontal force F = K_h (P(p_h + c) − P(q)) + B_h (Ṗ(p_h) − Ṗ(q)), at most F_max,
   plus a constant vertical push. P(φ, x) = (x + l)(cos φ, sin φ) is the handle in the
   horizontal plane (l: the arm's tip offset). The intent p_h moves from point to point
   in (φ, x) along skew-sine motions at the hand's peak speed; at each point the hand
   dwells, and corrects the rest of the error like a human does (c grows by
   (p_i − q)/T_fine while dwelling). Or the force is a recorded profile (open loop).
2. The sensor (`rtcli.core.teach.force_sensor`): bridge voltages, tare during the first
   `tare_time` (nobody touches), wrench by C⁺, weight compensation, low-pass filter.
3. The admittance: the horizontal force through a dead zone; per axis M a + D v = F with
   the turntable driven by r F_tangential, the arm by F_radial, integrated exactly over a
   sample; then clamped to the design limits (acceleration, velocity, braking distance to
   the stroke ends and angle limits, position) and every clamp recorded. With no force
   the command stops below a standstill speed, so a released arm comes to rest exactly.
4. The position loops: the replay's PD on e = q_c − q of [φm, φ, x] (the profile's gains,
   the same encoders and tacho) plus the commanded motion's feedforward on the control
   model's parameters (back-EMF, viscous friction, inertia: `computed_torque.model_parameters`)
   and the turntable's inertia J2(x) φ̈_c.
5. The plant (the replay's simulation model) over one sample with the voltages held and
   the hand's force acting on the turntable (r F_t) and the carriage (F_r).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Array
from rtcli.core.control.computed_torque import control_model, model_parameters
from rtcli.core.control.parameters import FEEDBACK_GAINS
from rtcli.core.control.regressors import paper_effort
from rtcli.core.control.replay import plant_of, sensors_of
from rtcli.core.control.sensors import read_sensors
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_SAMPLES, check_samples
from rtcli.core.mechanics.plant import Motors, Plant, StepTables, etd2_step, step_tables
from rtcli.core.mechanics.robot_model import rigid_positions, turntable_inertia
from rtcli.core.paths.path_limits import PathLimits, path_limits
from rtcli.core.paths.skew_sine import cycloid
from rtcli.core.paths.skew_sine_spec import StartPosition
from rtcli.core.profile import ForceSensor, Profile, check_force_sensor
from rtcli.core.quantity import ANY, NON_NEGATIVE, quantity
from rtcli.core.teach.force_sensor import (
    applied_wrench,
    bridge_voltages,
    dead_zone,
    estimate_wrench,
    low_pass_gain,
    tare,
    wrench_size,
)

STANDSTILL = np.array([1e-3, 1e-3])
"""|v| (rad/s, m/s) below which the command stops when no force acts."""

MIN_MOVE_TIME = 0.5
"""Shortest move of the hand between two points, s."""

TARE_MARGIN = 0.1
"""s between the end of the tare and the hand's first touch."""
TIME_TOLERANCE = 1e-9
"""s: times that differ by less are the same time (a sum of two durations of a file is off
by its last bits: a rest_before of 0.3 s is the tare's 0.2 s and the margin's 0.1 s)."""


# --------------------------------------------------------------------------- the script


@dataclass(frozen=True, kw_only=True)
class Point:
    """A point the operator leads the arm through: turntable angle (rad), arm position (m),
    dwell there (s; None: the script's)."""

    turntable: float = quantity("rad", ANY)
    arm: float = quantity("m", ANY)
    dwell: float | None = quantity("s", NON_NEGATIVE, default=None)


@dataclass(frozen=True, kw_only=True)
class Tolerance:
    """How close the taught path must pass each point: turntable (rad), arm (m)."""

    turntable: float = quantity("rad", default=0.001)
    arm: float = quantity("m", default=0.001)


@dataclass(frozen=True, kw_only=True)
class Hand:
    """The operator's hand: how firmly (stiffness N/m, damping N s/m) and how fast (peak
    speed of the intended motion, m/s) it pulls toward the next point, the largest
    horizontal force it applies (N), how quickly it corrects the last error at a point
    (s), and its constant vertical push (N, + up; the guiding ignores it)."""

    stiffness: float = quantity("N/m", default=1500.0)
    damping: float = quantity("N s/m", NON_NEGATIVE, default=50.0)
    speed: float = quantity("m/s", default=0.25)
    max_force: float = quantity("N", default=40.0)
    fine_positioning: float = quantity("s", default=0.25)
    vertical_force: float = quantity("N", ANY, default=0.0)


@dataclass(frozen=True, kw_only=True)
class RecordedForce:
    """A recorded force profile instead of the hand model: rows [t (s), F radial, F
    tangential, F vertical (N)] in the sensor frame, linear in between, 0 outside."""

    samples: tuple[tuple[float, ...], ...]


@dataclass(frozen=True, kw_only=True)
class OperatorScript:
    """A teach session: the arm starts at `start`; nobody touches the handle for
    `rest_before` (s; the sensor is tared meanwhile); the hand leads the arm through
    `points`, dwelling `dwell` (s) at each unless a point says otherwise, then lets go;
    the recording ends `rest_after` (s) later. `recorded_force` replaces the hand."""

    description: str = ""
    start: StartPosition
    points: tuple[Point, ...] = ()
    dwell: float = quantity("s", NON_NEGATIVE, default=1.0)
    rest_before: float = quantity("s", default=0.5)
    rest_after: float = quantity("s", NON_NEGATIVE, default=0.5)
    hand: Hand = Hand()
    tolerance: Tolerance = Tolerance()
    recorded_force: RecordedForce | None = None


def script_problems(
    script: OperatorScript, limits: PathLimits, sensor: ForceSensor
) -> list[tuple[str, str]]:
    """What keeps `script` from being run on a robot with `limits` and `sensor`, as (key
    path, message): points outside the stroke or the angle limits (less the guiding's
    margin), no points and no force profile, a malformed force profile, a rest too short
    for the tare."""
    problems: list[tuple[str, str]] = []
    margin = sensor.admittance.position_margin
    named = [("start", script.start.turntable, script.start.arm)] + [
        (f"points[{i}]", p.turntable, p.arm) for i, p in enumerate(script.points)
    ]
    for key, phi, x in named:
        for axis, value, ax, unit in (
            ("turntable", phi, limits.turntable, "rad"),
            ("arm", x, limits.arm, "m"),
        ):
            lo, hi = ax.position_min + margin, ax.position_max - margin
            if not lo <= value <= hi:
                problems.append(
                    (f"{key}.{axis}", f"{value:g} {unit}: expected {lo:g} to {hi:g} {unit}")
                )
    need = sensor.tare_time + TARE_MARGIN
    if script.rest_before < need - TIME_TOLERANCE:  # 0.2 + 0.1 is 0.30000000000000004
        problems.append(
            (
                "rest_before",
                f"{script.rest_before:g} s: expected at least {need:g} s (the sensor's "
                f"tare_time {sensor.tare_time:g} s while nobody touches, plus {TARE_MARGIN:g} s)",
            )
        )
    rec = script.recorded_force
    if rec is None and not script.points:
        problems.append(("points", "empty: give the points to lead the arm through"))
    if rec is not None:
        if script.points:
            problems.append(("recorded_force", "give either points (the hand model) or this"))
        rows = rec.samples
        if len(rows) < 2 or any(len(r) != 4 for r in rows):
            problems.append(
                ("recorded_force.samples", "expected 2 or more rows [t, F_r, F_t, F_z]")
            )
        else:
            t = np.array([r[0] for r in rows])
            if not np.all(np.diff(t) > 0.0):
                problems.append(("recorded_force.samples", "times must increase strictly"))
            if t[0] < script.rest_before:
                problems.append(
                    (
                        "recorded_force.samples[0]",
                        f"t = {t[0]:g} s: the hand may touch from rest_before "
                        f"{script.rest_before:g} s on",
                    )
                )
    return problems


# --------------------------------------------------------------------------- the intent


@dataclass(frozen=True)
class HandPlan:
    """The hand's intent: per move j (J moves) its start time, duration, from and to (J, 2)
    [rad, m]; per point its dwell window (J, 2) s; the touch and release times, s; the
    session's duration, s."""

    move_start: Array
    move_time: Array
    origin: Array
    target: Array
    dwell: Array
    touch: float
    release: float
    duration: float

    def intent(self, t: float) -> tuple[Array, Array, int, bool]:
        """(p_h (2,), ṗ_h (2,), index of the current point, dwelling?) at time t."""
        j = int(np.searchsorted(self.move_start, t, side="right")) - 1
        if j < 0:
            return self.origin[0].copy(), np.zeros(2), 0, False
        tau = t - float(self.move_start[j])
        d = cycloid(tau, self.target[j] - self.origin[j], float(self.move_time[j]))
        dwelling = tau >= float(self.move_time[j])
        return self.origin[j] + d[0], d[1], j, bool(dwelling)


def plan_hand(script: OperatorScript, profile: Profile) -> HandPlan:
    """The hand's moves: each from the previous point to the next at the hand's speed."""
    pts = np.array([[p.turntable, p.arm] for p in script.points])
    start = np.array([script.start.turntable, script.start.arm])
    origin = np.vstack([start, pts[:-1]])
    delta = pts - origin
    radius = 0.5 * (origin[:, 1] + pts[:, 1]) + profile.arm.tip_offset
    length = np.hypot(delta[:, 1], radius * delta[:, 0])
    move_time = np.maximum(2.0 * length / script.hand.speed, MIN_MOVE_TIME)
    dwells = np.array([script.dwell if p.dwell is None else p.dwell for p in script.points])
    spans = move_time + dwells
    move_start = script.rest_before + np.concatenate([[0.0], np.cumsum(spans)[:-1]])
    dwell = np.column_stack([move_start + move_time, move_start + spans])
    release = float(move_start[-1] + spans[-1])
    return HandPlan(
        move_start, move_time, origin, pts, dwell, script.rest_before, release,
        release + script.rest_after,
    )  # fmt: skip


def handle_position(phi: float, x: float, tip: float) -> Array:
    """P (2,): the handle in the horizontal plane, m."""
    r = x + tip
    return np.array([r * math.cos(phi), r * math.sin(phi)])


def handle_velocity(phi: float, x: float, dphi: float, dx: float, tip: float) -> Array:
    """Ṗ (2,), m/s."""
    r = x + tip
    c, s = math.cos(phi), math.sin(phi)
    return np.array([dx * c - r * s * dphi, dx * s + r * c * dphi])


def hand_force(hand: Hand, tip: float, p_h: Array, v_h: Array, q: Array, dq: Array) -> Array:
    """The hand's force (3,) in the sensor frame [radial, tangential, vertical], N, from its
    intent p_h, ṗ_h and the handle's state q, q̇ (2,) [φ, x]."""
    phi, x = float(q[0]), float(q[1])
    spring = handle_position(float(p_h[0]), float(p_h[1]), tip) - handle_position(phi, x, tip)
    rate = handle_velocity(float(p_h[0]), float(p_h[1]), float(v_h[0]), float(v_h[1]), tip)
    rate = rate - handle_velocity(phi, x, float(dq[0]), float(dq[1]), tip)
    f = hand.stiffness * spring + hand.damping * rate
    size = math.hypot(float(f[0]), float(f[1]))
    if size > hand.max_force:
        f = f * (hand.max_force / size)
    c, s = math.cos(phi), math.sin(phi)
    return np.array([f[0] * c + f[1] * s, -f[0] * s + f[1] * c, hand.vertical_force])


def recorded_force_at(rec: RecordedForce, t: Array) -> Array:
    """The recorded force (N, 3) at times t (N,), 0 outside the recording."""
    rows = np.array(rec.samples, dtype=np.float64)
    out = np.zeros((t.shape[0], 3))
    inside = (t >= rows[0, 0]) & (t <= rows[-1, 0])
    for i in range(3):
        out[inside, i] = np.interp(t[inside], rows[:, 0], rows[:, i + 1])
    return out


# --------------------------------------------------------------------------- admittance


@dataclass(frozen=True)
class GuidingLimits:
    """The command's bounds per axis [turntable, arm]: position range (2,) each, velocity
    and acceleration (2,)."""

    lower: Array
    upper: Array
    velocity: Array
    acceleration: Array


def guiding_limits(profile: Profile, sensor: ForceSensor) -> GuidingLimits:
    """The design limits, less the admittance's margins."""
    lim = path_limits(profile)
    a = sensor.admittance
    axes = (lim.turntable, lim.arm)
    return GuidingLimits(
        lower=np.array([ax.position_min + a.position_margin for ax in axes]),
        upper=np.array([ax.position_max - a.position_margin for ax in axes]),
        velocity=a.limit_fraction * np.array([ax.velocity for ax in axes]),
        acceleration=a.limit_fraction * np.array([ax.acceleration for ax in axes]),
    )


def admittance_step(
    mass: Array,
    damping: Array,
    drive: Array,
    p: Array,
    v: Array,
    limits: GuidingLimits,
    ts: float,
) -> tuple[Array, Array, Array, NDArray[np.bool_]]:
    """One sample of M a + D v = drive per axis (2,), then the limits.

    Returns the next position and velocity, the sample's (constant) acceleration, and
    which axes were clamped. drive = 0 with v = 0 leaves the command exactly where it is.
    """
    decay = np.exp(-damping * ts / mass)
    v_free = decay * v + (1.0 - decay) * drive / damping
    a_max, v_max = limits.acceleration, limits.velocity
    v_new = np.clip(v_free, v - a_max * ts, v + a_max * ts)
    v_new = np.clip(v_new, -v_max, v_max)
    # braking distance: from v_new, decelerating at a_max sample by sample, the axis must
    # still stop before its limit: v_new²/(2 a) ≤ room left after this sample's step
    room_up = np.maximum(limits.upper - p - 0.5 * v * ts, 0.0)
    room_down = np.maximum(p - limits.lower + 0.5 * v * ts, 0.0)
    half = 0.5 * ts
    v_new = np.minimum(v_new, a_max * (np.sqrt(half**2 + 2.0 * room_up / a_max) - half))
    v_new = np.maximum(v_new, -a_max * (np.sqrt(half**2 + 2.0 * room_down / a_max) - half))
    stopped = (drive == 0.0) & (np.abs(v_new) < STANDSTILL)
    v_new = np.where(stopped, 0.0, v_new)
    p_new = p + 0.5 * (v + v_new) * ts
    beyond = (p_new > limits.upper) | (p_new < limits.lower)
    p_new = np.clip(p_new, limits.lower, limits.upper)
    v_new = np.where(beyond, 0.0, v_new)
    clamped = (np.abs(v_new - v_free) > 1e-12) & ~stopped | beyond
    return p_new, v_new, (v_new - v) / ts, clamped


# --------------------------------------------------------------------------- the session


@dataclass(frozen=True)
class TeachRecord:
    """A simulated teach session sampled at t (N,) s:

    bridges (N, 6) V; wrench (N, 6) the estimated, filtered wrench of the hand [F (N),
    M (N m); M = 0 for a forces-only sensor]; applied (N, 3) the hand's true force in the
    sensor frame; q_measured, dq_measured (N, 3) encoder readings of [φm, φ, x];
    q_command, dq_command, ddq_command (N, 2) the admittance's output [φ, x]; clamped
    (N, 2) where a limit clamped the command; offset (6,) the tared offsets, V; touch,
    release: when the hand took and let go the handle, s; motion_end: the first sample
    after which the command stays at rest; points (P, 2) the operator's points.
    """

    t: Array
    bridges: Array
    wrench: Array
    applied: Array
    q_measured: Array
    dq_measured: Array
    q_command: Array
    dq_command: Array
    ddq_command: Array
    clamped: NDArray[np.bool_]
    offset: Array
    touch: float
    release: float
    motion_end: int
    points: Array


def session_samples(duration: float, ts: float) -> int:
    """Samples of a session of `duration` s: the end rounded up to a whole sample."""
    k = round(duration / ts)
    if abs(k * ts - duration) > 1e-9:
        k = math.ceil(duration / ts)
    return k + 1


@dataclass(frozen=True, eq=False)
class _Session:
    """What a teach session fixes before its first sample: the hand's plan (or the
    recorded force at each sample), the session's span and samples, the plant and its
    tables, the controller's parameters and the sensor's filter, the noise drawn."""

    plan: HandPlan | None
    recorded: Array | None
    touch: float
    release: float
    points: Array
    t: Array
    plant: Plant
    tables: StepTables
    theta: Array
    start: Array
    noise: Array
    tacho: Array
    limits: GuidingLimits


def _session(
    profile: Profile, script: OperatorScript, sensor: ForceSensor, rng: np.random.Generator,
    max_samples: int,
) -> _Session:  # fmt: skip
    """The session of `script`, checked (the sensor, the script against the path's limits,
    its samples against `max_samples`) before anything is simulated."""
    check_force_sensor(sensor)
    limits = guiding_limits(profile, sensor)
    problems = script_problems(script, path_limits(profile), sensor)
    if problems:
        raise InvalidInputError("\n".join(f"{k}: {m}" for k, m in problems))
    ts = profile.controller.sample_time
    plan = plan_hand(script, profile) if script.recorded_force is None else None
    if plan is not None:
        duration, touch, release = plan.duration, plan.touch, plan.release
        points = plan.target
    else:
        assert script.recorded_force is not None
        rows = np.array(script.recorded_force.samples)
        touch, release = float(rows[0, 0]), float(rows[-1, 0])
        duration, points = release + script.rest_after, np.zeros((0, 2))
    check_samples(duration / ts + 1.0, "the teach session", ts, max_samples)
    N = session_samples(duration, ts)
    t = np.asarray(ts * np.arange(N), dtype=np.float64)
    recorded = (
        recorded_force_at(script.recorded_force, t) if script.recorded_force is not None else None
    )
    plant = plant_of(profile, "simulation", 0.0)
    tables = step_tables(plant, profile.arm.stroke_min - 0.01, profile.arm.stroke_max + 0.01, ts)
    start = np.array([script.start.turntable, script.start.arm])
    theta = model_parameters(control_model(profile), Motors.of(profile), float(start[1]), 1.0)
    theta[FEEDBACK_GAINS] = profile.controller.pd.as_array()
    noise = rng.standard_normal((N, 6))
    tacho = rng.standard_normal(N)
    return _Session(plan, recorded, touch, release, points, t, plant, tables, theta, start,
                    noise, tacho, limits)  # fmt: skip


def teach(
    profile: Profile,
    script: OperatorScript,
    sensor: ForceSensor,
    rng: np.random.Generator,
    max_samples: int = MAX_SAMPLES,
) -> TeachRecord:
    """Simulate the session of `script` on the replay's simulation plant (no payload);
    a session of more than `max_samples` samples is refused before it starts."""
    session = _session(profile, script, sensor, rng, max_samples)
    plan, recorded, t, plant, tables = (session.plan, session.recorded, session.t,
                                        session.plant, session.tables)  # fmt: skip
    touch, release, points, theta, start = (session.touch, session.release, session.points,
                                            session.theta, session.start)  # fmt: skip
    noise, tacho, limits = session.noise, session.tacho, session.limits
    ts = profile.controller.sample_time
    tip = profile.arm.tip_offset
    N = t.shape[0]
    n = plant.n
    im, it, ix = plant.measured
    gear = profile.rotation.gear_ratio
    motors = Motors.of(profile)
    sensors = sensors_of(profile)
    resolution = sensors.resolution.tolist()
    k_r = float(motors.resistance[0] / motors.torque_constant[0])
    adm = sensor.admittance
    mass = np.array([adm.turntable_inertia, adm.arm_mass])
    damp = np.array([adm.turntable_damping, adm.arm_damping])
    alpha = low_pass_gain(sensor, ts)
    k_w = wrench_size(sensor)
    n_tare = max(1, round(sensor.tare_time / ts))
    z = np.zeros(plant.state_size)
    z[:n] = rigid_positions(profile, plant.model.coordinates, float(start[0]), float(start[1]))

    out = {
        "bridges": np.zeros((N, 6)),
        "wrench": np.zeros((N, 6)),
        "applied": np.zeros((N, 3)),
        "q_measured": np.zeros((N, 3)),
        "dq_measured": np.zeros((N, 3)),
        "q_command": np.zeros((N, 2)),
        "dq_command": np.zeros((N, 2)),
        "ddq_command": np.zeros((N, 2)),
    }
    clamped = np.zeros((N, 2), dtype=bool)
    p_c, v_c, a_c = start.copy(), np.zeros(2), np.zeros(2)
    correction = np.zeros(2)
    offset = np.zeros(6)
    filtered = np.zeros(k_w)
    previous_e: list[float] | None = None
    motion_end = 0
    for k in range(N):
        tk = float(t[k])
        q3 = z[[im, it, ix]]
        dq3 = z[n : 2 * n][[im, it, ix]]
        # 1. the hand
        if recorded is not None:
            f_hand = recorded[k]
        elif plan is not None and plan.touch <= tk < plan.release:
            p_h, v_h, j, dwelling = plan.intent(tk)
            if dwelling:
                correction += ts * (plan.target[j] - q3[1:]) / script.hand.fine_positioning
            f_hand = hand_force(script.hand, tip, p_h + correction, v_h, q3[1:], dq3[1:])
        else:
            f_hand = np.zeros(3)
        # 2. the sensor
        w = applied_wrench(sensor, f_hand[None, :])
        v = bridge_voltages(sensor, w, t[k : k + 1], noise[k : k + 1])[0]
        out["bridges"][k], out["applied"][k] = v, f_hand
        if k < n_tare:
            if k == n_tare - 1:
                offset = tare(sensor, out["bridges"][:n_tare])
        else:
            estimate = estimate_wrench(sensor, v[None, :], offset)[0]
            filtered = filtered + alpha * (estimate - filtered)
        out["wrench"][k, :k_w] = filtered
        # 3. the admittance
        moving = dead_zone(filtered[:2], adm.threshold)
        radius = p_c[1] + tip
        drive = np.array([radius * moving[1], moving[0]])
        out["q_command"][k], out["dq_command"][k] = p_c, v_c
        p_next, v_next, a_c, clamped[k] = admittance_step(mass, damp, drive, p_c, v_c, limits, ts)
        out["ddq_command"][k] = a_c
        if np.any(v_next != 0.0) or np.any(v_c != 0.0):
            motion_end = k + 1
        # 4. the position loops (as the replay's controller reads its sensors)
        q_d = np.array([gear * p_c[0], p_c[0], p_c[1]])
        dq_d = np.array([gear * v_c[0], v_c[0], v_c[1]])
        ddq_d = np.array([gear * a_c[0], a_c[0], a_c[1]])
        motor_speed = float(dq3[0]) + float(sensors.tacho_noise[0]) * tacho[k]
        reading = read_sensors(
            resolution, q3.tolist(), q_d.tolist(), float(dq_d[0]), motor_speed, previous_e, ts
        )
        previous_e = reading.e
        e, de = np.array(reading.e), np.array(reading.de)
        out["q_measured"][k] = reading.y
        out["dq_measured"][k] = dq_d - de
        u = paper_effort(theta, q_d, dq_d, ddq_d, e, de)
        u[0] += k_r * turntable_inertia(profile, float(p_c[1]), 0.0) * a_c[0] / gear
        u = np.clip(u, -motors.voltage_limit, motors.voltage_limit)
        # 5. the plant, with the hand pushing on the handle
        load = np.zeros(n)
        load[it] = (float(q3[2]) + tip) * float(f_hand[1])
        load[ix] = float(f_hand[0])
        z = etd2_step(plant, tables, z, u, load)
        p_c, v_c = p_next, v_next
        if not np.all(np.isfinite(z)):
            raise InvalidInputError(f"the teach simulation diverged at t = {tk:.3f} s")

    return TeachRecord(
        t=t,
        clamped=clamped,
        offset=offset,
        touch=touch,
        release=release,
        motion_end=motion_end,
        points=points,
        **out,
    )
