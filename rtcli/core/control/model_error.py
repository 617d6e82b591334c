"""How wrong the control model is made on purpose: each group of its parameters × (1 + F).

`--model-error -0.3` makes every group 30 % low, the paper's robustness test (§4.3); a
group can be set on its own (`inertia=-0.3`) or exempted (`-0.3,back_emf=0`: everything
30 % low but the back-EMF constant, which the adaptation's b1 terms learn almost exactly
and which makes the test easier than it looks). The groups:

* inertia — every mass and moment of inertia (M and ∂M/∂x of the control model);
* stiffness — the springs (K, ∂K/∂x: the gear train's windup follows);
* damping — the viscous friction (D);
* friction — the Coulomb friction levels (the control model knows none by default);
* back_emf — the motors' back-EMF constant Ke.

The text form, in files and on the command line, is a comma-separated list of items,
each `F` (every group) or `GROUP=F` (one group, later items over earlier ones):
"-0.3", "inertia=-0.3", "-0.3,back_emf=0". `text` gives the shortest such form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

GROUPS: tuple[str, ...] = ("inertia", "stiffness", "damping", "friction", "back_emf")


class ModelErrorSyntaxError(ValueError):
    """A model error's text that does not parse (the message says why)."""


@dataclass(frozen=True)
class ModelError:
    """The relative error F of each group of the control model's parameters (the model's
    value is (1 + F) × the robot's; F > −1)."""

    inertia: float = 0.0
    stiffness: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    back_emf: float = 0.0

    @staticmethod
    def uniform(value: float) -> ModelError:
        """Every group off by `value`."""
        return ModelError(*(float(value),) * len(GROUPS))

    def factor(self, group: str) -> float:
        """1 + F of one group."""
        return 1.0 + float(getattr(self, group))

    @property
    def values(self) -> tuple[float, ...]:
        """F of each group, in `GROUPS` order."""
        return tuple(float(getattr(self, g)) for g in GROUPS)

    @property
    def uniform_value(self) -> float | None:
        """F when every group is off by the same F, else None."""
        first = self.values[0]
        return first if all(v == first for v in self.values) else None

    @property
    def exact(self) -> bool:
        """True for the model of the robot itself (every F = 0)."""
        return not any(self.values)

    def text(self) -> str:
        """The shortest text form (`parse_model_error` reads it back to the same value)."""
        if self.uniform_value is not None:
            return repr(self.uniform_value)
        counts: dict[float, int] = {}
        for v in self.values:
            counts[v] = counts.get(v, 0) + 1
        base = max(counts, key=lambda v: (counts[v], v == 0.0))
        items = [] if base == 0.0 else [repr(base)]
        items += [f"{g}={v!r}" for g, v in zip(GROUPS, self.values, strict=True) if v != base]
        return ",".join(items)

    def problems(self) -> list[str]:
        """Each group whose factor 1 + F is not a finite number > 0."""
        return [
            f"{g}={v:g}: expected a number > -1 (the model's value is (1 + F) × the robot's)"
            for g, v in zip(GROUPS, self.values, strict=True)
            if not (math.isfinite(v) and v > -1.0)
        ]


EXACT = ModelError()
"""No model error: the control model of the robot itself."""


def parse_model_error(text: str) -> ModelError:
    """The ModelError of a text form (see the module's docstring); ModelErrorSyntaxError
    naming what does not parse."""
    error = ModelError()
    items = [item.strip() for item in text.split(",")]
    if not text.strip() or any(not item for item in items):
        raise ModelErrorSyntaxError(
            f"{text!r}: expected F, GROUP=F or a comma-separated list of them "
            f"(groups: {', '.join(GROUPS)})"
        )
    for item in items:
        group, _, value = item.rpartition("=")
        if group and not value.strip():
            raise ModelErrorSyntaxError(f"{text!r}: {item!r} has no value")
        number = _number(value.strip(), text)
        if not group:
            error = ModelError.uniform(number)
        elif group.strip() in GROUPS:
            error = replace(error, **{group.strip(): number})
        else:
            raise ModelErrorSyntaxError(
                f"{text!r}: unknown group {group.strip()!r}; expected one of {', '.join(GROUPS)}"
            )
    return error


def _number(value: str, text: str) -> float:
    try:
        number = float(value)
    except ValueError:
        raise ModelErrorSyntaxError(f"{text!r}: {value!r} is not a number") from None
    if not math.isfinite(number):
        raise ModelErrorSyntaxError(f"{text!r}: {value!r} is not a finite number")
    return number


def model_error_of(value: float | str | ModelError) -> ModelError:
    """A ModelError from a number (every group), a text form or a ModelError itself."""
    if isinstance(value, ModelError):
        return value
    if isinstance(value, str):
        return parse_model_error(value)
    return ModelError.uniform(float(value))
