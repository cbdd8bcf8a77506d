"""batrig's impact physics: bat and ball models, section properties, beams, FE impact.

Pure: no I/O beyond reading model TOML files, no CAN, no clock.
"""

import importlib
import os
from typing import TYPE_CHECKING, Any

# The linear algebra here is small (a ~200-DOF banded eigenproblem per impact location, the
# response's products): a multithreaded BLAS gains nothing on it (it turned the former 6 ms
# dense eigh into 100-400 ms on a loaded 2-core machine) and makes last bits depend on the
# thread count. One thread unless the user set OPENBLAS/OMP/MKL_NUM_THREADS: the defaults
# pin only a BLAS that loads after this line, so where numpy loaded first the entry points
# hold it to one thread at run time instead (blas.py).
from . import blas  # the standard library only: it runs before the solver loads numpy

blas.pin_environment()

# Compiled kernels are cached by their sources, callees included (see kernelcache).
from .kernelcache import key_cache_by_sources  # noqa: E402

key_cache_by_sources(os.path.dirname(os.path.abspath(__file__)))

if TYPE_CHECKING:
    from .ball import Ball, load_ball
    from .ballmesh import MESH_NAMES
    from .bat import Bat, load_bat
    from .batimpact import BatImpact, bat_impact
    from .catalogue import names
    from .errors import BatrigError, CatalogueError, ModelError
    from .fitball import fit_ball
    from .summary import bat_summary
    from .wall import wall_impact

# The public names, each imported from its module on first use (PEP 562), so that
# `import solver` stays cheap (python-can's can/__init__.py does the same).
_NAMES = {
    "Ball": "ball",
    "Bat": "bat",
    "BatImpact": "batimpact",
    "BatrigError": "errors",
    "CatalogueError": "errors",
    "MESH_NAMES": "ballmesh",
    "ModelError": "errors",
    "bat_impact": "batimpact",
    "bat_summary": "summary",
    "fit_ball": "fitball",
    "load_ball": "ball",
    "load_bat": "bat",
    "names": "catalogue",
    "wall_impact": "wall",
}
__all__ = [
    "Ball",
    "Bat",
    "BatImpact",
    "BatrigError",
    "CatalogueError",
    "MESH_NAMES",
    "ModelError",
    "bat_impact",
    "bat_summary",
    "fit_ball",
    "load_ball",
    "load_bat",
    "names",
    "wall_impact",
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
