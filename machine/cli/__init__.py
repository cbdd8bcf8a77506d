"""The `batrig` command line: one module per command group, `main` the entry."""

from typing import TYPE_CHECKING

from machine import lazy_face

if TYPE_CHECKING:
    from .main import main

_NAMES = {
    "main": "main",
}
__all__ = [
    "main",
]
__getattr__, __dir__ = lazy_face(__name__, _NAMES)
