"""Range checks of a config section: each section's ``problems()`` lists what is out of range.

A problem is ``(field, "field 'x' expected ..., got ...")``, so that the trainer's config can
name every bad field at once and where its value came from (:func:`policies.config.validate_config`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Sequence

__all__ = ["FieldChecks"]


class FieldChecks:
    """The problems found so far in one section's ``values`` (a dataclass instance's fields)."""

    def __init__(self, section: Any) -> None:
        self.values = {f.name: getattr(section, f.name) for f in dataclasses.fields(section)}
        self.problems: list[tuple[str, str]] = []

    def bad(self, name: str, expected: str) -> None:
        """Record that field ``name`` is not ``expected``."""
        self.problems.append((name, f"field {name!r} expected {expected}, got {self.values[name]!r}"))

    def number(self, name: str) -> float | None:
        """The field as a finite float, ``None`` when it is not one (a bool is not a number)."""
        v = self.values[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return None
        return float(v)

    def numbers(self, names: Sequence[str], ok: Callable[[float], bool], expected: str) -> None:
        """Each of ``names`` a finite number for which ``ok`` holds."""
        for name in names:
            v = self.number(name)
            if v is None or not ok(v):
                self.bad(name, expected)

    def integers(self, *names: str, low: int) -> None:
        """Each of ``names`` a whole number ``>= low``."""
        self.numbers(names, lambda v: v >= low and v == int(v), f"an integer >= {low}")

    def positive(self, *names: str) -> None:
        self.numbers(names, lambda v: v > 0, "a finite number > 0")

    def non_negative(self, *names: str) -> None:
        self.numbers(names, lambda v: v >= 0, "a finite number >= 0")

    def probability(self, *names: str, nullable: bool = False) -> None:
        """Each of ``names`` in ``[0, 1]`` (or ``None`` with ``nullable``)."""
        names = tuple(n for n in names if not (nullable and self.values[n] is None))
        self.numbers(names, lambda v: 0 <= v <= 1, "a probability in [0, 1]" + (" or null" if nullable else ""))

    def one_of(self, name: str, choices: Sequence[str]) -> None:
        if self.values[name] not in choices:
            self.bad(name, "one of " + ", ".join(choices))

    def flags(self, *names: str) -> None:
        """Each of ``names`` ``True`` or ``False``."""
        for name in names:
            if not isinstance(self.values[name], bool):
                self.bad(name, "true or false")
