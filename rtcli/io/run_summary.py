"""What `report`, `compare runs` and `plot` read from an rtcli file, and its summary.

`load_file` reads whatever the file holds (path, stored voltages, parameter history,
run signals, measured joint states); `summarize` turns it into statistics
(`rtcli.core.study.statistics`); `summary_document` into the stable JSON document of
`rtcli report --json` (schema ``rtcli.report/2``, see `summary_document`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.control.identification import (
    ArmConstants,
    PayloadIdentification,
    identify_payload_of_run,
)
from rtcli.core.errors import InvalidInputError
from rtcli.core.paths.trajectory import CONTROL_DOF_NAMES, JOINT_NAMES, Trajectory
from rtcli.core.profile import Profile
from rtcli.core.study.statistics import (
    AxisErrorStatistics,
    AxisPathStatistics,
    MotorEffort,
    ParameterDrift,
    effort_statistics,
    encoder_floor,
    error_statistics,
    parameter_drift,
    path_statistics,
    peak_abs,
)
from rtcli.io.mcap import McapContents, read_mcap
from rtcli.io.profile_yaml import parse_profile
from rtcli.io.robot_files import (
    MEASURED,
    PARAMETERS,
    PROFILE_ATTACHMENT,
    SPEC_ATTACHMENT,
    STORED_VOLTAGE,
    TRACKING,
    TRAJECTORY,
    FileInfo,
    RunRecord,
    attachment_text,
    metadata_flag,
    metadata_model_error,
    metadata_number,
    read_provenance,
    read_run,
    read_run_state,
    read_stored_control,
    read_trajectory,
)
from rtcli.io.ros2_types import CONTROL_PARAMETERS
from rtcli.io.strict_yaml import ProfileError, parse_yaml

Setting = str | float | int | bool | None

SCHEMA = "rtcli.report/2"
AXES: tuple[str, str, str] = ("turntable", "arm", "rotation_motor")
"""Axes in the order reports show them; the files' order is CONTROL_DOF_NAMES."""
AXIS_UNITS: Mapping[str, str] = {"turntable": "rad", "arm": "m", "rotation_motor": "rad"}
MOTORS: tuple[str, str] = ("rotation_motor", "arm_motor")
"""The two motors, in the order of the voltage columns [rotation, arm]."""
WRENCH = "/force_sensor/wrench"
_AXIS_COLUMN = {name: i for i, name in enumerate(CONTROL_DOF_NAMES)}


@dataclass(frozen=True, eq=False)
class FileData:
    """What an rtcli file holds; absent parts are None.

    trajectory: the desired path (/trajectory); run: the run's signals (/tracking_error…);
    stored_t (N,) s and stored_voltage (N, 2) V: the voltage table (/stored_voltage);
    parameter_t (U,) s and parameters (U, 17): the control parameter history;
    measured: (names, t (K,), q (K, n), dq (K, n)) of /measured/joint_states outside a run;
    wrench: (force (K, 3) N, torque (K, 3) N m) of /force_sensor/wrench (teach files),
    torque None when the attached profile's sensor measures forces only (3-D);
    voltage_limit (2,) V and resolution (3,) of the encoders of [φm, φ, x] (rad, rad, m)
    from the attached profile; description of the path spec.
    """

    path: Path
    info: FileInfo
    metadata: Mapping[str, Mapping[str, str]]
    trajectory: Trajectory | None
    run: RunRecord | None
    stored_t: Array | None
    stored_voltage: Array | None
    parameter_t: Array | None
    parameters: Array | None
    measured: tuple[tuple[str, ...], Array, Array, Array] | None
    wrench: tuple[Array, Array | None] | None
    voltage_limit: Array | None
    description: str | None
    resolution: Array | None = None
    arm: ArmConstants | None = None
    lag: int = 0
    """Samples between a voltage and the motion it moved (the profile's computation
    delay, to the nearest sample)."""


def load_file(path: Path) -> FileData:
    """Read an rtcli file of any kind (CRCs checked, contents validated as
    `rtcli.io.robot_files` does; a foreign, damaged or altered file is an
    `InvalidInputError` naming it)."""
    return load_contents(read_mcap(path))


