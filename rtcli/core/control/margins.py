"""Stability margins of the sampled PD loop: closed-loop poles and the gain margin of each
of the six feedback gains, at one operating point (arm position x, payload).

The loop is the controller of `rtcli.core.control.closed_loop`, linearised about rest:

* every Ts the controller reads the encoders y = [φm, φ, x] (their quantization ignored)
  and the rotation motor's tacho; e = −y (the path does not enter a linear loop's
  stability);
* ė: the rotation motor's from its tacho, the turntable's and the arm's as backward
  differences (e_k − e_k−1) / Ts of their encoder errors;
* u = Kp e + Kd ė with the structure of eqs. 8/15 (`rtcli.core.control.seraji`), held by
  the amplifier from t_k + τ, τ the board's computation delay (0 ≤ τ ≤ Ts, the profile's
  `controller.computation_delay`; `rtcli.core.control.sample_hold`), the previous u over
  [t_k, t_k + τ). τ = 0 is the paper's simulation; τ = Ts a board that writes its output
  at the next tick.
* The plant is the 5-DOF simulation model with its DC motors, linearised at x:
  ż = A z + B u (`rtcli.core.mechanics.plant.linear_part`), sampled exactly,
  as the module's next paragraph says. Coulomb friction (nonlinear) is left out; the
  Coriolis and centrifugal terms vanish at rest; a small deviation does not saturate the
  amplifiers.

Over a sample, z⁺ = Φ z + Γ_prev u_k−1 + Γ_now u_k with Φ = e^{A Ts},
Γ_now = ∫₀^{Ts−τ} e^{As} ds B and Γ_prev = e^{A (Ts−τ)} ∫₀^τ e^{As} ds B. The closed loop
is then w⁺ = Ω w, w = [z, y_φ and y_x at the previous sample (, u_k−1 when τ > 0)]. Its
eigenvalues are the closed-loop poles, each reported by its s-plane equivalent
s = ln(z) / Ts (principal branch: a mode above the Nyquist frequency 1 / (2 Ts) ≈ 71 Hz
shows aliased) as frequency |s| / 2π and damping ratio −Re s / |s|. At rest rotation and
translation decouple, so each pole belongs to one axis.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Matrix, Vector
from rtcli.core.control.parameters import GAIN_ACTUATOR, GAIN_NAMES, GAIN_SIGNAL
from rtcli.core.control.sample_hold import Hold, hold_of
from rtcli.core.errors import InvalidInputError
from rtcli.core.mechanics.modal import lowest_flexible_frequency
from rtcli.core.mechanics.plant import Motors, Plant, exponential_functions, linear_part
from rtcli.core.mechanics.simulation_model import simulation_model
from rtcli.core.profile import Profile

MAX_FACTOR = 1000.0
"""Gain margins are searched up to this factor; beyond it a gain has none."""
MIN_FACTOR = 0.01
"""Lower gain margins are searched down to this factor."""
BRACKET_STEP = 2.0**0.25
"""Ratio between the factors tried while bracketing a margin (fine enough not to step
over a narrow window of stability or instability)."""
MARGIN_TOLERANCE = 1e-3
"""Relative width to which a bracketed margin is bisected."""
TRACKING_STEPS = 50
"""Steps in which the gains grow from 0 while the turntable's mode is followed."""


@dataclass(frozen=True)
class Pole:
    """One closed-loop pole: z (the sampled loop's eigenvalue; a conjugate pair is one
    Pole, Im z ≥ 0), the frequency |s| / 2π (Hz) and damping ratio −Re s / |s| of its
    s-plane equivalent s = ln(z) / Ts, and its axis ('rotation' or 'translation')."""

    z: complex
    frequency: float
    damping: float
    axis: str


@dataclass(frozen=True)
class GainMargin:
    """The margins of one feedback gain, the other five held.

    upper: the smallest factor > 1 by which this gain alone can be multiplied before the
    sampled loop becomes unstable (its largest |eigenvalue| reaches 1); None when the loop
    stays stable up to `MAX_FACTOR`. lower: the largest factor < 1 below which the loop is
    unstable (reducing the gain destabilises it: a conditionally stable loop); None when it
    stays stable down to `MIN_FACTOR`. Both are found by bracketing in steps of
    `BRACKET_STEP` and bisection to `MARGIN_TOLERANCE`; both are None for a gain of 0.
    """

    gain: str
    value: float
    upper: float | None
    lower: float | None


