"""Statistics of signals whose figures are known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from numpy.testing import assert_allclose

from rtcli.core.study.statistics import (
    effort_statistics,
    error_statistics,
    parameter_drift,
    path_statistics,
    peak_abs,
    percent_worse,
    ratio,
    rms,
    span_rms,
)


def test_sine_rms_peak_and_mean() -> None:
    # 4 whole periods of A sin(2π f t) sampled every 10 ms: mean of sin² is exactly 1/2.
    A, f, n = 3.0e-4, 0.5, 800
    t = np.arange(n) * (4.0 / f) / n
    e = A * np.sin(2 * np.pi * f * t)
    (s,) = error_statistics(t, e, np.zeros((0, 2)))
    assert_allclose(s.rms, A / math.sqrt(2), rtol=1e-12)
    assert_allclose(s.mean, 0.0, atol=1e-15)
    assert_allclose(s.max_abs, A, rtol=1e-12)
    assert_allclose(s.max_abs_time, 1.0 / (4 * f), atol=1e-12)  # first crest, t = 0.5 s
    assert s.span_rms == ()
    assert math.isnan(s.last_span_rms)


def test_max_abs_of_a_negative_peak_and_its_time() -> None:
    t = np.arange(5) * 0.007
    e = np.array([[0.1, 0.0], [-0.5, 2.0], [0.2, 2.0], [0.0, -1.0], [0.4, 0.0]])
    a, b = error_statistics(t, e, np.zeros((0, 2)))
    assert (a.max_abs, a.max_abs_time) == (0.5, 0.007)
    assert (b.max_abs, b.max_abs_time) == (2.0, 0.007)  # first of two equal peaks
    assert_allclose(a.mean, 0.2 / 5)


def test_95th_percentile_of_abs_error() -> None:
    # |e| = 0, 0.01, ..., 1.00 (signs alternating): the 95th percentile is 0.95 exactly.
    k = np.arange(101)
    e = (-1.0) ** k * k / 100.0
    (s,) = error_statistics(k * 0.01, e, np.zeros((0, 2)))
    assert_allclose(s.p95, 0.95, rtol=1e-12)
    # uniform |e| on [0, 1), many samples: close to 0.95
    rng = np.random.default_rng(0)
    u = rng.uniform(-1.0, 1.0, 200_000)
    (s,) = error_statistics(np.arange(u.size) * 1e-3, u, np.zeros((0, 2)))
    assert_allclose(s.p95, 0.95, atol=3e-3)


def test_rms_per_wave_of_a_constructed_signal() -> None:
    # e = 1 during wave 1 (0 … 1 s), a square wave ±2 during wave 2 (1.5 … 2.5 s),
    # 9 outside the waves (must not count).
    t = np.round(np.arange(0, 301) * 0.01, 9)
    e = np.full((t.size, 2), 9.0)
    e[(t >= 0.0) & (t <= 1.0)] = [1.0, -1.0]
    wave2 = (t >= 1.5) & (t <= 2.5)
    e[wave2, 0] = 2.0 * (-1.0) ** np.arange(wave2.sum())
    e[wave2, 1] = 0.0
    spans = np.array([[0.0, 1.0], [1.5, 2.5], [5.0, 6.0]])  # the last one has no samples
    out = span_rms(t, e, spans)
    assert_allclose(out[:2], [[1.0, 1.0], [2.0, 0.0]], rtol=1e-12)
    assert np.isnan(out[2]).all()
    a, b = error_statistics(t, e, spans[:2])
    assert a.span_rms == (1.0, 2.0)
    assert a.last_span_rms == 2.0
    assert b.span_rms == (1.0, 0.0)


def test_wave_limits_rounded_to_the_nanosecond_still_hold_their_samples() -> None:
    t = np.arange(1001) * 0.007  # 0.35 is sample 50 only up to rounding
    e = np.ones(t.size)
    e[50:951] = 2.0
    out = span_rms(np.round(t * 1e9) / 1e9, e, np.array([[0.35, 6.65]]))
    assert_allclose(out, [[2.0]])


def test_effort_rms_peak_and_saturation_share() -> None:
    applied = np.array([[3.0, 1.0], [-4.0, -1.0], [0.0, 1.0], [5.0, -1.0]])
    command = applied.copy()
    command[3, 0] = 7.0  # saturated in 1 of 4 samples
    rot, arm = effort_statistics(applied, command)
    assert_allclose(rot.rms, math.sqrt((9 + 16 + 0 + 25) / 4))
    assert (rot.peak, rot.saturated_share) == (5.0, 0.25)
    assert (arm.rms, arm.peak, arm.saturated_share) == (1.0, 1.0, 0.0)


def test_parameter_drift() -> None:
    history = np.array([[2.0, 0.0, -4.0], [3.0, 0.5, -4.0], [2.5, 1.0, -5.0]])
    d = parameter_drift(history)
    assert_allclose(d.initial, [2.0, 0.0, -4.0])
    assert_allclose(d.final, [2.5, 1.0, -5.0])
    assert_allclose(d.change, [0.5, 1.0, -1.0])
    assert_allclose(d.relative[[0, 2]], [0.25, -0.25])
    assert np.isnan(d.relative[1])
    assert d.updates == 2
    assert d.largest_relative == 0.25
    with pytest.raises(ValueError):
        parameter_drift(np.zeros((0, 3)))


def test_path_statistics_of_a_skew_sine() -> None:
    # s(τ) = h (τ − sin 2πτ / 2π): peak speed 2h/T, peak acceleration 2πh/T².
    h, T = 0.5, 2.8
    t = np.linspace(0.0, T, 4001)
    tau = t / T
    q = h * (tau - np.sin(2 * np.pi * tau) / (2 * np.pi)) - 0.2
    dq = h / T * (1 - np.cos(2 * np.pi * tau))
    ddq = 2 * np.pi * h / T**2 * np.sin(2 * np.pi * tau)
    (p,) = path_statistics(q, dq, ddq)
    assert_allclose([p.minimum, p.maximum, p.stroke], [-0.2, 0.3, 0.5], atol=1e-12)
    assert_allclose(p.peak_speed, 2 * h / T, rtol=1e-9)
    assert_allclose(p.peak_acceleration, 2 * np.pi * h / T**2, rtol=1e-6)
    (p,) = path_statistics(q, dq)
    assert math.isnan(p.peak_acceleration)


def test_ratio_and_percent_worse() -> None:
    assert ratio(1.0, 4.0) == 0.25
    assert ratio(0.0, 0.0) == 1.0
    assert ratio(1.0, 0.0) == math.inf
    assert math.isnan(ratio(math.nan, 1.0))
    assert_allclose(percent_worse(1.05, 1.0), 5.0)
    assert_allclose(percent_worse(0.5, 1.0), -50.0)
    assert_allclose(peak_abs(np.array([[1.0, -3.0], [-2.0, 0.5]])), [2.0, 3.0])


def test_no_samples_gives_nan() -> None:
    (s,) = error_statistics(np.zeros(0), np.zeros((0, 1)), np.array([[0.0, 1.0]]))
    assert math.isnan(s.rms) and math.isnan(s.last_span_rms)
    (e,) = effort_statistics(np.zeros((0, 1)), np.zeros((0, 1)))
    assert math.isnan(e.rms)


def test_rms_kept_as_it_was() -> None:
    assert_allclose(rms(np.array([[3.0, 1.0], [4.0, 1.0]])), [math.sqrt(12.5), 1.0])


@given(
    hnp.arrays(
        np.float64,
        st.tuples(st.integers(1, 60), st.integers(1, 3)),
        elements=st.floats(-1e3, 1e3, allow_nan=False),
    )
)
def test_order_of_the_figures(e: np.ndarray) -> None:
    t = np.arange(e.shape[0]) * 0.007
    for s in error_statistics(t, e, np.array([[0.0, t[-1]]])):
        tol = 1e-9 * (1.0 + s.max_abs)
        assert abs(s.mean) <= s.rms + tol
        assert s.rms <= s.max_abs + tol
        assert s.p95 <= s.max_abs + tol
        assert_allclose(s.span_rms[0], s.rms, rtol=1e-12, atol=1e-300)
