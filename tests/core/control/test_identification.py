"""The payload identified from a run's arm motor: exact on its own model, honest about its
uncertainty, and right on the simulated robot whatever the control model.

The figures of the simulated cases are measured (10 adaptive replays each, the identified
payload of the 10th; profiles/rt-robot.yaml, one sample of computation delay):

    model    path        25 kg          50 kg
    +0 %     skew-sine   25.6 ± 2.3     50.6 ± 2.2
    -30 %    skew-sine   25.8 ± 3.0     50.9 ± 3.0
    +30 %    skew-sine   25.6 ± 2.9     50.7 ± 2.9
    -30 %    four waves  25.3 ± 1.4     50.5 ± 1.4
    +30 %    four waves  25.5 ± 1.3     50.6 ± 1.3

while the adaptation's payload parameter at +30 % on four waves ends at 58.5 kg. The first
replay of a model 30 % off tracks with transients too large to tell the payload (± 30-40 kg
measured): it is not claimed.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from rtcli.core.control.identification import (
    MAX_UNCERTAINTY,
    ArmConstants,
    PayloadIdentification,
    identify_payload,
)
from rtcli.core.control.model_error import ModelError
from rtcli.core.control.parameters import PAYLOAD
from rtcli.core.control.replay import ReplaySettings, replay
from rtcli.io.run_summary import arm_constants, delay_lag
from tests.physics import default_profile, schedule_for, shipped_path

CONSTANTS = ArmConstants(
    volts_per_torque=2.0,
    spindle_ratio=300.0,
    arm_offset=0.1,
    tip_offset=0.6,
    friction_speed=0.01,
    max_load=50.0,
)
ARM_MASS, PAYLOAD_KG, TOTAL_MASS, DAMPING, FRICTION = 20.0, 35.0, 140.0, 30.0, 2.0


def motions(n: int = 2000, dt: float = 0.007) -> tuple[np.ndarray, ...]:
    """An arm moving out and back while the table turns (x, ẋ, ẍ, φ̇)."""
    t = np.arange(n) * dt
    w = 2 * np.pi / (n * dt)
    x = 0.4 + 0.3 * np.sin(w * t)
    dx = 0.3 * w * np.cos(w * t)
    ddx = -0.3 * w * w * np.sin(w * t)
    dphi = 1.2 * np.sin(2 * w * t + 0.3)
    return x, dx, ddx, dphi


def voltage_of(x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    """The arm motor's voltage of the fit's own model (identification's docstring)."""
    c = CONSTANTS
    k = c.volts_per_torque / c.spindle_ratio
    radial = ARM_MASS * (x + c.arm_offset) + PAYLOAD_KG * (x + c.tip_offset)
    return (
        k * (TOTAL_MASS * ddx - radial * dphi**2)
        + DAMPING * dx
        + FRICTION * np.tanh(dx / c.friction_speed)
    )


def test_the_fit_recovers_its_own_model_exactly() -> None:
    x, dx, ddx, dphi = motions()
    found = identify_payload(x, dx, ddx, dphi, voltage_of(x, dx, ddx, dphi), 0, CONSTANTS)
    assert found.identified
    assert found.payload == pytest.approx(PAYLOAD_KG, rel=1e-9)
    assert found.arm_mass == pytest.approx(ARM_MASS, rel=1e-9)


def test_the_voltage_is_read_lag_samples_before_the_motion_it_moved() -> None:
    x, dx, ddx, dphi = motions()
    u = voltage_of(x, dx, ddx, dphi)
    delayed = np.concatenate([u[1:], [0.0]])  # u[k] moves the motion of sample k + 1
    assert identify_payload(x, dx, ddx, dphi, delayed, 1, CONSTANTS).payload == pytest.approx(
        PAYLOAD_KG, rel=1e-9
    )


def test_the_uncertainty_is_one_standard_deviation_of_correlated_noise() -> None:
    """Over 200 noise draws (low-passed, so the residuals are correlated: the naive
    standard error would be several times too small) the estimates spread as the stated
    uncertainty says, within 25 %, and about 68 % fall within one of it."""
    x, dx, ddx, dphi = motions()
    u = voltage_of(x, dx, ddx, dphi)
    rng = np.random.default_rng(7)
    kernel = np.ones(12) / 12.0
    found = [
        identify_payload(
            x, dx, ddx, dphi,
            u + np.convolve(rng.normal(0.0, 0.5, u.shape[0]), kernel, mode="same"),
            0, CONSTANTS,
        )
        for _ in range(200)
    ]  # fmt: skip
    payloads = np.array([f.payload for f in found])
    stated = float(np.median([f.uncertainty for f in found]))
    assert np.std(payloads) == pytest.approx(stated, rel=0.25)
    within = np.mean(np.abs(payloads - PAYLOAD_KG) <= np.array([f.uncertainty for f in found]))
    assert 0.55 <= within <= 0.8


def test_a_table_that_does_not_turn_identifies_nothing() -> None:
    x, dx, ddx, dphi = motions()
    still = np.zeros_like(dphi)
    found = identify_payload(x, dx, ddx, still, voltage_of(x, dx, ddx, still), 0, CONSTANTS)
    assert (found.identified, found.uncertainty, found.reason) == (
        False, math.inf, "the path does not move the arm while the table turns"
    )  # fmt: skip


def test_a_run_that_is_not_finite_or_too_short_identifies_nothing() -> None:
    x, dx, ddx, dphi = motions()
    u = voltage_of(x, dx, ddx, dphi)
    u[100] = np.nan
    assert identify_payload(x, dx, ddx, dphi, u, 0, CONSTANTS).reason == (
        "the run's path or voltages are not finite"
    )
    short = identify_payload(x[:40], dx[:40], ddx[:40], dphi[:40], u[:40], 0, CONSTANTS)
    assert (short.identified, short.reason) == (False, "too short a run")


@cache
def tenth_replay(path: str, error: float, load: float) -> tuple[PayloadIdentification, float]:
    """(The payload identified from the 10th adaptive replay, the adaptation's parameter)."""
    profile = default_profile()
    trajectory = shipped_path(path)
    schedule = schedule_for(trajectory, model_error=ModelError.uniform(error))
    for _ in range(10):
        run = replay(profile, schedule, ReplaySettings(load=load, adaptive=True))
        schedule = run.next_schedule
    k = run.t.shape[0]
    found = identify_payload(
        trajectory.q[:k, 1], trajectory.dq[:k, 1], trajectory.ddq[:k, 1], trajectory.dq[:k, 0],
        run.u_applied[:, 1], delay_lag(profile), arm_constants(profile),
    )  # fmt: skip
    return found, float(run.final_parameters[PAYLOAD])


CASES = [
    ("skew-sine.yaml", 0.0, 25.0, 2.3),
    ("skew-sine.yaml", 0.0, 50.0, 2.2),
    ("skew-sine.yaml", -0.3, 25.0, 3.0),
    ("skew-sine.yaml", -0.3, 50.0, 3.0),
    ("skew-sine.yaml", 0.3, 25.0, 2.9),
    ("skew-sine.yaml", 0.3, 50.0, 2.9),
    ("four-waves.yaml", -0.3, 25.0, 1.4),
    ("four-waves.yaml", -0.3, 50.0, 1.4),
    ("four-waves.yaml", 0.3, 25.0, 1.3),
    ("four-waves.yaml", 0.3, 50.0, 1.3),
]


@pytest.mark.parametrize(("path", "error", "load", "uncertainty"), CASES)
def test_the_payload_survives_a_wrong_model(
    path: str, error: float, load: float, uncertainty: float
) -> None:
    """Within 10 % of the truth, and within 2.5 of its own standard deviations (measured
    at most 1.5), which is itself as measured within 25 %."""
    found, _ = tenth_replay(path, error, load)
    assert found.identified
    assert abs(found.payload - load) <= min(0.1 * load, 2.5 * found.uncertainty)
    assert found.uncertainty == pytest.approx(uncertainty, rel=0.25)


def test_where_the_adaptations_parameter_does_not() -> None:
    """The model 30 % stiff on four waves at 50 kg: the parameter ends 58.5 kg (17 % off,
    measured), the identified payload 50.6 ± 1.3 kg."""
    found, parameter = tenth_replay("four-waves.yaml", 0.3, 50.0)
    assert parameter - 50.0 == pytest.approx(8.5, rel=0.25)
    assert abs(parameter - found.payload) > 3.0 * found.uncertainty


def test_a_first_replay_of_a_wrong_model_is_not_claimed() -> None:
    profile = default_profile()
    trajectory = shipped_path("skew-sine.yaml")
    schedule = schedule_for(trajectory, model_error=ModelError.uniform(0.3))
    run = replay(profile, schedule, ReplaySettings(load=50.0, adaptive=True))
    found = identify_payload(
        trajectory.q[:, 1], trajectory.dq[:, 1], trajectory.ddq[:, 1], trajectory.dq[:, 0],
        run.u_applied[:, 1], delay_lag(profile), arm_constants(profile),
    )  # fmt: skip
    assert not found.identified
    assert found.uncertainty > MAX_UNCERTAINTY * profile.arm.max_load
    assert found.reason.endswith("more than 10% of the rated load)")
