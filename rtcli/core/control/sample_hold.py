"""How the voltage the board computes acts on the plant: the computation delay.

The board reads its sensors at t_k and needs τ (`controller.computation_delay`, 0 ≤ τ ≤ Ts)
to compute the voltage u_k, which the amplifier then holds from t_k + τ to t_k+1 + τ; over
[t_k, t_k + τ) the previous u_k−1 still acts. The board knows its delay: it reads its
stored voltage table τ ahead (`lookahead`), so that the feedforward acts when the path
needs it; the feedback, which answers what the encoders read at t_k, cannot. τ = 0 is
the paper's simulation (u_k over the whole sample), τ = Ts a board that writes its output
at the next sample's tick. The plant is integrated across the sample in (at most) two
parts, each by ETD2 with its own step tables.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

from rtcli.core.arrays import Vector
from rtcli.core.mechanics.plant import (
    TIGHT,
    Plant,
    SolveIvp,
    StepTables,
    etd2_step,
    reference_step,
    step_tables,
)

DELAY_TOLERANCE = 1e-9
"""A delay within this fraction of the sample time of 0 or of Ts counts as 0 or Ts."""


class Hold(IntEnum):
    """How u_k acts (`_loop.c`'s ``HOLD_*``): over [t_k, t_k+1) (no delay), over
    [t_k+1, t_k+2) (a whole sample's delay), or from t_k + τ (the previous one before)."""

    NOW = 0
    PREVIOUS = 1
    SPLIT = 2


def hold_of(delay: float, ts: float) -> Hold:
    """The hold of a computation delay (s) at sample time ts (s)."""
    if delay <= DELAY_TOLERANCE * ts:
        return Hold.NOW
    if delay >= (1.0 - DELAY_TOLERANCE) * ts:
        return Hold.PREVIOUS
    return Hold.SPLIT


@dataclass(frozen=True, eq=False)
class HeldSteps:
    """The plant's step tables for one sample with the delay: `first` over [t_k, t_k + h)
    with h = Ts (NOW, PREVIOUS) or τ (SPLIT), `second` over the rest (SPLIT only); lead
    τ / Ts, how far ahead the board reads its table."""

    hold: Hold
    first: StepTables
    second: StepTables | None
    lead: float


@functools.lru_cache(maxsize=64)
def held_steps(plant: Plant, x_min: float, x_max: float, ts: float, delay: float) -> HeldSteps:
    """The tables over [x_min, x_max] (m) for sample time ts and computation delay (s);
    cached, so that the replays of one plant and path share one object (and the compiled
    loop its plant struct)."""
    hold = hold_of(delay, ts)
    lead = lead_of(delay, ts)
    if hold != Hold.SPLIT:
        return HeldSteps(hold, step_tables(plant, x_min, x_max, ts), None, lead)
    first = step_tables(plant, x_min, x_max, delay)
    return HeldSteps(hold, first, step_tables(plant, x_min, x_max, ts - delay), lead)


def lead_of(delay: float, ts: float) -> float:
    """τ / Ts: 0 and 1 exactly for the holds NOW and PREVIOUS."""
    hold = hold_of(delay, ts)
    return 0.0 if hold == Hold.NOW else (1.0 if hold == Hold.PREVIOUS else delay / ts)


def lookahead(hold: Hold, lead: float, now: float, then: float) -> float:
    """`_loop.c`'s `ahead`: what a table holds for the sample the voltage computed at t_k
    acts in, from its rows k (`now`) and k + 1 (`then`, the last row past the end)."""
    if hold == Hold.NOW:
        return now
    if hold == Hold.PREVIOUS:
        return then
    return (1.0 - lead) * now + lead * then


SampleStep = Callable[[Vector, Vector, Vector], Vector]
"""Advance the plant's state across one sample: (z, u_k−1, u_k) → z⁺."""


def exponential_sample(plant: Plant, steps: HeldSteps) -> SampleStep:
    """The sample step of the exponential integrator (`etd2_step`), as `_loop.c` steps."""

    def step(z: Vector, previous: Vector, u: Vector) -> Vector:
        if steps.hold == Hold.NOW:
            return etd2_step(plant, steps.first, z, u)
        z = etd2_step(plant, steps.first, z, previous)
        if steps.second is not None:
            z = etd2_step(plant, steps.second, z, u)
        return z

    return step


def reference_sample(
    plant: Plant, ts: float, delay: float, setting: SolveIvp = TIGHT
) -> SampleStep:
    """The sample step of solve_ivp restarted at every sample (and at the delay): slow,
    the accuracy reference of `exponential_sample`."""
    hold = hold_of(delay, ts)
    whole = reference_step(plant, ts, setting)
    if hold == Hold.NOW:
        return lambda z, _previous, u: whole(z, u)
    if hold == Hold.PREVIOUS:
        return lambda z, previous, _u: whole(z, previous)
    before, after = (
        reference_step(plant, delay, setting),
        reference_step(plant, ts - delay, setting),
    )
    return lambda z, previous, u: after(before(z, previous), u)
