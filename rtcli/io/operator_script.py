"""Operator scripts (teach sessions) and force-sensor blocks: YAML in, frozen dataclasses out.

As strict as the profile loader: unknown or missing keys, wrong types, NaN/inf and
non-physical values are all reported at once, each as ``FILE: key.path: message``; so are
points outside the robot's stroke or angle range and a calibration matrix that cannot be
inverted.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rtcli.core.errors import InvalidInputError
from rtcli.core.force_sensor import ForceSensor, force_sensor_problems
from rtcli.core.hand_guiding import OperatorScript, script_problems
from rtcli.core.skew_sine import PathLimits
from rtcli.io.strict_yaml import ProfileError, load_dataclass, parse_yaml


@dataclass(frozen=True)
class LoadedScript:
    """A validated operator script and the text it came from (to attach to outputs)."""

    script: OperatorScript
    source: str
    text: str

    @property
    def digest(self) -> str:
        """sha256 of the YAML text, 'sha256:<hex>'."""
        return "sha256:" + hashlib.sha256(self.text.encode("utf-8")).hexdigest()


def parse_script(text: str, source: str, limits: PathLimits, sensor: ForceSensor) -> OperatorScript:
    """Validate operator-script text against its schema, the robot's `limits` and the
    `sensor` (its tare time, the guiding's margins); ProfileError lists every problem."""
    script = load_dataclass(OperatorScript, parse_yaml(text, source), source)
    problems = script_problems(script, limits, sensor)
    if problems:
        raise ProfileError(source, problems)
    return script


def load_script(file: Path, limits: PathLimits, sensor: ForceSensor) -> LoadedScript:
    """Load and validate an operator script file."""
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InvalidInputError(f"{file}: no such operator script") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{file}: cannot read: {exc}") from None
    return LoadedScript(parse_script(text, str(file), limits, sensor), str(file), text)


def parse_force_sensor(data: Any, source: str, prefix: str = "force_sensor") -> ForceSensor:
    """A `force_sensor` block (parsed YAML mapping) → ForceSensor; ProfileError names every
    problem by its key path under `prefix`."""
    try:
        sensor = load_dataclass(ForceSensor, data, source)
    except ProfileError as exc:
        raise ProfileError(
            source, [(f"{prefix}.{k}" if k else prefix, m) for k, m in exc.problems]
        ) from None
    problems = force_sensor_problems(sensor, prefix)
    if problems:
        raise ProfileError(source, problems)
    return sensor


def force_sensor_from_text(text: str, source: str) -> ForceSensor:
    """The `force_sensor` block of a profile's YAML text."""
    data = parse_yaml(text, source)
    if not isinstance(data, dict) or "force_sensor" not in data:
        raise ProfileError(source, [("force_sensor", "missing")])
    return parse_force_sensor(data["force_sensor"], source)
