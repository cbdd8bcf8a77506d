"""Reading the machine's TOML tables strictly: known keys only, numbers in range, clear lines."""

from __future__ import annotations

import math
from typing import Any

from solver.errors import ModelError
from solver.fields import number, text

__all__ = ["Section", "ModelError"]


class Section:
    """One TOML table of the machine file; every key must be read, unknown keys are errors."""

    def __init__(self, data: Any, file: str, table: str = "") -> None:
        self.file = file
        self.table = table
        if not isinstance(data, dict):
            raise ModelError(f"{self._label()}: must be a table")
        self.data = data
        self._read: set[str] = set()

    def sub(self, key: str) -> Section:
        """A sub-table (required)."""
        self._read.add(key)
        if key not in self.data:
            raise ModelError(f"{self._label()}: missing table [{key}]")
        return Section(self.data[key], self.file, f"{self.table}.{key}" if self.table else key)

    def num(
        self,
        key: str,
        *,
        minimum: float | None = 0.0,
        strict: bool = True,
        maximum: float | None = None,
        default: float | None = None,
    ) -> float:
        """A finite number; > minimum when strict, >= otherwise; <= maximum if given."""
        self._read.add(key)
        value = number(self.data, key, self._label(), minimum=minimum, strict=strict,
                       default=default)
        if maximum is not None and value > maximum:
            raise ModelError(f"{self._label()}: field '{key}' = {value:g} must be <= {maximum:g}")
        return value

    def fraction(self, key: str, *, default: float | None = None, open_top: bool = True) -> float:
        """A number in [0, 1) (or [0, 1] when open_top is False)."""
        value = self.num(key, minimum=0.0, strict=False, default=default)
        if value > 1.0 or (open_top and value == 1.0):
            top = "1 (excluded)" if open_top else "1"
            raise ModelError(f"{self._label()}: field '{key}' = {value:g} must lie in 0..{top}")
        return value

    def text(self, key: str, default: str | None = None, choices: tuple[str, ...] = ()) -> str:
        """A string, one of choices when given."""
        self._read.add(key)
        value = text(self.data, key, self._label(), default=default)
        if choices and value not in choices:
            raise ModelError(
                f"{self._label()}: {key} = '{value}' must be one of {', '.join(choices)}"
            )
        return value

    def numbers(self, key: str, *, minimum: float = 0.0) -> tuple[float, ...]:
        """A non-empty, strictly increasing list of numbers >= minimum."""
        self._read.add(key)
        raw = self.data.get(key)
        ok = isinstance(raw, list) and len(raw) >= 2 and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in raw
        )
        if not ok:
            raise ModelError(f"{self._label()}: field '{key}' must be a list of 2 or more numbers")
        vals = tuple(float(v) for v in raw)
        if vals[0] < minimum or any(b <= a for a, b in zip(vals, vals[1:], strict=False)):
            raise ModelError(
                f"{self._label()}: field '{key}' must increase and start at >= {minimum:g}"
            )
        return vals

    def raw(self, key: str) -> Any:
        """The raw value of a key (marks it read), or None."""
        self._read.add(key)
        return self.data.get(key)

    def done(self) -> None:
        """Refuse keys that were never read: a typo must not pass silently."""
        extra = sorted(set(self.data) - self._read)
        if extra:
            raise ModelError(f"{self._label()}: unknown field '{extra[0]}'")

    def _label(self) -> str:
        return f"{self.file} [{self.table}]" if self.table else self.file
