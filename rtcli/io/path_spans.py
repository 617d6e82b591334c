"""The spans of a path (its motion segments and its waves, [start, end] in s) as a file's
``path`` metadata holds them: written to 1 ns, read back checked (bounded in number,
finite, in order, within the path)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_PATH_SEGMENTS

__all__ = ["SPAN_TOLERANCE", "read_spans", "spans_text"]


def spans_text(values: Array) -> str:
    """The JSON text of (S, 2) spans, to 1 ns."""
    return json.dumps([[round(float(a), 9), round(float(b), 9)] for a, b in values])


SPAN_TOLERANCE = 1e-6
"""s: how far a span may reach beyond its path (spans are written to 1 ns)."""


def read_spans(text: str, what: str, path: Path, t: Array) -> Array:
    """(S, 2) [start, end] spans of a ``path`` record: at most `MAX_PATH_SEGMENTS`, finite,
    each start before its end, in order without overlap, within the path's times `t`."""
    try:
        data = np.array(json.loads(text), dtype=float).reshape(-1, 2)
    except (ValueError, TypeError, RecursionError) as exc:
        raise InvalidInputError(
            f"{path}: metadata 'path.{what}' is not a list of spans: {str(exc)[:80]}"
        ) from None
    if data.shape[0] > MAX_PATH_SEGMENTS:
        raise InvalidInputError(
            f"{path}: metadata 'path.{what}' lists {data.shape[0]:,} spans; a path has at "
            f"most MAX_PATH_SEGMENTS = {MAX_PATH_SEGMENTS:,}"
        )
    if not np.all(np.isfinite(data)) or np.any(data[:, 1] < data[:, 0]):
        raise InvalidInputError(
            f"{path}: metadata 'path.{what}' holds a span that is not finite or ends before "
            "it starts"
        )
    if np.any(data[1:, 0] < data[:-1, 1] - SPAN_TOLERANCE):
        raise InvalidInputError(
            f"{path}: metadata 'path.{what}' holds spans out of order or overlapping"
        )
    end = float(t[-1]) if t.shape[0] else 0.0
    if data.shape[0] and (data[0, 0] < -SPAN_TOLERANCE or data[-1, 1] > end + SPAN_TOLERANCE):
        raise InvalidInputError(
            f"{path}: metadata 'path.{what}' holds a span beyond the path (0 to {end:g} s)"
        )
    return data