def load_contents(contents: McapContents) -> FileData:
    """`load_file` of a file already read (and its CRCs checked)."""
    from rtcli.core.control.parameters import PARAMETER_NAMES
    from rtcli.core.mechanics.plant import Motors
    from rtcli.core.paths.path_limits import path_limits

    path = contents.path
    info = read_provenance(contents)
    profile = None
    if info.profile_text is not None:
        profile = parse_profile(info.profile_text, f"{contents.path}:{PROFILE_ATTACHMENT}")
    trajectory = None
    if contents.has_topic(TRAJECTORY):
        trajectory = read_trajectory(contents, path_limits(profile) if profile else None)
    run = read_run(contents) if contents.has_topic(TRACKING) else None
    if "run" in contents.metadata:
        read_run_state(contents)  # a divergence it claims, whole and agreeing with its samples
    stored_t = stored_voltage = None
    if contents.has_topic(STORED_VOLTAGE):
        stored = read_stored_control(contents, trajectory)
        stored_t, stored_voltage = stored.t, stored.u_stored.astype(np.float64)
    parameter_t = parameters = None
    if contents.has_topic(PARAMETERS):
        series = contents.flat(PARAMETERS, CONTROL_PARAMETERS)
        if series.t_ns.shape[0] > 0:
            parameter_t = series.t
            parameters = np.column_stack([series.values[n] for n in PARAMETER_NAMES]).astype(
                np.float64
            )
    measured = None
    if run is None and contents.has_topic(MEASURED):
        js = contents.joint_states(MEASURED)
        measured = (js.names, js.t, np.asarray(js.position), np.asarray(js.velocity))
    wrench = None
    if contents.has_topic(WRENCH):
        from rtcli.core.teach.force_sensor import wrench_size

        w = contents.wrenches(WRENCH)
        moments = profile is None or wrench_size(profile.force_sensor) == 6
        torque = np.asarray(w.torque, dtype=np.float64) if moments else None
        wrench = (np.asarray(w.force, dtype=np.float64), torque)
    return FileData(
        path=Path(path),
        info=info,
        metadata={k: dict(v) for k, v in contents.metadata.items()},
        trajectory=trajectory,
        run=run,
        stored_t=stored_t,
        stored_voltage=stored_voltage,
        parameter_t=parameter_t,
        parameters=parameters,
        measured=measured,
        wrench=wrench,
        voltage_limit=None if profile is None else np.asarray(Motors.of(profile).voltage_limit),
        description=_description(contents),
        resolution=None if profile is None else _resolution(profile),
        arm=None if profile is None else arm_constants(profile),
        lag=0 if profile is None else delay_lag(profile),
    )


def arm_constants(profile: Profile) -> ArmConstants:
    """What the payload's identification needs of the robot (`identify_payload`)."""
    from rtcli.core.control.replay import friction_speed
    from rtcli.core.mechanics.plant import Motors

    motors = Motors.of(profile)
    return ArmConstants(
        volts_per_torque=float(motors.resistance[1] / motors.torque_constant[1]),
        spindle_ratio=profile.translation.spindle.ratio,
        arm_offset=profile.arm.moving_com_offset,
        tip_offset=profile.arm.tip_offset,
        friction_speed=float(friction_speed(profile)[1]),
        max_load=profile.arm.max_load,
    )


def delay_lag(profile: Profile) -> int:
    """The profile's computation delay in samples, to the nearest one."""
    controller = profile.controller
    return round(controller.computation_delay / controller.sample_time)


def _resolution(profile: Profile) -> Array:
    """(3,) the encoders' resolutions of [φm, φ, x] (rad, rad, m)."""
    return np.array(
        [
            profile.rotation.motor.encoder_resolution,
            profile.rotation.encoder_resolution,
            profile.arm.encoder_resolution,
        ]
    )


def _description(contents: McapContents) -> str | None:
    text = attachment_text(contents, SPEC_ATTACHMENT)
    if text is None:
        return None
    try:
        data = parse_yaml(text, f"{contents.path}: attachment {SPEC_ATTACHMENT}")
    except ProfileError:
        return None  # the description is a courtesy; a spec that does not parse has none
    description = data.get("description") if isinstance(data, dict) else None
    return str(description)[:200] if description else None


