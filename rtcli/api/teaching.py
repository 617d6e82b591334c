"""Teach mode: a simulated operator leads the arm by its force sensor; the recorded
motion, smoothed, is the nominal path."""

from __future__ import annotations

from os import PathLike

import numpy as np

from rtcli.api import arguments
from rtcli.api.inputs import ProfileLike, profile_of
from rtcli.api.results import NominalPath, TeachSession
from rtcli.core.errors import InvalidInputError, Option
from rtcli.core.limits import max_samples
from rtcli.core.paths.path_limits import path_limits
from rtcli.core.paths.teach_path import check_limits, nominal_path, passage_errors
from rtcli.core.teach.hand_guiding import teach as simulate_session
from rtcli.io.operator_script import load_script
from rtcli.io.robot_files import as_stored


class MissedPointsError(InvalidInputError):
    """A taught path passes a point of the script farther than its tolerance."""


def teach(
    script: str | PathLike[str],
    *,
    seed: int = 0,
    profile: ProfileLike = None,
    allow_missed_points: bool = False,
    allow_long: bool = False,
) -> TeachSession:
    """Simulate the teach session of an operator script (a shipped one by its name): the
    hand, the 3-D force sensor and the admittance lead the arm through the script's points;
    the smoothed recording is the nominal path (`TeachSession.path`). `seed`: the sensor's
    and the tachogenerator's noise. A path that misses a point beyond the script's
    tolerance is a `MissedPointsError` unless `allow_missed_points`.

    Example: ``rtcli.teach("operator-four-points.yaml").path.t[-1]`` → the path's end, s
    """
    file, seed = arguments.path("script", script), arguments.check_seed(seed)
    allow_missed_points = arguments.flag("allow_missed_points", allow_missed_points)
    allow_long = arguments.flag("allow_long", allow_long)
    loaded = profile_of(profile)
    p = loaded.profile
    limits = path_limits(p)
    operator = load_script(file, limits, p.force_sensor)
    record = simulate_session(
        p, operator.script, p.force_sensor, np.random.default_rng(seed), max_samples(allow_long)
    )
    start = int(np.searchsorted(record.t, record.touch - 1e-9))
    ts = p.controller.sample_time
    path = nominal_path(record.t, record.q_measured[:, 1:], start, record.motion_end, ts)
    trajectory = as_stored(path)  # as its file gives it back
    check_limits(trajectory, limits)
    tolerance = np.array([operator.script.tolerance.turntable, operator.script.tolerance.arm])
    passage = passage_errors(trajectory, record.points, tolerance)
    missed = tuple(i + 1 for i, e in enumerate(passage) if np.any(e > tolerance))
    session = TeachSession(
        NominalPath(trajectory, loaded, operator.text, (), "teach", "rtcli.teach",
                    {"script": str(file), "seed": str(seed)}),
        record, operator.text, passage, tolerance, missed, seed,
    )  # fmt: skip
    if missed and not allow_missed_points:
        raise MissedPointsError(
            f"the taught path misses point(s) {', '.join(map(str, missed))} of "
            f"{passage.shape[0]} (worst passage {passage_text(session)})",
            hint=(
                f"{clamp_text(session)}; " if record.clamped.any() else "",
                "a lower hand.speed, more dwell or a firmer grip (hand.stiffness) help; ",
                Option("allow_missed_points", True), " writes the path anyway",
            ),
        )  # fmt: skip
    return session


def passage_text(session: TeachSession) -> str:
    """'0.00013 rad, 0.00012 m; tolerance 0.001 rad, 0.001 m': the worst passage."""
    tol = session.tolerance
    worst = session.passage.max(axis=0) if session.passage.shape[0] else np.zeros(2)
    return f"{worst[0]:.2g} rad, {worst[1]:.2g} m; tolerance {tol[0]:g} rad, {tol[1]:g} m"


def clamp_text(session: TeachSession) -> str:
    """What the design limits clamped of the guided motion."""
    clamps = session.record.clamped.sum(axis=0)
    return (
        f"the guided motion was clamped at the design limits for {clamps[0]} (turntable) "
        f"and {clamps[1]} (arm) samples"
    )
