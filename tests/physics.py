"""Shared builders for the physics tests: the default profile and its variants."""

from __future__ import annotations

import dataclasses
from functools import cache

from rtcli.core.control.model_error import ModelError
from rtcli.core.control.schedule import Schedule
from rtcli.core.mechanics.robot_model import MechanicalModel, ModelMatrices
from rtcli.core.paths.trajectory import Trajectory
from rtcli.core.profile import Profile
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


def path_of(spec_text: str, profile: Profile | None = None) -> Trajectory:
    """A trajectory from skew-sine spec text, within the profile's limits."""
    from rtcli.core.paths.skew_sine import sample
    from rtcli.io.trajectory_spec import path_from_text

    return sample(path_from_text(spec_text, "<test spec>", profile or default_profile()).path)


@cache
def shipped_path(name: str) -> Trajectory:
    """A trajectory of trajectories/ (skew-sine.yaml, four-waves.yaml)."""
    from rtcli.core.paths.skew_sine import sample
    from rtcli.io.profile_yaml import shipped_file
    from rtcli.io.trajectory_spec import load_skew_sine

    return sample(load_skew_sine(shipped_file("trajectories", name), default_profile()).path)


def schedule_for(
    trajectory: Trajectory,
    profile: Profile | None = None,
    model_error: float | ModelError = 0.0,
    model_load: float = 0.0,
) -> Schedule:
    """The controller's table for a path: computed torque and the profile's PD gains."""
    from rtcli.core.control.computed_torque import computed_torque
    from rtcli.core.control.model_error import ModelError
    from rtcli.core.control.replay import initial_parameters

    p = profile or default_profile()
    error = model_error if isinstance(model_error, ModelError) else ModelError.uniform(model_error)
    ff = computed_torque(p, trajectory, model_load, error)
    return Schedule(ff.t, ff.q_d, ff.dq_d, ff.ddq_d, ff.voltage, initial_parameters(p, ff), error)


def with_adaptation(profile: Profile, **changes: object) -> Profile:
    """The profile with some adaptation settings (fields of `Adaptation`) changed."""
    adaptation = dataclasses.replace(profile.controller.adaptation, **changes)  # type: ignore[arg-type]
    return dataclasses.replace(
        profile, controller=dataclasses.replace(profile.controller, adaptation=adaptation)
    )


def with_feedback_gains(schedule: Schedule, **gains: float) -> Schedule:
    """The schedule with some PD gains (names of PARAMETER_NAMES) replaced."""
    from rtcli.core.control.parameters import PARAMETER_NAMES

    theta = schedule.parameters.copy()
    for name, value in gains.items():
        theta[PARAMETER_NAMES.index(name)] = value
    return dataclasses.replace(schedule, parameters=theta)