@dataclass(frozen=True)
class SampledLoop:
    """The sampled plant at one operating point, what the closed loop is built from.

    A (s, s) the continuous plant's; phi (s, s) e^{A Ts}; gamma_now, gamma_previous (s, 2)
    what u_k and u_k−1 do over the sample (the module's docstring); outputs (3, s) the
    encoders [φm, φ, x]; tacho (s,) the rotation motor's speed; rotational (s,) True on the
    rotation axis's states; ts the sample time (s); delay the computation delay (s);
    turntable_frequency the undamped frequency of the lowest flexible rotation mode (Hz,
    NaN if none).
    """

    A: Matrix
    phi: Matrix
    gamma_now: Matrix
    gamma_previous: Matrix
    outputs: Matrix
    tacho: Vector
    rotational: NDArray[np.bool_]
    ts: float
    delay: float
    turntable_frequency: float

    @property
    def holds_previous(self) -> bool:
        """Whether u_k−1 acts over part of the sample (a delay): then it is a state."""
        return hold_of(self.delay, self.ts) != Hold.NOW

    def closed_loop(self, gains: Vector) -> Matrix:
        """Ω of w⁺ = Ω w for the six gains (order of `GAIN_NAMES`).

        w = [z, y_φ,k−1, y_x,k−1] (no delay) or [z, y_φ,k−1, y_x,k−1, u_k−1].
        """
        kp, kd = gain_matrices(gains)
        s = self.phi.shape[0]
        differenced = self.outputs[1:]  # φ and x: their rates are backward differences
        # ė = −(rates_z z + rates_p p), p the previous samples of y_φ, y_x
        rates_z = np.vstack([self.tacho, differenced / self.ts])
        rates_p = np.vstack([np.zeros(2), -np.eye(2) / self.ts])
        feedback_z = kp @ self.outputs + kd @ rates_z  # u = −feedback_z z − feedback_p p
        feedback_p = kd @ rates_p
        size = s + 2 + (2 if self.holds_previous else 0)
        omega = np.zeros((size, size))
        omega[s : s + 2, :s] = differenced
        omega[:s, :s] = self.phi - self.gamma_now @ feedback_z
        omega[:s, s : s + 2] = -self.gamma_now @ feedback_p
        if self.holds_previous:
            omega[:s, s + 2 :] = self.gamma_previous
            omega[s + 2 :, :s] = -feedback_z
            omega[s + 2 :, s : s + 2] = -feedback_p
        return omega

    def state_axes(self) -> NDArray[np.bool_]:
        """(size of Ω,) True where a state of the closed loop belongs to the rotation axis."""
        held = [True, False] if self.holds_previous else []
        return np.concatenate([self.rotational, [True, False], held]).astype(bool)


@dataclass(frozen=True)
class LoopAnalysis:
    """The sampled closed loop at one operating point: arm position x (m), payload (kg),
    computation delay (s); its poles, slowest first; the largest |eigenvalue|
    (< 1: stable); the closed-loop pole of the turntable's lowest flexible mode (≈ 18 Hz
    open-loop at mid-stroke, empty; None if the plant has none) and the six gain margins
    (empty for an unstable loop: there is nothing to keep)."""

    x: float
    load: float
    delay: float
    poles: tuple[Pole, ...]
    spectral_radius: float
    turntable_mode: Pole | None
    margins: tuple[GainMargin, ...]

    @property
    def stable(self) -> bool:
        """All poles inside the unit circle."""
        return self.spectral_radius < 1.0


def gain_matrices(gains: Vector) -> tuple[Matrix, Matrix]:
    """Kp, Kd (2, 3) of the six gains in the structure of eqs. 8/15 (`rtcli.core.control.seraji`):
    rows the rotation and the arm motor, columns the errors (rates) of φm, φ, x."""
    kp = np.zeros((2, 3))
    kd = np.zeros((2, 3))
    for value, actuator, column in zip(gains, GAIN_ACTUATOR, GAIN_SIGNAL, strict=True):
        target = kp if column < 3 else kd  # signals [e_φm, e_φ, e_x, ė_φm, ė_φ, ė_x]
        target[int(actuator), int(column) % 3] = value
    return kp, kd


