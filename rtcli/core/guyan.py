"""Guyan (static) condensation of a lumped model onto master coordinates.

The slaves s follow the masters m as if massless: K_ss q_s + K_sm q_m = 0, so
q = T q_m with T = [I; −K_ss⁻¹ K_sm] (rows in the model's coordinate order). The
reduced model is M_r = Tᵀ M T, D_r = Tᵀ D T, K_r = Tᵀ K T, G_r = Tᵀ G. Static
condensation is exact for static loads on the masters; the lowest modes survive when
the slaves carry little inertia (paper §2.4: "the lowest eigenfrequency ... should
be present in the reduced model").

Where K depends on x (the spindle), T does too; the reduced model is then again a
Lagrangian system in M_r(x), K_r(x), whose x-derivatives are taken by central
differences of the condensed matrices.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rtcli.core.chain import Matrix
from rtcli.core.robot_model import MechanicalModel, ModelMatrices

DX_STEP = 1e-6
"""Step of the central differences for M_r'(x) and K_r'(x), m."""


def condensation_matrix(stiffness: Matrix, masters: Sequence[int]) -> Matrix:
    """T (n, m) with q = T q_m for the static response of the slaves to the masters."""
    n = stiffness.shape[0]
    slaves = [i for i in range(n) if i not in masters]
    T = np.zeros((n, len(masters)))
    T[list(masters), np.arange(len(masters))] = 1.0
    if slaves:
        k_ss = stiffness[np.ix_(slaves, slaves)]
        k_sm = stiffness[np.ix_(slaves, list(masters))]
        T[slaves, :] = -np.linalg.solve(k_ss, k_sm)
    return T


def reduce_model(model: MechanicalModel, masters: Sequence[str], name: str) -> MechanicalModel:
    """The Guyan-reduced model on the named master coordinates (in the given order)."""
    idx = [model.index(c) for c in masters]

    def condensed(x: float) -> tuple[Matrix, ModelMatrices]:
        full = model.matrices(x)
        return condensation_matrix(full.stiffness, idx), full

    def matrices(x: float) -> ModelMatrices:
        T, full = condensed(x)
        T_hi, full_hi = condensed(x + DX_STEP)
        T_lo, full_lo = condensed(x - DX_STEP)
        mass_hi = T_hi.T @ full_hi.mass @ T_hi
        mass_lo = T_lo.T @ full_lo.mass @ T_lo
        stiff_hi = T_hi.T @ full_hi.stiffness @ T_hi
        stiff_lo = T_lo.T @ full_lo.stiffness @ T_lo
        return ModelMatrices(
            mass=T.T @ full.mass @ T,
            mass_dx=(mass_hi - mass_lo) / (2.0 * DX_STEP),
            damping=T.T @ full.damping @ T,
            stiffness=T.T @ full.stiffness @ T,
            stiffness_dx=(stiff_hi - stiff_lo) / (2.0 * DX_STEP),
        )

    T0, _ = condensed(0.0)
    return MechanicalModel(
        name=name,
        coordinates=tuple(masters),
        input_matrix=T0.T @ model.input_matrix,
        friction_directions=model.friction_directions @ T0,
        friction_levels=model.friction_levels,
        matrices=matrices,
    )
