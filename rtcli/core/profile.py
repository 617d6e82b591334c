"""The robot profile: one frozen description of the robot and its controller.

Every field is SI. `profiles/rt-robot.yaml` fills these types for the robot of the
paper, each value with its unit and its source in a comment. The lumped-parameter
models (`rtcli.core.mechanics.robot_model`) are built from nothing but this description.

Cross-field checks that the per-field bounds cannot express live in `profile_problems`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import (
    MAX_SAMPLE_TIME,
    MAX_UPDATE_EVERY,
    MIN_SAMPLE_TIME,
)
from rtcli.core.quantity import NON_NEGATIVE, Bounds, quantity

FRACTION = Bounds(gt=0.0, lt=1.0)


# --------------------------------------------------------------------------- the force sensor

BRIDGES = 6
"""Number of strain-gauge bridges (the fields bridge_1 … bridge_6 of the bridges topic)."""

MAX_CONDITION = 100.0
"""Largest admissible condition number of the calibration matrix, its columns scaled to
unit norm (so that N and N m columns compare): beyond it the bridges cannot tell the
wrench's components apart, and C⁺ amplifies the bridge noise more than a hundredfold."""


@dataclass(frozen=True, kw_only=True)
class Admittance:
    """Hand guiding: M a + D v = F per axis, on the force of the hand (after the sensor).

    Turntable: virtual inertia (kg m²) and damping (N m s/rad) driven by the tangential
    force × the sensor's radius; arm: virtual mass (kg) and damping (N s/m) driven by the
    radial force. The vertical force is ignored. A horizontal force below `threshold` (N)
    moves nothing (a dead zone: above it the force counts less the threshold). The guided
    motion keeps `limit_fraction` of the design velocity and acceleration limits and
    `position_margin` (m or rad) inside the stroke ends and angle limits.
    """

    turntable_inertia: float = quantity("kg m^2")
    turntable_damping: float = quantity("N m s/rad")
    arm_mass: float = quantity("kg")
    arm_damping: float = quantity("N s/m")
    threshold: float = quantity("N", NON_NEGATIVE)
    limit_fraction: float = quantity("1", Bounds(gt=0.0, le=1.0), default=0.9)
    position_margin: float = quantity("m", NON_NEGATIVE, default=0.002)


@dataclass(frozen=True, kw_only=True)
class ForceSensor:
    """The 3-D strain-gauge force sensor with its ADC, its handle and the guiding law.

    calibration: 6 rows (bridges) × 3 columns (Fx, Fy, Fz; V/N) or 6 columns (…, Mx, My,
    Mz; V/(N m)). offset: (6,) V; drift: (6,) V/s; noise: V RMS per bridge; adc_range:
    ±V; adc_resolution: V per LSB; filter_cutoff: Hz; tare_time: s; handle_mass: kg;
    handle_offset: (3,) m, its centre of mass in the sensor frame.
    """

    calibration: tuple[tuple[float, ...], ...]
    offset: tuple[float, ...]
    drift: tuple[float, ...]
    noise: float = quantity("V", NON_NEGATIVE)
    adc_range: float = quantity("V")
    adc_resolution: float = quantity("V", NON_NEGATIVE)
    filter_cutoff: float = quantity("Hz")
    tare_time: float = quantity("s")
    handle_mass: float = quantity("kg", NON_NEGATIVE)
    handle_offset: tuple[float, float, float]
    admittance: Admittance


def _column_condition(c: Array) -> float:
    norms = np.linalg.norm(c, axis=0)
    if np.any(norms == 0.0):
        return math.inf
    s = np.linalg.svd(c / norms, compute_uv=False)
    singular = s[-1] <= s[0] * max(c.shape) * np.finfo(np.float64).eps
    return math.inf if singular else float(s[0] / s[-1])


