"""The simulated robot under a joint_trajectory_controller, beside rtcli's own board.

Measured (four waves, fixed gains, profiles/rt-robot.yaml, one sample of delay, 143 Hz):

    true RMS              turntable (rad)   arm (m)
    rtcli,   0 kg         5.34e-5           3.10e-5
    JTC,     0 kg         5.63e-5           3.26e-5     (+5 %: the table encoder's term)
    rtcli,  50 kg         2.46e-4           4.25e-5
    JTC,    50 kg         2.66e-4           3.69e-5
    JTC, table state      0.103             4.0e-4      (a limit cycle)

and the JTC under a current amplifier (or torque) tracks the turntable as under voltage
to 0.2 %.
"""

from __future__ import annotations

from functools import cache

import pytest

from rtcli.core.control.replay import ReplaySettings, replay
from rtcli.core.control.run_result import RunResult
from rtcli.core.errors import InvalidInputError
from rtcli.core.ros2_control.joint_mapping import EffortUnit, JointMapping, TurntableState
from rtcli.core.ros2_control.jtc_loop import JtcSettings, replay_jtc
from rtcli.core.study.statistics import rms
from tests.physics import default_profile, schedule_for, shipped_path

TURNTABLE, ARM = 1, 2


@cache
def jtc_run(load: float, effort: str = "voltage", state: str = "motor") -> RunResult:
    mapping = JointMapping.of(default_profile(), EffortUnit(effort), TurntableState(state))
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    return replay_jtc(default_profile(), schedule, ReplaySettings(load=load), JtcSettings(mapping))


@cache
def board_run(load: float) -> RunResult:
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    return replay(default_profile(), schedule, ReplaySettings(load=load))


@pytest.mark.parametrize(("load", "turntable", "arm"), [(0.0, 5.63e-5, 3.26e-5),
                                                        (50.0, 2.66e-4, 3.69e-5)])  # fmt: skip
def test_the_jtc_tracks_as_measured(load: float, turntable: float, arm: float) -> None:
    run = jtc_run(load)
    assert run.divergence is None
    error = rms(run.e_true)
    assert error[TURNTABLE] == pytest.approx(turntable, rel=0.25)
    assert error[ARM] == pytest.approx(arm, rel=0.25)


@pytest.mark.parametrize(("load", "cost"), [(0.0, 1.054), (50.0, 1.083)])
def test_the_lost_table_encoder_term_costs_the_turntable_a_few_per_cent(
    load: float, cost: float
) -> None:
    ratio = rms(jtc_run(load).e_true)[TURNTABLE] / rms(board_run(load).e_true)[TURNTABLE]
    assert ratio - 1.0 == pytest.approx(cost - 1.0, rel=0.25)


def test_the_controllers_clock_is_its_own() -> None:
    """143 Hz: 6 993 006 ns a period, 3404 updates over the 23.8 s path's 3401 samples."""
    run = jtc_run(0.0)
    assert run.samples == 3404
    assert run.t[1] == pytest.approx(6.993006e-3, rel=1e-12)
    assert run.q_desired is not None and run.q_desired.shape == (3404, 3)


@pytest.mark.parametrize("effort", ["current", "torque"])
def test_a_current_amplifier_tracks_the_turntable_as_the_voltage_one(effort: str) -> None:
    ratio = rms(jtc_run(50.0, effort).e_true)[TURNTABLE] / rms(jtc_run(50.0).e_true)[TURNTABLE]
    assert ratio == pytest.approx(1.0, abs=0.005)


def test_the_tables_own_encoder_as_the_joints_state_is_a_limit_cycle() -> None:
    """The same gains on the far side of the flexible gear train: 0.103 rad RMS."""
    error = rms(jtc_run(0.0, state="table").e_true)
    assert error[TURNTABLE] == pytest.approx(0.103, rel=0.25)


def test_a_jtc_does_not_adapt_on_line() -> None:
    mapping = JointMapping.of(default_profile())
    with pytest.raises(InvalidInputError, match="--adaptive runs rtcli's own controller"):
        replay_jtc(default_profile(), schedule_for(shipped_path("skew-sine.yaml")),
                   ReplaySettings(adaptive=True), JtcSettings(mapping))  # fmt: skip
