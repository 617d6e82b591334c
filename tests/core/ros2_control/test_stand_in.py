"""The stand-in robot: the exported goal played under the simulated JTC, recorded as
ros2 bag record would, and read back as the run it was."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from rtcli.core.control.replay import ReplaySettings
from rtcli.core.control.run_result import RunResult
from rtcli.core.errors import InvalidInputError
from rtcli.core.ros2_control.goal import Recording, goal_of
from rtcli.core.ros2_control.joint_mapping import EffortUnit, JointMapping, TurntableState
from rtcli.core.ros2_control.jtc_loop import JtcSettings
from rtcli.core.ros2_control.recorded_run import recorded_run
from rtcli.core.ros2_control.stand_in import mapping_of, play
from tests.physics import default_profile, schedule_for, shipped_path

SETTINGS = ReplaySettings(load=50.0, plant="extended")


@cache
def played(effort: str = "voltage") -> tuple[RunResult, Recording]:
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    mapping = JointMapping.of(profile, EffortUnit(effort))
    goal = goal_of(schedule, mapping)
    return play(profile, schedule, SETTINGS, JtcSettings(mapping), goal,
                mapping.gains(schedule.parameters))  # fmt: skip


@pytest.mark.parametrize("effort", ["voltage", "current"])
def test_the_recording_reads_back_as_the_run_it_was(effort: str) -> None:
    """The errors of [φm, φ, x] formed from the recorded joint states, table encoder and
    the goal's start equal the loop's own, to rounding."""
    run, recording = played(effort)
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    back = recorded_run(recording, schedule, JointMapping.of(default_profile(), EffortUnit(effort)))
    assert back.t == pytest.approx(run.t, abs=1e-12)
    assert back.e == pytest.approx(run.e, abs=1e-12)
    assert back.u_applied == pytest.approx(run.u_applied, rel=1e-9, abs=1e-9)


def test_the_recording_is_tied_to_its_goal_and_to_no_other() -> None:
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    _, recording = played("current")
    identifier = recording.goal_identifier()
    assert identifier == recording.custom_data["rtcli.goal"]
    found = mapping_of(profile, schedule, identifier, ("turntable", "arm"))
    assert (found.effort, found.turntable_state) == (EffortUnit.CURRENT, TurntableState.MOTOR)
    other = schedule_for(shipped_path("four-waves.yaml"))
    with pytest.raises(InvalidInputError, match=f"^the recording ran goal {identifier}, "):
        mapping_of(profile, other, identifier, ("turntable", "arm"))


def test_a_recording_without_the_goals_start_is_refused() -> None:
    import dataclasses

    _, recording = played()
    bare = dataclasses.replace(recording, controller_states=None, goal=None, goal_time=None)
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    with pytest.raises(InvalidInputError, match="neither the controller's state nor the goal"):
        recorded_run(bare, schedule, JointMapping.of(default_profile()))
    assert np.isfinite(recording.position).all()