# --- settings ---------------------------------------------------------------------------------


def _number(data: FileData, record: str, key: str, kind: type[float] | type[int]) -> Setting:
    return metadata_number(data.metadata, data.path, record, key, kind)


def _flag(data: FileData, record: str, key: str) -> Setting:
    return metadata_flag(data.metadata, data.path, record, key)


def settings_of(data: FileData) -> dict[str, Setting]:
    """The settings a file was made with, typed; keys absent from its kind are omitted.

    profile, profile_digest; model_error, model_load (kg) of the feedforward; for a run:
    load (kg), plant, feedforward, adaptive, structure, update_every, adaptation_scale, seed,
    generation, diverged, diverged_time (s), diverged_axis, diverged_reason, controller
    ("rtcli" or "jtc"; a JTC's update_rate (Hz), effort, turntable_state).
    """
    out: dict[str, Setting] = {
        "profile": data.info.profile_name,
        "profile_digest": data.info.profile_digest,
    }
    if "feedforward" in data.metadata:
        error = metadata_model_error(data.metadata, data.path)
        out["model_error"] = (
            error.uniform_value if error.uniform_value is not None else error.text()
        )
        out["model_load"] = _number(data, "feedforward", "model_load", float)
    if "run" in data.metadata:
        run = data.metadata["run"]
        out["load"] = _number(data, "run", "load", float)
        out["plant"] = run.get("plant") or None
        out["feedforward"] = _flag(data, "run", "feedforward")
        out["adaptive"] = _flag(data, "run", "adaptive")
        out["structure"] = run.get("structure") or None
        out["update_every"] = _number(data, "run", "update_every", int)
        out["adaptation_scale"] = _number(data, "run", "adaptation_scale", float)
        out["seed"] = _number(data, "run", "seed", int)
        out["generation"] = _number(data, "run", "generation", int)
        out["diverged"] = _flag(data, "run", "diverged")
        out["diverged_time"] = _number(data, "run", "diverged_time", float)
        out["diverged_axis"] = run.get("diverged_axis") or None
        out["diverged_reason"] = run.get("diverged_reason") or None
        out["controller"] = run.get("controller") or "rtcli"  # files before 0.4: rtcli's
        if out["controller"] == "jtc":
            out["update_rate"] = _number(data, "run", "update_rate", int)
            out["effort"] = run.get("effort") or None
            out["turntable_state"] = run.get("turntable_state") or None
    elif data.info.seed is not None:
        out["seed"] = data.info.seed
    if "recording" in data.metadata:  # a real robot's (`rtcli.io.recorded_files`)
        record = data.metadata["recording"]
        out["controller"] = record.get("controller") or None
        out["goal"] = record.get("goal") or None
        out["effort"] = record.get("effort") or None
        out["turntable_state"] = record.get("turntable_state") or None
        out["table_encoder"] = _flag(data, "recording", "table_encoder")
    return out


def label_of(settings: Mapping[str, Setting]) -> str:
    """A short legend text from a file's settings: 'adaptive, 50 kg, simulation'."""
    if "goal" in settings:
        return f"recording of goal {settings['goal']}, {settings.get('effort')} efforts"
    if "adaptive" not in settings:
        return "path" if "model_error" not in settings else "feedforward"
    if settings.get("controller") == "jtc":
        parts = ["jtc, learnt off-line"]
    else:
        parts = ["adaptive" if settings.get("adaptive") else "fixed gains"]
    load = settings.get("load")
    if isinstance(load, float):
        parts.append(f"{load:g} kg")
    if settings.get("plant"):
        parts.append(str(settings["plant"]))
    error = settings.get("model_error")
    if isinstance(error, float) and error != 0.0:
        parts.append(f"model error {error * 100:+g} %")
    elif isinstance(error, str):
        parts.append(f"model error {error}")
    model_load = settings.get("model_load")
    if isinstance(model_load, float) and model_load != 0.0:
        parts.append(f"model load {model_load:g} kg")
    if settings.get("feedforward") is False:
        parts.append("no feedforward")
    every = settings.get("update_every")
    if settings.get("adaptive") and isinstance(every, int) and every != 1:
        parts.append(f"update every {every}")
    scale = settings.get("adaptation_scale")
    if settings.get("adaptive") and isinstance(scale, float) and scale != 1.0:
        parts.append(f"adaptation ×{scale:g}")
    generation = settings.get("generation")
    if isinstance(generation, int) and generation > 1:
        parts.append(f"replay {generation}")
    if settings.get("diverged"):
        parts.append("diverged")
    return ", ".join(parts)


