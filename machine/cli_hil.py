"""CLI commands for hardware-in-the-loop use: `machine run` and `host`, on a real bus."""

from __future__ import annotations

import json
import signal
import threading
import time

import click

from solver.ball import load_ball
from solver.bat import load_bat

from .buses import open_bus
from .cli_common import emit_json
from .config import load_machine
from .faults import parse_fault
from .realtime import run_host, run_machine

EPOCH_HELP = ("Session time zero as CLOCK_MONOTONIC ns, the same for every process of one "
              "HIL run (default: now).")


def _bus_options(fn):
    fn = click.option("--bitrate", type=int, default=None, help="Bit rate, where it applies.")(fn)
    fn = click.option("--channel", required=True, help="Bus channel.")(fn)
    return click.option("--interface", required=True, help="python-can interface.")(fn)


@click.command("run")
@_bus_options
@click.option("--bat", "bat_name", default="ash", show_default=True, metavar="NAME|FILE")
@click.option("--ball", "ball_name", default="traditional", show_default=True,
              metavar="NAME|FILE")
@click.option("--machine", "machine_name", default="default", show_default=True,
              metavar="NAME|FILE")
@click.option("--duration", type=click.FloatRange(min=0.0), default=60.0, show_default=True,
              help="Seconds to run.")
@click.option("--epoch-ns", type=int, default=None, help=EPOCH_HELP)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--fault", "faults", multiple=True, help="Inject a fault (see `session`).")
@click.option("--reload-feed/--no-reload-feed", default=True, show_default=True,
              help="The operator keeps the ball magazine filled (off: it runs dry).")
@click.option("--json", "as_json", is_flag=True, help="Print the run's figures as JSON.")
def run_command(interface: str, channel: str, bitrate: int | None, bat_name: str,
                ball_name: str, machine_name: str, duration: float, epoch_ns: int | None,
                seed: int, faults: tuple[str, ...], as_json: bool,
                reload_feed: bool = True) -> None:
    """Run the emulated machine's field devices in real time on a CAN bus."""
    m, bat, ball = load_machine(machine_name), load_bat(bat_name), load_ball(ball_name)
    injected = [parse_fault(f) for f in faults]
    bus = open_bus(interface, channel, bitrate)
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        stats = run_machine(m, bat, ball, bus, epoch_ns or time.monotonic_ns(), duration,
                            seed, faults=injected, stop=stop, reload_feed=reload_feed)
    finally:
        signal.signal(signal.SIGINT, previous)
        bus.shutdown()
    data = dict(stats.__dict__)
    if as_json:
        emit_json(data)
    else:
        click.echo(json.dumps(data, default=float))



@click.command("host")
@_bus_options
@click.option("--swing-speed", type=float, required=True, metavar="MPS")
@click.option("--pitch-speed", type=float, required=True, metavar="MPS")
@click.option("--location", "locations", type=float, multiple=True, required=True,
              metavar="MM", help="Aim, mm from the knob (repeat for several shots).")
@click.option("--epoch-ns", type=int, default=None, help=EPOCH_HELP)
@click.option("--timeout", type=click.FloatRange(min=1.0), default=60.0, show_default=True,
              help="Seconds to wait for each shot's report.")
def host_command(interface: str, channel: str, bitrate: int | None, swing_speed: float,
                 pitch_speed: float, locations: tuple[float, ...], epoch_ns: int | None,
                 timeout: float) -> None:
    """Act as the lab's test software: request shots from a PLC on a bus, print reports."""
    bus = open_bus(interface, channel, bitrate)
    try:
        reports = run_host(bus, epoch_ns or time.monotonic_ns(),
                           [(loc, swing_speed, pitch_speed) for loc in locations], timeout)
    finally:
        bus.shutdown()
    emit_json({"shots": reports})
