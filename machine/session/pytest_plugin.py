"""batrig's pytest plugin: test your own controller against the emulated machine.

Installed with batrig (entry point `pytest11`), it gives every pytest run these fixtures:

- `batrig_machine`: a `machine.rig.hil_lockstep.LockstepMachine` on a lockstep CAN bus the
  test steps. Your controller uses `batrig_machine.bus` (a python-can BusABC, frames per
  `batrig_machine.dbc_path`, plc/batrig.dbc). The test owns the clock: `step(n)`,
  `advance(ms)` and `run_until(predicate, timeout_ms)` advance the machine 1 ms at a time;
  each step the machine takes the commands sent since the last one, advances, sends its
  field frames, then runs each scan given to `on_scan(scan)` with the session time (ns).
  One thread, deterministic. Beside the bus: `truth` (bat angle and speed, ball position),
  `impact`, `max_angle_deg`, `last(name)` (the latest frame of a name, decoded),
  `inject(fault)` in `batrig session --fault` syntax.
- `batrig_realtime`: a factory starting `batrig machine run --json` in real time on an
  interface (default udp_multicast on a group and port of its own) from an agreed epoch;
  it returns a `machine.session.hil_realtime.RealtimeMachine`; teardown stops every one started
  and keeps its JSON figures in `.result`.
- `batrig_plc_config`: the path of the PLC configuration TOML that
  `batrig machine calibrate --write` gives for the test's bat and machine (its calibration
  tables: pressure for a swing speed, wheel speed for a pitch speed, times to the impact);
  calibrated once per pytest session for each bat and machine (about 30 s).

Bat, ball, machine and seed come from `--batrig-bat` (etc.) on the command line, else from
`batrig_bat` (etc.) in the ini file, else ash, traditional, default, 0; a test's
`@pytest.mark.batrig(bat=..., ball=..., machine=..., seed=...)` overrides them.

This module imports nothing heavy: the fixtures import the machine when a test uses them.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from ..rig.hil_lockstep import LockstepMachine
    from .hil_realtime import RealtimeMachine

OPTIONS = {  # name: (default, what it is)
    "bat": ("ash", "bat of the emulated machine: catalogue name or TOML path"),
    "ball": ("traditional", "ball: catalogue name or TOML path"),
    "machine": ("default", "machine: packaged name or TOML path"),
    "seed": ("0", "seed of the machine's noise and scatter (integer)"),
}


def pytest_addoption(parser: pytest.Parser) -> None:
    """The --batrig-NAME options and their batrig_NAME ini keys."""
    group = parser.getgroup("batrig", "batrig emulated machine")
    for name, (default, what) in OPTIONS.items():
        group.addoption(f"--batrig-{name}", dest=f"batrig_{name}", default=None,
                        metavar=name.upper(), help=f"{what} (default: {default})")
        parser.addini(f"batrig_{name}", f"batrig: {what}", default=default)


def pytest_configure(config: pytest.Config) -> None:
    """Register the batrig marker."""
    config.addinivalue_line(
        "markers", "batrig(bat=, ball=, machine=, seed=): this test's emulated machine")


def machine_options(request: pytest.FixtureRequest) -> dict[str, Any]:
    """bat, ball, machine (names or paths) and seed (int) for the requesting test."""
    config = request.config
    out: dict[str, Any] = {}
    for name in OPTIONS:
        value = config.getoption(f"batrig_{name}") or config.getini(f"batrig_{name}")
        out[name] = value
    marker = request.node.get_closest_marker("batrig")
    if marker is not None:
        unknown = set(marker.kwargs) - set(OPTIONS)
        if unknown:
            pytest.fail(f"@pytest.mark.batrig: unknown {', '.join(sorted(unknown))}; allowed: "
                        f"{', '.join(OPTIONS)}", pytrace=False)
        out.update(marker.kwargs)
    try:
        out["seed"] = int(out["seed"])
    except ValueError:
        pytest.fail(f"batrig seed '{out['seed']}' is not an integer", pytrace=False)
    return out


@pytest.fixture
def batrig_machine(request: pytest.FixtureRequest) -> Iterator[LockstepMachine]:
    """The emulated machine on a lockstep bus that advances when the test steps it.

    Stepping contract: the test advances the clock (step, advance, run_until), 1 ms a
    step; each step the machine takes the controller's commands sent since the last one,
    advances the plant, sends its field frames on `bus`, then calls each `on_scan` scan
    with the session time (ns). Single thread, deterministic. All buses shut at teardown.
    """
    from solver.ball import load_ball
    from solver.bat import load_bat
    from solver.errors import BatrigError

    from ..config.machine import load_machine
    from ..rig.hil_lockstep import LockstepMachine

    o = machine_options(request)
    try:
        models = load_machine(o["machine"]), load_bat(o["bat"]), load_ball(o["ball"])
    except BatrigError as exc:  # a wrong name in the options: one line, not a traceback
        pytest.fail(f"batrig: {exc}", pytrace=False)
    with LockstepMachine(*models, seed=o["seed"]) as m:
        yield m


@pytest.fixture
def batrig_realtime(request: pytest.FixtureRequest) -> Iterator[Callable[..., RealtimeMachine]]:
    """Start the emulated machine in real time: `batrig_realtime(duration_s=..., ...)`.

    Keywords are RealtimeMachine's (interface, channel, epoch_ns, faults, reload_feed,
    start_delay_s); bat, ball, machine and seed default to the plugin's options. Each call
    starts one `batrig machine run --json` process; at teardown every one is stopped and
    its JSON figures are in its `.result`.
    """
    from .hil_realtime import RealtimeMachine

    started: list[RealtimeMachine] = []

    def start(**kwargs: Any) -> RealtimeMachine:
        m = RealtimeMachine(**{**machine_options(request), **kwargs})
        started.append(m)
        return m

    yield start
    errors = []
    for m in started:
        try:
            m.__exit__(None, None, None)
        except Exception as exc:  # noqa: BLE001 - stop the others, then report
            errors.append(str(exc))
    if errors:
        pytest.fail("; ".join(errors))


class Calibrations:
    """PLC configuration files calibrated in one pytest session, by (bat, machine)."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self.paths: dict[tuple[str, str], Path] = {}

    def path(self, bat_name: str, machine_name: str) -> Path:
        """The file for this bat and machine, calibrated on first use (about 30 s)."""
        key = (bat_name, machine_name)
        if key not in self.paths:
            from plc.config import write_config
            from solver.bat import load_bat

            from ..config.machine import load_machine
            from .calibrate import calibrate, plc_config

            machine, bat = load_machine(machine_name), load_bat(bat_name)
            path = self.directory / f"plc-{len(self.paths) + 1}.toml"
            write_config(plc_config(calibrate(machine, bat), machine, bat), path)
            self.paths[key] = path
        return self.paths[key]


@pytest.fixture(scope="session")
def batrig_calibrations(tmp_path_factory: pytest.TempPathFactory) -> Calibrations:
    """This pytest session's calibrations (see batrig_plc_config)."""
    return Calibrations(tmp_path_factory.mktemp("batrig-calibration"))


@pytest.fixture
def batrig_plc_config(request: pytest.FixtureRequest, batrig_calibrations: Calibrations) -> Path:
    """Path of the PLC configuration TOML `batrig machine calibrate --write` gives for the
    test's bat and machine (calibrated once per pytest session for each pair)."""
    from solver.errors import BatrigError

    o = machine_options(request)
    try:
        return batrig_calibrations.path(str(o["bat"]), str(o["machine"]))
    except BatrigError as exc:
        pytest.fail(f"batrig: {exc}", pytrace=False)
