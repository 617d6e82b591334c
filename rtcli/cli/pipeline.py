"""The glue of the pipeline: which file is which, which profile goes with it, and the
steps that `feedforward` and `replay` share (trajectory → voltages → run)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rtcli.core.closed_loop import RunResult, Schedule
from rtcli.core.computed_torque import computed_torque
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import check_samples, max_samples
from rtcli.core.plant import Motors
from rtcli.core.replay import initial_parameters
from rtcli.core.skew_sine import path_limits
from rtcli.core.trajectory import Trajectory
from rtcli.io.mcap_file import McapContents, McapOutput, read_mcap
from rtcli.io.profile_yaml import LoadedProfile, load_profile, parse_profile
from rtcli.io.robot_files import (
    SPEC_ATTACHMENT,
    STORED_VOLTAGE,
    TRAJECTORY,
    Provenance,
    RunRecord,
    StoredControl,
    attachment_text,
    read_provenance,
    read_run_state,
    read_stored_control,
    read_trajectory,
    write_provenance,
    write_run,
    write_stored_control,
    write_trajectory,
)
from rtcli.io.shipped import resolve, shipped_file

DEFAULT_PATH = "four-waves.yaml"
"""The paper's four-wave path (§4.3), replayed when `rtcli replay` gets no input."""


@dataclass(frozen=True)
class Source:
    """A path to replay: the trajectory, what a replay starts from, the profile, the
    metadata records carried along from upstream files (feedforward settings, lineage),
    and warnings about the input for the user."""

    trajectory: Trajectory
    stored: StoredControl
    profile: LoadedProfile
    carried: dict[str, dict[str, str]]
    spec_text: str | None
    warnings: tuple[str, ...] = ()


def profile_for_file(contents: McapContents, option: Path | None, strict: bool) -> LoadedProfile:
    """The profile an input file was made with; `--profile` must be that one when `strict`."""
    info = read_provenance(contents)
    if option is None:
        if info.profile_text is None:
            return load_profile(None)
        return LoadedProfile(
            parse_profile(info.profile_text, f"{contents.path}:{'profile.yaml'}"),
            f"{contents.path} (attached profile)",
            info.profile_text,
        )
    given = load_profile(option)
    if strict and given.digest != info.profile_digest:
        raise InvalidInputError(
            f"{contents.path} was made with profile '{info.profile_name}' "
            f"({info.profile_digest[:19]}…), but --profile {option} is another "
            f"({given.digest[:19]}…)",
            hint="omit --profile to use the profile stored in the file, or recompute the "
            "feedforward with `rtcli feedforward`",
        )
    return given


def feedforward_control(
    trajectory: Trajectory, profile: LoadedProfile, model_error: float, model_load: float
) -> StoredControl:
    """The computed-torque feedforward of a path and the initial control parameters."""
    p = profile.profile
    if not -0.9 <= model_error <= 1.0:
        raise InvalidInputError(f"--model-error {model_error:g}: expected -0.9 to 1.0")
    if not 0.0 <= model_load <= p.arm.max_load:
        raise InvalidInputError(
            f"--model-load {model_load:g} kg: expected 0 to {p.arm.max_load:g} kg"
        )
    ts = p.controller.sample_time
    if not np.allclose(np.diff(trajectory.t), ts, rtol=1e-6, atol=1e-9):
        raise InvalidInputError(
            f"the path is not sampled at the controller's sample time {ts:g} s",
            hint="write it with this profile (`rtcli trajectory skew-sine --profile …`)",
        )
    ff = computed_torque(p, trajectory, model_load, model_error)
    return StoredControl(ff.t, ff.q_d, ff.dq_d, ff.ddq_d, ff.voltage, initial_parameters(p, ff))


def feedforward_record(model_error: float, model_load: float) -> dict[str, str]:
    """The ``feedforward`` metadata record: what the control model assumed."""
    return {"model_error": repr(model_error), "model_load": repr(model_load)}


def source_from_trajectory_file(
    contents: McapContents,
    profile_option: Path | None,
    model_error: float,
    model_load: float,
    allow_long: bool = False,
) -> Source:
    """A trajectory (or teach) file: compute its feedforward."""
    profile = profile_for_file(contents, profile_option, strict=False)
    trajectory = read_trajectory(contents, path_limits(profile.profile))
    check_path_samples(trajectory, contents, profile, allow_long)
    stored = feedforward_control(trajectory, profile, model_error, model_load)
    return Source(
        trajectory,
        stored,
        profile,
        {"feedforward": feedforward_record(model_error, model_load)},
        attachment_text(contents, SPEC_ATTACHMENT),
    )


def check_path_samples(
    trajectory: Trajectory, contents: McapContents, profile: LoadedProfile, allow_long: bool
) -> None:
    """Refuse a path of a file beyond the sample limit, before any work on it."""
    check_samples(
        trajectory.samples,
        f"the path of {contents.path}",
        profile.profile.controller.sample_time,
        max_samples(allow_long),
    )


