"""The sampled PD loop frozen (linearised) at one arm position: what a user might simulate
with `scipy.signal.dlsim` or python-control instead of the nonlinear plant."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from rtcli.core.control.closed_loop import Schedule, Step
from rtcli.core.control.seraji import feedback_effort
from rtcli.core.mechanics.plant import Plant, linear_part
from rtcli.core.mechanics.robot_model import rigid_positions
from rtcli.core.profile import Profile

Array = np.ndarray


@dataclass(frozen=True)
class FrozenLoop:
    """ξ⁺ = A ξ + B w, e = C ξ + D w: the sampled PD loop on the plant linearised at one
    arm position; ξ = [z (s), e_{k−1} (3)], w = [u_stored (2) V, q_d (3) of φm, φ, x,
    φ̇m_d (1) rad/s], e (3) the tracking error; ξ0 the state at rest on the path's start."""

    A: Array
    B: Array
    C: Array
    D: Array
    x0: Array
    phi: Array
    gamma: Array

    def inputs(self, schedule: Schedule) -> Array:
        """w (N, 6) along the schedule."""
        return np.column_stack([schedule.u_stored, schedule.q_d, schedule.dq_d[:, 0]])


def frozen_loop(profile: Profile, schedule: Schedule, plant: Plant, x: float) -> FrozenLoop:
    """The fixed-gain loop of `closed_loop.run` (ideal sensors: e = q_d − y; the rotation
    motor's rate from its tacho, the others by backward differences of e) on the plant's
    linear part at arm position x (m), zero-order hold by `scipy.signal.cont2discrete`."""
    n, s, h = plant.n, plant.state_size, float(schedule.t[1] - schedule.t[0])
    A, B = linear_part(plant, plant.model.matrices(x))
    phi, gamma, *_ = scipy.signal.cont2discrete((A, B, np.eye(s), np.zeros((s, 2))), h, "zoh")
    cm = np.zeros((3, s))
    cm[range(3), list(plant.measured)] = 1.0
    speed = np.zeros((1, s))
    speed[0, n : 2 * n] = plant.model.input_matrix[:, 0]
    gains = profile.controller.pd.as_array()
    kp = np.column_stack([feedback_effort(gains, e, np.zeros(3)) for e in np.eye(3)])
    kd = np.column_stack([feedback_effort(gains, np.zeros(3), e) for e in np.eye(3)])
    first, rest = np.eye(3)[:, :1], np.diag([0.0, 1.0, 1.0])  # ė = first·(rate) + rest·Δe/h
    uz = -kp @ cm - kd @ (first @ speed + rest @ cm / h)
    ue = -kd @ rest / h
    uw = np.hstack([np.eye(2), kp + kd @ rest / h, kd @ first])
    pick = np.hstack([np.zeros((3, 2)), np.eye(3), np.zeros((3, 1))])
    z0 = np.zeros(s)
    z0[:n] = rigid_positions(
        profile, plant.model.coordinates, float(schedule.q_d[0, 1]), float(schedule.q_d[0, 2])
    )
    return FrozenLoop(
        A=np.block([[phi + gamma @ uz, gamma @ ue], [-cm, np.zeros((3, 3))]]),
        B=np.vstack([gamma @ uw, pick]),
        C=np.hstack([-cm, np.zeros((3, 3))]),
        D=pick,
        x0=np.concatenate([z0, np.zeros(3)]),
        phi=phi,
        gamma=gamma,
    )


def dlsim_errors(loop: FrozenLoop, schedule: Schedule) -> Array:
    """e (N, 3) of the frozen loop by `scipy.signal.dlsim`."""
    h = float(schedule.t[1] - schedule.t[0])
    _, y, _ = scipy.signal.dlsim(
        (loop.A, loop.B, loop.C, loop.D, h), loop.inputs(schedule), x0=loop.x0
    )
    return np.asarray(y)


def control_errors(loop: FrozenLoop, schedule: Schedule) -> Array:
    """e (N, 3) of the frozen loop by python-control's `forced_response`."""
    import control  # type: ignore[import-untyped]

    h = float(schedule.t[1] - schedule.t[0])
    system = control.ss(loop.A, loop.B, loop.C, loop.D, h)
    response = control.forced_response(system, T=schedule.t, U=loop.inputs(schedule).T, X0=loop.x0)
    return np.asarray(response.outputs).T


def linear_step(loop: FrozenLoop) -> Step:
    """The frozen plant as `closed_loop.run`'s step (z⁺ = Φ z + Γ u): the same loop in the
    engine's own controller, to check the frozen loop's matrices."""
    return lambda z, u: np.asarray(loop.phi @ z + loop.gamma @ u)
