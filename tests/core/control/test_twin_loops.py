"""The Python loop and the compiled one are twins by construction: one set of stop codes
and holds (read from `_loop.c`), one struct layout (checked field by field), the same
numbers to the bit over settings, structures, delays and perturbed stored parameters,
the same axis named when the state turns non-finite, and the same parameters left alone."""

from __future__ import annotations

import ctypes
import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rtcli.core.control import compiled_loop, loop_build
from rtcli.core.control.closed_loop import run
from rtcli.core.control.parameters import (
    FEEDBACK_GAINS,
    MODEL_PARAMETERS,
    PARAMETER_NAMES,
    PAYLOAD,
    parameter_problems,
)
from rtcli.core.control.replay import (
    ReplaySettings,
    check_settings,
    loop_inputs,
    plant_of,
    replay,
)
from rtcli.core.control.run_result import RunResult, StopCode
from rtcli.core.control.sample_hold import Hold, exponential_sample, held_steps
from rtcli.core.control.schedule import Schedule
from tests.physics import default_profile, schedule_for, shipped_path, with_feedback_gains

SOURCE = loop_build.SOURCE.read_text(encoding="utf-8")
FIELDS = (
    "t", "q_true", "q_measured", "dq_measured", "e", "de", "e_true", "de_true",
    "u_feedforward", "u_feedback", "u_command", "u_applied", "saturated", "update_times",
    "parameter_history", "final_parameters",
)  # fmt: skip


def _defines(prefix: str) -> dict[str, int]:
    return {m[1]: int(m[2]) for m in re.finditer(rf"#define {prefix}_(\w+) (\d+)", SOURCE)}


def test_the_stop_codes_are_the_c_loops() -> None:
    assert _defines("STOP") == {code.name: code.value for code in StopCode}


def test_the_holds_are_the_c_loops() -> None:
    assert _defines("HOLD") == {hold.name: hold.value for hold in Hold}


def _library() -> ctypes.CDLL:
    library, reason = loop_build.library()
    assert library is not None, reason
    return library


def test_the_structs_agree_field_by_field() -> None:
    assert compiled_loop.layout_problem(_library()) == ""


def test_a_struct_that_differs_in_one_field_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    fields = list(compiled_loop._LOOP_FIELDS)
    fields[3], fields[4] = fields[4], fields[3]  # samples and ts: same size, swapped

    class Swapped(ctypes.Structure):
        _fields_ = fields

    monkeypatch.setattr(compiled_loop, "_LoopStruct", Swapped)
    assert compiled_loop.layout_problem(_library()) == (
        "the compiled loop's Loop is not this rtcli's (('samples', 24) against ('ts', 24))"
    )


def _both(schedule: Schedule, replay_settings: ReplaySettings) -> tuple[RunResult, RunResult]:
    profile = default_profile()
    fast = replay(profile, schedule, replay_settings)
    slow = replay(profile, schedule, dataclasses.replace(replay_settings, compiled=False))
    return fast, slow


def _assert_twins(fast: RunResult, slow: RunResult) -> None:
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert fast.stop == slow.stop
    assert fast.divergence == slow.divergence
    np.testing.assert_array_equal(fast.next_schedule.u_stored, slow.next_schedule.u_stored)
    np.testing.assert_array_equal(fast.next_schedule.q_d, slow.next_schedule.q_d)


@pytest.fixture(scope="module")
def short_schedule() -> Schedule:
    """The four-wave path's first 2.8 s (400 samples), the model 30 % low: a Python loop
    of it takes about 0.1 s."""
    return schedule_for(shipped_path("four-waves.yaml"), model_error=-0.3).head(400)


def _perturbed(schedule: Schedule, model: float, payload: float, gains: float) -> Schedule:
    """The schedule with its stored model parameters × (1 + model), its payload set (kg)
    and its gains × gains: what a run file may carry into the next replay."""
    theta = schedule.parameters.copy()
    theta[MODEL_PARAMETERS] *= 1.0 + model
    theta[PAYLOAD] = payload
    theta[FEEDBACK_GAINS] *= gains
    return dataclasses.replace(schedule, parameters=theta)


@settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    load=st.sampled_from([0.0, 20.0, 50.0]),
    adaptive=st.booleans(),
    structure=st.sampled_from(["payload", "paper"]),
    update_every=st.sampled_from([1, 7, 20]),
    scale=st.sampled_from([0.3, 1.0, 5.0]),
    feedforward=st.booleans(),
    delay=st.sampled_from([0.0, 0.0021, 0.0049, 0.007]),
    seed=st.integers(0, 2**32),
    ideal=st.booleans(),
    model=st.floats(-0.4, 0.4),
    payload=st.floats(0.0, 60.0),
    gains=st.floats(0.5, 1.5),
)
def test_both_loops_give_the_same_numbers_to_the_bit(
    short_schedule: Schedule,
    load: float,
    adaptive: bool,
    structure: str,
    update_every: int,
    scale: float,
    feedforward: bool,
    delay: float,
    seed: int,
    ideal: bool,
    model: float,
    payload: float,
    gains: float,
) -> None:
    schedule = _perturbed(short_schedule, model, payload, gains)
    replay_settings = ReplaySettings(
        load=load, adaptive=adaptive, structure=structure, update_every=update_every,
        adaptation_scale=scale, feedforward=feedforward, computation_delay=delay, seed=seed,
        ideal_sensors=ideal,
    )  # fmt: skip
    _assert_twins(*_both(schedule, replay_settings))


