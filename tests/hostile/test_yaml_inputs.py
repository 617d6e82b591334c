"""Hostile YAML: bombs, edge values, and single lines that ask for unbounded work.

Where memory or time is at stake the command runs in a child process and its peak memory
is measured; elsewhere in this process. Each refusal: exit 1, one `Error:` line naming the
problem, no traceback, nothing written.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from rtcli.core.limits import MAX_SAMPLES, MAX_YAML_BYTES
from tests.hostile.checks import (
    FOUR_WAVES,
    OPERATOR,
    PROFILE,
    RECORDED,
    edited,
    refused,
    refused_in_child,
)


def laughs(depth: int = 9, width: int = 9) -> str:
    """A flow list of `depth` nested levels of `width` aliases: width**depth values once
    expanded (9⁹ = 387 million), a few hundred bytes written."""
    levels = [f"&a0 [{', '.join(['lol'] * width)}]"]
    for i in range(1, depth):
        levels.append(f"&a{i} [{', '.join([f'*a{i - 1}'] * width)}]")
    return "[" + ", ".join(levels) + "]"


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """An empty working folder (nothing may be left in it)."""
    out = tmp_path / "work"
    out.mkdir()
    return out


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --- bombs ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("source", "old", "command"),
    [
        (PROFILE, r"^name: .*$", ["profile", "check"]),
        (PROFILE, r"^  stages: .*$", ["profile", "check"]),
        (FOUR_WAVES, r"^segments:$", ["trajectory", "skew-sine"]),
        (OPERATOR, r"^points: .*$", ["teach"]),
    ],
    ids=["name", "stages", "segments", "points"],
)
def test_alias_bomb_is_refused_while_parsing(
    tmp_path: Path, folder: Path, source: Path, old: str, command: list[str]
) -> None:
    key = old.strip("^$").split(":")[0].strip()
    text = edited(source.read_text(), old, f"{'  ' if key == 'stages' else ''}{key}: {laughs()}")
    if key == "segments":  # the old list's items follow: drop them
        text = text.split(f"{key}: ")[0] + f"{key}: {laughs()}\n"
    path = _write(tmp_path, "bomb.yaml", text)
    args: list[str | Path] = [*command, path]
    if command[0] != "profile":
        args += ["-o", folder / "out.mcap"]
    refused_in_child(args, folder, 1, "MAX_YAML_NODES = 100,000 values with every alias expanded")


def test_deep_nesting_is_refused(tmp_path: Path, folder: Path) -> None:
    path = _write(tmp_path, "deep.yaml", "name: " + "[" * 20_000 + "]" * 20_000 + "\n")
    refused_in_child(["profile", "check", path], folder, 1, "nested deeper than MAX_YAML_DEPTH")


def test_a_yaml_file_beyond_the_size_limit_is_refused_unread(tmp_path: Path, folder: Path) -> None:
    path = _write(tmp_path, "big.yaml", "# " + "x" * MAX_YAML_BYTES + "\nname: x\n")
    refused_in_child(["profile", "check", path], folder, 1, "larger than MAX_YAML_BYTES")


# --- one line asking for unbounded work -----------------------------------------------------


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        (r"^rest_after: .*$", "rest_after: 1.0e6", f"more than the limit of {MAX_SAMPLES:,}"),
        (r"^waves: .*$", "waves: 1000000000", "more than MAX_PATH_SEGMENTS"),
        (r"^waves: .*$", "waves: 1" + "0" * 400, "a 401-digit integer: too large"),
        (r"^  - duration: 2.45 .*$", "  - duration: 1.0e6", "samples at 7 ms"),
        (r"^rest_before: .*$", "rest_before: 0.35\nsample_time: 1.0e-9", "sample_time: 1e-09 s"),
    ],
    ids=["rest_after", "waves", "waves-400-digits", "segment", "sample_time"],
)
def test_a_spec_asking_for_too_many_samples(
    tmp_path: Path, folder: Path, old: str, new: str, needle: str
) -> None:
    path = _write(tmp_path, "spec.yaml", edited(FOUR_WAVES.read_text(), old, new))
    refused_in_child(
        ["trajectory", "skew-sine", path, "-o", folder / "path.mcap"], folder, 1, needle
    )
    refused_in_child(["replay", path, "-o", folder / "run.mcap"], folder, 1, needle)


def test_a_path_over_an_hour_names_the_way_to_allow_it(tmp_path: Path, folder: Path) -> None:
    path = _write(
        tmp_path,
        "long.yaml",
        edited(FOUR_WAVES.read_text(), r"^rest_after: .*$", "rest_after: 4000"),
    )
    text = refused(["trajectory", "skew-sine", path, "-o", folder / "p.mcap"], folder, 1)
    assert "Hint: use --allow-long" in text


@pytest.mark.parametrize(
    ("script", "old", "new"),
    [
        (OPERATOR, r"^  speed: .*$", "  speed: 1.0e-9"),
        (
            RECORDED,
            r"^    - \[4.7, .*$",
            "    - [4.7, 0.0, 0.0, 0.0]\n    - [1.0e9, 0.0, 0.0, 0.0]",
        ),
    ],
    ids=["hand-speed", "recorded-force"],
)
def test_a_teach_session_asking_for_too_many_samples(
    tmp_path: Path, folder: Path, script: Path, old: str, new: str
) -> None:
    path = _write(tmp_path, "script.yaml", edited(script.read_text(), old, new))
    refused_in_child(
        ["teach", path, "-o", folder / "teach.mcap"],
        folder,
        1,
        "the teach session lasts",
        f"more than the limit of {MAX_SAMPLES:,} samples",
    )


# --- edge values ----------------------------------------------------------------------------

PROFILE_CASES = [
    (
        r"^  moving_mass: .*$",
        "  moving_mass: 22.0\n  moving_mass: 49.0",
        "found the key 'moving_mass' twice",
    ),
    (
        r"^  moving_mass: .*$",
        "  moving_mass: " + "9" * 400,
        "arm.moving_mass: a 400-digit integer: too large",
    ),
    (
        r"^  moving_mass: .*$",
        "  moving_mass: 1.0e400",
        "arm.moving_mass: 1.0e400 (beyond the largest float",
    ),
    (r"^  moving_mass: .*$", "  moving_mass: 1.0e308", "mass matrix has non-finite entries"),
    (
        r"^  sample_time: .*$",
        "  sample_time: 100",
        "controller.sample_time: 100 s: expected 0.0001 to 0.05 s",
    ),
    (r"^  sample_time: .*$", "  sample_time: 1.0e-9", "controller.sample_time: 1e-09 s"),
    (
        r"^    update_every: .*$",
        "    update_every: 1" + "0" * 30,
        "update_every: 1" + "0" * 30 + " (beyond ±2^63)",
    ),
    (
        r"^    update_every: .*$",
        "    update_every: 100000000",
        "update_every: 100000000: expected an integer from 1",
    ),
    (
        r"^      - \[1.0, 0.0, 0.0, 0.0, 0.0, 0.0\]$",
        "      - [1.0, 0.0]",
        "lyapunov_q: must be a 6x6 matrix, got 6 rows of 2, 6",
    ),
]


@pytest.mark.parametrize(("old", "new", "needle"), PROFILE_CASES)
def test_profile_check_refuses_what_replay_could_not_use(
    tmp_path: Path, folder: Path, old: str, new: str, needle: str
) -> None:
    path = _write(tmp_path, "profile.yaml", edited(PROFILE.read_text(), old, new))
    refused(["profile", "check", path], folder, 1, needle)
    refused(["replay", "-p", path, "-o", folder / "run.mcap", "-q"], folder, 1, needle)


def test_huge_strokes_are_refused_with_the_limits(tmp_path: Path, folder: Path) -> None:
    path = _write(
        tmp_path, "spec.yaml", FOUR_WAVES.read_text().replace("{stroke: 1.0}", "{stroke: 1.0e308}")
    )
    refused(
        ["trajectory", "skew-sine", path, "-o", folder / "p.mcap"],
        folder,
        1,
        "peak velocity inf rad/s exceeds 1.57 rad/s",
    )


def test_a_non_utf8_profile_names_the_byte(tmp_path: Path, folder: Path) -> None:
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"name: x\n\xff\xfe\x00")
    refused(["profile", "check", path], folder, 1, "not UTF-8 text (byte 0xff at offset 8)")


def test_update_every_beyond_its_limit_on_the_command_line(folder: Path) -> None:
    refused(
        ["replay", "-o", folder / "run.mcap", "--update-every", "1" + "0" * 30, "-q"],
        folder,
        1,
        "--update-every 1" + "0" * 30 + ": expected 1 to 514,287 samples",
    )


def test_a_profile_that_starts_with_a_nul_byte_is_refused_without_a_traceback(
    tmp_path: Path, folder: Path
) -> None:
    path = tmp_path / "p.yaml"
    path.write_bytes(b"\0\1\2 :: [[[")  # printf '\0\1\2 :: [[[' > p.yaml
    text = refused(["profile", "check", path], folder, 1, f"Error: {path}: not a valid profile")
    assert text.splitlines()[0] == (
        f"{path}: <top>: not valid YAML: character 0x0000 at offset 0; YAML text holds no "
        "control characters"
    )
    refused(["replay", "-p", path, "-o", folder / "run.mcap", "-q"], folder, 1, "character 0x0000")
