"""The simulated 3-D strain-gauge force sensor: recovery, tare, weight, refusals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rtcli.core.profile import DEFAULT_SENSOR, MAX_CONDITION, ForceSensor, force_sensor_problems
from rtcli.core.teach.force_sensor import (
    GRAVITY,
    applied_wrench,
    bridge_voltages,
    calibration_matrix,
    dead_zone,
    estimate_wrench,
    low_pass,
    tare,
    wrench_noise,
)
from rtcli.io.operator_script import parse_force_sensor
from rtcli.io.profile_yaml import load_profile
from rtcli.io.strict_yaml import ProfileError, parse_yaml

TS = 0.007

# The block for profiles/rt-robot.yaml (the numbers of DEFAULT_SENSOR).
PROFILE_BLOCK = """
force_sensor:                  # 3-D force sensor at the arm's free end [§1, §2.1]: bending
                               # beams, strain gauges in 6 full Wheatstone bridges [DS]
  calibration:                 # V/N, bridge voltage per force; rows bridge_1..6, columns
                               # Fx radial, Fy tangential, Fz vertical (6 x 6 adds moments,
                               # V/(N m)); pairs of bridges per axis, 1-3 % cross-talk
    - [0.0500, 0.0012, -0.0008]
    - [-0.0490, 0.0010, 0.0015]
    - [0.0009, 0.0510, -0.0011]
    - [-0.0014, -0.0495, 0.0007]
    - [0.0011, -0.0006, 0.0480]
    - [-0.0007, 0.0013, -0.0505]
  offset: [0.120, -0.080, 0.050, 0.150, -0.110, 0.070]   # V, bridge imbalance (tared)
  drift: [2.0e-5, -1.0e-5, 1.5e-5, -2.0e-5, 1.0e-5, 0.5e-5]  # V/s, thermal drift
  noise: 0.002                 # V RMS per bridge
  adc_range: 10.0              # V, the ADC reads -10..+10 V (200 N full scale)
  adc_resolution: 0.0048828125 # V per LSB: 12 bits over 20 V
  filter_cutoff: 10.0          # Hz, first-order low-pass of the estimated wrench
  tare_time: 0.2               # s averaged at the start, while nobody touches
  handle_mass: 0.4             # kg hanging beyond the sensor (its weight is compensated)
  handle_offset: [0.06, 0.0, -0.02]  # m, its centre of mass in the sensor frame
  admittance:                  # hand guiding in teach mode [CTL]
    turntable_inertia: 3.0     # kg m^2, virtual, driven by tangential force x radius
    turntable_damping: 30.0    # N m s/rad
    arm_mass: 10.0             # kg, virtual, driven by the radial force
    arm_damping: 100.0         # N s/m
    threshold: 1.0             # N: a horizontal force below it moves nothing
    limit_fraction: 0.9        # share of the design velocity/acceleration limits kept
    position_margin: 0.002     # m or rad kept inside the stroke ends and angle limits
