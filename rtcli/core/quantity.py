"""Declaring a dataclass field as a physical quantity: its unit and its admissible range.

The strict YAML loader (`rtcli.io.strict_yaml`) reads this metadata to refuse
non-physical values, naming the key path, the value and what was expected.
"""

from __future__ import annotations

import dataclasses
from dataclasses import Field
from typing import Any


@dataclasses.dataclass(frozen=True)
class Bounds:
    """Admissible range of a scalar: `gt < v`, `ge <= v`, `v <= le`, `v < lt` (None: open)."""

    gt: float | None = None
    ge: float | None = None
    le: float | None = None
    lt: float | None = None

    def violation(self, value: float) -> str | None:
        """Why `value` is outside the range, or None when it is inside."""
        if self.gt is not None and not value > self.gt:
            return f"> {self.gt:g}"
        if self.ge is not None and not value >= self.ge:
            return f">= {self.ge:g}"
        if self.le is not None and not value <= self.le:
            return f"<= {self.le:g}"
        if self.lt is not None and not value < self.lt:
            return f"< {self.lt:g}"
        return None


POSITIVE = Bounds(gt=0.0)
NON_NEGATIVE = Bounds(ge=0.0)
ANY = Bounds()


def quantity(unit: str, bounds: Bounds = POSITIVE, default: Any = dataclasses.MISSING) -> Any:
    """A dataclass field holding a number in `unit` (SI), restricted to `bounds`."""
    metadata = {"unit": unit, "bounds": bounds}
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def field_unit(f: Field[Any]) -> str:
    """The unit declared for a field, '' when none."""
    return str(f.metadata.get("unit", ""))


def field_bounds(f: Field[Any]) -> Bounds:
    """The bounds declared for a field; fields without metadata accept any finite number."""
    bounds = f.metadata.get("bounds", ANY)
    assert isinstance(bounds, Bounds)
    return bounds
