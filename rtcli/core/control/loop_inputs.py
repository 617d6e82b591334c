"""Everything a replay's loop takes, in one bundle that the Python loop
(`rtcli.core.control.closed_loop`) and the compiled one (`compiled_loop`) both read."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from rtcli.core.arrays import Array, Vector
from rtcli.core.control.parameters import (
    FEEDBACK_GAINS,
    MODEL_COUNT,
    PARAMETER_COUNT,
    PATH_PARAMETERS,
)
from rtcli.core.control.regressors import PathRegressors
from rtcli.core.control.run_result import Bounds
from rtcli.core.control.sample_hold import Hold, hold_of, lead_of
from rtcli.core.control.schedule import Schedule
from rtcli.core.control.sensors import Sensors
from rtcli.core.control.seraji import AdaptationLaw
from rtcli.core.mechanics.plant import Plant

Indices = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class LoopInputs:
    """One replay's loop: the plant, the schedule it replays, the model parameters'
    regressors along it (None without `law`: then no model parameter moves), the state it
    starts from (s,), the sensors with the tacho noise drawn for every sample (N,) rad/s,
    the bounds beyond which it has diverged, the adaptation law (None: fixed gains),
    whether the stored voltages are fed forward, and the board's computation delay (s,
    `rtcli.core.control.sample_hold`); law_offsets (e, ė: (N, 3) each) are added to the
    errors the law reads, not to those the PD acts on (off-line learning,
    `rtcli.core.ros2_control.learning`; the Python loop only)."""

    plant: Plant
    schedule: Schedule
    regressors: PathRegressors | None
    initial_state: Vector
    sensors: Sensors
    tacho_noise: Array
    bounds: Bounds
    law: AdaptationLaw | None
    feedforward: bool = True
    delay: float = 0.0
    law_offsets: tuple[Array, Array] | None = None

    @cached_property
    def adapted(self) -> Indices:
        """(A,) the parameters the law adapts, in θ's order (none without a law)."""
        if self.law is None:
            return np.zeros(0, dtype=np.int64)
        return np.flatnonzero(self.law.adapted).astype(np.int64)

    @cached_property
    def moving(self) -> Indices:
        """The adapted model parameters: those that move the feedforward."""
        return self.adapted[self.adapted < MODEL_COUNT]

    @cached_property
    def path_moving(self) -> Indices:
        """The columns of `PathRegressors.windup` whose parameters the law adapts: those
        that move the desired motor path (in `PATH_PARAMETERS` order)."""
        moving = set(self.moving.tolist())
        columns = [w for w, p in enumerate(PATH_PARAMETERS) if p in moving]
        return np.array(columns, dtype=np.int64)

    @property
    def sample_time(self) -> float:
        """Ts, s."""
        return self.schedule.sample_time

    @property
    def hold(self) -> Hold:
        """How the voltage computed at t_k acts, for the computation delay."""
        return hold_of(self.delay, self.sample_time)

    @property
    def lead(self) -> float:
        """τ / Ts: how far ahead the board reads its table."""
        return lead_of(self.delay, self.sample_time)

    @cached_property
    def leakage(self) -> Vector:
        """σ (P,): the law's leakage of each parameter, 1/s (0 without a law)."""
        rates = np.zeros(PARAMETER_COUNT)
        if self.law is not None:
            rates[:] = self.law.leakage
            rates[FEEDBACK_GAINS] = self.law.gain_leakage
        return rates
