"""What rtcli's steps start from: profiles, trajectory specs, files, and the results of
earlier steps; which profile goes with a file; what a replay's input resolves to."""

from __future__ import annotations

from os import PathLike
from pathlib import Path
from typing import TypeAlias

import numpy as np

from rtcli.api import arguments
from rtcli.api.results import NominalPath, Run, TeachSession, Voltages
from rtcli.core.control.computed_torque import computed_torque
from rtcli.core.control.model_error import (
    GROUPS,
    ModelError,
    ModelErrorSyntaxError,
    model_error_of,
    parse_model_error,
)
from rtcli.core.control.replay import initial_parameters
from rtcli.core.errors import ArgumentError, InvalidInputError, Option
from rtcli.core.limits import check_samples, max_samples
from rtcli.core.paths.path_limits import path_limits
from rtcli.core.paths.skew_sine import off_sample_boundaries, sample
from rtcli.io.mcap import McapContents, read_mcap
from rtcli.io.profile_yaml import LoadedProfile, parse_profile
from rtcli.io.profile_yaml import load_profile as _load_profile_file
from rtcli.io.robot_files import (
    PROFILE_ATTACHMENT,
    SPEC_ATTACHMENT,
    STORED_VOLTAGE,
    TRAJECTORY,
    StoredControl,
    as_stored,
    attachment_text,
    metadata_model_error,
    metadata_number,
    read_provenance,
    read_run_state,
    read_stored_control,
    read_trajectory,
)
from rtcli.io.shipped import (
    SHIPPED_KINDS,
    TAKEN_BY,
    resolve,
    shipped_documents,
    shipped_file,
    shipped_kind,
    wrong_kind_error,
)
from rtcli.io.strict_yaml import ProfileError
from rtcli.io.trajectory_spec import load_skew_sine

__all__ = [
    "DEFAULT_PATH",
    "SHIPPED_KINDS",
    "TAKEN_BY",
    "ProfileError",
    "ProfileLike",
    "Source",
    "compute_voltages",
    "load_profile",
    "profile_for_file",
    "profile_of",
    "read",
    "read_path",
    "shipped_documents",
    "shipped_kind",
    "skew_sine",
    "voltages_of",
    "wrong_kind_error",
]

DEFAULT_PATH = "four-waves.yaml"
"""The paper's four-wave path (§4.3), replayed when `replay` gets no input."""

FileLike: TypeAlias = str | PathLike[str]
"""A file's name: a str or an os.PathLike (a `pathlib.Path`)."""
ProfileLike: TypeAlias = FileLike | LoadedProfile | None
"""A profile: a file (a shipped one by its name), one already loaded, or None (the paper's
robot, profiles/rt-robot.yaml)."""
Source: TypeAlias = FileLike | NominalPath | TeachSession | Voltages | Run | None
"""What a replay starts from (see `voltages_of`)."""


def load_profile(path: ProfileLike = None) -> LoadedProfile:
    """Load and validate a robot profile; every problem of a bad one in one
    `InvalidInputError`.

    Example: ``rtcli.load_profile("rt-robot.yaml").profile.controller.pd``
    """
    return profile_of(path, "path")


def profile_of(value: ProfileLike, name: str = "profile") -> LoadedProfile:
    """`load_profile` of the argument `name` (an error names it)."""
    checked = arguments.profile_like(value, name)
    if isinstance(checked, LoadedProfile):
        return checked
    return _load_profile_file(checked)


def skew_sine(
    spec: FileLike = DEFAULT_PATH, *, profile: ProfileLike = None, allow_long: bool = False
) -> NominalPath:
    """A skew-sine path from a spec (a shipped one by its name, e.g. ``four-waves.yaml``),
    sampled at the profile's 7 ms; refused with every violation if it breaks a design limit,
    and beyond an hour of samples unless `allow_long`.

    Example: ``rtcli.skew_sine("skew-sine.yaml").t[-1]`` → 7.0 (s)
    """
    given = arguments.path("spec", spec)
    allow_long = arguments.flag("allow_long", allow_long)
    loaded = profile_of(profile)
    file = resolve(given, "trajectories")
    spec_file = load_skew_sine(file, loaded.profile, max_samples(allow_long))
    warning = off_sample_boundaries(spec_file.path)
    return NominalPath(
        as_stored(sample(spec_file.path)),
        loaded,
        spec_file.text,
        () if warning is None else (warning,),
        options={"spec": str(given), "allow_long": str(allow_long)},
    )


ModelErrorLike = float | str | ModelError
"""A control model's error: F for every group, the text form ("-0.3,back_emf=0") or a
`ModelError` (`rtcli.core.control.model_error`)."""
MODEL_ERROR_RANGE = (-0.9, 1.0)
"""The range of each group's F."""


