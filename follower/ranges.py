"""Sane ranges of numeric parameters, checked in the ``validate()`` of each params class.

Every numeric field a scene can set has a documented range: a value outside it (NaN and
infinities are outside every range) is a user error naming the field and the range, before
anything is built. A range is written as a :class:`Range` in the ``validate()`` that checks
it, next to the field's meaning::

    check_ranges(self, "LidarParams", {
        "num_beams": Range(1, 3600, integer=True),
        "max_range_m": Range(0.0, 100.0, open_low=True),
    })
"""

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Range:
    """The closed interval [low, high] (``open_low``: (low, high]); ``integer``: whole
    numbers only."""

    low: float
    high: float
    open_low: bool = False
    integer: bool = False

    def contains(self, value) -> bool:
        if isinstance(value, bool) or not isinstance(value, int | float):
            return False
        if not math.isfinite(value):
            return False
        if self.integer and int(value) != value:
            return False
        above = value > self.low if self.open_low else value >= self.low
        return above and value <= self.high

    def __str__(self) -> str:
        kind = "an integer" if self.integer else "a number"
        if self.open_low and self.low == 0:
            return f"a positive {kind[kind.index(' ') + 1:]} at most {self.high:g}"
        text = f"{'(' if self.open_low else '['}{self.low:g}, {self.high:g}]"
        return f"an integer in {text}" if self.integer else f"in {text}"


def check_range(owner: str, name: str, value, allowed: Range) -> None:
    """Raises ValueError ``"<owner>.<name> must be in [low, high], got <value>"``."""
    if not allowed.contains(value):
        raise ValueError(f"{owner}.{name} must be {allowed}, got {value!r}")


def check_ranges(obj, owner: str, ranges: dict[str, Range]) -> None:
    """:func:`check_range` on each named field of ``obj`` (a list field: on every item)."""
    for name, allowed in ranges.items():
        value = getattr(obj, name)
        if isinstance(value, list | tuple):
            for i, item in enumerate(value):
                check_range(owner, f"{name}[{i}]", item, allowed)
        else:
            check_range(owner, name, value, allowed)