def force_sensor_problems(sensor: ForceSensor, prefix: str = "") -> list[tuple[str, str]]:
    """Cross-field problems as (key path, message): the calibration's shape and condition,
    the lengths of offset and drift, the ADC's resolution against its range."""
    key = (prefix + ".") if prefix else ""
    problems: list[tuple[str, str]] = []
    rows = sensor.calibration
    widths = sorted({len(r) for r in rows})
    if len(rows) != BRIDGES or len(widths) != 1 or widths[0] not in (3, 6):
        shape = f"{len(rows)} rows of {'/'.join(str(w) for w in widths) or 0} columns"
        problems.append(
            (
                f"{key}calibration",
                f"{shape}: expected a {BRIDGES} x 3 (forces) or {BRIDGES} x 6 (forces and "
                "moments) matrix, one row per bridge",
            )
        )
    else:
        kappa = _column_condition(np.array(rows, dtype=float))
        if not kappa <= MAX_CONDITION:
            what = "singular" if math.isinf(kappa) else f"ill-conditioned ({kappa:.3g})"
            problems.append(
                (
                    f"{key}calibration",
                    f"{what}: its condition number (columns scaled to unit norm) must be at "
                    f"most {MAX_CONDITION:g}; the bridges cannot tell the forces apart",
                )
            )
    for name in ("offset", "drift"):
        values = getattr(sensor, name)
        if len(values) != BRIDGES:
            problems.append((f"{key}{name}", f"{len(values)} values: expected {BRIDGES}, V"))
    if sensor.adc_resolution >= sensor.adc_range:
        problems.append(
            (
                f"{key}adc_resolution",
                f"{sensor.adc_resolution:g} V: expected below adc_range {sensor.adc_range:g} V",
            )
        )
    return problems


def check_force_sensor(sensor: ForceSensor, prefix: str = "force_sensor") -> None:
    """Raise InvalidInputError listing every problem of `sensor`."""
    problems = force_sensor_problems(sensor, prefix)
    if problems:
        raise InvalidInputError("\n".join(f"{k}: {m}" for k, m in problems))


DEFAULT_SENSOR = ForceSensor(
    calibration=(
        (0.0500, 0.0012, -0.0008),
        (-0.0490, 0.0010, 0.0015),
        (0.0009, 0.0510, -0.0011),
        (-0.0014, -0.0495, 0.0007),
        (0.0011, -0.0006, 0.0480),
        (-0.0007, 0.0013, -0.0505),
    ),
    offset=(0.120, -0.080, 0.050, 0.150, -0.110, 0.070),
    drift=(2.0e-5, -1.0e-5, 1.5e-5, -2.0e-5, 1.0e-5, 0.5e-5),
    noise=0.002,
    adc_range=10.0,
    adc_resolution=20.0 / 4096.0,
    filter_cutoff=10.0,
    tare_time=0.2,
    handle_mass=0.4,
    handle_offset=(0.06, 0.0, -0.02),
    admittance=Admittance(
        turntable_inertia=3.0,
        turntable_damping=30.0,
        arm_mass=10.0,
        arm_damping=100.0,
        threshold=1.0,
        limit_fraction=0.9,
        position_margin=0.002,
    ),
)
"""The sensor of the default profile (the numbers of its `force_sensor` block)."""


# --------------------------------------------------------------------------- the robot


@dataclass(frozen=True, kw_only=True)
class DCMotor:
    """A permanent-magnet DC motor with its amplifier: `L di/dt = u - R i - Ke w`, `tau = Kt i`."""

    resistance: float = quantity("ohm")
    inductance: float = quantity("H")
    torque_constant: float = quantity("N m/A")
    emf_constant: float = quantity("V s/rad")
    rotor_inertia: float = quantity("kg m^2")
    viscous_friction: float = quantity("N m s/rad", NON_NEGATIVE)
    coulomb_friction: float = quantity("N m", NON_NEGATIVE)
    voltage_limit: float = quantity("V")
    encoder_resolution: float = quantity("rad")
    tacho_noise: float = quantity("rad/s", NON_NEGATIVE)


@dataclass(frozen=True, kw_only=True)
class GearStage:
    """One stage of the turntable's gear train: speed ratio in/out, mesh stiffness and damping
    referred to the stage's output shaft, and the inertia of that output shaft with its wheels."""

    ratio: float = quantity("1", Bounds(ge=1.0))
    stiffness: float = quantity("N m/rad")
    damping: float = quantity("N m s/rad", NON_NEGATIVE)
    output_inertia: float = quantity("kg m^2")


