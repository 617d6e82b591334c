"""Model reference adaptive control of the 17 control parameters (paper §3.2–3.3, after Seraji).

Control law (eqs. 12, 14, 17 with the errata of DESIGN.md fixed):

    u = u_model + Kp e + Kd ė,   e = q_d − q,   q = [φm, φ, x]
    u_model = A q̈_d + B q̇_d + C q_d + F                       (eq. 12 on the *desired* path)

The paper's minus signs in eqs. 7, 14, 17 are a typo: with e = q_d − q only
u_PD = +Kp e + Kd ė yields the error equation 18 (and a stable loop).

Structure (eqs. 13, 15, read with their typos resolved): actuator 0 is the rotation
motor, actuator 1 the arm motor.

    A = [[A_R, 0, 0], [0, 0, A_T]]
    B = [[B1_R, B2_R, 0], [0, B2_T, B1_T]]       B2_R multiplies φ̇ (eq. 10 writes φ: typo)
                                                  B2_T multiplies φ̇_d² (see below)
    C = [[C1_R, C2_R, 0], [0, 0, C_T]]
    F = [F_R, F_T]                                multiplies the direction of motion (below)
    Kp = [[Kp_rotation_motor, Kp_turntable, 0], [0, 0, Kp_arm]], Kd alike.

All parameters are in volts per unit (the DC-motor equation folded in). The stored
voltage table holds the full computed torque of the control model — including what
this linear structure cannot express (Coulomb friction, the centrifugal force, the
Guyan inertia coupling between motor and table); the adaptive part acts on top of it:
u_model = u_stored + (θ − θ_stored) · regressor. With θ = θ_stored that is the
non-adaptive controller exactly, so both start from the same parameters.

Reference model (eqs. 20–22): ë_i + 2ξ_i ω_i ė_i + ω_i² e_i = 0, z = (e, ė),
ż = D z with D = [[0, I], [−D1, −D2]]; P solves P D + Dᵀ P = −Q (eq. 23) and the
adaptation signal is R = P2 e + P3 ė (3,).

Mapping R to the two actuators (the paper leaves it open): the arm motor takes R_x; the
rotation motor takes R_rot = (1 − w) R_φm + w i^R R_φ, a blend of the two estimates of
the motor-side error, the motor encoder's and the turntable encoder's referred to the
motor (w = `turntable_weight`, 1 in the default profile). The turntable's error is the
one that matters, and the stored motor path φm_d was computed with the model's load:
with a heavier payload the motor must lead φm_d by the extra windup, so R_φm is biased
and w < 1 settles the adaptation at a fraction (1 − w) of the turntable's load error.

B2_T (the paper's garbled eq. 11) multiplies φ̇_d²: B(t) is time-dependent in eq. 13,
and the arm's row of B carries the centrifugal coupling −½ ∂J2/∂x φ̇ · φ̇, so B2_T(t) =
b2_t φ̇_d. The stored table holds the model's centrifugal force; b2_t adapts the rest
(an unknown payload's m_L r φ̇²). Its model value is therefore 0, as is C_T (the
control model's arm has no spring).

F: the paper's F is a constant offset; here it multiplies the direction of motion
σ = tanh(q̇_d / v) of its motor's axis, so that it is the level of the Coulomb friction
that the control model does not know (DESIGN.md). A constant F cannot follow a friction
that reverses with every stroke except by adapting as fast as the strokes — which a
7 ms loop updated every 20 samples cannot do stably; a friction level is constant, and
adapts at leisure. Its model value is 0.

Integral laws (eq. 24), each parameter with its own gain:
F += δ ∫R_u, C += β ∫R_u q_dᵀ, B += γ ∫R_u q̇_dᵀ, A += λ ∫R_u q̈_dᵀ, Kp += α ∫R_u eᵀ,
Kd += α1 ∫R_u ėᵀ — only on the structural non-zeros above. Options: Seraji's proportional
terms (θ += ρ Γ w on top of the integral), σ-modification (leakage back to the initial
values), and the feedback gains kept non-negative (paper §4.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rtcli.core.chain import Matrix, Vector
from rtcli.core.profile import Adaptation, ReferenceModel

PARAMETER_NAMES: tuple[str, ...] = (
    "a_r", "a_t", "b1_r", "b2_r", "b1_t", "b2_t", "c1_r", "c2_r", "c_t", "f_r", "f_t",
    "kp_rotation_motor", "kp_turntable", "kp_arm",
    "kd_rotation_motor", "kd_turntable", "kd_arm",
)  # fmt: skip
MODEL_PARAMETERS = slice(0, 11)
FEEDBACK_GAINS = slice(11, 17)

# (actuator, regressor signal) of each parameter; signals index the vector
# [φm_d, φ_d, x_d, φ̇m_d, φ̇_d, ẋ_d, φ̈m_d, φ̈_d, ẍ_d, σ_φm, σ_x, e_φm, e_φ, e_x, ė_φm, ė_φ, ė_x,
#  φ̇_d²], with σ = tanh(q̇_d / v) the direction of motion (v: `friction_speed`).
_SIGNAL = {
    "a_r": (0, 6), "a_t": (1, 8),
    "b1_r": (0, 3), "b2_r": (0, 4), "b1_t": (1, 5), "b2_t": (1, 17),
    "c1_r": (0, 0), "c2_r": (0, 1), "c_t": (1, 2),
    "f_r": (0, 9), "f_t": (1, 10),
    "kp_rotation_motor": (0, 11), "kp_turntable": (0, 12), "kp_arm": (1, 13),
    "kd_rotation_motor": (0, 14), "kd_turntable": (0, 15), "kd_arm": (1, 16),
}  # fmt: skip
ACTUATOR = np.array([_SIGNAL[p][0] for p in PARAMETER_NAMES])
"""(17,) actuator (0 rotation motor, 1 arm motor) each parameter acts on."""
SIGNAL = np.array([_SIGNAL[p][1] for p in PARAMETER_NAMES])
"""(17,) index of each parameter's regressor in the signal vector."""
SIGNALS = 18
ERROR_SIGNALS = slice(11, 17)
"""Where e (3,) and ė (3,) sit in the signal vector."""
_ON_ACTUATOR = np.zeros((2, 17))
_ON_ACTUATOR[ACTUATOR, np.arange(17)] = 1.0


