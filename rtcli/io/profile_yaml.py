"""Robot profiles: YAML in, `rtcli.core.profile.Profile` out."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rtcli.core.mechanics.model_check import all_problems
from rtcli.core.profile import Profile
from rtcli.io.shipped import check_kind, missing_file_error, resolve, shipped_file
from rtcli.io.strict_yaml import load_dataclass, parse_yaml, read_yaml_file, text_digest

DEFAULT_PROFILE_NAME = "rt-robot.yaml"


@dataclass(frozen=True, repr=False)
class LoadedProfile:
    """A profile with the text it came from (to attach to outputs) and that text's digest."""

    profile: Profile
    source: str
    text: str

    def __repr__(self) -> str:
        source = self.source if len(self.source) <= 80 else "…" + self.source[-79:]
        return f"LoadedProfile({self.profile.name!r} from {source}, {self.digest[:19]}…)"

    @property
    def digest(self) -> str:
        """sha256 of the YAML text, 'sha256:<hex>'; identifies the profile in output metadata."""
        return text_digest(self.text)


def default_profile_path() -> Path:
    """The robot of the paper, profiles/rt-robot.yaml."""
    return shipped_file("profiles", DEFAULT_PROFILE_NAME)


def parse_profile(text: str, source: str) -> Profile:
    """Validate profile YAML text; raises ProfileError listing every problem."""
    data = parse_yaml(text, source)
    check_kind(data, source, "profile")
    return load_dataclass(Profile, data, source, all_problems)


def load_profile(path: Path | None = None) -> LoadedProfile:
    """Load and validate a profile file (the default profile when `path` is None; a shipped
    profile by its bare name)."""
    path = default_profile_path() if path is None else resolve(path, "profiles")
    text = read_yaml_file(path, "profile", lambda: missing_file_error(path, "profile"))
    return LoadedProfile(parse_profile(text, str(path)), str(path), text)
