"""Hostile MCAP files: bombs that ask for memory, and valid containers (every CRC honest)
around content that lies. Each: exit 1, one `Error:` line naming the problem, no
traceback, bounded memory where memory is at stake, nothing written."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rtcli.io.mcap import read_mcap
from tests.hostile.checks import PEAK_MB, SKEW_SINE, cli, refused, refused_in_child
from tests.hostile.corpus import (
    chunk_record,
    lz4_liar,
    many_channels,
    mcap_file,
    message_bomb,
    rewrite,
    run_rtcli,
    swap_log_times,
    zstd_bomb,
)


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """An empty working folder (nothing may be left in it)."""
    out = tmp_path / "work"
    out.mkdir()
    return out


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A trajectory, voltages and run file of the single skew-sine wave (1001 samples)."""
    folder = tmp_path_factory.mktemp("honest")
    out = {name: folder / f"{name}.mcap" for name in ("path", "voltages", "run")}
    assert cli(["trajectory", "skew-sine", SKEW_SINE, "-o", out["path"]]).code == 0
    assert cli(["feedforward", out["path"], "-o", out["voltages"]]).code == 0
    assert cli(["replay", out["voltages"], "-o", out["run"], "-q"]).code == 0
    return out


# --- memory from a few kilobytes ------------------------------------------------------------


def test_a_zstd_bomb_is_refused_before_decompression(tmp_path: Path, folder: Path) -> None:
    bomb = zstd_bomb(tmp_path / "bomb.mcap")
    assert bomb.stat().st_size < 20_000
    text = refused_in_child(["inspect", bomb], folder, 1, "decompression bomb")
    assert "268,435,456 bytes uncompressed" in text


def test_a_chunk_of_zeros_is_refused_at_its_first_record(tmp_path: Path, folder: Path) -> None:
    path = mcap_file(tmp_path / "zeros.mcap", [chunk_record(bytes(16 << 20), "zstd")])
    refused_in_child(["inspect", path], folder, 1, "a chunk holds a record of opcode 0x00")


def test_an_lz4_chunk_that_lies_about_its_size(tmp_path: Path, folder: Path) -> None:
    path = lz4_liar(tmp_path / "liar.mcap")
    refused_in_child(["inspect", path], folder, 1, "does not decompress to its declared size")


def test_a_file_of_a_million_tiny_messages_reads_within_bounds(
    tmp_path: Path, folder: Path
) -> None:
    """The densest content a 1 MB file may hold (1.6 million empty messages): valid, so
    inspect shows it; the peak memory stays bounded all the same."""
    path = message_bomb(tmp_path / "dense.mcap", 1_000_000)
    assert path.stat().st_size < 1_100_000
    outcome = run_rtcli(["inspect", path], folder)
    assert outcome.code == 0, outcome.stderr
    assert "1,612,803 message(s)" in outcome.stdout
    assert outcome.peak_mb <= PEAK_MB, outcome.peak_mb
    refused_in_child(["report", path], folder, 1, "unknown schema 'std_msgs/msg/Int32'")


def test_a_file_of_65535_channels_reads_within_bounds(tmp_path: Path, folder: Path) -> None:
    """Every channel id used, one message each, in a file of a few hundred kB: each channel's
    arrays are small, and nothing is quadratic in the channels (a minute at most)."""
    path = many_channels(tmp_path / "channels.mcap")
    assert path.stat().st_size < 1_000_000
    refused_in_child(["report", path], folder, 1, "not an rtcli file", timeout=120.0)


# --- content behind a valid container --------------------------------------------------------


def _set(key: str, index: Any, value: float) -> Any:
    def edit(arrays: dict[str, Any]) -> None:
        arrays[key][index] = value

    return edit


def _cut(count: int) -> Any:
    def edit(arrays: dict[str, Any]) -> None:
        for key in arrays:
            arrays[key] = arrays[key][:count]

    return edit


def _shift(key: str, start: int, column: int, by: float) -> Any:
    def edit(arrays: dict[str, Any]) -> None:
        arrays[key][start:, column] += by

    return edit


TRAJECTORY_CASES = {
    "nan": (_set("positions", (5, 0), np.nan), "/trajectory holds a value that is not finite"),
    "step-43-rad-s": (
        _shift("positions", 100, 0, 0.3),
        "turntable: a step of 42.960 rad/s at t = 0.693 s, beyond the velocity limit 1.57 rad/s",
    ),
    "arm-at-5-m": (
        _set("positions", (50, 1), 5.0),
        "arm: position 5.000 m at t = 0.350 s is outside -0.270…0.365 m",
    ),
}


@pytest.mark.parametrize("case", TRAJECTORY_CASES)
def test_a_path_that_lies_is_refused(
    files: dict[str, Path], tmp_path: Path, folder: Path, case: str
) -> None:
    edit, needle = TRAJECTORY_CASES[case]
    altered = rewrite(files["path"], tmp_path / "altered.mcap", topics={"/trajectory": edit})
    refused(["feedforward", altered, "-o", folder / "v.mcap"], folder, 1, needle)
    refused(["replay", altered, "-o", folder / "r.mcap", "-q"], folder, 1, needle)
    refused(["report", altered], folder, 1, needle)


