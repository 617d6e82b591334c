"""The 5-DOF simulation model (R3 T2) of the paper's simulations (§4.1).

Masters: the rotation motor φ0, the last gear shaft φ7 and the turntable γ; the arm
motor ψ0 and the carriage x. It keeps the extended model's lowest rotational and
translational modes (and the second rotational one within a few per cent), so it is the
"robot" of the paper's simulation runs; `rtcli replay --plant extended` uses all 11 DOF.
"""

from __future__ import annotations

import functools

from rtcli.core.mechanics.guyan import reduce_model
from rtcli.core.mechanics.robot_model import MechanicalModel, extended_model
from rtcli.core.profile import Profile

SIMULATION_MASTERS: tuple[str, ...] = ("phi0", "phi7", "gamma", "psi0", "x")


@functools.lru_cache(maxsize=32)
def simulation_model(profile: Profile, load: float = 0.0) -> MechanicalModel:
    """The extended model with payload `load` (kg) condensed onto the five masters (built
    once per profile and load)."""
    return reduce_model(extended_model(profile, load), SIMULATION_MASTERS, "simulation")
