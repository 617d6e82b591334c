"""Undamped modal analysis of a lumped model at one arm position.

At rest the Coriolis and centrifugal terms vanish, so the linearised model is
M(x) q̈ + K(x) q = 0 and its modes solve K φ = ω² M φ. Rotation and translation
decouple at rest; each mode is attributed to the axis holding most of its kinetic
energy. Free drive chains have a rigid-body mode (ω = 0) per axis.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from rtcli.core.arrays import Vector
from rtcli.core.mechanics.robot_model import MechanicalModel

RIGID_TOLERANCE_HZ = 1e-3
"""Modes below this frequency count as rigid-body modes."""


@dataclass(frozen=True)
class Mode:
    """One undamped mode: frequency (Hz), axis ('rotation' or 'translation'), whether rigid,
    and the mode shape (n,) normalised to unit modal mass."""

    frequency: float
    axis: str
    rigid: bool
    shape: Vector


def modes(model: MechanicalModel, x: float) -> list[Mode]:
    """All modes of `model` at arm position x (m), lowest first."""
    m = model.matrices(x)
    eigenvalues, shapes = scipy.linalg.eigh(m.stiffness, m.mass)
    rotational = model.is_rotational()
    result = []
    for k in range(len(eigenvalues)):
        omega2 = max(float(eigenvalues[k]), 0.0)
        frequency = math.sqrt(omega2) / (2.0 * math.pi)
        shape = shapes[:, k]
        kinetic = shape * (m.mass @ shape)
        axis = (
            "rotation" if kinetic[rotational].sum() >= kinetic[~rotational].sum() else "translation"
        )
        result.append(Mode(frequency, axis, frequency < RIGID_TOLERANCE_HZ, np.asarray(shape)))
    return result


def lowest_flexible(found: Sequence[Mode], axis: str) -> float:
    """Lowest non-rigid frequency of one axis among modes `found`, Hz (nan when it has none)."""
    flexible = [md.frequency for md in found if md.axis == axis and not md.rigid]
    return min(flexible) if flexible else math.nan


def lowest_flexible_frequency(model: MechanicalModel, x: float, axis: str) -> float:
    """Lowest non-rigid eigenfrequency of one axis at x, Hz (nan when the axis has none)."""
    return lowest_flexible(modes(model, x), axis)
