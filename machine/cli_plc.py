"""CLI command `plc`: the controller alone on a python-can bus (the HIL use)."""

from __future__ import annotations

import json
import signal
import threading
from pathlib import Path

import click

from plc.config import PlcConfig, load_config
from plc.runtime import MS_NS, ScanRuntime
from plc.sequence import ShotSequence
from solver.bat import load_bat

from .buses import open_bus
from .calibrate import calibrate, plc_config
from .config import load_machine


def default_config() -> PlcConfig:
    """The configuration `batrig machine calibrate --bat ash` writes for the default machine."""
    machine = load_machine()
    bat = load_bat("ash")
    return plc_config(calibrate(machine, bat), machine, bat)


@click.command("plc")
@click.option("--interface", required=True, help="python-can interface (virtual, "
              "udp_multicast, socketcan, ...).")
@click.option("--channel", required=True, help="Bus channel (e.g. vcan0, a multicast group).")
@click.option("--bitrate", type=int, default=None, help="Bit rate for adapters that take one.")
@click.option("--config", "config_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="PLC configuration (from `batrig machine calibrate --write`).")
@click.option("--scan-ms", type=click.FloatRange(0.1, 100.0), default=1.0, show_default=True,
              help="Scan time, ms.")
@click.option("--duration", type=click.FloatRange(min=0.0), default=None,
              help="Stop after this many seconds (default: until Ctrl-C).")
@click.option("--epoch-ns", type=int, default=None,
              help="Session time zero as CLOCK_MONOTONIC ns, shared with the machine's process.")
@click.option("--json", "as_json", is_flag=True, help="Print the scan statistics as JSON.")
def plc_command(interface: str, channel: str, bitrate: int | None, config_path: Path | None,
                scan_ms: float, duration: float | None, epoch_ns: int | None,
                as_json: bool) -> None:
    """Run the PLC program free-running on a CAN bus; print scan statistics at the end."""
    cfg = load_config(config_path) if config_path is not None else default_config()
    bus = open_bus(interface, channel, bitrate)
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    program = ShotSequence(cfg)
    try:
        runtime = ScanRuntime(bus, program, scan_ns=int(scan_ms * MS_NS))
        stats = runtime.run_realtime(duration_s=duration, stop=stop, epoch_ns=epoch_ns)
    finally:
        signal.signal(signal.SIGINT, previous)
        bus.shutdown()
    summary = stats.summary() | {"state": program.state.name, "fault": program.fault.name,
                                 "bad_frames": runtime.image.bad_frames,
                                 "events": [f"{t * 1e-9:.6f} s {text}"
                                            for t, text in program.events[-12:]]}
    if as_json:
        click.echo(json.dumps(summary, indent=2))
        return
    click.echo(" ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                        for k, v in summary.items() if k != "events"))
    for line in summary["events"]:
        click.echo(f"  {line}")
