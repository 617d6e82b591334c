"""The sampled PD loop frozen (linearised) at one arm position: what a user might simulate
with `scipy.signal.dlsim` or python-control instead of the nonlinear plant.

The voltage is held as the engine holds it (`rtcli.core.control.sample_hold`): computed
at t_k, it acts from t_k + τ, τ the profile's computation delay, u_k−1 before; the board
reads its stored table τ ahead (`lookahead`). Each part of the sample is discretised
with zero-order hold by `scipy.signal.cont2discrete`, and the parts chained: over a
sample z⁺ = Φ z + Γ_prev u_k−1 + Γ_now u_k (τ = Ts, the profile's 7 ms: Γ_now = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal
from integrator_ladder import loop_of

from rtcli.core.control.margins import gain_matrices
from rtcli.core.control.parameters import FEEDBACK_GAINS
from rtcli.core.control.sample_hold import Hold, SampleStep, lookahead
from rtcli.core.control.schedule import Schedule
from rtcli.core.mechanics.plant import Plant, linear_part
from rtcli.core.profile import Profile

Array = np.ndarray


@dataclass(frozen=True)
class FrozenLoop:
    """ξ⁺ = A ξ + B w, e = C ξ + D w: the sampled PD loop on the plant linearised at one
    arm position; ξ = [z (s), e_k−1 (3), u_k−1 (2)], w = [u_stored read τ ahead (2) V,
    q_d (3) of φm, φ, x, φ̇m_d (1) rad/s], e (3) the tracking error; ξ0 the state at rest
    on the path's start (e_−1 = e_0: no difference at the first sample, as the board);
    phi, gamma_previous, gamma_now the plant over one sample; hold and lead those of the
    computation delay."""

    A: Array
    B: Array
    C: Array
    D: Array
    x0: Array
    phi: Array
    gamma_previous: Array
    gamma_now: Array
    hold: Hold
    lead: float

    def inputs(self, schedule: Schedule) -> Array:
        """w (N, 6) along the schedule."""
        stored = schedule.u_stored
        following = np.vstack([stored[1:], stored[-1:]])  # the last row past the end
        ahead = np.asarray(lookahead(self.hold, self.lead, stored, following))  # type: ignore[arg-type]
        return np.column_stack([ahead, schedule.q_d, schedule.dq_d[:, 0]])


def held_maps(A: Array, B: Array, ts: float, delay: float, hold: Hold) -> tuple[Array, ...]:
    """(Φ, Γ_prev, Γ_now) of one sample ts (s): u_k−1 held over [0, τ), u_k over [τ, ts),
    each part by `cont2discrete` (zero-order hold)."""
    s = A.shape[0]

    def zoh(h: float) -> tuple[Array, Array]:
        phi, gamma, *_ = scipy.signal.cont2discrete((A, B, np.eye(s), np.zeros((s, 2))), h, "zoh")
        return np.asarray(phi), np.asarray(gamma)

    if hold == Hold.NOW:
        phi, gamma = zoh(ts)
        return phi, np.zeros_like(gamma), gamma
    if hold == Hold.PREVIOUS:
        phi, gamma = zoh(ts)
        return phi, gamma, np.zeros_like(gamma)
    (phi1, gamma1), (phi2, gamma2) = zoh(delay), zoh(ts - delay)
    return phi2 @ phi1, phi2 @ gamma1, gamma2


def frozen_loop(profile: Profile, schedule: Schedule, plant: Plant, x: float) -> FrozenLoop:
    """The fixed-gain loop of `closed_loop.run` (ideal sensors: e = q_d − y; the rotation
    motor's rate from its tacho, the others by backward differences of e; the schedule's
    gains; the voltage held from the profile's computation delay on) on the plant's linear
    part at arm position x (m)."""
    inputs = loop_of(profile, schedule, plant)
    n, s, h = plant.n, plant.state_size, inputs.sample_time
    A, B = linear_part(plant, plant.model.matrices(x))
    phi, gamma_previous, gamma_now = held_maps(A, B, h, inputs.delay, inputs.hold)
    cm = np.zeros((3, s))
    cm[range(3), list(plant.measured)] = 1.0
    speed = np.zeros((1, s))
    speed[0, n : 2 * n] = plant.model.input_matrix[:, 0]
    kp, kd = gain_matrices(schedule.parameters[FEEDBACK_GAINS])
    first, rest = np.eye(3)[:, :1], np.diag([0.0, 1.0, 1.0])  # ė = first·(rate) + rest·Δe/h
    uz = -kp @ cm - kd @ (first @ speed + rest @ cm / h)  # u_k = uz z + ue e_k−1 + uw w
    ue = -kd @ rest / h
    uw = np.hstack([np.eye(2), kp + kd @ rest / h, kd @ first])
    pick = np.hstack([np.zeros((3, 2)), np.eye(3), np.zeros((3, 1))])
    z0 = inputs.initial_state
    e0 = schedule.q_d[0] - cm @ z0
    return FrozenLoop(
        A=np.block(
            [
                [phi + gamma_now @ uz, gamma_now @ ue, gamma_previous],
                [-cm, np.zeros((3, 3)), np.zeros((3, 2))],
                [uz, ue, np.zeros((2, 2))],
            ]
        ),
        B=np.vstack([gamma_now @ uw, pick, uw]),
        C=np.hstack([-cm, np.zeros((3, 5))]),
        D=pick,
        x0=np.concatenate([z0, e0, np.zeros(2)]),
        phi=phi,
        gamma_previous=gamma_previous,
        gamma_now=gamma_now,
        hold=inputs.hold,
        lead=inputs.lead,
    )


def dlsim_errors(loop: FrozenLoop, schedule: Schedule) -> Array:
    """e (N, 3) of the frozen loop by `scipy.signal.dlsim`."""
    h = schedule.sample_time
    _, y, _ = scipy.signal.dlsim(
        (loop.A, loop.B, loop.C, loop.D, h), loop.inputs(schedule), x0=loop.x0
    )
    return np.asarray(y)


def control_errors(loop: FrozenLoop, schedule: Schedule) -> Array:
    """e (N, 3) of the frozen loop by python-control's `forced_response`."""
    import control  # type: ignore[import-untyped]

    h = schedule.sample_time
    system = control.ss(loop.A, loop.B, loop.C, loop.D, h)
    response = control.forced_response(system, T=schedule.t, U=loop.inputs(schedule).T, X0=loop.x0)
    return np.asarray(response.outputs).T


def linear_step(loop: FrozenLoop) -> SampleStep:
    """The frozen plant as `closed_loop.run`'s step (z⁺ = Φ z + Γ_prev u_k−1 + Γ_now u_k):
    the same loop in the engine's own controller, to check the frozen loop's matrices."""
    return lambda z, previous, u: np.asarray(
        loop.phi @ z + loop.gamma_previous @ previous + loop.gamma_now @ u
    )
