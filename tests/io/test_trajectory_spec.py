"""Trajectory spec files: strict loading, limits from the profile, the shipped specs."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rtcli.core.errors import InvalidInputError, LimitViolation
from rtcli.core.paths.path_limits import DESIGN_LIMITS, path_limits
from rtcli.core.paths.skew_sine import build_path, sample
from rtcli.core.profile import Profile
from rtcli.io.strict_yaml import ProfileError
from rtcli.io.trajectory_spec import (
    load_skew_sine,
    load_spec,
    parse_spec,
    skew_sine_trajectory,
)

TRAJECTORIES = Path(__file__).resolve().parents[2] / "trajectories"
# trajectories/ holds skew-sine specs and, named operator-*.yaml, teach operator scripts.
SPECS = sorted(p for p in TRAJECTORIES.glob("*.yaml") if not p.name.startswith("operator-"))

GOOD = """\
start: {turntable: -0.5, arm: -0.2}
dwell: 0.5
waves: 2
segments:
  - duration: 2.5
    turntable: {stroke: 1.0}
    arm: {stroke: 0.5, duration: 2.0}
  - duration: 2.5
    turntable: {stroke: -1.0}
    arm: {stroke: -0.5, duration: 2.0}
"""


def default_profile() -> Profile:
    from rtcli.io.profile_yaml import load_profile

    try:
        return load_profile().profile
    except Exception as exc:  # the default profile is being written
        pytest.skip(f"profiles/rt-robot.yaml does not load yet: {exc}")


def problems_of(text: str) -> list[str]:
    with pytest.raises(ProfileError) as info:
        parse_spec(textwrap.dedent(text), "spec.yaml")
    error = info.value  # one message line, the problems as details when there are several
    if len(error.problems) == 1:
        assert not error.details
        return [error.message]
    assert error.message == f"spec.yaml: {len(error.problems)} problems"
    return [f"spec.yaml: {line}" for line in error.details]


def test_a_good_spec_loads() -> None:
    spec = parse_spec(GOOD, "spec.yaml")
    assert spec.waves == 2 and len(spec.segments) == 2
    assert spec.sample_time is None
    assert spec.segments[0].arm is not None and spec.segments[0].arm.duration == 2.0
    assert spec.segments[0].turntable is not None and spec.segments[0].turntable.duration is None


def test_unknown_key() -> None:
    assert problems_of(GOOD.replace("{stroke: 0.5, duration: 2.0}", "{strok: 0.5}")) == [
        "spec.yaml: segments[0].arm.strok: unknown key; expected one of: stroke, duration",
        "spec.yaml: segments[0].arm.stroke: missing",
    ]
    assert problems_of("wave: 4\n" + GOOD) == [
        "spec.yaml: wave: unknown key; expected one of: description, sample_time, start, "
        "segments, waves, dwell, rest_before, rest_after",
    ]


def test_nan_and_inf() -> None:
    text = GOOD.replace("arm: -0.2", "arm: .nan").replace("stroke: -1.0", "stroke: -.inf")
    assert problems_of(text) == [
        "spec.yaml: start.arm: nan: expected a finite number",
        "spec.yaml: segments[1].turntable.stroke: -inf: expected a finite number",
    ]


def test_negative_durations() -> None:
    text = GOOD.replace("dwell: 0.5", "dwell: -0.5").replace("duration: 2.5", "duration: -2.5", 1)
    text = text.replace("arm: {stroke: -0.5, duration: 2.0}", "arm: {stroke: -0.5, duration: 0}")
    assert problems_of(text) == [
        "spec.yaml: segments[0].duration: -2.5 s: expected > 0",
        "spec.yaml: segments[1].arm.duration: 0 s: expected > 0",
        "spec.yaml: dwell: -0.5 s: expected >= 0",
    ]


def test_wrong_types_and_missing_keys_all_at_once() -> None:
    text = """\
    sample_time: fast
    waves: 2.5
    segments:
      - duration: 2.5
        arm: 0.5
    """
    assert problems_of(text) == [
        "spec.yaml: sample_time: 'fast': expected a number",
        "spec.yaml: start: missing",
        "spec.yaml: segments[0].arm: 0.5: expected a mapping of ArmMove keys",
        "spec.yaml: waves: 2.5: expected an integer",
    ]


def test_cross_field_problems() -> None:
    text = GOOD.replace("waves: 2", "waves: 0").replace("duration: 2.0}", "duration: 3.0}", 1)
    assert problems_of(text) == [
        "spec.yaml: waves: 0: expected an integer >= 1",
        "spec.yaml: segments[0].arm.duration: 3 s: expected <= the segment's duration 2.5 s",
    ]
    assert problems_of("start: {turntable: 0, arm: 0}\nsegments: []\n") == [
        "spec.yaml: segments: empty: expected at least one segment"
    ]


def test_not_a_mapping_and_bad_yaml() -> None:
    assert problems_of("- 1\n- 2\n") == [
        "spec.yaml: <top>: [1, 2]: expected a mapping of SkewSineSpec keys"
    ]
    assert problems_of("start: [\n")[0].startswith("spec.yaml: <top>: not valid YAML (line")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match="no such trajectory spec"):
        load_spec(tmp_path / "nope.yaml")


def test_limit_violations_name_the_file(tmp_path: Path) -> None:
    file = tmp_path / "fast.yaml"
    file.write_text(
        GOOD.replace("duration: 2.5", "duration: 0.9").replace("2.0}", "0.8}"), encoding="utf-8"
    )
    with pytest.raises(LimitViolation) as info:
        load_skew_sine(file, default_profile())
    assert info.value.message == f"{file}: 6 design limits broken"
    assert [f"{file}: {line}" for line in info.value.details] == [
        f"{file}: segment 1, turntable: peak velocity 2.22 rad/s exceeds 1.57 rad/s; "
        "lengthen the segment to ≥ 1.28 s",
        f"{file}: segment 1, turntable: peak acceleration 7.76 rad/s² exceeds 1.57 rad/s²; "
        "lengthen the segment to ≥ 2.00 s",
        f"{file}: segment 1, arm: peak velocity 1.25 m/s exceeds 1.0 m/s; "
        "lengthen the arm's motion to ≥ 1.00 s",
        f"{file}: segment 2, turntable: peak velocity 2.22 rad/s exceeds 1.57 rad/s; "
        "lengthen the segment to ≥ 1.28 s",
        f"{file}: segment 2, turntable: peak acceleration 7.76 rad/s² exceeds 1.57 rad/s²; "
        "lengthen the segment to ≥ 2.00 s",
        f"{file}: segment 2, arm: peak velocity 1.25 m/s exceeds 1.0 m/s; "
        "lengthen the arm's motion to ≥ 1.00 s",
    ]


def test_load_and_sample_with_the_profile(tmp_path: Path) -> None:
    profile = default_profile()
    file = tmp_path / "good.yaml"
    file.write_text(GOOD, encoding="utf-8")
    loaded = load_skew_sine(file, profile)
    assert loaded.text == GOOD and loaded.source == str(file)
    assert loaded.digest.startswith("sha256:")
    assert loaded.path.sample_time == profile.controller.sample_time
    traj = skew_sine_trajectory(file, profile)
    assert_allclose(np.diff(traj.t), profile.controller.sample_time, rtol=1e-9)
    assert traj.t[-1] == loaded.path.duration
    assert traj.segments.shape == (4, 2)
    assert_allclose(loaded.path.waves, [[0.0, 5.5], [6.0, 11.5]])


@pytest.mark.parametrize("file", SPECS, ids=[p.name for p in SPECS])
def test_every_shipped_spec_loads_and_keeps_the_design_limits(file: Path) -> None:
    spec = load_spec(file)
    path = build_path(spec, DESIGN_LIMITS, 0.007)
    traj = sample(path)
    assert traj.t[-1] == path.duration
    assert_allclose(traj.dq[[0, -1]], 0.0, atol=1e-12)
    assert np.abs(traj.dq).max(axis=0).tolist() <= [DESIGN_LIMITS.turntable.velocity, 1.0]
    assert spec.description


@pytest.mark.parametrize("file", SPECS, ids=[p.name for p in SPECS])
def test_every_shipped_spec_passes_the_default_profile(file: Path) -> None:
    profile = default_profile()
    loaded = load_skew_sine(file, profile)
    traj = sample(loaded.path)
    limits = path_limits(profile)
    for axis in (0, 1):
        lim = limits.axis(axis)
        assert np.abs(traj.dq[:, axis]).max() <= 0.9 * lim.velocity
        assert np.abs(traj.ddq[:, axis]).max() <= 0.9 * lim.acceleration
    assert profile.arm.stroke_min < traj.q[:, 1].min() < traj.q[:, 1].max() < profile.arm.stroke_max
    # the shipped specs put every segment boundary on a sample
    on_grid = loaded.path.segments / loaded.path.sample_time
    assert_allclose(on_grid, np.round(on_grid), atol=1e-6)


def test_the_papers_specs_are_shipped() -> None:
    names = {p.name for p in SPECS}
    assert {"skew-sine.yaml", "four-waves.yaml"} <= names
    four = load_spec(TRAJECTORIES / "four-waves.yaml")
    path = build_path(four, DESIGN_LIMITS, 0.007)
    assert path.waves.shape == (4, 2)
    assert 15.0 <= path.duration <= 25.0
    single = build_path(load_spec(TRAJECTORIES / "skew-sine.yaml"), DESIGN_LIMITS, 0.007)
    assert single.waves.shape == (1, 2) and single.segments.shape == (2, 2)
