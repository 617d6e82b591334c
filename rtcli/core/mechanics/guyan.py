"""Guyan (static) condensation of a lumped model onto master coordinates.

The slaves s follow the masters m as if massless: K_ss q_s + K_sm q_m = 0, so
q = T q_m with T = [I; −K_ss⁻¹ K_sm] (rows in the model's coordinate order). The
reduced model is M_r = Tᵀ M T, D_r = Tᵀ D T, K_r = Tᵀ K T, G_r = Tᵀ G. Static
condensation is exact for static loads on the masters; the lowest modes survive when
the slaves carry little inertia (paper §2.4: "the lowest eigenfrequency ... should
be present in the reduced model").

Where K depends on x (the spindle), T does too; the reduced model is then again a
Lagrangian system in M_r(x), K_r(x). Their x-derivatives are exact: differentiating
K_ss T_s + K_sm = 0 gives T' = [0; −K_ss⁻¹ (K' T)_s], and since K T vanishes on the
slave rows while T' vanishes on the master rows, K_r' = Tᵀ K' T and
M_r' = Tᵀ M' T + T'ᵀ M T + Tᵀ M T'.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rtcli.core.arrays import Matrix, Vector
from rtcli.core.mechanics.robot_model import MechanicalModel, ModelMatrices


def condensation_matrix(stiffness: Matrix, masters: Sequence[int]) -> Matrix:
    """T (n, m) with q = T q_m for the static response of the slaves to the masters (of a
    stack of stiffness matrices (..., n, n): a stack (..., n, m))."""
    n = stiffness.shape[-1]
    slaves = [i for i in range(n) if i not in masters]
    T = np.zeros((*stiffness.shape[:-2], n, len(masters)))
    T[..., list(masters), np.arange(len(masters))] = 1.0
    if slaves:
        k_ss = stiffness[..., slaves, :][..., :, slaves]
        k_sm = stiffness[..., slaves, :][..., :, list(masters)]
        T[..., slaves, :] = -np.linalg.solve(k_ss, k_sm)
    return T


def reduce_model(model: MechanicalModel, masters: Sequence[str], name: str) -> MechanicalModel:
    """The Guyan-reduced model on the named master coordinates (in the given order)."""
    idx = [model.index(c) for c in masters]
    slaves = [i for i in range(model.dof) if i not in idx]

    def matrices(x: float | Vector) -> ModelMatrices:
        full = model.matrices(x)
        T = condensation_matrix(full.stiffness, idx)
        Tt = np.swapaxes(T, -1, -2)
        dT = np.zeros_like(T)
        if slaves:
            k_ss = full.stiffness[..., slaves, :][..., :, slaves]
            dT[..., slaves, :] = -np.linalg.solve(k_ss, (full.stiffness_dx @ T)[..., slaves, :])
        mass_t = full.mass @ T
        stiffness = Tt @ full.stiffness @ T
        # Round-off of a rigid master (the control model's arm) to an exact zero.
        largest = np.abs(stiffness).max(axis=(-2, -1), keepdims=True)
        stiffness[np.abs(stiffness) < 1e-12 * largest] = 0.0
        return ModelMatrices(
            mass=Tt @ mass_t,
            mass_dx=Tt @ full.mass_dx @ T
            + np.swapaxes(dT, -1, -2) @ mass_t
            + np.swapaxes(mass_t, -1, -2) @ dT,
            damping=Tt @ full.damping @ T,
            stiffness=stiffness,
            stiffness_dx=Tt @ full.stiffness_dx @ T,
        )

    # The motors and the bodies that rub are masters or rigidly tied to one (the control
    # model's arm motor turns i^T per metre of x), so these rows of T do not vary with x.
    T0 = condensation_matrix(model.matrices(0.0).stiffness, idx)
    return MechanicalModel(
        name=name,
        coordinates=tuple(masters),
        input_matrix=T0.T @ model.input_matrix,
        friction_directions=model.friction_directions @ T0,
        friction_levels=model.friction_levels,
        friction_velocities=model.friction_velocities,
        matrices=matrices,
    )
