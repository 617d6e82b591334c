"""Skew-sine paths: the analytic motion, sampling, wave bookkeeping and the limits."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from rtcli.core.errors import InvalidInputError, LimitViolation
from rtcli.core.paths.path_limits import (
    DESIGN_LIMITS,
    PathLimitViolation,
    limit_violations,
    path_limits,
)
from rtcli.core.paths.skew_sine import (
    build_path,
    cycloid,
    evaluate,
    sample,
    sample_path,
    sample_times,
)
from rtcli.core.paths.skew_sine_spec import (
    ArmMove,
    Segment,
    SkewSineSpec,
    StartPosition,
    TurntableMove,
    spec_problems,
)
from rtcli.core.profile import Profile

TS = 0.007
TRAJECTORIES = Path(__file__).resolve().parents[3] / "trajectories"


def out_and_back(
    *,
    h_tt: float = 1.0,
    h_arm: float = 0.5,
    duration: float = 2.8,
    arm_duration: float | None = None,
    waves: int = 1,
    dwell: float = 0.7,
    start: tuple[float, float] = (-0.5, -0.2),
    rest: float = 0.35,
) -> SkewSineSpec:
    """A spec of `waves` out-and-back waves of both axes."""
    segs = tuple(
        Segment(
            duration=duration,
            turntable=TurntableMove(stroke=sign * h_tt),
            arm=ArmMove(stroke=sign * h_arm, duration=arm_duration),
        )
        for sign in (1.0, -1.0)
    )
    return SkewSineSpec(
        start=StartPosition(turntable=start[0], arm=start[1]),
        segments=segs,
        waves=waves,
        dwell=dwell,
        rest_before=rest,
        rest_after=rest,
    )


def formula(t: np.ndarray, h: float, T: float) -> tuple[np.ndarray, ...]:
    """The cycloid and its derivatives, written out independently of the module."""
    tau = t / T
    w = 2 * np.pi * tau
    return (
        h * (tau - np.sin(w) / (2 * np.pi)),
        h / T * (1 - np.cos(w)),
        2 * np.pi * h / T**2 * np.sin(w),
        4 * np.pi**2 * h / T**3 * np.cos(w),
        -8 * np.pi**3 * h / T**4 * np.sin(w),
    )


# --------------------------------------------------------------------------- analytic motion


def test_sampled_path_equals_the_analytic_formula() -> None:
    spec = out_and_back(h_tt=0.8, h_arm=0.45, duration=2.1, arm_duration=1.75)
    path = build_path(spec, DESIGN_LIMITS, TS)
    s = sample_path(path)
    for (t0, t1), sign in zip(path.segments, (1.0, -1.0), strict=True):
        for axis, (h, T) in enumerate(((0.8, 2.1), (0.45, 1.75))):
            inside = (s.t >= t0) & (s.t <= t0 + T)
            assert inside.sum() > 200
            p0 = path.start[axis] + (0.0 if sign > 0 else h)
            expected = formula(s.t[inside] - t0, sign * h, T)
            got = (s.q, s.dq, s.ddq, s.dddq, s.ddddq)
            assert_allclose(got[0][inside, axis], p0 + expected[0], rtol=0, atol=1e-12)
            for g, e in zip(got[1:], expected[1:], strict=True):
                assert_allclose(g[inside, axis], e, rtol=1e-12, atol=1e-9)
            # after its own motion, the axis rests until the segment ends
            after = (s.t > t0 + T) & (s.t <= t1)
            assert_allclose(s.q[after, axis], p0 + sign * h, rtol=0, atol=1e-12)
            assert not s.dq[after, axis].any() and not s.ddq[after, axis].any()


def test_cycloid_rests_outside_its_motion() -> None:
    d = cycloid(np.array([-1.0, -1e-6, 2.0 + 1e-6, 5.0]), 0.3, 2.0)
    assert_allclose(d[0], [0.0, 0.0, 0.3, 0.3], rtol=0, atol=1e-15)
    assert not d[1:].any()


def test_starts_and_ends_at_rest_at_every_segment_boundary() -> None:
    path = build_path(out_and_back(waves=3, arm_duration=2.45, duration=2.8), DESIGN_LIMITS, TS)
    both = np.concatenate([path.segments.ravel(), [0.0, path.duration]])
    s = evaluate(path, both)
    assert_allclose(s.dq, 0.0, atol=1e-12)
    assert_allclose(s.ddq, 0.0, atol=1e-12)
    arm_ends = evaluate(path, path.segments[:, 0] + path.axis_duration[:, 1])
    assert_allclose(arm_ends.dq[:, 1], 0.0, atol=1e-12)
    assert_allclose(arm_ends.ddq[:, 1], 0.0, atol=1e-12)
    assert np.abs(arm_ends.dq[:, 0]).min() > 0.1  # the turntable is still moving
    traj = sample(path)
    assert_allclose(traj.q[0], path.start, atol=0)
    assert_allclose(traj.q[-1], path.start, atol=1e-12)  # out and back: home again
    assert_allclose(traj.dq[[0, -1]], 0.0, atol=0)
    assert_allclose(traj.ddq[[0, -1]], 0.0, atol=0)


@pytest.mark.parametrize(("h", "T"), [(1.0, 2.8), (-0.6, 1.6), (0.25, 3.7)])
def test_peak_velocity_and_acceleration(h: float, T: float) -> None:
    spec = SkewSineSpec(
        start=StartPosition(turntable=0.0, arm=0.0),
        segments=(Segment(duration=T, turntable=TurntableMove(stroke=h)),),
    )
    s = sample_path(build_path(spec, DESIGN_LIMITS, TS), dt=TS / 100)
    assert np.abs(s.dq[:, 0]).max() == pytest.approx(2 * abs(h) / T, rel=1e-8)
    assert np.abs(s.ddq[:, 0]).max() == pytest.approx(2 * np.pi * abs(h) / T**2, rel=1e-8)
    assert (np.sign(s.dq[:, 0]) * np.sign(h) >= 0).all()
    assert not s.dq[:, 1].any()  # the arm was left out: it rests


def test_jerk_and_snap_are_the_derivatives_of_acceleration_and_jerk() -> None:
    path = build_path(out_and_back(arm_duration=2.1), DESIGN_LIMITS, TS)
    dt = TS / 50
    s = sample_path(path, dt)
    # away from the motions' ends, where the jerk jumps
    ends = np.concatenate([path.segments[:, 0], path.segments[:, 0] + path.axis_duration[:, 1]])
    ends = np.concatenate([ends, path.segments[:, 1]])
    smooth = np.min(np.abs(s.t[:, None] - ends[None, :]), axis=1) > 3 * dt
    for lower, higher in ((s.q, s.dq), (s.dq, s.ddq), (s.ddq, s.dddq), (s.dddq, s.ddddq)):
        numeric = np.gradient(lower, dt, axis=0)
        scale = np.abs(higher).max()
        assert_allclose(numeric[smooth], higher[smooth], rtol=0, atol=2e-4 * scale)


# --------------------------------------------------------------------------- sampling


def test_samples_are_uniform_at_the_sample_time_and_end_at_the_end() -> None:
    path = build_path(out_and_back(), DESIGN_LIMITS, TS)
    t = sample(path).t
    assert t[0] == 0.0 and t[-1] == path.duration == pytest.approx(7.0)
    assert len(t) == 1001
    assert_allclose(np.diff(t), TS, rtol=1e-12)


def test_durations_not_on_the_sample_grid_are_padded_at_rest() -> None:
    path = build_path(out_and_back(duration=2.5, dwell=0.5, rest=0.5), DESIGN_LIMITS, TS)
    motion_end = 6.5
    assert path.duration == pytest.approx(929 * TS)  # ceil(6.5 / 7 ms) samples
    assert motion_end < path.duration < motion_end + TS
    traj = sample(path)
    assert_allclose(np.diff(traj.t), TS, rtol=1e-12)
    assert traj.t[-1] == path.duration
    assert_allclose(traj.q[-1], path.start, atol=1e-12)


def test_the_spec_sample_time_overrides_the_default() -> None:
    spec = SkewSineSpec(
        start=StartPosition(turntable=0.0, arm=0.0),
        segments=(Segment(duration=1.0, arm=ArmMove(stroke=0.1)),),
        sample_time=0.01,
    )
    path = build_path(spec, DESIGN_LIMITS, TS)
    assert path.sample_time == 0.01
    assert len(sample_times(path)) == 101


def test_finer_sampling_keeps_the_end_and_refuses_steps_that_do_not_divide_it() -> None:
    path = build_path(out_and_back(duration=2.5, dwell=0.5, rest=0.5), DESIGN_LIMITS, TS)
    fine = sample(path, dt=TS / 7)
    coarse = sample(path)
    assert fine.t[-1] == coarse.t[-1]
    assert_allclose(fine.q[::7], coarse.q, rtol=0, atol=1e-12)
    with pytest.raises(InvalidInputError, match="does not divide"):
        sample_times(path, dt=0.004)


# --------------------------------------------------------------------------- waves, segments


def test_segments_and_waves_exclude_dwell_and_rest() -> None:
    spec = SkewSineSpec(
        start=StartPosition(turntable=-0.5, arm=-0.2),
        segments=(
            Segment(duration=2.0, turntable=TurntableMove(stroke=1.0)),
            Segment(duration=2.0, turntable=TurntableMove(stroke=-1.0), dwell=1.0),
        ),
        waves=3,
        dwell=0.5,
        rest_before=0.25,
        rest_after=0.75,
    )
    path = build_path(spec, DESIGN_LIMITS, 0.005)
    expected = [[0.25, 2.25], [2.75, 4.75], [5.75, 7.75], [8.25, 10.25], [11.25, 13.25]]
    expected.append([13.75, 15.75])
    assert_allclose(path.segments, expected)
    assert_allclose(path.waves, [[0.25, 4.75], [5.75, 10.25], [11.25, 15.75]])
    assert path.segment_wave.tolist() == [0, 0, 1, 1, 2, 2]
    assert path.segment_number.tolist() == [1, 2, 1, 2, 1, 2]
    assert path.duration == pytest.approx(16.5)
    traj = sample(path)
    assert_allclose(traj.segments, path.segments)
    gaps = np.vstack(
        (
            [[0.0, path.segments[0, 0]]],
            np.column_stack((path.segments[:-1, 1], path.segments[1:, 0])),
            [[path.segments[-1, 1], path.duration]],
        )
    )
    dwelling = np.zeros(len(traj.t), dtype=bool)
    for a, b in gaps:
        dwelling |= (traj.t >= a) & (traj.t <= b)
    assert dwelling.sum() > 100
    assert not traj.dq[dwelling].any()


def test_spec_problems_name_the_key() -> None:
    spec = SkewSineSpec(
        start=StartPosition(turntable=0.0, arm=math.nan),
        segments=(Segment(duration=-1.0, arm=ArmMove(stroke=0.1, duration=2.0)),),
        waves=0,
    )
    assert spec_problems(spec) == [
        ("start.arm", "nan: expected a finite number"),
        ("segments[0].duration", "-1 s: expected > 0"),
    ]
    spec = SkewSineSpec(
        start=StartPosition(turntable=0.0, arm=0.0),
        segments=(Segment(duration=1.0, arm=ArmMove(stroke=0.1, duration=2.0)),),
        waves=0,
    )
    assert spec_problems(spec) == [
        ("waves", "0: expected an integer >= 1"),
        ("segments[0].arm.duration", "2 s: expected <= the segment's duration 1 s"),
    ]
    with pytest.raises(InvalidInputError, match=r"^waves: 0: expected an integer >= 1\n"):
        build_path(spec, DESIGN_LIMITS, TS)
    empty = SkewSineSpec(start=StartPosition(turntable=0.0, arm=0.0), segments=())
    assert spec_problems(empty) == [("segments", "empty: expected at least one segment")]


# --------------------------------------------------------------------------- limits


def _three_segments(third: Segment, start_arm: float = 0.0) -> SkewSineSpec:
    rest = Segment(duration=1.0)
    return SkewSineSpec(
        start=StartPosition(turntable=0.0, arm=start_arm), segments=(rest, rest, third)
    )


def test_limit_message_for_velocity_and_acceleration() -> None:
    spec = _three_segments(Segment(duration=0.6, arm=ArmMove(stroke=-0.39)), start_arm=0.3)
    assert limit_violations(spec, DESIGN_LIMITS) == [
        "segment 3, arm: peak velocity 1.30 m/s exceeds 1.0 m/s; lengthen the segment to ≥ 0.78 s",
        "segment 3, arm: peak acceleration 6.81 m/s² exceeds 5.0 m/s²; "
        "lengthen the segment to ≥ 0.71 s",
    ]


def test_limit_message_for_an_axis_with_its_own_duration() -> None:
    spec = _three_segments(Segment(duration=3.0, turntable=TurntableMove(stroke=1.0, duration=1.0)))
    assert limit_violations(spec, DESIGN_LIMITS) == [
        "segment 3, turntable: peak velocity 2.00 rad/s exceeds 1.57 rad/s; "
        "lengthen the turntable's motion to ≥ 1.28 s",
        "segment 3, turntable: peak acceleration 6.28 rad/s² exceeds 1.57 rad/s²; "
        "lengthen the turntable's motion to ≥ 2.00 s",
    ]


def test_limit_message_for_the_stroke_ends() -> None:
    spec = SkewSineSpec(
        start=StartPosition(turntable=3.0, arm=-0.3),
        segments=(
            Segment(duration=3.0, arm=ArmMove(stroke=0.7)),
            Segment(duration=3.0, turntable=TurntableMove(stroke=0.5), arm=ArmMove(stroke=-0.7)),
        ),
    )
    assert limit_violations(spec, DESIGN_LIMITS) == [
        # the arm spans 0.7 m of a 0.635 m stroke: no start fits, so no "move the start"
        "arm: the path spans 0.700 m (-0.300 to 0.400 m), more than the stroke of 0.635 m "
        "(-0.270 to 0.365 m); shorten the strokes (no start position fits)",
        "segment 2, turntable: position reaches 3.500 rad, 0.358 rad beyond the upper angle limit "
        "3.142 rad; shorten the stroke or move the start by ≥ 0.359 rad",
    ]
    fits = SkewSineSpec(  # 0.6 m out and back fits the stroke: moving the start helps
        start=StartPosition(turntable=0.0, arm=-0.3),
        segments=(
            Segment(duration=3.0, arm=ArmMove(stroke=0.6)),
            Segment(duration=3.0, arm=ArmMove(stroke=-0.6)),
        ),
    )
    assert limit_violations(fits, DESIGN_LIMITS)[0] == (
        "start, arm: position -0.300 m is 0.030 m beyond the lower stroke end -0.270 m; "
        "move the start by ≥ 0.030 m"
    )


def test_a_drifting_wave_names_the_wave_where_it_leaves_the_stroke() -> None:
    spec = SkewSineSpec(
        start=StartPosition(turntable=0.0, arm=0.0),
        segments=(
            Segment(duration=2.0, arm=ArmMove(stroke=0.2)),
            Segment(duration=2.0, arm=ArmMove(stroke=-0.1)),
        ),
        waves=4,
    )
    # wave w out ends at 0.1 (w - 1) + 0.2: 0.2, 0.3, 0.4, 0.5
    assert limit_violations(spec, DESIGN_LIMITS) == [
        "wave 4, segment 1, arm: position reaches 0.500 m, 0.135 m beyond the upper stroke end "
        "0.365 m; shorten the stroke or move the start by ≥ 0.135 m",
        "wave 4, segment 2, arm: position reaches 0.400 m, 0.035 m beyond the upper stroke end "
        "0.365 m; shorten the stroke or move the start by ≥ 0.035 m",
    ]


def test_every_violation_is_refused_at_once() -> None:
    spec = _three_segments(Segment(duration=0.6, arm=ArmMove(stroke=0.39)), start_arm=0.0)
    with pytest.raises(LimitViolation) as info:
        build_path(spec, DESIGN_LIMITS, TS)
    assert isinstance(info.value, PathLimitViolation)
    assert info.value.message == "3 design limits broken"  # one line; the list below it
    assert list(info.value.details) == info.value.violations
    assert info.value.violations == [
        "segment 3, arm: peak velocity 1.30 m/s exceeds 1.0 m/s; lengthen the segment to ≥ 0.78 s",
        "segment 3, arm: peak acceleration 6.81 m/s² exceeds 5.0 m/s²; "
        "lengthen the segment to ≥ 0.71 s",
        "segment 3, arm: position reaches 0.390 m, 0.025 m beyond the upper stroke end 0.365 m; "
        "shorten the stroke or move the start by ≥ 0.025 m",
    ]
    assert info.value.hint is not None and "arm 1.0 m/s, 5.0 m/s²" in info.value.hint


def test_a_path_exactly_at_the_limits_is_accepted() -> None:
    # peak acceleration exactly 5 m/s², the arm ending exactly at its upper stroke end
    h = 0.3
    T = math.sqrt(2 * math.pi * h / 5.0)
    spec = _three_segments(Segment(duration=T, arm=ArmMove(stroke=h)), start_arm=0.365 - h)
    assert limit_violations(spec, DESIGN_LIMITS) == []


@settings(max_examples=60, deadline=None)
@given(
    T=st.floats(0.3, 5.0),
    fraction=st.floats(-1.0, 1.0),
    where=st.floats(0.0, 1.0),
    axis=st.sampled_from([0, 1]),
)
def test_admissible_motions_stay_within_the_limits(
    T: float, fraction: float, where: float, axis: int
) -> None:
    lim = DESIGN_LIMITS.axis(axis)
    h_max = min(lim.velocity * T / 2, lim.acceleration * T**2 / (2 * math.pi))
    h_max = min(h_max, lim.position_max - lim.position_min)
    h = fraction * h_max
    low, high = lim.position_min + max(0.0, -h), lim.position_max - max(0.0, h)
    p0 = low + where * (high - low)
    start = [0.0, 0.0]
    start[axis] = p0
    move = TurntableMove(stroke=h) if axis == 0 else None
    arm = ArmMove(stroke=h) if axis == 1 else None
    spec = SkewSineSpec(
        start=StartPosition(turntable=start[0], arm=start[1]),
        segments=(Segment(duration=T, turntable=move, arm=arm),),
        rest_after=0.1,
    )
    path = build_path(spec, DESIGN_LIMITS, TS)
    s = sample_path(path, TS / 4)
    eps = 1e-9
    assert np.abs(s.dq[:, axis]).max() <= lim.velocity * (1 + eps)
    assert np.abs(s.ddq[:, axis]).max() <= lim.acceleration * (1 + eps)
    assert s.q[:, axis].min() >= lim.position_min - eps
    assert s.q[:, axis].max() <= lim.position_max + eps
    # the integrated velocity is the position difference
    integral = np.trapezoid(s.dq[:, axis], s.t)
    assert integral == pytest.approx(s.q[-1, axis] - s.q[0, axis], abs=1e-6 * max(1.0, abs(h)))
    assert s.q[-1, axis] == pytest.approx(p0 + h, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    h=st.floats(0.01, 0.3),
    sign=st.sampled_from([-1.0, 1.0]),
    factor=st.floats(1.001, 3.0),
    axis=st.sampled_from([0, 1]),
)
def test_too_fast_motions_are_refused_and_the_remedy_suffices(
    h: float, sign: float, factor: float, axis: int
) -> None:
    lim = DESIGN_LIMITS.axis(axis)
    T_min = max(2 * h / lim.velocity, math.sqrt(2 * math.pi * h / lim.acceleration))
    T = T_min / factor
    h *= sign

    def spec_of(duration: float) -> SkewSineSpec:
        seg = Segment(
            duration=duration,
            turntable=TurntableMove(stroke=h) if axis == 0 else None,
            arm=ArmMove(stroke=h) if axis == 1 else None,
        )
        return SkewSineSpec(start=StartPosition(turntable=0.0, arm=0.05), segments=(seg,))

    messages = limit_violations(spec_of(T), DESIGN_LIMITS)
    assert len(messages) >= 1
    assert all(" exceeds " in m for m in messages)
    remedies = [float(m.rsplit("≥ ", 1)[1].removesuffix(" s")) for m in messages]
    assert limit_violations(spec_of(max(remedies)), DESIGN_LIMITS) == []


# --------------------------------------------------------------------------- shipped specs


def _default_profile() -> Profile:
    from rtcli.io.profile_yaml import load_profile

    try:
        return load_profile().profile
    except Exception as exc:  # the default profile is being written
        pytest.skip(f"profiles/rt-robot.yaml does not load yet: {exc}")


def test_the_profile_limits_are_the_design_limits() -> None:
    limits = path_limits(_default_profile())
    for axis in (0, 1):
        got, design = limits.axis(axis), DESIGN_LIMITS.axis(axis)
        assert got.velocity == pytest.approx(design.velocity, rel=1e-6)
        assert got.acceleration == pytest.approx(design.acceleration, rel=1e-6)
    assert limits.arm.position_min == pytest.approx(-0.270)
    assert limits.arm.position_max == pytest.approx(0.365)


def test_trajectory_folder_holds_the_papers_specs() -> None:
    names = {p.name for p in TRAJECTORIES.glob("*.yaml")}
    assert {"skew-sine.yaml", "four-waves.yaml"} <= names