def same_path(a: Trajectory, b: Trajectory) -> bool:
    """Whether two files follow the same desired path (same samples, same positions)."""
    return (
        a.t.shape == b.t.shape
        and a.q.shape == b.q.shape
        and bool(np.array_equal(a.t, b.t))
        and bool(np.array_equal(a.q, b.q))
    )


# --- summary ----------------------------------------------------------------------------------


AGREE = 3.0
"""The adaptation's payload parameter and the identified payload agree within this many
of the identification's standard deviations (and 2.5 kg)."""


@dataclass(frozen=True, eq=False)
class FileSummary:
    """The statistics of one file; parts the file does not hold are None.

    spans (W, 2) s with spans_kind 'waves', 'segments' or 'none'; errors per axis of AXES
    (what the encoders show), true_errors alike (the true error of a simulated run; None
    for a recording), floor per axis: the RMS error a perfect tracker would show on the
    encoders along this path (their quantization of q_d; None without a profile);
    payload: the payload identified from the run's arm motor with its uncertainty
    (`rtcli.core.control.identification`; None without a run, a path or a profile);
    effort per motor of MOTORS; stored_peak per motor (V); path per joint of JOINT_NAMES;
    measured per joint of /measured/joint_states (teach files); force_peak (N) and
    torque_peak (N m, None for a 3-D sensor, which measures no moments): the largest
    magnitudes of the force sensor's wrench.
    """

    file: Path
    kind: str
    label: str
    description: str | None
    settings: Mapping[str, Setting]
    samples: int
    duration: float
    spans: Array
    spans_kind: str
    errors: Mapping[str, AxisErrorStatistics] | None
    effort: Mapping[str, MotorEffort] | None
    voltage_limit: Mapping[str, float] | None
    stored_peak: Mapping[str, float] | None
    parameters: ParameterDrift | None
    path: Mapping[str, AxisPathStatistics] | None
    measured: Mapping[str, AxisPathStatistics] | None
    force_peak: float | None = None
    torque_peak: float | None = None
    payload: PayloadIdentification | None = None
    true_errors: Mapping[str, AxisErrorStatistics] | None = None
    floor: Mapping[str, float] | None = None
    error: str = "measured"
    """Which error `errors` holds ("measured", "true": `judged_on`)."""

    def errors_of(self, error: str) -> Mapping[str, AxisErrorStatistics] | None:
        """The statistics of the "measured" error or of the "true" one."""
        return self.true_errors if error == "true" else self.errors

    def payload_agreement(self) -> tuple[float, bool | None] | None:
        """(The adaptation's payload parameter, kg; whether it agrees with the identified
        payload within AGREE σ and 2.5 kg, None when none is identified), or None for a
        run that adapted nothing."""
        from rtcli.core.control.parameters import PAYLOAD

        if self.parameters is None or not self.learns:
            return None
        adapted = float(self.parameters.final[PAYLOAD])
        if self.payload is None or not self.payload.identified:
            return adapted, None
        allowed = max(AGREE * self.payload.uncertainty, 2.5)
        return adapted, abs(adapted - self.payload.payload) <= allowed

    def judged_on(self, error: str) -> FileSummary:
        """This summary with `errors` the statistics of `error` ("measured": what the
        encoders show; "true": the simulation's), what gates and comparisons read; an
        InvalidInputError naming the file when it holds no true error (a recording)."""
        if error == "measured":
            return self
        if self.errors is not None and self.true_errors is None:
            raise InvalidInputError(
                f"{self.file}: holds no true tracking error (it is not a simulated run, or "
                "was written before rtcli 0.4); only what the encoders showed",
                hint="judge it on the measured error",
            )
        return replace(self, errors=self.true_errors, error="true")

    @property
    def adaptive(self) -> bool:
        """Whether the file is a run with adaptation on."""
        return self.settings.get("adaptive") is True

    @property
    def learns(self) -> bool:
        """Whether the run's parameters were adapted: on-line, or learnt off-line from it
        (a joint_trajectory_controller's run)."""
        return self.adaptive or self.settings.get("controller") == "jtc"

    @property
    def diverged(self) -> bool:
        """Whether the file is a run that diverged."""
        return self.settings.get("diverged") is True


