"""The sampled PD loop's margins: closed forms on toy plants, the nonlinear simulation
around the predicted margins, and the default profile's PD against its criterion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtcli.core.control.margins import (
    GAIN_NAMES,
    MARGIN_TOLERANCE,
    SampledLoop,
    analyse,
    gain_margin,
    input_maps,
    loop_at,
    operating_points,
    spectral_radius,
    turntable_mode,
)
from rtcli.core.control.parameters import FEEDBACK_GAINS, PARAMETER_COUNT
from rtcli.core.control.replay import ReplaySettings, replay
from rtcli.core.control.schedule import Schedule
from rtcli.core.errors import InvalidInputError
from rtcli.core.mechanics.plant import exponential_functions
from rtcli.core.mechanics.simulation_model import simulation_model
from rtcli.core.study.statistics import rms
from tests.physics import default_profile, schedule_for, shipped_path, without_coulomb

TS = 0.007
B = 2.0  # the toy plants' input gain: m/s per V (integrator), m/s² per V (double)
KP_ROTATION_MOTOR, KP_TURNTABLE, KP_ARM, KD_ROTATION_MOTOR, KD_TURNTABLE, KD_ARM = range(6)


def toy_loop(
    A: np.ndarray, B_: np.ndarray, measured: int, tacho: np.ndarray, delay: float = 0.0
) -> SampledLoop:
    """A SampledLoop of a small plant whose state is read by encoder `measured` (0 φm,
    2 x) and whose speed (tacho) is `tacho` · state, with a computation delay (s)."""
    phi, _, _ = exponential_functions(A, TS)
    now, previous = input_maps(A, B_, TS, delay)
    outputs = np.zeros((3, A.shape[0]))
    outputs[measured, 0] = 1.0
    rotational = np.full(A.shape[0], measured < 2)
    return SampledLoop(A, phi, now, previous, outputs, tacho, rotational, TS, delay, math.nan)


def arm_integrator(delay: float = 0.0) -> SampledLoop:
    """ẋ = b u on the arm motor: the arm's loop, its rate a backward difference."""
    return toy_loop(np.zeros((1, 1)), np.array([[0.0, B]]), 2, np.zeros(1), delay)