def model_error_syntax(text: str) -> str:
    """ "" when `text` reads as a model error (its values checked later), else why not."""
    try:
        parse_model_error(text)
    except ModelErrorSyntaxError as problem:
        return str(problem)
    return ""


def model_error_from(value: ModelErrorLike) -> ModelError:
    """The ModelError of a number, a text form or a ModelError, each group's F checked
    against `MODEL_ERROR_RANGE`."""
    if not isinstance(value, ModelError | str):
        value = arguments.real("model_error", value)
    try:
        error = model_error_of(value)
    except ModelErrorSyntaxError as problem:
        raise ArgumentError("model_error", value, str(problem)) from None
    low, high = MODEL_ERROR_RANGE
    for group, f in zip(GROUPS, error.values, strict=True):
        if not low <= f <= high:
            where = "" if error.uniform_value is not None else f"{group}={f:g}: "
            raise ArgumentError("model_error", value, f"{where}expected {low:.1f} to {high:.1f}")
    return error


def compute_voltages(
    path: NominalPath, model_error: ModelErrorLike = 0.0, model_load: float = 0.0
) -> Voltages:
    """The computed-torque voltages of a path on its profile's control model (see
    `rtcli.feedforward`)."""
    p = path.profile.profile
    model_error = model_error_from(model_error)
    arguments.check_load(p, model_load, "model_load")
    ts = p.controller.sample_time
    if not np.allclose(np.diff(path.t), ts, rtol=1e-6, atol=1e-9):
        raise InvalidInputError(
            f"the path is not sampled at the controller's sample time {ts:g} s",
            hint="write it with this profile (`rtcli trajectory skew-sine --profile …`)",
        )
    ff = computed_torque(p, path.trajectory, model_load, model_error)
    stored = StoredControl(ff.t, ff.q_d, ff.dq_d, ff.ddq_d, ff.voltage, initial_parameters(p, ff))
    return Voltages(path, stored, model_error, model_load)


def profile_for_file(contents: McapContents, option: ProfileLike, strict: bool) -> LoadedProfile:
    """The profile an input file was made with (its attachment); a profile given must be
    that one when `strict` (a file that holds voltages: they were computed on it)."""
    info = read_provenance(contents)
    if option is None:
        if info.profile_text is None:
            return load_profile(None)
        return LoadedProfile(
            parse_profile(info.profile_text, f"{contents.path}:{PROFILE_ATTACHMENT}"),
            f"{contents.path} (attached profile)",
            info.profile_text,
        )
    given = profile_of(option)
    if strict and given.digest != info.profile_digest:
        raise InvalidInputError(
            (f"{contents.path} was made with profile '{info.profile_name}' "
             f"({info.profile_digest[:19]}…), but ", Option("profile", given.source),
             f" is another ({given.digest[:19]}…)"),
            hint=("omit ", Option("profile"), " to use the profile stored in the file, or "
                  "recompute the feedforward with `rtcli feedforward`"),
            argument="profile",
        )  # fmt: skip
    return given


def _path_of(contents: McapContents, profile: LoadedProfile, allow_long: bool) -> NominalPath:
    """The nominal path a file holds, checked against the profile's limits."""
    trajectory = read_trajectory(contents, path_limits(profile.profile))
    check_samples(
        trajectory.samples,
        f"the path of {contents.path}",
        profile.profile.controller.sample_time,
        max_samples(allow_long),
    )
    info = read_provenance(contents)
    kind = info.kind if info.kind in ("trajectory", "teach") else "trajectory"
    return NominalPath(
        trajectory, profile, attachment_text(contents, SPEC_ATTACHMENT), (), kind,
        info.command, dict(info.options),
    )  # fmt: skip


def read_path(
    file: FileLike, *, profile: ProfileLike = None, allow_long: bool = False
) -> NominalPath:
    """The nominal path of any rtcli file that holds one (/trajectory): a trajectory or
    teach file's, or the path a voltages or run file's table follows, on the file's profile
    or `profile`.

    Example: ``rtcli.read_path("run.mcap").t[-1]`` → the path's end, s
    """
    contents = read_mcap(arguments.path("file", file))
    loaded = profile_for_file(contents, arguments.profile_like(profile), strict=False)
    return _path_of(contents, loaded, arguments.flag("allow_long", allow_long))


def path_of(
    path: Path | NominalPath | TeachSession, *, profile: ProfileLike, allow_long: bool
) -> NominalPath:
    """The nominal path of a file, a spec (.yaml; a shipped one by its name), a teach
    session or a path itself."""
    if isinstance(path, TeachSession):
        return path.path
    if isinstance(path, NominalPath):
        return path
    path = resolve(path, "trajectories")
    if path.suffix.lower() in (".yaml", ".yml"):
        return skew_sine(path, profile=profile, allow_long=allow_long)
    return read_path(path, profile=profile, allow_long=allow_long)


