"""The machine as data: its TOML file read into frozen dataclasses (SI)."""

from typing import TYPE_CHECKING

from machine import lazy_face

if TYPE_CHECKING:
    from .grid import parse_grid
    from .machine import DATA, MachineConfig, load_machine, resolve_machine

_NAMES = {
    "DATA": "machine",
    "MachineConfig": "machine",
    "load_machine": "machine",
    "parse_grid": "grid",
    "resolve_machine": "machine",
}
__all__ = [
    "DATA",
    "MachineConfig",
    "load_machine",
    "parse_grid",
    "resolve_machine",
]
__getattr__, __dir__ = lazy_face(__name__, _NAMES)
