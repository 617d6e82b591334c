"""The compiled loop gives the Python loop's numbers."""

from __future__ import annotations

import numpy as np
import pytest

from rtcli.core import compiled_loop
from rtcli.core.replay import ReplaySettings, replay
from rtcli.core.statistics import rms
from tests.physics import (
    default_profile,
    schedule_for,
    shipped_path,
    with_adaptation,
    with_feedback_gains,
)

pytestmark = pytest.mark.skipif(not compiled_loop.available(), reason="numba is not installed")


@pytest.mark.parametrize(
    "settings",
    [
        ReplaySettings(),
        ReplaySettings(load=50.0, adaptive=True),
        ReplaySettings(plant="extended", adaptive=True, update_every=20),
        ReplaySettings(adaptive=True, feedforward=False),
        ReplaySettings(load=20.0, adaptive=True, ideal_sensors=True),
        ReplaySettings(load=50.0, adaptive=True, structure="paper", update_every=7),
    ],
)
def test_compiled_and_python_loops_agree(settings: ReplaySettings) -> None:
    profile = default_profile()
    schedule = schedule_for(shipped_path("four-waves.yaml"), model_error=-0.3)
    fast = replay(profile, schedule, settings)
    slow = replay(profile, schedule, ReplaySettings(**{**settings.__dict__, "compiled": False}))
    assert fast.samples == slow.samples
    scale = rms(slow.e)
    assert np.all(np.abs(fast.e - slow.e).max(axis=0) <= 1e-9 * scale)
    np.testing.assert_allclose(fast.u_applied, slow.u_applied, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        fast.parameter_history, slow.parameter_history, rtol=1e-9, atol=1e-12
    )
    np.testing.assert_array_equal(fast.update_times, slow.update_times)
    np.testing.assert_allclose(fast.stored_voltage, slow.stored_voltage, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        fast.next_schedule.q_d, slow.next_schedule.q_d, rtol=1e-12, atol=1e-12
    )
    assert np.array_equal(fast.saturated, slow.saturated)


def test_both_loops_stop_alike_when_a_run_diverges() -> None:
    profile = default_profile()
    schedule = with_feedback_gains(
        schedule_for(shipped_path("four-waves.yaml")), kd_rotation_motor=5.0
    )
    fast = replay(profile, schedule, ReplaySettings())
    slow = replay(profile, schedule, ReplaySettings(compiled=False))
    assert fast.divergence == slow.divergence
    assert fast.samples == slow.samples


def test_both_loops_stop_alike_on_runaway_adaptation() -> None:
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    for projection in (True, False):
        profile = with_adaptation(default_profile(), projection=projection)
        settings = ReplaySettings(load=50.0, adaptive=True, adaptation_scale=200.0)
        fast = replay(profile, schedule, settings)
        slow = replay(profile, schedule, ReplaySettings(**{**settings.__dict__, "compiled": False}))
        assert fast.divergence is not None
        assert fast.divergence == slow.divergence
        assert fast.samples == slow.samples
