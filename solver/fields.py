"""Reading typed, range-checked fields out of parsed TOML tables, with clear messages."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

from .errors import ModelError


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, turning syntax errors into one-line ModelErrors."""
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise ModelError(f"{path}: cannot read ({exc.strerror})") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{path}: not valid TOML ({exc})") from exc


def number(
    table: dict[str, Any],
    key: str,
    where: str,
    *,
    minimum: float | None = 0.0,
    strict: bool = True,
    default: float | None = None,
) -> float:
    """A finite number from `table[key]`; > minimum when strict, >= minimum otherwise."""
    if key not in table:
        if default is not None:
            return default
        raise ModelError(f"{where}: missing field '{key}'")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ModelError(f"{where}: field '{key}' = {value!r} is not a number")
    value = float(value)
    if not math.isfinite(value):
        raise ModelError(f"{where}: field '{key}' = {value} is not finite")
    if minimum is not None:
        if strict and value <= minimum:
            raise ModelError(f"{where}: field '{key}' = {value:g} must be > {minimum:g}")
        if not strict and value < minimum:
            raise ModelError(f"{where}: field '{key}' = {value:g} must be >= {minimum:g}")
    return value


def text(table: dict[str, Any], key: str, where: str, default: str | None = None) -> str:
    """A string field from `table[key]`."""
    if key not in table:
        if default is not None:
            return default
        raise ModelError(f"{where}: missing field '{key}'")
    value = table[key]
    if not isinstance(value, str):
        raise ModelError(f"{where}: field '{key}' = {value!r} is not a string")
    return value


def pairs(table: dict[str, Any], key: str, where: str) -> tuple[tuple[float, float], ...]:
    """A list of [x, y] number pairs, x strictly increasing, y >= 0."""
    raw = table.get(key)
    if not isinstance(raw, list) or len(raw) < 2:
        raise ModelError(f"{where}: field '{key}' must be a list of at least two [x, y] pairs")
    out: list[tuple[float, float]] = []
    for i, item in enumerate(raw):
        ok = (
            isinstance(item, list)
            and len(item) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in item)
            and all(math.isfinite(float(v)) for v in item)
        )
        if not ok:
            raise ModelError(f"{where}: {key}[{i}] = {item!r} is not an [x, y] pair of numbers")
        x, y = float(item[0]), float(item[1])
        if y < 0:
            raise ModelError(f"{where}: {key}[{i}] = [{x:g}, {y:g}] has a negative value")
        if out and x <= out[-1][0]:
            raise ModelError(
                f"{where}: {key}[{i}] x = {x:g} mm is not greater than the previous "
                f"{out[-1][0]:g} mm (the table must increase in x)"
            )
        out.append((x, y))
    return tuple(out)
