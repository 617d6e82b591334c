"""The robot's lumped-parameter models, all built from one `Profile`.

The extended model (11 DOF, paper §2.4) is assembled from two drive chains,
q = [φ0 φ1 φ3 φ5 φ7 γ | ψ0 ψ1 ψ2 s1 x]. Two things depend on the arm position x:

* the turntable inertia J2(x) = J_table + J_arm + m_arm (x + c)² + m_load (x + l)²,
* the ball-screw stiffness k_s(x): the spindle between its locating bearing (at the
  outer end, `locating_bearing_x`) and the nut shortens as x grows, so the arm's
  lowest mode rises from ≈110 Hz at x = −0.270 m to ≈134 Hz at x = +0.365 m.

With T = ½ q̇ᵀ M(x) q̇ and V = ½ qᵀ K(x) q, Lagrange's equations give

    M q̈ = G τ − D q̇ − K q − ẋ M'(x) q̇ + ½ (q̇ᵀ M' q̇ − qᵀ K' q) e_x − f_c(q̇),

whose ẋ M' q̇ term is the Coriolis torque ∂J2/∂t φ̇ on the turntable (paper eq. 3) and
whose ½ q̇ᵀ M' q̇ term is the centrifugal force ½ ∂J2/∂x φ̇² on the arm (eq. 4).
The same form holds for the Guyan-reduced models (`rtcli.core.mechanics.guyan`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Matrix, Vector
from rtcli.core.mechanics.chain import (
    Body,
    Chain,
    Link,
    block_diagonal,
    damping_matrix,
    link_direction,
    mass_matrix,
    rigid_motion,
    stiffness_matrix,
)
from rtcli.core.profile import Profile

EXTENDED_COORDINATES: tuple[str, ...] = (
    "phi0", "phi1", "phi3", "phi5", "phi7", "gamma",
    "psi0", "psi1", "psi2", "s1", "x",
)  # fmt: skip
ROTATION_COORDINATES = frozenset({"phi0", "phi1", "phi3", "phi5", "phi7", "gamma"})
ROTATION_MOTOR = "phi0"
TURNTABLE = "gamma"
ARM_MOTOR = "psi0"
ARM = "x"
STRIBECK_FRACTION = 0.01
"""Coulomb friction is smoothed over 1 % of each body's top speed (tanh(v / v_s)): a
physical, rate-dependent friction near standstill, and small enough against the path's
speeds; it also keeps the explicit part of the ETD2 step stable (F_c/v_s · h / J ≪ 1)."""


@dataclass(frozen=True)
class ModelMatrices:
    """M, D, K of a model at one arm position, with the x-derivatives M' and K' (n, n);
    at positions (G,), stacks (G, n, n)."""

    mass: Matrix
    mass_dx: Matrix
    damping: Matrix
    stiffness: Matrix
    stiffness_dx: Matrix


@dataclass(frozen=True)
class MechanicalModel:
    """A lumped-parameter model in the Lagrangian form of this module's docstring.

    input_matrix G (n, 2): generalised force per unit torque of [rotation motor, arm motor];
    its transpose maps q̇ to the two motor speeds.
    friction_directions (f, n), friction_levels (f,) and friction_velocities (f,): Coulomb
    friction f_c = Σ_j level_j tanh(d_j · q̇ / v_j) d_j, one row per body that rubs on the
    frame (v_j = 0: an exact sign).
    """

    name: str
    coordinates: tuple[str, ...]
    input_matrix: Matrix
    friction_directions: Matrix
    friction_levels: Vector
    friction_velocities: Vector
    matrices: Callable[[Any], ModelMatrices]
    """M, D, K and their x-derivatives at the arm position x (m): (n, n) arrays; at
    positions (G,), stacks (G, n, n) of the same numbers."""

    def __post_init__(self) -> None:
        for array in (self.input_matrix, self.friction_directions, self.friction_levels,
                      self.friction_velocities):  # fmt: skip
            array.flags.writeable = False  # models are shared (cached): never changed

    @property
    def dof(self) -> int:
        """Number of coordinates n."""
        return len(self.coordinates)

    @property
    def x_index(self) -> int:
        """Index of the arm position x in q."""
        return self.coordinates.index(ARM)

    @functools.cached_property
    def frictions(self) -> tuple[tuple[list[float], float, float], ...]:
        """Each Coulomb friction as (direction (n,), level, smoothing speed), Python floats
        (what the Python loop's remainder reads every step)."""
        return tuple(
            (d.tolist(), float(level), float(speed))
            for d, level, speed in zip(
                self.friction_directions,
                self.friction_levels,
                self.friction_velocities,
                strict=True,
            )
        )

    def index(self, name: str) -> int:
        """Index of a named coordinate."""
        return self.coordinates.index(name)

    def is_rotational(self) -> NDArray[np.bool_]:
        """(n,) True for coordinates of the rotation axis."""
        return np.array([c in ROTATION_COORDINATES for c in self.coordinates], dtype=bool)


X = TypeVar("X", float, NDArray[np.float64])
"""A position x (m), or positions (G,): the functions of x below work on either."""


def turntable_inertia(profile: Profile, x: X, load: float) -> X:
    """J2(x): inertia about the turntable axis of the table, the arm and the payload, kg m²."""
    arm = profile.arm
    fixed = profile.rotation.stages[-1].output_inertia + arm.moving_inertia
    return (
        fixed
        + arm.moving_mass * (x + arm.moving_com_offset) ** 2
        + load * (x + arm.tip_offset) ** 2
    )


def turntable_inertia_dx(profile: Profile, x: X, load: float) -> X:
    """∂J2/∂x, kg m."""
    arm = profile.arm
    return 2.0 * arm.moving_mass * (x + arm.moving_com_offset) + 2.0 * load * (x + arm.tip_offset)


def spindle_compliance_per_length(profile: Profile) -> float:
    """Axial plus torsional compliance of one metre of spindle, referred to the nut, m/N per m."""
    s = profile.translation.spindle
    area = math.pi * s.root_diameter**2 / 4.0
    polar = math.pi * s.root_diameter**4 / 32.0
    return 1.0 / (s.young_modulus * area) + 1.0 / (s.shear_modulus * polar * s.ratio**2)


def spindle_stiffness(profile: Profile, x: X) -> X:
    """k_s(x): bearing, loaded spindle length and nut in series, N/m."""
    s = profile.translation.spindle
    length = s.locating_bearing_x - x
    compliance = (
        1.0 / s.bearing_stiffness
        + 1.0 / s.nut_stiffness
        + length * spindle_compliance_per_length(profile)
    )
    return 1.0 / compliance


def spindle_stiffness_dx(profile: Profile, x: X) -> X:
    """∂k_s/∂x = k_s² · compliance per length, N/m²."""
    return spindle_stiffness(profile, x) ** 2 * spindle_compliance_per_length(profile)


def rotation_chain(profile: Profile, x: float, load: float) -> Chain:
    """Motor φ0, pinion φ1, shafts φ3 φ5 φ7, turntable γ with inertia J2(x)."""
    rot = profile.rotation
    motor = rot.motor
    stages = rot.stages
    names = ("phi1", "phi3", "phi5", "phi7")
    motor_speed = rot.velocity_limit * rot.gear_ratio
    bodies = [
        Body(
            "phi0",
            motor.rotor_inertia,
            motor.viscous_friction,
            motor.coulomb_friction,
            STRIBECK_FRACTION * motor_speed,
        ),
        Body(names[0], rot.pinion_inertia),
    ]
    bodies += [Body(names[k + 1], stages[k].output_inertia) for k in range(len(stages) - 1)]
    bodies.append(
        Body(
            "gamma",
            turntable_inertia(profile, x, load),
            rot.table_viscous_friction,
            rot.table_coulomb_friction,
            STRIBECK_FRACTION * rot.velocity_limit,
        )
    )
    links = [Link(rot.coupling_stiffness, rot.coupling_damping, 1.0)]
    links += [Link(s.stiffness, s.damping, s.ratio) for s in stages]
    return Chain(tuple(bodies), tuple(links))


def translation_chain(profile: Profile, x: float, load: float) -> Chain:
    """Motor ψ0, tacho/coupling hub ψ1, spindle ψ2, nut s1, carriage x with arm and payload."""
    tr = profile.translation
    motor = tr.motor
    spindle = tr.spindle
    carriage_mass = profile.arm.moving_mass + load
    k_s = spindle_stiffness(profile, x)
    # Damping of the screw: a fixed fraction of critical for the bare carriage at mid-stroke.
    c_s = (
        2.0
        * spindle.damping_ratio
        * math.sqrt(spindle_stiffness(profile, 0.0) * profile.arm.moving_mass)
    )
    speed = profile.arm.velocity_limit
    bodies = (
        Body(
            "psi0",
            motor.rotor_inertia,
            motor.viscous_friction,
            motor.coulomb_friction,
            STRIBECK_FRACTION * speed * spindle.ratio,
        ),
        Body("psi1", tr.tacho_inertia),
        Body("psi2", spindle.inertia),
        Body("s1", tr.nut_mass),
        Body(
            "x",
            carriage_mass,
            tr.guide_viscous_friction,
            tr.guide_coulomb_friction,
            STRIBECK_FRACTION * speed,
        ),
    )
    links = (
        Link(tr.shaft_stiffness, tr.shaft_damping, 1.0),
        Link(tr.coupling_stiffness, tr.coupling_damping, 1.0),
        Link(k_s, c_s, spindle.ratio),
        Link(tr.mounting_stiffness, tr.mounting_damping, 1.0),
    )
    return Chain(bodies, links)


@functools.lru_cache(maxsize=32)
def extended_model(profile: Profile, load: float = 0.0) -> MechanicalModel:
    """The 11-DOF model with the payload `load` (kg) at the arm's tip (built once per
    profile and load: a model is immutable, its arrays read-only)."""
    rot0 = rotation_chain(profile, 0.0, load)
    tr0 = translation_chain(profile, 0.0, load)
    n_rot = len(rot0.bodies)
    n = n_rot + len(tr0.bodies)
    gamma = EXTENDED_COORDINATES.index(TURNTABLE)
    spindle_link = np.zeros(n)
    spindle_link[n_rot:] = link_direction(tr0, 2)
    spindle_pattern = np.outer(spindle_link, spindle_link)
    damping = block_diagonal(damping_matrix(rot0), damping_matrix(tr0))
    # Only J2(x) and k_s(x) vary with x: M and K at x are those at 0 plus two rank-one terms.
    mass0 = block_diagonal(mass_matrix(rot0), mass_matrix(tr0))
    stiffness0 = block_diagonal(stiffness_matrix(rot0), stiffness_matrix(tr0))
    j2_0 = turntable_inertia(profile, 0.0, load)
    k_s0 = spindle_stiffness(profile, 0.0)

    def matrices(x: float | Vector) -> ModelMatrices:
        xs = np.asarray(x, dtype=np.float64)
        shape = (*xs.shape, n, n)
        mass = np.array(np.broadcast_to(mass0, shape))
        mass[..., gamma, gamma] += turntable_inertia(profile, xs, load) - j2_0
        mass_dx = np.zeros(shape)
        mass_dx[..., gamma, gamma] = turntable_inertia_dx(profile, xs, load)
        spring = (spindle_stiffness(profile, xs) - k_s0)[..., None, None]
        return ModelMatrices(
            mass=mass,
            mass_dx=mass_dx,
            damping=np.array(np.broadcast_to(damping, shape)),
            stiffness=stiffness0 + spring * spindle_pattern,
            stiffness_dx=spindle_stiffness_dx(profile, xs)[..., None, None] * spindle_pattern,
        )

    bodies = rot0.bodies + tr0.bodies
    rubbing = [i for i, b in enumerate(bodies) if b.coulomb_friction > 0.0]
    input_matrix = np.zeros((n, 2))
    input_matrix[EXTENDED_COORDINATES.index(ROTATION_MOTOR), 0] = 1.0
    input_matrix[EXTENDED_COORDINATES.index(ARM_MOTOR), 1] = 1.0
    return MechanicalModel(
        name="extended",
        coordinates=EXTENDED_COORDINATES,
        input_matrix=input_matrix,
        friction_directions=np.eye(n)[rubbing],
        friction_levels=np.array([bodies[i].coulomb_friction for i in rubbing]),
        friction_velocities=np.array([bodies[i].coulomb_velocity for i in rubbing]),
        matrices=matrices,
    )


@dataclass(frozen=True)
class MatrixTable:
    """M, D, K and their x-derivatives of a model tabulated at arm positions `x_grid` (G,),
    each (G, n, n), interpolated linearly in between (clamped at the ends)."""

    x_grid: NDArray[np.float64]
    mass: NDArray[np.float64]
    mass_dx: NDArray[np.float64]
    damping: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    stiffness_dx: NDArray[np.float64]

    def at(self, x: float | NDArray[np.float64]) -> ModelMatrices:
        """The matrices at x: a scalar gives (n, n) arrays, positions (N,) give (N, n, n)."""
        grid = self.x_grid
        step = float(grid[1] - grid[0])
        position = np.clip((np.asarray(x, dtype=np.float64) - grid[0]) / step, 0.0, grid.size - 1.0)
        j = np.minimum(position.astype(np.int64), grid.size - 2)
        w = (position - j)[..., None, None]
        return ModelMatrices(
            *(
                (1.0 - w) * values[j] + w * values[j + 1]
                for values in (
                    self.mass,
                    self.mass_dx,
                    self.damping,
                    self.stiffness,
                    self.stiffness_dx,
                )
            )
        )


def tabulate(
    model: MechanicalModel, x_min: float, x_max: float, spacing: float = 1e-3
) -> MatrixTable:
    """The model's matrices every `spacing` m over [x_min, x_max] (at least two points)."""
    x_max = max(x_max, x_min + spacing)  # an arm at rest still needs a table of two points
    count = math.ceil((x_max - x_min) / spacing) + 1
    grid = np.linspace(x_min, x_max, count)
    m = model.matrices(grid)
    return MatrixTable(grid, *(np.asarray(getattr(m, f.name)) for f in fields(ModelMatrices)))


def interpolated(
    model: MechanicalModel, x_min: float, x_max: float, spacing: float = 1e-3
) -> MechanicalModel:
    """The model with M, D, K and their x-derivatives tabulated every `spacing` m over
    [x_min, x_max] and interpolated linearly: for paths, where the same smooth matrices
    are asked for at thousands of positions (error O(spacing²), clamped at the ends);
    its `matrices` also takes positions (N,) and then gives (N, n, n) arrays."""
    return dataclasses.replace(model, matrices=tabulate(model, x_min, x_max, spacing).at)


def _mv(a: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """a v for one (n, n) matrix and (n,) vector, or stacks (..., n, n) and (..., n)."""
    return np.asarray(np.einsum("...ij,...j->...i", a, v), dtype=np.float64)


def generalized_forces(
    model: MechanicalModel,
    m: ModelMatrices,
    q: Vector,
    dq: Vector,
    tau: Vector,
) -> Vector:
    """Right-hand side of M q̈ = f: motor torques τ (2,), springs, dampers, Coriolis,
    centrifugal, the stiffness gradient and Coulomb friction; q, dq (n,) with m's (n, n)
    matrices, or stacks q, dq (N, n), τ (N, 2) with (N, n, n) matrices.
    """
    xi = model.x_index
    dx = dq[..., xi, None]
    f = tau @ model.input_matrix.T - _mv(m.damping, dq) - _mv(m.stiffness, q)
    f = f - dx * _mv(m.mass_dx, dq)
    f[..., xi] += 0.5 * (
        np.einsum("...i,...i->...", dq, _mv(m.mass_dx, dq))
        - np.einsum("...i,...i->...", q, _mv(m.stiffness_dx, q))
    )
    if model.friction_levels.size:
        f -= (model.friction_levels * slip(model, dq)) @ model.friction_directions
    return np.asarray(f, dtype=np.float64)


def slip(model: MechanicalModel, dq: Vector) -> Vector:
    """tanh(d_j · q̇ / v_j) (f,) of each rubbing body, (N, f) for velocities (N, n);
    sign(d_j · q̇) where v_j = 0."""
    v = dq @ model.friction_directions.T
    speeds = model.friction_velocities
    if np.all(speeds > 0.0):
        return np.asarray(np.tanh(v / speeds), dtype=np.float64)
    smooth = speeds > 0.0
    out = np.sign(v)
    out[..., smooth] = np.tanh(v[..., smooth] / speeds[smooth])
    return np.asarray(out, dtype=np.float64)


def mechanical_energy(m: ModelMatrices, q: Vector, dq: Vector) -> float:
    """E = ½ q̇ᵀ M q̇ + ½ qᵀ K q, J."""
    return float(0.5 * dq @ m.mass @ dq + 0.5 * q @ m.stiffness @ q)


def rigid_positions(
    profile: Profile, coordinates: tuple[str, ...], turntable: float, arm: float
) -> Vector:
    """q (n,) with every spring relaxed: turntable at `turntable` rad, carriage at `arm` m."""
    rot = rigid_motion(rotation_chain(profile, 0.0, 0.0))
    tr = rigid_motion(translation_chain(profile, 0.0, 0.0))
    factor = dict(
        zip(EXTENDED_COORDINATES, np.concatenate([rot * turntable, tr * arm]), strict=True)
    )
    return np.array([factor[c] for c in coordinates])