def read(
    file: FileLike, *, profile: ProfileLike = None, allow_long: bool = False
) -> NominalPath | Voltages | Run:
    """What an rtcli file holds, as the result that made it: the nominal path of a
    trajectory or teach file, the voltages of a voltages file, the `Run` of a run file
    (its statistics, figures and report; replaying it continues from the voltages and
    parameters its adaptation ended with, `Run.next`). Every CRC is checked and every
    content validated; a foreign, damaged or altered file is an `InvalidInputError`
    naming it.

    Example: ``rtcli.read("run.mcap").parameters["payload"]`` → the identified payload, kg
    """
    name = arguments.path("file", file)
    profile = arguments.profile_like(profile)
    allow_long = arguments.flag("allow_long", allow_long)
    contents = read_mcap(name)
    if not contents.has_topic(STORED_VOLTAGE):
        if not contents.has_topic(TRAJECTORY):
            raise InvalidInputError(
                f"{name}: holds neither /stored_voltage nor /trajectory",
                hint="rtcli reads voltages, run, trajectory and teach files",
            )
        loaded = profile_for_file(contents, profile, strict=False)
        return _path_of(contents, loaded, allow_long)
    voltages = _voltages_of_file(contents, profile, allow_long)
    if read_provenance(contents).kind != "run":
        return voltages
    from rtcli.api.run_files import run_of_file

    return run_of_file(contents, voltages)


def _voltages_of_file(contents: McapContents, profile: ProfileLike, allow_long: bool
                      ) -> Voltages:  # fmt: skip
    """The stored voltages of a voltages or run file (a run's: those it ended with)."""
    loaded = profile_for_file(contents, profile, strict=True)
    path = _path_of(contents, loaded, allow_long)
    stored = read_stored_control(contents, path.trajectory, loaded.profile.arm.max_load)
    meta = contents.metadata
    model_error = metadata_model_error(meta, contents.path)
    model_load = metadata_number(meta, contents.path, "feedforward", "model_load", float)
    lineage = metadata_number(meta, contents.path, "lineage", "generation", int)
    generation = read_run_state(contents).generation or int(lineage or 0)
    info = read_provenance(contents)
    return Voltages(
        path, stored, model_error, float(model_load or 0.0), generation,
        info.command, dict(info.options),
    )  # fmt: skip


def voltages_of(
    source: Source,
    *,
    profile: ProfileLike = None,
    model_error: ModelErrorLike | None = None,
    model_load: float | None = None,
    allow_long: bool = False,
) -> Voltages:
    """What a replay starts from. `source`: a voltages or run file, or `Voltages`, or a
    `Run` (continuing where its adaptation ended); a trajectory or teach file, a spec file
    (a shipped one by its name), a `NominalPath` or a `TeachSession` (their feedforward is
    computed with `model_error` and `model_load`); None: the paper's four-wave path.
    `model_error` and `model_load` apply only where the feedforward is computed."""
    where = "the voltages given"
    if source is None:
        source = skew_sine(shipped_file("trajectories", DEFAULT_PATH), profile=profile,
                           allow_long=allow_long)  # fmt: skip
    elif isinstance(source, str | PathLike):
        file = resolve(arguments.path("source", source), "trajectories")
        where = str(file)
        if file.suffix.lower() in (".yaml", ".yml"):
            source = skew_sine(file, profile=profile, allow_long=allow_long)
        else:
            source = read(file, profile=profile, allow_long=allow_long)
    if isinstance(source, Run):
        if source.diverged:
            when = "" if source.divergence is None else f" at t = {source.divergence.time:.3f} s"
            raise InvalidInputError(
                f"{'the run' if where == 'the voltages given' else where} diverged{when}; "
                "its stored voltages and parameters are no state to continue from",
                hint="replay the voltages or run file it was replayed from",
            )
        source = source.next
    if isinstance(source, TeachSession):
        source = source.path
    if isinstance(source, NominalPath):
        return compute_voltages(
            source, 0.0 if model_error is None else model_error, model_load or 0.0
        )
    if model_error is not None or model_load is not None:
        raise InvalidInputError(
            (Option("model_error"), " and ", Option("model_load"), " apply when replay "
             f"computes the feedforward; {where} already holds one"),
            hint="recompute it with `rtcli feedforward … --model-error F`",
            argument="model_error" if model_error is not None else "model_load",
        )  # fmt: skip
    return source
