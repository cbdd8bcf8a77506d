"""Outcomes on disk, keyed by a hash of the full input, so a re-run recomputes only what changed.

The key is the SHA-256 of a canonical JSON of: the point (every field of the bat and the
ball dataclasses, nested materials and sleeves included, the location, the speeds, the
mesh), the solver's version (a hash of the solver package's source and of the module that
defines what an outcome holds) and the versions of numpy, scipy and numba (the last bits of
an eigen-solution may change with them). Floats enter the JSON by repr, which is exact.
An entry is one .npz (the scalars as JSON text, the force history as arrays), written to a
temporary name and renamed, so a reader never sees half an entry; an unreadable entry is
a miss.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import zipfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import TYPE_CHECKING, Any

import solver
from plc.atomicfile import replaced_when_done
from solver.kernelcache import user_cache_root

from .errors import StudyError

if TYPE_CHECKING:
    from .points import Outcome, Point

CACHE_FORMAT = 1  # bump when the layout of an entry changes



def default_cache_dir() -> Path:
    """The user's cache folder for study results."""
    return user_cache_root() / "studies"


@functools.lru_cache(maxsize=1)
def solver_version() -> str:
    """SHA-256 of the solver's Python sources and of points.py, in a fixed order."""
    digest = hashlib.sha256()
    root = Path(solver.__file__).resolve().parent
    files = [(f"solver/{p.relative_to(root).as_posix()}", p) for p in sorted(root.rglob("*.py"))]
    files.append(("machine/studies/points.py", Path(__file__).resolve().with_name("points.py")))
    for name, path in files:
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.lru_cache(maxsize=1)
def library_versions() -> list[str]:
    """numpy, scipy and numba versions: the last bits of a result may change with them."""
    import numpy as np
    import scipy

    # numba's from its installed metadata (its __version__ where there is none): the parent
    # of a sweep hashes points but never runs one, and need not load numba and LLVM for that.
    try:
        numba_version = version("numba")
    except PackageNotFoundError:
        import numba

        numba_version = numba.__version__
    return [np.__version__, scipy.__version__, numba_version]


def canonical(value: Any) -> Any:
    """A JSON-able form of a point: dataclasses by their compared fields, tuples as lists."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: canonical(getattr(value, f.name))
                  for f in dataclasses.fields(value) if f.compare}
        return {"__class__": type(value).__name__, **fields}
    if isinstance(value, tuple | list):
        return [canonical(v) for v in value]
    if isinstance(value, float | int | str | bool) or value is None:
        return value
    raise TypeError(f"cannot hash {type(value).__name__} into a cache key")


def _dumps(value: Any) -> str:
    """The canonical JSON text of a JSON-able value (sorted keys, no spaces, floats by repr)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=True)


def _object_text(fields: dict[str, str]) -> str:
    """The text _dumps gives a dict whose values' texts are `fields` (json.dumps with
    sort_keys writes the keys in order, each as "key":value, comma-separated)."""
    return "{" + ",".join(f"{_dumps(k)}:{fields[k]}" for k in sorted(fields)) + "}"


# The JSON text of the models (bats, balls) last seen, by identity: a sweep's points share
# one bat object, whose text is most of a key's cost. Each entry holds its object, so an id
# is not reused while it is here.
_MODELS: dict[int, tuple[Any, str]] = {}
_MODELS_KEPT = 64


def _model_text(value: Any) -> str:
    seen = _MODELS.get(id(value))
    if seen is None or seen[0] is not value:
        if len(_MODELS) >= _MODELS_KEPT:
            _MODELS.clear()
        seen = _MODELS[id(value)] = (value, _dumps(canonical(value)))
    return seen[1]


def key_text(point: Point) -> str:
    """The canonical JSON document a point's key hashes: format, solver and library
    versions, and the point (canonical() of it); each model's text made once per object."""
    fields = {"__class__": _dumps(type(point).__name__)}
    for f in dataclasses.fields(point):
        if f.compare:
            value = getattr(point, f.name)
            fields[f.name] = (_model_text(value) if dataclasses.is_dataclass(value)
                              else _dumps(canonical(value)))
    return _object_text({"format": _dumps(CACHE_FORMAT), "solver": _dumps(solver_version()),
                         "libraries": _dumps(library_versions()),
                         "point": _object_text(fields)})


def cache_key(point: Point) -> str:
    """The hex SHA-256 that names the outcome of a point."""
    return hashlib.sha256(key_text(point).encode()).hexdigest()


class ResultCache:
    """A folder of outcomes named by cache_key; read() misses on anything unreadable."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def _path(self, key: str) -> Path:
        # Two-character fan-out keeps folders small for large sweeps.
        return self.folder / key[:2] / f"{key}.npz"

    def read(self, key: str) -> Outcome | None:
        """The stored outcome of key, or None if absent or unreadable."""
        import numpy as np

        from .points import Outcome

        path = self._path(key)
        try:
            with np.load(path, allow_pickle=False) as data:
                values = json.loads(str(data["values"]))
                return Outcome(values, data["t_s"].copy(), data["force_N"].copy())
        except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError):
            return None

    def write(self, key: str, outcome: Outcome) -> None:
        """Store an outcome under key, atomically."""
        import numpy as np

        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        # the side file is this process's own (atomicfile.side_file): workers may race
        with replaced_when_done(path, error=StudyError) as tmp:
            np.savez(tmp, values=np.array(json.dumps(outcome.values, allow_nan=True)),
                     t_s=outcome.t_s, force_N=outcome.force_N)
