"""Offline computed-torque feedforward on the 3-DOF control model (paper eqs. 2–5, 10–13).

Given the desired turntable angle φ_d(t) and arm position x_d(t):

1. The motor angle that puts the flexible turntable on φ_d. The turntable's row of the
   control model has no input, so it fixes φm: with φm = c φ + δ, c = −K_φφ / K_φm = i^R
   (the rigid part) and δ the windup,
       K_φm δ + D_φm δ̇ + M_φm δ̈ = −(M_φm c + M_φφ) φ̈ − (D_φm c + D_φφ + ẋ M'_φφ) φ̇ − f_c,φ,
   solved by fixed-point iteration (δ's own derivatives are numerical and tiny).
2. The torques: the rotation motor's and the arm's rows of the model along the desired
   state, Coriolis, centrifugal and the friction the model knows included.
3. The voltages by the DC-motor equation u = R i + L di/dt + Ke ω, i = τ / Kt, and the
   value stored for sample k is their mean over [t_k, t_k+1), which the zero-order
   hold of the controller then applies.

The model can be made wrong on purpose: `model_error` (`rtcli.core.control.model_error`)
scales each group of the control model's parameters — inertias, springs, dampers,
Coulomb friction, the back-EMF constant — by its own 1 + F (one F for all: every one of
the 11 model parameters, and the voltage, by exactly 1 + F); `model_load` is the payload
the model assumes.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Matrix, Vector
from rtcli.core.control.model_error import EXACT, ModelError
from rtcli.core.control.parameters import PARAMETER_NAMES
from rtcli.core.errors import LimitViolation
from rtcli.core.mechanics.guyan import reduce_model
from rtcli.core.mechanics.plant import Motors
from rtcli.core.mechanics.robot_model import (
    ARM,
    ROTATION_MOTOR,
    TURNTABLE,
    MatrixTable,
    MechanicalModel,
    ModelMatrices,
    extended_model,
    generalized_forces,
    slip,
    tabulate,
)
from rtcli.core.paths.trajectory import Trajectory, zero_order_hold_average
from rtcli.core.profile import Profile

CONTROL_MASTERS: tuple[str, str, str] = (ROTATION_MOTOR, TURNTABLE, ARM)
WINDUP_ITERATIONS = 4


def scaled_model(model: MechanicalModel, error: ModelError) -> MechanicalModel:
    """The same model with its inertias, dampers, springs and Coulomb friction each × its
    group's 1 + F (`ModelError`; the back-EMF is the motors', `computed_torque`'s)."""
    inertia, damping = error.factor("inertia"), error.factor("damping")
    stiffness = error.factor("stiffness")

    def matrices(x: float | Vector) -> ModelMatrices:
        m = model.matrices(x)
        return ModelMatrices(
            mass=inertia * m.mass,
            mass_dx=inertia * m.mass_dx,
            damping=damping * m.damping,
            stiffness=stiffness * m.stiffness,
            stiffness_dx=stiffness * m.stiffness_dx,
        )

    return MechanicalModel(
        name=model.name,
        coordinates=model.coordinates,
        input_matrix=model.input_matrix,
        friction_directions=model.friction_directions,
        friction_levels=model.friction_levels * error.factor("friction"),
        friction_velocities=model.friction_velocities,
        matrices=matrices,
    )


@functools.lru_cache(maxsize=32)
def control_model(
    profile: Profile,
    load: float = 0.0,
    model_error: ModelError = EXACT,
    coulomb: bool = False,
) -> MechanicalModel:
    """The 3-DOF control model [φm, φ, x]: the extended model condensed onto its masters.

    It knows the viscous friction but not, by default, the Coulomb friction: that is what
    the real robot holds beyond its control model (DESIGN.md), and what F adapts to.
    Built once per set of arguments.
    """
    reduced = reduce_model(extended_model(profile, load), CONTROL_MASTERS, "control")
    if not coulomb:
        reduced = dataclasses.replace(reduced, friction_levels=0.0 * reduced.friction_levels)
    return reduced if model_error.exact else scaled_model(reduced, model_error)


