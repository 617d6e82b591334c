"""The JSON documents of `rtcli report` (schema rtcli.report/2) and their parts: a
`FileSummary` as plain data, NaN and ±inf as null."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from rtcli.core.arrays import Array
from rtcli.core.study.statistics import AxisErrorStatistics, AxisPathStatistics
from rtcli.io.run_summary import AXIS_UNITS, SCHEMA, FileSummary


def number(value: float) -> float | None:
    """A float for JSON; NaN and ±inf become null."""
    return float(value) if math.isfinite(value) else None


def _path_document(stats: Mapping[str, AxisPathStatistics]) -> dict[str, Any]:
    return {
        name: {
            "min": number(s.minimum),
            "max": number(s.maximum),
            "stroke": number(s.stroke),
            "peak_speed": number(s.peak_speed),
            "peak_acceleration": number(s.peak_acceleration),
        }
        for name, s in stats.items()
    }


def _payload_document(s: FileSummary) -> dict[str, Any] | None:
    """The ``payload`` entry: identified (kg, null if not claimed), uncertainty (kg, 1 σ),
    identified_from, reason (why not claimed), adapted (the adaptation's parameter, kg, or
    null), agrees (with the identified one, or null)."""
    if s.payload is None:
        return None
    p = s.payload
    adapted, agrees = s.payload_agreement() or (None, None)
    return {
        "identified": number(p.payload) if p.identified else None,
        "uncertainty": number(p.uncertainty),
        "identified_from": "the arm motor's voltage along the path",
        "reason": p.reason or None,
        "adapted": adapted,
        "agrees": agrees,
    }


def _axes_document(s: FileSummary) -> dict[str, Any]:
    """Per axis: the encoders' error statistics, "true" (the true error's, or null) and
    "floor" (the encoders' floor on this path, or null)."""
    assert s.errors is not None
    out = {}
    for axis, stats in s.errors.items():
        document = axis_document(stats, s.spans)
        truth = None if s.true_errors is None else s.true_errors[axis]
        document["true"] = None if truth is None else axis_document(truth, s.spans)
        document["floor"] = None if s.floor is None else number(s.floor[axis])
        out[axis] = document
    return out


def axis_document(s: AxisErrorStatistics, spans: Array) -> dict[str, Any]:
    """One axis of ``axes``: rms, max_abs, max_abs_time, mean, p95, waves, last_wave_rms."""
    return {
        "rms": number(s.rms),
        "max_abs": number(s.max_abs),
        "max_abs_time": number(s.max_abs_time),
        "mean": number(s.mean),
        "p95": number(s.p95),
        "waves": [
            {"start": float(a), "end": float(b), "rms": number(r)}
            for (a, b), r in zip(spans, s.span_rms, strict=True)
        ],
        "last_wave_rms": number(s.last_span_rms),
    }


def summary_document(s: FileSummary) -> dict[str, Any]:
    """The JSON document of `rtcli report --json` (schema ``rtcli.report/2``).

    Keys, always present: schema, file, kind, label, description, settings, units,
    samples, duration (s), spans {kind, times [[start, end] s]}, axes (one entry per axis
    of a run: what the encoders show, rms, max_abs, max_abs_time (s), mean, p95 (95th
    percentile of |e|), waves [{start, end, rms}], last_wave_rms; true: the same of the
    true error q_d − q of a simulated run, or null (a recording); floor: the RMS a perfect
    tracker would show on the encoders along this path, or null; {} for other files),
    effort (per motor: rms and peak of the applied voltage, V; saturated_share 0…1;
    limit V) or null, stored_voltage (per motor: peak, limit, V) or null, parameters
    ({adapted, updates, largest_relative_change, values: {name: {initial, final, change,
    relative_change}}}) or null, path (per joint: min, max, stroke, peak_speed,
    peak_acceleration) or null,
    measured (alike, teach files) or null, force_sensor ({peak_force N, peak_torque N m},
    the largest magnitudes, peak_torque null for a 3-D sensor; teach files) or null.
    Figures are floats in SI units (null where undefined); counts are integers.
    """
    limit = s.voltage_limit or {}
    effort = None
    if s.effort is not None:
        effort = {
            motor: {
                "rms": number(e.rms),
                "peak": number(e.peak),
                "saturated_share": number(e.saturated_share),
                "limit": number(limit[motor]) if motor in limit else None,
            }
            for motor, e in s.effort.items()
        }
    stored = None
    if s.stored_peak is not None:
        stored = {
            motor: {
                "peak": number(v),
                "limit": number(limit[motor]) if motor in limit else None,
            }
            for motor, v in s.stored_peak.items()
        }
    parameters = None
    if s.parameters is not None:
        from rtcli.core.control.parameters import PARAMETER_NAMES, PARAMETER_UNITS

        p = s.parameters
        parameters = {
            "adapted": s.learns,
            "learnt": "on-line" if s.adaptive else "off-line" if s.learns else None,
            "updates": p.updates,
            "largest_relative_change": number(p.largest_relative),
            "values": {
                name: {
                    "unit": PARAMETER_UNITS[name],
                    "initial": number(p.initial[i]),
                    "final": number(p.final[i]),
                    "change": number(p.change[i]),
                    "relative_change": number(p.relative[i]),
                }
                for i, name in enumerate(PARAMETER_NAMES)
            },
        }
    return {
        "schema": SCHEMA,
        "file": str(s.file),
        "kind": s.kind,
        "label": s.label,
        "description": s.description,
        "settings": dict(s.settings),
        "units": {**AXIS_UNITS, "time": "s", "voltage": "V", "load": "kg"},
        "samples": s.samples,
        "duration": float(s.duration),
        "spans": {"kind": s.spans_kind, "times": [[float(a), float(b)] for a, b in s.spans]},
        "axes": {} if s.errors is None else _axes_document(s),
        "effort": effort,
        "stored_voltage": stored,
        "parameters": parameters,
        "payload": _payload_document(s),
        "path": None if s.path is None else _path_document(s.path),
        "measured": None if s.measured is None else _path_document(s.measured),
        "force_sensor": None
        if s.force_peak is None
        else {
            "peak_force": number(s.force_peak),
            "peak_torque": None if s.torque_peak is None else number(s.torque_peak),
        },
    }
