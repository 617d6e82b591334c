"""The plant's right-hand side tabulated over the arm position, for scipy's integrators.

`tabulate` evaluates the (Guyan-reduced) model's matrices once over a grid of x, as
`rtcli.core.mechanics.plant.step_tables` does for the engine, so that an evaluation of ż
redoes no reduction; `TabulatedRhs` gives ż and its Jacobian, `rhs_difference` and
`jacobian_difference` check them against the exact ż and central differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rtcli.core.mechanics.plant import Plant, linear_part, state_derivative

Array = np.ndarray
TABLE_SPACING = 1e-3
"""Spacing of the tabulated right-hand side over x, m."""


class Stalled(Exception):
    """An integrator asked for more evaluations of ż than `TabulatedRhs.budget` allows."""


@dataclass(frozen=True)
class TabulatedRhs:
    """ż = f(z, u) of a plant, its x-dependent matrices tabulated every `spacing` m from
    `x0` and interpolated by the parabola through the nearest three grid points (the error
    is third order in the spacing); z = [q, q̇, i] (s = 2n + 2).

    A table (2n + s, C) has two stages. Rows 0 … 2n (first s columns): y = [M' q̇, K' q]
    from z. Rows 2n … 2n + s: ż = T w for w = [z (s), u (2), ẋ M' q̇ (n),
    ½ (q̇ᵀ M' q̇ − qᵀ K' q) (1), tanh(d_j · q̇ / v_j) (f)], C = s + 3 + n + f: the linear
    part M⁻¹[−K, −D, G Kt] and the motors' rows, −M⁻¹ on the Coriolis term, M⁻¹ e_x on the
    centrifugal and stiffness-gradient term, −M⁻¹ dᵀ F_c on the Coulomb friction.
    `tables` (G, 3, 2n + s, C) holds at each grid point the table, its derivative in x
    (per m) and half its second derivative (per m²); `scaled_directions` (f, n) is
    d_j / v_j (1/(m/s) or 1/(rad/s))."""

    n: int
    xi: int
    x0: float
    spacing: float
    tables: Array
    scaled_directions: Array
    evaluations: list[int] = field(default_factory=lambda: [0, 0])
    budget: list[float] = field(default_factory=lambda: [math.inf])
    """Evaluations of ż after which `Stalled` is raised (set per sample by the step)."""
    w: Array = field(default_factory=lambda: np.zeros(0))
    """The second stage's input, filled at each evaluation (C,)."""

    @property
    def s(self) -> int:
        """State size 2n + 2."""
        return 2 * self.n + 2

    def _at(self, x: float) -> tuple[Array, Array, float]:
        """The table's (value, derivative, half second derivative) at the grid point
        nearest to x (clamped to the grid's inner points) and x's distance from it, m."""
        j = min(max(round((x - self.x0) / self.spacing), 1), self.tables.shape[0] - 2)
        node = self.tables[j]
        return node, node[1], x - (self.x0 + j * self.spacing)

    def _table(self, x: float) -> Array:
        """The table at x (2n + s, C)."""
        node, d1, dx = self._at(x)
        return np.asarray(node[0] + dx * (d1 + dx * node[2]))

    def _inputs(self, T: Array, z: Array, u: Array) -> tuple[Array, Array]:
        """w (C,) of the second stage (in `self.w`), and y = [M' q̇, K' q] (2n,)."""
        n, s, w = self.n, self.s, self.w
        y = T[: 2 * n, :s] @ z
        q, dq = z[:n], z[n : 2 * n]
        w[:s] = z
        w[s : s + 2] = u
        np.multiply(dq[self.xi], y[:n], out=w[s + 2 : s + 2 + n])
        w[s + 2 + n] = 0.5 * (dq @ y[:n] - q @ y[n:])
        np.tanh(self.scaled_directions @ dq, out=w[s + 3 + n :])
        return w, y

    def __call__(self, z: Array, u: Array) -> Array:
        """ż (s,) at state z (s,) with voltages u (2,) V."""
        self.evaluations[0] += 1
        if self.evaluations[0] > self.budget[0]:
            raise Stalled
        T = self._table(float(z[self.xi]))
        w, _ = self._inputs(T, z, u)
        return np.asarray(T[2 * self.n :] @ w)

    def jacobian(self, z: Array) -> Array:
        """∂ż/∂z (s, s) of the interpolated right-hand side."""
        self.evaluations[1] += 1
        n, s, xi = self.n, self.s, self.xi
        node, d1, dx = self._at(float(z[xi]))
        T, S = node[0] + dx * (d1 + dx * node[2]), d1 + 2.0 * dx * node[2]
        w, y = self._inputs(T, z, np.zeros(2))
        q, dq = z[:n], z[n : 2 * n]
        stage = T[2 * n :]
        acc = stage[n : 2 * n]  # the accelerations' rows
        minv, m_x, friction = -acc[:, s + 2 : s + 2 + n], acc[:, s + 2 + n], -acc[:, s + 3 + n :]
        J = stage[:, :s].copy()
        J[n : 2 * n, :n] -= np.outer(m_x, y[n:])
        sech2 = 1.0 - w[s + 3 + n :] ** 2
        J[n : 2 * n, n : 2 * n] += (
            -dq[xi] * (minv @ T[:n, n : 2 * n])
            + np.outer(m_x, y[:n])
            - friction @ (sech2[:, None] * self.scaled_directions)
        )
        J[n : 2 * n, n + xi] -= minv @ y[:n]
        # the column of x also holds how the table itself changes with x
        ys = S[: 2 * n, :s] @ z
        moved = np.concatenate((dq[xi] * ys[:n], (0.5 * (dq @ ys[:n] - q @ ys[n:]),)))
        J[:, xi] += S[2 * n :] @ w + stage[:, s + 2 : s + 3 + n] @ moved
        return J


