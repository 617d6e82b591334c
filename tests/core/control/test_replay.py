"""Feedforward and non-adaptive replay: the integrator, the inverse dynamics, paper §4.1."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rtcli.core.control.computed_torque import computed_torque, control_model
from rtcli.core.control.replay import ReplaySettings, replay
from rtcli.core.errors import LimitViolation
from rtcli.core.mechanics.plant import TIGHT, Motors, Plant
from rtcli.core.study.statistics import rms
from tests.physics import (
    default_profile,
    schedule_for,
    shipped_path,
    with_feedback_gains,
    without_coulomb,
)

NO_FEEDBACK = dict.fromkeys(
    (
        "kp_rotation_motor",
        "kp_turntable",
        "kp_arm",
        "kd_rotation_motor",
        "kd_turntable",
        "kd_arm",
    ),
    0.0,
)


@pytest.mark.slow
@pytest.mark.parametrize(("plant", "load"), [("simulation", 50.0), ("extended", 0.0)])
def test_exponential_integrator_matches_the_solve_ivp_reference(plant: str, load: float) -> None:
    """Same controller, same path: the plant integrated by ETD2 and by DOP853 (rtol 1e-10,
    restarted every sample) gives tracking errors within 1 % of the error itself."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml")).head(140)
    runs = {}
    for reference in (False, True):
        settings = ReplaySettings(
            load=load,
            plant=plant,
            ideal_sensors=True,
            reference_integrator=TIGHT if reference else None,
        )
        result = replay(profile, schedule, settings)
        runs[reference] = schedule.q_d - result.q_true
    difference = rms(runs[False] - runs[True])
    assert np.all(difference < 0.01 * rms(runs[True]))


def test_feedforward_is_the_inverse_of_the_control_model() -> None:
    """Plant = control model (no friction, ideal sensors), no feedback at all: the stored
    voltages alone keep the path to below the encoders' resolution."""
    profile = without_coulomb(default_profile())
    plant = Plant(control_model(profile), Motors.of(profile))
    schedule = schedule_for(shipped_path("skew-sine.yaml"), profile)
    settings = ReplaySettings(ideal_sensors=True)
    open_loop = replay(profile, with_feedback_gains(schedule, **NO_FEEDBACK), settings, plant=plant)
    error = rms(open_loop.e)
    assert error[1] < 1e-5  # turntable, rad (LIDA 360: 1e-5 rad)
    assert error[2] < 1e-5  # arm, m (LS 513: 1e-5 m)
    pd_only = replay(
        profile, schedule, dataclasses.replace(settings, feedforward=False), plant=plant
    )
    assert np.all(rms(pd_only.e)[1:] > 100.0 * error[1:])


def test_feedforward_improves_tracking_at_least_fivefold() -> None:
    """Paper Fig. 7: with the computed-torque part the error is far lower than PD alone."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    with_ff = rms(replay(profile, schedule, ReplaySettings()).e)
    pd_only = rms(replay(profile, schedule, ReplaySettings(feedforward=False)).e)
    assert pd_only[1] > 5.0 * with_ff[1]
    assert pd_only[2] > 5.0 * with_ff[2]


def test_a_heavy_unmodelled_load_grows_the_error_but_the_loop_stays_stable() -> None:
    """Paper Fig. 8: 50 kg at the tip, the model assumes 0 kg."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    light = replay(profile, schedule, ReplaySettings(load=0.0))
    heavy = replay(profile, schedule, ReplaySettings(load=50.0))
    assert heavy.divergence is None
    assert heavy.samples == schedule.t.shape[0]
    assert np.all(rms(heavy.e)[1:] > 1.2 * rms(light.e)[1:])
    assert rms(heavy.e)[1] < 1e-3 and rms(heavy.e)[2] < 1e-3
    # the last wave is no worse than the first: no slow drift
    n = heavy.samples
    assert np.all(rms(heavy.e[-n // 4 :])[1:] < 1.5 * rms(heavy.e[: n // 4])[1:])


def test_an_unstable_loop_stops_at_once_and_says_where() -> None:
    """A derivative gain far beyond what 7 ms sampling allows: the motor's velocity loop
    goes unstable, and the run stops when the turntable is 0.5 rad off."""
    profile = default_profile()
    schedule = with_feedback_gains(
        schedule_for(shipped_path("four-waves.yaml")), kd_rotation_motor=50.0
    )
    result = replay(profile, schedule, ReplaySettings())
    assert result.divergence is not None
    assert result.divergence.axis == "turntable"
    assert result.divergence.reason.startswith("tracking error ")
    assert result.samples < schedule.t.shape[0]
    assert result.t[-1] < result.divergence.time


def test_a_path_beyond_the_amplifier_is_refused_naming_motor_time_and_excess() -> None:
    profile = default_profile()
    weak = dataclasses.replace(
        profile.translation,
        motor=dataclasses.replace(profile.translation.motor, voltage_limit=30.0),
    )
    profile = dataclasses.replace(profile, translation=weak)
    with pytest.raises(LimitViolation) as caught:
        computed_torque(profile, shipped_path("skew-sine.yaml"))
    message = caught.value.message
    assert message.startswith("the arm motor needs ")
    assert "beyond its ±30 V amplifier limit (first exceeded at t = " in message
    assert "rotation motor" not in message


def test_same_seed_same_run_other_seed_other_noise() -> None:
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    a = replay(profile, schedule, ReplaySettings(seed=3))
    b = replay(profile, schedule, ReplaySettings(seed=3))
    c = replay(profile, schedule, ReplaySettings(seed=4))
    assert np.array_equal(a.e, b.e)
    assert not np.array_equal(a.e, c.e)
