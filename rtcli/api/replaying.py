"""The computed-torque feedforward of a path, and its replay on the simulated robot."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

from rtcli.api.inputs import (
    ModelErrorLike,
    ProfileLike,
    Source,
    compute_voltages,
    read_path,
    voltages_of,
)
from rtcli.api.results import NominalPath, Run, TeachSession, Voltages
from rtcli.core.control.replay import PLANTS, ReplaySettings, check_settings
from rtcli.core.control.replay import replay as run_replay
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_GENERATIONS

Progress = Callable[[int, int], None]
"""Called with (samples done, samples in all) as a replay goes."""


def feedforward(
    path: str | Path | NominalPath | TeachSession,
    *,
    model_error: ModelErrorLike = 0.0,
    model_load: float = 0.0,
    profile: ProfileLike = None,
    allow_long: bool = False,
) -> Voltages:
    """The computed torque of the 3-DOF control model along a path, as the motor voltages
    a replay starts from. `path`: an rtcli file with a path (a trajectory or teach file's,
    or the path of a voltages or run file), a `NominalPath` or a `TeachSession`;
    `model_error` F makes the control model's parameters (1 + F) × the robot's (-0.3: 30 %
    low, the paper's robustness test; "-0.3,back_emf=0": every group of them but the
    back-EMF constant, `rtcli.core.control.model_error`); `model_load` is the payload
    (kg) it assumes; `profile` replaces a file's attached one. Refused where a motor would
    need more than its amplifier's limit.

    Example: ``rtcli.feedforward(rtcli.skew_sine(), model_error=-0.3).voltage`` → (N, 2) V
    """
    if isinstance(path, TeachSession):
        path = path.path
    if not isinstance(path, NominalPath):
        path = read_path(path, profile=profile, allow_long=allow_long)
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
    update_every: int | None = None,
    adaptation_scale: float | None = None,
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
    samples) and adaptation_scale override the profile's adaptation; model_error and
    model_load: the control model's, where the feedforward is computed here; seed: the
    tachogenerators' noise. A run that diverges is returned (`Run.diverged`), not raised.

    Example: ``rtcli.replay(load=50, adaptive=True).rms["arm"]`` → RMS arm error, m
    """
    voltages = voltages_of(
        source, profile=profile, model_error=model_error, model_load=model_load,
        allow_long=allow_long,
    )  # fmt: skip
    settings = settings_of(
        load=load, adaptive=adaptive, plant=plant, no_feedforward=no_feedforward,
        structure=structure, update_every=update_every, adaptation_scale=adaptation_scale,
        seed=seed,
    )  # fmt: skip
    return replay_voltages(voltages, settings, progress)


def settings_of(
    *,
    load: float = 0.0,
    adaptive: bool = False,
    plant: str = "simulation",
    no_feedforward: bool = False,
    structure: str | None = None,
    update_every: int | None = None,
    adaptation_scale: float | None = None,
    seed: int = 0,
) -> ReplaySettings:
    """The replay settings of `replay`'s options (the plant and the seed checked here,
    the rest against the profile by `replay_voltages`)."""
    if plant not in PLANTS:
        raise InvalidInputError(f"--plant {plant!r}: expected one of {', '.join(PLANTS)}")
    if seed < 0:
        raise InvalidInputError(f"--seed {seed}: expected an integer >= 0")
    return ReplaySettings(
        load=float(load),
        plant=plant,
        feedforward=not no_feedforward,
        adaptive=adaptive,
        structure=structure,
        update_every=update_every,
        adaptation_scale=adaptation_scale,
        seed=seed,
    )


def replay_voltages(
    voltages: Voltages, settings: ReplaySettings, progress: Progress | None = None
) -> Run:
    """One replay of `voltages` with `settings`: the next generation of its lineage."""
    profile = voltages.profile.profile
    check_settings(profile, settings)
    result = run_replay(profile, voltages.schedule(), settings, progress)
    return Run(voltages, settings, voltages.generation + 1, result, options=_options(settings))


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
    check_generations(generations)
    voltages = voltages_of(
        source, profile=profile, model_error=model_error, model_load=model_load,
        allow_long=allow_long,
    )  # fmt: skip
    settings = settings_of(
        load=load, adaptive=adaptive, plant=plant, no_feedforward=no_feedforward,
        structure=structure, update_every=update_every, adaptation_scale=adaptation_scale,
        seed=seed,
    )  # fmt: skip
    runs: list[Run] = []
    for _ in range(generations):
        run = replay_voltages(voltages, settings)
        runs.append(run)
        if run.diverged:
            break
        voltages = run.next
    return tuple(runs)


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
    """A series of replays has at least one, at most `MAX_GENERATIONS`."""
    if not 1 <= generations <= MAX_GENERATIONS:
        raise InvalidInputError(
            f"--generations {generations}: expected an integer from 1 to MAX_GENERATIONS = "
            f"{MAX_GENERATIONS:,} (rtcli/core/limits.py)"
        )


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
        "seed": str(settings.seed),
    }
