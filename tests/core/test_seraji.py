"""The adaptive controller: Lyapunov P, the integral laws' mechanics, the paper's §4 claims."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rtcli.core.closed_loop import regressor_voltage
from rtcli.core.computed_torque import control_model, model_parameters
from rtcli.core.plant import Motors, Plant
from rtcli.core.profile import AxisReference, ReferenceModel
from rtcli.core.replay import ReplaySettings, friction_speed, replay
from rtcli.core.seraji import (
    FEEDBACK_GAINS,
    MODEL_PARAMETERS,
    PARAMETER_NAMES,
    control_effort,
    lyapunov_p,
    reference_matrix,
    signal_vector,
)
from rtcli.core.statistics import rms
from tests.physics import (
    default_profile,
    path_of,
    schedule_for,
    shipped_path,
    with_adaptation,
    with_feedback_gains,
    without_coulomb,
)


def test_p_solves_the_lyapunov_equation_and_is_positive_definite() -> None:
    reference = ReferenceModel(
        rotation_motor=AxisReference(damping=0.7, frequency=20.0),
        turntable=AxisReference(damping=1.0, frequency=30.0),
        arm=AxisReference(damping=0.5, frequency=45.0),
    )
    rng = np.random.default_rng(1)
    a = rng.standard_normal((6, 6))
    q = a @ a.T + 6.0 * np.eye(6)
    P = lyapunov_p(reference, q)
    D = reference_matrix(reference)
    assert_allclose(P @ D + D.T @ P, -q, atol=1e-9 * np.abs(q).max())
    assert_allclose(P, P.T)
    assert np.linalg.eigvalsh(P).min() > 0.0


def test_the_structure_of_eqs_13_and_15() -> None:
    """Each parameter acts on its own actuator with its own signal (the paper's B2^R
    multiplies φ̇, not φ), and u_PD = +Kp e + Kd ė."""
    q_d, dq_d, ddq_d = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), np.array([7, 8, 9.0])
    e, de = np.array([0.1, 0.2, 0.3]), np.array([0.4, 0.5, 0.6])
    s = signal_vector(q_d, dq_d, ddq_d, e, de)

    def effort(name: str) -> np.ndarray:
        theta = np.zeros(17)
        theta[PARAMETER_NAMES.index(name)] = 1.0
        return control_effort(theta, s)

    assert_allclose(effort("a_r"), [7.0, 0.0])
    assert_allclose(effort("a_t"), [0.0, 9.0])
    assert_allclose(effort("b2_r"), [5.0, 0.0])
    assert_allclose(effort("b2_t"), [0.0, 25.0])  # φ̇_d²
    assert_allclose(effort("c_t"), [0.0, 3.0])
    assert_allclose(effort("f_t"), [0.0, 1.0])  # sign(ẋ_d)
    assert_allclose(effort("kp_turntable"), [0.2, 0.0])
    assert_allclose(effort("kd_arm"), [0.0, 0.6])


def _adaptive(profile, schedule, **settings):  # type: ignore[no-untyped-def]
    return replay(profile, schedule, ReplaySettings(adaptive=True, **settings))


def test_a_parameter_whose_gain_is_zero_never_moves() -> None:
    profile = default_profile()
    gains = profile.controller.adaptation.gains.as_array()
    result = _adaptive(profile, schedule_for(shipped_path("skew-sine.yaml")), load=50.0)
    history = result.parameter_history
    frozen = gains == 0.0
    assert frozen.any() and (~frozen).any()
    assert np.array_equal(history[:, frozen], np.repeat(history[:1, frozen], len(history), 0))
    assert np.all(np.ptp(history[:, ~frozen], axis=0) > 0.0)


def test_parameters_change_only_every_n_samples() -> None:
    """The laws integrate every sample, the controller takes new parameters every N: its
    model part is the stored voltage plus the last update's Δθ · regressor, sample by sample."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    ts = profile.controller.sample_time
    result = _adaptive(profile, schedule, load=50.0, update_every=20)
    n_samples = schedule.t.shape[0]
    assert len(result.update_times) == 1 + n_samples // 20
    assert_allclose(np.diff(result.update_times), 20 * ts, rtol=1e-9)
    law_speed = friction_speed(profile)
    for block in (0, 57, 120, 169):
        delta = result.parameter_history[block] - schedule.parameters
        assert block == 0 or np.any(delta[MODEL_PARAMETERS] != 0.0)
        rows = slice(20 * block, 20 * block + 20)
        added = regressor_voltage(schedule, delta[MODEL_PARAMETERS], law_speed)
        expected = schedule.u_stored[rows] + added[rows]
        assert_allclose(result.u_feedforward[rows], expected, rtol=1e-12, atol=1e-12)


