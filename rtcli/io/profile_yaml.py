"""Robot profiles: YAML in, `rtcli.core.profile.Profile` out."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from rtcli.core.profile import Profile, profile_problems
from rtcli.io.strict_yaml import load_dataclass, parse_yaml, read_yaml_file, text_digest

DEFAULT_PROFILE_NAME = "rt-robot.yaml"


@dataclass(frozen=True)
class LoadedProfile:
    """A profile with the text it came from (to attach to outputs) and that text's digest."""

    profile: Profile
    source: str
    text: str

    @property
    def digest(self) -> str:
        """sha256 of the YAML text, 'sha256:<hex>'; identifies the profile in output metadata."""
        return text_digest(self.text)


def shipped_file(folder: str, name: str) -> Path:
    """A file of `profiles/` or `trajectories/`: inside the wheel (rtcli/data/…) when
    installed, in the source checkout otherwise."""
    packaged = resources.files("rtcli") / "data" / folder / name
    if packaged.is_file():
        return Path(str(packaged))
    return Path(__file__).resolve().parents[2] / folder / name


def default_profile_path() -> Path:
    """The robot of the paper, profiles/rt-robot.yaml."""
    return shipped_file("profiles", DEFAULT_PROFILE_NAME)


def parse_profile(text: str, source: str) -> Profile:
    """Validate profile YAML text; raises ProfileError listing every problem."""
    return load_dataclass(Profile, parse_yaml(text, source), source, profile_problems)


def load_profile(path: Path | None = None) -> LoadedProfile:
    """Load and validate a profile file (the default profile when `path` is None)."""
    path = default_profile_path() if path is None else path
    text = read_yaml_file(path, "profile")
    return LoadedProfile(parse_profile(text, str(path)), str(path), text)