@dataclass(frozen=True, kw_only=True)
class RotationAxis:
    """Motor, coupling, four-stage gear train, turntable (paper §2.2).

    Chain: motor φ0 -(coupling)- pinion φ1 -(stage 1)- φ3 -(stage 2)- φ5 -(stage 3)- φ7
    -(stage 4)- turntable γ. The output inertia of the last stage is the turntable's own
    inertia with everything fixed on it; the arm's moving part and the payload add J2(x).
    """

    motor: DCMotor
    coupling_stiffness: float = quantity("N m/rad")
    coupling_damping: float = quantity("N m s/rad", NON_NEGATIVE)
    pinion_inertia: float = quantity("kg m^2")
    stages: tuple[GearStage, ...]
    table_viscous_friction: float = quantity("N m s/rad", NON_NEGATIVE, default=0.0)
    table_coulomb_friction: float = quantity("N m", NON_NEGATIVE, default=0.0)
    encoder_resolution: float = quantity("rad", default=1e-5)
    angle_min: float = quantity("rad", Bounds(), default=-math.pi)
    angle_max: float = quantity("rad", Bounds(), default=math.pi)
    velocity_limit: float = quantity("rad/s", default=math.pi / 2)
    acceleration_limit: float = quantity("rad/s^2", default=math.pi / 2)

    @property
    def gear_ratio(self) -> float:
        """i^R: motor speed over turntable speed."""
        return float(np.prod([s.ratio for s in self.stages]))


@dataclass(frozen=True, kw_only=True)
class Spindle:
    """Ball-screw spindle with a preloaded nut (paper §2.1).

    The locating (axial) bearing and the motor sit at the outer end of the arm module,
    at `locating_bearing_x`; the length of spindle loaded in tension/compression and
    torsion between that bearing and the nut is `locating_bearing_x - x`.
    """

    lead: float = quantity("m/rev")
    inertia: float = quantity("kg m^2")
    root_diameter: float = quantity("m")
    young_modulus: float = quantity("Pa")
    shear_modulus: float = quantity("Pa")
    bearing_stiffness: float = quantity("N/m")
    nut_stiffness: float = quantity("N/m")
    locating_bearing_x: float = quantity("m", Bounds())
    damping_ratio: float = quantity("1", FRACTION)

    @property
    def ratio(self) -> float:
        """i^T: spindle rotation per carriage travel, rad/m."""
        return 2.0 * math.pi / self.lead


@dataclass(frozen=True, kw_only=True)
class TranslationAxis:
    """Motor with tacho and encoder, coupling, spindle, nut, carriage (paper §2.1).

    Chain: motor ψ0 -(shaft)- tacho/coupling hub ψ1 -(coupling)- spindle ψ2 -(screw)-
    nut s1 -(nut mounting)- carriage x. The carriage carries the arm's moving mass and
    the payload.
    """

    motor: DCMotor
    tacho_inertia: float = quantity("kg m^2")
    shaft_stiffness: float = quantity("N m/rad")
    shaft_damping: float = quantity("N m s/rad", NON_NEGATIVE)
    coupling_stiffness: float = quantity("N m/rad")
    coupling_damping: float = quantity("N m s/rad", NON_NEGATIVE)
    spindle: Spindle
    nut_mass: float = quantity("kg")
    mounting_stiffness: float = quantity("N/m")
    mounting_damping: float = quantity("N s/m", NON_NEGATIVE)
    guide_viscous_friction: float = quantity("N s/m", NON_NEGATIVE)
    guide_coulomb_friction: float = quantity("N", NON_NEGATIVE)


@dataclass(frozen=True, kw_only=True)
class Arm:
    """Geometry and limits of the linear arm on the turntable (paper Table 1).

    Radii are measured from the turntable's axis; x is the carriage position, whose zero
    is mid-stroke in the paper's sense (x from -0.270 to +0.365 m).
    """

    moving_mass: float = quantity("kg")
    moving_com_offset: float = quantity("m", Bounds())
    moving_inertia: float = quantity("kg m^2", NON_NEGATIVE)
    tip_offset: float = quantity("m", Bounds())
    stroke_min: float = quantity("m", Bounds())
    stroke_max: float = quantity("m", Bounds())
    encoder_length: float = quantity("m")
    encoder_resolution: float = quantity("m")
    velocity_limit: float = quantity("m/s")
    acceleration_limit: float = quantity("m/s^2")
    max_load: float = quantity("kg")


