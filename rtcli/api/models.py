"""The robot's models as `rtcli profile show`, `rtcli model modes` and `rtcli model margins`
show them: a profile's derived figures, the eigenfrequencies of a model, the stability
margins of the sampled PD loop."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rtcli.api import arguments
from rtcli.api.display import Shown
from rtcli.api.inputs import ProfileLike, profile_of
from rtcli.core.control.derived import MODEL_NAMES, derived_figures, model_of, stroke_points
from rtcli.core.control.margins import (
    MARGIN_TOLERANCE,
    MAX_FACTOR,
    MIN_FACTOR,
    LoopAnalysis,
    Pole,
    analyse,
    operating_points,
)
from rtcli.core.control.parameters import GAIN_NAMES
from rtcli.core.errors import ArgumentError
from rtcli.core.mechanics.modal import lowest_flexible
from rtcli.core.mechanics.modal import modes as modes_at
from rtcli.core.profile import Profile
from rtcli.core.quantity import field_unit


def profile_figures(profile: ProfileLike = None) -> dict[str, Any]:
    """A profile's derived figures (`rtcli profile show --json`): its source and digest,
    the transmissions, the turntable inertia J2(x) over stroke and load (kg m²), the
    extended model's lowest eigenfrequencies (Hz), the control model's parameters.

    Example: ``rtcli.profile_figures()["digest"]`` → 'sha256:…'
    """
    loaded = profile_of(profile)
    return {"source": loaded.source, "digest": loaded.digest, **derived_figures(loaded.profile)}


def _span(values: Sequence[float | None], unit: str = "Hz") -> str:
    """'6.3–15.9 Hz' of several figures, '18.2 Hz' of one; '-' of none."""
    found = [v for v in values if v is not None]
    if not found:
        return "-"
    lo, hi = min(found), max(found)
    return f"{lo:.3g} {unit}" if f"{lo:.3g}" == f"{hi:.3g}" else f"{lo:.3g}–{hi:.3g} {unit}"


def check_points(profile: Profile, x: Sequence[float], loads: Sequence[float]) -> None:
    """Every arm position within the stroke, every load within the arm's rating."""
    arm = profile.arm
    for load in loads:
        arguments.check_load(profile, load)
    for xi in x:
        if not arm.stroke_min <= xi <= arm.stroke_max:
            raise ArgumentError(
                "x", xi, f"outside the stroke [{arm.stroke_min:g}, {arm.stroke_max:g}] m", unit="m"
            )


@dataclass(frozen=True, repr=False)
class Modes(Shown):
    """The undamped modes of a model at arm positions: `model` (its name), `dof`,
    `coordinates`, `load` (kg) and per position (`positions`) its x (m), the lowest
    flexible frequency per axis (Hz, None where the model has none) and every mode's
    frequency (Hz), axis, whether it is rigid, and shape (by coordinate)."""

    model: str
    dof: int
    coordinates: tuple[str, ...]
    load: float
    positions: tuple[dict[str, Any], ...]

    def headline(self) -> str:
        xs = ", ".join(f"{p['x']:g}" for p in self.positions)
        rot = _span([p["lowest_rotation_hz"] for p in self.positions])
        lin = _span([p["lowest_translation_hz"] for p in self.positions])
        return (
            f"{self.model}, {self.dof} DOF, {self.load:g} kg, x = {xs} m: lowest rotation "
            f"{rot}, translation {lin}"
        )

    def summary(self) -> str:
        lines = [repr(self)]
        for p in self.positions:
            flexible = [m for m in p["modes"] if not m["rigid"]]
            shown = ", ".join(f"{m['frequency']:.4g} Hz ({m['axis']})" for m in flexible[:6])
            more = f", … {len(flexible) - 6} more" if len(flexible) > 6 else ""
            lines.append(f"x = {p['x']:g} m: {shown}{more}")
        return "\n".join(lines)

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
    x: float | Sequence[float] = (),
    load: float = 0.0,
    profile: ProfileLike = None,
) -> Modes:
    """The undamped eigenfrequencies and mode shapes of a model (extended: 11 DOF,
    simulation: 5, control: 3) with payload `load` (kg) at arm positions `x` (m; default:
    the stroke's start, 0 and its end).

    Example: ``rtcli.modes("simulation", load=50).positions[0]["lowest_rotation_hz"]``
    """
    model = arguments.choice("model", model, MODEL_NAMES)
    given, load = arguments.reals("x", x, "m"), arguments.real("load", load, "kg")
    p = profile_of(profile).profile
    positions = given or stroke_points(p)
    check_points(p, positions, (load,))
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


@dataclass(frozen=True, repr=False)
class Margins(Shown):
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

    def headline(self) -> str:
        points = len(self.analyses)
        stable = sum(a.stable for a in self.analyses)
        found = [(m.upper, m.gain) for a in self.analyses for m in a.margins if m.upper]
        smallest = f", smallest gain margin ×{min(found)[0]:.3g} ({min(found)[1]})" if found else ""
        mode = _span([a.turntable_mode.frequency for a in self.analyses
                      if a.turntable_mode is not None])  # fmt: skip
        return (
            f"{self.profile}, delay {self.computation_delay * 1e3:g} ms, {points} operating "
            f"points, {stable} stable, turntable mode {mode}{smallest}"
        )

    def summary(self) -> str:
        lines = [repr(self)]
        for a in self.analyses:
            gains = ", ".join(
                f"{m.gain} ×{m.upper:.2g}" if m.upper else f"{m.gain} ∞" for m in a.margins
            )
            state = "stable" if a.stable else "UNSTABLE"
            lines.append(f"x = {a.x:g} m, {a.load:g} kg: {state} (ρ = {a.spectral_radius:.4f})"
                         f"; {gains}")  # fmt: skip
        return "\n".join(lines)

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
    load: float | Sequence[float] = (),
    x: float | Sequence[float] = (),
    computation_delay: float | None = None,
    profile: ProfileLike = None,
) -> Margins:
    """The stability margins of the profile's sampled PD loop (7 ms, the voltage held from
    the computation delay on) on the simulation model, linearised at rest at every arm
    position `x` (m; default: both stroke ends) and payload `load` (kg; default: 0 and the
    arm's maximum), each one value or several, at the computation delay (s; None: the
    profile's) and without one.

    Example: ``rtcli.margins(load=[50]).analyses[0].spectral_radius`` → below 1: stable
    """
    loads, xs = arguments.reals("load", load, "kg"), arguments.reals("x", x, "m")
    asked = arguments.optional(arguments.real, "computation_delay", computation_delay)
    p = profile_of(profile).profile
    check_points(p, xs, loads)
    points = operating_points(p, xs, loads)
    delay = p.controller.computation_delay if asked is None else asked
    ts = p.controller.sample_time
    if not 0.0 <= delay <= ts:
        raise ArgumentError(
            "computation_delay", delay, f"expected 0 to the sample time, {ts:g} s", unit="s"
        )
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
