"""The simulated robot: a mechanical model driven by two DC motors through saturating amplifiers.

State z = [q (n), q̇ (n), i (2)] with armature currents i of [rotation motor, arm motor]:

    M(x) q̈ = f(q, q̇) + G Kt i                     (rtcli.core.mechanics.robot_model)
    L di/dt = u − R i − Ke Gᵀ q̇                      (DC motor; Gᵀ q̇ are the motor speeds)

The motor voltages u are held constant over each sample (zero-order hold).

Between samples the plant is integrated by second-order exponential time differencing
(ETD2RK, Cox & Matthews 2002) around its linear part at a tabulated arm position x_j:
ż = A_j z + b u + g(z), g the exact remainder (Coriolis, centrifugal, Coulomb friction
and the change of M, K between x_j and x). The linear part, which holds every stiff
mode, is propagated exactly by e^{A_j h}; only the small remainder is approximated
(linearly over the sample). The cost does not grow with the stiffness of the gears.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Array, Matrix, Vector
from rtcli.core.mechanics.robot_model import (
    ARM,
    ROTATION_MOTOR,
    TURNTABLE,
    MechanicalModel,
    ModelMatrices,
    generalized_forces,
)
from rtcli.core.profile import DCMotor, Profile

GRID_SPACING = 0.01
"""Spacing of the arm positions at which the plant's exponentials are tabulated, m: the
remainder is exact to first order in x − x_j; against the solve_ivp reference the replay's
tracking error moves by 0.4 % of itself at 1 cm, 0.3 % at 5 mm, 0.2 % at 0.5 mm (measured,
benchmarks/bench_replay.py), well inside the 1 % a replay is held to."""


@dataclass(frozen=True)
class Motors:
    """Electrical data of [rotation motor, arm motor], each (2,)."""

    resistance: Vector
    inductance: Vector
    torque_constant: Vector
    emf_constant: Vector
    voltage_limit: Vector

    @staticmethod
    def of(profile: Profile) -> Motors:
        """The two motors of a profile."""
        pair: tuple[DCMotor, DCMotor] = (profile.rotation.motor, profile.translation.motor)
        return Motors(
            resistance=np.array([m.resistance for m in pair]),
            inductance=np.array([m.inductance for m in pair]),
            torque_constant=np.array([m.torque_constant for m in pair]),
            emf_constant=np.array([m.emf_constant for m in pair]),
            voltage_limit=np.array([m.voltage_limit for m in pair]),
        )


@dataclass(frozen=True, eq=False)
class Plant:
    """A mechanical model with its motors; `measured` indexes q at [φm, φ, x]. Compared and
    hashed by identity (its step tables are cached per plant)."""

    model: MechanicalModel
    motors: Motors

    @property
    def n(self) -> int:
        """Mechanical DOF."""
        return self.model.dof

    @property
    def state_size(self) -> int:
        """2 n + 2."""
        return 2 * self.model.dof + 2

    @property
    def measured(self) -> tuple[int, int, int]:
        """Indices in q of the rotation motor, the turntable and the arm."""
        m = self.model
        return (m.index(ROTATION_MOTOR), m.index(TURNTABLE), m.index(ARM))


def state_derivative(plant: Plant, z: Vector, u: Vector, m: ModelMatrices | None = None) -> Vector:
    """ż for voltages u (2,), with the model's matrices at the current x (exact)."""
    n = plant.n
    q, dq, current = z[:n], z[n : 2 * n], z[2 * n :]
    if m is None:
        m = plant.model.matrices(float(q[plant.model.x_index]))
    tau = plant.motors.torque_constant * current
    ddq = np.linalg.solve(m.mass, generalized_forces(plant.model, m, q, dq, tau))
    speeds = plant.model.input_matrix.T @ dq
    di = (u - plant.motors.resistance * current - plant.motors.emf_constant * speeds) / (
        plant.motors.inductance
    )
    return np.concatenate([dq, ddq, di])


def linear_part(plant: Plant, m: ModelMatrices) -> tuple[Matrix, Matrix]:
    """(A, B) of ż = A z + B u for the model frozen at M, D, K (no Coriolis, no Coulomb)."""
    n = plant.n
    mot = plant.motors
    minv = np.linalg.inv(m.mass)
    A = np.zeros((2 * n + 2, 2 * n + 2))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -minv @ m.stiffness
    A[n : 2 * n, n : 2 * n] = -minv @ m.damping
    A[n : 2 * n, 2 * n :] = minv @ plant.model.input_matrix * mot.torque_constant
    A[2 * n :, n : 2 * n] = (
        -(mot.emf_constant / mot.inductance)[:, None] * plant.model.input_matrix.T
    )
    A[2 * n :, 2 * n :] = np.diag(-mot.resistance / mot.inductance)
    B = np.zeros((2 * n + 2, 2))
    B[2 * n :, :] = np.diag(1.0 / mot.inductance)
    return A, B


