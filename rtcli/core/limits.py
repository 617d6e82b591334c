"""What an input may ask of rtcli: every limit named here, checked before allocation.

A file of a few kilobytes can ask for hours of samples, gigabytes of decompressed data or
an exponential alias expansion; each limit below caps one such request at a size that
covers every honest use with room to spare. The README's "Limits" section lists them.
Each refusal names the limit, the value asked for, and how to raise the limit where a
user may (``--allow-long``); the others are fixed (change them here).
"""

from __future__ import annotations

import math

from rtcli.core.errors import LimitViolation, Option, Words

# --- time ------------------------------------------------------------------------------------

PAPER_SAMPLE_TIME = 0.007
"""s: the controller of the paper; the sample limits are counted in its samples."""

MIN_SAMPLE_TIME = 1e-4
"""s: the shortest controller sample time (10 kHz, faster than any servo board of the
robot's class; below it an hour of samples no longer fits the sample limit)."""

MAX_SAMPLE_TIME = 0.05
"""s: the longest controller sample time (20 Hz: slower than that, the PD loop no longer
sees the 18 Hz rotational mode at all; the paper's is 7 ms)."""

MAX_SAMPLES = math.ceil(3600.0 / PAPER_SAMPLE_TIME) + 1
"""Samples of a path, a teach session or a run without ``--allow-long``: one hour at 7 ms
(514,287). A replay holds about 5 kB per sample while it runs (2.5 GB at the limit)."""

MAX_SAMPLES_LONG = math.ceil(24 * 3600.0 / PAPER_SAMPLE_TIME) + 1
"""Samples with ``--allow-long``: one day at 7 ms (12,342,859)."""

MAX_PATH_SEGMENTS = 10_000
"""Motion segments of one skew-sine path (waves × the segments of a wave); the paper's
four-wave path has 8."""

MAX_UPDATE_EVERY = MAX_SAMPLES
"""Samples between two adaptation updates: at most the samples of the longest path
(an update that never comes within a run is no adaptation)."""

MAX_GENERATIONS = 1_000
"""Successive replays of one `replay --generations` or sweep run (the adaptation settles
within a few; the paper study's longest series is 100)."""

MAX_SWEEP_RUNS = 100_000
"""Runs of one sweep (a grid of 11 loads × 13 model errors × 2 plants × 2 modes × 20 seeds
is 11,440); its table holds about 500 bytes per run."""

MAX_SWEEP_VALUES = 10_000
"""Values one sweep setting lists (its grid's axis), or random samples it draws."""

MAX_SWEEP_SAMPLES = 5_000_000_000
"""Path samples one sweep replays (runs × generations × samples of each run's path) before
it asks to go on (``--yes`` where no terminal can answer): about an hour of one core with
the compiled loop (0.7 µs a sample), 100 hours with the Python loop. The shipped 154-run
sweep replays 523,754; 100,000 runs × 1,000 generations of the four-wave path, 3.4e11."""

MAX_WORKERS_PER_CORE = 2
"""Local worker processes (or LocalCluster workers) of one sweep per core this process may
use (each holds 50-60 MB; more than the cores only share them); never more than its runs."""

MAX_SEED = 2**64 - 1
"""Largest seed of a sweep's runs (numpy's generators take any integer >= 0; the table
stores seeds as uint64)."""

MAX_MASS_CONDITION = 1e12
"""Largest condition number of a model's mass matrix (`profile check` builds the models):
beyond it float64 solves lose more than 12 of their 16 digits (the paper's robot: 1.4e6,
units mixed: kg and kg m²)."""

# --- YAML ------------------------------------------------------------------------------------

MAX_YAML_BYTES = 1 << 20
"""Bytes of one YAML input (profile, spec, operator script, or one attached to an MCAP
file): 1 MiB; the paper's profile is 9 kB."""

MAX_YAML_NODES = 100_000
"""Values of one YAML document, counted with every alias expanded (a "billion laughs"
document asks for 9⁹); the paper's profile has about 200."""

MAX_YAML_DEPTH = 32
"""Nesting depth of one YAML document (mappings and lists within each other); the
profile's deepest value sits at depth 5."""

# --- MCAP ------------------------------------------------------------------------------------

MAX_MCAP_BYTES = 16 << 30
"""Bytes of one MCAP input file (16 GiB), checked before its first byte is read: the
largest file rtcli writes, an adaptive run of 24 h (``--allow-long``), is about 5.3 GB
(61 MB per 1,000 s)."""

MAX_COMPRESSION_RATIO = 50
"""The chunks of an MCAP file may decompress to at most this many times the file's size
(rtcli's own files compress 3-7×, an hour at rest included) ..."""

MIN_CONTENT_ALLOWANCE = 16 << 20
"""... or to this many bytes (16 MiB), whichever is more, so that small files of constant
data still read."""

MAX_CHUNK_BYTES = 1 << 30
"""Uncompressed bytes of one chunk (1 GiB; rtcli writes 1 MiB chunks)."""

MAX_MCAP_DEFINITIONS = 1 << 17
"""Schema and channel records in one MCAP file, repetitions included (ids are 16-bit)."""

MAX_SAMPLE_BYTES = 1 << 20
"""`rtcli inspect` decodes the first message of a channel as a sample up to this size."""

MAX_RECORDING_BYTES = 2 << 30
"""Bytes of a recording's .mcap (a real robot's bag), checked before it is read: an hour of
/joint_states and controller states at 143 Hz takes about 0.3 GiB."""

MAX_RECORDED_JOINTS = 64
"""Joints named in one /joint_states or controller state message of a recording."""


def content_allowance(file_size: int) -> int:
    """Bytes that the chunks of an MCAP file of `file_size` bytes may decompress to."""
    return max(MIN_CONTENT_ALLOWANCE, MAX_COMPRESSION_RATIO * file_size)


def max_samples(allow_long: bool) -> int:
    """The sample limit with or without ``--allow-long``."""
    return MAX_SAMPLES_LONG if allow_long else MAX_SAMPLES


def _hours(samples: int) -> str:
    hours = (samples - 1) * PAPER_SAMPLE_TIME / 3600.0
    return f"{hours:.0f} h" if hours >= 1.0 else f"{hours * 60:.0f} min"


def check_samples(samples: float, what: str, sample_time: float, limit: int = MAX_SAMPLES) -> None:
    """Refuse `samples` (at `sample_time` s) beyond `limit`, before anything is allocated.

    `what` names the request, e.g. "the path of four-waves.yaml"; `samples` may be a float
    (a count computed from a duration, possibly huge or infinite).
    """
    if samples <= limit:
        return
    seconds = (samples - 1) * sample_time
    asked = f"{samples:,.0f}" if math.isfinite(samples) and samples < 1e15 else f"{samples:.3g}"
    duration = (
        f"{seconds:,.1f} s" if math.isfinite(seconds) and seconds < 1e9 else f"{seconds:.3g} s"
    )
    if limit < MAX_SAMPLES_LONG:
        hint: Words = (
            "use ", Option("allow_long", True), f" for up to {MAX_SAMPLES_LONG:,} samples "
            f"({_hours(MAX_SAMPLES_LONG)} at 7 ms), or shorten it",
        )  # fmt: skip
    else:
        hint = "this is rtcli's largest (MAX_SAMPLES_LONG in rtcli/core/limits.py); shorten it"
    raise LimitViolation(
        f"{what} lasts {duration}: {asked} samples at {sample_time * 1e3:g} ms, more than the "
        f"limit of {limit:,} samples ({_hours(limit)} at 7 ms)",
        hint=hint,
    )
