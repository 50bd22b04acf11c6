"""The rule of one parameter value (a finite number in a range, a whole number, a switch, a choice, a vector of
them): the check that gives a one-line reason, and the rule's words for help texts and descriptors.

A rule checks the value as a file, an override or a ROS parameter gives it (YAML or rclpy types), so the
offline loader and the node refuse the same values with the same reason. Rules that tie two fields together
(r < l, the static stability, a shaft section's bore below its diameter) stay in ``params.validate``.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeGuard

__all__ = ["Choice", "Flag", "Real", "Rule", "Text", "Vector", "Whole", "is_number"]


def is_number(value: object) -> TypeGuard[int | float]:
    """True for an int or float that is not a bool (YAML and rclpy give both for numbers)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _g(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Real:
    """A finite number, optionally bounded: ``lo`` <= x (``lo`` < x if ``lo_open``), likewise ``hi``.

    ``lo_text``/``hi_text`` spell a bound where its digits would hide it (``pi``, ``2 pi``); ``unit`` ends the
    range's words ("rad"), ``note`` says why where the bound is a physical fact ("a stiffness loss").
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    lo_text: str | None = None
    hi_text: str | None = None
    unit: str = ""
    note: str = ""

    def problem(self, value: object) -> str | None:
        if not is_number(value) or not math.isfinite(value):
            return "must be a finite number"
        x = float(value)
        below = self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo)
        above = self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi)
        if not (below or above):
            return None
        if self.lo == 0 and not self.lo_open and self.hi is None:
            return "must not be negative" + (f" ({self.note})" if self.note else "")
        return f"must be {self.words()}"

    def words(self) -> str:
        """The range as a rule reads: 'positive', 'from 1 to 1000', 'above 0 and at most 1 (a stiffness loss)'."""
        lo = self.lo_text or (_g(self.lo) if self.lo is not None else "")
        hi = self.hi_text or (_g(self.hi) if self.hi is not None else "")
        unit = f" {self.unit}" if self.unit else ""
        note = f" ({self.note})" if self.note else ""
        if self.lo is None and self.hi is None:
            return "a finite number"
        if self.hi is None:
            if self.lo == 0:
                return ("positive" if self.lo_open else "zero or positive") + note
            return f"{'above' if self.lo_open else 'at least'} {lo}{unit}{note}"
        if self.lo is None:
            return f"{'below' if self.hi_open else 'at most'} {hi}{unit}{note}"
        if not self.lo_open and not self.hi_open:
            return f"from {lo} to {hi}{unit}{note}"
        return (f"{'above' if self.lo_open else 'at least'} {lo} and {'below' if self.hi_open else 'at most'} "
                f"{hi}{unit}{note}")

    def closed_range(self) -> tuple[float, float] | None:
        """(lo, hi) where both bounds are given and included, as a ROS FloatingPointRange can say it; else None."""
        if self.lo is None or self.hi is None or self.lo_open or self.hi_open:
            return None
        return self.lo, self.hi


@dataclass(frozen=True)
class Whole:
    """A whole number >= ``lo`` and, if given, <= ``hi`` (a bool is no number here, nor is 4.0: counts are written
    as counts)."""

    lo: int = 1
    hi: int | None = None

    def problem(self, value: object) -> str | None:
        if (not isinstance(value, int) or isinstance(value, bool) or value < self.lo
                or (self.hi is not None and value > self.hi)):
            return f"must be {self.words()}"
        return None

    def words(self) -> str:
        return f"a whole number >= {self.lo}" if self.hi is None else f"a whole number from {self.lo} to {self.hi}"


@dataclass(frozen=True)
class Flag:
    """true or false."""

    def problem(self, value: object) -> str | None:
        return None if isinstance(value, bool) else "must be true or false"

    def words(self) -> str:
        return "true or false"


@dataclass(frozen=True)
class Choice:
    """One of ``options`` (names)."""

    options: tuple[str, ...]
    note: str = ""

    def problem(self, value: object) -> str | None:
        return None if isinstance(value, str) and value in self.options else f"must be {self.words()}"

    def words(self) -> str:
        return f"one of {', '.join(self.options)}" + (f" ({self.note})" if self.note else "")


@dataclass(frozen=True)
class Text:
    """Any string (a name that no rule constrains)."""

    def problem(self, value: object) -> str | None:
        return None if isinstance(value, str) else "must be text"

    def words(self) -> str:
        return "text"


ItemRule = Real | Choice


@dataclass(frozen=True)
class Vector:
    """A list of ``length`` values, each of ``item``'s rule; its reason names the index (``k_t[5]: ...``)."""

    length: int
    item: ItemRule

    def problem(self, value: object) -> str | None:
        what = "names" if isinstance(self.item, Choice) else "numbers"
        if not isinstance(value, tuple) or len(value) != self.length:
            return f"needs a list of {self.length} {what}"
        return None

    def item_problem(self, value: tuple[object, ...]) -> tuple[int, str] | None:
        """(index, reason) of the first item that breaks the rule, or None."""
        for i, x in enumerate(value):
            problem = self.item.problem(x)
            if problem:
                return i, problem
        return None

    def coerce(self, value: object) -> object:
        """Any sequence (a YAML list, an rclpy array.array) as a tuple, numbers as floats; anything else as it is."""
        if isinstance(value, Sequence) and not isinstance(value, (str, bytes)):
            return tuple(float(x) if is_number(x) else x for x in value)
        return value

    def words(self) -> str:
        return f"a list of {self.length}, each {self.item.words()}"


Rule = Real | Whole | Flag | Choice | Text | Vector
