"""Shared fixtures: simple bats with closed-form answers."""

from __future__ import annotations

import importlib.util
import os
import signal
import warnings
from pathlib import Path

import pytest
from filelock import FileLock

from solver.bat import Bat, bat_from_table

HERE = Path(__file__).resolve().parent
_TOOL = HERE.parent / "tools" / "regen_golden.py"
_spec = importlib.util.spec_from_file_location("regen_golden", _TOOL)
golden_tool = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden_tool)


@pytest.fixture(autouse=True)
def _sigint_handler_kept(request):  # noqa: ANN001, ANN202 - pytest's fixture protocol
    """Give SIGINT back the handler it had before each test, and say which test changed it.

    A handler left behind would be process-wide state leaking into later tests; a SIG_IGN
    would also be inherited by the processes they start (an ignored signal stays ignored
    across exec), and the tests that Ctrl-C a session or a host would wait for processes
    that never hear it. (That is also why the suite must not be started in the background
    of a shell without job control: such a shell starts it with SIGINT ignored.)
    """
    before = signal.getsignal(signal.SIGINT)
    yield
    if signal.getsignal(signal.SIGINT) is not before:
        signal.signal(signal.SIGINT, before)
        warnings.warn(f"{request.node.nodeid} left SIGINT's handler changed", stacklevel=1)


@pytest.fixture(scope="session")
def short_session_logs(tmp_path_factory) -> tuple[Path, Path]:
    """The golden short session (tools/regen_golden.py: one shot, fixed seed and
    --start-time), run twice through `batrig session`: its logs, for every test that
    needs a real session's log (~15 s each, paid once)."""
    return (golden_tool.run_short_session(tmp_path_factory.mktemp("a")),
            golden_tool.run_short_session(tmp_path_factory.mktemp("b")))


def cylinder(
    d_mm: float = 60.0,
    length_mm: float = 860.0,
    pivot_mm: float = 75.0,
    material: str = "ash",
    wall_mm: float | None = None,
    extra: dict | None = None,
) -> Bat:
    """A uniform solid (or hollow) cylinder 'bat' built from a TOML-shaped table."""
    table = {
        "name": "cylinder",
        "length_mm": length_mm,
        "pivot_mm": pivot_mm,
        "material": material,
        "profile_mm": [[0.0, d_mm], [length_mm, d_mm]],
    }
    if wall_mm is not None:
        table["wall_mm"] = [[0.0, wall_mm], [length_mm, wall_mm]]
    table.update(extra or {})
    return bat_from_table(table, "test cylinder", HERE)


@pytest.fixture
def tmp_toml(tmp_path: Path):
    """Write a TOML text to a temporary file and return its path."""

    def write(text: str, name: str = "custom.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


@pytest.fixture(scope="session")
def surface_cache(request, tmp_path_factory):
    """A cache folder holding the impact surface of ash x traditional x coarse mesh, built
    once (~40 s on 2 workers) and kept in pytest's cache folder (.pytest_cache), so later
    runs load it; an entry is keyed by the solver's source, so a stale one is never used
    (without the cache plugin: a temporary folder). It is exported as BATRIG_SURFACE_CACHE,
    so a test's subprocess (`batrig machine run`, `batrig session --impact surface`)
    finds the surface there instead of building it. Returns (folder, surface)."""
    from machine.plant.impactsurface import CACHE_ENV, load_surface
    from solver.ball import load_ball
    from solver.bat import load_bat

    cache = getattr(request.config, "cache", None)
    folder = cache.mkdir("batrig-surfaces") if cache is not None else tmp_path_factory.mktemp(
        "surfaces")
    # make test runs on two pytest-xdist workers: the lock lets one build the surface while
    # the other waits and then reads it from the cache, instead of both building it at once.
    with FileLock(str(Path(folder) / "build.lock")):
        surface = load_surface(load_bat("ash"), load_ball("traditional"), "coarse", folder,
                               workers=2)
    saved = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = str(folder)
    yield folder, surface
    if saved is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = saved


# The files whose tests run a machine, a PLC or a replay on the wall clock. make test runs
# the suite on two pytest-xdist workers (--dist loadgroup): these share one group, so that
# no two real-time tests load the two cores at once beside the rest of the suite.
REALTIME_FILES = frozenset({
    "test_session_hil.py", "test_session_pytest_plugin.py", "test_plc_realtime.py",
    "test_plc_runtime.py", "test_plc_watchdog.py", "test_session_feed.py",
    "test_session_replay.py"})


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Group tests by file for pytest-xdist (module fixtures built once), real-time together."""
    for item in items:
        name = item.path.name
        item.add_marker(pytest.mark.xdist_group("realtime" if name in REALTIME_FILES else name))
