"""Sweep specs (YAML in) and sweep tables (MCAP, CSV and Parquet out; MCAP in).

A spec is read as strictly as a profile: unknown or missing keys, wrong types and values
out of range are all reported at once, ``FILE: key.path: message``. The table is the
topic ``/sweep/runs`` of `rtcli_msgs/msg/SweepRun` messages (one per run, run k logged at
k ms), which every ROS 2 MCAP reader decodes; CSV and Parquet hold the same columns
(`rtcli.core.study.sweep.COLUMNS`) for pandas and polars. The same table gives the same bytes.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_SWEEP_RUNS
from rtcli.core.study.sweep import (
    COLUMN_NAMES,
    COLUMNS,
    OUTCOMES,
    Defaults,
    Row,
    SweepSpec,
    SweepTable,
    sweep_problems,
)
from rtcli.io.mcap import McapContents, McapOutput
from rtcli.io.ros2_types import SWEEP_RUN
from rtcli.io.shipped import check_kind, missing_file_error, resolve
from rtcli.io.strict_yaml import load_dataclass, parse_yaml, read_yaml_file

SWEEP_TOPIC = "/sweep/runs"
SWEEP_ATTACHMENT = "sweep.yaml"
ROW_PERIOD_NS = 1_000_000
"""Run k of a sweep is logged at k × 1 ms (a table has no time axis; viewers need one)."""
TABLE_FORMATS = {".csv": "csv", ".parquet": "parquet"}


@dataclass(frozen=True)
class LoadedSweep:
    """A validated sweep spec, the file it came from and its text (attached to outputs)."""

    spec: SweepSpec
    source: Path
    text: str


def load_sweep(file: Path, defaults: Defaults) -> LoadedSweep:
    """Load and validate a sweep spec file (a shipped one by its name) against the
    profile's limits and defaults; every problem in one `ProfileError`."""
    file = resolve(file, "sweeps")
    text = read_yaml_file(file, "sweep spec", lambda: missing_file_error(file, "sweep spec"))
    data = parse_yaml(text, str(file))
    check_kind(data, str(file), "sweep spec")
    spec = load_dataclass(SweepSpec, data, str(file), lambda s: sweep_problems(s, defaults))
    return LoadedSweep(spec, file, text)


# --- the table in MCAP ------------------------------------------------------------------------


def write_table(out: McapOutput, table: SweepTable) -> None:
    """The table as /sweep/runs."""
    t_ns = np.arange(len(table.rows), dtype=np.int64) * ROW_PERIOD_NS
    out.write_messages(SWEEP_TOPIC, SWEEP_RUN, t_ns, list(table.records()))


def read_table(contents: McapContents) -> SweepTable:
    """The table of a sweep file, validated: runs numbered 0 … N−1 in order and logged at
    their place, N within MAX_SWEEP_RUNS, known outcomes (a damaged or altered file is an
    `InvalidInputError` naming it)."""
    topic = next((t for t in contents.topics if t.topic == SWEEP_TOPIC), None)
    if topic is None:
        raise InvalidInputError(f"{contents.path}: holds no {SWEEP_TOPIC}; not a sweep file")
    if topic.count > MAX_SWEEP_RUNS:
        raise InvalidInputError(
            f"{contents.path}: {topic.count:,} runs in {SWEEP_TOPIC}, more than "
            f"MAX_SWEEP_RUNS = {MAX_SWEEP_RUNS:,} (rtcli/core/limits.py)"
        )
    t_ns, messages = contents.messages(SWEEP_TOPIC, SWEEP_RUN)
    rows = []
    for k, message in enumerate(messages):
        row = tuple(message[name] for name in COLUMN_NAMES)
        problem = _row_problem(row, k, int(t_ns[k]))
        if problem:
            raise InvalidInputError(
                f"{contents.path}: {SWEEP_TOPIC} message {k}: {problem}",
                hint="a sweep file that rtcli wrote keeps its rows: it was altered or damaged",
            )
        rows.append(tuple(_python(v) for v in row))
    return SweepTable(tuple(rows))


def _row_problem(row: Row, k: int, t_ns: int) -> str | None:
    values = dict(zip(COLUMN_NAMES, row, strict=True))
    if values["index"] != k or t_ns != k * ROW_PERIOD_NS:
        return f"run {values['index']} logged at {t_ns} ns, expected run {k} at {k} ms"
    if values["outcome"] not in OUTCOMES:
        return f"outcome {values['outcome']!r}, expected one of {', '.join(OUTCOMES)}"
    if values["outcome"] == "ok" and not math.isfinite(values["rms_turntable"]):
        return "a run that replayed has no RMS error"
    return None


def _python(value: Any) -> Any:
    """numpy scalars of a decoded message as Python's (bool, int, float, str)."""
    return value.item() if isinstance(value, np.generic) else value


# --- CSV and Parquet ----------------------------------------------------------------------------


def table_format(path: Path) -> str:
    """'csv' or 'parquet' from the file's extension; InvalidInputError otherwise."""
    fmt = TABLE_FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InvalidInputError(
            f"--table {path}: unknown table format {path.suffix or '(no extension)'!r}; "
            f"expected one of {', '.join(TABLE_FORMATS)}"
        )
    return fmt


def table_bytes(table: SweepTable, fmt: str) -> bytes:
    """The table as CSV (floats as Python writes them: read back exactly; NaN as 'nan',
    booleans 'true'/'false') or Parquet (typed columns, zstd; needs pyarrow)."""
    if fmt == "csv":
        return _csv(table.rows)
    return _parquet(table)


def _csv(rows: Sequence[Row]) -> bytes:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMN_NAMES)
    for row in rows:
        writer.writerow(
            ("true" if v else "false") if isinstance(v, bool) else repr(v) if isinstance(v, float)
            else v for v in row
        )  # fmt: skip
    return buffer.getvalue().encode("utf-8")


def _parquet(table: SweepTable) -> bytes:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise InvalidInputError(
            "--table *.parquet needs pyarrow, which is not installed",
            hint="pip install 'rtcli[parquet]', or write --table FILE.csv",
        ) from None
    kinds = {"uint32": pa.uint32(), "uint64": pa.uint64(), "float64": pa.float64(),
             "bool": pa.bool_(), "string": pa.string()}  # fmt: skip
    arrays = [
        pa.array([row[i] for row in table.rows], type=kinds[c.kind]) for i, c in enumerate(COLUMNS)
    ]
    schema = pa.schema(
        [pa.field(c.name, kinds[c.kind], metadata={"unit": c.unit, "doc": c.doc}) for c in COLUMNS]
    )
    buffer = io.BytesIO()
    pq.write_table(pa.Table.from_arrays(arrays, schema=schema), buffer, compression="zstd")
    return buffer.getvalue()