def sampled_loop(plant: Plant, x: float, ts: float, delay: float = 0.0) -> SampledLoop:
    """The plant linearised at rest at arm position x (m), sampled every ts (s), the voltage
    held from the computation delay (s) on."""
    A, B = linear_part(plant, plant.model.matrices(x))
    phi, _, _ = exponential_functions(A, ts)
    hold = hold_of(delay, ts)
    tau = 0.0 if hold == Hold.NOW else (ts if hold == Hold.PREVIOUS else delay)
    gamma_now, gamma_previous = input_maps(A, B, ts, tau)
    n, s = plant.n, plant.state_size
    outputs = np.zeros((3, s))
    outputs[np.arange(3), list(plant.measured)] = 1.0
    tacho = np.zeros(s)
    tacho[n : 2 * n] = plant.model.input_matrix[:, 0]
    rotational_q = plant.model.is_rotational()
    rotational = np.concatenate([rotational_q, rotational_q, [True, False]])
    frequency = lowest_flexible_frequency(plant.model, x, "rotation")
    return SampledLoop(
        A, phi, gamma_now, gamma_previous, outputs, tacho, rotational, ts, delay, frequency
    )


def input_maps(A: Matrix, B: Matrix, ts: float, tau: float) -> tuple[Matrix, Matrix]:
    """(Γ_now, Γ_prev) (s, 2): what u_k (held from τ to Ts) and u_k−1 (held over [0, τ))
    add to z⁺, for a delay τ (s) of 0, Ts or in between."""
    if tau < ts:
        phi_rest, phi1_rest, _ = exponential_functions(A, ts - tau)
        now = phi1_rest @ B
    else:
        phi_rest, now = np.eye(A.shape[0]), np.zeros_like(B)
    if tau <= 0.0:
        return now, np.zeros_like(B)
    _, phi1_first, _ = exponential_functions(A, tau)
    return now, phi_rest @ phi1_first @ B


def loop_at(profile: Profile, x: float, load: float, delay: float | None = None) -> SampledLoop:
    """The profile's simulation model with payload `load` (kg), sampled at x (m), with the
    computation delay (s; None: the profile's)."""
    plant = Plant(simulation_model(profile, load), Motors.of(profile))
    tau = profile.controller.computation_delay if delay is None else delay
    return sampled_loop(plant, x, profile.controller.sample_time, tau)


def spectral_radius(loop: SampledLoop, gains: Vector, axis: str | None = None) -> float:
    """The largest |eigenvalue| of the closed loop (< 1: stable); of one axis's loop alone
    ("rotation" or "translation": at rest the two decouple), if given."""
    omega = loop.closed_loop(gains)
    if axis is not None:
        states = loop.state_axes() == (axis == "rotation")
        omega = omega[np.ix_(states, states)]
    return float(np.abs(np.linalg.eigvals(omega)).max())


def gain_margin(
    loop: SampledLoop,
    gains: Vector,
    index: int,
    highest: float = MAX_FACTOR,
    lowest: float = MIN_FACTOR,
    axis: str | None = None,
) -> GainMargin:
    """The upper and lower margins (see `GainMargin`) of gain `index` of a stable loop,
    searched over the factors [lowest, highest]; of its axis's loop alone, if `axis`."""

    def stable(factor: float) -> bool:
        scaled = gains.copy()
        scaled[index] *= factor
        return spectral_radius(loop, scaled, axis) < 1.0

    name, value = GAIN_NAMES[index], float(gains[index])
    if value == 0.0:
        return GainMargin(name, value, None, None)
    return GainMargin(
        name,
        value,
        _first_unstable(stable, BRACKET_STEP, highest),
        _first_unstable(stable, 1.0 / BRACKET_STEP, lowest),
    )


def _first_unstable(stable: Callable[[float], bool], step: float, limit: float) -> float | None:
    """Walking from factor 1 (stable) by `step` towards `limit` (the limit itself tried
    last): the factor where the loop first becomes unstable, bisected (geometrically) to
    `MARGIN_TOLERANCE`; None if it stays stable."""
    inside = 1.0
    while True:
        outside = inside * step
        beyond = outside >= limit if step > 1.0 else outside <= limit
        if beyond:
            outside = limit
        if not stable(outside):
            break
        if beyond:
            return None
        inside = outside
    while abs(math.log(outside / inside)) > MARGIN_TOLERANCE:
        middle = math.sqrt(inside * outside)
        if stable(middle):
            inside = middle
        else:
            outside = middle
    return outside


