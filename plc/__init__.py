"""The test machine's controller: scan-cycle runtime and test sequence, talking only CAN."""

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .config import PlcConfig, load_config, write_config
    from .errors import PlcConfigError, PlcError
    from .events import Event, Level
    from .fieldbus import database
    from .runtime import ScanRuntime
    from .sequence import ShotSequence
    from .states import Command, Mode, State

# The public names, each imported from its module on first use (PEP 562), so that
# `import plc` stays cheap (python-can's can/__init__.py does the same).
_NAMES = {
    "Event": "events",
    "Command": "states",
    "Mode": "states",
    "PlcConfig": "config",
    "Level": "events",
    "PlcConfigError": "errors",
    "PlcError": "errors",
    "ScanRuntime": "runtime",
    "ShotSequence": "sequence",
    "State": "states",
    "database": "fieldbus",
    "load_config": "config",
    "write_config": "config",
}
__all__ = [
    "Command",
    "Event",
    "Level",
    "Mode",
    "PlcConfig",
    "PlcConfigError",
    "PlcError",
    "ScanRuntime",
    "ShotSequence",
    "State",
    "database",
    "load_config",
    "write_config",
]


def __getattr__(name: str) -> Any:
    """A public name of the package, imported from its module on first use."""
    try:
        module = _NAMES[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names and the public names not yet imported."""
    return sorted({*globals(), *_NAMES})
