"""Hardware-in-the-loop style: machine, PLC and host as three processes on a real CAN
interface type (udp_multicast on loopback; socketcan vcan where the kernel has it)."""

from __future__ import annotations

import json
import os
import subprocess
import time
from pathlib import Path

import can
import pytest

from machine.session.hilrun import EXE, run_three, unique_group

SHOTS = [(700.0, 22.0, 27.0), (650.0, 22.0, 27.0)]


def vcan_available() -> str | None:
    """None if a vcan0 SocketCAN device can be opened here, else why not."""
    try:
        bus = can.Bus(interface="socketcan", channel="vcan0")
    except Exception as exc:  # noqa: BLE001 - any failure means: not here
        return f"no SocketCAN vcan0 on this machine ({str(exc).splitlines()[0]})"
    bus.shutdown()
    return None


@pytest.fixture(scope="module")
def plc_config(tmp_path_factory) -> Path:
    cfg = tmp_path_factory.mktemp("hil") / "plc.toml"
    subprocess.run([EXE, "machine", "calibrate", "--bat", "ash", "--write", str(cfg)],
                   check=True, capture_output=True)
    return cfg


def test_three_processes_on_udp_multicast(tmp_path, plc_config, surface_cache) -> None:
    run = run_three(plc_config, SHOTS, log_dir=tmp_path / "logs",
                    env={"BATRIG_SURFACE_CACHE": str(surface_cache[0])})
    host, machine, plc = run.host, run.machine, run.plc
    why = (run.returncodes, run.stderr, plc.get("fault"), plc.get("events"), host)
    assert run.returncodes == {"host": 0, "machine": 0, "plc": 0}, why
    assert [s["valid"] for s in host["shots"]] == [True, True], why
    # The PLC ran through its start without a fault of its own (it never overran its
    # watchdog) and ends idle, ready for the next shot.
    assert plc["fault"] == "NONE" and plc["state"] == "IDLE", why
    assert plc["scans"] > 10_000 and "jitter_max_ms" in plc and "overruns" in plc
    # Every contact was resolved by the fast path: the loop never ran the FE solver.
    assert len(machine["impacts"]) == 2 and machine["impact_fallbacks"] == 0, machine
    assert machine["commands_in"] > 0
    for shot, truth in zip(host["shots"], machine["impacts"], strict=True):
        # Measured (light gates, drag on the way) and true hit speed agree as in the
        # lockstep session: within 2 %.
        assert shot["hit_speed_mps"] == pytest.approx(truth["hit_speed_mps"], rel=0.02)
    # The run's log is a session's log: it replays through the PLC again.
    log = Path(machine["log_path"])
    out = subprocess.run([EXE, "replay", str(log), "--json"], capture_output=True, text=True)
    assert out.returncode in (0, 1), out.stderr
    replay = json.loads(out.stdout)
    assert replay["field_frames"] > 50_000 and replay["frames_compared"] > 500, replay


def test_machine_not_ready_at_the_epoch_exits_2(tmp_path) -> None:
    # A cold numba cache: the machine compiles its kernels (tens of seconds on 2 cores),
    # far longer than an epoch 3 s ahead allows. It must refuse, not run behind.
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
           "BATRIG_SURFACE_CACHE": str(tmp_path / "surfaces")}
    epoch = time.monotonic_ns() + 3_000_000_000
    out = subprocess.run([EXE, "machine", "run", "--interface", "udp_multicast", "--channel",
                          unique_group(), "--epoch-ns", str(epoch), "--duration", "5"],
                         capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 2, out
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "not ready at the epoch" in lines[0], out.stderr


def test_three_processes_on_vcan(tmp_path, plc_config, surface_cache) -> None:
    why = vcan_available()
    if why is not None:
        pytest.skip(why)
    run = run_three(plc_config, SHOTS[:1], interface="socketcan", channel="vcan0",
                    env={"BATRIG_SURFACE_CACHE": str(surface_cache[0])})
    assert run.host["shots"][0]["valid"], run