STORED_CASES = {
    "nan-state": (
        {"/desired/control_states": _set("arm", 7, np.nan)},
        "/desired/control_states holds a value that is not finite (NaN or ±inf) at sample 7",
    ),
    "inf-voltage": (
        {"/stored_voltage": _set("rotation_feedforward", 10, np.inf)},
        "/stored_voltage holds a value that is not finite (NaN or ±inf) at sample 10",
    ),
    "empty-voltage": (
        {"/stored_voltage": _cut(0)},
        "/desired/control_states and /stored_voltage are sampled differently (1001 and 0",
    ),
    "half-voltage": (
        {"/stored_voltage": _cut(500)},
        "/desired/control_states and /stored_voltage are sampled differently (1001 and 500",
    ),
    "half-of-both": (
        {"/stored_voltage": _cut(500), "/desired/control_states": _cut(500)},
        "/desired/control_states has 500 samples, /trajectory 1001",
    ),
    "state-off-path": (
        {"/desired/control_states": _set("turntable", 300, 0.25)},
        "/desired/control_states does not follow /trajectory (from sample 300 on)",
    ),
}


@pytest.mark.parametrize("case", STORED_CASES)
def test_stored_control_that_lies_is_refused_as_bad_input(
    files: dict[str, Path], tmp_path: Path, folder: Path, case: str
) -> None:
    topics, needle = STORED_CASES[case]
    altered = rewrite(files["voltages"], tmp_path / "altered.mcap", topics=topics)
    text = refused(["replay", altered, "-o", folder / "r.mcap", "-q"], folder, 1, needle)
    assert "diverged" not in text
    refused(["report", altered], folder, 1, needle)


@pytest.mark.parametrize(
    ("library", "needle"),
    [
        (None, "message 3 on /stored_voltage (in log-time order) has sequence number 4"),
        (
            "mcap-python",
            "message 3 on /stored_voltage is stamped 28000000 ns but logged at 21000000",
        ),
    ],
    ids=["rtcli", "another-writer"],
)
def test_swapped_log_times_are_damage(
    files: dict[str, Path], tmp_path: Path, folder: Path, library: str | None, needle: str
) -> None:
    altered = swap_log_times(
        files["voltages"], tmp_path / "swapped.mcap", "/stored_voltage", 3, 4, library
    )
    refused(["replay", altered, "-o", folder / "r.mcap", "-q"], folder, 1, needle)


def _profile_text(path: Path) -> bytes:
    return read_mcap(path).attachments["profile.yaml"].data


ATTACHMENT_CASES = {
    "profile-not-utf8": (
        {"profile.yaml": b"name: x\n\xff\xfe"},
        "attachment profile.yaml: not UTF-8 text (byte 0xff at offset 8)",
    ),
    "profile-altered": (
        "profile.yaml",
        "the attached profile.yaml does not match the recorded profile_digest",
    ),
    "spec-not-utf8": (
        {"spec.yaml": b"\x80binary"},
        "attachment spec.yaml: not UTF-8 text (byte 0x80 at offset 0)",
    ),
}


@pytest.mark.parametrize("case", ATTACHMENT_CASES)
def test_attachments_are_checked(
    files: dict[str, Path], tmp_path: Path, folder: Path, case: str
) -> None:
    attachments, needle = ATTACHMENT_CASES[case]
    if attachments == "profile.yaml":  # the same YAML with one mass changed
        text = _profile_text(files["voltages"]).replace(b"moving_mass: 22.0", b"moving_mass: 49.0")
        attachments = {"profile.yaml": text}
    assert isinstance(attachments, dict)
    altered = rewrite(files["voltages"], tmp_path / "altered.mcap", attachments=attachments)
    refused(["replay", altered, "-o", folder / "r.mcap", "-q"], folder, 1, needle)


METADATA_CASES = {
    "seed": ("rtcli", {"seed": "abc"}, "metadata 'rtcli.seed' = 'abc' is not an integer"),
    "generation": ("run", {"generation": "abc"}, "metadata 'run.generation' = 'abc' is not an"),
    "diverged-time": (
        "run",
        {"diverged": "true", "diverged_time": "abc"},
        "metadata 'run.diverged_time' = 'abc' is not a finite number",
    ),
    "load-inf": ("run", {"load": "inf"}, "metadata 'run.load' = 'inf' is not a finite number"),
    "spans": ("path", {"waves": "[" * 5000}, "metadata 'path.waves' is not a list of spans"),
    "spans-200000": (
        "path",
        {"waves": json.dumps([[0.0, 1e-3]] * 200_000)},
        "metadata 'path.waves' lists 200,000 spans; a path has at most MAX_PATH_SEGMENTS",
    ),
    "spans-beyond": ("path", {"waves": "[[0, 3], [3, 70]]"}, "a span beyond the path (0 to 7 s)"),
    "spans-backwards": ("path", {"waves": "[[3, 6], [0, 3]]"}, "out of order or overlapping"),
    "diverged-no-why": (
        "run",
        {"diverged": "true"},
        "says the run diverged, but gives no diverged_time, diverged_axis, diverged_reason",
    ),
    "diverged-complete": (
        "run",
        {"diverged": "true", "diverged_time": "1.0", "diverged_axis": "arm",
         "diverged_reason": "it did"},
        "says the run diverged, yet it holds every sample of its path (1,001)",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", METADATA_CASES)
def test_metadata_values_are_parsed(
    files: dict[str, Path], tmp_path: Path, folder: Path, case: str
) -> None:
    record, values, needle = METADATA_CASES[case]
    contents = read_mcap(files["run"])
    changed = {record: {**contents.metadata[record], **values}}
    altered = rewrite(files["run"], tmp_path / "altered.mcap", metadata=changed)
    if record != "path" and case != "load-inf":
        refused(["replay", altered, "-o", folder / "r.mcap", "-q"], folder, 1, needle)
    refused(["report", altered], folder, 1, needle)


def test_an_honest_rewrite_is_read_the_same(files: dict[str, Path], tmp_path: Path) -> None:
    """The corpus's rewriting itself changes nothing: the refusals above are the edits'."""
    for name, path in files.items():
        copy = rewrite(path, tmp_path / f"{name}.mcap")
        assert copy.read_bytes() == path.read_bytes(), name
