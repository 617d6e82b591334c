"""Learning between runs: the law driven off-line by a run's errors.

Measured: four waves at 50 kg, the control model 30 % stiff, a JTC at 143 Hz learning after
each run, against rtcli's board adapting on-line (true RMS):

    run     JTC turntable / arm       rtcli adaptive turntable / arm
    1       3.27e-3 rad / 1.70e-3 m   8.84e-4 rad / 4.91e-4 m
    2       1.81e-5 / 1.37e-5         1.62e-5 / 5.43e-6
    3       1.46e-5 / 3.20e-6         1.60e-5 / 2.66e-6
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from rtcli.core.control.model_error import ModelError
from rtcli.core.control.replay import ReplaySettings
from rtcli.core.control.run_result import RunResult
from rtcli.core.errors import InvalidInputError
from rtcli.core.ros2_control.generation import replay_and_learn
from rtcli.core.ros2_control.joint_mapping import JointMapping
from rtcli.core.ros2_control.jtc_loop import JtcSettings
from rtcli.core.ros2_control.learning import learn
from rtcli.core.study.statistics import rms
from tests.physics import default_profile, schedule_for, shipped_path


@cache
def generations() -> tuple[RunResult, ...]:
    profile = default_profile()
    schedule = schedule_for(shipped_path("four-waves.yaml"), model_error=ModelError.uniform(0.3))
    jtc = JtcSettings(JointMapping.of(profile))
    runs = []
    for _ in range(3):
        run = replay_and_learn(profile, schedule, ReplaySettings(load=50.0), jtc)
        runs.append(run)
        schedule = run.next_schedule
    return tuple(runs)


@pytest.mark.parametrize(("generation", "turntable", "arm"), [(1, 3.27e-3, 1.70e-3),
                                                              (2, 1.81e-5, 1.37e-5),
                                                              (3, 1.46e-5, 3.20e-6)])  # fmt: skip
def test_learning_between_runs_brings_the_error_down_as_measured(
    generation: int, turntable: float, arm: float
) -> None:
    error = rms(generations()[generation - 1].e_true)
    assert error[1] == pytest.approx(turntable, rel=0.25)
    assert error[2] == pytest.approx(arm, rel=0.25)


def test_a_run_that_reached_too_little_of_its_path_teaches_nothing() -> None:
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    t = schedule.t[:200]
    with pytest.raises(InvalidInputError, match=r"^the run reached 1\.39 s of its 7 s path"):
        learn(profile, schedule, t, np.zeros((200, 3)), np.zeros((200, 3)), ReplaySettings())


def test_a_run_without_errors_teaches_nothing() -> None:
    """Recorded errors of zero: the law reads the model adapting less the model fixed,
    which start equal and so stay equal: not one parameter moves, to the bit."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    zeros = np.zeros((schedule.samples, 3))
    lesson = learn(profile, schedule, schedule.t, zeros, zeros, ReplaySettings())
    assert np.array_equal(lesson.final_parameters, schedule.parameters)
    assert lesson.parameter_history.shape[0] > 100  # it did update, to the same values
