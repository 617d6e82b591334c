"""How results show themselves: in one short line (`repr`, what a REPL or a log prints:
``Sweep(154 runs, 0 diverged, worst arm 3.1e-06 m, …)``), in full as text (`summary()`)
and in a notebook (`_repr_html_`, the summary as preformatted text)."""

from __future__ import annotations

import html
import math
from collections.abc import Mapping

__all__ = ["MAX_REPR", "Shown", "figure", "figures"]

MAX_REPR = 200
"""Characters a result's repr keeps to (a longer headline is cut with '…')."""

UNITS = {"turntable": "rad", "arm": "m", "rotation_motor": "rad"}


class Shown:
    """A result with a one-line `repr` (its `headline`), a `summary()` and an HTML form.

    Dataclasses that derive from it are declared with ``repr=False`` (else their generated
    repr, every field in full, would replace this one)."""

    def headline(self) -> str:
        """What the result is, in one line (the repr's inside)."""
        return ""

    def summary(self) -> str:
        """The result in full, as text (several lines)."""
        return repr(self)

    def __repr__(self) -> str:
        name = type(self).__name__
        text = f"{name}({self.headline()})"
        return text if len(text) <= MAX_REPR else text[: MAX_REPR - 2] + "…)"

    def _repr_html_(self) -> str:
        """A notebook's view: the summary."""
        return f"<pre>{html.escape(self.summary())}</pre>"


def figure(value: float | None, unit: str = "") -> str:
    """A figure in two significant digits (``3.1e-06 m``); '-' for none or NaN."""
    if value is None or math.isnan(value):
        return "-"
    text = f"{value:.2g}"
    return f"{text} {unit}" if unit else text


def figures(values: Mapping[str, float], axes: tuple[str, ...] = ("turntable", "arm")) -> str:
    """'turntable 6.1e-05 rad, arm 4.9e-06 m' of a figure per axis."""
    return ", ".join(f"{axis.replace('_', ' ')} {figure(values[axis], UNITS[axis])}"
                     for axis in axes if axis in values)  # fmt: skip
