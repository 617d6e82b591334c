"""The control parameters θ the adaptation works on: their names, units, structures,
the actuators they act on, and their physical bounds (rtcli.core.control.seraji adapts them;
its docstring says what each is)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Vector

MODEL_NAMES: tuple[str, ...] = (
    "a_r", "a_t", "b1_r", "b2_r", "b1_t", "b2_t", "c1_r", "c2_r", "c_t", "f_r", "f_t",
    "payload",
)  # fmt: skip
GAIN_NAMES: tuple[str, ...] = (
    "kp_rotation_motor", "kp_turntable", "kp_arm",
    "kd_rotation_motor", "kd_turntable", "kd_arm",
)  # fmt: skip
PARAMETER_NAMES: tuple[str, ...] = MODEL_NAMES + GAIN_NAMES
"""θ: the model parameters, then the six feedback gains (P = 18 in all)."""
PARAMETER_COUNT = len(PARAMETER_NAMES)
MODEL_COUNT = len(MODEL_NAMES)
MODEL_PARAMETERS = slice(0, MODEL_COUNT)
FEEDBACK_GAINS = slice(MODEL_COUNT, PARAMETER_COUNT)
PAYLOAD = PARAMETER_NAMES.index("payload")
PATH_PARAMETERS: tuple[int, ...] = (PAYLOAD,)
"""The parameters that move the desired motor path (by the gear train's windup), as
indices into θ; their motor-path regressors are `PathRegressors.windup`'s columns."""
PATH_COLUMN_OF = np.array(
    [PATH_PARAMETERS.index(p) if p in PATH_PARAMETERS else -1 for p in range(len(MODEL_NAMES))]
)
"""(M,) each model parameter's column in `PathRegressors.windup`, or -1."""

PARAMETER_UNITS: dict[str, str] = {
    "a_r": "V s²/rad", "a_t": "V s²/m", "b1_r": "V s/rad", "b2_r": "V s/rad",
    "b1_t": "V s/m", "b2_t": "V s²/rad²", "c1_r": "V/rad", "c2_r": "V/rad", "c_t": "V/m",
    "f_r": "V", "f_t": "V", "payload": "kg",
    "kp_rotation_motor": "V/rad", "kp_turntable": "V/rad", "kp_arm": "V/m",
    "kd_rotation_motor": "V s/rad", "kd_turntable": "V s/rad", "kd_arm": "V s/m",
}  # fmt: skip

STRUCTURES: dict[str, frozenset[str]] = {
    "paper": frozenset(PARAMETER_NAMES) - {"payload"},
    "payload": frozenset(PARAMETER_NAMES) - {"b2_r", "b2_t", "c1_r", "c2_r", "c_t"},
}
"""The parameters each structure adapts (the others keep their stored values)."""

ACTUATOR_OF = np.array([0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 1, 1, 0, 0, 1, 0, 0, 1])
"""(P,) the actuator each parameter mainly acts on (0 rotation motor, 1 arm motor; the
payload: the arm, where it sits)."""
GAIN_ACTUATOR = ACTUATOR_OF[FEEDBACK_GAINS]
"""Actuator of each feedback gain (0 rotation motor, 1 arm motor), eq. 15's structure."""
GAIN_SIGNAL = np.array([0, 1, 2, 3, 4, 5])
"""Index of each gain's signal in [e_φm, e_φ, e_x, ė_φm, ė_φ, ė_x]."""
NON_NEGATIVE = frozenset({"a_r", "a_t", "b1_r", "b1_t", "f_r", "f_t", "payload"})
"""Model parameters that are physical magnitudes (inertia, back-EMF, friction, mass)."""
PAYLOAD_LIMIT = 1.2
"""The payload's projection bound, × the arm's rated load."""


def physical_bounds(max_load: float) -> tuple[Vector, Vector]:
    """(lower, upper) (P,): what a parameter may physically be, the bounds the law projects
    onto: the magnitudes of `NON_NEGATIVE` and the feedback gains ≥ 0 (the paper's "restricts
    the feedback gains to become negative"), the payload up to `PAYLOAD_LIMIT` × the arm's
    rated load (kg); ±inf elsewhere. (The law also caps the gains at `gain_limit` × the
    PD's, a bound of its own, not of physics.)"""
    lower = np.full(PARAMETER_COUNT, -np.inf)
    upper = np.full(PARAMETER_COUNT, np.inf)
    for i, name in enumerate(PARAMETER_NAMES[:MODEL_COUNT]):
        if name in NON_NEGATIVE:
            lower[i] = 0.0
    upper[PAYLOAD] = PAYLOAD_LIMIT * max_load
    lower[FEEDBACK_GAINS] = 0.0
    return lower, upper


def parameter_problems(theta: Vector, max_load: float) -> list[str]:
    """Each parameter of θ (P,) outside its `physical_bounds`, one message each (a stored
    table's parameters must be: the loops adapt inside these bounds and keep the others as
    stored)."""
    lower, upper = physical_bounds(max_load)
    problems = []
    for i, name in enumerate(PARAMETER_NAMES):
        if not lower[i] <= theta[i] <= upper[i]:
            unit = PARAMETER_UNITS[name]
            problems.append(
                f"{name} = {theta[i]:.6g} {unit} is outside its physical bounds "
                f"[{lower[i]:g}, {upper[i]:g}] {unit}"
            )
    return problems


def adapted_mask(structure: str) -> NDArray[np.bool_]:
    """(P,) True for the parameters that `structure` adapts."""
    if structure not in STRUCTURES:
        raise ValueError(f"unknown adaptation structure {structure!r}")
    return np.array([name in STRUCTURES[structure] for name in PARAMETER_NAMES])
