"""Hardware-in-the-loop style: machine, PLC and host as three processes on a real CAN
interface type (udp_multicast on loopback; socketcan vcan where the kernel has it)."""

from __future__ import annotations

import json
import random
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

EXE = str(Path(sys.executable).with_name("batrig"))


def vcan_available() -> str | None:
    """None if a vcan0 SocketCAN device can be opened here, else why not."""
    try:
        bus = can.Bus(interface="socketcan", channel="vcan0")
    except Exception as exc:  # noqa: BLE001 - any failure means: not here
        return f"no SocketCAN vcan0 on this machine ({str(exc).splitlines()[0]})"
    bus.shutdown()
    return None


def run_three(tmp_path: Path, interface: str, channel: str, duration: float = 30.0):
    cfg = tmp_path / "plc.toml"
    subprocess.run([EXE, "machine", "calibrate", "--bat", "ash", "--write", str(cfg)],
                   check=True, capture_output=True)
    # All three start on this instant: late enough that each process has imported and
    # built its part (a few seconds on a loaded 2-core machine; the PLC refuses to start
    # late, and its set-up includes a rehearsal of the sequence: 8 s was 0.2 s short).
    epoch = time.monotonic_ns() + 15_000_000_000
    bus = ["--interface", interface, "--channel", channel, "--epoch-ns", str(epoch)]
    machine = subprocess.Popen([EXE, "machine", "run", *bus, "--duration", str(duration),
                                "--json"], stdout=subprocess.PIPE, text=True)
    plc = subprocess.Popen([EXE, "plc", *bus, "--config", str(cfg), "--duration",
                            str(duration), "--json"], stdout=subprocess.PIPE, text=True)
    host = subprocess.run([EXE, "host", *bus, "--swing-speed", "22", "--pitch-speed", "27",
                           "--location", "700", "--timeout", "25"],
                          capture_output=True, text=True, timeout=90)
    m_out, _ = machine.communicate(timeout=90)
    p_out, _ = plc.communicate(timeout=90)
    return json.loads(host.stdout), json.loads(m_out), json.loads(p_out)


def test_three_processes_on_udp_multicast(tmp_path) -> None:
    # A group and a port of its own: sockets on one port hear every group joined on it.
    group = (f"239.74.{random.randint(164, 250)}.{random.randint(1, 250)}"
             f":{random.randint(43200, 43999)}")
    host, machine, plc = run_three(tmp_path, "udp_multicast", group)
    shot = host["shots"][0]
    assert shot is not None and shot["valid"], (shot, plc["fault"], plc["events"], machine)
    # The real-time PLC's timing is reported: scan jitter and overruns.
    assert plc["scans"] > 10_000 and "jitter_max_ms" in plc and "overruns" in plc
    assert machine["impacts"] and machine["commands_in"] > 0
    # Measured and true hit speed agree as in the lockstep session (drag to the gates).
    assert shot["hit_speed_mps"] == pytest.approx(machine["impacts"][0]["hit_speed_mps"],
                                                  rel=0.02)


def test_three_processes_on_vcan(tmp_path) -> None:
    why = vcan_available()
    if why is not None:
        pytest.skip(why)
    host, _, _ = run_three(tmp_path, "socketcan", "vcan0")
    assert host["shots"][0]["valid"]
