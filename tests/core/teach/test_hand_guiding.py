"""Hand guiding: the operator's session, the admittance, the limits, the taught path."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from rtcli.core.paths.path_limits import path_limits
from rtcli.core.paths.skew_sine_spec import StartPosition
from rtcli.core.paths.teach_path import check_limits, nominal_path, passage_errors
from rtcli.core.paths.trajectory import Trajectory
from rtcli.core.profile import DEFAULT_SENSOR, Profile
from rtcli.core.teach.hand_guiding import (
    OperatorScript,
    RecordedForce,
    TeachRecord,
    admittance_step,
    guiding_limits,
    teach,
)
from rtcli.io.operator_script import load_script, parse_script
from rtcli.io.profile_yaml import load_profile
from rtcli.io.strict_yaml import ProfileError

TRAJECTORIES = Path(__file__).resolve().parents[3] / "trajectories"
SESSION = TRAJECTORIES / "operator-four-points.yaml"
OPERATOR_SCRIPTS = sorted(TRAJECTORIES.glob("operator-*.yaml"))


@pytest.fixture(scope="module")
def profile() -> Profile:
    return load_profile().profile


@pytest.fixture(scope="module")
def session(profile: Profile) -> tuple[OperatorScript, TeachRecord, Trajectory]:
    script = load_script(SESSION, path_limits(profile), DEFAULT_SENSOR).script
    record = teach(profile, script, DEFAULT_SENSOR, np.random.default_rng(0))
    start = int(np.searchsorted(record.t, record.touch - 1e-9))
    path = nominal_path(record.t, record.q_measured[:, 1:], start, record.motion_end, 0.007)
    return script, record, path


def test_every_operator_script_loads(profile: Profile) -> None:
    assert SESSION in OPERATOR_SCRIPTS
    for file in OPERATOR_SCRIPTS:
        load_script(file, path_limits(profile), DEFAULT_SENSOR)


def test_the_taught_path_passes_each_point_within_the_tolerance(
    session: tuple[OperatorScript, TeachRecord, Trajectory],
) -> None:
    script, record, path = session
    assert 15.0 < record.t[-1] < 25.0  # a typical session
    points = np.array([[p.turntable, p.arm] for p in script.points])
    np.testing.assert_array_equal(record.points, points)
    tol = np.array([script.tolerance.turntable, script.tolerance.arm])
    errors = passage_errors(path, points, tol)
    assert np.all(errors <= tol), errors


def test_the_taught_path_is_smooth_at_rest_and_within_the_limits(
    profile: Profile, session: tuple[OperatorScript, TeachRecord, Trajectory]
) -> None:
    script, record, path = session
    assert path.t[0] == 0.0
    np.testing.assert_allclose(np.diff(path.t), 0.007, rtol=1e-9)
    start = np.array([script.start.turntable, script.start.arm])
    np.testing.assert_allclose(path.q[0], start, atol=2e-5)  # the encoders' reading
    for k in (0, -1):
        assert np.array_equal(path.dq[k], np.zeros(2))
        assert np.array_equal(path.ddq[k], np.zeros(2))
    # velocities and accelerations are the derivatives of the positions
    for lower, upper in ((path.q, path.dq), (path.dq, path.ddq)):
        numeric = np.gradient(lower, path.t, axis=0)
        scale = np.abs(upper).max(axis=0)
        assert np.all(np.abs(numeric - upper).max(axis=0) < 0.02 * scale)
    check_limits(path, path_limits(profile))
    assert path.segments.shape == (len(script.points), 2)
    assert not record.clamped.any()


def test_the_vertical_force_moves_nothing_and_the_sensor_follows_the_hand(
    session: tuple[OperatorScript, TeachRecord, Trajectory],
) -> None:
    script, record, _ = session
    touching = (record.t > record.touch + 0.5) & (record.t < record.release)
    assert np.all(record.applied[touching, 2] == script.hand.vertical_force)
    # the filtered estimate lags the hand by the filter's time constant, no more
    lag = round(1.0 / (2.0 * np.pi * DEFAULT_SENSOR.filter_cutoff) / 0.007)
    err = record.wrench[lag:, :2][touching[:-lag]] - record.applied[:-lag, :2][touching[:-lag]]
    assert np.abs(err).max() < 0.1 * np.abs(record.applied[:, :2]).max()


def _recorded(
    start: tuple[float, float], rows: list[list[float]], after: float = 0.5
) -> OperatorScript:
    return OperatorScript(
        start=StartPosition(turntable=start[0], arm=start[1]),
        rest_before=0.5,
        rest_after=after,
        recorded_force=RecordedForce(samples=tuple(tuple(r) for r in rows)),
    )


def test_no_motion_without_touch(profile: Profile) -> None:
    # a light touch below the threshold (0.7 N of 1 N, plus the sensor's noise and drift)
    script = _recorded(
        (0.3, 0.05), [[0.5, 0.0, 0.0, 0.0], [0.6, 0.4, 0.55, -5.0], [2.0, 0.4, 0.55, -5.0]]
    )
    record = teach(profile, script, DEFAULT_SENSOR, np.random.default_rng(3))
    assert np.array_equal(record.q_command, np.tile([0.3, 0.05], (record.t.shape[0], 1)))
    assert np.array_equal(record.dq_command, np.zeros_like(record.dq_command))
    assert np.array_equal(record.ddq_command, np.zeros_like(record.ddq_command))
    assert record.motion_end == 0
    assert np.abs(record.wrench[:, 2] + 5.0).min() < 0.2  # it did feel the vertical push


def test_the_guided_motion_is_clamped_at_the_stroke_end(profile: Profile) -> None:
    script = _recorded(
        (0.0, 0.25), [[0.5, 0.0, 0.0, 0.0], [0.6, 40.0, 40.0, 0.0], [2.5, 40.0, 40.0, 0.0]]
    )
    record = teach(profile, script, DEFAULT_SENSOR, np.random.default_rng(4))
    limits = guiding_limits(profile, DEFAULT_SENSOR)
    assert record.q_command[:, 1].max() <= limits.upper[1]
    assert record.q_command[:, 1].max() == pytest.approx(limits.upper[1], abs=1e-6)
    assert record.q_measured[:, 2].max() <= profile.arm.stroke_max
    assert np.all(np.abs(record.dq_command) <= limits.velocity + 1e-12)
    assert np.all(np.abs(record.ddq_command) <= limits.acceleration + 1e-9)
    assert record.clamped[:, 1].any()


def test_admittance_step() -> None:
    limits = guiding_limits(load_profile().profile, DEFAULT_SENSOR)
    mass, damping = np.array([3.0, 10.0]), np.array([30.0, 100.0])
    p = np.array([0.1, 0.0])
    same = admittance_step(mass, damping, np.zeros(2), p, np.zeros(2), limits, 0.007)
    assert np.array_equal(same[0], p) and np.array_equal(same[1], np.zeros(2))
    assert not same[3].any()
    # a steady drive reaches the velocity D⁻¹ F
    v = np.zeros(2)
    for _ in range(300):
        p, v, _a, clamped = admittance_step(
            mass, damping, np.array([3.0, 10.0]), p, v, limits, 0.007
        )
    np.testing.assert_allclose(v, [0.1, 0.1], rtol=1e-6)
    assert not clamped.any()


def test_script_problems_name_their_keys(profile: Profile) -> None:
    text = SESSION.read_text()
    bad = text.replace("arm: 0.25}", "arm: 0.40}").replace("rest_before: 0.5", "rest_before: 0.2")
    with pytest.raises(ProfileError) as info:
        parse_script(bad, "op.yaml", path_limits(profile), DEFAULT_SENSOR)
    assert info.value.message == "op.yaml: 2 problems"  # each below it, by its key
    details = info.value.details
    assert "points[1].arm: 0.4 m: expected -0.268 to 0.363 m" in details
    assert any(d.startswith("rest_before: 0.2 s: expected at least 0.3 s") for d in details)
    with pytest.raises(ProfileError, match=r"hand\.speed: 0 m/s: expected > 0"):
        parse_script(
            text.replace("speed: 0.25", "speed: 0"), "op.yaml", path_limits(profile), DEFAULT_SENSOR
        )
    none = "start: {turntable: 0.0, arm: 0.0}\n"
    with pytest.raises(ProfileError, match="points: empty"):
        parse_script(none, "op.yaml", path_limits(profile), DEFAULT_SENSOR)


def test_same_seed_same_session(profile: Profile) -> None:
    script = _recorded(
        (0.0, 0.0), [[0.5, 0.0, 0.0, 0.0], [0.7, 10.0, 5.0, 0.0], [1.0, 0.0, 0.0, 0.0]]
    )
    a = teach(profile, script, DEFAULT_SENSOR, np.random.default_rng(7))
    b = teach(profile, script, DEFAULT_SENSOR, np.random.default_rng(7))
    c = teach(
        profile, script, dataclasses.replace(DEFAULT_SENSOR, noise=0.0), np.random.default_rng(7)
    )
    assert np.array_equal(a.bridges, b.bridges) and np.array_equal(a.q_measured, b.q_measured)
    assert not np.array_equal(a.bridges, c.bridges)
