"""Whole studies on disk: a study's output (rows, checks, notes, its PNG) keyed by its settings
and the code that makes it, so a run that the cache answers whole draws nothing.

The point cache (cache.py) spares the solver; this spares the rest of a study: its analysis
and matplotlib (loading it and drawing ten figures are most of a run that computes nothing).
The key is the SHA-256 of a canonical JSON of: the study's name, the run's settings (every
field, the user's bats whole), the sources and data of solver/ and of machine/studies/ and
machine/units.py, and the versions of numpy, scipy, numba, matplotlib and Pillow. Figures
are drawn in matplotlib's default style, so a user's matplotlibrc cannot make a stored PNG
differ from a fresh one. An entry also lists the point keys the study ran, in order, so a run
from it counts points (from the cache, shared) as a run from the point cache does. An entry
is one JSON file written to a side file and renamed; an unreadable entry is a miss, and an
output holding a value the JSON cannot carry exactly is not stored.
"""

from __future__ import annotations

import base64
import dataclasses
import functools
import hashlib
import json
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import ExitStack, contextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, cast

from plc.atomicfile import open_replacing

from . import NAMES, STATIC, study_module
from .cache import canonical
from .errors import StudyError
from .output import Check, StudyOutput, write_study
from .runner import Progress, Runner
from .settings import StudySettings

STUDY_FORMAT = 1  # bump when the layout of an entry changes
LIBRARIES = ("numpy", "scipy", "numba", "matplotlib", "pillow")
FILE_WRITERS = 4  # threads that store finished studies and write their files
_TUPLE = "__tuple__"  # the JSON object that stands for a tuple (JSON has only lists)


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """SHA-256 of every file of solver/ (sources and catalogue data), of machine/studies/*.py
    and of machine/units.py, in a fixed order."""
    here = Path(__file__).resolve().parent
    machine = here.parent
    solver_root = machine.parent / "solver"
    files = [p for p in sorted(solver_root.rglob("*"))
             if p.is_file() and "__pycache__" not in p.parts]
    files += sorted(here.glob("*.py")) + [machine / "units.py"]
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.relative_to(machine.parent).as_posix().encode() + b"\0"
                      + path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.lru_cache(maxsize=1)
def library_versions() -> dict[str, str | None]:
    """The installed versions of the libraries a study's numbers and pixels depend on."""
    # Read from the installed metadata: importing numba and matplotlib to ask them would
    # cost more than a whole run from the cache.
    out: dict[str, str | None] = {}
    for name in LIBRARIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def study_key(name: str, settings: StudySettings) -> str:
    """The hex SHA-256 that names the stored output of study `name` run with `settings`."""
    doc = {"format": STUDY_FORMAT, "study": name, "settings": canonical(settings),
           "code": code_version(), "libraries": library_versions()}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _encode(value: Any) -> Any:
    """value as JSON that decodes to an equal value of the same kinds (tuples stay tuples).

    :raises TypeError: for anything JSON would not carry exactly.
    """
    if value is None or isinstance(value, str | bool):
        return value
    if hasattr(value, "dtype") and getattr(value, "shape", None) == ():
        value = value.item()  # a numpy scalar: the Python number it holds
        if isinstance(value, bool):
            return value
    if isinstance(value, int | float):
        return value
    if isinstance(value, list):
        return [_encode(v) for v in value]
    if isinstance(value, tuple):
        return {_TUPLE: [_encode(v) for v in value]}
    if isinstance(value, dict) and all(isinstance(k, str) for k in value) and _TUPLE not in value:
        return {k: _encode(v) for k, v in value.items()}
    raise TypeError(f"cannot store {type(value).__name__} in a study entry")


def _decoded(obj: dict[str, Any]) -> Any:
    return tuple(obj[_TUPLE]) if obj.keys() == {_TUPLE} else obj


@dataclasses.dataclass(frozen=True)
class StudyEntry:
    """A stored study: its output (the figure as PNG bytes) and the point keys it ran."""

    output: StudyOutput
    points: tuple[str, ...]


