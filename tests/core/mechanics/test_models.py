"""The lumped-parameter models: the paper's eigenfrequencies, Guyan exactness, mechanics."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from rtcli.core.control.computed_torque import CONTROL_MASTERS, control_model
from rtcli.core.mechanics.guyan import condensation_matrix
from rtcli.core.mechanics.modal import lowest_flexible_frequency, modes
from rtcli.core.mechanics.robot_model import (
    EXTENDED_COORDINATES,
    extended_model,
    generalized_forces,
    mechanical_energy,
    rigid_positions,
    turntable_inertia,
)
from rtcli.core.mechanics.simulation_model import SIMULATION_MASTERS, simulation_model
from tests.physics import conservative, default_profile

STROKE = np.linspace(-0.270, 0.365, 12)


def test_extended_model_has_the_papers_coordinates() -> None:
    model = extended_model(default_profile())
    assert model.coordinates == EXTENDED_COORDINATES
    assert model.dof == 11


def test_lowest_rotational_mode_is_18_2_hz_at_mid_stroke() -> None:
    f = lowest_flexible_frequency(extended_model(default_profile()), 0.0, "rotation")
    assert f == pytest.approx(18.2, abs=0.2)


def test_lowest_translational_mode_runs_from_110_to_134_hz_monotonically() -> None:
    model = extended_model(default_profile())
    f = np.array([lowest_flexible_frequency(model, x, "translation") for x in STROKE])
    assert f[0] == pytest.approx(110.0, abs=2.0)
    assert f[-1] == pytest.approx(134.0, abs=2.0)
    assert np.all(np.diff(f) > 0.0)


def test_rotational_mode_follows_the_turntable_inertia() -> None:
    """Heavier J2(x) (arm further out, more load) means a lower rotational mode."""
    profile = default_profile()
    for load in (0.0, 20.0, 50.0):
        model = extended_model(profile, load)
        f = np.array([lowest_flexible_frequency(model, x, "rotation") for x in STROKE])
        j2 = np.array([turntable_inertia(profile, x, load) for x in STROKE])
        order = np.argsort(j2)
        assert np.all(np.diff(f[order]) < 0.0)
    f0 = lowest_flexible_frequency(extended_model(profile, 0.0), 0.3, "rotation")
    f50 = lowest_flexible_frequency(extended_model(profile, 50.0), 0.3, "rotation")
    assert f50 < 0.8 * f0


@pytest.mark.parametrize("load", [0.0, 50.0])
def test_reduced_models_keep_the_lowest_modes_within_2_percent(load: float) -> None:
    profile = default_profile()
    ext = extended_model(profile, load)
    sim = simulation_model(profile, load)
    ctl = control_model(profile, load)
    for x in STROKE:
        for axis in ("rotation", "translation"):
            reference = lowest_flexible_frequency(ext, x, axis)
            assert lowest_flexible_frequency(sim, x, axis) == pytest.approx(reference, rel=0.02)
        reference = lowest_flexible_frequency(ext, x, "rotation")
        assert lowest_flexible_frequency(ctl, x, "rotation") == pytest.approx(reference, rel=0.02)


def test_model_sizes_and_masters() -> None:
    profile = default_profile()
    assert simulation_model(profile).coordinates == SIMULATION_MASTERS
    assert len(SIMULATION_MASTERS) == 5
    assert control_model(profile).coordinates == CONTROL_MASTERS


@pytest.mark.parametrize("x", [-0.27, 0.0, 0.365])
def test_mass_and_stiffness_are_symmetric_and_semidefinite(x: float) -> None:
    for model in (
        extended_model(default_profile(), 30.0),
        simulation_model(default_profile(), 30.0),
        control_model(default_profile(), 30.0),
    ):
        m = model.matrices(x)
        for a in (m.mass, m.stiffness, m.damping):
            assert_allclose(a, a.T, rtol=0, atol=1e-9 * np.abs(a).max())
        assert np.linalg.eigvalsh(m.mass).min() > 0.0
        k = m.stiffness
        assert np.linalg.eigvalsh(k).min() > -1e-9 * np.abs(k).max()


def test_each_free_chain_has_one_rigid_body_mode() -> None:
    profile = default_profile()
    model = extended_model(profile)
    rigid = [md for md in modes(model, 0.1) if md.rigid]
    assert sorted(md.axis for md in rigid) == ["rotation", "translation"]
    m = model.matrices(0.1)
    q = rigid_positions(profile, model.coordinates, 0.7, 0.2)
    assert_allclose(m.stiffness @ q, 0.0, atol=1e-6)


def test_guyan_is_exact_for_a_static_load() -> None:
    """Hold the motors, load the turntable and the carriage: the masters deflect alike."""
    profile = default_profile()
    ext = extended_model(profile, 20.0)
    for reduced in (simulation_model(profile, 20.0), control_model(profile, 20.0)):
        for x in (-0.2, 0.3):
            m_ext, m_red = ext.matrices(x), reduced.matrices(x)
            # Extended: fix φ0 and ψ0, 100 N m on γ, 500 N on x.
            held = [ext.index("phi0"), ext.index("psi0")]
            free = [i for i in range(ext.dof) if i not in held]
            load = np.zeros(ext.dof)
            load[ext.index("gamma")], load[ext.index("x")] = 100.0, 500.0
            q = np.zeros(ext.dof)
            q[free] = np.linalg.solve(m_ext.stiffness[np.ix_(free, free)], load[free])
            # Reduced: fix its motor coordinates the same way, same loads on its masters.
            held_r = [i for i, c in enumerate(reduced.coordinates) if c in ("phi0", "psi0")]
            free_r = [i for i in range(reduced.dof) if i not in held_r]
            load_r = np.zeros(reduced.dof)
            load_r[reduced.index("gamma")], load_r[reduced.index("x")] = 100.0, 500.0
            q_r = np.zeros(reduced.dof)
            k_r = m_red.stiffness[np.ix_(free_r, free_r)]
            if reduced.name == "control":
                # The control model's arm is rigid to its motor: check the rotation only.
                free_r = [reduced.index("gamma")]
                k_r = m_red.stiffness[np.ix_(free_r, free_r)]
                q_r[free_r] = np.linalg.solve(k_r, load_r[free_r])
                assert q_r[reduced.index("gamma")] == pytest.approx(q[ext.index("gamma")], rel=1e-9)
            else:
                q_r[free_r] = np.linalg.solve(k_r, load_r[free_r])
                for name in ("gamma", "x"):
                    assert q_r[reduced.index(name)] == pytest.approx(q[ext.index(name)], rel=1e-9)


def test_condensation_matrix_reproduces_the_static_slave_response() -> None:
    k = np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    t = condensation_matrix(k, [0, 2])
    assert_allclose(t, [[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])


def _free_motion(model, y0: np.ndarray, t_end: float):  # type: ignore[no-untyped-def]
    n = model.dof

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        q, dq = y[:n], y[n:]
        m = model.matrices(float(q[model.x_index]))
        f = generalized_forces(model, m, q, dq, np.zeros(2))
        return np.concatenate([dq, np.linalg.solve(m.mass, f)])

    return solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-10, atol=1e-12)


def test_coriolis_and_centrifugal_terms_conserve_energy() -> None:
    """Undamped free motion with the turntable spinning and the arm sliding out: the
    kinetic energy moves between the axes (J2(x) changes), the total stays constant."""
    profile = default_profile()
    for model in (
        conservative(extended_model(profile, 50.0)),
        conservative(control_model(profile, 50.0)),
    ):
        n = model.dof
        q0 = rigid_positions(profile, model.coordinates, 0.0, -0.2)
        dq0 = rigid_positions(profile, model.coordinates, 1.5, 0.8)
        sol = _free_motion(model, np.concatenate([q0, dq0]), 0.15)
        energies = [
            mechanical_energy(model.matrices(float(y[model.x_index])), y[:n], y[n:])
            for y in sol.y.T
        ]
        x_path = sol.y[model.x_index]
        assert x_path.max() - x_path.min() > 0.1  # the arm really moved
        spin = sol.y[n + model.index("gamma")]
        assert spin[-1] < 0.95 * spin[0]  # and the turntable slowed down as J2 grew
        assert np.ptp(energies) < 1e-7 * energies[0]


def test_power_balance_with_damping_and_input() -> None:
    """dE/dt = q̇ᵀ G τ − q̇ᵀ D q̇ along a driven, damped motion (no Coulomb friction)."""
    profile = default_profile()
    model = extended_model(profile, 10.0)
    model = type(model)(**{**model.__dict__, "friction_levels": 0.0 * model.friction_levels})
    n = model.dof
    tau = np.array([0.8, 0.5])

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        q, dq = y[:n], y[n : 2 * n]
        m = model.matrices(float(q[model.x_index]))
        f = generalized_forces(model, m, q, dq, tau)
        work = dq @ model.input_matrix @ tau - dq @ m.damping @ dq
        return np.concatenate([dq, np.linalg.solve(m.mass, f), [work]])

    y0 = np.concatenate(
        [
            rigid_positions(profile, model.coordinates, 0.0, 0.0),
            rigid_positions(profile, model.coordinates, 0.5, 0.3),
            [0.0],
        ]
    )
    sol = solve_ivp(rhs, (0.0, 0.3), y0, method="DOP853", rtol=1e-11, atol=1e-12)
    y_end = sol.y[:, -1]
    e0 = mechanical_energy(model.matrices(float(y0[model.x_index])), y0[:n], y0[n : 2 * n])
    e1 = mechanical_energy(model.matrices(float(y_end[model.x_index])), y_end[:n], y_end[n : 2 * n])
    assert e1 - e0 == pytest.approx(y_end[-1], rel=1e-7)
    assert abs(y_end[-1]) > 1.0  # the balance is not trivially 0 = 0