"""


def _block(text: str = PROFILE_BLOCK) -> dict[str, object]:
    data = parse_yaml(text, "block")
    assert isinstance(data, dict)
    block = data["force_sensor"]
    assert isinstance(block, dict)
    return block


def test_profile_block_is_the_default_sensor() -> None:
    assert parse_force_sensor(_block(), "block") == DEFAULT_SENSOR
    assert force_sensor_problems(DEFAULT_SENSOR) == []


def test_profile_gives_its_sensor_or_the_default() -> None:
    profile = load_profile().profile
    assert profile.force_sensor == DEFAULT_SENSOR  # the shipped profile's numbers


def _readings(sensor: ForceSensor, force: np.ndarray, t: np.ndarray, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    w = applied_wrench(sensor, force)
    return bridge_voltages(sensor, w, t, rng.standard_normal((t.shape[0], 6)))


def test_recovered_force_equals_the_applied_one_within_the_noise() -> None:
    sensor = DEFAULT_SENSOR
    n = 2000
    t = TS * np.arange(n)
    untouched = _readings(sensor, np.zeros((n, 3)), t, seed=1)
    offset = tare(sensor, untouched[:30])
    rng = np.random.default_rng(2)
    force = rng.uniform(-60.0, 60.0, size=(n, 3))
    est = estimate_wrench(sensor, _readings(sensor, force, t, seed=3), offset)
    sigma = wrench_noise(sensor)
    err = est - force
    drift = np.abs(np.linalg.pinv(calibration_matrix(sensor)) @ np.array(sensor.drift)) * t[-1]
    tare_error = 4.0 * sigma / np.sqrt(30)
    assert np.all(np.abs(err) < 5.0 * sigma + drift + tare_error)
    np.testing.assert_allclose(err.std(axis=0), sigma, rtol=0.15)
    assert np.all(sigma < 0.1)  # N: a few hundredths of a newton per sample


def test_tare_removes_the_offset_and_the_weight_is_compensated() -> None:
    sensor = DEFAULT_SENSOR
    t = TS * np.arange(200)
    v = _readings(sensor, np.zeros((200, 3)), t)
    untared = estimate_wrench(sensor, v, np.zeros(6))
    assert np.abs(untared.mean(axis=0)).max() > 1.0  # N: the offsets alone read as a force
    offset = tare(sensor, v[:30])
    np.testing.assert_allclose(offset, sensor.offset, atol=3e-3)
    tared = estimate_wrench(sensor, v, offset)
    assert np.all(np.abs(tared.mean(axis=0)) < 5.0 * wrench_noise(sensor) / np.sqrt(30))
    # without weight compensation the handle would read as −m g on the vertical axis
    raw = (v - offset) @ np.linalg.pinv(calibration_matrix(sensor)).T
    assert raw[:, 2].mean() == pytest.approx(-sensor.handle_mass * GRAVITY, abs=0.1)


def test_six_by_six_calibration_recovers_moments() -> None:
    c3 = np.array(DEFAULT_SENSOR.calibration)
    c6 = np.zeros((6, 6))
    c6[:, :3] = c3
    # each pair of bridges: the force as their difference, a moment as their sum, V/(N m)
    for col, rows in ((3, (4, 5)), (4, (0, 1)), (5, (2, 3))):
        c6[rows, col] = 0.8
    sensor = dataclasses.replace(DEFAULT_SENSOR, calibration=tuple(map(tuple, c6)))
    assert force_sensor_problems(sensor) == []
    t = TS * np.arange(300)
    offset = tare(sensor, _readings(sensor, np.zeros((30, 3)), t[:30]))
    force = np.tile([10.0, -5.0, 2.0], (300, 1))
    est = estimate_wrench(sensor, _readings(sensor, force, t, seed=5), offset)
    want = applied_wrench(sensor, force) - applied_wrench(sensor, np.zeros((1, 3)))
    np.testing.assert_allclose(est.mean(axis=0), want[0], atol=0.05)


def _refused(calibration: object) -> str:
    block = _block()
    block["calibration"] = calibration
    with pytest.raises(ProfileError) as info:
        parse_force_sensor(block, "rt.yaml")
    return str(info.value)


def test_bad_calibration_is_refused_naming_the_key() -> None:
    good = [list(r) for r in DEFAULT_SENSOR.calibration]
    singular = [[r[0], r[0], r[2]] for r in good]
    message = _refused(singular)
    assert "rt.yaml: force_sensor.calibration: singular" in message
    ill = [[r[0], r[0] * (1.0 + 1e-4 * i), r[2]] for i, r in enumerate(good)]
    message = _refused(ill)
    assert "force_sensor.calibration: ill-conditioned" in message
    assert f"at most {MAX_CONDITION:g}" in message
    assert "6 x 3" in _refused(good[:5])
    assert "6 x 3" in _refused([[*r, 0.0] for r in good])
    assert "6 x 3" in _refused([good[0][:2], *good[1:]])
    assert "expected a number" in _refused([["a", 0.0, 0.0], *good[1:]])


def test_other_sensor_problems_are_named() -> None:
    block = _block()
    block["offset"] = [0.0] * 5
    block["noise"] = -1.0
    block["admittance"] = dict(block["admittance"], limit_fraction=1.5)  # type: ignore[arg-type]
    with pytest.raises(ProfileError) as info:
        parse_force_sensor(block, "rt.yaml")
    text = str(info.value)
    assert "force_sensor.noise: -1 V: expected >= 0" in text
    assert "force_sensor.admittance.limit_fraction" in text
    block["noise"], block["admittance"] = 0.002, _block()["admittance"]
    with pytest.raises(ProfileError, match=r"force_sensor\.offset: 5 values: expected 6"):
        parse_force_sensor(block, "rt.yaml")


def test_dead_zone_and_filter() -> None:
    assert np.array_equal(dead_zone(np.array([0.6, -0.7]), 1.0), np.zeros(2))
    np.testing.assert_allclose(dead_zone(np.array([3.0, 4.0]), 1.0), [2.4, 3.2])
    step = low_pass(DEFAULT_SENSOR, np.ones((200, 1)), TS)
    tau = 1.0 / (2.0 * np.pi * DEFAULT_SENSOR.filter_cutoff)
    k = round(tau / TS)
    assert step[k - 1, 0] == pytest.approx(1.0 - np.exp(-k * TS / tau), rel=1e-9)
    assert step[-1, 0] == pytest.approx(1.0)