@dataclass(frozen=True, kw_only=True)
class PDGains:
    """Feedback gains of eq. 8, in volts per unit error: rows act on the rotation motor
    (errors of φm and φ) and on the arm motor (error of x)."""

    kp_rotation_motor: float = quantity("V/rad", NON_NEGATIVE)
    kp_turntable: float = quantity("V/rad", NON_NEGATIVE)
    kp_arm: float = quantity("V/m", NON_NEGATIVE)
    kd_rotation_motor: float = quantity("V s/rad", NON_NEGATIVE)
    kd_turntable: float = quantity("V s/rad", NON_NEGATIVE)
    kd_arm: float = quantity("V s/m", NON_NEGATIVE)

    def as_array(self) -> np.ndarray:
        """The six gains (6,) in the order of `rtcli.core.control.seraji.GAIN_NAMES`."""
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=float)


@dataclass(frozen=True, kw_only=True)
class AxisReference:
    """Reference model of one DOF's error: ë + 2ξω ė + ω² e = 0 (eq. 20)."""

    damping: float = quantity("1")
    frequency: float = quantity("rad/s")


@dataclass(frozen=True, kw_only=True)
class ReferenceModel:
    """Decoupled reference models of the three control DOFs."""

    rotation_motor: AxisReference
    turntable: AxisReference
    arm: AxisReference


ADAPTATION_STRUCTURES = ("paper", "payload")
"""The adaptation structures (`rtcli.core.control.seraji.STRUCTURES`): the paper's eqs. 13/15/24, or
regressors linear in physical parameters that identify the payload."""


@dataclass(frozen=True, kw_only=True)
class ErrorReference:
    """Tracking errors at which the feedback gains adapt at their full rate: rotation motor
    (rad), turntable (rad), arm (m); the error rates' references are these × the reference
    model's frequency."""

    rotation_motor: float = quantity("rad")
    turntable: float = quantity("rad")
    arm: float = quantity("m")


@dataclass(frozen=True, kw_only=True)
class Adaptation:
    """Settings of the adaptive loop (paper §3.2–3.3); `rtcli.core.control.seraji.adaptation_law`
    derives the adaptation gains from them (the rule is in its docstring).

    structure: "paper" or "payload"; time_constant: how fast a model parameter's error
    decays (s); gain_time_constant: the time in which a feedback gain can at most double
    its initial value, reached at the `error_reference` (s); gain_limit: the projection
    bound of the feedback gains, × their initial values; normalization, projection,
    dead_zone (at the encoders' resolution): switches of the law; update_every N;
    turntable_weight w; scale: all gains × scale; proportional_ratio ρ (s): Seraji's
    proportional terms; leakage σ (1/s) of the model parameters and gain_leakage of the
    feedback gains (σ-modification back to the stored values).
    """

    structure: str = "payload"
    reference: ReferenceModel
    lyapunov_q: tuple[tuple[float, ...], ...]
    time_constant: float = quantity("s")
    gain_time_constant: float = quantity("s")
    error_reference: ErrorReference
    gain_limit: float = quantity("1", Bounds(ge=1.0), default=2.0)
    normalization: bool = True
    projection: bool = True
    dead_zone: bool = False
    update_every: int = 1
    turntable_weight: float = quantity("1", Bounds(ge=0.0, le=1.0), default=0.5)
    scale: float = quantity("1", default=1.0)
    proportional_ratio: float = quantity("s", NON_NEGATIVE, default=0.0)
    leakage: float = quantity("1/s", NON_NEGATIVE, default=0.0)
    gain_leakage: float = quantity("1/s", NON_NEGATIVE, default=0.0)


@dataclass(frozen=True, kw_only=True)
class Controller:
    """The controller board: sample time; the computation delay τ (s, 0 ≤ τ ≤ sample
    time): the voltage computed from the readings at t_k acts from t_k + τ, the previous
    one until then (`rtcli.core.control.sample_hold`; 0, a profile's default, is the
    paper's simulation); PD gains, adaptation settings."""

    sample_time: float = quantity("s")
    computation_delay: float = quantity("s", NON_NEGATIVE, default=0.0)
    pd: PDGains
    adaptation: Adaptation