class StudyStore:
    """A folder of study entries named by study_key; read() misses on anything unreadable."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def holds(self, key: str) -> bool:
        """True if an entry of key is stored (readable or not)."""
        return self._path(key).is_file()

    def read(self, key: str) -> StudyEntry | None:
        """The stored entry of key, or None if absent or unreadable."""
        try:
            doc = json.loads(self._path(key).read_text(encoding="utf-8"), object_hook=_decoded)
            o = doc["output"]
            png = None if doc["png"] is None else base64.b64decode(doc["png"], validate=True)
            output = StudyOutput(
                name=o["name"], title=o["title"], conditions=o["conditions"], rows=o["rows"],
                derived=o["derived"], checks=[Check(**c) for c in o["checks"]],
                notes=o["notes"], png=png)
            return StudyEntry(output, tuple(doc["points"]))
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def write(self, key: str, entry: StudyEntry) -> bool:
        """Store an entry under key, atomically; False (nothing written) if its output holds a
        value that JSON cannot carry exactly."""
        o = entry.output
        try:
            doc = {"format": STUDY_FORMAT, "points": list(entry.points),
                   "png": None if o.png is None else base64.b64encode(o.png).decode(),
                   "output": _encode({
                       "name": o.name, "title": o.title, "conditions": o.conditions,
                       "rows": o.rows, "derived": o.derived,
                       "checks": [dataclasses.asdict(c) for c in o.checks], "notes": o.notes})}
        except TypeError:
            return False
        text = json.dumps(doc, allow_nan=True, separators=(",", ":"))
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        # the side file is this process's own (atomicfile.side_file): runs may race
        with open_replacing(path, "w", encoding="utf-8", error=StudyError) as fh:
            fh.write(text)
        return True


@contextmanager
def _default_style() -> Iterator[None]:
    """matplotlib's default style for the block, whatever the user's matplotlibrc says."""
    from matplotlib import style

    with style.context("default"):
        yield


def must_compute(names: list[str], settings: StudySettings, store: StudyStore | None,
                 read: bool = True) -> bool:
    """True if running these studies will send points to the solver (some study that does is
    not stored): the caller may start the workers early."""
    todo = [n for n in names if n not in STATIC]
    if store is None or not read:
        return bool(todo)
    return any(not store.holds(study_key(n, settings)) for n in todo)


@dataclasses.dataclass(frozen=True)
class _Ran:
    """A study run (its figure not drawn yet) or read from the store, with its point keys."""

    output: StudyOutput
    key: str | None
    points: tuple[str, ...]
    stored: bool


def _stored(name: str, settings: StudySettings, runner: Runner, progress: Progress | None,
            store: StudyStore | None, read: bool) -> tuple[str | None, _Ran | None]:
    """(study `name`'s key, its entry from the store if it holds it and `read`, else None); a
    stored study's points are counted on the runner."""
    if name not in NAMES:
        raise StudyError(f"no study '{name}': use one of {', '.join(NAMES)}")
    key = study_key(name, settings) if store is not None else None
    if store is not None and key is not None and read:
        entry = store.read(key)
        if entry is not None:
            runner.account(entry.points, progress)
            return key, _Ran(entry.output, key, entry.points, True)
    return key, None


class _NoRunner:
    """The runner a static study is given. It runs on the writer thread beside the studies
    that ask the shared Runner for points, and the Runner is not thread-safe: a static study
    that asked for anything would race them, so asking is refused at once."""

    def __init__(self, name: str) -> None:
        self._name = name

    def __getattr__(self, attr: str) -> Any:
        raise StudyError(f"static study '{self._name}' asked the runner for '{attr}': a "
                         "study in STATIC runs beside the others and may not compute points")


def _execute(name: str, key: str | None, settings: StudySettings, runner: Runner,
             progress: Progress | None) -> _Ran:
    """Run study `name` (its figure as made), with the point keys it asked for."""
    from .common import StudyContext

    if name in STATIC:
        # It asks the runner for nothing (_NoRunner holds it to that), so it may run beside
        # a study that does.
        ctx = StudyContext(settings, cast(Runner, _NoRunner(name)), progress)
        return _Ran(study_module(name).run(ctx), key, (), False)
    ctx = StudyContext(settings, runner, progress)
    mark = runner.mark()
    result = study_module(name).run(ctx)
    return _Ran(result, key, runner.keys_since(mark), False)


def _run(name: str, settings: StudySettings, runner: Runner, progress: Progress | None,
         store: StudyStore | None, read: bool) -> _Ran:
    """Study `name` from the store if it holds it (and `read`), else run (its figure as made)."""
    key, ran = _stored(name, settings, runner, progress, store, read)
    return ran if ran is not None else _execute(name, key, settings, runner, progress)


def _drawn(ran: _Ran) -> StudyOutput:
    """A run study's output with its figure made and drawn to PNG; a stored one as it is."""
    if ran.stored:
        return ran.output
    from .plots import png_bytes

    o = ran.output
    figure = o.made_figure()
    return dataclasses.replace(o, figure=None, png=None if figure is None else png_bytes(figure))


def _keep(ran: _Ran, output: StudyOutput, store: StudyStore | None) -> None:
    """Store a run study's drawn output (a stored one is there already)."""
    if not ran.stored and store is not None and ran.key is not None:
        store.write(ran.key, StudyEntry(output, ran.points))


def _finish(ran: _Ran, store: StudyStore | None) -> StudyOutput:
    """A run study's output with its figure drawn to PNG, stored; a stored one as it is."""
    output = _drawn(ran)
    _keep(ran, output, store)
    return output


def run_study(name: str, settings: StudySettings, runner: Runner,
              progress: Progress | None = None, store: StudyStore | None = None,
              read: bool = True) -> StudyOutput:
    """Study `name`'s output: from `store` if it holds it (and `read`), else run, with its
    figure rendered to PNG, and stored."""
    ran = _run(name, settings, runner, progress, store, read)
    if ran.stored:
        return ran.output
    with _default_style():
        return _finish(ran, store)


class StudyWriter:
    """Runs studies one after another and finishes each (makes and draws its figure on one
    background thread; stores it and writes NAME.csv/json/png into `out_dir` on others), so
    the workers compute the next study's points while matplotlib draws; a context manager.

    Making and drawing a figure (Agg, pure Python and C++) would otherwise leave the workers
    idle between studies; one thread does all of matplotlib's work. A static study (no
    points: the tables) runs on that thread too, so the point studies after it start at once
    and the workers do not wait for it (table1's profile scan takes seconds). The files are
    written by threads of their own: each is flushed to disk before it replaces the old one
    (5-15 ms, mostly waiting), and a run that the store answers whole is only that.
    """

    def __init__(self, settings: StudySettings, runner: Runner, out_dir: Path,
                 store: StudyStore | None = None, read: bool = True) -> None:
        self.settings = settings
        self.runner = runner
        self.out_dir = out_dir
        self.store = store
        self.read = read
        self._stack = ExitStack()
        self._styled = False
        self._thread = ThreadPoolExecutor(1, thread_name_prefix="batrig-study-writer")
        self._files = ThreadPoolExecutor(FILE_WRITERS, thread_name_prefix="batrig-study-files")
        self._pending: list[Future[Future[tuple[StudyOutput, dict[str, Path]]]]] = []

    def __enter__(self) -> StudyWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self._thread.shutdown(wait=True, cancel_futures=True)
        # Not cancelled: a queued write is a finished study's files (5-15 ms each), which an
        # error or Ctrl-C elsewhere must not throw away.
        self._files.shutdown(wait=True)
        self._stack.close()

    def _style(self) -> None:
        # Entered once, before any figure is made, and left after the last is drawn: a
        # figure reads the style both when it is made and when it is drawn.
        if not self._styled:
            self._stack.enter_context(_default_style())
            self._styled = True

    def submit(self, name: str, progress: Progress | None = None) -> None:
        """Run study `name` now (or read it from the store; a static one in the background);
        finish it in the background."""
        key, ran = _stored(name, self.settings, self.runner, progress, self.store, self.read)
        if ran is not None:
            done: Future[Future[tuple[StudyOutput, dict[str, Path]]]] = Future()
            done.set_result(self._files.submit(self._write, ran, ran.output))
            self._pending.append(done)
            return
        self._style()
        if name in STATIC:
            self._pending.append(self._thread.submit(self._run_and_draw, name, key))
            return
        ran = _execute(name, key, self.settings, self.runner, progress)
        self._pending.append(self._thread.submit(self._draw, ran))

    def _run_and_draw(self, name: str,
                      key: str | None) -> Future[tuple[StudyOutput, dict[str, Path]]]:
        return self._draw(_execute(name, key, self.settings, self.runner, None))

    def _draw(self, ran: _Ran) -> Future[tuple[StudyOutput, dict[str, Path]]]:
        output = _drawn(ran)
        return self._files.submit(self._write, ran, output)

    def _write(self, ran: _Ran, output: StudyOutput) -> tuple[StudyOutput, dict[str, Path]]:
        _keep(ran, output, self.store)
        return output, write_study(output, self.out_dir)

    def results(self) -> list[tuple[StudyOutput, dict[str, Path]]]:
        """(output, files written by kind) of every study submitted, in order; raises what
        finishing one raised."""
        return [f.result().result() for f in self._pending]