@dataclass(frozen=True)
class Feedforward:
    """Desired states of the control DOFs and the stored motor voltages, sampled at t.

    q_d, dq_d, ddq_d: (N, 3) of [φm, φ, x]; torque, voltage: (N, 2) of [rotation, arm];
    parameters: (18,) initial control parameters θ0 in `PARAMETER_NAMES` order (V/unit).
    """

    t: NDArray[np.float64]
    q_d: NDArray[np.float64]
    dq_d: NDArray[np.float64]
    ddq_d: NDArray[np.float64]
    torque: NDArray[np.float64]
    voltage: NDArray[np.float64]
    parameters: NDArray[np.float64]


def _derivative(y: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(np.gradient(y, t, axis=0, edge_order=2), dtype=np.float64)


def motor_angle(
    model: MechanicalModel, table: MatrixTable, trajectory: Trajectory
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """φm_d, φ̇m_d, φ̈m_d (N,) that hold the flexible turntable on the desired path, with the
    model's matrices from `table` at all the path's positions at once."""
    im, it, ix = (model.index(c) for c in CONTROL_MASTERS)
    t = trajectory.t
    phi, dphi, ddphi = trajectory.q[:, 0], trajectory.dq[:, 0], trajectory.ddq[:, 0]
    dx = trajectory.dq[:, 1]
    m0 = table.at(float(trajectory.q[0, 1]))
    c = -m0.stiffness[it, it] / m0.stiffness[it, im]
    m = table.at(trajectory.q[:, 1])
    dq_rigid = np.zeros((t.shape[0], 3))
    dq_rigid[:, [im, it, ix]] = np.column_stack([c * dphi, dphi, dx])
    coulomb = (model.friction_levels * slip(model, dq_rigid)) @ model.friction_directions[:, it]
    rhs = (
        -(m.mass[:, it, im] * c + m.mass[:, it, it]) * ddphi
        - (m.damping[:, it, im] * c + m.damping[:, it, it] + dx * m.mass_dx[:, it, it]) * dphi
        - (m.stiffness[:, it, im] * c + m.stiffness[:, it, it]) * phi
        - coulomb
    )
    k_tm, d_tm, m_tm = m.stiffness[:, it, im], m.damping[:, it, im], m.mass[:, it, im]
    delta = rhs / k_tm
    for _ in range(WINDUP_ITERATIONS):
        d_delta = _derivative(delta, t)
        dd_delta = _derivative(d_delta, t)
        delta = (rhs - d_tm * d_delta - m_tm * dd_delta) / k_tm
    d_delta = _derivative(delta, t)
    dd_delta = _derivative(d_delta, t)
    return c * phi + delta, c * dphi + d_delta, c * ddphi + dd_delta


def model_parameters(
    model: MechanicalModel, motors: Motors, x: float, emf_factor: float, payload: float = 0.0
) -> NDArray[np.float64]:
    """θ (18,) of the control model in volts per unit at arm position x, with the payload
    (kg) it assumes; the feedback gains are left 0.

    u = (R/Kt) τ + Ke ω folds the motor equation into the mechanical parameters.
    """
    im, it, ix = (model.index(c) for c in CONTROL_MASTERS)
    m = model.matrices(x)
    g = float(model.input_matrix[ix, 1])  # i^T, rad/m
    k_r, k_t = motors.resistance / motors.torque_constant
    ke_r, ke_t = motors.emf_constant * emf_factor
    values = {
        "a_r": k_r * m.mass[im, im],
        "b1_r": k_r * m.damping[im, im] + ke_r,
        "b2_r": k_r * m.damping[im, it],
        "c1_r": k_r * m.stiffness[im, im],
        "c2_r": k_r * m.stiffness[im, it],
        "a_t": k_t * m.mass[ix, ix] / g,
        "b1_t": k_t * m.damping[ix, ix] / g + ke_t * g,
        "c_t": k_t * m.stiffness[ix, ix] / g,
        "payload": payload,
    }
    return np.array([values.get(name, 0.0) for name in PARAMETER_NAMES])


def computed_torque(
    profile: Profile,
    trajectory: Trajectory,
    model_load: float = 0.0,
    model_error: ModelError = EXACT,
) -> Feedforward:
    """The feedforward of a path on the profile's control model; refuses voltages beyond
    the amplifier limit (LimitViolation naming when, which motor and by how much)."""
    x_path = trajectory.q[:, 1]
    model = control_model(profile, model_load, model_error)
    table = tabulate(model, float(x_path.min()), float(x_path.max()))
    model = dataclasses.replace(model, matrices=table.at)
    motors = Motors.of(profile)
    im, it, ix = (model.index(c) for c in CONTROL_MASTERS)
    t = trajectory.t
    n_samples = t.shape[0]
    phi_m, dphi_m, ddphi_m = motor_angle(model, table, trajectory)
    q_d = np.zeros((n_samples, 3))
    dq_d = np.zeros((n_samples, 3))
    ddq_d = np.zeros((n_samples, 3))
    for col, (pos, vel, acc) in zip(
        (im, it, ix),
        (
            (phi_m, dphi_m, ddphi_m),
            (trajectory.q[:, 0], trajectory.dq[:, 0], trajectory.ddq[:, 0]),
            (trajectory.q[:, 1], trajectory.dq[:, 1], trajectory.ddq[:, 1]),
        ),
        strict=True,
    ):
        q_d[:, col], dq_d[:, col], ddq_d[:, col] = pos, vel, acc
    m = table.at(q_d[:, ix])
    # M q̈ = f(q, q̇) + G τ  ⇒  G τ = M q̈ − f(q, q̇) with τ = 0 in f; G (3, 2) is constant,
    # so the least-squares τ of every sample is one product with its pseudo-inverse.
    needed = np.einsum("kij,kj->ki", m.mass, ddq_d) - generalized_forces(
        model, m, q_d, dq_d, np.zeros((n_samples, 2))
    )
    G: Matrix = model.input_matrix
    torque = needed @ np.linalg.pinv(G).T
    emf_factor = model_error.factor("back_emf")
    current = torque / motors.torque_constant
    speeds = dq_d @ G
    voltage = (
        motors.resistance * current
        + motors.inductance * _derivative(current, t)
        + motors.emf_constant * emf_factor * speeds
    )
    voltage = zero_order_hold_average(voltage)
    check_voltage_limits(t, voltage, motors.voltage_limit)
    parameters = model_parameters(model, motors, float(q_d[0, ix]), emf_factor, model_load)
    return Feedforward(t, q_d, dq_d, ddq_d, torque, voltage, parameters)


MOTOR_NAMES: tuple[str, str] = ("rotation motor", "arm motor")


def check_voltage_limits(
    t: NDArray[np.float64], voltage: NDArray[np.float64], limit: NDArray[np.float64]
) -> None:
    """Raise LimitViolation for each motor whose voltage exceeds its amplifier limit."""
    problems = []
    for j, name in enumerate(MOTOR_NAMES):
        excess = np.abs(voltage[:, j]) - limit[j]
        k = int(np.argmax(excess))
        if excess[k] > 0.0:
            first = int(np.argmax(excess > 0.0))
            problems.append(
                f"the {name} needs {voltage[k, j]:+.1f} V at t = {t[k]:.3f} s, "
                f"{excess[k]:.1f} V beyond its ±{limit[j]:g} V amplifier limit "
                f"(first exceeded at t = {t[first]:.3f} s)"
            )
    if problems:
        raise LimitViolation(
            "; ".join(problems), hint="slow the path down (longer segments) or lower the load"
        )
