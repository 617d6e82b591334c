"""Skew-sine trajectory specs: YAML in, `rtcli.core.paths.skew_sine.SkewSineSpec` and path out.

As strict as the profile loader: unknown or missing keys, wrong types, NaN/inf and
non-physical values are all reported at once, each as ``FILE: key.path: message``; a spec
that breaks the profile's design limits is refused with every violation, each line
prefixed by the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rtcli.core.errors import LimitViolation
from rtcli.core.limits import MAX_SAMPLES
from rtcli.core.paths.path_limits import PathLimitViolation
from rtcli.core.paths.skew_sine import SkewSinePath, build_path_for_profile, sample
from rtcli.core.paths.skew_sine_spec import SkewSineSpec, spec_problems
from rtcli.core.paths.trajectory import Trajectory
from rtcli.core.profile import Profile
from rtcli.io.shipped import check_kind, missing_file_error, resolve
from rtcli.io.strict_yaml import load_dataclass, parse_yaml, read_yaml_file, text_digest


@dataclass(frozen=True)
class LoadedSpec:
    """A validated spec, its resolved path, and the text it came from (to attach to outputs)."""

    spec: SkewSineSpec
    path: SkewSinePath
    source: str
    text: str

    @property
    def digest(self) -> str:
        """sha256 of the YAML text, 'sha256:<hex>'."""
        return text_digest(self.text)


def parse_spec(text: str, source: str) -> SkewSineSpec:
    """Validate spec YAML text (structure only, no limits); raises ProfileError listing every
    problem."""
    data = parse_yaml(text, source)
    check_kind(data, source, "trajectory spec")
    return load_dataclass(SkewSineSpec, data, source, spec_problems)


def _read(file: Path) -> tuple[Path, str]:
    """The file a spec argument names (a shipped spec by its bare name) and its text."""
    file = resolve(file, "trajectories")
    return file, read_yaml_file(
        file, "trajectory spec", lambda: missing_file_error(file, "trajectory spec")
    )


def load_spec(file: Path) -> SkewSineSpec:
    """Load and validate a spec file (structure only, no limits)."""
    file, text = _read(file)
    return parse_spec(text, str(file))


def path_from_text(
    text: str, source: str, profile: Profile, max_samples: int = MAX_SAMPLES
) -> LoadedSpec:
    """Validate spec text against its schema, the limits of `profile` and `max_samples`,
    resolve its path."""
    spec = parse_spec(text, source)
    try:
        path = build_path_for_profile(spec, profile, max_samples)
    except PathLimitViolation as exc:
        raise PathLimitViolation(exc.violations, exc.limits, source) from None
    except LimitViolation as exc:
        words = (exc.words,) if isinstance(exc.words, str) else tuple(exc.words)
        raise LimitViolation((f"{source}: ", *words), exc.hint_words) from None
    return LoadedSpec(spec, path, source, text)


def load_skew_sine(file: Path, profile: Profile, max_samples: int = MAX_SAMPLES) -> LoadedSpec:
    """Load a spec file and resolve it into a path within the limits of `profile` and of
    `max_samples`.

    Raises ProfileError (bad file), PathLimitViolation (design limits), LimitViolation
    (samples), InvalidInputError.
    """
    file, text = _read(file)
    return path_from_text(text, str(file), profile, max_samples)


def skew_sine_trajectory(file: Path, profile: Profile, dt: float | None = None) -> Trajectory:
    """The spec file's path sampled uniformly at dt (default: the spec's or the profile's
    sample time), last sample at the end."""
    return sample(load_skew_sine(file, profile).path, dt)