@pytest.mark.parametrize(
    "replay_settings",
    [
        ReplaySettings(plant="extended", adaptive=True, update_every=20, load=50.0),
        ReplaySettings(load=50.0, adaptive=True, adaptation_scale=200.0),  # runaway
        ReplaySettings(load=50.0, adaptive=True, computation_delay=0.0035),
    ],
)
def test_twins_on_the_whole_path_and_the_extended_plant(replay_settings: ReplaySettings) -> None:
    schedule = schedule_for(shipped_path("four-waves.yaml"), model_error=-0.3)
    _assert_twins(*_both(schedule, replay_settings))


def test_a_diverging_run_stops_alike_in_both() -> None:
    """kd_rotation_motor × 150: the motor loop runs away within seconds."""
    schedule = with_feedback_gains(
        schedule_for(shipped_path("four-waves.yaml")), kd_rotation_motor=20.0
    )
    fast, slow = _both(schedule, ReplaySettings())
    assert fast.divergence is not None and fast.divergence.axis == "turntable"
    _assert_twins(fast, slow)


def test_a_non_finite_state_is_named_on_the_same_axis(short_schedule: Schedule) -> None:
    """The turntable's coordinate turned NaN: both loops stop at once on the turntable
    (the C loop said rotation_motor: its stop code carried no axis)."""
    profile = default_profile()
    replay_settings = ReplaySettings()
    check_settings(profile, replay_settings)
    plant = plant_of(profile, "simulation", 0.0)
    inputs = loop_inputs(profile, short_schedule, replay_settings, plant)
    z0 = inputs.initial_state.copy()
    z0[plant.measured[1]] = np.nan
    inputs = dataclasses.replace(inputs, initial_state=z0)
    steps = held_steps(plant, -0.3, 0.4, profile.controller.sample_time, 0.0)
    fast = compiled_loop.run_compiled(inputs, steps)
    slow = run(inputs, exponential_sample(plant, steps))
    for result in (fast, slow):
        assert result.divergence is not None
        assert result.divergence.axis == "turntable"
        assert result.samples == 0
    assert fast.stop == slow.stop


def test_a_parameter_the_structure_does_not_adapt_keeps_its_stored_value(
    short_schedule: Schedule,
) -> None:
    """Under --structure paper the payload is not adapted: both loops leave a stored
    payload as it is (the Python loop used to project it to the law's bounds, the C loop
    not: 0 kg against -1 kg, the errors 1.2e-3 apart)."""
    schedule = _perturbed(short_schedule, 0.0, 37.5, 1.0)
    fast, slow = _both(schedule, ReplaySettings(adaptive=True, structure="paper", load=20.0))
    _assert_twins(fast, slow)
    assert fast.final_parameters[PAYLOAD] == 37.5


def test_stored_parameters_outside_their_physical_bounds_are_named() -> None:
    theta = schedule_for(shipped_path("four-waves.yaml")).parameters.copy()
    assert parameter_problems(theta, 50.0) == []
    theta[PAYLOAD] = -1.0
    theta[PARAMETER_NAMES.index("kd_arm")] = -3.0
    assert parameter_problems(theta, 50.0) == [
        "payload = -1 kg is outside its physical bounds [0, 60] kg",
        "kd_arm = -3 V s/m is outside its physical bounds [0, inf] V s/m",
    ]


def test_a_file_with_a_stored_payload_out_of_bounds_is_refused(tmp_path: Path) -> None:
    import rtcli
    from tests.hostile.corpus import rewrite

    voltages = tmp_path / "voltages.mcap"
    rtcli.feedforward(rtcli.skew_sine("four-waves.yaml")).to_mcap(voltages)

    def negative_payload(arrays: dict[str, np.ndarray]) -> None:
        arrays["payload"][:] = -1.0

    crafted = rewrite(
        voltages, tmp_path / "crafted.mcap", topics={"/control/parameters": negative_payload}
    )
    with pytest.raises(rtcli.RtcliError) as raised:
        rtcli.replay(crafted, structure="paper", adaptive=True)
    assert raised.value.message == (
        f"{crafted}: /control/parameters: payload = -1 kg is outside its physical bounds [0, 60] kg"
    )
