"""The computed-torque feedforward of a path, and its replay on the simulated robot."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from os import PathLike
from typing import Any

from rtcli.api import arguments
from rtcli.api.inputs import (
    ModelErrorLike,
    ProfileLike,
    Source,
    compute_voltages,
    model_error_from,
    path_of,
    voltages_of,
)
from rtcli.api.results import NominalPath, Run, TeachSession, Voltages
from rtcli.core.control.replay import ReplaySettings, check_settings
from rtcli.core.control.replay import replay as run_replay
from rtcli.core.errors import ArgumentError

Progress = Callable[[int, int], None]
"""Called with (samples done, samples in all) as a replay goes."""


def feedforward(
    path: str | PathLike[str] | NominalPath | TeachSession,
    *,
    model_error: ModelErrorLike = 0.0,
    model_load: float = 0.0,
    profile: ProfileLike = None,
    allow_long: bool = False,
) -> Voltages:
    """The computed torque of the 3-DOF control model along a path, as the motor voltages
    a replay starts from. `path`: an rtcli file with a path (a trajectory or teach file's,
    or the path of a voltages or run file), a `NominalPath` or a `TeachSession`;
    or a trajectory spec (.yaml; a shipped one by its name, e.g. ``four-waves.yaml``);
    `model_error` F makes the control model's parameters (1 + F) × the robot's (-0.3: 30 %
    low, the paper's robustness test; "-0.3,back_emf=0": every group of them but the
    back-EMF constant, `rtcli.core.control.model_error`); `model_load` is the payload
    (kg) it assumes; `profile` replaces a file's attached one. Refused where a motor would
    need more than its amplifier's limit.

    Example: ``rtcli.feedforward("four-waves.yaml", model_error=-0.3).voltage`` → (N, 2) V
    """
    path = path_of(
        arguments.result_or_path("path", path, (NominalPath, TeachSession), "a path file"),
        profile=arguments.profile_like(profile),
        allow_long=arguments.flag("allow_long", allow_long),
    )
    model_error = model_error_from(model_error)
    model_load = arguments.real("model_load", model_load, "kg")
    voltages = compute_voltages(path, model_error, model_load)
    options = {"model_error": voltages.model_error.text(), "model_load": repr(model_load)}
    return Voltages(
        voltages.path,
        voltages.stored,
        voltages.model_error,
        model_load,
        0,
        "rtcli.feedforward",
        options,
    )


def replay(
    source: Source = None,
    *,
    load: float = 0.0,
    adaptive: bool = False,
    plant: str = "simulation",
    no_feedforward: bool = False,
    structure: str | None = None,
    generations: int = 1,
    update_every: int | None = None,
    adaptation_scale: float | None = None,
    computation_delay: float | None = None,
    model_error: ModelErrorLike | None = None,
    model_load: float | None = None,
    seed: int = 0,
    profile: ProfileLike = None,
    allow_long: bool = False,
    progress: Progress | None = None,
) -> Run:
    """Replay a path's stored voltages on the simulated robot with the 7 ms PD loop,
    adapting the control parameters on-line when `adaptive` (MRAC).

    source: voltages or a run to continue from, a path, a file or a spec (see
    `rtcli.api.inputs.voltages_of`; None: the paper's four-wave path). load: the real
    payload at the arm's tip, kg; plant: "simulation" (5 DOF) or "extended" (11 DOF);
    no_feedforward: PD control alone; structure ("payload" or "paper"), update_every (N
    samples) and adaptation_scale override the profile's adaptation, computation_delay
    (s, 0 to the sample time) the board's; generations: replay
    N times in succession, each from the last one's voltages and parameters, and return
    the last run (`replays` returns every one); model_error and model_load: the control
    model's, where the feedforward is computed here; seed: the tachogenerators' noise. A
    run that diverges is returned (`Run.diverged`), not raised. The options are those of
    `rtcli replay`, named as there (``--update-every`` is `update_every`).

    Example: ``rtcli.replay(load=50, adaptive=True).rms["arm"]`` → RMS arm error, m
    """
    settings = settings_of(
        load=load, adaptive=adaptive, plant=plant, no_feedforward=no_feedforward,
        structure=structure, update_every=update_every, adaptation_scale=adaptation_scale,
        computation_delay=computation_delay, seed=seed,
    )  # fmt: skip
    count = arguments.check_generations(generations)
    progress = arguments.progress("progress", progress)
    voltages = _start(source, profile, model_error, model_load, allow_long)
    return _series(voltages, settings, count, progress)[-1]


def settings_of(
    *,
    load: Any = 0.0,
    adaptive: Any = False,
    plant: Any = "simulation",
    no_feedforward: Any = False,
    structure: Any = None,
    update_every: Any = None,
    adaptation_scale: Any = None,
    computation_delay: Any = None,
    seed: Any = 0,
) -> ReplaySettings:
    """The replay settings of `replay`'s options, each checked (`rtcli.api.arguments`);
    the load and the delay against the robot by `replay_voltages`."""
    settings = arguments.replay_settings(
        load=load, adaptive=adaptive, plant=plant, no_feedforward=no_feedforward,
        structure=structure, update_every=update_every, adaptation_scale=adaptation_scale,
        seed=seed,
    )  # fmt: skip
    delay = arguments.optional(arguments.real, "computation_delay", computation_delay)
    return dataclasses.replace(settings, computation_delay=delay)


def check_replay(voltages: Voltages, settings: ReplaySettings) -> None:
    """Refuse settings the robot of `voltages` cannot run (a load beyond the arm's
    rating, a computation delay beyond its sample time), before anything runs (a progress
    bar included)."""
    profile = voltages.profile.profile
    arguments.check_replay_settings(profile, settings)
    delay, ts = settings.computation_delay, profile.controller.sample_time
    if delay is not None and not 0.0 <= delay <= ts:
        raise ArgumentError(
            "computation_delay", delay, f"expected 0 to the sample time, {ts:g} s", unit="s"
        )


def replay_voltages(
    voltages: Voltages, settings: ReplaySettings, progress: Progress | None = None
) -> Run:
    """One replay of `voltages` with `settings`: the next generation of its lineage (with
    a warning when its error grows wave over wave, `growth_warning`)."""
    profile = voltages.profile.profile
    check_replay(voltages, settings)
    check_settings(profile, settings)
    result = run_replay(profile, voltages.schedule(), settings, progress)
    run = Run(voltages, settings, voltages.generation + 1, result, options=_options(settings))
    warning = growth_warning(run) if settings.adaptive else None
    return run if warning is None else dataclasses.replace(run, warnings=(warning,))


def replays(
    source: Source = None,
    *,
    generations: int,
    load: float = 0.0,
    adaptive: bool = False,
    plant: str = "simulation",
    no_feedforward: bool = False,
    structure: str | None = None,
    update_every: int | None = None,
    adaptation_scale: float | None = None,
    computation_delay: float | None = None,
    model_error: ModelErrorLike | None = None,
    model_load: float | None = None,
    seed: int = 0,
    profile: ProfileLike = None,
    allow_long: bool = False,
) -> tuple[Run, ...]:
    """`generations` successive replays (`replay`'s options), each starting from the
    voltages and parameters the last one ended with: teach once, replay many times. A run
    that diverges ends the series (it is the last).

    Example: ``[r.rms["turntable"] for r in rtcli.replays(generations=5, load=50,
    adaptive=True)]`` → falling to the encoder's floor
    """
    settings = settings_of(
        load=load, adaptive=adaptive, plant=plant, no_feedforward=no_feedforward,
        structure=structure, update_every=update_every, adaptation_scale=adaptation_scale,
        computation_delay=computation_delay, seed=seed,
    )  # fmt: skip
    count = arguments.check_generations(generations)
    voltages = _start(source, profile, model_error, model_load, allow_long)
    return _series(voltages, settings, count, None)


def _start(source: Any, profile: Any, model_error: Any, model_load: Any, allow_long: Any
           ) -> Voltages:  # fmt: skip
    """What a replay starts from, its arguments checked."""
    return voltages_of(
        arguments.result_or_path(
            "source", source, (NominalPath, TeachSession, Voltages, Run), "a file or a spec"
        ) if source is not None else None,
        profile=arguments.profile_like(profile),
        model_error=None if model_error is None else model_error_from(model_error),
        model_load=arguments.optional(arguments.real, "model_load", model_load),
        allow_long=arguments.flag("allow_long", allow_long),
    )  # fmt: skip


def _series(voltages: Voltages, settings: ReplaySettings, generations: int,
            progress: Progress | None) -> tuple[Run, ...]:  # fmt: skip
    """`generations` replays in succession; a diverged one ends the series."""
    return tuple(series(voltages, settings, generations, lambda _k: progress))


def series(
    voltages: Voltages,
    settings: ReplaySettings,
    generations: int,
    progress_of: Callable[[int], Progress | None] = lambda _k: None,
) -> Iterator[Run]:
    """The replays of a series, one at a time as each ends (`replays` keeps them all,
    `replay` the last, `rtcli replay --generations` writes each): each from the voltages
    and parameters the last one ended with; a diverged one ends the series; a run whose
    error has drifted above the series' best (`drift_warning`) says so. `progress_of(k)`
    gives the progress callback of replay k (0-based)."""
    check_replay(voltages, settings)
    best: dict[str, tuple[float, int]] = {}
    for k in range(generations):
        run = replay_voltages(voltages, settings, progress_of(k))
        warning = drift_warning(run, best) if settings.adaptive else None
        if warning is not None:
            run = dataclasses.replace(run, warnings=(*run.warnings, warning))
        yield run
        if run.diverged:
            return
        voltages = run.next


GROWTH = 3.0
"""An adaptive run whose last wave's RMS error is this many times its first wave's has
made things worse: a warning (its adaptation gains may be too high for the path)."""
DRIFT = 3.0
"""A run of a series whose RMS error is this many times the series' best so far has
drifted: a warning (and a sweep row's state), short of a divergence."""


def growth_warning(run: Run) -> str | None:
    """The warning of a run whose error grows wave over wave (`GROWTH`), else None."""
    per_wave = run.per_wave
    if not per_wave or len(per_wave["turntable"]) < 2:
        return None
    worse = []
    for axis, unit in (("turntable", "rad"), ("arm", "m")):
        first, last = per_wave[axis][0], per_wave[axis][-1]
        if math.isfinite(first) and math.isfinite(last) and last > GROWTH * first:
            worse.append(f"{axis} {first:.3g} → {last:.3g} {unit}")
    if not worse:
        return None
    return (
        "the adaptive run ends worse than it began (RMS of the first and the last wave: "
        + ", ".join(worse)
        + "); its adaptation gains may be too high for this path"
    )


def drift_warning(run: Run, best: dict[str, tuple[float, int]]) -> str | None:
    """The warning of a run of a series whose RMS error has grown beyond `DRIFT` × the
    series' best (`best`: per axis the smallest RMS so far and its generation, updated)."""
    drifted = []
    for axis, unit in (("turntable", "rad"), ("arm", "m")):
        value = run.rms.get(axis, math.nan)
        if not math.isfinite(value):
            continue
        low, at = best.get(axis, (math.inf, 0))
        if value > DRIFT * low:
            drifted.append(f"the {axis}'s RMS {value:.3g} {unit} is {value / low:.1f}× its best, "
                           f"{low:.3g} {unit} at replay {at}")  # fmt: skip
        if value < low:
            best[axis] = (value, run.generation)
    if not drifted:
        return None
    return f"replay {run.generation}: " + "; ".join(drifted) + ": the adaptation drifts"


def slow_loop_warning() -> str | None:
    """Why replays here run the Python loop (no C compiler built the compiled one), or None.

    Example: ``rtcli.api.replaying.slow_loop_warning()`` → None where ``cc`` works
    """
    from rtcli.core.control import compiled_loop

    if compiled_loop.available():
        return None
    return (
        f"{compiled_loop.unavailable_reason()}; replays run the Python loop, about 100× "
        "slower than the compiled one"
    )


def check_generations(generations: int) -> None:
    """A series of replays has at least one, at most `MAX_GENERATIONS`
    (`rtcli.api.arguments.check_generations`)."""
    arguments.check_generations(generations)


def _options(settings: ReplaySettings) -> Mapping[str, str]:
    """The options record of a replay made from Python."""
    return {
        "load": repr(settings.load),
        "plant": settings.plant,
        "adaptive": str(settings.adaptive),
        "no_feedforward": str(not settings.feedforward),
        "structure": settings.structure or "",
        "update_every": "" if settings.update_every is None else str(settings.update_every),
        "adaptation_scale": ""
        if settings.adaptation_scale is None
        else repr(settings.adaptation_scale),
        "computation_delay": ""
        if settings.computation_delay is None
        else repr(settings.computation_delay),
        "seed": str(settings.seed),
    }