def tabulate(
    plant: Plant, x_lo: float, x_hi: float, spacing: float = TABLE_SPACING
) -> TabulatedRhs:
    """The plant's right-hand side tabulated over [x_lo, x_hi] (m), every `spacing` m:
    one stacked evaluation of the (Guyan-reduced) model's matrices, then no reduction."""
    model, motors = plant.model, plant.motors
    n, s = plant.n, plant.state_size
    if not np.all(model.friction_velocities > 0.0):
        raise ValueError("the tabulated right-hand side needs smoothed Coulomb friction")
    directions, levels = np.asarray(model.friction_directions), np.asarray(model.friction_levels)
    grid = x_lo - spacing + spacing * np.arange(math.ceil((x_hi - x_lo) / spacing) + 3)
    m = model.matrices(grid)
    minv = np.linalg.inv(m.mass)
    torque = np.broadcast_to(model.input_matrix * motors.torque_constant, (grid.size, n, 2))
    values = np.zeros((grid.size, 2 * n + s, s + 3 + n + directions.shape[0]))
    values[:, :n, n : 2 * n] = m.mass_dx
    values[:, n : 2 * n, :n] = m.stiffness_dx
    stage = values[:, 2 * n :]
    stage[:, :n, n : 2 * n] = np.eye(n)
    acc = stage[:, n : 2 * n]
    acc[:, :, :s] = minv @ np.concatenate([-m.stiffness, -m.damping, torque], axis=2)
    acc[:, :, s + 2 : s + 2 + n] = -minv
    acc[:, :, s + 2 + n] = minv[:, :, model.x_index]
    acc[:, :, s + 3 + n :] = -minv @ (directions.T * levels)
    A, _ = linear_part(plant, model.matrices(0.0))  # the motor rows do not depend on x
    stage[:, 2 * n :, :s] = A[2 * n :]
    stage[:, 2 * n :, s : s + 2] = np.diag(1.0 / motors.inductance)
    tables = np.zeros((grid.size, 3, *values.shape[1:]))
    tables[:, 0] = values
    tables[1:-1, 1] = (values[2:] - values[:-2]) / (2.0 * spacing)
    tables[1:-1, 2] = (values[2:] - 2.0 * values[1:-1] + values[:-2]) / (2.0 * spacing**2)
    return TabulatedRhs(
        n=n,
        xi=model.x_index,
        x0=float(grid[0]),
        spacing=spacing,
        tables=tables,
        scaled_directions=directions / np.asarray(model.friction_velocities)[:, None],
        w=np.zeros(values.shape[2]),
    )


def rhs_difference(plant: Plant, rhs: TabulatedRhs, states: Array, inputs: Array) -> float:
    """Largest difference of the tabulated ż from the exact one over the states (K, s)
    and voltages (K, 2), per component relative to that component's largest |ż|."""
    exact = np.array([state_derivative(plant, z, u) for z, u in zip(states, inputs, strict=True)])
    tabulated = np.array([rhs(z, u) for z, u in zip(states, inputs, strict=True)])
    scale = np.abs(exact).max(axis=0)
    scale[scale == 0.0] = 1.0
    return float((np.abs(tabulated - exact) / scale).max())


def jacobian_difference(rhs: TabulatedRhs, states: Array, inputs: Array) -> float:
    """Largest difference of the analytic Jacobian from central differences over the
    states, relative to the largest entry of its row."""
    worst = 0.0
    for z, u in zip(states, inputs, strict=True):
        J = rhs.jacobian(z)
        steps = 1e-5 * np.maximum(np.abs(z), 1e-3)
        numeric = np.empty_like(J)
        for i, h in enumerate(steps):
            dz = np.zeros_like(z)
            dz[i] = h
            numeric[:, i] = (rhs(z + dz, u) - rhs(z - dz, u)) / (2 * h)
        scale = np.maximum(np.abs(numeric).max(axis=1, keepdims=True), 1e-12)
        worst = max(worst, float((np.abs(J - numeric) / scale).max()))
    return worst