def signal_vector(
    q_d: Vector,
    dq_d: Vector,
    ddq_d: Vector,
    e: Vector,
    de: Vector,
    friction_speed: Vector | None = None,
) -> NDArray[np.float64]:
    """The 18 signals that the 17 parameters multiply, from 3-vectors of the control DOFs;
    friction_speed (2,) smooths the direction of motion of [φm, x] (None: an exact sign)."""
    moving = dq_d[[0, 2]]
    direction = np.sign(moving) if friction_speed is None else np.tanh(moving / friction_speed)
    return np.concatenate([q_d, dq_d, ddq_d, direction, e, de, [dq_d[1] ** 2]])


def control_effort(theta: Vector, signals: Vector) -> Vector:
    """u (2,) = Σ θ_p · signal_p on each parameter's actuator (the structure of eqs. 13, 15)."""
    return np.asarray(_ON_ACTUATOR @ (theta * signals[SIGNAL]), dtype=np.float64)


def reference_matrix(reference: ReferenceModel) -> Matrix:
    """D (6, 6) of the reference error model ż = D z, z = (e, ė) (eq. 22)."""
    axes = (reference.rotation_motor, reference.turntable, reference.arm)
    d1 = np.diag([a.frequency**2 for a in axes])
    d2 = np.diag([2.0 * a.damping * a.frequency for a in axes])
    return np.block([[np.zeros((3, 3)), np.eye(3)], [-d1, -d2]])


def lyapunov_p(reference: ReferenceModel, q: Matrix) -> Matrix:
    """P (6, 6), symmetric positive definite, with P D + Dᵀ P = −Q (eq. 23)."""
    import scipy.linalg

    D = reference_matrix(reference)
    # solve_continuous_lyapunov(a, b) solves a X + X aᴴ = b; with a = Dᵀ: Dᵀ P + P D = −Q.
    P = scipy.linalg.solve_continuous_lyapunov(D.T, -q)
    return np.asarray(0.5 * (P + P.T), dtype=np.float64)


@dataclass(frozen=True)
class AdaptationLaw:
    """The adaptation law, ready to run: P's lower blocks, the actuator map and the gains.

    p2, p3: (3, 3); actuator_map S (2, 3) with R_u = S R; gains (17,) already × scale;
    proportional_ratio ρ (s); leakage σ (1/s); update_every N (samples); friction_speed
    (2,) the speeds of [φm, x] over which F's direction of motion is smoothed.
    """

    p2: Matrix
    p3: Matrix
    actuator_map: Matrix
    gains: Vector
    proportional_ratio: float
    leakage: float
    update_every: int
    friction_speed: Vector

    def error_signal(self, e: Vector, de: Vector) -> Vector:
        """R (3,) = P2 e + P3 ė."""
        return np.asarray(self.p2 @ e + self.p3 @ de, dtype=np.float64)

    def integrand(self, e: Vector, de: Vector, signals: Vector) -> Vector:
        """w (17,): R_u of each parameter's actuator times that parameter's regressor."""
        r_u = self.actuator_map @ self.error_signal(e, de)
        return np.asarray(r_u[ACTUATOR] * signals[SIGNAL], dtype=np.float64)


def adaptation_law(
    adaptation: Adaptation,
    gear_ratio: float,
    friction_speed: Vector,
    scale: float | None = None,
    update_every: int | None = None,
) -> AdaptationLaw:
    """The law of a profile's settings; `scale` and `update_every` override the profile's."""
    P = lyapunov_p(adaptation.reference, np.array(adaptation.lyapunov_q, dtype=float))
    s = adaptation.scale if scale is None else scale
    n = adaptation.update_every if update_every is None else update_every
    w = adaptation.turntable_weight
    actuator_map = np.array([[1.0 - w, w * gear_ratio, 0.0], [0.0, 0.0, 1.0]])
    return AdaptationLaw(
        p2=P[3:, :3],
        p3=P[3:, 3:],
        actuator_map=actuator_map,
        gains=adaptation.gains.as_array() * s,
        proportional_ratio=adaptation.proportional_ratio,
        leakage=adaptation.leakage,
        update_every=n,
        friction_speed=friction_speed,
    )


def clamp_feedback_gains(theta: Vector) -> Vector:
    """θ with negative feedback gains set to zero (paper §4.2)."""
    out = theta.copy()
    out[FEEDBACK_GAINS] = np.maximum(out[FEEDBACK_GAINS], 0.0)
    return out
