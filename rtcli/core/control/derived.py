"""Figures derived from a profile: ratios, the turntable inertia over stroke and load,
the lowest eigenfrequencies of the models, and the control model's parameters."""

from __future__ import annotations

import dataclasses
from typing import Any

from rtcli.core.control.computed_torque import control_model, model_parameters
from rtcli.core.control.parameters import MODEL_PARAMETERS, PARAMETER_NAMES
from rtcli.core.mechanics.modal import lowest_flexible_frequency
from rtcli.core.mechanics.plant import Motors
from rtcli.core.mechanics.robot_model import MechanicalModel, extended_model, turntable_inertia
from rtcli.core.mechanics.simulation_model import simulation_model
from rtcli.core.profile import Profile

MODEL_NAMES = ("extended", "simulation", "control")


def model_of(profile: Profile, name: str, load: float = 0.0) -> MechanicalModel:
    """The named model (extended, simulation or control) with payload `load`."""
    if name == "extended":
        return extended_model(profile, load)
    if name == "simulation":
        return simulation_model(profile, load)
    if name == "control":
        return control_model(profile, load)
    raise ValueError(f"unknown model {name!r}")


def stroke_points(profile: Profile) -> tuple[float, float, float]:
    """Stroke start, mid-stroke x = 0, stroke end, m."""
    return (profile.arm.stroke_min, 0.0, profile.arm.stroke_max)


def derived_figures(profile: Profile) -> dict[str, Any]:
    """A JSON-ready summary: parameters, ratios, J2 range, eigenfrequencies (Hz)."""
    loads = (0.0, profile.arm.max_load)
    xs = stroke_points(profile)
    j2 = {
        f"{load:g} kg": {f"x={x:+.3f}": turntable_inertia(profile, x, load) for x in xs}
        for load in loads
    }
    frequencies: dict[str, Any] = {}
    for load in loads:
        ext = extended_model(profile, load)
        frequencies[f"{load:g} kg"] = {
            f"x={x:+.3f}": {
                "rotation": lowest_flexible_frequency(ext, x, "rotation"),
                "translation": lowest_flexible_frequency(ext, x, "translation"),
            }
            for x in xs
        }
    theta = model_parameters(control_model(profile), Motors.of(profile), 0.0, 1.0)
    names = PARAMETER_NAMES[MODEL_PARAMETERS]
    return {
        "name": profile.name,
        "parameters": dataclasses.asdict(profile),
        "derived": {
            "gear_ratio": profile.rotation.gear_ratio,
            "spindle_ratio": profile.translation.spindle.ratio,
            "sample_time": profile.controller.sample_time,
            "turntable_inertia": j2,
            "lowest_eigenfrequencies_extended": frequencies,
            "control_model_parameters": dict(
                zip(names, (float(v) for v in theta[MODEL_PARAMETERS]), strict=True)
            ),
        },
    }
