"""The README's "Limits" section and exit codes say what rtcli/core/limits.py and the
signal handling do."""

from __future__ import annotations

import re
from pathlib import Path

from rtcli.core import limits

README = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")


def _rows() -> dict[str, str]:
    section = README.split("## Limits", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| ([^|]+?) \| ([^|]+?) \| ([^|]+?) \|$", section, flags=re.MULTILINE)
    return {name: value for name, value, _ in rows if name != "limit"}


def test_the_limits_table_matches_the_limits() -> None:
    rows = _rows()
    ms = limits.MIN_SAMPLE_TIME * 1e3, limits.MAX_SAMPLE_TIME * 1e3
    expected = {
        "samples of a path, a teach session, a run": f"{limits.MAX_SAMPLES:,} (1 h at 7 ms)",
        "motion segments of a skew-sine path (waves × segments)": f"{limits.MAX_PATH_SEGMENTS:,}",
        "controller sample time (profile, spec)": f"{ms[0]:g} ms … {ms[1]:g} ms",
        "`update_every` (profile, `--update-every`)": f"1 … {limits.MAX_UPDATE_EVERY:,} samples",
        "mass matrix condition number (`profile check` builds the models)": (
            f"{limits.MAX_MASS_CONDITION:.0e}".replace("e+", "e")
        ),
        "size of a YAML input (file or attachment)": f"{limits.MAX_YAML_BYTES >> 20} MiB",
        "values of a YAML document, aliases expanded": f"{limits.MAX_YAML_NODES:,}",
        "nesting depth of a YAML document": f"{limits.MAX_YAML_DEPTH}",
        "size of an MCAP input file (checked before it is read)": (
            f"{limits.MAX_MCAP_BYTES >> 30} GiB"
        ),
        "decompressed size of an MCAP file's chunks": (
            f"{limits.MAX_COMPRESSION_RATIO} × the file's size, or "
            f"{limits.MIN_CONTENT_ALLOWANCE >> 20} MiB"
        ),
        "uncompressed size of one MCAP chunk": f"{limits.MAX_CHUNK_BYTES >> 30} GiB",
        "schema and channel records of an MCAP file": f"{limits.MAX_MCAP_DEFINITIONS:,}",
        "first message `inspect` decodes as a sample": f"{limits.MAX_SAMPLE_BYTES >> 20} MiB",
        "successive replays (`--generations`, a sweep's `generations`)": (
            f"{limits.MAX_GENERATIONS:,}"
        ),
        "runs of one sweep": f"{limits.MAX_SWEEP_RUNS:,}",
        "path samples one sweep replays (runs × generations × samples) without asking": (
            f"{limits.MAX_SWEEP_SAMPLES:,}"
        ),
        "worker processes of one sweep": (
            f"{limits.MAX_WORKERS_PER_CORE} per core, and no more than its runs"
        ),
        "seed of a sweep's run": f"0 … {limits.MAX_SEED:,}",
        "values of one sweep setting, random draws of one sweep": f"{limits.MAX_SWEEP_VALUES:,}",
    }
    assert rows == expected
    assert f"`--allow-long`: {limits.MAX_SAMPLES_LONG:,} (24 h)" in README


def test_the_exit_codes_of_signals_are_documented() -> None:
    assert "| 129, 130, 143 | interrupted by SIGHUP, SIGINT (Ctrl-C) or SIGTERM" in README