@dataclass(frozen=True, kw_only=True)
class Profile:
    """One robot with one controller configuration."""

    name: str
    rotation: RotationAxis
    translation: TranslationAxis
    arm: Arm
    controller: Controller
    force_sensor: ForceSensor = DEFAULT_SENSOR


def _lyapunov_problems(rows: tuple[tuple[float, ...], ...]) -> list[tuple[str, str]]:
    """Q of the Lyapunov equation: 6x6 (checked row by row: a ragged list is no matrix),
    symmetric, positive definite."""
    key = "controller.adaptation.lyapunov_q"
    if len(rows) != 6 or any(len(row) != 6 for row in rows):
        lengths = ", ".join(str(len(row)) for row in rows[:8]) + (", ..." if len(rows) > 8 else "")
        return [(key, f"must be a 6x6 matrix, got {len(rows)} rows of {lengths or 'no'} values")]
    q = np.array(rows, dtype=float)
    if not np.allclose(q, q.T, rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(q).max()))):
        return [(key, "must be symmetric")]
    smallest = float(np.linalg.eigvalsh(q).min())
    if smallest <= 0.0:
        return [(key, f"must be positive definite (smallest eigenvalue {smallest:.3g})")]
    return []


def profile_problems(profile: Profile) -> list[tuple[str, str]]:
    """Cross-field problems as (key path, message); empty when the profile is consistent."""
    problems: list[tuple[str, str]] = []
    arm = profile.arm
    if arm.stroke_min >= arm.stroke_max:
        problems.append(
            (
                "arm.stroke_min",
                f"{arm.stroke_min:g} must be below arm.stroke_max {arm.stroke_max:g}",
            )
        )
    stroke = arm.stroke_max - arm.stroke_min
    if stroke > arm.encoder_length:
        problems.append(
            (
                "arm.stroke_max",
                f"stroke {stroke:g} m is longer than the encoder (arm.encoder_length "
                f"{arm.encoder_length:g} m)",
            )
        )
    spindle = profile.translation.spindle
    if spindle.locating_bearing_x <= arm.stroke_max:
        problems.append(
            (
                "translation.spindle.locating_bearing_x",
                f"{spindle.locating_bearing_x:g} m must lie beyond the stroke end "
                f"arm.stroke_max {arm.stroke_max:g} m",
            )
        )
    if len(profile.rotation.stages) != 4:
        problems.append(
            (
                "rotation.stages",
                f"the paper's gear train has 4 stages, got {len(profile.rotation.stages)}",
            )
        )
    rot = profile.rotation
    if rot.angle_min >= rot.angle_max:
        problems.append(("rotation.angle_min", f"{rot.angle_min:g} must be below angle_max"))
    adaptation = profile.controller.adaptation
    problems.extend(_lyapunov_problems(adaptation.lyapunov_q))
    problems.extend(force_sensor_problems(profile.force_sensor, "force_sensor"))
    if adaptation.structure not in ADAPTATION_STRUCTURES:
        problems.append(
            (
                "controller.adaptation.structure",
                f"{adaptation.structure!r}: expected one of {', '.join(ADAPTATION_STRUCTURES)}",
            )
        )
    if not 1 <= adaptation.update_every <= MAX_UPDATE_EVERY:
        problems.append(
            (
                "controller.adaptation.update_every",
                f"{adaptation.update_every}: expected an integer from 1 to MAX_UPDATE_EVERY = "
                f"{MAX_UPDATE_EVERY:,} (the samples of the longest path)",
            )
        )
    ts = profile.controller.sample_time
    delay = profile.controller.computation_delay
    if delay > ts:
        problems.append(
            (
                "controller.computation_delay",
                f"{delay:g} s: expected at most the sample time, {ts:g} s (a board that "
                "needs longer than a sample cannot keep it)",
            )
        )
    if not MIN_SAMPLE_TIME <= ts <= MAX_SAMPLE_TIME:
        problems.append(
            (
                "controller.sample_time",
                f"{ts:g} s: expected {MIN_SAMPLE_TIME:g} to {MAX_SAMPLE_TIME:g} s "
                "(MIN_SAMPLE_TIME, MAX_SAMPLE_TIME in rtcli/core/limits.py; the paper's is 7 ms)",
            )
        )
    return problems
