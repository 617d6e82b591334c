"""A replay as the user asks for it: which plant, which load, adaptive or not.

This module assembles the pieces — the plant model with its payload, the exponential
step tables over the path's stretch of stroke for the board's computation delay, the
sensors and their noise, the adaptation law — into `LoopInputs` and runs the closed loop:
compiled (`compiled_loop`) where a C compiler built it, else in Python (`closed_loop`),
the same numbers either way.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from rtcli.core.control import compiled_loop
from rtcli.core.control.closed_loop import Progress, run
from rtcli.core.control.computed_torque import CONTROL_MASTERS, Feedforward, control_model
from rtcli.core.control.loop_inputs import LoopInputs
from rtcli.core.control.model_error import EXACT, ModelError
from rtcli.core.control.parameters import FEEDBACK_GAINS, MODEL_COUNT, PARAMETER_COUNT
from rtcli.core.control.regressors import PathConstants, PathRegressors, path_regressors
from rtcli.core.control.run_result import Bounds, RunResult, table_beyond_limits
from rtcli.core.control.sample_hold import exponential_sample, held_steps, reference_sample
from rtcli.core.control.schedule import Schedule
from rtcli.core.control.sensors import Sensors
from rtcli.core.control.seraji import AdaptationLaw, adaptation_law
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_UPDATE_EVERY
from rtcli.core.mechanics.plant import Motors, Plant, SolveIvp
from rtcli.core.mechanics.robot_model import STRIBECK_FRACTION, extended_model, rigid_positions
from rtcli.core.mechanics.simulation_model import simulation_model
from rtcli.core.profile import ADAPTATION_STRUCTURES, Profile

PLANTS = ("simulation", "extended")
STROKE_OVERRUN = 0.05
"""How far beyond the stroke the carriage may go before the run counts as diverged, m."""
MAX_ERROR = np.array([100.0, 0.5, 0.2])
"""|e| beyond which a run counts as diverged: rotation motor, turntable (rad), arm (m)."""


@dataclass(frozen=True)
class ReplaySettings:
    """What `rtcli replay` was asked: the real payload (kg), the plant, with or without the
    stored feedforward, adaptive or not (with the N and scale overrides), the noise seed,
    whether the sensors are ideal (no quantization, no tacho noise), and the solve_ivp
    setting that integrates the plant instead of the exponential integrator (slow; None:
    the exponential integrator);
    `compiled` runs the compiled loop where a C compiler built it (the same numbers as
    the Python loop, `rtcli.core.control.closed_loop.run`). `structure`, `update_every` and
    `adaptation_scale` override the profile's adaptation settings, `computation_delay`
    (s) the board's (None: the profile's)."""

    load: float = 0.0
    plant: str = "simulation"
    feedforward: bool = True
    adaptive: bool = False
    structure: str | None = None
    update_every: int | None = None
    adaptation_scale: float | None = None
    seed: int = 0
    ideal_sensors: bool = False
    reference_integrator: SolveIvp | None = None
    compiled: bool = True
    computation_delay: float | None = None

    def delay(self, profile: Profile) -> float:
        """The computation delay this replay runs with, s."""
        if self.computation_delay is None:
            return profile.controller.computation_delay
        return self.computation_delay


def initial_parameters(profile: Profile, feedforward: Feedforward) -> np.ndarray:
    """θ0 (P,): the control model's parameters and the profile's PD gains."""
    theta = feedforward.parameters.copy()
    theta[FEEDBACK_GAINS] = profile.controller.pd.as_array()
    return theta


def sensors_of(profile: Profile, ideal: bool = False) -> Sensors:
    """The encoders and tachos of the profile (or ideal ones)."""
    if ideal:
        return Sensors(np.zeros(3), np.zeros(2))
    return Sensors(
        resolution=np.array(
            [
                profile.rotation.motor.encoder_resolution,
                profile.rotation.encoder_resolution,
                profile.arm.encoder_resolution,
            ]
        ),
        tacho_noise=np.array(
            [profile.rotation.motor.tacho_noise, profile.translation.motor.tacho_noise]
        ),
    )


@functools.lru_cache(maxsize=64)
def path_constants(profile: Profile, model_error: ModelError = EXACT) -> PathConstants:
    """What the regressors need of the control model the stored table came from (the
    windup of a model `model_error` off is that model's)."""
    model = control_model(profile, 0.0, model_error)
    im, it, _ = (model.index(c) for c in CONTROL_MASTERS)
    coupling = float(model.matrices(0.0).stiffness[it, im])
    motors = Motors.of(profile)
    return PathConstants(
        gear_ratio=profile.rotation.gear_ratio,
        spindle_ratio=profile.translation.spindle.ratio,
        volts_per_torque=motors.resistance / motors.torque_constant,
        tip_offset=profile.arm.tip_offset,
        motor_windup=1.0 / abs(coupling),
        friction_speed=friction_speed(profile),
    )


@functools.lru_cache(maxsize=16)
def regressors_of(profile: Profile, schedule: Schedule) -> PathRegressors:
    """The model parameters' regressors along the schedule's desired path (cached per
    schedule: a sweep replays one schedule under many settings)."""
    return path_regressors(
        schedule.q_d,
        schedule.dq_d,
        schedule.ddq_d,
        schedule.t,
        schedule.parameters,
        path_constants(profile, schedule.model_error),
    )


@functools.lru_cache(maxsize=64)
def law_of(
    profile: Profile,
    schedule: Schedule,
    structure: str | None,
    scale: float | None,
    update_every: int | None,
    feedforward: bool,
) -> AdaptationLaw:
    """The adaptation law of a profile on a schedule, with the replay's overrides (cached:
    a sweep replays one schedule under many loads and seeds)."""
    law = adaptation_law(
        profile.controller.adaptation,
        regressors_of(profile, schedule),
        profile.controller.pd.as_array(),
        schedule.parameters[FEEDBACK_GAINS],
        profile.rotation.gear_ratio,
        profile.arm.max_load,
        sensors_of(profile).resolution,
        structure=structure,
        scale=scale,
        update_every=update_every,
    )
    if not feedforward:
        # Without the stored voltages the model part never reaches the motors: adapting
        # the model parameters then learns nothing true, so only the gains adapt.
        law = law.frozen(np.arange(PARAMETER_COUNT) < MODEL_COUNT)
    return law


def friction_speed(profile: Profile) -> np.ndarray:
    """Speeds of [φm, x] over which the direction of motion is smoothed for F: those of the
    plant's own Coulomb friction (1 % of the top speed)."""
    rot = profile.rotation
    return np.array(
        [
            STRIBECK_FRACTION * rot.velocity_limit * rot.gear_ratio,
            STRIBECK_FRACTION * profile.arm.velocity_limit,
        ]
    )


@functools.lru_cache(maxsize=64)
def plant_of(profile: Profile, kind: str, load: float) -> Plant:
    """The 5-DOF simulation model or the 11-DOF extended model with payload `load`; cached
    (the same plant, and so its step tables, for every replay of the same robot)."""
    if kind == "simulation":
        model = simulation_model(profile, load)
    elif kind == "extended":
        model = extended_model(profile, load)
    else:
        raise InvalidInputError(f"unknown plant {kind!r}; expected one of: {', '.join(PLANTS)}")
    return Plant(model, Motors.of(profile))


def check_settings(profile: Profile, settings: ReplaySettings) -> None:
    """Refuse a load beyond the arm's rating, an unknown structure, N outside 1 ..
    MAX_UPDATE_EVERY, a scale that is not a finite number > 0."""
    if not 0.0 <= settings.load <= profile.arm.max_load:
        raise InvalidInputError(
            f"--load {settings.load:g} kg: expected 0 to {profile.arm.max_load:g} kg "
            "(the arm's maximum load)"
        )
    if settings.structure is not None and settings.structure not in ADAPTATION_STRUCTURES:
        raise InvalidInputError(
            f"--structure {settings.structure!r}: expected one of "
            f"{', '.join(ADAPTATION_STRUCTURES)}"
        )
    every = settings.update_every
    if every is not None and not 1 <= every <= MAX_UPDATE_EVERY:
        raise InvalidInputError(
            f"--update-every {every:.3g}: expected an integer from 1 to MAX_UPDATE_EVERY = "
            f"{MAX_UPDATE_EVERY:,} (the samples of the longest path; an update that never "
            "comes within a run is no adaptation)"
        )
    scale = settings.adaptation_scale
    if scale is not None and not (math.isfinite(scale) and scale > 0.0):
        raise InvalidInputError(f"--adaptation-scale {scale:g}: expected a finite number > 0")
    delay, ts = settings.computation_delay, profile.controller.sample_time
    if delay is not None and not 0.0 <= delay <= ts:
        raise InvalidInputError(
            f"--computation-delay {delay:g} s: expected 0 to the sample time, {ts:g} s"
        )


def loop_inputs(
    profile: Profile, schedule: Schedule, settings: ReplaySettings, plant: Plant
) -> LoopInputs:
    """What the loop of a replay takes: the plant starting at rest on the path's first
    point, the sensors and their noise drawn from the seed, the bounds, the law."""
    z0 = np.zeros(plant.state_size)
    z0[: plant.n] = rigid_positions(
        profile, plant.model.coordinates, float(schedule.q_d[0, 1]), float(schedule.q_d[0, 2])
    )
    sensors = sensors_of(profile, settings.ideal_sensors)
    regressors, law = None, None
    if settings.adaptive:
        regressors = regressors_of(profile, schedule)
        law = law_of(
            profile,
            schedule,
            settings.structure,
            settings.adaptation_scale,
            settings.update_every,
            settings.feedforward,
        )
    bounds = Bounds(
        profile.arm.stroke_min - STROKE_OVERRUN, profile.arm.stroke_max + STROKE_OVERRUN, MAX_ERROR
    )
    noise = sensors.tacho_noise[0] * np.random.default_rng(settings.seed).standard_normal(
        schedule.samples
    )
    return LoopInputs(
        plant, schedule, regressors, z0, sensors, noise, bounds, law, settings.feedforward,
        settings.delay(profile),
    )  # fmt: skip


def replay(
    profile: Profile,
    schedule: Schedule,
    settings: ReplaySettings,
    progress: Progress | None = None,
    plant: Plant | None = None,
) -> RunResult:
    """Run the schedule on the chosen plant (or on `plant`, for studies), starting at rest
    on the path's first point."""
    check_settings(profile, settings)
    ts = profile.controller.sample_time
    if schedule.samples > 1 and not np.isclose(schedule.sample_time, ts, rtol=1e-9):
        raise InvalidInputError(
            f"the path is sampled every {schedule.sample_time:g} s, "
            f"the profile's controller every {ts:g} s"
        )
    if plant is None:
        plant = plant_of(profile, settings.plant, settings.load)
    inputs = loop_inputs(profile, schedule, settings, plant)
    return table_beyond_limits(run_loop(inputs, settings, progress), plant.motors.voltage_limit)


def run_loop(inputs: LoopInputs, settings: ReplaySettings, progress: Progress | None) -> RunResult:
    """The loop of `inputs`: compiled where a compiler built it, else in Python; the
    reference integrator where the settings ask for it."""
    plant, schedule, ts = inputs.plant, inputs.schedule, inputs.sample_time
    reference = settings.reference_integrator
    if reference is not None:
        return run(inputs, reference_sample(plant, ts, inputs.delay, reference), progress)
    x = schedule.q_d[:, 2]
    x_lo = max(float(x.min()) - 0.02, float(inputs.bounds.x_min))
    x_hi = min(float(x.max()) + 0.02, float(inputs.bounds.x_max))
    steps = held_steps(plant, x_lo, x_hi, ts, inputs.delay)
    if settings.compiled and inputs.law_offsets is None and compiled_loop.available():
        return compiled_loop.run_compiled(inputs, steps, progress)
    return run(inputs, exponential_sample(plant, steps), progress)