@dataclass(frozen=True)
class StepTables:
    """Exponential propagators of the plant's linear part at arm positions `x_grid` (G,).

    phi: (G, s, s) e^{A h}; phi1: (G, s, s) h φ1(A h); phi2: (G, s, s) h φ2(A h);
    inverse_mass: (G, n, n) M_j⁻¹; drift: (G, n, s) M_j⁻¹ M'_j M_j⁻¹ F_j, how the
    accelerations of the linear forces F_j z = G Kt i − D q̇ − K_j q change with x;
    matrices: the model's M, D, K at each grid point, and stiffness_dx, mass_dx (G, n, n)
    K' and M' stacked; h: the step, s.
    """

    x_grid: NDArray[np.float64]
    phi: NDArray[np.float64]
    phi1: NDArray[np.float64]
    phi2: NDArray[np.float64]
    inverse_mass: NDArray[np.float64]
    drift: NDArray[np.float64]
    matrices: tuple[ModelMatrices, ...]
    stiffness_dx: NDArray[np.float64]
    mass_dx: NDArray[np.float64]
    h: float

    @functools.cached_property
    def spring_and_inertia_dx(self) -> NDArray[np.float64]:
        """(G, 2, n, n): K' and M' stacked at each grid point (one product for both)."""
        return np.ascontiguousarray(np.stack([self.stiffness_dx, self.mass_dx], axis=1))

    def nearest(self, x: float) -> int:
        """Index of the grid point nearest to x (clamped to the grid)."""
        j = round((x - float(self.x_grid[0])) / GRID_SPACING)
        return min(max(j, 0), len(self.x_grid) - 1)


def exponential_functions(A: Matrix, h: float) -> tuple[Matrix, Matrix, Matrix]:
    """e^{Ah}, h φ1(Ah), h φ2(Ah) from one matrix exponential of a 3s × 3s block matrix;
    A (s, s) or a stack (G, s, s) (one batched exponential), the results alike.

    φ1(Z) = Z⁻¹(e^Z − I), φ2(Z) = Z⁻²(e^Z − I − Z); singular A (rigid-body modes) is fine.
    """
    s = A.shape[-1]
    W = np.zeros((*A.shape[:-2], 3 * s, 3 * s))
    W[..., :s, :s] = A * h
    W[..., :s, s : 2 * s] = np.eye(s)
    W[..., s : 2 * s, 2 * s :] = np.eye(s)
    E = expm(W)
    return E[..., :s, :s], h * E[..., :s, s : 2 * s], h * E[..., :s, 2 * s :]


_PADE_13 = (
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
    40840800.0, 960960.0, 16380.0, 182.0, 1.0,
)  # fmt: skip
_THETA_13 = 5.371920351148152
"""The 1-norm up to which the [13/13] Padé approximant is exact to double precision."""


def expm(W: Matrix) -> Matrix:
    """e^W of a matrix (m, m) or a stack (..., m, m), each scaled by its own 2^-k: the
    [13/13] Padé approximant with scaling and squaring (Higham 2005, Algorithm 2.3), k
    chosen from η = min(max(d6, d8), max(d8, d10)), d_j = ‖W^j‖₁^(1/j) (Al-Mohy & Higham
    2009, §5) rather than from ‖W‖₁, which overscales these stiff, non-normal plant
    matrices: measured on the 5-DOF plant's W against an 80-bit Taylor series, 4 squarings
    and 4e-14 relative error instead of 16 and 8e-8 (scipy.linalg.expm: 1e-12; the 11-DOF
    plant's: 3e-12, scipy 6e-11). In numpy, so that a replay does not import scipy (0.15 s
    of its start)."""
    b = _PADE_13
    A2 = W @ W
    A4 = A2 @ A2
    A6 = A4 @ A2
    d6, d8, d10 = (_norm(P) ** (1.0 / j) for P, j in ((A6, 6), (A4 @ A4, 8), (A4 @ A6, 10)))
    eta = np.minimum(np.minimum(np.maximum(d6, d8), np.maximum(d8, d10)), _norm(W))
    with np.errstate(divide="ignore"):
        k = np.maximum(0, np.ceil(np.log2(eta / _THETA_13))).astype(np.int64)
    scale = np.exp2(k)[..., None, None]
    A, A2, A4, A6 = W / scale, A2 / scale**2, A4 / scale**4, A6 / scale**6
    eye = np.broadcast_to(np.eye(W.shape[-1]), W.shape)
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2
             + b[1] * eye)  # fmt: skip
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * eye
    R = np.linalg.solve(V - U, V + U)
    for step in range(int(k.max(initial=0))):
        R = np.where((k > step)[..., None, None], R @ R, R)
    return np.asarray(R, dtype=np.float64)


