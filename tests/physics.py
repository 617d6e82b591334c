"""Shared builders for the physics tests: the default profile and its variants."""

from __future__ import annotations

import dataclasses
from functools import cache

from rtcli.core.profile import Profile
from rtcli.core.robot_model import MechanicalModel, ModelMatrices
from rtcli.io.profile_yaml import load_profile


@cache
def default_profile() -> Profile:
    """The robot of the paper (profiles/rt-robot.yaml)."""
    return load_profile().profile


def without_coulomb(profile: Profile) -> Profile:
    """The same robot with every Coulomb friction set to zero."""
    rot, tr = profile.rotation, profile.translation
    return dataclasses.replace(
        profile,
        rotation=dataclasses.replace(
            rot,
            motor=dataclasses.replace(rot.motor, coulomb_friction=0.0),
            table_coulomb_friction=0.0,
        ),
        translation=dataclasses.replace(
            tr,
            motor=dataclasses.replace(tr.motor, coulomb_friction=0.0),
            guide_coulomb_friction=0.0,
        ),
    )


def conservative(model: MechanicalModel) -> MechanicalModel:
    """The model with no damping and no friction: only inertia, springs and couplings."""

    def matrices(x: float) -> ModelMatrices:
        m = model.matrices(x)
        return dataclasses.replace(m, damping=0.0 * m.damping)

    return dataclasses.replace(
        model, matrices=matrices, friction_levels=0.0 * model.friction_levels
    )
