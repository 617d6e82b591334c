"""The payload identified from a run, with its uncertainty, whatever the control model.

The adaptation's payload parameter is one number for several effects (its voltage on both
motors, the gear train's windup it moves the motor path by), and a control model whose
gear train is too stiff or too soft makes them disagree: with the model 30 % off the
parameter settles 15-25 % off the truth. So the payload a report calls *the payload* is
identified on its own, from what the arm motor did: the carriage and the payload ride on
the arm, and the arm motor's voltage along the path is

    u = (R/Kt) / i^T · (M ẍ − (m_A (x + c) + m_L (x + l)) φ̇²) + b ẋ + f σ(ẋ)

(the rigid arm; M the whole translating mass the motor moves, reflected inertias
included; m_A the arm's own moving mass at radius x + c, m_L the payload at x + l; b the
back-EMF and viscous term; f the Coulomb level, σ its smoothed sign). Least squares over
the run fits M, m_A + m_L, m_A c + m_L l, b and f; the payload is then
m_L = ((m_A c + m_L l) − c (m_A + m_L)) / (l − c). Only the geometry (c, l, the profile's),
the motors' R/Kt and the spindle's ratio enter, none of the control model's masses,
inertias, springs or back-EMF: a model off by 30 % does not move it. The centrifugal
term tells the payload from the arm's own mass where the arm moves while the table
turns; a path that does not (the arm still, or the table still) leaves it unidentified,
and says so by its uncertainty.

The regressors are the desired path's (the tracking error is micrometres); the voltage is
the one applied, read `lag` samples before the motion it moved (the board's computation
delay). The uncertainty is the fit's standard error with the residuals' correlation
counted (their integrated autocorrelation time): one standard deviation, in kg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rtcli.core.arrays import Array

MAX_UNCERTAINTY = 0.1
"""An estimate more uncertain than this share of the arm's rated load is not claimed."""
MIN_SAMPLES = 50
"""Fewer samples than this identify nothing."""


@dataclass(frozen=True)
class ArmConstants:
    """What the fit needs of the robot: R/Kt of the arm motor (V/(N m)), the spindle's
    ratio i^T (rad/m), the radii offsets c of the arm's own centre of mass and l of the
    payload (m: at x + c and x + l), the speed over which Coulomb friction's sign is
    smoothed (m/s), the arm's rated load (kg)."""

    volts_per_torque: float
    spindle_ratio: float
    arm_offset: float
    tip_offset: float
    friction_speed: float
    max_load: float


@dataclass(frozen=True)
class PayloadIdentification:
    """The payload identified from a run's arm motor (kg), its uncertainty (kg, 1 σ), the
    arm's own moving mass fitted beside it (kg; correlated with the reflected masses, no
    claim), and whether it is claimed (`identified`), with why not."""

    payload: float
    uncertainty: float
    arm_mass: float
    identified: bool
    reason: str = ""


def integrated_correlation(residual: Array) -> float:
    """1 + 2 Σ ρ_k of a series (its autocorrelation, summed until it first falls below
    0.05): by how much correlated residuals inflate a least-squares variance (≥ 1)."""
    r = residual - residual.mean()
    n = r.shape[0]
    spectrum = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(spectrum * np.conj(spectrum))[:n]
    if acf[0] <= 0.0:
        return 1.0
    rho = acf / acf[0]
    below = np.flatnonzero(rho < 0.05)
    stop = int(below[0]) if below.size else n
    return max(1.0, 1.0 + 2.0 * float(rho[1:stop].sum()))


def identify_payload(
    x: Array, dx: Array, ddx: Array, dphi: Array, u_arm: Array, lag: int, constants: ArmConstants
) -> PayloadIdentification:
    """The payload of a run: x, ẋ, ẍ (N,) the arm's desired path (m), φ̇ (N,) the
    turntable's desired rate (rad/s), u_arm (N,) the arm motor's applied voltage (V),
    `lag` samples between a voltage and the motion it moved (0, or 1 for the boards'
    one-sample delay)."""
    k = constants.volts_per_torque / constants.spindle_ratio
    n = min(x.shape[0], dx.shape[0], ddx.shape[0], dphi.shape[0], u_arm.shape[0]) - lag
    if n < MIN_SAMPLES:
        return PayloadIdentification(math.nan, math.inf, math.nan, False, "too short a run")
    motion = slice(lag, lag + n)
    centrifugal = dphi[motion] ** 2
    design = np.column_stack(
        [
            k * ddx[motion],
            -k * x[motion] * centrifugal,
            -k * centrifugal,
            dx[motion],
            np.tanh(dx[motion] / constants.friction_speed),
        ]
    )
    voltage = u_arm[:n]
    if not (np.isfinite(design).all() and np.isfinite(voltage).all()):
        return _unidentified("the run's path or voltages are not finite")
    scale = np.linalg.norm(design, axis=0)
    if np.any(scale == 0.0):
        return _unidentified("the path does not move the arm while the table turns")
    normal = design / scale
    solution, _, rank, _ = np.linalg.lstsq(normal, voltage, rcond=None)
    if rank < design.shape[1]:
        return _unidentified("the path does not tell the payload from the arm's own mass")
    coefficients = solution / scale
    residual = voltage - design @ coefficients
    variance = residual @ residual / (n - design.shape[1]) * integrated_correlation(residual)
    covariance = variance * np.linalg.inv(normal.T @ normal) / np.outer(scale, scale)
    arm, tip = constants.arm_offset, constants.tip_offset
    moving, moment = coefficients[1], coefficients[2]
    payload = (moment - arm * moving) / (tip - arm)
    gradient = np.array([0.0, -arm / (tip - arm), 1.0 / (tip - arm), 0.0, 0.0])
    uncertainty = float(math.sqrt(max(float(gradient @ covariance @ gradient), 0.0)))
    if not uncertainty <= MAX_UNCERTAINTY * constants.max_load:
        return PayloadIdentification(
            float(payload), uncertainty, float(moving - payload), False,
            f"±{uncertainty:.1f} kg: the path does not tell the payload from the arm's own "
            f"mass (more than {MAX_UNCERTAINTY:.0%} of the rated load)",
        )  # fmt: skip
    return PayloadIdentification(float(payload), uncertainty, float(moving - payload), True)


def _unidentified(reason: str) -> PayloadIdentification:
    return PayloadIdentification(math.nan, math.inf, math.nan, False, reason)