def _norm(W: Matrix) -> Matrix:
    """‖W‖₁ (the largest column sum) of a matrix or of each of a stack."""
    return np.asarray(np.abs(W).sum(axis=-2).max(axis=-1), dtype=np.float64)


def step_tables(plant: Plant, x_min: float, x_max: float, h: float) -> StepTables:
    """Tabulate the propagators over [x_min, x_max] (widened to whole grid steps); cached
    per plant, grid and step, so that replays of one plant share them."""
    lo = math.floor(x_min / GRID_SPACING)
    count = math.ceil((x_max - lo * GRID_SPACING) / GRID_SPACING) + 1
    return _step_tables(plant, lo, count, h)


@functools.lru_cache(maxsize=64)
def _step_tables(plant: Plant, lo: int, count: int, h: float) -> StepTables:
    """The tables of `plant` at x = (lo + j) · GRID_SPACING, j < count."""
    from threadpoolctl import threadpool_limits

    x_grid = np.asarray(GRID_SPACING * (lo + np.arange(count)), dtype=np.float64)
    stacked = plant.model.matrices(x_grid)  # (count, n, n) each
    mass, mass_dx = stacked.mass, stacked.mass_dx
    stiffness, damping, stiffness_dx = stacked.stiffness, stacked.damping, stacked.stiffness_dx
    mats = tuple(
        ModelMatrices(mass[j], mass_dx[j], damping[j], stiffness[j], stiffness_dx[j])
        for j in range(count)
    )
    # Small dense matrices: BLAS threads only add overhead (and, measured, sometimes 100×).
    with threadpool_limits(limits=1, user_api="blas"):
        A = np.array([linear_part(plant, m)[0] for m in mats])
        phi, phi1, phi2 = exponential_functions(A, h)
        inverse_mass = np.asarray(np.linalg.inv(mass), dtype=np.float64)
        g = np.broadcast_to(plant.model.input_matrix * plant.motors.torque_constant,
                            (count, plant.n, 2))  # fmt: skip
        forces = np.concatenate([-stiffness, -damping, g], axis=2)
        drift = inverse_mass @ mass_dx @ inverse_mass @ forces
    return StepTables(x_grid, phi, phi1, phi2, inverse_mass, drift, mats, stiffness_dx, mass_dx, h)


def ordered_dot(a: Array, b: Vector | None) -> Array:
    """Σ_c a[..., c] b[c] (a (..., m), b (m,); b None: the sums of a's terms themselves),
    each sum from its first term to its last, one addition at a time: the order of
    `_loop.c`'s `dot`, so that the Python loop gives the compiled one's numbers to the bit
    (a BLAS product sums in blocks, and may fuse a multiply with an add)."""
    terms = a if b is None else a * b
    return np.asarray(np.add.accumulate(terms, axis=-1)[..., -1], dtype=np.float64)


def _dot(a: list[float], b: list[float]) -> float:
    """`_loop.c`'s dot of two lists of floats."""
    acc = a[0] * b[0]
    for c in range(1, len(a)):
        acc += a[c] * b[c]
    return acc


def remainder(
    plant: Plant, tables: StepTables, j: int, z: Vector, external: Vector | None = None
) -> Vector:
    """g(z) = ż − A_j z − B u: what the linear part at x_j leaves out, to first order in
    x − x_j. The motor equations are linear and do not depend on x, so only the
    accelerations have a remainder:

        M(x)⁻¹ f(z) − M_j⁻¹ f_j(z) ≈ −Δx M_j⁻¹ M'_j M_j⁻¹ f_j(z) + M_j⁻¹ (f(z) − f_j(z)),

    f_j the forces of the linear part (springs K_j, dampers, motors), f − f_j the stiffness
    change Δx K'_j q, Coriolis, centrifugal and Coulomb terms, and `external` (n,)
    generalised forces held across the sample (the hand of `rtcli teach`).
    """
    g = np.zeros_like(z)
    g[plant.n : 2 * plant.n] = acceleration_remainder(plant, tables, j, z, external)
    return g


