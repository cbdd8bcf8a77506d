"""The emulated bat-testing machine and the product's face: plant, devices, sessions, CLI."""

import importlib
import sys
from pathlib import Path
from typing import Any

# solver/__init__ pins BLAS to one thread; it must run before anything here loads numpy.
import solver  # noqa: F401
from solver.kernelcache import key_cache_by_sources

# machine's kernels call each other and read plc's constants: key numba's cache by them too.
_HERE = Path(__file__).resolve().parent
key_cache_by_sources(_HERE, _HERE.parent / "plc")


def lazy_face(package: str, names: dict[str, str]) -> tuple[Any, Any]:
    """A sub-package's module `__getattr__` and `__dir__` (PEP 562): each public name
    imported from its module (`names[name]`, relative to `package`) on first use."""

    def get_attr(name: str) -> Any:
        try:
            module = names[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        setattr(sys.modules[package], name, value)
        return value

    def list_names() -> list[str]:
        return sorted({*vars(sys.modules[package]), *names})

    return get_attr, list_names
