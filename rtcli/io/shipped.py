"""The YAML inputs rtcli ships (profiles, trajectory specs, operator scripts): where a name
resolves, what each one is, and which kind a YAML document is.

A shipped file is used by its bare name from any folder (``four-waves.yaml`` or
``four-waves``); a file of that name in the current folder comes first. A document of
another kind than a command expects (an operator script given to `replay`) is refused
with the command that takes it, instead of a list of unknown keys.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from rtcli.core.errors import InvalidInputError

_MARKERS = {
    "profile": ("rotation", "translation", "controller"),
    "trajectory spec": ("segments",),
    "operator script": ("points", "recorded_force", "hand"),
    "sweep spec": ("grid", "random"),
}
"""Top-level keys only a document of that kind has."""

TAKEN_BY = {
    "profile": "give it with --profile (check it with 'rtcli profile check')",
    "trajectory spec": "use 'rtcli trajectory skew-sine' or 'rtcli replay' with it",
    "operator script": "teach it with 'rtcli teach', then replay the teach file",
    "sweep spec": "run it with 'rtcli sweep'",
}


def shipped_file(folder: str, name: str) -> Path:
    """A file of `profiles/` or `trajectories/`: inside the wheel (rtcli/data/…) when
    installed, in the source checkout otherwise."""
    return _folder(folder) / name


def _folder(folder: str) -> Path:
    packaged = resources.files("rtcli") / "data" / folder
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parents[2] / folder


def resolve(path: Path, folder: str) -> Path:
    """`path` itself if it exists or names a folder; else the shipped file of that bare name
    (the ``.yaml`` suffix may be left out); else `path` (for the caller's 'no such file')."""
    if path.exists() or len(path.parts) != 1:
        return path
    for name in (path.name, f"{path.name}.yaml"):
        candidate = shipped_file(folder, name)
        if candidate.is_file():
            return candidate
    return path


def shipped_names(folder: str) -> list[str]:
    """The YAML files shipped in `folder`, sorted."""
    return sorted(p.name for p in _folder(folder).glob("*.yaml"))


def document_kind(data: Any) -> str | None:
    """'profile', 'trajectory spec' or 'operator script' when the parsed YAML mapping has
    keys only that kind has (and none of another's); None otherwise."""
    if not isinstance(data, dict):
        return None
    kinds = [k for k, keys in _MARKERS.items() if any(key in data for key in keys)]
    return kinds[0] if len(kinds) == 1 else None


def check_kind(data: Any, source: str, expected: str) -> None:
    """Refuse a document that is clearly another kind than `expected`, naming what takes it."""
    kind = document_kind(data)
    if kind is not None and kind != expected:
        raise InvalidInputError(
            f"{source}: this is {_article(kind)} {kind}, not {_article(expected)} {expected}",
            hint=TAKEN_BY[kind],
        )


def not_found_hint(kind: str) -> str:
    """What a missing name could have been: the shipped documents of `kind`."""
    if kind == "profile":
        names = shipped_names("profiles")
    else:
        names = [d.name for d in shipped_documents() if d.kind == kind]
    listed = "'rtcli trajectory list' describes them" if kind != "profile" else ""
    return f"shipped {kind}s, usable by name from any folder: {', '.join(names)}" + (
        f"; {listed}" if listed else ""
    )


def missing_file_error(path: Path, what: str) -> InvalidInputError:
    """The error of a `what` file (a shipped kind) that does not exist: the shipped
    document of another kind its bare name names, or 'no such …' with the shipped names of
    its kind."""
    other = wrong_kind_error(path, what)
    if other is not None:
        return other
    return InvalidInputError(f"{path}: no such {what} file", hint=not_found_hint(what))


def _article(noun: str) -> str:
    return "an" if noun[0] in "aeiou" else "a"


@dataclass(frozen=True)
class ShippedDocument:
    """A shipped YAML file: its name, kind, one-line description and where it is."""

    name: str
    kind: str
    description: str
    path: Path


SHIPPED_KINDS = ("trajectory spec", "operator script", "sweep spec")
"""The kinds of shipped documents, in the order they are listed."""


def shipped_documents() -> list[ShippedDocument]:
    """Every shipped trajectory spec, operator script and sweep spec, by kind and name."""
    import yaml

    from rtcli.io.strict_yaml import read_yaml_file

    out = []
    for folder, default in (("trajectories", "trajectory spec"), ("sweeps", "sweep spec")):
        for name in shipped_names(folder):
            path = shipped_file(folder, name)
            data = yaml.safe_load(read_yaml_file(path, default))
            kind = document_kind(data) or default
            description = str(data.get("description", "")) if isinstance(data, dict) else ""
            out.append(ShippedDocument(name, kind, description, path))
    return sorted(out, key=lambda d: (SHIPPED_KINDS.index(d.kind), d.name))


def shipped_kind(path: Path) -> str | None:
    """The kind of the shipped document that a bare name (``four-waves.yaml``, or without
    its suffix) names, of any folder: 'profile', 'trajectory spec', 'operator script',
    'sweep spec'; None for a path, or a name nothing shipped has."""
    if len(path.parts) != 1:
        return None
    names = {path.name, f"{path.name}.yaml"}
    if names & set(shipped_names("profiles")):
        return "profile"
    return next((d.kind for d in shipped_documents() if d.name in names), None)


def wrong_kind_error(path: Path, expected: str) -> InvalidInputError | None:
    """For a file that does not exist: the error naming the shipped document of another
    kind that its bare name names ('four-waves.yaml: this is a shipped trajectory spec, not
    a sweep spec'), or None."""
    kind = shipped_kind(path)
    if kind is None or kind == expected:
        return None
    return InvalidInputError(
        f"{path}: this is a shipped {kind}, not {_article(expected)} {expected}",
        hint=TAKEN_BY[kind],
    )