def acceleration_remainder(
    plant: Plant, tables: StepTables, j: int, z: Vector, external: Vector | None = None
) -> Vector:
    """The accelerations' part (n,) of `remainder`: the operations of `_loop.c`'s
    `plant_remainder`, in its order, the matrix products as numpy's ordered sums, the
    n-vectors as Python floats (IEEE doubles, as C's, and faster than numpy on a few)."""
    model = plant.model
    n, xi = plant.n, model.x_index
    dx = float(z[xi]) - float(tables.x_grid[j])
    q_dq = z[: 2 * n]
    products = tables.spring_and_inertia_dx[j] * q_dq.reshape(2, 1, n)
    spring, inertia = np.add.accumulate(products, axis=-1)[..., -1].tolist()
    q, dq = q_dq[:n].tolist(), q_dq[n:].tolist()
    qkq, vmv = _dot(q, spring), _dot(dq, inertia)
    dxdot = dq[xi]
    nonlinear = [-dx * a - dxdot * b for a, b in zip(spring, inertia, strict=True)]
    nonlinear[xi] += 0.5 * (vmv - qkq)
    for direction, level, speed in model.frictions:
        v = _dot(direction, dq)
        force = level * (math.tanh(v / speed) if speed > 0.0 else _sign(v))
        nonlinear = [a - d * force for a, d in zip(nonlinear, direction, strict=True)]
    forces = np.array(nonlinear)
    if external is not None:
        forces += external
    inertial = np.add.accumulate(tables.inverse_mass[j] * forces, axis=-1)[:, -1]
    drift = np.add.accumulate(tables.drift[j] * z, axis=-1)[:, -1]
    return np.asarray(inertial - dx * drift, dtype=np.float64)


def _sign(v: float) -> float:
    """`_loop.c`'s sign: ±1, or v itself (±0, NaN)."""
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else v)


def etd2_step(
    plant: Plant, tables: StepTables, z: Vector, u: Vector, external: Vector | None = None
) -> Vector:
    """Advance the state one step h with the voltages u (and the generalised forces
    `external`, (n,)) held (ETD2RK, Cox & Matthews 2002); the operations of `_loop.c`'s
    `etd2`, in its order."""
    n, s = plant.n, plant.state_size
    j = tables.nearest(float(z[plant.model.x_index]))
    g0 = acceleration_remainder(plant, tables, j, z, external)
    forced = np.concatenate([g0, u / plant.motors.inductance])  # g0: the accelerations'
    terms = np.empty((s, 2 * s - n))
    np.multiply(tables.phi[j], z, out=terms[:, :s])
    np.multiply(tables.phi1[j][:, n:], forced, out=terms[:, s:])
    predicted = np.add.accumulate(terms, axis=1)[:, -1].copy()
    g1 = acceleration_remainder(plant, tables, j, predicted, external)
    terms = terms[:, : n + 1]
    terms[:, 0] = predicted
    np.multiply(tables.phi2[j][:, n : 2 * n], g1 - g0, out=terms[:, 1:])
    return np.asarray(np.add.accumulate(terms, axis=1)[:, -1], dtype=np.float64)


@dataclass(frozen=True)
class SolveIvp:
    """A solve_ivp setting for the reference integrator: method and rtol (= atol)."""

    method: Literal["RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA"] = "DOP853"
    rtol: float = 1e-10


TIGHT = SolveIvp()
"""DOP853 at rtol = atol = 1e-10: the accuracy reference."""


def reference_step(
    plant: Plant, h: float, setting: SolveIvp = TIGHT
) -> Callable[[Vector, Vector], Vector]:
    """A step that integrates the exact continuous plant across [0, h] with solve_ivp,
    restarted at every sample: the accuracy reference for `etd2_step` (`TIGHT`), or a
    cheaper setting to compare costs with. Slow."""
    from scipy.integrate import solve_ivp

    def step(z: Vector, u: Vector) -> Vector:
        sol = solve_ivp(
            lambda _t, y: state_derivative(plant, y, u),
            (0.0, h),
            z,
            method=setting.method,
            rtol=setting.rtol,
            atol=setting.rtol,
        )
        return np.asarray(sol.y[:, -1], dtype=np.float64)

    return step
