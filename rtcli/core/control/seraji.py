"""Model reference adaptive control of the control parameters (paper §3.2–3.3, after Seraji).

Control law (eqs. 12, 14, 17 with the errata of DESIGN.md fixed):

    u = u_model + Kp e + Kd ė,   e = q_d − q,   q = [φm, φ, x]
    u_model = u_stored + Σ_p (θ_p − θ_stored,p) φ_p(t)          (on the *desired* path)

The paper's minus signs in eqs. 7, 14, 17 are a typo: with e = q_d − q only
u_PD = +Kp e + Kd ė yields the error equation 18 (and a stable loop). Eq. 17's q̈(t) is
the desired q̈_d.

The stored voltage table holds the full computed torque of the control model; the
adaptive part acts on top of it, each model parameter p through its regressor φ_p(t)
(N, 2): the voltage per unit of p on [rotation motor, arm motor] along the desired path.
With θ = θ_stored that is the non-adaptive controller exactly, so both start alike.

Parameters (`PARAMETER_NAMES`, V per unit unless said): the paper's eleven model
parameters A^R, A^T, B1^R, B2^R, B1^T, B2^T, C1^R, C2^R, C^T, F^R, F^T, the payload m_L
(kg) and the six feedback gains of eq. 15. Two structures choose which adapt and with
which regressors (`STRUCTURES`):

* ``paper`` — eqs. 13/15/24 as written: the 17 adapt; the payload stays the model's.
    A = [[A_R, 0, 0], [0, 0, A_T]] on φ̈m_d, ẍ_d; B = [[B1_R, B2_R, 0], [0, B2_T, B1_T]]
    on φ̇m_d, φ̇_d | φ̇_d², ẋ_d (B2_R multiplies φ̇: eq. 10 writes φ, a typo; B2_T carries
    the centrifugal coupling −½ ∂J2/∂x φ̇ · φ̇, so B2_T(t) = b2_t φ̇_d); C = [[C1_R, C2_R,
    0], [0, 0, C_T]] on φm_d, φ_d | x_d; F = [F_R, F_T] on the direction of motion
    σ = tanh(q̇_d / v) of the motor's axis (a Coulomb friction level: the control model
    knows none, and a constant offset cannot follow a friction that reverses every
    stroke). These constant parameters can express only part of a payload's voltage
    (its ΔJ2 = m_L (x + l)² varies ~8× over the stroke; its Coriolis torque has no
    regressor at all).
* ``payload`` — regressors linear in physical parameters, from the control model's
    dynamics (`path_regressors`): the payload mass on both motors, the inertias A_R,
    A_T, the back-EMF/viscous terms B1_R, B1_T and the Coulomb levels F_R, F_T; the
    feedback gains adapt as in the paper. The position and centrifugal terms B2, C, whose
    place the payload takes, stay frozen. A torque on the turntable also winds up the
    gear train: the motor must lead the table by the windup τ / |K_φφm| (the control
    model's coupling stiffness). So the payload also moves the desired motor path,
    φm_d += Δm_L ψ(t); without that, the motor-angle feedback would hold the table off by
    the windup it does not know (≈ 2.6e-4 rad at 50 kg and 1 rad/s²). The table's own
    Coulomb friction winds the train up too (≈ 3e-5 rad at its 3 N m), but from one
    adaptation signal R_rot it cannot be told from the motor's (both are a voltage in
    the direction of motion): F_R carries both, and where R_rot weighs the turntable's
    error (w near 1) F_R settles where that windup no longer shows at the table.

Reference model (eqs. 20–22): ë_i + 2ξ_i ω_i ė_i + ω_i² e_i = 0, z = (e, ė), ż = D z
with D = [[0, I], [−D1, −D2]]; P solves P D + Dᵀ P = −Q (eq. 23) and the adaptation
signal is R = P2 e + P3 ė (3,), mapped to the two actuators (the paper leaves this
open): the arm motor takes R_x; the rotation motor R_rot = (1 − w) R_φm + w i^R R_φ, a
blend of the motor encoder's and the turntable encoder's view of the motor-side error
(w = `turntable_weight`). The motor's own error is collocated: at the gear train's 18 Hz
mode motor and table move in antiphase, and a law that sees only the table (w = 1)
feeds that mode; one that sees the motor can drive a non-collocated gain down.

Integral laws (eq. 24, each parameter its gain Γ_p; `adaptation_law` derives the gains):

    θ̇_p = Γ_p w_p / n − σ (θ_p − θ_stored,p),    w_p = Σ_a R_a φ_p,a (model parameters),
                                                   w_g = R_a(g) · e_g or ė_g (gains),

with, each switched in the profile: the normalisation n = 1 + Σ (φ_p / φ̄_p)² (the
regressors over their reference sizes φ̄), so that no regressor spike, and no large
error through the gains' regressors e, ė, makes the adaptation faster than its design
rate; projection of θ onto physical bounds (payload 0 … 1.2 × the arm's rating, feedback
gains 0 … `gain_limit` × their initial values, inertias, back-EMF terms and friction
levels ≥ 0; the paper's "restricts the feedback gains to become negative" is the lower
bound of the gains); a dead zone of the encoders' resolution on e (an error the encoders
cannot see teaches nothing); σ-modification (leakage back to θ_stored); Seraji's
proportional terms θ += ρ Γ w / n on top of the integral. The law integrates every
sample and the controller takes the new parameters every N samples.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Array, Matrix, Vector
from rtcli.core.control.parameters import (
    FEEDBACK_GAINS,
    GAIN_ACTUATOR,
    GAIN_SIGNAL,
    MODEL_COUNT,
    MODEL_PARAMETERS,
    PARAMETER_COUNT,
    PATH_PARAMETERS,
    adapted_mask,
    physical_bounds,
)
from rtcli.core.control.regressors import (
    PathRegressors,
)
from rtcli.core.profile import Adaptation, ReferenceModel

# --------------------------------------------------------------------------- the law


def reference_matrix(reference: ReferenceModel) -> Matrix:
    """D (6, 6) of the reference error model ż = D z, z = (e, ė) (eq. 22)."""
    axes = (reference.rotation_motor, reference.turntable, reference.arm)
    d1 = np.diag([a.frequency**2 for a in axes])
    d2 = np.diag([2.0 * a.damping * a.frequency for a in axes])
    return np.block([[np.zeros((3, 3)), np.eye(3)], [-d1, -d2]])


def lyapunov_p(reference: ReferenceModel, q: Matrix) -> Matrix:
    """P (6, 6), symmetric positive definite, with P D + Dᵀ P = −Q (eq. 23)."""
    return _lyapunov_p(reference, tuple(map(tuple, np.asarray(q, dtype=float).tolist())))


@functools.lru_cache(maxsize=16)
def _lyapunov_p(reference: ReferenceModel, q: tuple[tuple[float, ...], ...]) -> Matrix:
    D = reference_matrix(reference)
    # Dᵀ P + P D = −Q as one linear system in the 36 entries of P (row-major: vec(Dᵀ P) =
    # (Dᵀ ⊗ I) vec(P), vec(P D) = (I ⊗ Dᵀ) vec(P)); six states, so no Bartels-Stewart
    # (and no scipy import) is needed.
    eye = np.eye(D.shape[0])
    kronecker = np.kron(D.T, eye) + np.kron(eye, D.T)
    P = np.linalg.solve(kronecker, -np.array(q).reshape(-1)).reshape(D.shape)
    return np.asarray(0.5 * (P + P.T), dtype=np.float64)


@dataclass(frozen=True)
class AdaptationLaw:
    """The adaptation law, ready to run.

    p2, p3: (3, 3) blocks of P; actuator_map S (2, 3) with R_u = S R; windup_weight κ (V/rad):
    the rotation-motor voltage that one rad of windup missing from the desired motor path
    is worth to R (`learning_regressors`); gain Γ (P, P), the
    matrix adaptation gain (eq. 24's δ, β, γ, λ, α, α1 are matrices), already × scale:
    full over the model parameters, diagonal over the feedback gains, 0 in the rows and
    columns of a parameter the structure does not adapt; reference (P,) the sizes φ̄
    the normalisation divides the regressors by (model parameters: V per unit, inf where
    not adapted; gains: the error levels, rad, m, rad/s, m/s) and `normalized` whether it
    does; lower, upper (P,)
    the projection bounds (±inf: none) and `projected` whether θ is held inside them (when
    not, leaving them stops the run as runaway adaptation); dead_zone (3,) |e| below which
    an axis teaches nothing (rad, rad, m); leakage σ (1/s) of the model parameters and
    gain_leakage of the feedback gains; proportional_ratio ρ (s);
    update_every N (samples).
    """

    p2: Matrix
    p3: Matrix
    actuator_map: Matrix
    windup_weight: float
    gain: Matrix
    reference: Vector
    normalized: bool
    lower: Vector
    upper: Vector
    projected: bool
    dead_zone: Vector
    leakage: float
    gain_leakage: float
    proportional_ratio: float
    update_every: int

    def frozen(self, mask: NDArray[np.bool_]) -> AdaptationLaw:
        """The same law with the parameters of `mask` (P,) no longer adapted."""
        keep = (~mask).astype(np.float64)
        return replace(
            self,
            gain=self.gain * keep[:, None] * keep[None, :],
            reference=np.where(mask, np.inf, self.reference),
        )

    @property
    def adapted(self) -> NDArray[np.bool_]:
        """(P,) the parameters this law adapts."""
        return np.asarray(np.any(self.gain != 0.0, axis=1))

    def error_signal(self, e: Vector, de: Vector) -> Vector:
        """R_u (2,) = S (P2 e_dz + P3 ė), e_dz the error outside the dead zone."""
        beyond = np.abs(e) - self.dead_zone
        e_dz = np.where(beyond > 0.0, np.sign(e) * beyond, 0.0)
        return np.asarray(self.actuator_map @ (self.p2 @ e_dz + self.p3 @ de), dtype=np.float64)

    def integrand(
        self, r_u: Vector, voltage: Array, windup: Vector, e: Vector, de: Vector
    ) -> Vector:
        """Γ w / n (P,) at one sample: voltage (M, 2) and windup (W,) the regressors at
        t_k (the loops perform the same operations in `_loop.c`'s order). The model
        parameters share one normaliser, n = 1 + Σ_p (‖g_p‖ / ḡ_p)²; each feedback gain
        has its own, n_g = 1 + (ε_g / ε̄_g)² (a large error makes no gain faster than its
        design rate, and does not slow the model's learning)."""
        learning = voltage.copy()
        learning[list(PATH_PARAMETERS), 0] += self.windup_weight * np.asarray(windup)
        w = np.empty(PARAMETER_COUNT)
        w[MODEL_PARAMETERS] = learning @ r_u
        signals = np.concatenate([e, de])
        w[FEEDBACK_GAINS] = r_u[GAIN_ACTUATOR] * signals[GAIN_SIGNAL]
        norm = np.ones(PARAMETER_COUNT)
        if self.normalized:
            sizes = np.linalg.norm(learning, axis=1) / self.reference[MODEL_PARAMETERS]
            norm[MODEL_PARAMETERS] += float(np.sum(sizes**2))
            norm[FEEDBACK_GAINS] += (signals / self.reference[FEEDBACK_GAINS]) ** 2
        return np.asarray(self.gain @ (w / norm), dtype=np.float64)

    def project(self, theta: Vector) -> Vector:
        """θ held inside [lower, upper] when the law projects; the feedback gains are kept
        non-negative in any case (the paper's clamp, §4.2)."""
        if self.projected:
            return np.asarray(np.clip(theta, self.lower, self.upper), dtype=np.float64)
        out = theta.copy()
        out[FEEDBACK_GAINS] = np.maximum(out[FEEDBACK_GAINS], 0.0)
        return out


@dataclass(frozen=True)
class StaticSensitivity:
    """How R_u answers, in slow motion, to what a parameter error leaves out: voltage (2,)
    R_u per volt the model lacks on [rotation motor, arm motor], and motor_path: R_u of the
    rotation motor per rad of windup the desired motor path lacks.

    A voltage the model lacks is balanced by the PD: on the arm kp_x e_x = Δu; on the
    rotation motor kp_φm e_φm + kp_φ e_φ = Δu with e_φm = i^R e_φ (the train rigid at low
    frequency). A windup ψ the desired motor path lacks needs no voltage: the table lags
    by Δφ where the PD settles, kp_φm (i^R Δφ − ψ) + kp_φ Δφ = 0. Then R_u = S P2 e (ė ≈ 0).
    """

    voltage: Vector
    motor_path: float


def static_sensitivity(
    p2: Matrix, actuator_map: Matrix, gains: Vector, gear_ratio: float
) -> StaticSensitivity:
    """The quasi-static R_u per volt and per rad of motor path, for PD gains (6,)."""
    kp_m, kp_t, kp_x = gains[:3]
    stiffness = gear_ratio * kp_m + kp_t
    e_rot = np.array([gear_ratio, 1.0, 0.0]) / stiffness
    e_arm = np.array([0.0, 0.0, 1.0]) / kp_x
    e_path = np.array([-kp_t, kp_m, 0.0]) / stiffness
    rot = actuator_map[0] @ p2
    return StaticSensitivity(
        voltage=np.array([rot @ e_rot, (actuator_map[1] @ p2) @ e_arm]),
        motor_path=float(rot @ e_path),
    )


def learning_regressors(regressors: PathRegressors, windup_weight: float) -> Array:
    """g (N, M, 2): the regressors the law multiplies R with, the voltage regressors with
    the windup each parameter moves the motor path by, as the voltage it is worth:
    g_p = φ_p + κ ψ_p on the rotation motor (κ = `windup_weight`; only the payload has a
    windup). A windup the motor path lacks shows in R as much as a voltage the model
    lacks does (at 50 kg and w = 0.5, more); with it, R's static answer to any parameter
    error is s ⊙ g, the paper's gradient law points the right way for every parameter,
    and the matrix gain is the inverse of ⟨g hᵀ⟩ = ⟨g (s ⊙ g)ᵀ⟩."""
    columns = [learning_column(regressors, windup_weight, a) for a in range(2)]
    return np.stack(columns, axis=2)


def learning_column(regressors: PathRegressors, windup_weight: float, actuator: int) -> Array:
    """g[:, :, actuator] (N, M) of `learning_regressors`, on its own (a copy)."""
    g = np.array(regressors.voltage[:, :, actuator])
    if actuator == 0:
        g[:, list(PATH_PARAMETERS)] += windup_weight * regressors.windup
    return g


def excitation_of(
    regressors: PathRegressors, windup_weight: float, sensitivity: Vector
) -> tuple[Vector, Matrix]:
    """The RMS size ḡ_p = ⟨‖g_p‖²⟩^½ (M,) of each parameter's learning regressor along the
    path and the excitation ⟨g hᵀ⟩ (M, M), h = s ⊙ g (`learning_regressors`; s (2,) the
    static sensitivity per volt), one actuator's (N, M) columns at a time: a long path's
    (N, M, 2) products at once would be four more copies of the regressors."""
    samples = regressors.voltage.shape[0]
    power = np.zeros(MODEL_COUNT)
    product = np.zeros((MODEL_COUNT, MODEL_COUNT))
    for actuator in range(2):
        g = learning_column(regressors, windup_weight, actuator)
        power += np.einsum("kp,kp->p", g, g)
        product += sensitivity[actuator] * (g.T @ g)
    return np.sqrt(power / samples), product / samples


RIDGE = 1.0
"""Relative regularisation of the excitation matrix ⟨φ hᵀ⟩ before it is inverted: a
direction of the parameters that the path excites less than this share of its own
diagonal is learnt correspondingly slower, not amplified without bound."""


def adaptation_law(
    adaptation: Adaptation,
    regressors: PathRegressors,
    reference_gains: Vector,
    initial_gains: Vector,
    gear_ratio: float,
    max_load: float,
    resolution: Vector,
    *,
    structure: str | None = None,
    scale: float | None = None,
    update_every: int | None = None,
) -> AdaptationLaw:
    """The law of a profile's settings on one path; the keyword arguments override them.

    reference_gains (6,): the feedback gains the rule scales with (the profile's PD);
    initial_gains (6,): those the run starts from; the gains' projection bound is
    `gain_limit` × the larger of the two. resolution (3,): the encoders' (rad, rad, m), the
    dead zone when it is on.

    The rule (nothing tuned on a path; the path only enters through its regressors):

    * the model parameters: a parameter error Δθ changes R_u by Σ_q h_q Δθ_q in slow motion,
      h = s ⊙ g (`static_sensitivity`, `learning_regressors`); the law θ̇ = Γ Gᵀ R_u / n then
      moves Δθ by −Γ ⟨g hᵀ⟩ Δθ / n̄ on average over the path (n̄ the mean normaliser). The
      matrix gain Γ = (n̄ / τ) ⟨g hᵀ⟩⁻¹ would make every direction of the parameter error
      decay with the time constant τ = `time_constant`, however correlated the regressors
      are (the payload's and the inertias' are); `RIDGE` regularises the inverse, which
      slows the least excited directions (down to ≈ 1/5 of the rate on the shipped paths)
      rather than amplifying them. One τ for both axes: the gear train's 18 Hz mode bounds
      the rotation (unstable near τ/10), and parameters updated every 20 samples (140 ms)
      bound the arm's (a quarter-second arm loses the 5× margin at N = 20). The
      normalisation's reference sizes are the regressors' RMS over the path.
    * a feedback gain g on the error signal ε (e or ė of its axis): w_g ≈ s'_g ε²; the
      diagonal Γ_g = k_g / (τ_g s'_g ε̄²) lets it grow at most by its reference value k_g per
      `gain_time_constant` τ_g, at the error ε̄ (`error_reference`, × the reference model's
      frequency for rates); larger errors do not make it faster (the normaliser).
    """
    name = adaptation.structure if structure is None else structure
    adapted = adapted_mask(name)
    P = lyapunov_p(adaptation.reference, np.array(adaptation.lyapunov_q, dtype=float))
    p2, p3 = P[3:, :3], P[3:, 3:]
    w = adaptation.turntable_weight
    actuator_map = np.array([[1.0 - w, w * gear_ratio, 0.0], [0.0, 0.0, 1.0]])
    sensitivity = static_sensitivity(p2, actuator_map, reference_gains, gear_ratio)
    windup_weight = sensitivity.motor_path / float(sensitivity.voltage[0])
    rms, excitation = excitation_of(regressors, windup_weight, sensitivity.voltage)
    adapted[MODEL_PARAMETERS] &= rms > 0.0
    model = np.flatnonzero(adapted[MODEL_PARAMETERS])
    axes = (adaptation.reference.rotation_motor, adaptation.reference.turntable,
            adaptation.reference.arm)  # fmt: skip
    er = adaptation.error_reference
    e_ref = np.array([er.rotation_motor, er.turntable, er.arm])
    rate_ref = e_ref * np.array([a.frequency for a in axes])
    reference = np.concatenate([np.where(adapted[MODEL_PARAMETERS], rms, np.inf), e_ref, rate_ref])
    mean_norm = 1.0 + model.size if adaptation.normalization else 1.0

    gain = np.zeros((PARAMETER_COUNT, PARAMETER_COUNT))
    if model.size:
        sub = excitation[np.ix_(model, model)]
        sub = sub + RIDGE * np.diag(np.abs(np.diag(sub)))
        gain[np.ix_(model, model)] = mean_norm / adaptation.time_constant * np.linalg.inv(sub)

    # s'_g: R_u per unit signal² of each gain (e_φm ≈ i^R e_φ on the rotation motor)
    motor_side = np.array([1.0, 1.0 / gear_ratio, 0.0])
    rot_e = actuator_map[0] @ (p2 @ motor_side)
    rot_de = actuator_map[0] @ (p3 @ motor_side)
    per_signal = np.array([
        rot_e, rot_e * gear_ratio, p2[2, 2], rot_de, rot_de * gear_ratio, p3[2, 2],
    ])  # fmt: skip
    signal_ref = np.concatenate([e_ref, rate_ref])
    diagonal = reference_gains / (adaptation.gain_time_constant * per_signal * signal_ref**2)
    gains_index = np.arange(MODEL_COUNT, PARAMETER_COUNT)
    gain[gains_index, gains_index] = np.where(adapted[FEEDBACK_GAINS], diagonal, 0.0)
    gain *= adaptation.scale if scale is None else scale

    lower, upper = physical_bounds(max_load)
    upper[FEEDBACK_GAINS] = adaptation.gain_limit * np.maximum(reference_gains, initial_gains)
    return AdaptationLaw(
        p2=p2,
        p3=p3,
        actuator_map=actuator_map,
        windup_weight=windup_weight,
        gain=gain,
        reference=reference,
        normalized=adaptation.normalization,
        lower=lower,
        upper=upper,
        projected=adaptation.projection,
        dead_zone=np.asarray(resolution, dtype=np.float64) if adaptation.dead_zone else np.zeros(3),
        leakage=adaptation.leakage,
        gain_leakage=adaptation.gain_leakage,
        proportional_ratio=adaptation.proportional_ratio,
        update_every=adaptation.update_every if update_every is None else update_every,
    )
