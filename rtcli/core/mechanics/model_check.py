"""The check of a profile that needs its models: values each in range can still make
models no simulation can solve. Apart from `rtcli.core.profile`, whose types the models
are built from (the models import the profile, not the other way round)."""

from __future__ import annotations

import numpy as np

from rtcli.core.limits import MAX_MASS_CONDITION
from rtcli.core.mechanics.robot_model import extended_model
from rtcli.core.mechanics.simulation_model import simulation_model
from rtcli.core.profile import Profile, profile_problems


def all_problems(profile: Profile) -> list[tuple[str, str]]:
    """Every problem of a profile as (key path, message): the cross-field checks of
    `profile_problems`, then, when they pass, `model_problems`."""
    return profile_problems(profile) or model_problems(profile)


def model_problems(profile: Profile) -> list[tuple[str, str]]:
    """A profile whose values are each in range but whose models cannot be simulated: a mass
    matrix that is not finite, not positive definite or too ill-conditioned to solve (e.g. a
    moving mass of 1e308 kg), on either plant, at both stroke ends, without and with the
    maximum load."""
    arm = profile.arm
    with np.errstate(all="ignore"):
        for build in (simulation_model, extended_model):
            for load in (0.0, arm.max_load):
                model = build(profile, load)
                for x in (arm.stroke_min, arm.stroke_max):
                    m = model.matrices(x)
                    matrices = (m.mass, m.damping, m.stiffness, m.mass_dx, m.stiffness_dx)
                    if not all(np.all(np.isfinite(a)) for a in matrices):
                        why = "has non-finite entries"
                    else:
                        eig = np.linalg.eigvalsh(m.mass)
                        if eig[0] <= 0.0:
                            why = "is not positive definite"
                        elif eig[-1] / eig[0] > MAX_MASS_CONDITION:
                            why = (
                                f"has a condition number of {eig[-1] / eig[0]:.2g}, beyond "
                                f"MAX_MASS_CONDITION = {MAX_MASS_CONDITION:.0e}"
                            )
                        else:
                            continue
                    where = f"at x = {x:g} m with {load:g} kg"
                    return [
                        (
                            "",
                            f"the {model.name} model's mass matrix {why} {where}: no simulation "
                            "can solve it; check the masses, inertias and stiffnesses",
                        )
                    ]
    return []