def test_adapted_parameters_converge_to_the_plants_on_an_exact_control_model_plant() -> None:
    """Plant = the control model with 20 kg, no Coulomb friction, ideal sensors; the model
    is 30 % low. On an arm-only path the arm's mass and back-EMF term are identifiable."""
    profile = without_coulomb(default_profile())
    load = 20.0
    arm_only = path_of(
        """\
start: {turntable: 0.0, arm: -0.2}
dwell: 0.35
waves: 6
segments:
  - {duration: 2.1, arm: {stroke: 0.5}}
  - {duration: 2.1, arm: {stroke: -0.5}}
""",
        profile,
    )
    names = ("a_t", "b1_t")
    only_arm = dict.fromkeys(PARAMETER_NAMES, 0.0) | {"a_t": 1e8, "b1_t": 1e8}
    profile = with_adaptation(profile, **only_arm)
    plant = Plant(control_model(profile, load), Motors.of(profile))
    truth = model_parameters(control_model(profile, load), Motors.of(profile), 0.0, 1.0)
    schedule = schedule_for(arm_only, profile, model_error=-0.3)
    result = replay(
        profile,
        schedule,
        ReplaySettings(load=load, adaptive=True, ideal_sensors=True),
        plant=plant,
    )
    for name in names:
        i = PARAMETER_NAMES.index(name)
        start, end, true = schedule.parameters[i], result.final_parameters[i], truth[i]
        assert abs(end - true) < 0.1 * abs(start - true), name
        assert end == pytest.approx(true, rel=0.01), name


def test_claim_1_adaptive_beats_non_adaptive_at_0_kg() -> None:
    """Paper Fig. 9: same initial parameters, 0 kg; the control model lacks the Coulomb
    friction, which F learns."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    fixed = rms(replay(profile, schedule, ReplaySettings()).e)
    adapted = rms(_adaptive(profile, schedule).e)
    assert adapted[1] < fixed[1] / 1.5
    assert adapted[2] < fixed[2] / 1.5


@pytest.mark.xfail(
    strict=True,
    reason="issue 11: against the PD tuned to its margins (not the old, soft one) today's "
    "law reaches 1.9× (turntable) and 3.6× (arm); items 2-3 of the issue are to restore it",
)
def test_claim_2_at_50_kg_adaptation_divides_the_error_by_the_papers_factors() -> None:
    """Paper Figs. 8, 10: 2× on the turntable, 6× on the arm."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    fixed = rms(replay(profile, schedule, ReplaySettings(load=50.0)).e)
    adapted = rms(_adaptive(profile, schedule, load=50.0).e)
    assert fixed[1] / adapted[1] > 2.0
    assert fixed[2] / adapted[2] > 6.0


def test_claim_5_adaptation_stabilises_feedback_gains_that_are_not() -> None:
    """Paper §4.2: a turntable gain that drives the 18 Hz mode unstable (4000 V/rad: 2.1-2.4×
    the critical gain over the path's stroke, `rtcli model margins`); the adaptation
    stiffens the motor loop until the oscillation dies, and no gain goes negative."""
    profile = default_profile()
    schedule = with_feedback_gains(
        schedule_for(shipped_path("four-waves.yaml")), kp_turntable=4000.0
    )
    fixed = replay(profile, schedule, ReplaySettings())
    adapted = _adaptive(profile, schedule)
    n = fixed.samples
    last_fixed = rms(fixed.e[-n // 4 :])[1]
    last_adapted = rms(adapted.e[-n // 4 :])[1]
    assert last_fixed > 1e-2  # the fixed loop oscillates (limit cycle in saturation)
    assert last_adapted < last_fixed / 10.0
    assert np.all(adapted.parameter_history[:, FEEDBACK_GAINS] >= 0.0)


def test_claim_6_successive_replays_learn() -> None:
    """Teach once, replay many times: at 50 kg with the model 30 % low, each replay starts
    from the previous one's stored voltages and parameters, and does better."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("four-waves.yaml"), model_error=-0.3)
    errors = []
    for _ in range(3):
        result = _adaptive(profile, schedule, load=50.0)
        errors.append(rms(result.e))
        schedule = dataclasses.replace(
            schedule, u_stored=result.stored_voltage, parameters=result.final_parameters
        )
    errors_array = np.array(errors)
    assert np.all(np.diff(errors_array[:, 2]) < 0.0)  # arm
    assert errors_array[1, 1] < errors_array[0, 1]  # turntable
    assert errors_array[-1, 1] < 2e-4 and errors_array[-1, 2] < 1e-4


def test_leakage_pulls_the_parameters_back_and_proportional_terms_act_at_once() -> None:
    """σ-modification and Seraji's proportional terms (both off by default)."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    i = PARAMETER_NAMES.index("a_t")
    plain = _adaptive(profile, schedule, load=50.0)
    leaky = _adaptive(with_adaptation(profile, leakage=5.0), schedule, load=50.0)
    start = schedule.parameters[i]
    assert (
        0.0 < abs(leaky.final_parameters[i] - start) < 0.5 * abs(plain.final_parameters[i] - start)
    )
    proportional = _adaptive(with_adaptation(profile, proportional_ratio=0.05), schedule, load=50.0)
    assert not np.array_equal(proportional.parameter_history, plain.parameter_history)
    assert proportional.divergence is None