def poles_of(loop: SampledLoop, gains: Vector) -> list[Pole]:
    """The closed-loop poles, one per conjugate pair, slowest first."""
    eigenvalues, vectors = np.linalg.eig(loop.closed_loop(gains))
    rotation_states = loop.state_axes()
    poles = []
    for k, z in enumerate(eigenvalues):
        if z.imag < 0.0:
            continue
        weight = np.abs(vectors[:, k]) ** 2
        rotation = weight[rotation_states].sum() >= 0.5 * weight.sum()
        poles.append(pole_at(complex(z), loop.ts, "rotation" if rotation else "translation"))
    return sorted(poles, key=lambda p: (p.frequency, p.damping))


def pole_at(z: complex, ts: float, axis: str) -> Pole:
    """The Pole of an eigenvalue z of a loop sampled every ts (s); z = 0 (a pole that
    settles in one sample) has an infinite frequency."""
    if z == 0:
        return Pole(z, math.inf, 1.0, axis)
    s = complex(np.log(z)) / ts
    magnitude = abs(s)
    damping = -s.real / magnitude if magnitude > 0.0 else 1.0
    return Pole(z, magnitude / (2.0 * math.pi), damping, axis)


def turntable_mode(loop: SampledLoop, gains: Vector) -> Pole | None:
    """Where the PD puts the turntable's lowest flexible mode: its sampled open-loop pole,
    followed as the gains grow from 0 to `gains` in `TRACKING_STEPS` (the nearest
    eigenvalue at each step). None if the plant has no flexible rotation mode."""
    if not math.isfinite(loop.turntable_frequency):
        return None
    axis = loop.rotational
    open_loop = np.linalg.eigvals(loop.A[np.ix_(axis, axis)])
    mode = open_loop[np.argmin(np.abs(open_loop - 2j * math.pi * loop.turntable_frequency))]
    z = complex(np.exp(mode * loop.ts))
    for fraction in np.linspace(0.0, 1.0, TRACKING_STEPS + 1):
        eigenvalues = np.linalg.eigvals(loop.closed_loop(fraction * gains))
        z = complex(eigenvalues[np.argmin(np.abs(eigenvalues - z))])
    return pole_at(z.conjugate() if z.imag < 0.0 else z, loop.ts, "rotation")


def operating_points(
    profile: Profile, positions: Sequence[float] = (), loads: Sequence[float] = ()
) -> tuple[tuple[float, float], ...]:
    """(x, load) of every load (kg) at every arm position (m). By default both stroke ends,
    empty and at the maximum load: where a PD is judged."""
    arm = profile.arm
    xs = tuple(positions) or (arm.stroke_min, arm.stroke_max)
    return tuple((x, load) for load in (tuple(loads) or (0.0, arm.max_load)) for x in xs)


def check_operating_point(profile: Profile, x: float, load: float) -> None:
    """Refuse an arm position outside the stroke or a load beyond the arm's rating."""
    arm = profile.arm
    if not 0.0 <= load <= arm.max_load:
        raise InvalidInputError(
            f"--load {load:g} kg: expected 0 to {arm.max_load:g} kg (the arm's maximum load)"
        )
    if not arm.stroke_min <= x <= arm.stroke_max:
        raise InvalidInputError(
            f"--x {x:g} m: outside the stroke [{arm.stroke_min:g}, {arm.stroke_max:g}] m"
        )


def check_delay(profile: Profile, delay: float) -> None:
    """Refuse a computation delay outside 0 … the sample time."""
    ts = profile.controller.sample_time
    if not 0.0 <= delay <= ts:
        raise InvalidInputError(
            f"--computation-delay {delay:g} s: expected 0 to the sample time, {ts:g} s"
        )


def analyse(
    profile: Profile,
    x: float,
    load: float,
    delay: float | None = None,
    gains: Vector | None = None,
) -> LoopAnalysis:
    """The sampled loop of the profile's PD (or of `gains`, order of `GAIN_NAMES`) on its
    simulation model with payload `load` (kg) at arm position x (m), with the computation
    delay (s; None: the profile's)."""
    check_operating_point(profile, x, load)
    tau = profile.controller.computation_delay if delay is None else delay
    check_delay(profile, tau)
    k = profile.controller.pd.as_array() if gains is None else np.asarray(gains, dtype=float)
    loop = loop_at(profile, x, load, tau)
    radius = spectral_radius(loop, k)
    margins = tuple(gain_margin(loop, k, i) for i in range(len(GAIN_NAMES))) if radius < 1.0 else ()
    return LoopAnalysis(
        x, load, tau, tuple(poles_of(loop, k)), radius, turntable_mode(loop, k), margins
    )
