"""What the controller replays: the desired path, the stored voltages and the parameters
they were computed with (`Schedule`), and the table the next replay starts from."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rtcli.core.arrays import Array, Vector
from rtcli.core.control.model_error import EXACT, ModelError
from rtcli.core.control.parameters import MODEL_PARAMETERS, PATH_PARAMETERS
from rtcli.core.control.regressors import PathRegressors
from rtcli.core.paths.trajectory import zero_order_hold_average


@dataclass(frozen=True, eq=False)
class Schedule:
    """What the controller replays, at the sample times t (N,): desired states (N, 3) of
    [φm, φ, x], the stored voltages (N, 2), the parameters θ_stored (P,) they were
    computed with, and the error of the control model they came from (`--model-error`,
    `ModelError`: the windup the controller expects is the model's). Compared and
    hashed by identity (its regressors are cached per schedule); never change its arrays
    in place."""

    t: Array
    q_d: Array
    dq_d: Array
    ddq_d: Array
    u_stored: Array
    parameters: Array
    model_error: ModelError = EXACT

    @property
    def samples(self) -> int:
        """N."""
        return int(self.t.shape[0])

    @property
    def sample_time(self) -> float:
        """Ts, s (1 for a schedule of one sample)."""
        return float(self.t[1] - self.t[0]) if self.samples > 1 else 1.0

    def head(self, samples: int) -> Schedule:
        """The first `samples` of the schedule (a shorter path, for studies)."""
        cut = slice(0, samples)
        return replace(
            self,
            t=self.t[cut],
            q_d=self.q_d[cut],
            dq_d=self.dq_d[cut],
            ddq_d=self.ddq_d[cut],
            u_stored=self.u_stored[cut],
        )

    def adapted(self, regressors: PathRegressors | None, theta: Vector) -> Schedule:
        """The table the next replay starts from: the model part of θ (P,) folded into the
        stored voltages and the desired motor path, θ its parameters (`regressors` may be
        None if the model part is θ_stored's)."""
        delta = (theta - self.parameters)[MODEL_PARAMETERS]
        if not delta.any():
            return replace(self, parameters=theta)
        if regressors is None:
            raise ValueError("the model parameters changed: their regressors are needed")
        q_d, dq_d, ddq_d = self.q_d.copy(), self.dq_d.copy(), self.ddq_d.copy()
        path = delta[list(PATH_PARAMETERS)]
        q_d[:, 0] += regressors.windup @ path
        dq_d[:, 0] += regressors.windup_rate @ path
        ddq_d[:, 0] += regressors.windup_acceleration @ path
        moved = np.flatnonzero(delta)  # the held regressors of these only: (N, moved, 2)
        held = zero_order_hold_average(regressors.voltage[:, moved])
        u = self.u_stored + np.einsum("kpa,p->ka", held, delta[moved])
        return replace(self, q_d=q_d, dq_d=dq_d, ddq_d=ddq_d, u_stored=u, parameters=theta)
