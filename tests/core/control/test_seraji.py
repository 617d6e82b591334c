"""The adaptation law: Lyapunov P, the two structures' regressors, the gain rule, the
options (normalisation, projection, dead zone, leakage), and what it identifies."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rtcli.core.control.computed_torque import control_model, model_parameters
from rtcli.core.control.parameters import (
    FEEDBACK_GAINS,
    MODEL_PARAMETERS,
    PARAMETER_NAMES,
    PAYLOAD,
    STRUCTURES,
    adapted_mask,
)
from rtcli.core.control.regressors import feedback_effort, paper_regressors
from rtcli.core.control.replay import (
    ReplaySettings,
    law_of,
    regressors_of,
    replay,
    sensors_of,
)
from rtcli.core.control.seraji import (
    learning_regressors,
    lyapunov_p,
    reference_matrix,
    static_sensitivity,
)
from rtcli.core.mechanics.plant import Motors, Plant
from rtcli.core.profile import AxisReference, ReferenceModel
from rtcli.core.study.statistics import rms
from tests.physics import (
    default_profile,
    path_of,
    schedule_for,
    shipped_path,
    with_adaptation,
    without_coulomb,
)


def _law(profile, schedule):  # type: ignore[no-untyped-def]
    """The law a replay of `schedule` adapts with (the profile's settings), computed anew
    (not `law_of`'s cached one: a test may change the module's constants)."""
    return law_of.__wrapped__(profile, schedule, None, None, None, True)


def _adaptive(profile, schedule, **settings):  # type: ignore[no-untyped-def]
    return replay(profile, schedule, ReplaySettings(adaptive=True, **settings))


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
    """Each paper parameter acts on its own actuator with its own signal (B2^R multiplies
    φ̇, not φ; B2^T φ̇²), and u_PD = +Kp e + Kd ė."""
    q_d, dq_d, ddq_d = np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), np.array([7, 8, 9.0])
    phi = paper_regressors(q_d[None], dq_d[None], ddq_d[None], None)[0]

    def effort(name: str) -> np.ndarray:
        return phi[PARAMETER_NAMES.index(name)]

    assert_allclose(effort("a_r"), [7.0, 0.0])
    assert_allclose(effort("a_t"), [0.0, 9.0])
    assert_allclose(effort("b2_r"), [5.0, 0.0])
    assert_allclose(effort("b2_t"), [0.0, 25.0])
    assert_allclose(effort("c_t"), [0.0, 3.0])
    assert_allclose(effort("f_t"), [0.0, 1.0])  # sign(ẋ_d)
    assert_allclose(effort("payload"), [0.0, 0.0])  # not a paper parameter
    gains = np.zeros(6)
    gains[[1, 5]] = 1.0  # kp_turntable, kd_arm
    assert_allclose(feedback_effort(gains, np.array([0.1, 0.2, 0.3]), np.array([0.4, 0.5, 0.6])),
                    [0.2, 0.6])  # fmt: skip


def test_each_structure_adapts_what_it_names() -> None:
    assert adapted_mask("paper").sum() == 17 and not adapted_mask("paper")[PAYLOAD]
    payload = adapted_mask("payload")
    assert payload[PAYLOAD] and payload[FEEDBACK_GAINS].all()
    assert STRUCTURES["payload"] == set(PARAMETER_NAMES) - {"b2_r", "b2_t", "c1_r", "c2_r", "c_t"}


def test_the_payload_regressor_is_the_control_models_voltage_and_windup_per_kg() -> None:
    """The computed torque of the control model with 50 kg, less that with none, is 50 ×
    the payload's regressors: both motors' stored voltages and the desired motor path."""
    profile = default_profile()
    path = shipped_path("four-waves.yaml")
    empty, loaded = schedule_for(path), schedule_for(path, model_load=50.0)
    regressors = regressors_of(profile, empty)
    voltage = loaded.u_stored - empty.u_stored
    predicted = 50.0 * regressors.held()[:, PAYLOAD, :]
    assert np.all(rms(voltage - predicted) < 2e-3 * rms(voltage))
    windup = loaded.q_d[:, 0] - empty.q_d[:, 0]
    assert rms(windup - 50.0 * regressors.windup[:, 0]) < 3e-3 * rms(windup)
    # the payload is all the model's difference: the inertias and the rest stay
    assert_allclose(loaded.parameters[PAYLOAD], 50.0)


def _mean_rates(profile, schedule):  # type: ignore[no-untyped-def]
    """Eigenvalues of the mean parameter-error dynamics Γ ⟨g hᵀ⟩ / n̄, 1/s."""
    law = _law(profile, schedule)
    adapted = np.flatnonzero(law.adapted[MODEL_PARAMETERS])
    sensitivity = static_sensitivity(
        law.p2, law.actuator_map, profile.controller.pd.as_array(), 200.0
    )
    g = learning_regressors(regressors_of(profile, schedule), law.windup_weight)
    excitation = np.einsum("kpa,kqa->pq", g, g * sensitivity.voltage) / g.shape[0]
    sub = np.ix_(adapted, adapted)
    return np.linalg.eigvals(law.gain[sub] @ excitation[sub] / (1.0 + adapted.size))


def test_the_gain_rule_gives_every_direction_the_profiles_time_constant(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Unregularised, Γ ⟨g hᵀ⟩ / n̄ = 1/τ: every direction of the parameter error decays with
    the profile's time constant however correlated the regressors; the regularised law of
    the profile keeps every rate real, positive and no faster than that."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    tau = profile.controller.adaptation.time_constant
    rates = _mean_rates(profile, schedule)
    assert np.all(np.abs(rates.imag) < 1e-9 * np.abs(rates.real))
    assert np.all(rates.real > 0.1 / tau) and np.all(rates.real <= 1.0 / tau * 1.001)
    monkeypatch.setattr("rtcli.core.control.seraji.RIDGE", 0.0)
    exact = _mean_rates(profile, schedule)
    assert_allclose(exact, 1.0 / tau, rtol=1e-6)


def test_a_parameter_the_structure_does_not_adapt_never_moves() -> None:
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    for structure in ("paper", "payload"):
        history = _adaptive(profile, schedule, load=50.0, structure=structure).parameter_history
        frozen = ~adapted_mask(structure)
        assert np.array_equal(history[:, frozen], np.repeat(history[:1, frozen], len(history), 0))
        assert np.all(np.ptp(history[:, ~frozen], axis=0) > 0.0), structure


def test_parameters_change_only_every_n_samples() -> None:
    """The laws integrate every sample, the controller takes new parameters every N (the
    last block cut short so that the last set acts within the run): its model part is the
    stored voltage plus the last update's Δθ · regressor, sample by sample, read a sample
    ahead (the board's one-sample computation delay: the voltage computed at t_k acts over
    the next sample, and the board knows it)."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    ts = profile.controller.sample_time
    result = _adaptive(profile, schedule, load=50.0, update_every=20)
    n_samples = schedule.t.shape[0]
    assert len(result.update_times) == 1 + (n_samples - 2) // 20 + 1
    assert_allclose(np.diff(result.update_times[:-1]), 20 * ts, rtol=1e-9)
    assert result.update_times[-1] == pytest.approx(schedule.t[-1])
    regressors = regressors_of(profile, schedule)
    for block in (0, 57, 120, 168):
        delta = (result.parameter_history[block] - schedule.parameters)[MODEL_PARAMETERS]
        assert block == 0 or np.any(delta != 0.0)
        rows = slice(20 * block, 20 * block + 20)
        ahead = np.minimum(np.arange(20 * block, 20 * block + 20) + 1, n_samples - 1)
        added = np.einsum("kpa,p->ka", regressors.held()[ahead], delta)
        assert_allclose(result.u_feedforward[rows], schedule.u_stored[ahead] + added, atol=1e-12)


def test_the_payload_is_identified_on_the_control_models_own_plant() -> None:
    """Plant = the control model with 20 kg (no Coulomb friction, ideal sensors), the model
    assumes none: after three replays the payload structure has found the 20 kg within
    0.5 %, the arm's mass and both back-EMF terms stay the model's. A_R alone moves, by
    about a quarter against the tuned PD: the stored voltage is held over each 7 ms
    sample, and a motor whose back-EMF time constant is about one sample lags that hold by
    ≈ 0.9 ms × its acceleration, which a larger A_R makes up."""
    profile = without_coulomb(default_profile())
    plant = Plant(control_model(profile, 20.0), Motors.of(profile))
    start = schedule_for(shipped_path("four-waves.yaml"), profile)
    schedule = start
    for _ in range(3):
        result = replay(
            profile, schedule, ReplaySettings(load=20.0, adaptive=True, ideal_sensors=True),
            plant=plant,
        )  # fmt: skip
        schedule = result.next_schedule
    theta = result.final_parameters
    assert theta[PAYLOAD] == pytest.approx(20.0, rel=0.005)
    for name, tolerance in (("a_t", 0.01), ("b1_r", 1e-3), ("b1_t", 1e-3), ("a_r", 0.3)):
        i = PARAMETER_NAMES.index(name)
        assert theta[i] == pytest.approx(start.parameters[i], rel=tolerance), name


def test_the_paper_structure_learns_the_arms_mass_and_back_emf() -> None:
    """Plant = the control model with 20 kg (no Coulomb, ideal sensors); the model is 30 %
    low. On an arm-only path the arm's A^T and B1^T are identifiable: after two replays
    (the first overshoots while C^T, on the position, moves too) they are the plant's
    within 1 %."""
    profile = without_coulomb(default_profile())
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
    plant = Plant(control_model(profile, 20.0), Motors.of(profile))
    truth = model_parameters(control_model(profile, 20.0), Motors.of(profile), 0.0, 1.0)
    start = schedule_for(arm_only, profile, model_error=-0.3)
    schedule = start
    settings = ReplaySettings(load=20.0, adaptive=True, ideal_sensors=True, structure="paper")
    for _ in range(2):
        result = replay(profile, schedule, settings, plant=plant)
        schedule = result.next_schedule
    for name in ("a_t", "b1_t"):
        i = PARAMETER_NAMES.index(name)
        assert result.final_parameters[i] == pytest.approx(truth[i], rel=0.01), name
        assert abs(start.parameters[i] - truth[i]) > 0.25 * abs(truth[i])  # it was 30 % off


def test_the_dead_zone_ignores_errors_the_encoders_cannot_see() -> None:
    profile = with_adaptation(default_profile(), dead_zone=True)
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    law = _law(profile, schedule)
    resolution = sensors_of(profile).resolution
    assert_allclose(law.dead_zone, resolution)
    inside = 0.9 * resolution * np.array([1.0, -1.0, 1.0])
    assert_allclose(law.error_signal(inside, np.zeros(3)), 0.0)
    outside = law.error_signal(3.0 * resolution, np.zeros(3))  # 2 resolutions beyond it
    assert_allclose(outside, 2.0 * law.error_signal(2.0 * resolution, np.zeros(3)))
    assert np.all(outside != 0.0)


def test_normalisation_bounds_how_fast_a_large_error_moves_a_gain() -> None:
    """Each feedback gain's step saturates: an error 100 × its reference moves it no more
    than its reference error's step times (1 + 1) / 1."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    law = _law(profile, schedule)
    voltage = np.zeros((12, 2))
    reference = law.reference[FEEDBACK_GAINS][:3]

    def gain_step(scale: float) -> np.ndarray:
        e = scale * reference
        return law.integrand(law.error_signal(e, np.zeros(3)), voltage, 0.0, e,
                             np.zeros(3))[FEEDBACK_GAINS][:3]  # fmt: skip

    at_reference, far = gain_step(1.0), gain_step(100.0)
    assert np.all(far > 0.0) and np.all(far <= 2.0 * at_reference * 1.0001)
    unnormalised = dataclasses.replace(law, normalized=False)
    e = 100.0 * reference
    raw = unnormalised.integrand(
        unnormalised.error_signal(e, np.zeros(3)), voltage, 0.0, e, np.zeros(3)
    )[FEEDBACK_GAINS][:3]
    assert np.all(raw > 1000.0 * at_reference)


def test_projection_holds_the_parameters_in_their_physical_bounds() -> None:
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    law = _law(profile, schedule)
    theta = schedule.parameters.copy()
    theta[PAYLOAD] = 1e6
    theta[PARAMETER_NAMES.index("kp_arm")] = -5.0
    theta[PARAMETER_NAMES.index("a_t")] = -1.0
    held = law.project(theta)
    assert held[PAYLOAD] == pytest.approx(1.2 * profile.arm.max_load)
    assert held[PARAMETER_NAMES.index("kp_arm")] == 0.0
    assert held[PARAMETER_NAMES.index("a_t")] == 0.0
    loose = dataclasses.replace(law, projected=False).project(theta)
    assert loose[PAYLOAD] == 1e6 and loose[PARAMETER_NAMES.index("a_t")] == -1.0
    assert loose[PARAMETER_NAMES.index("kp_arm")] == 0.0  # the paper's clamp holds always


def test_runaway_adaptation_stops_the_run_as_diverged() -> None:
    """Far too fast a law: with projection it runs into the model voltage's bound, without
    it a parameter leaves its physical bounds; either stops the run, saying so."""
    schedule = schedule_for(shipped_path("four-waves.yaml"))
    for projection, words in ((True, "model voltage"), (False, "outside its physical bounds")):
        profile = with_adaptation(default_profile(), projection=projection)
        result = _adaptive(profile, schedule, load=50.0, adaptation_scale=200.0)
        assert result.divergence is not None, projection
        assert result.divergence.reason.startswith("runaway adaptation")
        assert words in result.divergence.reason
        assert result.samples < schedule.t.shape[0]


def test_leakage_pulls_the_parameters_back_and_proportional_terms_act_at_once() -> None:
    """σ-modification and Seraji's proportional terms (both off by default)."""
    profile = default_profile()
    schedule = schedule_for(shipped_path("skew-sine.yaml"))
    plain = _adaptive(profile, schedule, load=50.0)
    leaky = _adaptive(with_adaptation(profile, leakage=2.0), schedule, load=50.0)
    start = schedule.parameters[PAYLOAD]
    assert (
        0.0
        < leaky.final_parameters[PAYLOAD] - start
        < 0.5 * (plain.final_parameters[PAYLOAD] - start)
    )
    proportional = _adaptive(with_adaptation(profile, proportional_ratio=0.05), schedule, load=50.0)
    assert not np.array_equal(proportional.parameter_history, plain.parameter_history)
    assert proportional.divergence is None
