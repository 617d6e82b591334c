"""The robot's models as `rtcli profile show`, `rtcli model modes` and `rtcli model margins`
show them: a profile's derived figures, the eigenfrequencies of a model, the stability
margins of the sampled PD loop."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rtcli.api.inputs import ProfileLike, load_profile
from rtcli.core.control.derived import MODEL_NAMES, derived_figures, model_of, stroke_points
from rtcli.core.control.margins import (
    MARGIN_TOLERANCE,
    MAX_FACTOR,
    MIN_FACTOR,
    LoopAnalysis,
    Pole,
    analyse,
    check_delay,
    check_operating_point,
    operating_points,
)
from rtcli.core.control.parameters import GAIN_NAMES
from rtcli.core.errors import InvalidInputError
from rtcli.core.mechanics.modal import lowest_flexible
from rtcli.core.mechanics.modal import modes as modes_at
from rtcli.core.quantity import field_unit


def profile_figures(profile: ProfileLike = None) -> dict[str, Any]:
    """A profile's derived figures (`rtcli profile show --json`): its source and digest,
    the transmissions, the turntable inertia J2(x) over stroke and load (kg m²), the
    extended model's lowest eigenfrequencies (Hz), the control model's parameters.

    Example: ``rtcli.profile_figures()["digest"]`` → 'sha256:…'
    """
    loaded = load_profile(profile)
    return {"source": loaded.source, "digest": loaded.digest, **derived_figures(loaded.profile)}


@dataclass(frozen=True)
class Modes:
    """The undamped modes of a model at arm positions: `model` (its name), `dof`,
    `coordinates`, `load` (kg) and per position (`positions`) its x (m), the lowest
    flexible frequency per axis (Hz, None where the model has none) and every mode's
    frequency (Hz), axis, whether it is rigid, and shape (by coordinate)."""

    model: str
    dof: int
    coordinates: tuple[str, ...]
    load: float
    positions: tuple[dict[str, Any], ...]

    @property
    def document(self) -> dict[str, Any]:
        """The JSON document of `rtcli model modes --json`."""
        return {
            "model": self.model,
            "load": self.load,
            "coordinates": list(self.coordinates),
            "positions": list(self.positions),
        }


def modes(
    model: str = "extended",
    *,
    x: Sequence[float] = (),
    load: float = 0.0,
    profile: ProfileLike = None,
) -> Modes:
    """The undamped eigenfrequencies and mode shapes of a model (extended: 11 DOF,
    simulation: 5, control: 3) with payload `load` (kg) at arm positions `x` (m; default:
    the stroke's start, 0 and its end).

    Example: ``rtcli.modes("simulation", load=50).positions[0]["lowest_rotation_hz"]``
    """
    if model not in MODEL_NAMES:
        raise InvalidInputError(f"--model {model!r}: expected one of {', '.join(MODEL_NAMES)}")
    p = load_profile(profile).profile
    positions = tuple(x) or stroke_points(p)
    for xi in positions:
        check_operating_point(p, xi, load)
    m = model_of(p, model, load)
    rows = []
    for xi in positions:
        found = modes_at(m, xi)
        lowest = {a: lowest_flexible(found, a) for a in ("rotation", "translation")}
        rows.append(
            {
                "x": xi,
                **{f"lowest_{a}_hz": None if math.isnan(f) else f for a, f in lowest.items()},
                "modes": [
                    {
                        "frequency": md.frequency,
                        "axis": md.axis,
                        "rigid": md.rigid,
                        "shape": dict(zip(m.coordinates, md.shape.tolist(), strict=True)),
                    }
                    for md in found
                ],
            }
        )
    return Modes(m.name, m.dof, m.coordinates, load, tuple(rows))


@dataclass(frozen=True)
class Margins:
    """The sampled PD loop's stability at operating points (`analyses`, one per (x, load):
    poles, spectral radius, the turntable's mode, each gain's margins) on a profile
    (`profile`: its name; `sample_time` s, `computation_delay` s, `gains` the PD's by
    `GAIN_NAMES`), and the same points without the delay (`without_delay`, the paper's
    simulation; None when the delay is 0 already)."""

    profile: str
    sample_time: float
    computation_delay: float
    gains: dict[str, float]
    units: dict[str, str]
    analyses: tuple[LoopAnalysis, ...]
    without_delay: tuple[LoopAnalysis, ...] | None

    @property
    def document(self) -> dict[str, Any]:
        """The JSON document of `rtcli model margins --json` (schema rtcli.margins/2): the
        computation delay (s) the `points` are at; per operating point, per gain its
        `gain_margin` (null: none up to `margin_search.highest`, or the loop is unstable as
        it stands) and `lower_gain_margin` (null: reducing it down to `lowest` never
        destabilises the loop), the poles and the turntable's mode; `without_delay`: the
        same points with no computation delay (null when the delay is 0)."""
        return {
            "schema": "rtcli.margins/2",
            "profile": self.profile,
            "model": "simulation",
            "sample_time": self.sample_time,
            "computation_delay": self.computation_delay,
            "gains": dict(self.gains),
            "units": dict(self.units),
            "margin_search": {
                "highest": MAX_FACTOR,
                "lowest": MIN_FACTOR,
                "tolerance": MARGIN_TOLERANCE,
            },
            "points": [_point_document(a) for a in self.analyses],
            "without_delay": None
            if self.without_delay is None
            else {
                "computation_delay": 0.0,
                "points": [_point_document(a) for a in self.without_delay],
            },
        }


def margins(
    *,
    load: Sequence[float] = (),
    x: Sequence[float] = (),
    computation_delay: float | None = None,
    profile: ProfileLike = None,
) -> Margins:
    """The stability margins of the profile's sampled PD loop (7 ms, the voltage held from
    the computation delay on) on the simulation model, linearised at rest at every arm
    position `x` (m; default: both stroke ends) and payload `load` (kg; default: 0 and the
    arm's maximum), at the computation delay (s; None: the profile's) and without one.

    Example: ``rtcli.margins(load=[50]).analyses[0].spectral_radius`` → below 1: stable
    """
    p = load_profile(profile).profile
    points = operating_points(p, x, load)
    for xi, li in points:
        check_operating_point(p, xi, li)
    delay = p.controller.computation_delay if computation_delay is None else computation_delay
    check_delay(p, delay)
    pd = p.controller.pd
    return Margins(
        p.name,
        p.controller.sample_time,
        delay,
        dict(zip(GAIN_NAMES, (float(v) for v in pd.as_array()), strict=True)),
        {f.name: field_unit(f) for f in dataclasses.fields(pd)},
        tuple(analyse(p, xi, li, delay) for xi, li in points),
        None if delay == 0.0 else tuple(analyse(p, xi, li, 0.0) for xi, li in points),
    )


def _finite(value: float | None) -> float | None:
    """value, or None for a missing or non-finite one (JSON has no infinity)."""
    return value if value is not None and math.isfinite(value) else None


def _pole_document(p: Pole) -> dict[str, Any]:
    return {"frequency": _finite(p.frequency), "damping": p.damping, "axis": p.axis,
            "magnitude": abs(p.z)}  # fmt: skip


def _point_document(a: LoopAnalysis) -> dict[str, Any]:
    found = {m.gain: m for m in a.margins}
    loops = {
        gain: {
            "gain_margin": None if gain not in found else found[gain].upper,
            "lower_gain_margin": None if gain not in found else found[gain].lower,
        }
        for gain in GAIN_NAMES
    }
    return {
        "x": a.x,
        "load": a.load,
        "stable": a.stable,
        "spectral_radius": a.spectral_radius,
        "turntable_mode": None if a.turntable_mode is None else _pole_document(a.turntable_mode),
        "loops": loops,
        "poles": [_pole_document(p) for p in a.poles],
    }