def resolve_replay_input(
    path: Path | None,
    profile_option: Path | None,
    model_error: float | None,
    model_load: float | None,
    allow_long: bool = False,
) -> Source:
    """What `rtcli replay` was given: a voltages/run file, a trajectory file, a spec, or
    nothing (the paper's four-wave path on the profile)."""
    error = 0.0 if model_error is None else model_error
    load = 0.0 if model_load is None else model_load
    spec_file = shipped_file("trajectories", DEFAULT_PATH) if path is None else path
    spec_file = resolve(spec_file, "trajectories")  # a shipped spec by its name
    if spec_file.suffix.lower() in (".yaml", ".yml"):
        from rtcli.core.skew_sine import off_sample_boundaries, sample
        from rtcli.io.trajectory_spec import load_skew_sine

        profile = load_profile(profile_option)
        spec = load_skew_sine(spec_file, profile.profile, max_samples(allow_long))
        trajectory = sample(spec.path)
        stored = feedforward_control(trajectory, profile, error, load)
        warning = off_sample_boundaries(spec.path)
        return Source(
            trajectory,
            stored,
            profile,
            {"feedforward": feedforward_record(error, load)},
            spec.text,
            () if warning is None else (warning,),
        )
    assert path is not None
    contents = read_mcap(path)
    if not contents.has_topic(STORED_VOLTAGE):
        if not contents.has_topic(TRAJECTORY):
            raise InvalidInputError(
                f"{path}: holds neither /stored_voltage nor /trajectory",
                hint="replay takes a voltages, run or trajectory file, or a trajectory spec",
            )
        return source_from_trajectory_file(contents, profile_option, error, load, allow_long)
    if model_error is not None or model_load is not None:
        raise InvalidInputError(
            f"--model-error and --model-load apply when replay computes the feedforward; "
            f"{path} already holds one",
            hint="recompute it with `rtcli feedforward … --model-error F`",
        )
    run = read_run_state(contents)
    if run.diverged:
        when = "" if run.diverged_time is None else f" at t = {run.diverged_time:.3f} s"
        raise InvalidInputError(
            f"{path} diverged{when}; its stored voltages and parameters are no state to "
            "continue from",
            hint="replay the voltages or run file it was replayed from",
        )
    profile = profile_for_file(contents, profile_option, strict=True)
    carried = {k: dict(v) for k, v in contents.metadata.items() if k in ("feedforward",)}
    carried["lineage"] = {"generation": str(run.generation)}
    trajectory = read_trajectory(contents, path_limits(profile.profile))
    check_path_samples(trajectory, contents, profile, allow_long)
    return Source(
        trajectory,
        read_stored_control(contents, trajectory),
        profile,
        carried,
        attachment_text(contents, SPEC_ATTACHMENT),
    )


def model_error_of(source: Source) -> float:
    """The relative error of the control model the source's table was computed with."""
    text = source.carried.get("feedforward", {}).get("model_error", "")
    try:
        return float(text) if text else 0.0
    except ValueError:
        raise InvalidInputError(
            f"metadata 'feedforward.model_error' = {text!r} is not a number"
        ) from None


def schedule_of(stored: StoredControl, model_error: float = 0.0) -> Schedule:
    """The controller's replay table."""
    return Schedule(
        stored.t,
        stored.q_d,
        stored.dq_d,
        stored.ddq_d,
        stored.u_stored,
        stored.parameters,
        model_error,
    )


def _write_source(
    out: McapOutput,
    source: Source,
    provenance: Provenance,
    records: dict[str, dict[str, str]],
) -> None:
    """What every voltages and run file begins with: provenance, the spec it came from,
    the metadata `records`, and the path."""
    write_provenance(out, provenance)
    if source.spec_text is not None:
        out.add_attachment(SPEC_ATTACHMENT, "application/yaml", source.spec_text.encode())
    for name, record in records.items():
        out.add_metadata(name, record)
    write_trajectory(out, source.trajectory)


def write_voltages_file(output: Path, force: bool, source: Source, provenance: Provenance) -> None:
    """A voltages file: the path, the desired control states, stored voltages, θ0."""
    limit = Motors.of(source.profile.profile).voltage_limit
    with McapOutput(output, force=force) as out:
        _write_source(out, source, provenance, source.carried)
        write_stored_control(out, source.stored, limit)


def write_run_file(
    output: Path,
    force: bool,
    source: Source,
    result: RunResult,
    provenance: Provenance,
    run_record: dict[str, str],
) -> None:
    """A run file: everything a voltages file holds (with the updated table and the
    parameter history) and the run's signals."""
    limit = Motors.of(source.profile.profile).voltage_limit
    following = result.next_schedule
    stored = StoredControl(
        following.t,
        following.q_d,
        following.dq_d,
        following.ddq_d,
        following.u_stored,
        following.parameters,
    )
    with McapOutput(output, force=force) as out:
        records = {k: v for k, v in source.carried.items() if k == "feedforward"}
        _write_source(out, source, provenance, records | {"run": run_record})
        write_stored_control(out, stored, limit, result.update_times, result.parameter_history)
        k = result.samples
        write_run(
            out,
            RunRecord(
                t=result.t,
                q_desired=source.stored.q_d[:k],
                q_measured=result.q_measured,
                dq_measured=result.dq_measured,
                e=result.e,
                de=result.de,
                u_feedforward=result.u_feedforward,
                u_feedback=result.u_feedback,
                u_command=result.u_command,
                u_applied=result.u_applied,
            ),
        )