def _spans(trajectory: Trajectory | None) -> tuple[Array, str]:
    if trajectory is not None and trajectory.waves.shape[0] > 0:
        return np.asarray(trajectory.waves, dtype=np.float64), "waves"
    if trajectory is not None and trajectory.segments.shape[0] > 0:
        return np.asarray(trajectory.segments, dtype=np.float64), "segments"
    return np.zeros((0, 2)), "none"


def summarize(data: FileData) -> FileSummary:
    """The statistics of everything `data` holds."""
    settings = settings_of(data)
    spans, spans_kind = _spans(data.trajectory)
    errors = effort = true_errors = floor = payload = None
    if data.run is not None:
        run = data.run
        errors = _by_axis(error_statistics(run.t, run.e, spans))
        if run.e_true is not None:
            true_errors = _by_axis(error_statistics(run.t, run.e_true, spans))
        if data.resolution is not None:
            floors = encoder_floor(run.q_desired, data.resolution)
            floor = {axis: float(floors[_AXIS_COLUMN[axis]]) for axis in AXES}
        per_motor = effort_statistics(run.u_applied, run.u_command)
        effort = dict(zip(MOTORS, per_motor, strict=True))
        payload = _payload(data)
    stored_peak = None
    if data.stored_voltage is not None:
        stored_peak = dict(
            zip(MOTORS, (float(v) for v in peak_abs(data.stored_voltage)), strict=True)
        )
    path = None
    if data.trajectory is not None:
        tr = data.trajectory
        path = dict(zip(JOINT_NAMES, path_statistics(tr.q, tr.dq, tr.ddq), strict=True))
    measured = None
    if data.measured is not None and data.measured[1].shape[0] > 0:
        names, _, q, dq = data.measured
        measured = dict(zip(names, path_statistics(q, dq), strict=True))
    if data.run is not None:
        samples, duration = data.run.t.shape[0], _span(data.run.t)
    elif data.trajectory is not None:
        samples, duration = data.trajectory.samples, data.trajectory.duration
    else:
        samples, duration = 0, 0.0
    limit = None
    if data.voltage_limit is not None:
        limit = dict(zip(MOTORS, (float(v) for v in data.voltage_limit), strict=True))
    force_peak = torque_peak = None
    if data.wrench is not None and data.wrench[0].shape[0] > 0:
        force, torque = data.wrench
        force_peak = float(np.max(np.linalg.norm(force, axis=1)))
        if torque is not None:
            torque_peak = float(np.max(np.linalg.norm(torque, axis=1)))
    return FileSummary(
        file=data.path,
        kind=data.info.kind,
        label=label_of(settings),
        description=data.description,
        settings=settings,
        samples=int(samples),
        duration=float(duration),
        spans=spans,
        spans_kind=spans_kind,
        errors=errors,
        effort=effort,
        voltage_limit=limit,
        stored_peak=stored_peak,
        parameters=parameter_drift(data.parameters) if data.parameters is not None else None,
        path=path,
        measured=measured,
        force_peak=force_peak,
        torque_peak=torque_peak,
        true_errors=true_errors,
        floor=floor,
        payload=payload,
    )


def _payload(data: FileData) -> PayloadIdentification | None:
    """The payload identified from a run file's arm motor, where the file has its path
    and its profile."""
    run, path = data.run, data.trajectory
    if run is None or path is None or data.arm is None:
        return None
    return identify_payload_of_run(
        path.t, path.q, path.dq, path.ddq, run.t, run.u_applied[:, 1], data.lag, data.arm
    )


def _by_axis(per_column: Sequence[AxisErrorStatistics]) -> dict[str, AxisErrorStatistics]:
    return {axis: per_column[_AXIS_COLUMN[axis]] for axis in AXES}


def _span(t: Array) -> float:
    return float(t[-1] - t[0]) if t.shape[0] else 0.0