def motor_double_integrator() -> SampledLoop:
    """ẍ = b u on the rotation motor, its speed read by the tacho."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    return toy_loop(A, np.array([[0.0, 0.0], [B, 0.0]]), 0, np.array([0.0, 1.0]))


def gains(**values: float) -> np.ndarray:
    out = np.zeros(6)
    for name, value in values.items():
        out[GAIN_NAMES.index(name)] = value
    return out


def assert_margin(found: float | None, exact: float) -> None:
    """A margin is the first unstable factor, bisected to MARGIN_TOLERANCE (the slack
    below: the eigenvalues' rounding at |z| = 1)."""
    assert found is not None
    assert exact * (1.0 - 1e-9) <= found <= exact * (1.0 + 2.0 * MARGIN_TOLERANCE)


def test_integrator_under_p_control_is_stable_below_2_over_b_ts() -> None:
    """x⁺ = (1 − b Ts kp) x: |.| < 1 ⇔ kp < 2 / (b Ts); reducing kp never destabilises."""
    loop = arm_integrator()
    kp = 50.0
    m = gain_margin(loop, gains(kp_arm=kp), KP_ARM)
    assert_margin(m.upper, 2.0 / (B * TS) / kp)
    assert m.lower is None


def test_integrator_with_a_backward_difference_matches_jury() -> None:
    """u = −kp x − kd (x_k − x_k−1)/Ts: λ² − (1 − b Ts kp − b kd) λ − b kd = 0 is stable
    (Jury) iff b kd < 1 and b Ts kp + 2 b kd < 2."""
    loop = arm_integrator()
    kp, kd = 40.0, 0.1
    k = gains(kp_arm=kp, kd_arm=kd)
    assert_margin(gain_margin(loop, k, KP_ARM).upper, (2.0 - 2.0 * B * kd) / (B * TS) / kp)
    assert_margin(
        gain_margin(loop, k, KD_ARM).upper, min(1.0 / B, (2.0 - B * TS * kp) / (2.0 * B)) / kd
    )


def test_a_one_sample_delay_halves_the_integrators_critical_gain() -> None:
    """With the voltage of t_k applied over [t_k+1, t_k+2): λ² − λ + b Ts kp = 0, stable
    iff kp < 1 / (b Ts)."""
    kp = 20.0
    m = gain_margin(arm_integrator(TS), gains(kp_arm=kp), KP_ARM)
    assert_margin(m.upper, 1.0 / (B * TS) / kp)


@pytest.mark.parametrize("fraction", [0.1, 0.3, 0.6])
def test_a_fractional_delay_matches_jury(fraction: float) -> None:
    """The voltage of t_k applied from t_k + τ: x⁺ = x − b kp ((Ts − τ) x + τ x⁻), so
    λ² − (1 − b kp (Ts − τ)) λ + b kp τ = 0, stable (Jury) iff b kp τ < 1 and
    b kp (Ts − 2τ) < 2: kp < min(1 / (b τ), 2 / (b (Ts − 2τ)))."""
    tau, kp = fraction * TS, 20.0
    exact = min(1.0 / (B * tau), 2.0 / (B * (TS - 2.0 * tau)) if 2.0 * tau < TS else math.inf)
    m = gain_margin(arm_integrator(tau), gains(kp_arm=kp), KP_ARM)
    assert_margin(m.upper, exact / kp)


def test_mass_under_tacho_pd_has_an_upper_and_a_lower_derivative_margin() -> None:
    """Double integrator, ZOH, u = −kp x − kd v (v at t_k): with α = b kp Ts², β = b kd Ts,
    z² − (2 − α/2 − β) z + (1 − β + α/2) is stable iff α/2 < β < 2 — kp < 2 kd / Ts,
    kd < 2 / (b Ts), and kd > kp Ts / 2: too little damping destabilises the sampled mass."""
    loop = motor_double_integrator()
    kp, kd = 1000.0, 20.0
    k = gains(kp_rotation_motor=kp, kd_rotation_motor=kd)
    assert spectral_radius(loop, k) < 1.0
    assert_margin(gain_margin(loop, k, KP_ROTATION_MOTOR).upper, 2.0 * kd / TS / kp)
    damping = gain_margin(loop, k, KD_ROTATION_MOTOR)
    assert_margin(damping.upper, 2.0 / (B * TS) / kd)
    exact_lower = kp * TS / 2.0 / kd
    assert damping.lower is not None
    assert exact_lower * (1.0 - 2.0 * MARGIN_TOLERANCE) <= damping.lower <= exact_lower


def test_a_zero_gain_has_no_margin() -> None:
    m = gain_margin(arm_integrator(), gains(kp_arm=50.0), KD_ARM)
    assert m.upper is None and m.lower is None


def step_response(x: float, load: float, k: np.ndarray, axis: int) -> np.ndarray:
    """|e| of `axis` (1 turntable, 2 arm) after a 10 µm / 10 µrad step of the set point,
    at rest at x with `load`, in the nonlinear simulation loop (Coulomb friction off,
    ideal sensors): (2000,)."""
    profile = without_coulomb(default_profile())
    samples = 2000
    q = np.zeros((samples, 3))
    q[:, 2] = x
    q[1:, axis] += 1e-5
    q[:, 0] = profile.rotation.gear_ratio * q[:, 1]
    theta = np.zeros(PARAMETER_COUNT)
    theta[FEEDBACK_GAINS] = k
    zeros = np.zeros_like(q)
    schedule = Schedule(TS * np.arange(samples), q, zeros, zeros, np.zeros((samples, 2)), theta)
    result = replay(profile, schedule, ReplaySettings(load=load, ideal_sensors=True))
    assert result.divergence is None
    return np.abs(result.e[:, axis])


@pytest.mark.parametrize(
    ("gain", "axis"), [("kp_turntable", 1), ("kp_arm", 2), ("kd_turntable", 1)]
)
def test_the_simulated_loop_turns_unstable_where_the_margin_says(gain: str, axis: int) -> None:
    """5 % below the margin the step dies out, 5 % above it grows: the linearisation is the
    loop that `rtcli replay` runs (at the stroke's start, 50 kg)."""
    profile = without_coulomb(default_profile())
    x, load = profile.arm.stroke_min, 50.0
    index = GAIN_NAMES.index(gain)
    margin = analyse(profile, x, load).margins[index].upper
    assert margin is not None
    for factor, grows in ((0.95, False), (1.05, True)):
        k = profile.controller.pd.as_array()
        k[index] *= factor * margin
        error = step_response(x, load, k, axis)
        start, end = rms(error[:100, None])[0], rms(error[-100:, None])[0]
        if grows:
            assert end > 10.0 * start, (factor, start, end)
        else:
            assert end < start / 10.0, (factor, start, end)


def test_the_pd_closes_the_rigid_body_modes() -> None:
    """The sampled plant has a pole at z = 1 per axis (the free turntable and carriage);
    under the profile's PD every pole lies inside the unit circle, at every point."""
    profile = default_profile()
    k = profile.controller.pd.as_array()
    for x, load in operating_points(profile):
        loop = loop_at(profile, x, load)
        open_loop = np.linalg.eigvals(loop.phi)
        assert np.sum(np.abs(open_loop - 1.0) < 1e-9) == 2
        assert spectral_radius(loop, k) < 1.0


def test_the_default_pd_meets_its_criterion() -> None:
    """profiles/rt-robot.yaml, controller.pd (benchmarks/tune_pd.py), at the profile's
    computation delay of one sample: at both stroke ends, 0 and 50 kg, every gain may grow
    2.5× and shrink 2.5× without instability, and no gain is idle: its smallest margin
    over the four points is at most 4 (measured 2.55 to 4.45; the smallest, 2.55, of
    kp_turntable, kp_arm, kd_rotation_motor and kd_turntable, 2 % to spare)."""
    profile = default_profile()
    assert profile.controller.computation_delay == profile.controller.sample_time
    analyses = [analyse(profile, x, load) for x, load in operating_points(profile)]
    upper = np.array([[m.upper or math.inf for m in a.margins] for a in analyses])
    lower = np.array([[m.lower or 0.0 for m in a.margins] for a in analyses])
    assert upper.shape == (4, 6)
    assert np.all(upper >= 2.5)
    assert np.all(upper.min(axis=0) <= 4.0)
    assert np.all(lower <= 1.0 / 2.5)
    assert upper.min() == pytest.approx(2.55, abs=0.02)


def clamped_turntable_frequency(x: float, load: float) -> float:
    """The turntable's mode with the rotation motor held fixed, Hz (modal analysis of the
    simulation model without φ0)."""
    import scipy.linalg

    model = simulation_model(default_profile(), load)
    m = model.matrices(x)
    keep = [model.index("phi7"), model.index("gamma")]
    w2 = scipy.linalg.eigvalsh(m.stiffness[np.ix_(keep, keep)], m.mass[np.ix_(keep, keep)])
    return math.sqrt(float(w2[0])) / (2.0 * math.pi)


def test_the_turntable_mode_is_followed_from_the_open_loop() -> None:
    """With no feedback the amplifier still holds the motor's voltage, and the back-EMF
    through 0.45 Ω nearly clamps the motor: the mode lies between the clamped motor's
    frequency and the free one of the modal analysis (18.2 Hz). Under the PD it remains a
    lightly damped rotation pole of the loop."""
    profile = default_profile()
    loop = loop_at(profile, 0.0, 0.0)
    free = turntable_mode(loop, np.zeros(6))
    assert free is not None
    assert clamped_turntable_frequency(0.0, 0.0) < free.frequency < loop.turntable_frequency
    assert loop.turntable_frequency == pytest.approx(18.2, abs=0.1)
    assert 0.0 < free.damping < 0.2
    closed = analyse(profile, 0.0, 0.0)
    mode = closed.turntable_mode
    assert mode is not None
    assert min(abs(p.z - mode.z) for p in closed.poles) < 1e-9
    assert mode.axis == "rotation"
    assert 0.0 < mode.damping < 0.2


OLD_PD = np.array([41.0, 602.0, 8360.0, 0.13, 18.1, 34.8])
"""The PD of rtcli 0.3, tuned to the same criterion with no computation delay."""


def test_a_pd_tuned_without_the_delay_is_unstable_with_it() -> None:
    """The PD tuned for the paper's simulation (no delay) is unstable at the stroke's start,
    empty, once the board's one-sample delay is modelled (largest |z| 1.0086, as an own
    discretisation of the YAML numbers gave), and reported so, not raised; without the
    delay it is stable."""
    profile = default_profile()
    delayed = analyse(profile, profile.arm.stroke_min, 0.0, gains=OLD_PD)
    assert not delayed.stable and delayed.margins == ()
    assert delayed.spectral_radius == pytest.approx(1.0086, abs=2e-4)
    assert analyse(profile, profile.arm.stroke_min, 0.0, delay=0.0, gains=OLD_PD).stable


@pytest.mark.parametrize(
    ("x", "load", "delay", "message"),
    [
        (0.5, 0.0, 0.0, "--x 0.5 m: outside the stroke [-0.27, 0.365] m"),
        (0.0, 60.0, 0.0, "--load 60 kg: expected 0 to 50 kg (the arm's maximum load)"),
        (math.nan, 0.0, 0.0, "--x nan m: outside the stroke [-0.27, 0.365] m"),
        (0.0, 0.0, 0.008, "--computation-delay 0.008 s: expected 0 to the sample time, 0.007 s"),
        (0.0, 0.0, -1e-3, "--computation-delay -0.001 s: expected 0 to the sample time, 0.007 s"),
    ],
)
def test_bad_operating_points_are_refused(
    x: float, load: float, delay: float, message: str
) -> None:
    with pytest.raises(InvalidInputError) as caught:
        analyse(default_profile(), x, load, delay)
    assert caught.value.message == message


def test_the_delayed_loop_tracks_as_measured_at_50_kg() -> None:
    """The four-wave path at 50 kg, fixed gains, the one-sample delay (the board reading its
    table a sample ahead) and the PD tuned for it: turntable 2.5e-4 rad, arm 4.3e-5 m RMS
    (measured; 1.0e-4 m when the table is not read ahead; 2.1e-5 m without the delay with
    the old PD, whose arm gain was twice as high)."""
    result = replay(
        default_profile(), schedule_for(shipped_path("four-waves.yaml")), ReplaySettings(load=50.0)
    )
    assert result.divergence is None
    turntable, arm = rms(result.e)[1:]
    assert turntable == pytest.approx(2.46e-4, rel=0.25)
    assert arm == pytest.approx(4.25e-5, rel=0.25)
